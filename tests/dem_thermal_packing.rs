//! The DEM thermal method on the real packing pipeline (pack -> tessellate -> solve).
//!
//! CI: a small packing (N = 300) through the `Method` interface. The paper-size checks
//! are `#[ignore]`d (the packing alone takes minutes): run them with
//! `cargo test --release --test dem_thermal_packing -- --ignored --nocapture`.

use std::sync::Mutex;

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::{Problem, Property};
use demhom::core::method::Method;
use demhom::stages::analytic::perrins_conductivity;
use demhom::stages::dem::thermal::{
    bond_phases, flux_summary, solve_steady, BoundaryRule, DemThermal, InterfaceRule,
    ThermalNetwork,
};

#[test]
fn method_sweep_equals_single_solves_and_reports_info() {
    let mut config = Config::default();
    config.packing.particles = 300;
    let method = DemThermal::new(
        config.dem_thermal.clone(),
        config.packing.clone(),
        &config.homogeneous_test,
    );
    assert_eq!(method.id(), "dem");
    assert!(method.supports(&Problem::Thermal));
    assert!(!method.supports(&Problem::Shear));
    let contrasts = [0.1, 1.0, 10.0];
    let cases: Vec<_> = contrasts
        .iter()
        .map(|&c| config.case(Problem::Thermal, c).unwrap())
        .collect();
    let answers = Mutex::new(vec![None; cases.len()]);
    method.solve_sweep(&cases, &|k, r| {
        answers.lock().unwrap()[k] = Some(r.unwrap());
    });
    let answers = answers.into_inner().unwrap();
    for (case, swept) in cases.iter().zip(answers) {
        let swept = swept.unwrap();
        let single = method.solve(case).unwrap();
        // Same packing, same network, same factorization pattern: bit-identical.
        assert_eq!(swept.values, single.values);
        let v = swept.get(Property::Conductivity).unwrap();
        if case.contrast == 1.0 {
            assert!((v - 1.0).abs() < 1e-10, "homogeneous: {v}");
        }
        let info = &swept.info;
        assert_eq!(info.particles, Some(300));
        assert!(info.bonds.unwrap() > 600);
        assert_eq!(info.solver.as_deref(), Some("steady-cholesky"));
        let rel = info.extra["etc_relative_difference"];
        assert!(
            rel.abs() < 1e-9,
            "wall faces: eq. 12 and boundary ETC differ by {rel}"
        );
    }
    assert!(method
        .solve(&config.case(Problem::Shear, 2.0).unwrap())
        .is_err());
}

fn table(n: usize, seed: u64, rule: InterfaceRule) -> Vec<f64> {
    let mut config = Config::default();
    config.packing.particles = n;
    config.packing.seed = seed;
    let shared = demhom::stages::tessellation::packed_network(
        &demhom::core::context::RunContext::default(),
        &config.packing,
        config.cell.side,
    )
    .unwrap();
    let network = &shared.1;
    PAPER_CONTRASTS
        .iter()
        .map(|&c| {
            let case = config.case(Problem::Thermal, c).unwrap();
            let phases = bond_phases(network, &case);
            let net = ThermalNetwork::build(
                network,
                &phases,
                &case,
                rule,
                BoundaryRule::WallFaces,
                25.0,
                100.0,
            )
            .unwrap();
            let sol = solve_steady(&net).unwrap();
            flux_summary(&net, &sol.temperatures).etc_eq12 / 30.0
        })
        .collect()
}

fn worst_vs_perrins(values: &[f64]) -> f64 {
    let f = Config::default().cell().fraction();
    PAPER_CONTRASTS
        .iter()
        .zip(values)
        .map(|(&c, v)| (v / perrins_conductivity(c, f) - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
#[ignore]
fn single_inclusion_n1000_matrix_bound_within_band() {
    // Measured worst over the 13 contrasts, seeds 1, 2, 3: 0.44, 0.21, 0.20 % (series:
    // 2.07, 2.14, 3.06 %). Band for N = 1000: 0.75 %.
    let values = table(1000, 1, InterfaceRule::MatrixBound);
    let worst = worst_vs_perrins(&values);
    println!("N = 1000 matrix-bound worst {:.3} %", 100.0 * worst);
    assert!(worst < 0.0075, "{values:?}");
}

#[test]
#[ignore]
fn single_inclusion_n5000_within_paper_claim() {
    // The paper claims 0.6 % at every contrast with 5000 particles. The error is largest
    // at c = 0.01 and is dominated by the packing realization: measured there for seeds
    // 1 / 2 / 3 / 4: -0.39 / +0.05 / -0.05 / -0.10 % (mean -0.12 %, sample standard
    // deviation 0.19 %), so one seed can sit 0.4 % off. Band 0.5 % (seed 1's measured
    // -0.39 % plus margin for the seed scatter; the same band as references/bands).
    let values = table(5000, 1, InterfaceRule::MatrixBound);
    let worst = worst_vs_perrins(&values);
    println!("N = 5000 matrix-bound worst {:.3} %", 100.0 * worst);
    assert!(worst < 0.005, "{values:?}");
}
