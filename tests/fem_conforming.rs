//! The conforming periodic mesh and the P1 / P2 elements of the unstructured FE path:
//! patch tests, P2 convergence against the exact square-array conductivity, periodicity
//! (shift invariance, symmetric positive definite tensors), the hexagonal array's
//! isotropy, DEM-style against periodic rows, and bad input. The printed lines give the
//! measured numbers; the accuracy bar of the reference solutions is in the #[ignore]
//! tests at the end (`cargo test --release --test fem_conforming -- --ignored`).

use std::sync::Arc;

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Effective, Microstructure, Problem, Property, TopEdge};
use demhom::core::method::Method;
use demhom::core::microstructure::{Circle, PeriodicCell};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fem::assembly::Physics;
use demhom::stages::fem::conforming::{conforming_mesh, is_mirror_symmetric};
use demhom::stages::fem::p2::{ElementKind, LagrangeMesh, TriMesh};
use demhom::stages::fem::problems::{Bvp, Outcome, Temperatures};
use demhom::stages::fem::unstructured::UnstructuredProblem;
use demhom::stages::fem::{Diagonal, FemConfig, FemMethod, Mesh, MeshKind};
use demhom::stages::microstructure::{hexagonal, random, square_array, RandomFibres};

const TEMPS: Temperatures = Temperatures {
    bottom: 25.0,
    top: 100.0,
};

const KINDS: [ElementKind; 2] = [ElementKind::P1, ElementKind::P2];

fn lagrange(cell: &PeriodicCell, h: f64, kind: ElementKind) -> Arc<LagrangeMesh> {
    let (tri, _) = conforming_mesh(cell, h).unwrap();
    Arc::new(LagrangeMesh::new(&tri, kind).unwrap())
}

/// Periodic conductivity tensor (matrix conductivity 1, fibre `contrast`) and unknowns.
fn periodic_k(mesh: &Arc<LagrangeMesh>, contrast: f64) -> ([[f64; 2]; 2], usize) {
    let p = UnstructuredProblem::new(mesh.clone(), Bvp::PeriodicThermal, TEMPS, 1.0).unwrap();
    let s = p.solve(&Physics::Conduction(vec![1.0, contrast])).unwrap();
    match s.outcome {
        Outcome::ConductivityTensor(k) => (k, s.dofs),
        other => panic!("unexpected {other:?}"),
    }
}

fn random_geometry(seed: u64) -> PeriodicCell {
    random(1.0, &RandomFibres::new(0.3, 8, 0.2, seed))
        .unwrap()
        .cell
}

fn config(mesh: MeshKind, element: ElementKind, size: f64) -> Config {
    Config {
        fem: FemConfig {
            mesh,
            element,
            mesh_size: Some(size),
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

fn method(config: &Config, periodic: bool) -> FemMethod {
    FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test)
}

fn case(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Case {
    config.case_on(cell, problem, contrast).unwrap()
}

fn solve(config: &Config, periodic: bool, cell: &Cell, problem: Problem, c: f64) -> Effective {
    method(config, periodic)
        .solve(&case(config, cell, problem, c))
        .unwrap()
}

fn extra(eff: &Effective, key: &str) -> f64 {
    *eff.info
        .extra
        .get(key)
        .unwrap_or_else(|| panic!("no diagnostic {key} in {:?}", eff.info.extra))
}

/// a. Patch tests. A homogeneous random cell (fibres present as phase labels, contrast 1)
/// on the conforming mesh, P1 and P2 (curved elements included): the DEM-style thermal
/// field is the exact linear one at every node, every DEM-style test gives the matrix
/// values and the periodic tensors the matrix laws (measured <= 4e-14 relative; band
/// 1e-10). A two-phase laminate (interface on mesh lines, heat across it): the piecewise
/// linear temperature and the series conductivity 2 k1 k2 / (k1 + k2) are exact
/// (measured 1e-15; band 1e-11).
#[test]
fn patch_tests_conforming_p1_p2() {
    let geometry = random_geometry(3);
    let cell = Cell::new(Microstructure::Random, geometry.clone(), 1.0);
    for kind in KINDS {
        let mesh = lagrange(&geometry, 0.08, kind);
        assert!(mesh.curved.iter().any(|&c| c) == (kind == ElementKind::P2));
        let p = UnstructuredProblem::new(mesh.clone(), Bvp::Thermal, TEMPS, 1.0).unwrap();
        let s = p.solve(&Physics::Conduction(vec![3.0, 3.0])).unwrap();
        let err = mesh
            .nodes
            .iter()
            .zip(&s.nodal[0])
            .map(|(q, t)| (t - (25.0 + 75.0 * q[1])).abs())
            .fold(0.0, f64::max);
        println!("{kind:?}: linear temperature, max nodal error {err:.2e}");
        assert!(err < 1e-10, "{kind:?}: {err}");
        let config = config(MeshKind::Conforming, kind, 0.08);
        let m = config.matrix();
        for problem in [
            Problem::Thermal,
            Problem::Tension {
                top: TopEdge::Plane,
            },
            Problem::Tension { top: TopEdge::Free },
            Problem::Shear,
        ] {
            let eff = solve(&config, false, &cell, problem, 1.0);
            let mut checks = eff.values.clone();
            if problem == Problem::Thermal {
                checks.push((Property::Conductivity, extra(&eff, "conductivity_x")));
            }
            if let Problem::Tension { .. } = problem {
                checks.push((Property::Young, extra(&eff, "young_y")));
                checks.push((Property::Poisson, extra(&eff, "poisson_yx")));
            }
            for (property, v) in checks {
                let exact = if property == Property::Poisson {
                    m.poisson
                } else {
                    1.0
                };
                println!("{kind:?} {problem:?} {property:?}: {v} (exact {exact})");
                assert!((v - exact).abs() < 1e-10, "{kind:?} {problem:?}: {v}");
            }
        }
        for problem in [Problem::Thermal, Problem::Shear] {
            let c = case(&config, &cell, problem, 1.0);
            let eff = method(&config, true).solve(&c).unwrap();
            let t = c.normalized_tensor(eff.tensor.as_ref().unwrap());
            let exact: Vec<Vec<f64>> = if problem == Problem::Thermal {
                vec![vec![1.0, 0.0], vec![0.0, 1.0]]
            } else {
                let d = c.matrix.plane_stress_stiffness();
                d.iter()
                    .map(|r| r.iter().map(|v| v / c.matrix.young).collect())
                    .collect()
            };
            let diff = t
                .iter()
                .flatten()
                .zip(exact.iter().flatten())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!("{kind:?} periodic {problem:?}: max tensor error {diff:.2e}");
            assert!(diff < 1e-10, "{kind:?} {problem:?}: {t:?}");
        }
    }
    // Laminate: lower half phase 0 (k = 1), upper half phase 1 (k = 7).
    let mut grid = Mesh::rectangular(1.0, 1.0, 8, 8, Diagonal::Uniform).unwrap();
    grid.set_phases(|_, y| u8::from(y > 0.5));
    let tri = TriMesh::from_mesh(&grid);
    let (k1, k2) = (1.0, 7.0);
    for kind in KINDS {
        let mesh = Arc::new(LagrangeMesh::new(&tri, kind).unwrap());
        let p = UnstructuredProblem::new(mesh.clone(), Bvp::Thermal, TEMPS, 1.0).unwrap();
        let s = p.solve(&Physics::Conduction(vec![k1, k2])).unwrap();
        let Outcome::Conductivity { value, .. } = s.outcome else {
            panic!()
        };
        let series = 2.0 * k1 * k2 / (k1 + k2);
        // T continuous, k dT/dy equal: slopes g1 = 2 dT k2 / (k1 + k2), g2 = g1 k1 / k2.
        let g1 = 2.0 * 75.0 * k2 / (k1 + k2);
        let g2 = g1 * k1 / k2;
        let exact = |y: f64| {
            if y <= 0.5 {
                25.0 + g1 * y
            } else {
                25.0 + 0.5 * g1 + g2 * (y - 0.5)
            }
        };
        let err = mesh
            .nodes
            .iter()
            .zip(&s.nodal[0])
            .map(|(q, t)| (t - exact(q[1])).abs())
            .fold(0.0, f64::max);
        println!(
            "{kind:?} laminate: conductivity {value} (series {series}), nodal error {err:.2e}"
        );
        assert!((value - series).abs() < 1e-11 * series);
        assert!(err < 1e-11 * 100.0);
    }
}

/// b. P2 convergence: one fibre at f = 0.4 in the unit square, contrast 10, periodic
/// conductivity against the exact square-array value (Rayleigh multipoles), h = 0.1 to
/// 0.0125 (the centred fibre: reflected quarter meshes). Measured errors: P2 8.6e-5,
/// 5.6e-6, 3.5e-7, 2.2e-8 (fitted rate 3.97); P1 3.7e-3, 8.6e-4, 3.2e-4, 1.0e-4 (rate
/// 1.70, pre-asymptotic: the unstructured meshes of successive levels are not nested). Asserted: the least-squares
/// rate of log(error) in log(h) >= 2 for P2 with the error falling at every halving, and
/// >= 1.5 for P1.
#[test]
fn p2_converges_at_least_like_h_squared() {
    let (f, c) = (0.4, 10.0);
    let exact = rayleigh_conductivity(Lattice::Square, f, c)
        .unwrap()
        .conductivity();
    let geometry = square_array(1.0, f).unwrap();
    let mut rates = Vec::new();
    for kind in KINDS {
        let mut errors = Vec::new();
        for h in [0.1, 0.05, 0.025, 0.0125] {
            let mesh = lagrange(&geometry, h, kind);
            let (k, dofs) = periodic_k(&mesh, c);
            let err = (k[0][0] - exact).abs();
            println!(
                "{kind:?} h {h}: {dofs} unknowns, k_xx {:.12}, error {err:.3e}",
                k[0][0]
            );
            errors.push((h, err));
        }
        // Least-squares slope of log(error) against log(h) over the levels above 1e-9.
        let pts: Vec<(f64, f64)> = errors
            .iter()
            .filter(|(_, e)| *e > 1e-9)
            .map(|(h, e)| (h.ln(), e.ln()))
            .collect();
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        println!("{kind:?}: fitted rate {slope:.2} over {} levels", pts.len());
        rates.push((kind, slope, errors));
    }
    for (kind, slope, errors) in rates {
        let least = if kind == ElementKind::P2 { 2.0 } else { 1.5 };
        assert!(slope >= least, "{kind:?}: rate {slope}");
        if kind == ElementKind::P2 {
            // and the error falls at every halving
            assert!(errors.windows(2).all(|w| w[1].1 < w[0].1 || w[1].1 < 1e-9));
        }
    }
}

/// c. Periodicity: the periodic tensor of a random cell is unchanged by a shift of the
/// fibres by a fraction of a period (each shift meshes differently, so they agree to the
/// discretization error: measured max differences 2.9e-6, 1.0e-5, 3.5e-6 with P2 at
/// h = 0.04, band 2e-5), and it is symmetric to round-off (Galerkin orthogonality, measured 1e-15; band
/// 1e-10) and positive definite.
#[test]
fn periodic_tensor_is_shift_invariant_symmetric_positive() {
    let geometry = random_geometry(5);
    let (k0, _) = periodic_k(&lagrange(&geometry, 0.04, ElementKind::P2), 10.0);
    for (dx, dy) in [(0.31, 0.17), (0.5, 0.5), (0.13, 0.71)] {
        let shifted = geometry.shifted(dx, dy);
        let (k, _) = periodic_k(&lagrange(&shifted, 0.04, ElementKind::P2), 10.0);
        let diff = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| (k[i][j] - k0[i][j]).abs())
            .fold(0.0, f64::max);
        println!("shift ({dx}, {dy}): {k:?}, max difference {diff:.3e}");
        assert!(diff < 2e-5, "shift ({dx}, {dy}): {k:?} vs {k0:?}");
        assert!((k[0][1] - k[1][0]).abs() < 1e-10);
        assert!(k[0][0] > 0.0 && k[0][0] * k[1][1] - k[0][1] * k[1][0] > 0.0);
    }
}

/// d. Hexagonal arrays (the rectangular period, fibres crossing the boundary) are
/// isotropic. As generated (fibres at (Lx/4, Ly/4) and (3 Lx/4, 3 Ly/4)) the cell is not
/// mirror symmetric about the cell's midlines, its Delaunay mesh has neither the lattice's
/// 60-degree rotation nor its mirrors, so xx = yy and xy = 0 hold to the discretization
/// error. Conforming P2 at h = 0.03, measured: f = 0.5, c = 10: |xx - yy| 1.3e-9, |xy|
/// 1.0e-8, xx - exact 9.3e-7; f = 0.7, c = 100: |xx - yy| 3.5e-7, |xy| 3.0e-7, xx -
/// exact 7.3e-6 (relative 1.3e-6). Asserted relative to the exact value: |xx - yy| and
/// |xy| < 1e-7, xx within 3e-6. Shifted by (Lx/4, Ly/4) the cell is mirror symmetric, the
/// mesh a reflected quarter, and xy vanishes to round-off (measured 7e-15, 1.8e-14;
/// asserted 1e-12) while |xx - yy| stays at the mesh accuracy (3.8e-8, 5.4e-8: no mesh of
/// the rectangular period has the 60-degree rotation).
#[test]
fn hexagonal_array_is_isotropic() {
    for (f, c) in [(0.5, 10.0), (0.7, 100.0)] {
        let geometry = hexagonal(1.0, f).unwrap();
        let (k, dofs) = periodic_k(&lagrange(&geometry, 0.03, ElementKind::P2), c);
        let exact = rayleigh_conductivity(Lattice::Hexagonal, f, c)
            .unwrap()
            .conductivity();
        println!(
            "f {f} c {c}: {dofs} unknowns, xx {:.10} yy {:.10} xy {:.2e} yx {:.2e}, \
             |xx - yy| {:.2e}, xx - exact {:.2e}",
            k[0][0],
            k[1][1],
            k[0][1],
            k[1][0],
            (k[0][0] - k[1][1]).abs(),
            k[0][0] - exact
        );
        assert!((k[0][0] - k[1][1]).abs() < 1e-7 * exact);
        assert!(k[0][1].abs() < 1e-7 * exact);
        assert!((k[0][0] - exact).abs() < 3e-6 * exact);
        // The same array shifted by (Lx/4, Ly/4): fibres at the centre and the corners,
        // mirror symmetric, so the quarter mesh is reflected and xy vanishes to round-off.
        let centred = geometry.shifted(0.25, 0.25 * 3f64.sqrt());
        assert!(is_mirror_symmetric(&centred) && !is_mirror_symmetric(&geometry));
        let (kc, _) = periodic_k(&lagrange(&centred, 0.03, ElementKind::P2), c);
        println!(
            "centred: xx {:.10} yy {:.10} xy {:.2e}, |xx - yy| {:.2e}, xx - exact {:.2e}",
            kc[0][0],
            kc[1][1],
            kc[0][1],
            (kc[0][0] - kc[1][1]).abs(),
            kc[0][0] - exact
        );
        assert!(kc[0][1].abs() < 1e-12 * exact && kc[1][0].abs() < 1e-12 * exact);
        assert!((kc[0][0] - kc[1][1]).abs() < 1e-7 * exact);
        assert!((kc[0][0] - exact).abs() < 3e-6 * exact);
    }
}

/// d''. Isotropy of the hexagonal array to 1e-8 at f = 0.7, c = 100 on the general
/// (not mirror-symmetric) cell: |xx - yy| is a difference of two discretization errors,
/// so it does not fall monotonically with h, but it stays below the error of xx itself.
/// Measured relative |xx - yy| / xx with conforming P2 (unknowns): h = 0.03 6.7e-8
/// (13619), 0.028 6.8e-9, 0.025 5.3e-11, 0.022 4.4e-10, 0.02 6.1e-10, 0.018 3.2e-9,
/// 0.016 3.2e-9, 0.015 2.5e-9, 0.012 2.5e-10 (85755), 0.01 1.7e-10, 0.008 1.5e-11;
/// |xx - exact| / exact at 0.012: 3.2e-8 (and 6.2e-9 at 0.008). These are the command
/// line's cell; this test's mesh at h = 0.012 (85775 unknowns, about 2 s in release):
/// |xx - yy| / xx 1.5e-10, |xy| / xx 1.1e-10, 3.2e-8 from exact. Asserted: |xx - yy| and
/// |xy| < 1e-8 xx, |xx - exact| < 1e-7 exact.
#[test]
fn hexagonal_array_is_isotropic_to_1e8_at_h_0012() {
    let (f, c, h) = (0.7, 100.0, 0.012);
    let geometry = hexagonal(1.0, f).unwrap();
    assert!(!is_mirror_symmetric(&geometry));
    let (k, dofs) = periodic_k(&lagrange(&geometry, h, ElementKind::P2), c);
    let exact = rayleigh_conductivity(Lattice::Hexagonal, f, c)
        .unwrap()
        .conductivity();
    let anisotropy = (k[0][0] - k[1][1]).abs() / k[0][0];
    println!(
        "h {h}: {dofs} unknowns, |xx - yy| / xx {anisotropy:.2e}, |xy| / xx {:.2e}, \
         (xx - exact) / exact {:.2e}",
        k[0][1].abs() / k[0][0],
        (k[0][0] - exact) / exact
    );
    assert!(anisotropy < 1e-8, "{k:?}");
    assert!(k[0][1].abs() < 1e-8 * k[0][0] && k[1][0].abs() < 1e-8 * k[0][0]);
    assert!((k[0][0] - exact).abs() < 1e-7 * exact);
}

/// d'. A mirror-symmetric cell gets a mirror-symmetric mesh: every node's images under
/// x -> Lx - x and y -> Ly - y are nodes (to one rounding), and opposite cell edges carry the same
/// node positions (exactly) for the symmetric and the general construction.
#[test]
fn meshes_are_symmetric_and_periodic() {
    let single = square_array(1.0, 0.4).unwrap();
    let (mesh, q) = conforming_mesh(&single, 0.05).unwrap();
    println!("single fibre quarter-reflected mesh: {q:?}");
    // Positions on a 1e-12 grid (neighbouring cells accepted): a reflected node is 1 - x,
    // its mirror 1 - (1 - x), equal to x within one rounding.
    let key = |x: f64, y: f64| ((x * 1e12).floor() as i64, (y * 1e12).floor() as i64);
    let set: std::collections::HashSet<(i64, i64)> =
        mesh.nodes.iter().map(|p| key(p[0], p[1])).collect();
    let near = |x: f64, y: f64| {
        let (i, j) = key(x, y);
        (-1..=1).any(|a| (-1..=1).any(|b| set.contains(&(i + a, j + b))))
    };
    for p in &mesh.nodes {
        assert!(near(1.0 - p[0], p[1]), "{p:?}");
        assert!(near(p[0], 1.0 - p[1]), "{p:?}");
    }
    for geometry in [single, random_geometry(7)] {
        let (mesh, _) = conforming_mesh(&geometry, 0.05).unwrap();
        let edge = |pick: &dyn Fn([f64; 2]) -> Option<f64>| {
            let mut v: Vec<u64> = mesh
                .nodes
                .iter()
                .filter_map(|&p| pick(p))
                .map(f64::to_bits)
                .collect();
            v.sort_unstable();
            v
        };
        let bottom = edge(&|p| (p[1] == 0.0).then_some(p[0]));
        let top = edge(&|p| (p[1] == 1.0).then_some(p[0]));
        let left = edge(&|p| (p[0] == 0.0).then_some(p[1]));
        let right = edge(&|p| (p[0] == 1.0).then_some(p[1]));
        assert!(bottom == top && left == right && bottom.len() > 10);
    }
}

/// e. DEM-style and periodic rows: for the centred fibre (mirror symmetric cell, meshed as
/// a reflected quarter) they coincide to round-off (band 1e-11 relative), and they
/// differ for random cells by far more (measured at P2, h = 0.04, c = 10: seed 1
/// lambda_y 3.6e-2, lambda_x -9.4e-3; seed 2 -1.7e-2 and 8.1e-2; asserted > 1e-4).
#[test]
fn dem_style_and_periodic_rows() {
    let config = config(MeshKind::Conforming, ElementKind::P2, 0.04);
    let cell = Cell::single(1.0, 0.3, 1.0);
    let dem = solve(&config, false, &cell, Problem::Thermal, 10.0);
    let per = solve(&config, true, &cell, Problem::Thermal, 10.0);
    let (a, b) = (
        dem.get(Property::Conductivity).unwrap(),
        per.get(Property::Conductivity).unwrap(),
    );
    println!(
        "centred fibre: DEM-style {a:.10}, periodic {b:.10}, difference {:.2e}",
        a - b
    );
    assert!((a - b).abs() < 1e-11 * b);
    for seed in [1, 2] {
        let cell = Cell::new(Microstructure::Random, random_geometry(seed), 1.0);
        let dem = solve(&config, false, &cell, Problem::Thermal, 10.0);
        let c = case(&config, &cell, Problem::Thermal, 10.0);
        let per = method(&config, true).solve(&c).unwrap();
        let k = c.normalized_tensor(per.tensor.as_ref().unwrap());
        let (y, x) = (
            dem.get(Property::Conductivity).unwrap(),
            extra(&dem, "conductivity_x"),
        );
        println!(
            "seed {seed}: DEM-style lambda_y {y:.6} vs periodic {:.6} ({:.2e}), lambda_x \
             {x:.6} vs {:.6} ({:.2e})",
            k[1][1],
            y - k[1][1],
            k[0][0],
            x - k[0][0]
        );
        assert!((y - k[1][1]).abs() > 1e-4 && (x - k[0][0]).abs() > 1e-4);
    }
}

/// f. Mesh quality and reporting: the answer's diagnostics carry the element count, the
/// smallest angle (>= 20 degrees asked of the refinement where constraints allow;
/// asserted > 20) and the inclusion area error of the polygon (O((h / r)^2): measured
/// -2.3e-2 for fibres of radius 0.11 at h = 0.05, asserted below 5e-2) and of the curved
/// P2 elements (O((h / r)^4): asserted 100 times smaller).
#[test]
fn mesh_figures_are_reported() {
    let cell = Cell::new(Microstructure::Random, random_geometry(4), 1.0);
    for kind in KINDS {
        let config = config(MeshKind::Conforming, kind, 0.05);
        let eff = solve(&config, true, &cell, Problem::Thermal, 10.0);
        let angle = extra(&eff, "min_angle_deg");
        let polygon = extra(&eff, "inclusion_area_error");
        let element = extra(&eff, "element_inclusion_area_error");
        println!(
            "{kind:?}: {} triangles, min angle {angle:.2}, polygon area error {polygon:.2e}, \
             element area error {element:.2e}, graded gaps {}",
            extra(&eff, "triangles"),
            extra(&eff, "graded_gaps")
        );
        assert!(angle > 20.0);
        assert!(polygon < 0.0 && polygon.abs() < 5e-2);
        if kind == ElementKind::P2 {
            assert!(element.abs() < 1e-2 * polygon.abs(), "{kind:?}: {element}");
        } else {
            assert_eq!(element, polygon);
        }
    }
}

/// g. Bad input: fibres closer than the mesh can grade to are refused with a message
/// naming the gap; a narrow but meshable gap is refined locally and reported; a phase
/// image asks for the structured mesh; a fibre through a cell corner or nearly tangent to
/// a cell edge is refused. P2 on the structured mesh of an image works (pixels).
#[test]
fn bad_input_is_refused_or_refined() {
    let two = |gap: f64| {
        PeriodicCell::with_circles(
            1.0,
            1.0,
            vec![
                Circle {
                    centre: [0.3, 0.5],
                    radius: 0.15,
                },
                Circle {
                    centre: [0.6 + gap, 0.5],
                    radius: 0.15,
                },
            ],
        )
    };
    let err = conforming_mesh(&two(1e-7), 0.05).unwrap_err().to_string();
    println!("{err}");
    assert!(
        err.contains("apart") && err.contains("--mesh-size"),
        "{err}"
    );
    let (mesh, q) = conforming_mesh(&two(2e-3), 0.05).unwrap();
    println!("gap 2e-3: {q:?}");
    assert!(q.graded_features >= 2 && q.smallest_size < 1e-3);
    assert!(mesh.triangles.len() > 100);
    let (k, _) = periodic_k(
        &Arc::new(LagrangeMesh::new(&mesh, ElementKind::P2).unwrap()),
        10.0,
    );
    assert!(k[0][0].is_finite() && k[0][0] > 1.0);
    let corner = PeriodicCell::with_circles(
        1.0,
        1.0,
        vec![Circle {
            centre: [0.1, 0.1],
            radius: 0.02f64.sqrt(),
        }],
    );
    let err = conforming_mesh(&corner, 0.05).unwrap_err().to_string();
    println!("{err}");
    assert!(err.contains("corner"), "{err}");
    let tangent = PeriodicCell::with_circles(
        1.0,
        1.0,
        vec![Circle {
            centre: [0.5, 0.2 + 1e-9],
            radius: 0.2,
        }],
    );
    let err = conforming_mesh(&tangent, 0.05).unwrap_err().to_string();
    println!("{err}");
    assert!(err.contains("tangent"), "{err}");
    let image = demhom::core::microstructure::PhaseImage {
        nx: 8,
        ny: 8,
        labels: (0..64).map(|k| u8::from((k % 8) < 3)).collect(),
    };
    let image_cell = PeriodicCell::with_image(1.0, 1.0, image);
    let err = conforming_mesh(&image_cell, 0.1).unwrap_err().to_string();
    assert!(err.contains("pixels"), "{err}");
    // Images: the structured mesh is the pixels; P2 on it gives the laminate's parallel
    // and series values of the striped image exactly (3 of 8 columns k = 5).
    let cell = Cell::new(Microstructure::File, image_cell, 1.0);
    let mut config = config(MeshKind::Structured, ElementKind::P2, 0.5);
    config.fem.mesh_size = None;
    config.fem.mesh_n = 8;
    let c = case(&config, &cell, Problem::Thermal, 5.0);
    let eff = method(&config, true).solve(&c).unwrap();
    let k = c.normalized_tensor(eff.tensor.as_ref().unwrap());
    let (fr, c5) = (3.0 / 8.0, 5.0);
    let series = 1.0 / (fr / c5 + (1.0 - fr));
    let parallel = fr * c5 + (1.0 - fr);
    println!("image P2: {k:?}, series {series}, parallel {parallel}");
    assert!((k[0][0] - series).abs() < 1e-10 && (k[1][1] - parallel).abs() < 1e-10);
}

/// h. The two-level check reports the change and a Richardson error estimate that
/// bounds the true error of the coarse value (single fibre, P2, h = 0.1: printed).
#[test]
fn refine_check_estimates_the_error() {
    let mut config = config(MeshKind::Conforming, ElementKind::P2, 0.1);
    config.fem.refine_check = true;
    let cell = Cell::single(1.0, 0.35, 1.0);
    let c = case(&config, &cell, Problem::Thermal, 10.0);
    let eff = method(&config, true).solve(&c).unwrap();
    let v = eff.get(Property::Conductivity).unwrap();
    let f = std::f64::consts::PI * 0.35 * 0.35;
    let exact = rayleigh_conductivity(Lattice::Square, f, 10.0)
        .unwrap()
        .conductivity();
    let estimate = eff.info.error_estimate.unwrap();
    println!(
        "value {v:.10}, exact {exact:.10}, true error {:.3e}, estimate {estimate:.3e}, \
         change {:.3e}",
        (v - exact).abs(),
        extra(&eff, "refine_change_conductivity")
    );
    assert!(estimate > 0.5 * (v - exact).abs() && estimate < 3.0 * (v - exact).abs());
}

/// h'. The two-level check at the limits c = 0 and inf (both levels solve the limit:
/// pores, perfectly conducting fibres): the same cell and mesh, the estimate against the
/// true error of the coarse value (Rayleigh). Measured (P2, h = 0.1): c = 0 true error
/// 3.99e-5, estimate 3.95e-5; c = inf 1.56e-4 and 1.55e-4. Asserted: the estimate within
/// a factor 0.5 ... 3 of the true error, as at c = 10.
#[test]
fn refine_check_estimates_the_error_at_the_limits() {
    let mut config = config(MeshKind::Conforming, ElementKind::P2, 0.1);
    config.fem.refine_check = true;
    let cell = Cell::single(1.0, 0.35, 1.0);
    let f = std::f64::consts::PI * 0.35 * 0.35;
    for contrast in [0.0, f64::INFINITY] {
        let c = case(&config, &cell, Problem::Thermal, contrast);
        let m = method(&config, true);
        assert!(m.takes_contrast(&Problem::Thermal, contrast));
        let eff = m.solve(&c).unwrap();
        let v = eff.get(Property::Conductivity).unwrap();
        let exact = rayleigh_conductivity(Lattice::Square, f, contrast)
            .unwrap()
            .conductivity();
        let estimate = eff.info.error_estimate.unwrap();
        println!(
            "c = {contrast}: value {v:.10}, exact {exact:.10}, true error {:.3e}, \
             estimate {estimate:.3e}",
            (v - exact).abs()
        );
        assert!(
            estimate > 0.5 * (v - exact).abs() && estimate < 3.0 * (v - exact).abs(),
            "c = {contrast}"
        );
    }
}

/// Accuracy bar: single fibre (the paper's f = pi 0.3^2), conductivity at c = 0.01 and
/// 100, P2 conforming within 1e-6 of exact with <= 2e5 unknowns; square array f = 0.6 and
/// hexagonal f = 0.8 at c = 100 within 1e-5 (normalized values). Measured at h = 0.02
/// (17807, 17807, 17695 unknowns): 9.5e-8, 2.2e-7, 8.6e-7; hexagonal at h = 0.02 (30751
/// unknowns) 5.9e-6, so it runs at h = 0.012: 7.8e-7 with 85691 unknowns.
#[test]
fn accuracy_bar_conductivity() {
    let r = 0.3;
    let f = std::f64::consts::PI * r * r;
    let cases = [
        (Lattice::Square, f, 0.01, 1e-6, 0.02),
        (Lattice::Square, f, 100.0, 1e-6, 0.02),
        (Lattice::Square, 0.6, 100.0, 1e-5, 0.02),
        (Lattice::Hexagonal, 0.8, 100.0, 1e-5, 0.012),
    ];
    for (lattice, f, c, band, h) in cases {
        let geometry = match lattice {
            Lattice::Square => square_array(1.0, f).unwrap(),
            Lattice::Hexagonal => hexagonal(1.0, f).unwrap(),
        };
        let exact = rayleigh_conductivity(lattice, f, c).unwrap().conductivity();
        let (k, dofs) = periodic_k(&lagrange(&geometry, h, ElementKind::P2), c);
        let err = (k[0][0] - exact).abs().max((k[1][1] - exact).abs());
        println!(
            "{} f {f:.4} c {c}: h {h}, {dofs} unknowns, xx {:.10} yy {:.10}, exact {exact:.10}, \
             error {err:.2e} (relative {:.2e})",
            lattice.name(),
            k[0][0],
            k[1][1],
            err / exact
        );
        assert!(dofs <= 200_000);
        assert!(err < band, "{}: {err}", lattice.name());
    }
}

/// Accuracy bar, elasticity: single fibre, contrast 10, P2 conforming (h = 0.02, 35334
/// unknowns) against fitted P1 at n = 700 (979998 unknowns), periodic stiffness
/// normalized by E_m: within 1e-5 (measured max difference 3.3e-6, mostly the P1 error:
/// its C_13 is 1.2e-6 where the exact value is 0 by symmetry). About 20 s.
#[test]
#[ignore]
fn accuracy_bar_elasticity_against_fitted_p1() {
    let cell = Cell::single(1.0, 0.3, 1.0);
    let problem = Problem::Shear;
    let conforming = config(MeshKind::Conforming, ElementKind::P2, 0.02);
    let mut fitted = config(MeshKind::Fitted, ElementKind::P1, 0.5);
    fitted.fem.mesh_size = None;
    fitted.fem.mesh_n = 700;
    let tensor = |config: &Config| {
        let c = case(config, &cell, problem, 10.0);
        let eff = method(config, true).solve(&c).unwrap();
        (
            c.normalized_tensor(eff.tensor.as_ref().unwrap()),
            eff.info.dofs,
        )
    };
    let (a, da) = tensor(&conforming);
    let (b, db) = tensor(&fitted);
    let diff = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!("P2 conforming ({da:?} unknowns) {a:?}\nfitted P1 n=700 ({db:?}) {b:?}\nmax difference {diff:.2e}");
    assert!(diff < 1e-5);
}

/// i. Dense random cells (30 fibres at f = 0.5, gaps down to 0.05 r, h = L / 100): every
/// triangle keeps an angle of at least 5 degrees. The smallest angles measured (seeds 1 to
/// 5: 20.5, 20.9, 6.7, 24.6, 7.1 degrees) sit where a fibre cuts a cell edge at a shallow
/// angle, which a conforming mesh must reproduce (its input angle); before the local size
/// was made periodic a fibre grazing the right edge left an unrefined left edge and a
/// 0.64-degree sliver.
#[test]
fn dense_random_cells_have_no_slivers() {
    for seed in 1..6 {
        let g = random(0.035, &RandomFibres::new(0.5, 30, 0.05, seed))
            .unwrap()
            .cell;
        let (_, q) = conforming_mesh(&g, 0.00035).unwrap();
        println!("seed {seed}: {q:?}, narrowest gap {:?}", g.smallest_gap());
        assert!(q.min_angle_deg > 5.0, "seed {seed}: {q:?}");
    }
}

/// j. The command line: `--mesh conforming --element p2 --mesh-size 0.05 --refine-check`
/// on the paper's cell gives the periodic conductivity within 1e-5 (relative) of the
/// exact value with the mesh figures and the error estimate in the json line; a mesh
/// size out of range is one clear error line.
#[test]
fn command_line_options() {
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_demhom"))
            .args(args)
            .output()
            .expect("run demhom")
    };
    let out = run(&[
        "thermal",
        "--method",
        "fem-periodic",
        "--contrast",
        "10",
        "--mesh",
        "conforming",
        "--element",
        "p2",
        "--mesh-size",
        "0.05",
        "--refine-check",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = String::from_utf8_lossy(&out.stdout);
    println!("{line}");
    let json: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    let f = Config::default().cell().unwrap().geometry.fraction();
    let exact = rayleigh_conductivity(Lattice::Square, f, 10.0)
        .unwrap()
        .conductivity();
    let value = json["value"].as_f64().unwrap();
    assert!((value - exact).abs() < 1e-5 * exact, "{value} vs {exact}");
    for key in [
        "min_angle_deg",
        "triangles",
        "inclusion_area_error",
        "error_estimate",
    ] {
        assert!(json[key].as_f64().is_some(), "no {key} in {line}");
    }
    let est = json["error_estimate"].as_f64().unwrap();
    assert!(est > 0.0 && est < 1e-5 * exact);
    let out = run(&[
        "thermal",
        "--method",
        "fem-periodic",
        "--mesh",
        "conforming",
        "--mesh-size",
        "0.9",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("mesh_size") && !err.contains("panicked"));
}

/// The periodic tensor does not depend on where the cell's edges cut the fibres: a cell
/// the conforming mesher refuses (a fibre within 1e-9 of tangent to an edge, another
/// crossing an edge next to a corner) is meshed shifted, the shift is reported, and the
/// tensor equals that of the same fibres placed to mesh directly (measured 5e-8; band
/// 1e-5, the discretization error of two different P2 meshes at h = 0.02 L). The
/// DEM-style problem, whose edges are part of the question, still refuses it.
#[test]
fn a_cell_refused_by_the_mesher_is_meshed_shifted_for_the_periodic_problem() {
    let config = config(MeshKind::Conforming, ElementKind::P2, 0.02);
    let base = config.cell().unwrap();
    let side = base.lx();
    let circles = |d: [f64; 2]| {
        Cell::new(
            Microstructure::File,
            PeriodicCell::with_circles(
                side,
                side,
                [([0.5, 0.2 + 1e-9], 0.2), ([0.08, 0.93], 0.1)]
                    .iter()
                    .map(|&(c, r)| Circle {
                        centre: [(c[0] + d[0]) * side, (c[1] + d[1]) * side],
                        radius: r * side,
                    })
                    .collect(),
            ),
            base.thickness,
        )
    };
    let refused = circles([0.0, 0.0]);
    let direct = circles([0.13, 0.31]);
    assert!(conforming_mesh(&refused.geometry, 0.02 * side).is_err());
    let shifted = solve(&config, true, &refused, Problem::Thermal, 10.0);
    let reference = solve(&config, true, &direct, Problem::Thermal, 10.0);
    assert!(shifted.info.extra.contains_key("cell_shift_x_m"));
    assert!(!reference.info.extra.contains_key("cell_shift_x_m"));
    let (a, b) = (shifted.tensor.unwrap(), reference.tensor.unwrap());
    let scale = a[0][0].max(a[1][1]);
    let worst = (0..2)
        .flat_map(|i| (0..2).map(move |j| (i, j)))
        .map(|(i, j)| (a[i][j] - b[i][j]).abs() / scale)
        .fold(0.0, f64::max);
    println!("shifted against direct: {worst:.1e}");
    assert!(worst < 1e-5, "{a:?} vs {b:?}");
    let dem_style = method(&config, false).solve(&case(&config, &refused, Problem::Thermal, 10.0));
    assert!(dem_style.is_err());
}

/// The README's conforming P2 command with no `--mesh-size` (the conforming mesh's own
/// default size, not the structured mesh's `mesh_n`) on the square array: it runs, and
/// at c = 0.01 and 100 its answer is within 1e-6 (relative) of the exact Rayleigh
/// conductivity, and its `--refine-check` estimate states its error to within a factor 2.
#[test]
fn readme_default_conforming_p2_command_is_within_its_stated_error() {
    let readme = include_str!("../README.md");
    let prefix = "demhom thermal --method fem-periodic --microstructure square-array --mesh conforming --element p2";
    let line = readme
        .lines()
        .find(|l| l.starts_with(prefix) && !l.contains("--mesh-size"))
        .expect("the README lists the default conforming P2 command");
    let command = line.split('#').next().unwrap_or_default();
    let args: Vec<&str> = command.split_whitespace().skip(1).collect();
    assert!(
        args.contains(&"--refine-check") && args.contains(&"json"),
        "{line}"
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_demhom"))
        .args(&args)
        .output()
        .expect("run demhom");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut square = Config::default();
    square.cell.microstructure = Microstructure::SquareArray.into();
    let fraction = square.cell().unwrap().geometry.fraction();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut contrasts = Vec::new();
    for line in stdout.lines() {
        let json: serde_json::Value = serde_json::from_str(line).unwrap();
        let c = json["contrast"].as_f64().unwrap();
        let exact = rayleigh_conductivity(Lattice::Square, fraction, c)
            .unwrap()
            .conductivity();
        let value = json["value"].as_f64().unwrap();
        let estimate = json["error_estimate"].as_f64().unwrap();
        println!(
            "c = {c}: {value} against {exact}: error {:.2e}, estimate {estimate:.2e}, {} unknowns, {} s",
            value - exact,
            json["dofs"],
            json["seconds"]
        );
        assert!((value - exact).abs() <= 1e-6 * exact, "{line}");
        // The Richardson estimate states the error to within a factor 2.
        assert!((value - exact).abs() <= 2.0 * estimate, "{line}");
        contrasts.push(c);
    }
    assert_eq!(contrasts, [0.01, 100.0]);
}
