//! Unit tests of the beam lattice on hand-made networks (no packing needed).

use super::beam::{local_stiffness, mul6, series_stiffness, to_global, BeamSection};
use super::fixtures::grid_network;
use super::*;
use crate::core::case::{Cell, Material, TopEdge};

fn material(young: f64) -> Material {
    Material {
        conductivity: 30.0,
        density: 2600.0,
        specific_heat: 900.0,
        young,
        poisson: 0.3,
    }
}

fn cell(side: f64) -> Cell {
    Cell::single(side, 0.25 * side, 1.0)
}

fn params(r_mu: f64, e: f64, c: f64) -> BeamParameters {
    BeamParameters {
        r_mu,
        e_mu_matrix: e,
        e_mu_inclusion: e * c,
        interface: InterfaceRule::Series,
        section: SectionRule::Radii,
    }
}

fn case(problem: Problem, c: f64) -> Case {
    Case::single_inclusion(cell(1.0), material(1e9), 0.3, c, problem).unwrap()
}

/// Closed form of the frame element for each unit end displacement or rotation, in the
/// bond's own axes (n, t), rotated by hand: the global force is F_n n + F_t t.
#[test]
fn one_beam_matches_the_frame_element_closed_form() {
    let (e, r_mu, ri, rj, thick) = (70e9, 0.4, 1.0e-3, 1.4e-3, 0.5);
    let angle: f64 = 0.7;
    let (n, t) = ([angle.cos(), angle.sin()], [-angle.sin(), angle.cos()]);
    let length = 2.3e-3;
    let s = BeamSection::new(r_mu, ri, rj, thick);
    let h = r_mu * 0.5 * (ri + rj);
    assert!((s.area - thick * h).abs() < 1e-18);
    assert!((s.inertia - thick * h.powi(3) / 12.0).abs() < 1e-24);
    let (ea, ei) = (e * s.area / length, e * s.inertia);
    let k = to_global(&local_stiffness(e, s, length), n);
    // Each unit motion: (global displacement vector, expected [F_n^i, F_t^i, M_i, F_n^j, F_t^j, M_j]).
    let l = length;
    let cases: Vec<([f64; 6], [f64; 6])> = vec![
        (
            [n[0], n[1], 0.0, 0.0, 0.0, 0.0],
            [ea, 0.0, 0.0, -ea, 0.0, 0.0],
        ),
        (
            [0.0, 0.0, 0.0, n[0], n[1], 0.0],
            [-ea, 0.0, 0.0, ea, 0.0, 0.0],
        ),
        (
            [t[0], t[1], 0.0, 0.0, 0.0, 0.0],
            [
                0.0,
                12.0 * ei / l.powi(3),
                6.0 * ei / l.powi(2),
                0.0,
                -12.0 * ei / l.powi(3),
                6.0 * ei / l.powi(2),
            ],
        ),
        (
            [0.0, 0.0, 0.0, t[0], t[1], 0.0],
            [
                0.0,
                -12.0 * ei / l.powi(3),
                -6.0 * ei / l.powi(2),
                0.0,
                12.0 * ei / l.powi(3),
                -6.0 * ei / l.powi(2),
            ],
        ),
        (
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [
                0.0,
                6.0 * ei / l.powi(2),
                4.0 * ei / l,
                0.0,
                -6.0 * ei / l.powi(2),
                2.0 * ei / l,
            ],
        ),
        (
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            [
                0.0,
                6.0 * ei / l.powi(2),
                2.0 * ei / l,
                0.0,
                -6.0 * ei / l.powi(2),
                4.0 * ei / l,
            ],
        ),
    ];
    for (u, f) in cases {
        let g = mul6(&k, &u);
        let expect = [
            f[0] * n[0] + f[1] * t[0],
            f[0] * n[1] + f[1] * t[1],
            f[2],
            f[3] * n[0] + f[4] * t[0],
            f[3] * n[1] + f[4] * t[1],
            f[5],
        ];
        let scale = expect.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for r in 0..6 {
            assert!(
                (g[r] - expect[r]).abs() <= 1e-12 * scale,
                "component {r}: {} vs {}",
                g[r],
                expect[r]
            );
        }
    }
}

#[test]
fn series_beam_reduces_to_the_uniform_beam_and_adds_axial_flexibilities() {
    let s = BeamSection::new(0.5, 1e-3, 1e-3, 1.0);
    let l = 2e-3;
    let uniform = local_stiffness(5e9, s, l);
    let split = series_stiffness(5e9, 5e9, s, l, 0.3);
    for r in 0..6 {
        for c in 0..6 {
            assert!(
                (uniform[r][c] - split[r][c]).abs()
                    <= 1e-9 * uniform[2][2].abs().max(uniform[1][1])
            );
        }
    }
    let (ea, eb, t) = (5e9, 80e9, 0.35);
    let k = series_stiffness(ea, eb, s, l, t);
    let axial = 1.0 / (t * l / (ea * s.area) + (1.0 - t) * l / (eb * s.area));
    assert!((k[0][0] - axial).abs() < 1e-12 * axial);
    // Cantilever fixed at j, unit tip force at i along t: deflection of the two-segment beam,
    // w = P/3 [ (a^3)/EaI ... ] by the unit-load method: integral of M^2 / EI along the beam.
    let a = t * l;
    let flex_exact =
        a.powi(3) / (3.0 * ea * s.inertia) + (l.powi(3) - a.powi(3)) / (3.0 * eb * s.inertia);
    // Condense: free DOFs (u_t^i, theta_i) of the 6x6 with j clamped.
    let m = nalgebra::Matrix2::new(k[1][1], k[1][2], k[2][1], k[2][2]);
    let flex = m.try_inverse().unwrap()[(0, 0)];
    assert!(
        (flex - flex_exact).abs() < 1e-9 * flex_exact,
        "{flex} vs {flex_exact}"
    );
}

#[test]
fn free_lattice_stiffness_is_symmetric_psd_with_three_rigid_modes() {
    let net = grid_network(5, 1.0);
    let lat = Lattice::new(&net, &cell(1.0), &params(0.6, 2e9, 10.0)).unwrap();
    let k = lat.dense_stiffness();
    let norm = k.abs().max();
    assert!((&k - k.transpose()).abs().max() <= 1e-14 * norm);
    let eig = k.symmetric_eigen();
    let mut ev: Vec<f64> = eig.eigenvalues.iter().cloned().collect();
    ev.sort_by(f64::total_cmp);
    let zeros = ev.iter().filter(|v| v.abs() <= 1e-10 * norm).count();
    assert_eq!(zeros, 3, "lowest eigenvalues {:?}", &ev[..5]);
    assert!(ev[3] > 1e-6 * norm, "fourth eigenvalue {}", ev[3]);
    // The rigid motions are zero-energy: translations and rotation about the origin.
    let n = lat.len();
    let mut g = vec![0.0; 3 * n];
    for mode in 0..3 {
        let mut u = vec![0.0; 3 * n];
        for k in 0..n {
            let [x, y] = lat.centres[k];
            match mode {
                0 => u[3 * k] = 1.0,
                1 => u[3 * k + 1] = 1.0,
                _ => {
                    u[3 * k] = -y;
                    u[3 * k + 1] = x;
                    u[3 * k + 2] = 1.0;
                }
            }
        }
        lat.apply(&u, &mut g);
        assert!(g.iter().all(|v| v.abs() <= 1e-12 * norm), "mode {mode}");
    }
}

fn solve_grid(problem: Problem, solver: ElasticSolver, c: f64, n: usize) -> ElasticSolution {
    let net = grid_network(n, 1.0);
    let cfg = DemElasticConfig::default();
    solve_network(
        &net,
        &case(problem, c),
        &params(0.5, 1e9, c),
        &cfg,
        solver,
        None,
    )
    .unwrap()
}

#[test]
fn edges_and_gauges_of_the_grid() {
    let net = grid_network(6, 1.2);
    let e = Edges::new(&net).unwrap();
    assert_eq!(e.left, (0..6).map(|j| 6 * j).collect::<Vec<_>>());
    assert_eq!(e.right, (0..6).map(|j| 6 * j + 5).collect::<Vec<_>>());
    assert_eq!(e.bottom, (0..6).collect::<Vec<_>>());
    assert_eq!(e.top, (30..36).collect::<Vec<_>>());
    assert!((e.gauge_x - 1.0).abs() < 1e-14 && (e.gauge_y - 1.0).abs() < 1e-14);
}

#[test]
fn work_of_the_reactions_equals_the_strain_energy() {
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Tension { top: TopEdge::Free },
        Problem::Shear,
    ] {
        let sol = solve_grid(problem, ElasticSolver::Static, 5.0, 8);
        let (energy, work) = (sol.strain_energy(), sol.reaction_work());
        assert!(
            ((energy - work) / energy).abs() < 1e-10,
            "{problem:?}: {energy} vs {work}"
        );
        // Equilibrium of the unknowns: the residual is round-off of the reactions.
        let rmax = sol.reactions().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // (summed over the DOFs sharing an unknown: the `plane` top edge).
        let mut residual = vec![0.0; sol.constraints.free];
        for (g, d) in sol.g.iter().zip(&sol.constraints.map) {
            if let loading::Dof::Free(p) = d {
                residual[*p] += g;
            }
        }
        assert!(
            residual.iter().all(|r| r.abs() < 1e-9 * rmax),
            "{problem:?}"
        );
    }
}

#[test]
fn plane_top_has_one_common_displacement_and_zero_resultant() {
    let sol = solve_grid(
        Problem::Tension {
            top: TopEdge::Plane,
        },
        ElasticSolver::Static,
        20.0,
        8,
    );
    let top = &sol.constraints.edges.top;
    let v0 = sol.u[3 * top[0] + 1];
    assert!(v0 < 0.0, "the top contracts");
    assert!(top.iter().all(|&k| sol.u[3 * k + 1] == v0));
    let resultant: f64 = top.iter().map(|&k| sol.g[3 * k + 1]).sum();
    assert!(resultant.abs() < 1e-9 * sol.measured.reaction.abs());
}

#[test]
fn static_and_explicit_agree_on_tension_and_shear() {
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        for c in [1.0, 10.0] {
            let s = solve_grid(problem, ElasticSolver::Static, c, 10);
            let x = solve_grid(problem, ElasticSolver::Explicit, c, 10);
            let rel = ((x.measured.modulus - s.measured.modulus) / s.measured.modulus).abs();
            // The explicit run stops at a residual of 1e-7 of the prescribed forces; the
            // moduli follow to that order times the conditioning (the disordered 400-
            // particle network of tests/dem_elastic_solvers.rs: 2.1e-7 at worst): 1e-5.
            assert!(
                rel < 1e-5,
                "{problem:?} c = {c}: static {} explicit {} ({rel:.1e})",
                s.measured.modulus,
                x.measured.modulus
            );
            if let Problem::Tension { .. } = problem {
                assert!((x.measured.poisson - s.measured.poisson).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn bad_input_gives_clear_errors() {
    let net = grid_network(4, 1.0);
    let cl = cell(1.0);
    for r in [0.0, -0.1, 1.5, f64::NAN] {
        let e = Lattice::new(&net, &cl, &params(r, 1e9, 1.0)).unwrap_err();
        assert!(e.to_string().contains("r_mu"), "{e}");
    }
    for em in [0.0, -1e9, f64::INFINITY] {
        let e = Lattice::new(&net, &cl, &params(0.5, em, 1.0)).unwrap_err();
        assert!(e.to_string().contains("E_mu"), "{e}");
    }
    let edges = Edges::new(&net).unwrap();
    let e = Constraints::new(Problem::Shear, 0.0, net.centres.len(), edges).unwrap_err();
    assert!(e.to_string().contains("delta"), "{e}");
    // An isolated particle: remove every bond of particle 5.
    let mut lonely = net.clone();
    lonely.bonds.retain(|b| b.i != 5 && b.j != 5);
    let e = Lattice::new(&lonely, &cl, &params(0.5, 1e9, 1.0)).unwrap_err();
    assert!(e.to_string().contains("no bond"), "{e}");
    let mut cfg = DemElasticConfig {
        r_mu: MicroParameter::Value(1.2),
        ..Default::default()
    };
    assert!(cfg.validate().is_err());
    cfg.r_mu = MicroParameter::Value(0.5);
    cfg.e_mu = MicroParameter::Value(-3.0);
    assert!(cfg.validate().is_err());
    cfg.e_mu = MicroParameter::Calibrate(Calibrate::Calibrate);
    cfg.strain = 0.0;
    assert!(cfg.validate().is_err());
}

#[test]
fn calibration_is_linear_in_e_mu_and_inverts_exactly() {
    let net = grid_network(10, 1.0);
    let mut target = CalibrationTarget {
        young: 65e9,
        poisson: 0.0,
        fixed_r_mu: None,
        fixed_e_mu: None,
        r_grid: vec![0.1, 0.3, 0.5, 0.7, 0.9],
        e_grid: vec![2e9, 30e9, 1000e9],
        strain: 1e-3,
        section: SectionRule::Radii,
    };
    // Aim inside the range this lattice reaches.
    let test =
        calibration::HomogeneousTest::new(&net, cell(1.0), 1e-3, SectionRule::Radii).unwrap();
    let (lo, hi) = (
        test.measure(0.9, 1e9).unwrap().poisson,
        test.measure(0.1, 1e9).unwrap().poisson,
    );
    target.poisson = 0.5 * (lo + hi);
    let cal = calibrate(&net, cell(1.0), &target).unwrap();
    let (ratio_spread, nu_spread) = cal.linearity();
    assert!(ratio_spread < 1e-10, "E_M / E_mu spread {ratio_spread}");
    assert!(nu_spread < 1e-10, "nu_M spread {nu_spread}");
    assert!((cal.young - 65e9).abs() < 1e-6 * 65e9);
    assert!((cal.poisson - target.poisson).abs() < 1e-6);
    let again = test.measure(cal.r_mu, cal.e_mu).unwrap();
    assert!((again.young - cal.young).abs() < 1e-9 * cal.young);
    assert!(cal.csv().lines().count() == 1 + 15);
    // Out of reach: a clear error.
    target.poisson = 0.49;
    assert!(calibrate(&net, cell(1.0), &target).is_err());
}

#[test]
fn config_parses_calibrate_and_numbers() {
    let text = "r_mu = 0.4\ne_mu = \"calibrate\"\ninterface = \"harmonic\"\n";
    let c: DemElasticConfig = toml::from_str(text).unwrap();
    assert_eq!(c.r_mu, MicroParameter::Value(0.4));
    assert_eq!(c.e_mu, MicroParameter::Calibrate(Calibrate::Calibrate));
    assert_eq!(c.interface, InterfaceRule::Harmonic);
    let back = toml::to_string(&DemElasticConfig::default()).unwrap();
    let d: DemElasticConfig = toml::from_str(&back).unwrap();
    assert_eq!(d, DemElasticConfig::default());
    assert!(MicroParameter::parse("nope").is_err());
}

#[test]
fn explicit_solver_at_its_step_limit_reports_not_converged() {
    let net = grid_network(6, 1.0);
    let cfg = DemElasticConfig {
        explicit_max_steps: 50,
        ..DemElasticConfig::default()
    };
    let e = solve_network(
        &net,
        &case(Problem::Shear, 1.0),
        &params(0.5, 1e9, 1.0),
        &cfg,
        ElasticSolver::Explicit,
        None,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            crate::core::error::Error::NotConverged { iterations: 50, .. }
        ),
        "{e}"
    );
}
