//! The network study: the paper's Fig. 1 (a 200-particle packing and the case packing
//! beside their Voronoi cells), the case packing and network as JSON, CSV and VTK, and the
//! statistics of the densified network.

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;

use super::Setup;
use crate::core::case::Cell;
use crate::core::error::Result;
use crate::core::geometry::symmetric_eigenvalues;
use crate::core::io::write_atomic;
use crate::core::plot::{plot_err, save_png};
use crate::stages::packing::Packing;
use crate::stages::tessellation::output::*;
use crate::stages::tessellation::Network;

const MATRIX_DISK: RGBColor = RGBColor(96, 140, 196);
const MATRIX_CELL: RGBColor = RGBColor(205, 222, 240);
const FIBRE_DISK: RGBColor = RGBColor(224, 128, 40);
const FIBRE_CELL: RGBColor = RGBColor(250, 214, 168);
const PLAIN_DISK: RGBColor = RGBColor(150, 150, 150);
const PLAIN_CELL: RGBColor = RGBColor(236, 236, 236);
const FIBRE_LINE: RGBColor = RGBColor(200, 20, 20);

/// The paper's Fig. 1: the packing (disks to scale, left) beside its clipped Voronoi
/// cells (right), coloured by phase when `fibre` is given (matrix blue, fibre orange,
/// the fibre boundary in red). `title` heads the figure. 1800 x 960 pixels.
pub fn save_figure1(
    network: &Network,
    fibre: Option<&Cell>,
    path: &Path,
    title: &str,
) -> Result<()> {
    let side = network.side;
    let phase = phases(&network.centres, fibre);
    let colours = |k: usize| -> (RGBColor, RGBColor) {
        match (fibre, phase[k] > 0.5) {
            (None, _) => (PLAIN_DISK, PLAIN_CELL),
            (Some(_), false) => (MATRIX_DISK, MATRIX_CELL),
            (Some(_), true) => (FIBRE_DISK, FIBRE_CELL),
        }
    };
    let what = path.display().to_string();
    let err = plot_err(&what);
    save_png(path, 1800, 960, |root| {
        let (head, body) = root.split_vertically(60);
        head.draw_text(
            title,
            &("sans-serif", 26).into_font().color(&BLACK),
            (24, 18),
        )
        .map_err(&err)?;
        let (left, right) = body.split_horizontally(900);
        for (panel, caption, disks) in [
            (&left, "(a) granular packing", true),
            (
                &right,
                "(b) Voronoi tessellation clipped to the square",
                false,
            ),
        ] {
            let (cap, square) = panel.split_vertically(40);
            cap.draw_text(
                caption,
                &("sans-serif", 22).into_font().color(&BLACK),
                (36, 8),
            )
            .map_err(&err)?;
            let mut chart = ChartBuilder::on(&square)
                .margin_top(10)
                .margin_bottom(10)
                .margin_left(35)
                .margin_right(35)
                .build_cartesian_2d(0.0..side, 0.0..side)
                .map_err(&err)?;
            let outline = ShapeStyle::from(&BLACK).stroke_width(1);
            if disks {
                for k in 0..network.len() {
                    let (c, r) = (network.centres[k], network.radii[k]);
                    let ring: Vec<(f64, f64)> = (0..40)
                        .map(|m| {
                            let a = std::f64::consts::TAU * m as f64 / 40.0;
                            (c[0] + r * a.cos(), c[1] + r * a.sin())
                        })
                        .collect();
                    let mut closed = ring.clone();
                    closed.push(ring[0]);
                    chart
                        .draw_series([
                            Polygon::new(ring, colours(k).0.filled()).into_dyn(),
                            PathElement::new(closed, outline).into_dyn(),
                        ])
                        .map_err(&err)?;
                }
            } else {
                for (k, cell) in network.cells.iter().enumerate() {
                    let ring: Vec<(f64, f64)> = cell.polygon.iter().map(|v| (v[0], v[1])).collect();
                    let mut closed = ring.clone();
                    if let Some(&first) = ring.first() {
                        closed.push(first);
                    }
                    chart
                        .draw_series([
                            Polygon::new(ring, colours(k).1.filled()).into_dyn(),
                            PathElement::new(closed, outline).into_dyn(),
                        ])
                        .map_err(&err)?;
                }
            }
            // The square and, when given, the fibre boundary.
            let square_path = vec![
                (0.0, 0.0),
                (side, 0.0),
                (side, side),
                (0.0, side),
                (0.0, 0.0),
            ];
            chart
                .draw_series(std::iter::once(PathElement::new(
                    square_path,
                    ShapeStyle::from(&BLACK).stroke_width(2),
                )))
                .map_err(&err)?;
            if let Some(cell) = fibre {
                let [cx, cy] = cell.centre();
                let rf = cell.fibre_radius;
                let circle: Vec<(f64, f64)> = (0..=360)
                    .map(|m| {
                        let a = std::f64::consts::TAU * m as f64 / 360.0;
                        (cx + rf * a.cos(), cy + rf * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        circle,
                        ShapeStyle::from(&FIBRE_LINE).stroke_width(2),
                    )))
                    .map_err(&err)?;
            }
        }
        Ok(())
    })
}

/// One packing with its network and timings, for the report.
struct Sample {
    packing: Packing,
    network: Network,
    tessellation_seconds: f64,
}

fn sample(config: &crate::stages::packing::PackingConfig, side: f64) -> Result<Sample> {
    let packing = crate::stages::packing::pack(config, side)?;
    let start = std::time::Instant::now();
    let network = crate::stages::tessellation::tessellate(&packing)?;
    Ok(Sample {
        packing,
        network,
        tessellation_seconds: start.elapsed().as_secs_f64(),
    })
}

/// Markdown table of the ECD criteria and network statistics of the samples.
fn statistics_table(samples: &[(&str, &Sample)]) -> String {
    let mut s = String::from("| | ");
    s += &samples.iter().map(|x| x.0).collect::<Vec<_>>().join(" | ");
    s += " |\n|---|";
    s += &"---|".repeat(samples.len());
    s.push('\n');
    let mut row = |label: &str, f: &dyn Fn(&Sample) -> String| {
        let _ = writeln!(
            s,
            "| {label} | {} |",
            samples
                .iter()
                .map(|x| f(x.1))
                .collect::<Vec<_>>()
                .join(" | ")
        );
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
    s
}

/// The stage's files for the report: Fig. 1 for a 200-particle packing (as the paper's)
/// and for the case's packing (coloured by phase), the case packing as JSON and CSV, its
/// network as JSON, the bonds as CSV, VTK of particles, cells and bonds, and a Markdown
/// section with the ECD criteria and network statistics. `quick` changes nothing here:
/// the configuration already carries the quick particle count.
pub fn artifacts(
    config: &Setup,
    out: &Path,
    _quick: bool,
) -> Result<crate::core::method::Artifacts> {
    let side = config.cell.side;
    let fibre = config.cell();
    let mut files = Vec::new();

    let small_config = crate::stages::packing::PackingConfig {
        particles: 200,
        ..config.packing.clone()
    };
    let small = sample(&small_config, side)?;
    let small_png = out.join("fig1_packing_200.png");
    save_figure1(
        &small.network,
        None,
        &small_png,
        &format!(
            "Fig. 1 replica: {} disks, compacity {:.3}, clipped Voronoi cells (seed {})",
            small.packing.centres.len(),
            small.packing.stats.compacity,
            small_config.seed
        ),
    )?;
    files.push(small_png);

    let case = sample(&config.packing, side)?;
    let case_png = out.join("fig1_packing_case.png");
    save_figure1(
        &case.network,
        Some(&fibre),
        &case_png,
        &format!(
            "Case packing: {} disks, compacity {:.3}, bonds z = {:.2}; fibre R_f = {:.3} L",
            case.packing.centres.len(),
            case.packing.stats.compacity,
            case.network.stats.coordination,
            fibre.fibre_radius / side
        ),
    )?;
    files.push(case_png);
    let json = out.join("case_packing.json");
    write_packing_json(&case.packing, &json)?;
    files.push(json);
    let csv = out.join("case_packing.csv");
    write_packing_csv(&case.packing, &csv)?;
    files.push(csv);
    let network_json = out.join("case_network.json");
    write_network_json(&case.network, &network_json)?;
    files.push(network_json);
    let bonds = out.join("case_bonds.csv");
    write_atomic(&bonds, bonds_csv(&case.network).as_bytes())?;
    files.push(bonds);
    files.extend(write_network_vtk(&case.network, Some(&fibre), out, "case")?);

    let mut report = String::from("## Packing and tessellation (Equivalent Continuous Domain)\n\n");
    report += &statistics_table(&[("Fig. 1 example", &small), ("case packing", &case)]);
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
    Ok(crate::core::method::Artifacts { files, report })
}
