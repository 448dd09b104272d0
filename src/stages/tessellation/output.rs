//! Output of packings and networks: JSON (serde), CSV, legacy VTK for ParaView, and the
//! PNG of the packing beside its Voronoi cells (the paper's Fig. 1).
//!
//! Lengths are written in metres. The phase of a particle is 1 when its centre lies in
//! the fibre of the given cell, 0 otherwise (0 everywhere when no fibre is given), the
//! rule of the DEM models.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Network;
use crate::core::case::Cell;
use crate::core::error::{Error, Result};
use crate::core::geometry::symmetric_eigenvalues;
use crate::core::io::{cell_type, write_atomic, Field, UnstructuredGrid};
use crate::report::plot::{plot_err, save_png};
use crate::stages::packing::Packing;

/// Phase of each centre: 1 in the fibre, 0 in the matrix or when `fibre` is `None`.
pub fn phases(centres: &[[f64; 2]], fibre: Option<&Cell>) -> Vec<f64> {
    centres
        .iter()
        .map(|p| match fibre {
            Some(cell) if cell.in_fibre(p[0], p[1]) => 1.0,
            _ => 0.0,
        })
        .collect()
}

fn to_json<T: serde::Serialize>(value: &T, what: &str) -> Result<String> {
    serde_json::to_string(value).map_err(|e| Error::numerical(format!("serializing {what}: {e}")))
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Writes the packing (side, centres, radii, statistics) as JSON.
pub fn write_packing_json(packing: &Packing, path: &Path) -> Result<()> {
    write_atomic(path, to_json(packing, "packing")?.as_bytes())
}

/// Reads a packing written by [`write_packing_json`] and checks it
/// ([`super::validate_packing`]).
pub fn read_packing_json(path: &Path) -> Result<Packing> {
    let packing: Packing = serde_json::from_str(&read_text(path)?)
        .map_err(|e| Error::invalid(format!("{}: not a packing JSON file: {e}", path.display())))?;
    super::validate_packing(&packing)?;
    Ok(packing)
}

/// Writes the network (centres, radii, cells, bonds, statistics) as JSON.
pub fn write_network_json(network: &Network, path: &Path) -> Result<()> {
    write_atomic(path, to_json(network, "network")?.as_bytes())
}

/// Reads a network written by [`write_network_json`].
pub fn read_network_json(path: &Path) -> Result<Network> {
    let network: Network = serde_json::from_str(&read_text(path)?)
        .map_err(|e| Error::invalid(format!("{}: not a network JSON file: {e}", path.display())))?;
    if network.cells.len() != network.centres.len() || network.radii.len() != network.centres.len()
    {
        return Err(Error::invalid(format!(
            "{}: network has {} centres, {} radii, {} cells",
            path.display(),
            network.centres.len(),
            network.radii.len(),
            network.cells.len()
        )));
    }
    Ok(network)
}

/// Writes a packing to `path` in the format its extension names: `.json` (the packing
/// with its statistics), `.csv` (x, y, r) or `.vtk` (particles with radius and phase).
/// For `demhom pack --out FILE`.
pub fn write_packing_file(packing: &Packing, path: &Path, fibre: Option<&Cell>) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => write_packing_json(packing, path),
        Some("csv") => write_packing_csv(packing, path),
        Some("vtk") => particles_grid(&packing.centres, &packing.radii, fibre)
            .write(path, "demhom particles (radius m, phase)"),
        _ => Err(Error::invalid(format!(
            "{}: packing output must end in .json, .csv or .vtk",
            path.display()
        ))),
    }
}

/// The json line of `demhom pack`: [`crate::stages::packing::json_line`] plus
/// `coordination_delaunay` (bonds after Delaunay densification, 2 B / N) and the other
/// network counts of `network` (the tessellation of the same packing).
pub fn pack_json_line(packing: &Packing, network: &Network) -> serde_json::Value {
    let mut line = crate::stages::packing::json_line(packing);
    if let Some(map) = line.as_object_mut() {
        let s = &network.stats;
        map.insert("coordination_delaunay".into(), s.coordination.into());
        map.insert("bonds".into(), s.bonds.into());
        map.insert(
            "contacts_not_delaunay".into(),
            s.contacts_not_delaunay.into(),
        );
        map.insert("dropped_slivers".into(), s.dropped_edges.into());
    }
    line
}

/// CSV text with header `x,y,r` (m), one disk a line, shortest round-trip decimals.
pub fn packing_csv(centres: &[[f64; 2]], radii: &[f64]) -> String {
    let mut s = String::from("x,y,r\n");
    for (p, r) in centres.iter().zip(radii) {
        let _ = writeln!(s, "{},{},{}", p[0], p[1], r);
    }
    s
}

/// Writes [`packing_csv`] of the packing.
pub fn write_packing_csv(packing: &Packing, path: &Path) -> Result<()> {
    write_atomic(
        path,
        packing_csv(&packing.centres, &packing.radii).as_bytes(),
    )
}

/// CSV of the bonds: `i,j,distance,nx,ny,face_length,contact` (m; contact 0 or 1).
pub fn bonds_csv(network: &Network) -> String {
    let mut s = String::from("i,j,distance,nx,ny,face_length,contact\n");
    for b in &network.bonds {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            b.i,
            b.j,
            b.distance,
            b.normal[0],
            b.normal[1],
            b.face_length,
            u8::from(b.contact)
        );
    }
    s
}

/// Particles as VTK vertices with point data `radius` (m) and `phase`. In ParaView: a
/// Glyph filter (sphere), scale by `radius`, scale factor 2.
pub fn particles_grid(
    centres: &[[f64; 2]],
    radii: &[f64],
    fibre: Option<&Cell>,
) -> UnstructuredGrid {
    let mut grid = UnstructuredGrid {
        points: centres.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        ..UnstructuredGrid::default()
    };
    for k in 0..centres.len() {
        grid.push_cell(cell_type::VERTEX, vec![k]);
    }
    grid.point_data = vec![
        ("radius".into(), Field::Scalar(radii.to_vec())),
        ("phase".into(), Field::Scalar(phases(centres, fibre))),
    ];
    grid
}

/// Voronoi cells as VTK polygons with cell data `particle`, `area` (m^2), `phase`,
/// `radius` (m), `bonds` (bonds of the particle), `wall_length` (m, 0 for inner cells).
pub fn cells_grid(network: &Network, fibre: Option<&Cell>) -> UnstructuredGrid {
    let mut grid = UnstructuredGrid::default();
    for cell in &network.cells {
        let start = grid.points.len();
        grid.points
            .extend(cell.polygon.iter().map(|v| [v[0], v[1], 0.0]));
        grid.push_cell(
            cell_type::POLYGON,
            (start..start + cell.polygon.len()).collect(),
        );
    }
    let mut bonds = vec![0.0; network.len()];
    for b in &network.bonds {
        bonds[b.i] += 1.0;
        bonds[b.j] += 1.0;
    }
    let n = network.len();
    grid.cell_data = vec![
        (
            "particle".into(),
            Field::Scalar((0..n).map(|k| k as f64).collect()),
        ),
        (
            "area".into(),
            Field::Scalar(network.cells.iter().map(|c| c.area).collect()),
        ),
        (
            "phase".into(),
            Field::Scalar(phases(&network.centres, fibre)),
        ),
        ("radius".into(), Field::Scalar(network.radii.clone())),
        ("bonds".into(), Field::Scalar(bonds)),
        (
            "wall_length".into(),
            Field::Scalar(
                network
                    .cells
                    .iter()
                    .map(|c| c.walls.iter().map(|w| w.length).sum())
                    .collect(),
            ),
        ),
    ];
    grid
}

/// Bonds as VTK lines between the centres, cell data `contact` (0/1), `face_length` (m),
/// `distance` (m), `cross_phase` (1 when the two ends are in different phases).
pub fn bonds_grid(network: &Network, fibre: Option<&Cell>) -> UnstructuredGrid {
    let mut grid = UnstructuredGrid {
        points: network.centres.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        ..UnstructuredGrid::default()
    };
    for b in &network.bonds {
        grid.push_cell(cell_type::LINE, vec![b.i, b.j]);
    }
    let phase = phases(&network.centres, fibre);
    let field =
        |f: &dyn Fn(&super::Bond) -> f64| Field::Scalar(network.bonds.iter().map(f).collect());
    grid.cell_data = vec![
        ("contact".into(), field(&|b| f64::from(u8::from(b.contact)))),
        ("face_length".into(), field(&|b| b.face_length)),
        ("distance".into(), field(&|b| b.distance)),
        (
            "cross_phase".into(),
            field(&|b| f64::from(u8::from(phase[b.i] != phase[b.j]))),
        ),
    ];
    grid.point_data = vec![("phase".into(), Field::Scalar(phase))];
    grid
}

/// Writes `<stem>_particles.vtk`, `<stem>_cells.vtk` and `<stem>_bonds.vtk` in `dir`.
pub fn write_network_vtk(
    network: &Network,
    fibre: Option<&Cell>,
    dir: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>> {
    let files = [
        (
            format!("{stem}_particles.vtk"),
            particles_grid(&network.centres, &network.radii, fibre),
            "demhom particles (radius m, phase)",
        ),
        (
            format!("{stem}_cells.vtk"),
            cells_grid(network, fibre),
            "demhom clipped Voronoi cells",
        ),
        (
            format!("{stem}_bonds.vtk"),
            bonds_grid(network, fibre),
            "demhom bonds of the densified network",
        ),
    ];
    let mut written = Vec::new();
    for (name, grid, title) in files {
        let path = dir.join(name);
        grid.write(&path, title)?;
        written.push(path);
    }
    Ok(written)
}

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
    let network = super::tessellate(&packing)?;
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
    config: &crate::app::config::Config,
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
