//! Output of packings and networks: JSON (serde), CSV, legacy VTK for ParaView, and the
//! PNG of the packing beside its Voronoi cells (the paper's Fig. 1).
//!
//! Lengths are written in metres. The phase of a particle is 1 when its centre lies in
//! the fibre of the given cell, 0 otherwise (0 everywhere when no fibre is given), the
//! rule of the DEM models (SPEC 2.3).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::Network;
use crate::case::Cell;
use crate::error::{Error, Result};
use crate::io::{cell_type, write_atomic, Field, UnstructuredGrid};
use crate::packing::Packing;
use crate::plot::{plot_err, save_png};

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

/// The stage's artifacts (filled in once the packing lands).
pub fn artifacts(
    _config: &crate::config::Config,
    _out: &Path,
    _quick: bool,
) -> Result<crate::method::Artifacts> {
    Ok(crate::method::Artifacts::default())
}
