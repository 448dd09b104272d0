//! VTK output of a solved lattice (legacy VTK for ParaView).

use std::path::Path;

use super::ElasticSolution;
use crate::core::error::Result;
use crate::core::io::{cell_type, Field, UnstructuredGrid};
use crate::stages::tessellation::Network;

/// Writes the Voronoi cells of a solved lattice with cell data: displacement (m),
/// rotation (rad), Love-Weber stress s_xx, s_yy, s_xy and von Mises (Pa), phase (1 fibre).
pub fn write_vtk(sol: &ElasticSolution, path: &Path) -> Result<()> {
    write_vtk_cells(sol, None, path)
}

pub fn write_vtk_cells(
    sol: &ElasticSolution,
    network: Option<&Network>,
    path: &Path,
) -> Result<()> {
    let l = &sol.lattice;
    let stress = sol.stress();
    let mut grid = UnstructuredGrid::default();
    for k in 0..l.len() {
        // Cells as polygons when the network is known, else the particle centres.
        match network.map(|n| &n.cells[k].polygon) {
            Some(poly) if poly.len() >= 3 => {
                let start = grid.points.len();
                grid.points.extend(poly.iter().map(|p| [p[0], p[1], 0.0]));
                grid.push_cell(cell_type::POLYGON, (start..start + poly.len()).collect());
            }
            _ => {
                grid.points.push([l.centres[k][0], l.centres[k][1], 0.0]);
                grid.push_cell(cell_type::VERTEX, vec![grid.points.len() - 1]);
            }
        }
    }
    let u = &sol.u;
    grid.cell_data.push((
        "displacement".into(),
        Field::Vector(
            (0..l.len())
                .map(|k| [u[3 * k], u[3 * k + 1], 0.0])
                .collect(),
        ),
    ));
    grid.cell_data.push((
        "rotation".into(),
        Field::Scalar((0..l.len()).map(|k| u[3 * k + 2]).collect()),
    ));
    for (c, name) in ["stress_xx", "stress_yy", "stress_xy"].iter().enumerate() {
        grid.cell_data.push((
            name.to_string(),
            Field::Scalar(stress.iter().map(|s| s[c]).collect()),
        ));
    }
    grid.cell_data.push((
        "von_mises".into(),
        Field::Scalar(
            stress
                .iter()
                .map(|s| (s[0] * s[0] - s[0] * s[1] + s[1] * s[1] + 3.0 * s[2] * s[2]).sqrt())
                .collect(),
        ),
    ));
    grid.cell_data.push((
        "phase".into(),
        Field::Scalar(l.in_fibre.iter().map(|&f| f as u8 as f64).collect()),
    ));
    grid.write(path, "demhom DEM beam lattice")
}
