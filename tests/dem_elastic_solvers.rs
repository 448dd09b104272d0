//! The beam lattice on a disordered network: calibration to the paper's targets,
//! static against explicit solver, work balance, bad input.
//!
//! CI network: the tessellation stage's synthetic stand-in packing (jittered grid, 0.45
//! jitter, 20 x 20 = 400 particles; the Lubachevsky-Stillinger packing takes tens of
//! seconds and is exercised behind `#[ignore]`):
//! `cargo test --release --test dem_elastic_solvers -- --ignored`.

use demhom::app::config::Config;
use demhom::core::case::{Problem, TopEdge};
use demhom::stages::dem::elastic::*;
use demhom::stages::tessellation::{synthetic_packing, tessellate, Network};

fn network(per_side: usize) -> Network {
    tessellate(&synthetic_packing(per_side, 0.035, 0.45, 11).unwrap()).unwrap()
}

fn calibrated(net: &Network, config: &Config) -> Calibration {
    let m = config.matrix();
    calibrate(
        net,
        config.cell().unwrap(),
        &calibration_target(&config.dem_elastic, m.young, m.poisson),
    )
    .unwrap()
}

fn check_calibration(net: &Network) {
    let config = Config::default();
    let cal = calibrated(net, &config);
    println!(
        "calibrated r_mu = {:.5}, E_mu = {:.3} GPa: E_M = {:.4} GPa, nu_M = {:.5}",
        cal.r_mu,
        cal.e_mu * 1e-9,
        cal.young * 1e-9,
        cal.poisson
    );
    // nu_M independent of E_mu and E_M proportional to E_mu, to round-off.
    let (ratio_spread, nu_spread) = cal.linearity();
    assert!(ratio_spread < 1e-9, "E_M / E_mu spread {ratio_spread:.2e}");
    assert!(nu_spread < 1e-9, "nu_M spread over E_mu {nu_spread:.2e}");
    // The inverted parameters reproduce the targets. The calibration scales E_mu by the exact linearity of the lattice (E_M to round-off)
    // and inverts nu_M(r_mu) by false position to |nu_M - nu| < 1e-9.
    let m = config.matrix();
    assert!(
        (cal.young / m.young - 1.0).abs() < 1e-9,
        "E_M = {}",
        cal.young
    );
    assert!(
        (cal.poisson - m.poisson).abs() < 2e-9,
        "nu_M = {}",
        cal.poisson
    );
    // nu_M decreases with r_mu (bending stiffens shear relative to the axial response).
    let fit = cal.poisson_fit();
    assert!(fit[1] + 2.0 * fit[2] * 0.5 < 0.0, "fit {fit:?}");
}

#[test]
fn calibration_hits_the_paper_targets() {
    check_calibration(&network(20));
}

#[test]
#[ignore = "Lubachevsky-Stillinger packing of 1000 particles (tens of seconds)"]
fn calibration_hits_the_paper_targets_on_the_packing() {
    let mut config = Config::default();
    config.packing.particles = 1000;
    check_calibration(
        &demhom::stages::tessellation::packed_network(
            &demhom::core::context::RunContext::default(),
            &config.packing,
            config.cell.side,
        )
        .unwrap()
        .1,
    );
}

fn static_explicit(net: &Network) {
    let config = Config::default();
    let cal = calibrated(net, &config);
    let cfg = DemElasticConfig::default();
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Tension { top: TopEdge::Free },
        Problem::Shear,
    ] {
        for c in [0.1, 1.0, 10.0] {
            let case = config.case(problem, c).unwrap();
            let p = case_parameters(&case, &cal, cfg.interface).unwrap();
            let s = solve_network(net, &case, &p, &cfg, ElasticSolver::Static, None).unwrap();
            let x = solve_network(net, &case, &p, &cfg, ElasticSolver::Explicit, None).unwrap();
            let info = x.explicit.as_ref().unwrap();
            let rel = ((x.measured.modulus - s.measured.modulus) / s.measured.modulus).abs();
            println!(
                "{} c = {c}: static {:.6e} explicit {:.6e} rel {rel:.1e}, {} steps, {:.2} s",
                problem.name(),
                s.measured.modulus,
                x.measured.modulus,
                info.steps,
                info.seconds
            );
            // The explicit run stops at ||F_free|| <= tol ||F_prescribed|| (tol = 1e-7):
            // its reaction, modulus and Poisson ratio are off by that residual times the
            // lattice's conditioning (measured 5e-8 to 2.1e-7 relative over these nine
            // cases); band 100 tol.
            let band = 100.0 * cfg.explicit_tolerance;
            assert!(
                rel < band,
                "{} c = {c}: relative difference {rel:.2e}",
                problem.name()
            );
            if let Problem::Tension { .. } = problem {
                assert!(
                    (x.measured.poisson - s.measured.poisson).abs() < band * s.measured.poisson
                );
            }
            // Displacement fields agree too (max norm, relative to delta).
            let du =
                s.u.iter()
                    .zip(&x.u)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            // The residual's slowest modes (softest eigenvalues) carry the largest
            // displacement error: measured up to 4.8e-5 delta here; band 2e-4 delta.
            assert!(
                du < 2e-4 * s.constraints.delta,
                "{} c = {c}: du {du:e}",
                problem.name()
            );
        }
    }
}

#[test]
fn static_and_explicit_solvers_agree() {
    static_explicit(&network(14));
}

#[test]
fn work_balance_and_reactions() {
    let net = network(20);
    let config = Config::default();
    let cal = calibrated(&net, &config);
    let cfg = DemElasticConfig::default();
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Tension { top: TopEdge::Free },
        Problem::Shear,
    ] {
        let case = config.case(problem, 20.0).unwrap();
        let p = case_parameters(&case, &cal, InterfaceRule::Series).unwrap();
        let sol = solve_network(&net, &case, &p, &cfg, ElasticSolver::Static, None).unwrap();
        let (energy, work) = (sol.strain_energy(), sol.reaction_work());
        assert!(
            ((energy - work) / energy).abs() < 1e-10,
            "{energy} vs {work}"
        );
        // Global equilibrium: the reactions sum to zero in x and y.
        let r = sol.reactions();
        let (fx, fy): (f64, f64) =
            (0..sol.lattice.len()).fold((0.0, 0.0), |(a, b), k| (a + r[3 * k], b + r[3 * k + 1]));
        let scale = sol.measured.reaction.abs();
        assert!(
            fx.abs() < 1e-7 * scale && fy.abs() < 1e-7 * scale,
            "{fx} {fy} vs {scale}"
        );
        // Plate-average Love-Weber stress equals the boundary traction: for tension
        // sum V_i s_xx,i = R_x L_x (virial of the reactions), checked to 1e-9.
        let s = sol.stress();
        let vol: Vec<f64> = sol
            .lattice
            .areas
            .iter()
            .map(|a| a * sol.lattice.thickness)
            .collect();
        let sxx: f64 = s.iter().zip(&vol).map(|(s, v)| s[0] * v).sum();
        let virial: f64 = (0..sol.lattice.len())
            .map(|k| {
                let x = sol.lattice.centres[k][0] + sol.constraints.edges.wall_branch[k][0];
                r[3 * k] * x
            })
            .sum();
        assert!(
            (sxx - virial).abs() < 1e-7 * scale * sol.lattice.side,
            "{sxx} vs {virial}"
        );
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let net = network(8);
    let config = Config::default();
    let cell = config.cell().unwrap();
    let ok = BeamParameters {
        r_mu: 0.5,
        e_mu_matrix: 1e9,
        e_mu_inclusion: 1e9,
        interface: InterfaceRule::Series,
        section: demhom::stages::dem::elastic::SectionRule::Radii,
    };
    for bad in [
        BeamParameters { r_mu: 0.0, ..ok },
        BeamParameters { r_mu: 1.01, ..ok },
        BeamParameters {
            e_mu_matrix: 0.0,
            ..ok
        },
        BeamParameters {
            e_mu_inclusion: -1.0,
            ..ok
        },
        BeamParameters {
            e_mu_matrix: f64::NAN,
            ..ok
        },
    ] {
        assert!(matches!(
            Lattice::new(&net, &cell, &bad),
            Err(demhom::Error::InvalidInput(_))
        ));
    }
    let case = config.case(Problem::Shear, 2.0).unwrap();
    let zero = DemElasticConfig {
        strain: 0.0,
        ..DemElasticConfig::default()
    };
    assert!(solve_network(&net, &case, &ok, &zero, ElasticSolver::Static, None).is_err());
    let mut isolated = net.clone();
    isolated.bonds.retain(|b| b.i != 10 && b.j != 10);
    let e = solve_network(
        &isolated,
        &case,
        &ok,
        &DemElasticConfig::default(),
        ElasticSolver::Static,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("particle 10 has no bond"), "{e}");
    // A network whose side is not the cell's.
    let other = tessellate(&synthetic_packing(8, 0.05, 0.45, 11).unwrap()).unwrap();
    assert!(Lattice::new(&other, &cell, &ok).is_err());
}
