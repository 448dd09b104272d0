//! Single inclusion: the DEM lattice's normalized E (tension, `plane` top) and G (shear)
//! against a reference that solves the same boundary value problem.
//!
//! Reference: a test-local P1 finite-element solve (structured mesh of 2 n^2 triangles,
//! phase by triangle centroid, plane stress, the same edge conditions as the DEM tests:
//! for this mirror-symmetric cell they are the periodic 1/S11 and C66 problems), written
//! here independently of the crate. Its convergence is checked (n = 100 and 200 agree
//! within 0.6 % at c = 100), and the paper-size test cross-checks it against the crate's
//! FE (`fem`, fitted mesh, n = 300): within 0.5 % (0.42 % at c = 100).
//!
//! CI: the synthetic 40 x 40 network (1600 particles, jittered grid: not isotropic, its
//! G at c = 1 is already 7.65 % below E / 2 (1 + nu)); default rule `matrix-bound`:
//! measured worst E -0.91 %, G -9.96 % (both c = 0.01), bands 2 % and 12 %. Paper size
//! (LS packing, N = 5000, seed 1; measured E -0.62 %, G -4.6 %, both c = 0.01; bands 5 %,
//! the paper's claim, and 6 %): `cargo test --release --test dem_elastic_single_inclusion
//! -- --ignored --nocapture` (about a minute; or set `DEM_ELASTIC_NETWORK` to a network
//! JSON).

use demhom::app::config::Config;
use demhom::core::case::{Case, Material, Problem, TopEdge};
use demhom::stages::dem::elastic::{
    calibrate, calibration_target, case_parameters, solve_network, DemElasticConfig, ElasticSolver,
    InterfaceRule,
};
use demhom::stages::tessellation::{synthetic_packing, tessellate, Network};
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};

/// P1 plane-stress FE of the cell with the DEM test's boundary conditions; returns E (Pa)
/// for tension (plane top) or G (Pa) for shear.
fn fe_reference(case: &Case, n: usize) -> f64 {
    let l = case.plane().unwrap().lx();
    let h = l / n as f64;
    let nodes = (n + 1) * (n + 1);
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let delta = 1e-3 * l;
    // DOF map: Some(value) prescribed, None free; the top u_y shares one unknown (tension).
    let mut fixed: Vec<Option<f64>> = vec![None; 2 * nodes];
    let tension = matches!(case.problem, Problem::Tension { .. });
    for j in 0..=n {
        for i in 0..=n {
            let k = id(i, j);
            if tension {
                if i == 0 {
                    fixed[2 * k] = Some(0.0);
                }
                if i == n {
                    fixed[2 * k] = Some(delta);
                }
                if j == 0 {
                    fixed[2 * k + 1] = Some(0.0);
                }
            } else {
                if j == 0 {
                    fixed[2 * k] = Some(0.0);
                }
                if i == 0 {
                    fixed[2 * k + 1] = Some(0.0);
                }
                if j == n {
                    fixed[2 * k] = Some(delta);
                }
                if i == n {
                    fixed[2 * k + 1] = Some(delta);
                }
            }
        }
    }
    let mut index = vec![usize::MAX; 2 * nodes];
    let mut free = 0;
    let mut top = usize::MAX;
    for j in 0..=n {
        for i in 0..=n {
            for c in 0..2 {
                let d = 2 * id(i, j) + c;
                if fixed[d].is_some() {
                    continue;
                }
                if tension && c == 1 && j == n {
                    if top == usize::MAX {
                        top = free;
                        free += 1;
                    }
                    index[d] = top;
                } else {
                    index[d] = free;
                    free += 1;
                }
            }
        }
    }
    let mut trip = Vec::new();
    let mut rhs = vec![0.0; free];
    let mut elements = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            elements.push([a, b, c]);
            elements.push([a, c, d]);
        }
    }
    let pos = |k: usize| [(k % (n + 1)) as f64 * h, (k / (n + 1)) as f64 * h];
    let mut ke_all = Vec::with_capacity(elements.len());
    for el in &elements {
        let p: Vec<[f64; 2]> = el.iter().map(|&k| pos(k)).collect();
        let cx = (p[0][0] + p[1][0] + p[2][0]) / 3.0;
        let cy = (p[0][1] + p[1][1] + p[2][1]) / 3.0;
        let m: &Material = case.material_at(cx, cy).unwrap();
        let dm = m.plane_stress_stiffness();
        let area2 =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        let bx = [p[1][1] - p[2][1], p[2][1] - p[0][1], p[0][1] - p[1][1]];
        let by = [p[2][0] - p[1][0], p[0][0] - p[2][0], p[1][0] - p[0][0]];
        let mut bm = [[0.0; 6]; 3];
        for q in 0..3 {
            bm[0][2 * q] = bx[q] / area2;
            bm[1][2 * q + 1] = by[q] / area2;
            bm[2][2 * q] = by[q] / area2;
            bm[2][2 * q + 1] = bx[q] / area2;
        }
        let mut ke = [[0.0; 6]; 6];
        for r in 0..6 {
            for s in 0..6 {
                let mut v = 0.0;
                for x in 0..3 {
                    for y in 0..3 {
                        v += bm[x][r] * dm[x][y] * bm[y][s];
                    }
                }
                ke[r][s] = v * 0.5 * area2 * case.plane().unwrap().thickness;
            }
        }
        let dofs: Vec<usize> = el.iter().flat_map(|&k| [2 * k, 2 * k + 1]).collect();
        for r in 0..6 {
            if fixed[dofs[r]].is_some() {
                continue;
            }
            let p = index[dofs[r]];
            for s in 0..6 {
                match fixed[dofs[s]] {
                    Some(v) => rhs[p] -= ke[r][s] * v,
                    None => {
                        let q = index[dofs[s]];
                        if p >= q {
                            trip.push(Triplet::new(p, q, ke[r][s]));
                        }
                    }
                }
            }
        }
        ke_all.push((dofs, ke));
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(free, free, &trip).unwrap();
    let llt = Llt::try_new_with_symbolic(
        faer::sparse::linalg::solvers::SymbolicLlt::try_new(a.symbolic(), Side::Lower).unwrap(),
        a.as_ref(),
        Side::Lower,
    )
    .unwrap();
    let mut x = Mat::<f64>::from_fn(free, 1, |r, _| rhs[r]);
    llt.solve_in_place(x.as_mut());
    let u: Vec<f64> = (0..2 * nodes)
        .map(|d| fixed[d].unwrap_or_else(|| x[(index[d], 0)]))
        .collect();
    let mut g = vec![0.0; 2 * nodes];
    for (dofs, ke) in &ke_all {
        for r in 0..6 {
            g[dofs[r]] += (0..6).map(|s| ke[r][s] * u[dofs[s]]).sum::<f64>();
        }
    }
    let e = case.plane().unwrap().thickness;
    if tension {
        let rx: f64 = (0..=n).map(|j| g[2 * id(n, j)]).sum();
        rx / (l * e) / (delta / l)
    } else {
        let rx: f64 = (0..=n).map(|i| g[2 * id(i, n)]).sum();
        let ry: f64 = (0..=n).map(|j| g[2 * id(n, j) + 1]).sum();
        0.5 * (rx + ry) / (l * e) / (2.0 * delta / l)
    }
}

fn network(per_side: usize) -> Network {
    let packing = synthetic_packing(per_side, 0.035, 0.45, 7).unwrap();
    tessellate(&packing).unwrap()
}

/// Relative differences DEM - FE at each contrast, for E and G, and the interface rule.
fn compare(network: &Network, rule: InterfaceRule, fe_n: usize) -> Vec<(f64, f64, f64)> {
    let config = Config::default();
    let cfg = DemElasticConfig {
        interface: rule,
        ..DemElasticConfig::default()
    };
    let m = config.matrix();
    let cal = calibrate(
        network,
        config.cell().unwrap(),
        &calibration_target(&cfg, m.young, m.poisson),
    )
    .unwrap();
    // E_M exact by linearity, nu_M inverted to 1e-9 (stages::dem::elastic::calibration).
    assert!((cal.young / m.young - 1.0).abs() < 1e-9);
    assert!((cal.poisson - m.poisson).abs() < 2e-9);
    let mut out = Vec::new();
    for &c in &config.sweep.contrasts {
        let mut rel = [0.0; 2];
        for (k, problem) in [
            Problem::Tension {
                top: TopEdge::Plane,
            },
            Problem::Shear,
        ]
        .into_iter()
        .enumerate()
        {
            let case = config.case(problem, c).unwrap();
            let p = case_parameters(&case, &cal, rule).unwrap();
            let sol = solve_network(network, &case, &p, &cfg, ElasticSolver::Static, None).unwrap();
            let dem = sol.effective(&case).unwrap().values[0].1;
            let fe = case.normalize(
                if k == 0 {
                    demhom::core::case::Property::Young
                } else {
                    demhom::core::case::Property::Shear
                },
                fe_reference(&case, fe_n),
            );
            rel[k] = (dem - fe) / fe;
            println!(
                "{rule:?} {} c = {c}: DEM {dem:.5} FE {fe:.5} rel {:+.4}",
                problem.name(),
                rel[k]
            );
        }
        out.push((c, rel[0], rel[1]));
    }
    out
}

#[test]
fn fe_reference_is_converged_and_exact_when_homogeneous() {
    let config = Config::default();
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let homogeneous = config.case(problem, 1.0).unwrap();
        let v = fe_reference(&homogeneous, 20);
        let exact = if let Problem::Shear = problem {
            homogeneous.matrix.shear()
        } else {
            homogeneous.matrix.young
        };
        assert!((v / exact - 1.0).abs() < 1e-10, "{problem:?} {v}");
        let case = config.case(problem, 100.0).unwrap();
        // The staircase fibre makes the error first order in h, so a / b - 1 estimates
        // the error of the n = 200 reference itself (measured 0.42 % tension, 0.27 %
        // shear: the 0.6 % band); the ignored paper-size test finds the same 0.42 % between
        // that reference and the crate's fitted-mesh FE (n = 300).
        let (a, b) = (fe_reference(&case, 100), fe_reference(&case, 200));
        eprintln!(
            "{problem:?} c = 100: n = 100 {a:e}, n = 200 {b:e}, ratio - 1 {:+.2e}",
            a / b - 1.0
        );
        assert!((a / b - 1.0).abs() < 6e-3, "{problem:?}: {a} vs {b}");
    }
}

#[test]
fn single_inclusion_within_band_of_fe_ci_size() {
    // Synthetic 40 x 40 network (deterministic), default rule `matrix-bound`: measured
    // worst E -0.91 % (c = 0.01), G -9.96 % (c = 0.01; -7.65 % already at c = 1: the
    // jittered grid is not isotropic, G != E / 2 (1 + nu)). The `series` rule (two
    // half-beams split at the fibre circle): E -2.48 %, G -12.47 %. Bands 2 % and 12 %,
    // about 1 % and 2 % above the measured worst; both rules coincide for c >= 1 (by the
    // definition of matrix-bound), below it matrix-bound is the closer of the two.
    let net = network(40);
    let series = compare(&net, InterfaceRule::Series, 120);
    let matrix_bound = compare(&net, InterfaceRule::MatrixBound, 120);
    for (m, s) in matrix_bound.iter().zip(&series) {
        let (c, re, rg) = *m;
        assert!(re.abs() < 0.02, "E at c = {c}: {re:+.4}");
        assert!(rg.abs() < 0.12, "G at c = {c}: {rg:+.4}");
        if c >= 1.0 {
            assert_eq!(m, s, "the rules differ at c = {c}");
        } else {
            assert!(
                re.abs() < s.1.abs() && rg.abs() < s.2.abs(),
                "c = {c}: {m:?} vs {s:?}"
            );
        }
    }
}

/// The paper-size network: the Lubachevsky-Stillinger packing of 5000 particles (about
/// 13 minutes on a loaded 2-core machine), or the network JSON named by
/// `DEM_ELASTIC_NETWORK` (written by `demhom::stages::tessellation::output::write_network_json`).
fn paper_network() -> Network {
    if let Ok(path) = std::env::var("DEM_ELASTIC_NETWORK") {
        return demhom::stages::tessellation::output::read_network_json(std::path::Path::new(
            &path,
        ))
        .unwrap();
    }
    let mut config = Config::default();
    config.packing.particles = 5000;
    demhom::stages::tessellation::packed_network(
        &demhom::core::context::RunContext::default(),
        &config.packing,
        config.cell.side,
    )
    .unwrap()
    .1
    .clone()
}

#[test]
#[ignore = "paper size: cargo test --release --test dem_elastic_single_inclusion -- --ignored --nocapture"]
fn single_inclusion_within_five_percent_of_fe_n5000() {
    let net = paper_network();
    // Cross-check of the test-local reference with the crate's FE (fitted mesh, n = 300,
    // same boundary conditions), at the extreme contrasts.
    let mut config = Config::default();
    config.fem.mesh_n = 300;
    config.fem.mesh = demhom::stages::fem::MeshKind::Fitted;
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let fem = demhom::app::registry::find(&config, "fem", &problem).unwrap();
        for c in [0.01, 100.0] {
            let case = config.case(problem, c).unwrap();
            let crate_fe = fem.solve(&case).unwrap().values[0].1;
            let local = case.normalize(
                if let Problem::Shear = problem {
                    demhom::core::case::Property::Shear
                } else {
                    demhom::core::case::Property::Young
                },
                fe_reference(&case, 200),
            );
            println!("{} c = {c}: crate FE (fitted, n = 300) {crate_fe:.5}, local FE (n = 200) {local:.5}", problem.name());
            // The local FE's staircase fibre: measured 0.42 % at c = 100 (tension), the
            // largest of the four; the convergence test above allows 0.6 % between
            // n = 100 and 200.
            assert!((crate_fe / local - 1.0).abs() < 0.005);
        }
    }
    let harmonic = compare(&net, InterfaceRule::Harmonic, 200);
    let series = compare(&net, InterfaceRule::Series, 200);
    let matrix_bound = compare(&net, InterfaceRule::MatrixBound, 200);
    let worst = |v: &[(f64, f64, f64)]| {
        v.iter().fold((0.0f64, 0.0f64), |(a, b), r| {
            (a.max(r.1.abs()), b.max(r.2.abs()))
        })
    };
    println!(
        "worst |DEM - FE| / FE: matrix-bound {:?}, series {:?}, harmonic {:?}",
        worst(&matrix_bound),
        worst(&series),
        worst(&harmonic)
    );
    // The paper's claim (5.4 % between its DEM and FE Young moduli), rounded to 5 %: E
    // within it at every contrast with the default rule `matrix-bound` (measured 0.62 %,
    // c = 0.01; `series` 1.7 %, harmonic 1.77 %). The paper makes no claim on G; measured
    // 4.6 % at c = 0.01 (`series` 6.2 %; 1.65 % of it already at c = 1, the homogeneous
    // lattice's own shear offset), band 6 %.
    for (c, re, rg) in matrix_bound {
        assert!(re.abs() < 0.05, "E at c = {c}: {re:+.4}");
        assert!(rg.abs() < 0.06, "G at c = {c}: {rg:+.4}");
    }
}
