//! Rigid fibres (contrast inf) in FE elasticity, and the contrast limits on the
//! conforming mesh and P2 elements. Each test asserts a fact with a stated tolerance:
//! continuity of the limit (c = 1e5, 1e6 approach c = inf like 1/c), rigid motion of the
//! bodies to round-off, a symmetric positive definite tensor, DEM-style and periodic rows
//! equal on a mirror-symmetric cell, the exact square-array conductivity (Rayleigh) and
//! Keller's reciprocity on conforming P2, conforming P2 against the fitted P1 mesh, and
//! clear refusals. The comments give what was measured.

use std::sync::Arc;

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Microstructure, Problem, TopEdge};
use demhom::core::method::Method;
use demhom::core::microstructure::{PeriodicCell, PhaseImage};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fem::assembly::Physics;
use demhom::stages::fem::limits::FibreLimit;
use demhom::stages::fem::p2::{ElementKind, LagrangeMesh};
use demhom::stages::fem::problems::{Bvp, Temperatures};
use demhom::stages::fem::unstructured::UnstructuredProblem;
use demhom::stages::fem::{Diagonal, FemConfig, FemMethod, MeshKind};
use demhom::stages::microstructure::{hexagonal, square_array};

const TEMPS: Temperatures = Temperatures {
    bottom: 25.0,
    top: 100.0,
};

const INF: f64 = f64::INFINITY;

fn config(mesh: MeshKind, n: usize, diagonal: Diagonal) -> Config {
    Config {
        fem: FemConfig {
            mesh_n: n,
            mesh,
            diagonal,
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

fn p2_config(size: f64) -> Config {
    Config {
        fem: FemConfig {
            mesh: MeshKind::Conforming,
            element: ElementKind::P2,
            mesh_size: Some(size),
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

fn case(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Case {
    config.case_on(cell, problem, contrast).unwrap()
}

/// The periodic tensor of `problem` (3 x 3 stiffness, Pa, or 2 x 2 conductivity) divided
/// by the matrix's Young modulus or conductivity.
fn periodic(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Vec<Vec<f64>> {
    let case = case(config, cell, problem, contrast);
    let method = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    let eff = method.solve(&case).unwrap();
    case.normalized_tensor(eff.tensor.as_ref().unwrap())
}

fn stiffness(config: &Config, cell: &Cell, contrast: f64) -> Vec<Vec<f64>> {
    periodic(config, cell, Problem::Shear, contrast)
}

/// The values (normalized) of `fem` or `fem-periodic`.
fn values(
    config: &Config,
    cell: &Cell,
    problem: Problem,
    contrast: f64,
    periodic: bool,
) -> Vec<f64> {
    let method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
    let eff = method
        .solve(&case(config, cell, problem, contrast))
        .unwrap();
    eff.values.iter().map(|(_, v)| *v).collect()
}

fn error_of(
    config: &Config,
    cell: &Cell,
    problem: Problem,
    contrast: f64,
    periodic: bool,
) -> String {
    let method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
    method
        .solve(&case(config, cell, problem, contrast))
        .unwrap_err()
        .to_string()
}

/// Largest entry difference relative to the largest diagonal entry.
fn max_rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let scale = (0..a.len()).map(|i| a[i][i].abs()).fold(0.0, f64::max);
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

/// Symmetric (to `tol` of the largest diagonal) and positive definite (every leading
/// minor > 0).
fn assert_spd(c: &[Vec<f64>], tol: f64) {
    let scale = c[0][0].abs().max(c[1][1].abs()).max(c[2][2].abs());
    for i in 0..3 {
        for j in 0..3 {
            assert!((c[i][j] - c[j][i]).abs() <= tol * scale, "{c:?}");
        }
    }
    let m1 = c[0][0];
    let m2 = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    let m3 = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1])
        - c[0][1] * (c[1][0] * c[2][2] - c[1][2] * c[2][0])
        + c[0][2] * (c[1][0] * c[2][1] - c[1][1] * c[2][0]);
    assert!(m1 > 0.0 && m2 > 0.0 && m3 > 0.0, "{c:?}");
}

/// The paper's cell (one centred fibre, f = 0.196) and the same cell with the fibre moved
/// to the corners (four pieces across the cell boundary, holding the pinned node).
fn paper_and_corner() -> [Cell; 2] {
    let paper = Config::default().cell().unwrap();
    let (lx, ly) = (paper.lx(), paper.ly());
    let corner = Cell::new(
        Microstructure::File,
        paper.geometry.shifted(-0.5 * lx, -0.5 * ly),
        paper.thickness,
    );
    [paper, corner]
}

/// The rigid limit is the limit of the discrete problem: on the paper cell (fitted mesh
/// n = 200) and the corner-shifted one (structured n = 200), the stiffness at c = 1e5 and
/// 1e6 approaches the c = inf one like 1/c (a factor of about 10 per decade; measured
/// paper cell 5.7e-6 then 5.6e-7, corner 5.8e-6 then 5.9e-7), within 2e-6 at
/// c = 1e6. The c = inf stiffness is symmetric to 1e-12 and positive definite, and the two
/// cells, the same composite on different meshes (fitted, stepped), agree to the stepped
/// mesh's accuracy (measured 3.6e-3; bound 1e-2).
#[test]
fn rigid_limit_is_the_limit_of_large_contrasts() {
    let cells = paper_and_corner();
    let mut limits = Vec::new();
    for (cell, mesh) in cells.iter().zip([MeshKind::Fitted, MeshKind::Structured]) {
        let config = config(mesh, 200, Diagonal::Uniform);
        let c = stiffness(&config, cell, INF);
        assert_spd(&c, 1e-12);
        let d_far = max_rel_diff(&c, &stiffness(&config, cell, 1e5));
        let d_near = max_rel_diff(&c, &stiffness(&config, cell, 1e6));
        println!("{mesh:?}: C(inf) = {c:?}; d(1e5) = {d_far:.3e}, d(1e6) = {d_near:.3e}");
        assert!(d_near < 2e-6, "{d_near:.2e}");
        let ratio = d_far / d_near;
        assert!((5.0..20.0).contains(&ratio), "{d_far:.2e} / {d_near:.2e}");
        limits.push(c);
    }
    let gap = max_rel_diff(&limits[0], &limits[1]);
    println!("paper vs corner cell at c = inf: {gap:.3e}");
    assert!(gap < 1e-2, "{gap:.2e}");
}

/// Largest strain of a fibre element of the P1 or P2 nodal displacement `u`, from the
/// element's vertex and mid-edge values, relative to `scale`: zero for a rigid motion
/// (the element's interpolant of u = U + Theta (-y, x) is that motion).
fn fibre_strain(mesh: &LagrangeMesh, u: &[f64], scale: f64) -> f64 {
    let mut worst = 0.0f64;
    for (e, el) in mesh.elements.iter().enumerate() {
        if mesh.phase[e] != 1 {
            continue;
        }
        // Differences along every pair of element nodes: a rigid motion keeps
        // (u_b - u_a) . (x_b - x_a) = 0 for every pair.
        let m = mesh.nodes_per_element();
        for a in 0..m {
            for b in 0..a {
                let (na, nb) = (el[a] as usize, el[b] as usize);
                let dx = [
                    mesh.nodes[nb][0] - mesh.nodes[na][0],
                    mesh.nodes[nb][1] - mesh.nodes[na][1],
                ];
                let du = [u[2 * nb] - u[2 * na], u[2 * nb + 1] - u[2 * na + 1]];
                let len2 = dx[0] * dx[0] + dx[1] * dx[1];
                let stretch = (du[0] * dx[0] + du[1] * dx[1]) / len2;
                worst = worst.max(stretch.abs() / scale);
            }
        }
    }
    worst
}

/// The body nodes move rigidly: every pair of a fibre element's nodes keeps its
/// distance, (u_b - u_a).(x_b - x_a) / |x_b - x_a|^2 below 1e-11 of the applied strain
/// (round-off; measured at most 1.4e-14 on P1, 3.3e-15 on P2), in
/// the periodic load cases and the DEM-style tests, on the fitted P1 mesh (paper cell)
/// and on conforming P2. The same solve at c = 1e3 stretches the fibre elements by more
/// than 1e-4 of the strain (the check can fail).
#[test]
fn body_nodes_move_rigidly() {
    let strain = demhom::stages::fem::problems::APPLIED_STRAIN;
    let paper = &paper_and_corner()[0];
    let method = FemMethod::new(
        config(MeshKind::Fitted, 80, Diagonal::Uniform).fem,
        true,
        &Config::default().homogeneous_test,
    );
    let conforming = FemMethod::new(
        p2_config(0.08).fem,
        true,
        &Config::default().homogeneous_test,
    );
    let fitted_tri = method.tri_mesh(paper).unwrap().0;
    let p2_tri = conforming.tri_mesh(paper).unwrap().0;
    let meshes = [
        Arc::new(LagrangeMesh::new(&fitted_tri, ElementKind::P1).unwrap()),
        Arc::new(LagrangeMesh::new(&p2_tri, ElementKind::P2).unwrap()),
    ];
    let case = Config::default()
        .case_on(paper, Problem::Shear, INF)
        .unwrap();
    let d = [case.matrix.plane_stress_stiffness(), [[0.0; 3]; 3]];
    for mesh in &meshes {
        for bvp in [
            Bvp::PeriodicElastic,
            Bvp::Tension(TopEdge::Plane),
            Bvp::Tension(TopEdge::Free),
            Bvp::Shear,
        ] {
            let p = UnstructuredProblem::with_limit(
                mesh.clone(),
                bvp,
                TEMPS,
                paper.thickness,
                FibreLimit::Rigid,
            )
            .unwrap();
            let s = p.solve(&Physics::Elasticity(d.to_vec())).unwrap();
            for u in &s.nodal {
                let worst = fibre_strain(mesh, u, strain);
                println!(
                    "{:?} {bvp:?}: fibre stretch / strain {worst:.2e}",
                    mesh.kind
                );
                assert!(worst < 1e-11, "{bvp:?}: {worst:.2e}");
            }
        }
        // The same check on a finite contrast fails.
        let soft = UnstructuredProblem::new(mesh.clone(), Bvp::Shear, TEMPS, paper.thickness)
            .unwrap()
            .solve(&Physics::Elasticity(vec![
                d[0],
                d[0].map(|r| r.map(|v| 1e3 * v)),
            ]))
            .unwrap();
        let worst = fibre_strain(mesh, &soft.nodal[0], strain);
        assert!(worst > 1e-4, "c = 1e3: {worst:.2e}");
    }
}

/// On the mirror-symmetric paper cell (fitted mesh n = 200, mirrored diagonal) the
/// DEM-style rows (plane top) equal the periodic ones at c = inf, as at finite contrast:
/// E, nu and G within 1e-10 (measured 2.3e-13 at most). Rigid fibres stiffen: E and
/// G > 1 (measured E = 1.40623, nu = 0.28462, G = 1.31676).
#[test]
fn dem_style_and_periodic_rows_coincide_for_rigid_fibres() {
    let config = config(MeshKind::Fitted, 200, Diagonal::Mirrored);
    let paper = &paper_and_corner()[0];
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let dem = values(&config, paper, problem, INF, false);
        let per = values(&config, paper, problem, INF, true);
        println!("{problem:?}: DEM-style {dem:?}, periodic {per:?}");
        assert!(dem[0] > 1.0, "{dem:?}");
        for (a, b) in dem.iter().zip(&per) {
            assert!((a - b).abs() < 1e-10 * a.abs(), "{problem:?}: {a} vs {b}");
        }
    }
}

/// Conforming P2 (h = 0.02 L) on the square array at f = 0.5: the conductivity at c = 0
/// and c = inf within 1e-6 of Rayleigh (measured 1.8e-7 at c = 0; the error falls like
/// h^4: 3.1e-6, 1.0e-6, 4.3e-7, 1.8e-7 at h = 0.04, 0.03, 0.025, 0.02; 1.4e-7 at
/// c = inf), Keller's sigma(0) sigma(inf) = 1 within 1e-6 (measured 3.1e-7), the
/// DEM-style value equal to the periodic one (mirror-symmetric mesh) within 1e-9.
#[test]
fn conforming_p2_limits_match_rayleigh_and_keller() {
    let config = p2_config(0.02);
    let cell = Cell::new(
        Microstructure::SquareArray,
        square_array(1.0, 0.5).unwrap(),
        1.0,
    );
    let mut product = 1.0;
    for c in [0.0, INF] {
        let exact = rayleigh_conductivity(Lattice::Square, 0.5, c)
            .unwrap()
            .conductivity();
        let k = periodic(&config, &cell, Problem::Thermal, c);
        let err = (k[1][1] - exact).abs() / exact;
        println!("P2 c = {c}: {} vs Rayleigh {exact} ({err:.2e})", k[1][1]);
        assert!(err < 1e-6, "c = {c}: {err:.2e}");
        assert!(k[0][1].abs() < 1e-10 * k[1][1], "{k:?}");
        let dem = values(&config, &cell, Problem::Thermal, c, false)[0];
        assert!((dem - k[1][1]).abs() < 1e-9 * dem, "{dem} vs {}", k[1][1]);
        product *= k[1][1];
    }
    println!("P2 sigma(0) sigma(inf) = {product}");
    assert!((product - 1.0).abs() < 1e-6, "{product}");
}

/// Conforming P2 (h = 0.03 L) on the hexagonal array, whose fibres cross the cell
/// boundary (the cell meshed whole, not as a reflected quarter), at f = 0.5 and 0.7: the
/// periodic conductivity at c = 0 (insulating fibres) and c = inf (perfect conductors)
/// against the exact hexagonal-array value (Rayleigh multipoles), both diagonal entries
/// (the array is isotropic). Measured relative errors (xx, yy): f = 0.5, c = 0: 9.1e-7,
/// 9.0e-7; c = inf: 7.0e-7, 7.0e-7; f = 0.7, c = 0: 1.7e-6, 1.7e-6; c = inf: 1.5e-6,
/// 1.5e-6 (all above the exact value: the conforming solve in the temperature bounds the
/// conductivity from above); sigma(0) sigma(inf) - 1: 1.6e-6 and 3.2e-6. Asserted: within 1e-5 of
/// Rayleigh, and Keller's sigma(0) sigma(inf) = 1 within 2e-5.
#[test]
fn conforming_p2_limits_match_rayleigh_on_the_hexagonal_array() {
    let config = p2_config(0.03);
    for f in [0.5, 0.7] {
        let cell = Cell::new(Microstructure::Hexagonal, hexagonal(1.0, f).unwrap(), 1.0);
        let mut product = 1.0;
        for c in [0.0, INF] {
            let exact = rayleigh_conductivity(Lattice::Hexagonal, f, c)
                .unwrap()
                .conductivity();
            let k = periodic(&config, &cell, Problem::Thermal, c);
            let errors = [(k[0][0] - exact) / exact, (k[1][1] - exact) / exact];
            println!(
                "hexagonal f = {f}, c = {c}: xx {:.10} yy {:.10} Rayleigh {exact:.10}, \
                 relative errors {:.2e} {:.2e}",
                k[0][0], k[1][1], errors[0], errors[1]
            );
            for e in errors {
                assert!(e.abs() < 1e-5, "f = {f}, c = {c}: {e:.2e}");
            }
            product *= k[1][1];
        }
        println!("hexagonal f = {f}: sigma(0) sigma(inf) = {product}");
        assert!((product - 1.0).abs() < 2e-5, "f = {f}: {product}");
    }
}

/// Conforming P2 elasticity (h = 0.04 L) at c = 0 and c = inf against the fitted P1 mesh
/// at n = 400 on the paper cell (entries relative to the largest diagonal one): the
/// fitted mesh's accuracy at n = 400 is of the order of its n = 200 to 400 change
/// (measured 1.4e-4 at c = 0, 2.9e-5 at c = inf; it converges like h^2, and its
/// non-symmetric diagonals leave shear couplings C_13 of 1e-6 and 5e-6 that vanish on
/// the mirror-symmetric conforming mesh), and the two agree within 1e-4 (measured 1.7e-5
/// and 3.0e-5).
#[test]
fn conforming_p2_elasticity_limits_match_fitted_p1() {
    let paper = &paper_and_corner()[0];
    let p2 = p2_config(0.04);
    for c in [0.0, INF] {
        let fine = stiffness(&config(MeshKind::Fitted, 400, Diagonal::Uniform), paper, c);
        let coarse = stiffness(&config(MeshKind::Fitted, 200, Diagonal::Uniform), paper, c);
        let curved = stiffness(&p2, paper, c);
        let change = max_rel_diff(&fine, &coarse);
        let gap = max_rel_diff(&fine, &curved);
        println!("c = {c}: P1 n=400 {fine:?}\n  P2 {curved:?}\n  P1 200->400 {change:.2e}, P2 vs P1 {gap:.2e}");
        assert!(gap < 1e-4, "c = {c}: {gap:.2e}");
    }
}

/// Bad input: a rigid phase that wraps around the torus (a band across the cell) has no
/// finite stiffness; a rigid fibre that meets an edge with an imposed displacement (the
/// corner-shifted fibre in the DEM-style tension and shear tests) is refused, both with
/// a message that says why.
#[test]
fn percolating_and_loaded_rigid_fibres_are_refused() {
    let config = config(MeshKind::Structured, 8, Diagonal::Uniform);
    let band = PhaseImage {
        nx: 8,
        ny: 8,
        labels: (0..64)
            .map(|k| u8::from((2..4).contains(&(k / 8))))
            .collect(),
    };
    let cell = Cell::new(
        Microstructure::File,
        PeriodicCell::with_image(1.0, 1.0, band),
        1.0,
    );
    let e = error_of(&config, &cell, Problem::Shear, INF, true);
    assert!(
        e.contains("connected path") && e.contains("stiffness is infinite"),
        "{e}"
    );
    let corner = &paper_and_corner()[1];
    let config = self::config(MeshKind::Structured, 40, Diagonal::Uniform);
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let e = error_of(&config, corner, problem, INF, false);
        assert!(
            e.contains("rigid fibre") && e.contains("loaded edges"),
            "{e}"
        );
    }
    let e = error_of(&p2_config(0.1), corner, Problem::Shear, INF, false);
    assert!(
        e.contains("rigid fibre") && e.contains("loaded edges"),
        "{e}"
    );
}
