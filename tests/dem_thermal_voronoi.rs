//! DEM thermal model on real clipped Voronoi tessellations of the tessellation stage's
//! stand-in packing (jittered grid, polydisperse, fast): the paper's homogeneous plate
//! (L = 3.5 cm, lambda 30, rho 2600, c_p 900, 25 / 100 C), the transient against the
//! analytic series, energy balance, transient/steady agreement and the single inclusion.
//! Run: `cargo test --release --test dem_thermal_voronoi`.

#![allow(clippy::needless_range_loop)] // dense matrix checks index rows and columns

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::{Case, Problem};
use demhom::stages::analytic::perrins_conductivity;
use demhom::stages::analytic::transient::SlabProblem;
use demhom::stages::dem::thermal::{
    bond_phases, flux_summary, solve_steady, solve_transient, BoundaryRule, InterfaceRule,
    StabilityEstimate, ThermalNetwork, TransientSettings,
};
use demhom::stages::tessellation::{synthetic_packing, tessellate, Network};
use demhom::studies::dem_thermal::profile_errors;

fn network(per_side: usize, seed: u64) -> Network {
    tessellate(&synthetic_packing(per_side, 0.035, 0.3, seed).unwrap()).unwrap()
}

fn build(
    net: &Network,
    case: &Case,
    rule: InterfaceRule,
    boundary: BoundaryRule,
) -> ThermalNetwork {
    ThermalNetwork::build(
        net,
        &bond_phases(net, case.plane().unwrap()),
        case,
        rule,
        boundary,
        25.0,
        100.0,
    )
    .unwrap()
}

fn homogeneous() -> Case {
    Config::default()
        .homogeneous_case(Problem::Thermal)
        .unwrap()
}

#[test]
fn conductance_matrix_symmetric_zero_row_sums_on_voronoi() {
    let net = network(20, 3);
    let case = Config::default().case(Problem::Thermal, 20.0).unwrap();
    let tn = build(&net, &case, InterfaceRule::Series, BoundaryRule::WallFaces);
    let k = tn.laplacian_dense();
    let scale = tn.conductance.iter().fold(0.0f64, |a, b| a.max(*b));
    for i in 0..k.len() {
        assert!(k[i].iter().sum::<f64>().abs() <= 1e-13 * scale, "row {i}");
        for j in 0..i {
            assert_eq!(k[i][j], k[j][i]);
            assert!(k[i][j] <= 0.0);
        }
    }
}

#[test]
fn homogeneous_plate_linear_field_and_etc() {
    let net = network(32, 1);
    let case = homogeneous();
    let tn = build(&net, &case, InterfaceRule::Series, BoundaryRule::WallFaces);
    let sol = solve_steady(&tn).unwrap();
    let l = case.plane().unwrap().lx();
    let worst = tn
        .centres
        .iter()
        .zip(&sol.temperatures)
        .map(|(c, t)| (t - (25.0 + 75.0 * c[1] / l)).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-9,
        "steady field departs from linear by {worst} C"
    );
    let f = flux_summary(&tn, &sol.temperatures);
    // Boundary ETC: the steady field is the linear one (above), so every wall face
    // carries lambda Delta T / L times its length exactly and the boundary flow gives 30
    // to round-off (measured 7e-14).
    assert!(
        (f.etc_boundary - 30.0).abs() < 30.0 * 1e-9,
        "{}",
        f.etc_boundary
    );
    // Eq. 12 with the wall faces' lever arms equals L x the wall flow identically.
    assert!((f.etc_eq12 - 30.0).abs() < 30.0 * 1e-9, "{}", f.etc_eq12);
    assert!((f.flow_top + f.flow_bottom).abs() < 1e-9 * f.flow_top.abs());
    // Paper-style held boundary particles (the cells with a face on the bottom or top
    // wall held at 25 / 100 C): eq. 12 is an identity here, whatever the free particles'
    // temperatures. Its sum over bonds of W_ij (y_j - y_i) is the Laplacian form T^T K y,
    // and K y, the flow of the linear field y through the Voronoi faces, vanishes at every
    // cell without a face on those walls and is the wall-face length at the others (the
    // cell divergence identity of tests/tessellation_geometry.rs); with T fixed there it
    // gives lambda Delta T L, so eq. 12 returns 30 to round-off (measured 2e-15; also
    // 30.000000 on the packings of the quick and full runs). The boundary flow
    // overestimates by about L / (L - 2 r_mean).
    let held = build(&net, &case, InterfaceRule::Series, BoundaryRule::Particles);
    let sol = solve_steady(&held).unwrap();
    let f = flux_summary(&held, &sol.temperatures);
    assert!(
        (f.etc_eq12 - 30.0).abs() < 1e-9 * 30.0,
        "held eq. 12 {}",
        f.etc_eq12
    );
    assert!(f.etc_boundary > 30.3, "held boundary {}", f.etc_boundary);
}

#[test]
fn transient_against_analytic_with_energy_balance() {
    let net = network(32, 2);
    let case = homogeneous();
    let tn = build(&net, &case, InterfaceRule::Series, BoundaryRule::WallFaces);
    let settings = TransientSettings {
        t_initial: 25.0,
        safety: 0.9,
        estimate: StabilityEstimate::Gershgorin,
        time_step: None,
        profile_times: vec![3.0, 30.0, 150.0],
        stationary_tolerance: Some(1e-9),
        max_steps: 100_000_000,
    };
    let run = solve_transient(&tn, &settings).unwrap();
    let slab = SlabProblem {
        length: case.plane().unwrap().lx(),
        diffusivity: case.matrix.diffusivity(),
        t_bottom: 25.0,
        t_top: 100.0,
        t_initial: 25.0,
    };
    // The error is the network's discretization error: measured at this N = 1024 0.093,
    // 4.2e-3 and 4.6e-8 C at 3, 30 and 150 s; it falls about 4-5 fold from N = 1024 to
    // 4096 (seeds 2 and 3), as a second-order scheme's, and at 150 s it is below the
    // slowest mode's 48 C exp(-150 s / 9.7 s) = 1e-5 C. Bands: twice the measured values
    // at 3 s and 30 s, that bound at 150 s.
    let errors = profile_errors(&tn, &run, &slab);
    assert_eq!(errors.len(), 3);
    for (e, band) in errors.iter().zip([0.2, 0.01, 1e-5]) {
        assert!(e.max < band, "t = {} s: max error {} C", e.time, e.max);
    }
    let gained = run.heat_content_end - run.heat_content_start;
    assert!((gained - run.boundary_heat).abs() <= 1e-10 * run.boundary_heat.abs());
    assert!(run.stationary);
    let steady = solve_steady(&tn).unwrap();
    let worst = run.end_state_difference(&steady.temperatures);
    assert!(worst < 1e-6, "end state vs steady: {worst}");
}

#[test]
fn transient_end_state_equals_steady_with_inclusion() {
    let net = network(16, 4);
    let case = Config::default().case(Problem::Thermal, 10.0).unwrap();
    for boundary in [BoundaryRule::WallFaces, BoundaryRule::Particles] {
        let tn = build(&net, &case, InterfaceRule::Series, boundary);
        let settings = TransientSettings {
            t_initial: 25.0,
            safety: 0.9,
            estimate: StabilityEstimate::Power,
            time_step: None,
            profile_times: vec![],
            stationary_tolerance: Some(1e-9),
            max_steps: 100_000_000,
        };
        let run = solve_transient(&tn, &settings).unwrap();
        let steady = solve_steady(&tn).unwrap();
        let worst = run.end_state_difference(&steady.temperatures);
        assert!(worst < 1e-6, "{boundary:?}: {worst}");
    }
}

#[test]
fn single_inclusion_near_perrins_at_every_contrast() {
    // CI size N = 1024 (stand-in packing, seed 1). Measured worst |DEM/Perrins - 1| over
    // the 13 contrasts: matrix-bound 0.77 % (0.11 % at N = 5041), series 2.78 % (c = 0.01;
    // 1.07 % at N = 5041). CI bands: 1.0 % and 3.5 %; c = 1 is exact.
    let net = network(32, 1);
    let cfg = Config::default();
    for (rule, band) in [
        (InterfaceRule::MatrixBound, 0.010),
        (InterfaceRule::Series, 0.035),
    ] {
        for &c in &PAPER_CONTRASTS {
            let case = cfg.case(Problem::Thermal, c).unwrap();
            let tn = build(&net, &case, rule, BoundaryRule::WallFaces);
            let sol = solve_steady(&tn).unwrap();
            let v = flux_summary(&tn, &sol.temperatures).etc_eq12 / 30.0;
            let exact = perrins_conductivity(c, case.plane().unwrap().fraction());
            let band = if c == 1.0 { 1e-9 } else { band };
            assert!(
                ((v - exact) / exact).abs() < band,
                "{rule:?} c = {c}: {v} vs {exact}"
            );
            // Between the phases' conductivities, on the side of the fibre's.
            assert!(if c < 1.0 {
                v < 1.0 && v > c
            } else {
                v >= 1.0 - 1e-12 && v < c.max(1.0) + 1e-12
            });
        }
    }
}
