//! DEM thermal network on a structured lattice (square Voronoi cells): exactness of the
//! wall-face boundary rule, the transient scheme against the analytic series (paper eq. 11
//! case), energy balance, steady/transient agreement, stability limits and bad input.
//! Needs no packing. Run: `cargo test --release --test dem_thermal_lattice`.

#![allow(clippy::needless_range_loop)] // dense matrix checks index rows and columns

use demhom::app::config::Config;
use demhom::core::case::{Case, Problem};
use demhom::stages::analytic::transient::SlabProblem;
use demhom::stages::dem::thermal::network::{bond_conductivity, segment_fraction_in_circle};
use demhom::stages::dem::thermal::solve::largest_rate;
use demhom::stages::dem::thermal::{
    bond_phases, flux_summary, solve_steady, solve_transient, square_lattice_network, BoundaryRule,
    InterfaceRule, StabilityEstimate, ThermalNetwork, TransientSettings,
};
use demhom::stages::tessellation::Network;

fn homogeneous() -> Case {
    Config::default()
        .homogeneous_case(Problem::Thermal)
        .unwrap()
}

fn build(network: &Network, case: &Case, boundary: BoundaryRule) -> ThermalNetwork {
    let phases = bond_phases(network, case.plane().unwrap());
    ThermalNetwork::build(
        network,
        &phases,
        case,
        InterfaceRule::Series,
        boundary,
        25.0,
        100.0,
    )
    .unwrap()
}

fn settings(times: Vec<f64>, tol: Option<f64>) -> TransientSettings {
    TransientSettings {
        t_initial: 25.0,
        safety: 0.9,
        estimate: StabilityEstimate::Gershgorin,
        time_step: None,
        profile_times: times,
        stationary_tolerance: tol,
        max_steps: 50_000_000,
    }
}

#[test]
fn laplacian_is_symmetric_with_zero_row_sums() {
    let case = Config::default().case(Problem::Thermal, 20.0).unwrap();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 12).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let k = net.laplacian_dense();
    let scale = net.conductance.iter().fold(0.0f64, |a, b| a.max(*b));
    for i in 0..k.len() {
        let row: f64 = k[i].iter().sum();
        assert!(row.abs() <= 1e-13 * scale, "row {i} sums to {row}");
        for j in 0..k.len() {
            assert_eq!(k[i][j], k[j][i]);
        }
    }
}

#[test]
fn homogeneous_steady_field_is_linear_and_etc_exact() {
    let case = homogeneous();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 30).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let sol = solve_steady(&net).unwrap();
    let l = case.plane().unwrap().lx();
    for (k, c) in net.centres.iter().enumerate() {
        let exact = 25.0 + 75.0 * c[1] / l;
        assert!((sol.temperatures[k] - exact).abs() < 1e-11, "particle {k}");
    }
    let flux = flux_summary(&net, &sol.temperatures);
    assert!(
        (flux.etc_boundary - 30.0).abs() < 30.0 * 1e-10,
        "{}",
        flux.etc_boundary
    );
    assert!(
        (flux.etc_eq12 - 30.0).abs() < 30.0 * 1e-10,
        "{}",
        flux.etc_eq12
    );
    // Every particle carries the uniform flux density -lambda dT/dy.
    for f in &flux.particle_flux {
        assert!((f[1] + 30.0 * 75.0 / l).abs() < 1e-8 * 30.0 * 75.0 / l);
        assert!(f[0].abs() < 1e-8 * 30.0 * 75.0 / l);
    }
}

#[test]
fn held_boundary_particles_give_eq12_below_the_boundary_flow() {
    // Paper-style: the first and last rows (centres h/2 from the walls) are held at 25 and
    // 100 C, so Delta T acts over L - h: the boundary flow is lambda Delta T L / (L - h),
    // an ETC too high by n / (n - 1). Eq. 12 weighs each bond's flow by its branch length,
    // sum d n_y W = (L - h) times the flow, which gives back lambda exactly here.
    let case = homogeneous();
    let n = 20;
    let lattice = square_lattice_network(case.plane().unwrap().lx(), n).unwrap();
    let net = build(&lattice, &case, BoundaryRule::Particles);
    let sol = solve_steady(&net).unwrap();
    let flux = flux_summary(&net, &sol.temperatures);
    let ratio = n as f64 / (n as f64 - 1.0);
    assert!(
        (flux.etc_boundary - 30.0 * ratio).abs() < 1e-9,
        "{}",
        flux.etc_boundary
    );
    // eq. 12: interior rows carry lambda dT/dy over the plate but the held rows' halves
    // toward the wall carry nothing: (n - 1) / n of the plate at lambda * ratio.
    assert!((flux.etc_eq12 - 30.0).abs() < 1e-9, "{}", flux.etc_eq12);
}

/// Max |lattice - series| at each profile time on an n x n lattice, and the run.
fn transient_errors(
    n: usize,
    times: &[f64],
) -> (Vec<f64>, demhom::stages::dem::thermal::TransientRun) {
    let case = homogeneous();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), n).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let run = solve_transient(&net, &settings(times.to_vec(), None)).unwrap();
    assert_eq!(run.profiles.len(), times.len());
    let slab = SlabProblem {
        length: case.plane().unwrap().lx(),
        diffusivity: case.matrix.diffusivity(),
        t_bottom: 25.0,
        t_top: 100.0,
        t_initial: 25.0,
    };
    let errors = run
        .profiles
        .iter()
        .map(|(time, field)| {
            net.centres
                .iter()
                .zip(field)
                .map(|(c, t)| (t - slab.temperature(c[1], *time)).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    (errors, run)
}

/// The square lattice is the cell-centred finite-volume scheme of the slab (wall faces
/// at half a cell), second order in h, and explicit Euler with dt proportional to h^2 is
/// too: halving h divides the error by 4 at 3 s and 30 s (measured ratios 4.003 and
/// 3.998; errors 1.25e-2 C and 8.4e-4 C at h = 1 mm), band 3.8-4.2. At 150 s both fields
/// are the steady line to within the slowest mode's 48 C exp(-150 s / 9.7 s) = 1e-5 C
/// (measured 2.9e-8 C). The heat gained equals the boundary inflow to round-off.
#[test]
fn transient_matches_analytic_series_and_conserves_energy() {
    let times = [3.0, 30.0, 150.0];
    let (coarse, run) = transient_errors(35, &times);
    let (fine, _) = transient_errors(70, &times);
    for (k, &time) in times.iter().enumerate() {
        eprintln!(
            "t = {time}: max error {:.3e} C (h = 1 mm), {:.3e} C (h = 0.5 mm), ratio {:.3}",
            coarse[k],
            fine[k],
            coarse[k] / fine[k]
        );
        if time < 100.0 {
            let ratio = coarse[k] / fine[k];
            assert!(
                ratio > 3.8 && ratio < 4.2,
                "t = {time}: error ratio {ratio}"
            );
        } else {
            assert!(coarse[k] < 1e-5, "t = {time}: max error {} C", coarse[k]);
        }
    }
    let gained = run.heat_content_end - run.heat_content_start;
    assert!(
        (gained - run.boundary_heat).abs() <= 1e-10 * run.boundary_heat.abs(),
        "heat gained {gained} J, boundary inflow {} J",
        run.boundary_heat
    );
}

#[test]
fn transient_end_state_equals_steady_solve() {
    for boundary in [BoundaryRule::WallFaces, BoundaryRule::Particles] {
        let case = Config::default().case(Problem::Thermal, 5.0).unwrap();
        let lattice = square_lattice_network(case.plane().unwrap().lx(), 16).unwrap();
        let net = build(&lattice, &case, boundary);
        let run = solve_transient(&net, &settings(vec![], Some(1e-9))).unwrap();
        assert!(run.stationary);
        let steady = solve_steady(&net).unwrap();
        let worst = run.end_state_difference(&steady.temperatures);
        assert!(worst < 1e-6, "{boundary:?}: relative difference {worst}");
        let gained = run.heat_content_end - run.heat_content_start;
        assert!((gained - run.boundary_heat).abs() <= 1e-10 * run.boundary_heat.abs());
    }
}

#[test]
fn stability_estimates_bracket_the_largest_rate() {
    let case = homogeneous();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 20).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let g = largest_rate(&net, StabilityEstimate::Gershgorin);
    let p = largest_rate(&net, StabilityEstimate::Power);
    // Lattice: Gershgorin = 8 alpha / h^2 exactly; the true lambda_max is 8 alpha / h^2
    // times (1 - O(1/n^2)).
    let h = case.plane().unwrap().lx() / 20.0;
    let exact_bound = 8.0 * case.matrix.diffusivity() / (h * h);
    assert!((g - exact_bound).abs() < 1e-12 * exact_bound);
    assert!(
        p <= g * (1.0 + 1e-12) && p > 0.95 * g,
        "power {p}, Gershgorin {g}"
    );
}

#[test]
fn forced_step_above_the_limit_is_rejected() {
    let case = homogeneous();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 10).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let limit = 2.0 / largest_rate(&net, StabilityEstimate::Gershgorin);
    let mut s = settings(vec![1.0], None);
    s.time_step = Some(1.01 * limit);
    let err = solve_transient(&net, &s).unwrap_err().to_string();
    assert!(err.contains("exceeds the stability limit"), "{err}");
    s.time_step = Some(0.99 * limit);
    assert!(solve_transient(&net, &s).is_ok());
    s.time_step = Some(0.0);
    assert!(solve_transient(&net, &s).is_err());
}

#[test]
fn bad_input_is_rejected() {
    let case = homogeneous();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 6).unwrap();
    let phases = bond_phases(&lattice, case.plane().unwrap());
    let build_with = |c: &Case, t0: f64, t1: f64| {
        ThermalNetwork::build(
            &lattice,
            &phases,
            c,
            InterfaceRule::Series,
            BoundaryRule::WallFaces,
            t0,
            t1,
        )
    };
    let err = build_with(&case, 50.0, 50.0).unwrap_err().to_string();
    assert!(err.contains("Delta T"), "{err}");
    let mut bad = case.clone();
    bad.inclusion.conductivity = -1.0;
    assert!(build_with(&bad, 25.0, 100.0)
        .unwrap_err()
        .to_string()
        .contains("conductivity"));
    let mut bad = case.clone();
    bad.matrix.specific_heat = 0.0;
    assert!(build_with(&bad, 25.0, 100.0)
        .unwrap_err()
        .to_string()
        .contains("specific heat"));
    let mut bad = case.clone();
    bad.matrix.density = f64::NAN;
    assert!(build_with(&bad, 25.0, 100.0).is_err());
    assert!(build_with(&case, f64::NAN, 100.0).is_err());
}

#[test]
fn segment_circle_fractions_and_interface_rules() {
    let c = [0.0, 0.0];
    // Diameter chord: half of [-2, 2] inside the unit circle.
    assert!((segment_fraction_in_circle([-2.0, 0.0], [2.0, 0.0], c, 1.0) - 0.5).abs() < 1e-15);
    // From the centre out to 3: one third inside.
    assert!((segment_fraction_in_circle([0.0, 0.0], [3.0, 0.0], c, 1.0) - 1.0 / 3.0).abs() < 1e-15);
    assert_eq!(
        segment_fraction_in_circle([2.0, 2.0], [3.0, 2.0], c, 1.0),
        0.0
    );
    assert_eq!(
        segment_fraction_in_circle([0.1, 0.0], [0.2, 0.3], c, 1.0),
        1.0
    );
    let ph = demhom::stages::dem::thermal::BondPhases {
        inside_fraction: 0.25,
        i_in_fibre: true,
        j_in_fibre: false,
        mid_in_fibre: false,
    };
    let (lm, lf) = (30.0, 300.0);
    let series = bond_conductivity(InterfaceRule::Series, &ph, lm, lf);
    assert!((1.0 / series - (0.25 / lf + 0.75 / lm)).abs() < 1e-15);
    let harmonic = bond_conductivity(InterfaceRule::Harmonic, &ph, lm, lf);
    assert!((harmonic - 2.0 * lm * lf / (lm + lf)).abs() < 1e-12);
    assert_eq!(bond_conductivity(InterfaceRule::Centre, &ph, lm, lf), lm);
}

#[test]
fn transient_that_cannot_reach_the_stationary_state_in_its_step_limit_is_not_converged() {
    // From 25 C everywhere to the linear profile takes about L^2 / (pi^2 alpha) per e-fold,
    // thousands of stable steps on this lattice: 10 steps cannot get within 1e-9 |Delta T|.
    let case = Config::default().case(Problem::Thermal, 5.0).unwrap();
    let lattice = square_lattice_network(case.plane().unwrap().lx(), 16).unwrap();
    let net = build(&lattice, &case, BoundaryRule::WallFaces);
    let mut s = settings(vec![], Some(1e-9));
    s.max_steps = 10;
    match solve_transient(&net, &s) {
        Err(demhom::Error::NotConverged {
            iterations,
            residual,
            tolerance,
            ..
        }) => {
            assert_eq!(iterations, 10);
            assert_eq!(tolerance, 1e-9);
            assert!(residual.is_finite() && residual > tolerance, "{residual}");
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // The same run with its default limit reaches the stationary state.
    assert!(
        solve_transient(&net, &settings(vec![], Some(1e-9)))
            .unwrap()
            .stationary
    );
}
