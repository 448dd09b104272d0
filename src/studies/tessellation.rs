//! The network study: the paper's Fig. 1 (a 200-particle packing and the case packing
//! beside their Voronoi cells), the case packing and network as JSON, CSV and VTK, and the
//! statistics of the densified network.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use crate::core::table::{Entry, Table};

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::Cell;
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::figure::{rectangle, Figure, Layer, Panel, Rgb, BLACK};
use crate::core::geometry::symmetric_eigenvalues;
use crate::stages::packing::Packing;
use crate::stages::tessellation::output::*;
use crate::stages::tessellation::{packed_network, Network};

const MATRIX_DISK: Rgb = [96, 140, 196];
const MATRIX_CELL: Rgb = [205, 222, 240];
const FIBRE_DISK: Rgb = [224, 128, 40];
const FIBRE_CELL: Rgb = [250, 214, 168];
const PLAIN_DISK: Rgb = [150, 150, 150];
const PLAIN_CELL: Rgb = [236, 236, 236];
const FIBRE_LINE: Rgb = [200, 20, 20];

/// The paper's Fig. 1 as `file`: the packing (disks to scale, left) beside its clipped
/// Voronoi cells (right), coloured by phase when `fibre` is given (matrix blue, fibre
/// orange, the fibre boundary in red), under the heading `title`. 1800 x 960 pixels.
pub fn figure1(network: &Network, fibre: Option<&Cell>, file: &str, title: &str) -> Figure {
    let side = network.side;
    let phase = phases(&network.centres, fibre);
    let colours = |k: usize| -> (Rgb, Rgb) {
        match (fibre, phase[k] > 0.5) {
            (None, _) => (PLAIN_DISK, PLAIN_CELL),
            (Some(_), false) => (MATRIX_DISK, MATRIX_CELL),
            (Some(_), true) => (FIBRE_DISK, FIBRE_CELL),
        }
    };
    let frame = |mut layers: Vec<Layer>| {
        layers.push(Layer::line(rectangle(0.0, 0.0, side, side), BLACK, 2));
        if let Some(cell) = fibre {
            layers.extend(crate::studies::microstructure::fibre_outlines(
                &cell.geometry,
                FIBRE_LINE,
                2,
            ));
        }
        layers
    };
    let disks = Layer::Disks {
        centres: network.centres.clone(),
        radii: network.radii.clone(),
        fills: (0..network.len()).map(|k| colours(k).0).collect(),
        outline: Some(BLACK),
    };
    let cells = Layer::Polygons {
        rings: network.cells.iter().map(|c| c.polygon.clone()).collect(),
        fills: (0..network.cells.len()).map(|k| colours(k).1).collect(),
        outline: Some(BLACK),
    };
    Figure {
        title: Some(title.to_string()),
        ..Figure::new(
            file,
            1800,
            960,
            vec![
                Panel::map(
                    "(a) granular packing",
                    [0.0, side],
                    [0.0, side],
                    frame(vec![disks]),
                ),
                Panel::map(
                    "(b) Voronoi tessellation clipped to the square",
                    [0.0, side],
                    [0.0, side],
                    frame(vec![cells]),
                ),
            ],
        )
    }
}

/// One packing with its network and timings, for the report.
struct Sample {
    packing: Packing,
    network: Network,
    tessellation_seconds: f64,
}

/// The packing of `config` (through the run context) and a fresh tessellation of it,
/// timed.
fn sample(
    context: &RunContext,
    config: &crate::stages::packing::PackingConfig,
    side: f64,
) -> Result<Sample> {
    let shared = packed_network(context, config, side)?;
    let start = std::time::Instant::now();
    let network = crate::stages::tessellation::tessellate(&shared.0)?;
    Ok(Sample {
        packing: shared.0.clone(),
        network,
        tessellation_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The table of the ECD criteria and network statistics of the samples (one column
/// per sample, one row per statistic).
fn statistics_table(samples: &[(&str, &Sample)]) -> Table {
    let mut headers = vec![String::new()];
    headers.extend(samples.iter().map(|x| x.0.to_string()));
    let mut table = Table::new("tessellation_statistics", headers);
    let mut row = |label: &str, f: &dyn Fn(&Sample) -> String| {
        let mut cells = vec![Entry::text(label)];
        cells.extend(samples.iter().map(|x| Entry::text(f(x.1))));
        table.push(cells);
    };
    row("particles N", &|x| x.packing.centres.len().to_string());
    row("compacity (paper 0.85)", &|x| {
        format!("{:.4}", x.packing.stats.compacity)
    });
    row(
        "contact coordination, rattlers excluded (paper 4.5)",
        &|x| format!("{:.3}", x.packing.stats.coordination_contacts),
    );
    row("rattlers", &|x| x.packing.stats.rattlers.to_string());
    row("contact tolerance / mean radius", &|x| {
        format!(
            "{:.3}",
            x.network.stats.contact_tolerance / x.packing.stats.mean_radius
        )
    });
    row("radius CV (paper 0.3)", &|x| {
        format!("{:.4}", x.packing.stats.cv)
    });
    row("contact fabric eigenvalues (isotropic: 0.5, 0.5)", &|x| {
        let e = symmetric_eigenvalues(&x.packing.stats.fabric);
        format!("{:.3}, {:.3}", e[0], e[1])
    });
    row("largest relative overlap", &|x| {
        format!("{:.1e}", x.packing.stats.max_overlap)
    });
    row("contacts, 2 C / N (all particles)", &|x| {
        format!(
            "{} ({:.3})",
            x.network.stats.contacts, x.network.stats.coordination_contacts
        )
    });
    row("Delaunay edges, 2 E / N", &|x| {
        format!(
            "{} ({:.3})",
            x.network.stats.delaunay_edges, x.network.stats.coordination_delaunay
        )
    });
    row(
        "Delaunay edges dropped by the sliver rule (on the hull)",
        &|x| {
            format!(
                "{} ({})",
                x.network.stats.dropped_edges, x.network.stats.dropped_hull_edges
            )
        },
    );
    row(
        "contacts that are not Delaunay edges (beams, face 0)",
        &|x| x.network.stats.contacts_not_delaunay.to_string(),
    );
    row("contacts without a Voronoi face (incl. the above)", &|x| {
        x.network.stats.contacts_without_face.to_string()
    });
    row("**bonds after densification, 2 B / N (paper 5.9)**", &|x| {
        format!(
            "{} (**{:.3}**)",
            x.network.stats.bonds, x.network.stats.coordination
        )
    });
    row("bonds added by densification", &|x| {
        let st = &x.network.stats;
        format!(
            "{} ({:.1} % of bonds)",
            st.new_bonds,
            100.0 * st.new_bonds as f64 / st.bonds.max(1) as f64
        )
    });
    row("boundary cells", &|x| {
        x.network.stats.boundary_cells.to_string()
    });
    row("sum of cell areas / L^2 - 1", &|x| {
        let l2 = x.network.side * x.network.side;
        format!("{:.1e}", x.network.stats.area_sum / l2 - 1.0)
    });
    row("largest d_ij / (r_i + r_j) of a bond", &|x| {
        format!("{:.2}", x.network.stats.max_bond_ratio)
    });
    row("packing time (s)", &|x| {
        format!("{:.2}", x.packing.stats.seconds)
    });
    row("tessellation time (s)", &|x| {
        format!("{:.4}", x.tessellation_seconds)
    });
    table
}

/// What the study depends on: the packing settings and the cell.
pub fn settings(setup: &Setup, _quick: bool) -> serde_json::Value {
    serde_json::json!({ "packing": setup.packing, "cell": setup.cell })
}

/// Fig. 1 for a 200-particle packing (as the paper's) and for the case's packing
/// (coloured by phase), the case packing as JSON and CSV, its network as JSON, the bonds
/// as CSV, VTK of particles, cells and bonds, and a Markdown section with the ECD
/// criteria and network statistics. The profile changes nothing here: the settings
/// already carry the quick particle count.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let side = setup.cell.square_side("dem")?;
    let fibre = setup.cell();
    let mut output = StudyOutput::default();

    let small_config = crate::stages::packing::PackingConfig {
        particles: 200,
        ..setup.packing.clone()
    };
    let small = sample(input.context, &small_config, side)?;
    output.figures.push(figure1(
        &small.network,
        None,
        "fig1_packing_200.png",
        &format!(
            "Fig. 1 replica: {} disks, compacity {:.3}, clipped Voronoi cells (seed {})",
            small.packing.centres.len(),
            small.packing.stats.compacity,
            small_config.seed
        ),
    ));

    let case = sample(input.context, &setup.packing, side)?;
    output.figures.push(figure1(
        &case.network,
        Some(&fibre),
        "fig1_packing_case.png",
        &format!(
            "Case packing: {} disks, compacity {:.3}, bonds z = {:.2}; fibre fraction {:.3}",
            case.packing.centres.len(),
            case.packing.stats.compacity,
            case.network.stats.coordination,
            fibre.fraction()
        ),
    ));
    let out = input.out;
    write_packing_json(&case.packing, &out.join("case_packing.json"))?;
    write_packing_csv(&case.packing, &out.join("case_packing.csv"))?;
    write_network_json(&case.network, &out.join("case_network.json"))?;
    output.add_paths(
        ["case_packing.json", "case_packing.csv", "case_network.json"].map(|n| out.join(n)),
    );
    output.write(input, "case_bonds.csv", bonds_csv(&case.network).as_bytes())?;
    output.add_paths(write_network_vtk(&case.network, Some(&fibre), out, "case")?);

    let mut report = String::from("## Packing and tessellation (Equivalent Continuous Domain)\n\n");
    report += &output.table(statistics_table(&[
        ("Fig. 1 example", &small),
        ("case packing", &case),
    ]));
    report += "\n";
    report += "Contact: gap d_ij - r_i - r_j below the stated tolerance. Bonds are the contacts \
        united with the Delaunay edges of the centres (spade); a Delaunay edge that is not a \
        contact and whose Voronoi face lies outside the square (zero clipped length) is \
        dropped (sliver rule: these are the flat triangles along the walls). A contact that \
        is not a Delaunay edge is kept as a beam with zero face length (no conductance). \
        Voronoi cells are clipped to the square exactly by half-planes. The densified \
        coordination counts every particle (no rattler exclusion).\n\n";
    report += "![Fig. 1 replica: packing and Voronoi cells](fig1_packing_200.png)\n\n";
    report += "![Case packing coloured by phase](fig1_packing_case.png)\n\n";
    report += "Files of the case packing: `case_packing.json`, `case_packing.csv` (x, y, r in m), \
        `case_network.json`, `case_bonds.csv`, and for ParaView `case_particles.vtk` (Glyph by \
        `radius`), `case_cells.vtk`, `case_bonds.vtk`.\n";
    output.report = report;
    Ok(output)
}
