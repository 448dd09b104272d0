//! Output of packings and networks: JSON (serde), CSV, legacy VTK for ParaView, and the
//! PNG of the packing beside its Voronoi cells (the paper's Fig. 1).
//!
//! Lengths are written in metres. The phase of a particle is 1 when its centre lies in
//! the fibre of the given cell, 0 otherwise (0 everywhere when no fibre is given), the
//! rule of the DEM models.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::Network;
use crate::core::case::Cell;
use crate::core::error::{Error, Result};

use crate::core::io::{cell_type, write_atomic, Field, UnstructuredGrid};
use crate::stages::packing::Packing;

/// Phase of each centre: 1 in the fibre, 0 in the matrix or when `fibre` is `None`.
pub fn phases(centres: &[[f64; 2]], fibre: Option<&Cell>) -> Vec<f64> {
    centres
        .iter()
        .map(|p| match fibre {
            Some(cell) if cell.inclusion_at(p[0], p[1]) => 1.0,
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
