//! DEM beam lattice benchmark: static solve time versus N, explicit steps to
//! equilibrium and their time. Plain tables (no criterion).
//!
//! Networks: the tessellation stage's synthetic stand-in packing (jittered grid, jitter
//! 0.45) so that N up to 20000 is cheap to build; the lattice and solvers are the same as
//! on the Lubachevsky-Stillinger packing. Run: `cargo bench --bench dem_elastic`.
//! Timings on a shared 2-core machine: treat them as indicative.

use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::{Problem, TopEdge};
use demhom::stages::dem::elastic::*;
use demhom::stages::tessellation::{synthetic_packing, tessellate, Network};

fn network(per_side: usize) -> Network {
    tessellate(&synthetic_packing(per_side, 0.035, 0.45, 1).expect("packing"))
        .expect("tessellation")
}

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let config = Config::default();
    let cfg = DemElasticConfig::default();
    let m = config.matrix();
    println!("# static solve (tension, plane top, c = 10): symbolic once, then numeric + solve");
    println!(
        "{:>7} {:>7} {:>8} {:>12} {:>14} {:>14}",
        "N", "bonds", "dofs", "symbolic_s", "numeric+solve_s", "assembly_s"
    );
    for per_side in [32usize, 45, 71, 100, 141] {
        let net = network(per_side);
        let cal = calibrate(
            &net,
            config.cell().unwrap(),
            &CalibrationTarget {
                r_grid: vec![0.1, 0.5, 0.9],
                e_grid: vec![100e9],
                ..calibration_target(&cfg, m.young, m.poisson)
            },
        )
        .expect("calibration");
        let case = config
            .case(
                Problem::Tension {
                    top: TopEdge::Plane,
                },
                10.0,
            )
            .expect("case");
        let p = case_parameters(&case, &cal, cfg.interface).expect("parameters");
        let t0 = Instant::now();
        let lattice = Lattice::new(&net, case.plane().expect("a plane case"), &p).expect("lattice");
        let c = Constraints::new(
            case.problem,
            cfg.strain * case.plane().expect("a plane case").lx(),
            lattice.len(),
            Edges::new(&net).expect("edges"),
        )
        .expect("constraints");
        let t_asm = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let solver = StaticSolver::new(&lattice, &c).expect("symbolic");
        let t_sym = t1.elapsed().as_secs_f64();
        let reps = 3;
        let t2 = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(solver.solve(&lattice, &c).expect("solve"));
        }
        let t_num = t2.elapsed().as_secs_f64() / reps as f64;
        println!(
            "{:>7} {:>7} {:>8} {:>12.4} {:>14.4} {:>14.4}",
            net.centres.len(),
            net.bonds.len(),
            c.free,
            t_sym,
            t_num,
            t_asm
        );
    }
    println!();
    println!(
        "# explicit solver to equilibrium (tolerance {:.0e}) against static",
        cfg.explicit_tolerance
    );
    println!(
        "{:>7} {:>14} {:>6} {:>9} {:>10} {:>10} {:>10}",
        "N", "test", "c", "steps", "seconds", "static_s", "rel_diff"
    );
    for per_side in [32usize, 45, 71] {
        let net = network(per_side);
        let cal = calibrate(
            &net,
            config.cell().unwrap(),
            &calibration_target(&cfg, m.young, m.poisson),
        )
        .expect("calibration");
        for problem in [
            Problem::Tension {
                top: TopEdge::Plane,
            },
            Problem::Shear,
        ] {
            for contrast in [1.0, 10.0] {
                let case = config.case(problem, contrast).expect("case");
                let p = case_parameters(&case, &cal, cfg.interface).expect("parameters");
                let t = Instant::now();
                let s = solve_network(&net, &case, &p, &cfg, ElasticSolver::Static, None)
                    .expect("static");
                let ts = t.elapsed().as_secs_f64();
                let x = solve_network(&net, &case, &p, &cfg, ElasticSolver::Explicit, None)
                    .expect("explicit");
                let info = x.explicit.as_ref().expect("explicit info");
                println!(
                    "{:>7} {:>14} {:>6} {:>9} {:>10.3} {:>10.4} {:>10.1e}",
                    net.centres.len(),
                    problem.name(),
                    contrast,
                    info.steps,
                    info.seconds,
                    ts,
                    ((x.measured.modulus - s.measured.modulus) / s.measured.modulus).abs()
                );
            }
        }
    }
}
