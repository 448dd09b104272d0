//! FE field output (legacy VTK for ParaView) and the report artifacts: the fields of one
//! case and the mesh-convergence table of the normalized values.

use std::path::{Path, PathBuf};

use super::problems::Solution;
use super::Mesh;

use crate::core::error::Result;
use crate::core::io::{cell_type, Field, UnstructuredGrid};

/// The VTK grid of one load case of `solution`: points, triangles, the phase, the nodal
/// temperature (K) or displacement (m), and per triangle the heat flux (W/m^2) or the
/// strain and stress (Pa) components.
pub fn grid(mesh: &Mesh, solution: &Solution, load: usize) -> UnstructuredGrid {
    let mut g = UnstructuredGrid {
        points: mesh.nodes.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        ..Default::default()
    };
    for t in &mesh.triangles {
        g.push_cell(cell_type::TRIANGLE, t.iter().map(|&k| k as usize).collect());
    }
    g.cell_data.push((
        "phase".into(),
        Field::Scalar(mesh.phase.iter().map(|&p| p as f64).collect()),
    ));
    let Some(f) = solution.fields.get(load) else {
        return g;
    };
    match &f.cell_stress {
        None => {
            g.point_data
                .push(("temperature".into(), Field::Scalar(f.nodal.clone())));
            g.cell_data
                .push(("heat_flux".into(), Field::Vector(f.cell.clone())));
        }
        Some(stress) => {
            let u = f.nodal.chunks(2).map(|c| [c[0], c[1], 0.0]).collect();
            g.point_data.push(("displacement".into(), Field::Vector(u)));
            for (r, name) in ["strain_xx", "strain_yy", "shear_strain_xy"]
                .iter()
                .enumerate()
            {
                g.cell_data.push((
                    name.to_string(),
                    Field::Scalar(f.cell.iter().map(|s| s[r]).collect()),
                ));
            }
            for (r, name) in ["stress_xx", "stress_yy", "stress_xy"].iter().enumerate() {
                g.cell_data.push((
                    name.to_string(),
                    Field::Scalar(stress.iter().map(|s| s[r]).collect()),
                ));
            }
        }
    }
    g
}

/// Writes every load case of `solution` as `<stem>_<label>.vtk` in `dir`.
pub fn write_vtk(dir: &Path, stem: &str, mesh: &Mesh, solution: &Solution) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for (k, f) in solution.fields.iter().enumerate() {
        let path = dir.join(format!("{stem}_{}.vtk", f.label));
        grid(mesh, solution, k).write(&path, &format!("demhom fem {stem} {}", f.label))?;
        files.push(path);
    }
    Ok(files)
}
