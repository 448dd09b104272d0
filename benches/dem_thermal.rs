//! DEM thermal benchmark: steady solve time versus N (symbolic analysis, numeric
//! Cholesky + solve, and the eq. 12 flux pass) and explicit steps per second.
//!
//! Networks come from the tessellation stage's stand-in packing (jittered grid, real
//! clipped Voronoi cells), so the bench measures the solver, not the packing.
//! Run: `cargo bench --bench dem_thermal` (timings on a shared 2-core machine).

use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::Problem;
use demhom::stages::dem::thermal::{
    bond_phases, flux_summary, solve_transient, BoundaryRule, InterfaceRule, StabilityEstimate,
    SteadySolver, ThermalNetwork, TransientSettings,
};
use demhom::stages::tessellation::{synthetic_packing, tessellate};

fn main() {
    let config = Config::default();
    let case = config.case(Problem::Thermal, 10.0).expect("case");
    println!("DEM thermal steady solve (contrast 10, matrix-bound, wall faces), best of 3");
    println!(
        "{:>7} {:>7} {:>10} {:>10} {:>10} {:>10}",
        "N", "bonds", "build ms", "symb ms", "solve ms", "flux ms"
    );
    for per_side in [32usize, 50, 71, 100, 122, 141] {
        let network = tessellate(
            &synthetic_packing(per_side, case.plane().expect("a plane case").lx(), 0.3, 1)
                .expect("pack"),
        )
        .expect("tessellate");
        let (mut build, mut symb, mut solve, mut flux) = (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
        for _ in 0..3 {
            let t = Instant::now();
            let phases = bond_phases(&network, case.plane().expect("a plane case"));
            let net = ThermalNetwork::build(
                &network,
                &phases,
                &case,
                InterfaceRule::MatrixBound,
                BoundaryRule::WallFaces,
                25.0,
                100.0,
            )
            .expect("network");
            build = build.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let solver = SteadySolver::new(&net).expect("symbolic");
            symb = symb.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let sol = solver.solve(&net).expect("solve");
            solve = solve.min(t.elapsed().as_secs_f64());
            let t = Instant::now();
            let f = flux_summary(&net, &sol.temperatures);
            flux = flux.min(t.elapsed().as_secs_f64());
            assert!(f.etc_eq12.is_finite());
        }
        println!(
            "{:>7} {:>7} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
            network.len(),
            network.bonds.len(),
            build * 1e3,
            symb * 1e3,
            solve * 1e3,
            flux * 1e3
        );
    }
    println!("\nDEM thermal explicit scheme (eq. 5, homogeneous, 20000 steps)");
    println!("{:>7} {:>12} {:>14}", "N", "dt (s)", "steps/s");
    let homogeneous = config.homogeneous_case(Problem::Thermal).expect("case");
    for per_side in [32usize, 71, 100] {
        let network = tessellate(
            &synthetic_packing(per_side, case.plane().expect("a plane case").lx(), 0.3, 1)
                .expect("pack"),
        )
        .expect("tessellate");
        let net = ThermalNetwork::build(
            &network,
            &bond_phases(&network, homogeneous.plane().expect("a plane case")),
            &homogeneous,
            InterfaceRule::MatrixBound,
            BoundaryRule::WallFaces,
            25.0,
            100.0,
        )
        .expect("network");
        let mut settings = TransientSettings {
            t_initial: 25.0,
            safety: 0.9,
            estimate: StabilityEstimate::Gershgorin,
            time_step: None,
            profile_times: vec![],
            stationary_tolerance: None,
            max_steps: 20_000,
        };
        // Run to a profile time far away so that exactly max_steps... use a time of
        // 20000 steps instead.
        let probe = solve_transient(
            &net,
            &TransientSettings {
                profile_times: vec![0.0],
                ..settings.clone()
            },
        )
        .expect("probe");
        settings.profile_times = vec![probe.time_step * 20_000.0 * 0.999_999];
        let t = Instant::now();
        let run = solve_transient(&net, &settings).expect("transient");
        let secs = t.elapsed().as_secs_f64();
        println!(
            "{:>7} {:>12.4e} {:>14.0}",
            network.len(),
            run.time_step,
            run.steps as f64 / secs
        );
    }
}
