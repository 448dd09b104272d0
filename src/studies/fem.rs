//! The FE study: the fields of one case (VTK) and the mesh-convergence table of the
//! normalized values.

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use super::Setup;
use crate::core::case::{Problem, TopEdge};
use crate::core::error::Result;
use crate::core::method::{Artifacts, Method};
use crate::stages::fem::output::write_vtk;
use crate::stages::fem::{physics_of, Diagonal, FemMethod, MeshKind};

/// One row of the mesh-convergence study.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceRow {
    pub n: usize,
    pub mesh: MeshKind,
    pub method: &'static str,
    pub problem: &'static str,
    pub contrast: f64,
    /// The normalized value (lambda*, E* or G*).
    pub value: f64,
    pub dofs: usize,
}

/// Normalized values of `problems` x `contrasts` for both FE methods on the meshes `ns`.
pub fn convergence(
    config: &Setup,
    ns: &[usize],
    kind: MeshKind,
    problems: &[Problem],
    contrasts: &[f64],
) -> Result<Vec<ConvergenceRow>> {
    let mut rows = Vec::new();
    for &n in ns {
        for periodic in [false, true] {
            let mut method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
            method.config.mesh_n = n;
            method.config.mesh = kind;
            if method.config.diagonal == Diagonal::Mirrored && n % 2 == 1 {
                continue;
            }
            let mesh = Arc::new(method.mesh(&config.cell())?);
            for problem in problems {
                if !method.supports(problem) {
                    continue;
                }
                let first = config.case(*problem, contrasts[0])?;
                let prepared = method.prepare(mesh.clone(), &first)?;
                for &c in contrasts {
                    let case = config.case(*problem, c)?;
                    let sol = prepared.solve(&physics_of(&case))?;
                    let eff = method.effective(&case, &mesh, &sol)?;
                    let property = problem.properties()[0];
                    rows.push(ConvergenceRow {
                        n,
                        mesh: kind,
                        method: method.row(),
                        problem: problem.name(),
                        contrast: c,
                        value: eff.get(property).unwrap_or(f64::NAN),
                        dofs: sol.dofs,
                    });
                }
            }
        }
    }
    Ok(rows)
}

/// The report artifacts: VTK fields of the thermal and tensile tests at c = 10 (FEM) and
/// of the periodic thermal problem, and the mesh-convergence table (CSV + Markdown) of the
/// normalized conductivity and Young modulus at c = 0.01 and 100, structured and fitted.
pub fn artifacts(config: &Setup, out: &Path, quick: bool) -> Result<Artifacts> {
    let mut files = Vec::new();
    let mut report = String::new();
    let vtk_n = if quick {
        config.fem.vtk_mesh_n.min(50)
    } else {
        config.fem.vtk_mesh_n
    };
    for (periodic, problem) in [
        (false, Problem::Thermal),
        (
            false,
            Problem::Tension {
                top: TopEdge::Plane,
            },
        ),
        (true, Problem::Thermal),
    ] {
        let mut method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
        method.config.mesh_n = vtk_n - vtk_n % 2;
        let case = config.case(problem, 10.0)?;
        let (mesh, sol) = method.solve_fields(&case)?;
        let stem = format!("fem_{}_{}_c10", method.id(), problem.name());
        files.extend(write_vtk(out, &stem, &mesh, &sol)?);
    }
    let ns: Vec<usize> = if quick {
        vec![20, 40, config.fem.mesh_n.min(100)]
    } else {
        vec![50, 100, 200, 400, config.fem.mesh_n]
    };
    let mut rows = Vec::new();
    for kind in [MeshKind::Structured, MeshKind::Fitted] {
        rows.extend(convergence(
            config,
            &ns,
            kind,
            &[
                Problem::Thermal,
                Problem::Tension {
                    top: TopEdge::Plane,
                },
            ],
            &[0.01, 100.0],
        )?);
    }
    let mut csv = String::from("n,mesh,method,problem,contrast,value,dofs\n");
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{:?},{},{},{},{:.7},{}",
            r.n, r.mesh, r.method, r.problem, r.contrast, r.value, r.dofs
        );
    }
    let csv_path = out.join("fem_convergence.csv");
    crate::core::io::write_atomic(&csv_path, csv.to_lowercase().as_bytes())?;
    files.push(csv_path);
    let _ = writeln!(report, "## Finite elements: mesh convergence\n");
    let _ = writeln!(
        report,
        "Normalized values of the FEM (DEM-style boundary conditions) and 2SFEM (periodic) rows \
         against the mesh size n (2 n^2 P1 triangles), structured mesh (phase by centroid) \
         and fitted mesh (nodes moved onto the fibre boundary). `perrins` is the exact \
         square-array conductivity. Full table: `fem_convergence.csv`; fields: `fem_*.vtk`.\n"
    );
    let _ = writeln!(
        report,
        "| mesh | method | problem | c | {} |",
        ns.iter()
            .map(|n| format!("n={n}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    let _ = writeln!(report, "|---|---|---|---|{}", "---|".repeat(ns.len()));
    let mut keys: Vec<(MeshKind, &str, &str, u64)> = Vec::new();
    for r in &rows {
        let key = (r.mesh, r.method, r.problem, r.contrast.to_bits());
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    for (kind, method, problem, c) in keys {
        let c = f64::from_bits(c);
        let cells: Vec<String> = ns
            .iter()
            .map(|&n| {
                rows.iter()
                    .find(|r| {
                        r.n == n
                            && r.mesh == kind
                            && r.method == method
                            && r.problem == problem
                            && r.contrast == c
                    })
                    .map(|r| format!("{:.5}", r.value))
                    .unwrap_or_else(|| "-".into())
            })
            .collect();
        let _ = writeln!(
            report,
            "| {kind:?} | {method} | {problem} | {c} | {} |",
            cells.join(" | ")
        );
    }
    let f = config.cell().fraction();
    let _ = writeln!(
        report,
        "\nPerrins (exact square array): c = 0.01: {:.5}, c = 100: {:.5}.\n",
        crate::stages::analytic::perrins_conductivity(0.01, f),
        crate::stages::analytic::perrins_conductivity(100.0, f)
    );
    Ok(Artifacts { files, report })
}
