//! The FE study: the fields of one case (VTK), the mesh-convergence table of the
//! normalized values, and the convergence of the conforming P1 and P2 elements on the
//! single-fibre cell against the exact square-array conductivity.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use crate::core::table::{Entry, Format, Table};
use std::fmt::Write as _;
use std::sync::Arc;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Problem, TopEdge};
use crate::core::choice::Choice;
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::method::Method;
use crate::core::results::CaseRecord;
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::fem::assembly::Physics;
use crate::stages::fem::conforming::conforming_mesh;
use crate::stages::fem::output::write_vtk;
use crate::stages::fem::p2::{ElementKind, LagrangeMesh};
use crate::stages::fem::problems::{Bvp, Outcome, Temperatures};
use crate::stages::fem::unstructured::UnstructuredProblem;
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

/// One sweep of the convergence study: a mesh, a method and a problem over the contrasts.
#[derive(Debug, Clone, Copy)]
struct Job {
    n: usize,
    kind: MeshKind,
    periodic: bool,
    problem: Problem,
}

/// Normalized values of `problems` x `contrasts` for both FE methods on the meshes `ns`
/// of `kind`. A value the run's case records already hold (same mesh size and kind,
/// and otherwise the run's FE settings) is taken from `results`; the other sweeps run in
/// parallel, each with one mesh and one symbolic factorization.
pub fn convergence(
    setup: &Setup,
    context: &Arc<RunContext>,
    results: &[CaseRecord],
    ns: &[usize],
    kinds: &[MeshKind],
    problems: &[Problem],
    contrasts: &[f64],
) -> Result<Vec<ConvergenceRow>> {
    let mut jobs = Vec::new();
    for &kind in kinds {
        for &n in ns {
            for periodic in [false, true] {
                for &problem in problems {
                    jobs.push(Job {
                        n,
                        kind,
                        periodic,
                        problem,
                    });
                }
            }
        }
    }
    let sweeps: Vec<Vec<ConvergenceRow>> = jobs
        .par_iter()
        .map(|job| sweep(setup, context, results, *job, contrasts))
        .collect::<Result<_>>()?;
    Ok(sweeps.into_iter().flatten().collect())
}

fn sweep(
    setup: &Setup,
    context: &Arc<RunContext>,
    results: &[CaseRecord],
    job: Job,
    contrasts: &[f64],
) -> Result<Vec<ConvergenceRow>> {
    let mut method = FemMethod::new(setup.fem.clone(), job.periodic, &setup.homogeneous_test)
        .in_context(context);
    method.config.mesh_n = job.n;
    method.config.mesh = job.kind;
    // The ladder is over n of the P1 node-grid meshes, whatever the element, size or
    // refinement check of the run.
    method.config.element = crate::stages::fem::ElementKind::P1;
    method.config.mesh_size = None;
    method.config.refine_check = false;
    if !method.supports(&job.problem)
        || (method.config.diagonal == Diagonal::Mirrored && job.n % 2 == 1)
    {
        return Ok(Vec::new());
    }
    let property = job.problem.properties()[0];
    let row = |c: f64, value: f64, dofs: usize| ConvergenceRow {
        n: job.n,
        mesh: job.kind,
        method: method.row(),
        problem: job.problem.name(),
        contrast: c,
        value,
        dofs,
    };
    // The run's own FE cases, when this sweep is theirs.
    if method.config == setup.fem {
        let stored: Option<Vec<ConvergenceRow>> = contrasts
            .iter()
            .map(|&c| {
                let record = crate::core::results::find(results, method.id(), job.problem, c)?;
                Some(row(c, record.value(property)?, record.info.dofs?))
            })
            .collect();
        if let Some(rows) = stored {
            return Ok(rows);
        }
        // Otherwise through the run context, where the cases of the run find them (or
        // have left them): each solve is done once per run.
        return contrasts
            .iter()
            .map(|&c| {
                let eff = method.solve(&setup.case(job.problem, c)?)?;
                let value = eff.get(property).ok_or_else(|| {
                    crate::core::error::Error::numerical(format!(
                        "FE convergence: no {} in the answer",
                        property.name()
                    ))
                })?;
                Ok(row(c, value, eff.info.dofs.unwrap_or(0)))
            })
            .collect();
    }
    let mesh = Arc::new(method.mesh(&setup.cell())?);
    let first = setup.case(job.problem, contrasts[0])?;
    let prepared = method.prepare(mesh.clone(), &first)?;
    contrasts
        .iter()
        .map(|&c| {
            let case = setup.case(job.problem, c)?;
            let sol = prepared.solve(&physics_of(&case))?;
            let eff = method.effective(&case, &mesh, &sol)?;
            let value = eff.get(property).ok_or_else(|| {
                crate::core::error::Error::numerical(format!(
                    "FE convergence: no {} in the answer",
                    property.name()
                ))
            })?;
            Ok(row(c, value, sol.dofs))
        })
        .collect()
}

/// The mesh sizes of the convergence study.
fn ladder(setup: &Setup, quick: bool) -> Vec<usize> {
    if quick {
        vec![20, 40, setup.fem.mesh_n.min(100)]
    } else {
        vec![50, 100, 200, 400, setup.fem.mesh_n]
    }
}

/// Element sizes of the conforming-mesh convergence table, as fractions of the cell side.
fn conforming_sizes(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.1, 0.05]
    } else {
        vec![0.1, 0.05, 0.025, 0.0125]
    }
}

/// The contrasts of the convergence tables.
const CONTRASTS: [f64; 2] = [0.01, 100.0];

/// One level of the conforming-mesh convergence: element, contrast, element size
/// (fraction of the cell side), unknowns and the periodic lambda_yy / lambda_m.
struct ConformingRow {
    element: ElementKind,
    contrast: f64,
    h: f64,
    dofs: usize,
    value: f64,
}

/// The periodic conductivity of the single-fibre cell on the conforming mesh (the
/// fibre boundary as mesh edges, P2 elements curved onto it) at each element size, P1
/// and P2, c = 0.01 and 100. One mesh and factorization per element and size.
fn conforming_convergence(setup: &Setup, sizes: &[f64]) -> Result<Vec<ConformingRow>> {
    let geometry = setup.cell.geometry.clone();
    let side = setup.cell.lx();
    let temperatures = Temperatures {
        bottom: setup.homogeneous_test.t_bottom,
        top: setup.homogeneous_test.t_top,
    };
    let mut jobs = Vec::new();
    for element in [ElementKind::P1, ElementKind::P2] {
        for &h in sizes {
            jobs.push((element, h));
        }
    }
    let levels: Vec<Vec<ConformingRow>> = jobs
        .par_iter()
        .map(|&(element, h)| {
            let (tri, _) = conforming_mesh(&geometry, h * side)?;
            let mesh = Arc::new(LagrangeMesh::new(&tri, element)?);
            let problem = UnstructuredProblem::new(mesh, Bvp::PeriodicThermal, temperatures, 1.0)?;
            CONTRASTS
                .iter()
                .map(|&c| {
                    let s = problem.solve(&Physics::Conduction(vec![1.0, c]))?;
                    match s.outcome {
                        Outcome::ConductivityTensor(k) => Ok(ConformingRow {
                            element,
                            contrast: c,
                            h,
                            dofs: s.dofs,
                            value: k[1][1],
                        }),
                        other => Err(crate::core::error::Error::numerical(format!(
                            "FE conforming convergence: unexpected answer {other:?}"
                        ))),
                    }
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    Ok(levels.into_iter().flatten().collect())
}

/// Least-squares slope of log(error) against log(h) over the points with an error
/// above `floor`; `None` with fewer than two such points.
fn fitted_rate(points: &[(f64, f64)], floor: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(_, e)| *e > floor)
        .map(|(h, e)| (h.ln(), e.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    Some(sxy / sxx)
}

/// What the study depends on: the cell, the phases, the FE settings and the profile.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({
        "conforming_sizes": conforming_sizes(quick),
        "cell": setup.cell,
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "temperatures": [setup.homogeneous_test.t_bottom, setup.homogeneous_test.t_top],
        "fem": setup.fem,
        "ladder": ladder(setup, quick),
        "quick": quick,
    })
}

/// VTK fields of the thermal and tensile tests at c = 10 (FEM) and of the periodic
/// thermal problem, and the mesh-convergence table (CSV + Markdown) of the normalized
/// conductivity and Young modulus at c = 0.01 and 100, structured and fitted.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let config = input.setup;
    let mut output = StudyOutput::default();
    let mut report = String::new();
    let vtk_n = if input.quick {
        config.fem.vtk_mesh_n.min(50)
    } else {
        config.fem.vtk_mesh_n
    };
    let fields = [
        (false, Problem::Thermal),
        (
            false,
            Problem::Tension {
                top: TopEdge::Plane,
            },
        ),
        (true, Problem::Thermal),
    ];
    let written: Vec<Vec<std::path::PathBuf>> = fields
        .par_iter()
        .map(|&(periodic, problem)| {
            let mut method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
            method.config.mesh_n = vtk_n - vtk_n % 2;
            // Field files are written on the P1 node-grid meshes (structured or fitted);
            // a conforming or P2 run gets the structured P1 fields.
            if method.config.mesh == MeshKind::Conforming {
                method.config.mesh = MeshKind::Structured;
            }
            method.config.element = crate::stages::fem::ElementKind::P1;
            method.config.mesh_size = None;
            method.config.refine_check = false;
            let case = config.case(problem, 10.0)?;
            let (mesh, sol) = method.solve_fields(&case)?;
            let stem = format!("fem_{}_{}_c10", method.id(), problem.name());
            write_vtk(input.out, &stem, &mesh, &sol)
        })
        .collect::<Result<_>>()?;
    output.add_paths(written.into_iter().flatten());
    let ns = ladder(config, input.quick);
    let rows = convergence(
        config,
        input.context,
        input.results,
        &ns,
        &[MeshKind::Structured, MeshKind::Fitted],
        &[
            Problem::Thermal,
            Problem::Tension {
                top: TopEdge::Plane,
            },
        ],
        &[0.01, 100.0],
    )?;
    let mut csv = String::from("n,mesh,method,problem,contrast,value,dofs\n");
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{:?},{},{},{},{:.7},{}",
            r.n, r.mesh, r.method, r.problem, r.contrast, r.value, r.dofs
        );
    }
    output.write(input, "fem_convergence.csv", csv.to_lowercase().as_bytes())?;
    let _ = writeln!(report, "## Finite elements: mesh convergence\n");
    let _ = writeln!(
        report,
        "Normalized values of the FEM (DEM-style boundary conditions) and 2SFEM (periodic) rows \
         against the mesh size n (2 n^2 P1 triangles), structured mesh (phase by centroid) \
         and fitted mesh (nodes moved onto the fibre boundary). `perrins` is the exact \
         square-array conductivity. Full table: `fem_convergence.csv`; fields: `fem_*.vtk`.\n"
    );
    let mut headers: Vec<String> = ["mesh", "method", "problem", "c"].map(String::from).into();
    headers.extend(ns.iter().map(|n| format!("n={n}")));
    let mut table = Table::new("fem_convergence", headers);
    let mut keys: Vec<(MeshKind, &str, &str, u64)> = Vec::new();
    for r in &rows {
        let key = (r.mesh, r.method, r.problem, r.contrast.to_bits());
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    for (kind, method, problem, c) in keys {
        let c = f64::from_bits(c);
        let cells: Vec<Entry> = ns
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
                    .map(|r| Entry::number(r.value, Format::Fixed(5)))
                    .unwrap_or_else(|| Entry::text("-"))
            })
            .collect();
        let mut row = vec![
            Entry::text(format!("{kind:?}")),
            Entry::text(method),
            Entry::text(problem),
            Entry::number(c, Format::Plain),
        ];
        row.extend(cells);
        table.push(row);
    }
    report.push_str(&output.table(table));
    let f = config.cell().fraction();
    let _ = writeln!(
        report,
        "\nPerrins (exact square array): c = 0.01: {:.5}, c = 100: {:.5}.\n",
        crate::stages::analytic::perrins_conductivity(0.01, f),
        crate::stages::analytic::perrins_conductivity(100.0, f)
    );
    conforming_section(input, &mut output, &mut report)?;
    output.report = report;
    Ok(output)
}

/// The conforming P1 / P2 convergence table (square array and single fibre only, whose
/// exact conductivity is the Rayleigh multipole solution): `fem_conforming_convergence.csv`
/// and a Markdown table with unknowns, relative error and the fitted rate in h.
fn conforming_section(
    input: &StudyInput<'_>,
    output: &mut StudyOutput,
    report: &mut String,
) -> Result<()> {
    let setup = input.setup;
    if !setup.cell.is_square_array() {
        return Ok(());
    }
    let f = setup.cell.fraction();
    let sizes = conforming_sizes(input.quick);
    let rows = conforming_convergence(setup, &sizes)?;
    let exact = |c: f64| -> Result<f64> {
        Ok(rayleigh_conductivity(Lattice::Square, f, c)?.conductivity())
    };
    let mut csv =
        String::from("element,contrast,h_over_l,dofs,conductivity,exact,relative_error\n");
    for r in &rows {
        let e = exact(r.contrast)?;
        let _ = writeln!(
            csv,
            "{},{},{},{},{:.12},{:.12},{:.4e}",
            r.element.choice_name(),
            r.contrast,
            r.h,
            r.dofs,
            r.value,
            e,
            r.value / e - 1.0
        );
    }
    output.write(input, "fem_conforming_convergence.csv", csv.as_bytes())?;
    let _ = writeln!(
        report,
        "### Conforming mesh, P1 and P2: convergence to the exact conductivity\n\n\
         Periodic conductivity lambda_yy / lambda_m of the cell on the conforming mesh (the \
         fibre boundary as mesh edges; P2 elements curved onto it) at element sizes h = \
         {} L, against the exact square-array value (Rayleigh multipole solution): \
         unknowns, relative error, and the least-squares rate of log|error| in log h over \
         the levels with |error| > 1e-10. Data: `fem_conforming_convergence.csv`.\n",
        sizes
            .iter()
            .map(|h| h.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut headers: Vec<String> = ["element", "c", "exact"].map(String::from).into();
    headers.extend(sizes.iter().map(|h| format!("h = {h} L (unknowns, error)")));
    headers.push("rate".into());
    let mut table = Table::new("fem_conforming_convergence", headers);
    for element in [ElementKind::P1, ElementKind::P2] {
        for c in CONTRASTS {
            let e = exact(c)?;
            let mine: Vec<&ConformingRow> = rows
                .iter()
                .filter(|r| r.element == element && r.contrast == c)
                .collect();
            let cells: Vec<Entry> = sizes
                .iter()
                .map(|&h| {
                    mine.iter()
                        .find(|r| r.h == h)
                        .map_or(Entry::text("-"), |r| {
                            Entry::text(format!("{}, {:+.2e}", r.dofs, r.value / e - 1.0))
                        })
                })
                .collect();
            let points: Vec<(f64, f64)> = mine
                .iter()
                .map(|r| (r.h, (r.value / e - 1.0).abs()))
                .collect();
            let mut row = vec![
                Entry::text(element.choice_name()),
                Entry::number(c, Format::Plain),
                Entry::number(e, Format::Fixed(8)),
            ];
            row.extend(cells);
            row.push(
                fitted_rate(&points, 1e-10)
                    .map_or(Entry::text("-"), |r| Entry::number(r, Format::Fixed(2))),
            );
            table.push(row);
        }
    }
    report.push_str(&output.table(table));
    report.push('\n');
    Ok(())
}
