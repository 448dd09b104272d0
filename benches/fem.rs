//! FE benchmark: pattern + symbolic, assembly, numeric factorization and solve times and
//! peak memory versus the mesh size n, for the thermal and elastic DEM-style tests and the
//! periodic problems, and the convergence of the normalized values with n.
//!
//! `cargo bench --bench fem -- [max_n] [thermal|elastic|all] [nd|amd] [auto|simplicial]`
//! (default 1000, all, nd (nested dissection), auto (faer's supernodal/simplicial choice)).
//! Peak memory is the process VmHWM, reset before each case through /proc/self/clear_refs.

use std::sync::Arc;
use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::{Problem, TopEdge};
use demhom::stages::fem::ordering::FillOrdering;
use demhom::stages::fem::problems::{Bvp, Prepared, Temperatures};
use demhom::stages::fem::solver::SupernodalThreshold;
use demhom::stages::fem::{physics_of, Diagonal, Mesh, MeshKind};

fn peak_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let max_n: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let which = args.get(1).cloned().unwrap_or_else(|| "all".into());
    let ordering = match args.get(2).map(String::as_str) {
        Some("amd") => FillOrdering::Amd,
        _ => FillOrdering::NestedDissection,
    };
    let simplicial = args.get(3).map(String::as_str) == Some("simplicial");
    let config = Config::default();
    let cell = config.cell().unwrap();
    let temps = Temperatures {
        bottom: config.homogeneous_test.t_bottom,
        top: config.homogeneous_test.t_top,
    };
    let ns: Vec<usize> = [100, 200, 400, 700, 1000]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    let mut problems: Vec<(&str, Bvp, Problem)> = Vec::new();
    if which == "all" || which == "thermal" {
        problems.push(("thermal FEM", Bvp::Thermal, Problem::Thermal));
        problems.push(("thermal 2SFEM", Bvp::PeriodicThermal, Problem::Thermal));
    }
    if which == "all" || which == "elastic" {
        let plane = Problem::Tension {
            top: TopEdge::Plane,
        };
        problems.push(("tension FEM", Bvp::Tension(TopEdge::Plane), plane));
        problems.push(("shear FEM", Bvp::Shear, Problem::Shear));
        problems.push(("elastic 2SFEM", Bvp::PeriodicElastic, plane));
    }
    println!(
        "# FE timings on this machine (2 cores shared with other jobs: timings are indicative); ordering {ordering:?}, {}",
        if simplicial { "simplicial forced" } else { "faer's supernodal/simplicial choice" }
    );
    println!(
        "{:<14} {:>5} {:>9} {:>10} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9} {:>4}",
        "problem",
        "n",
        "dofs",
        "L nnz",
        "prep s",
        "assem s",
        "factor s",
        "solve s",
        "peak MB",
        "value",
        "kind"
    );
    let mut convergence: Vec<(String, usize, f64, f64)> = Vec::new();
    for &(label, bvp, problem) in &problems {
        for &n in &ns {
            reset_peak();
            let t0 = Instant::now();
            let mesh = match Mesh::for_cell(&cell, n, MeshKind::Structured, Diagonal::Uniform) {
                Ok(m) => Arc::new(m),
                Err(e) => {
                    println!("{label} n={n}: {e}");
                    continue;
                }
            };
            let prepared = match Prepared::with_ordering(mesh, bvp, temps, cell.thickness, ordering)
                .and_then(|mut p| {
                    if simplicial {
                        p.symbolic = match ordering {
                            FillOrdering::Amd => {
                                demhom::stages::fem::solver::Symbolic::analyse_with(
                                    &p.pattern,
                                    None,
                                    SupernodalThreshold::FORCE_SIMPLICIAL,
                                )?
                            }
                            FillOrdering::NestedDissection => {
                                let (f, i) = demhom::stages::fem::ordering::nested_dissection(
                                    &p.mesh,
                                    &p.dofs,
                                    bvp.is_periodic(),
                                )?;
                                demhom::stages::fem::solver::Symbolic::analyse_with(
                                    &p.pattern,
                                    Some((&f, &i)),
                                    SupernodalThreshold::FORCE_SIMPLICIAL,
                                )?
                            }
                        };
                    }
                    Ok(p)
                }) {
                Ok(p) => p,
                Err(e) => {
                    println!("{label} n={n}: {e}");
                    continue;
                }
            };
            let prep = t0.elapsed().as_secs_f64();
            let mut values = Vec::new();
            let mut timings = Vec::new();
            for c in [0.01, 100.0] {
                let case = config.case(problem, c).expect("valid case");
                match prepared.solve_timed(&physics_of(&case)) {
                    Ok((sol, t)) => {
                        let method = demhom::stages::fem::FemMethod::new(
                            config.fem.clone(),
                            bvp.is_periodic(),
                            &config.homogeneous_test,
                        );
                        let eff = method
                            .effective(&case, &prepared.mesh, &sol)
                            .expect("effective");
                        values.push(eff.values[0].1);
                        timings.push(t);
                    }
                    Err(e) => println!("{label} n={n} c={c}: {e}"),
                }
            }
            if timings.is_empty() {
                continue;
            }
            let t = timings[timings.len() - 1];
            println!(
                "{:<14} {:>5} {:>9} {:>10} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>8.0} {:>9.6} {:>4}",
                label,
                n,
                prepared.dofs.n_free,
                prepared.symbolic.factor_len(),
                prep,
                t.assembly,
                t.factorization,
                t.solve,
                peak_mb(),
                values.last().copied().unwrap_or(f64::NAN),
                if prepared.symbolic.is_supernodal() {
                    "sn"
                } else {
                    "simp"
                }
            );
            if values.len() == 2 {
                convergence.push((label.to_string(), n, values[0], values[1]));
            }
        }
    }
    println!(
        "\n# convergence of the normalized value (lambda* or E* or G*) with n, structured mesh"
    );
    println!(
        "{:<14} {:>5} {:>12} {:>12}",
        "problem", "n", "c = 0.01", "c = 100"
    );
    for (label, n, a, b) in &convergence {
        println!("{label:<14} {n:>5} {a:>12.6} {b:>12.6}");
    }
}
