//! Exactness of the P1 finite elements: patch tests, homogeneous cell, laminate, symmetry
//! of the centred fibre, and bad input. CI sizes (n <= 60); all run in a few seconds.

use std::sync::Arc;

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Problem, Property, TopEdge};
use demhom::core::method::Method;
use demhom::stages::fem::assembly::{Constraint, DofMap, Physics};
use demhom::stages::fem::problems::{solve_dirichlet, Bvp, Outcome, Prepared, Temperatures};
use demhom::stages::fem::{physics_of, Diagonal, FemConfig, FemMethod, Mesh, MeshKind};

const TEMPS: Temperatures = Temperatures {
    bottom: 25.0,
    top: 100.0,
};

fn unit_cell() -> Cell {
    Cell::single(1.0, 0.25, 1.0)
}

fn meshes() -> Vec<(&'static str, Mesh)> {
    let cell = unit_cell();
    vec![
        (
            "structured uniform",
            Mesh::for_cell(&cell, 12, MeshKind::Structured, Diagonal::Uniform).unwrap(),
        ),
        (
            "structured mirrored",
            Mesh::for_cell(&cell, 12, MeshKind::Structured, Diagonal::Mirrored).unwrap(),
        ),
        (
            "fitted uniform",
            Mesh::for_cell(&cell, 40, MeshKind::Fitted, Diagonal::Uniform).unwrap(),
        ),
        (
            "fitted mirrored",
            Mesh::for_cell(&cell, 40, MeshKind::Fitted, Diagonal::Mirrored).unwrap(),
        ),
    ]
}

fn on_boundary(mesh: &Mesh, k: usize) -> bool {
    mesh.on_boundary(k)
}

/// A linear temperature imposed on the boundary is reproduced inside to round-off
/// (both phases have the same conductivity, so the linear field is the exact solution).
#[test]
fn patch_test_linear_temperature() {
    let exact = |p: [f64; 2]| 3.0 + 2.0 * p[0] - 5.0 * p[1];
    for (name, mesh) in meshes() {
        assert!(mesh.min_area_ratio() > 0.0, "{name}: inverted triangle");
        let dofs = DofMap::build(mesh.nodes.len(), 1, |k, _| {
            if on_boundary(&mesh, k) {
                Constraint::Fixed(exact(mesh.nodes[k]))
            } else {
                Constraint::Free
            }
        })
        .unwrap();
        let t = solve_dirichlet(&mesh, &Physics::Conduction(vec![7.0, 7.0]), &dofs, 1.0).unwrap();
        let err = mesh
            .nodes
            .iter()
            .zip(&t)
            .map(|(p, v)| (v - exact(*p)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{name}: max error {err:e}");
    }
}

/// A homogeneous strain field (plus a rigid rotation) imposed on the boundary is
/// reproduced inside to round-off.
#[test]
fn patch_test_homogeneous_strain() {
    let d = demhom::core::case::Material {
        conductivity: 1.0,
        density: 1.0,
        specific_heat: 1.0,
        young: 65e9,
        poisson: 0.3,
    }
    .plane_stress_stiffness();
    let exact = |p: [f64; 2], c: usize| {
        let (exx, eyy, gxy, rot) = (1e-3, -4e-4, 6e-4, 2e-4);
        if c == 0 {
            exx * p[0] + (0.5 * gxy - rot) * p[1] + 1e-5
        } else {
            (0.5 * gxy + rot) * p[0] + eyy * p[1] - 2e-5
        }
    };
    for (name, mesh) in meshes() {
        let dofs = DofMap::build(mesh.nodes.len(), 2, |k, c| {
            if on_boundary(&mesh, k) {
                Constraint::Fixed(exact(mesh.nodes[k], c))
            } else {
                Constraint::Free
            }
        })
        .unwrap();
        let u = solve_dirichlet(&mesh, &Physics::Elasticity(vec![d, d]), &dofs, 1.0).unwrap();
        let mut err: f64 = 0.0;
        for (k, p) in mesh.nodes.iter().enumerate() {
            for c in 0..2 {
                err = err.max((u[2 * k + c] - exact(*p, c)).abs());
            }
        }
        // displacements ~1e-3 m: round-off ~1e-16 relative.
        assert!(err < 1e-14, "{name}: max error {err:e}");
    }
}

fn config_with(n: usize, kind: MeshKind, diagonal: Diagonal) -> Config {
    Config {
        fem: FemConfig {
            mesh_n: n,
            mesh: kind,
            diagonal,
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

const PROBLEMS: [Problem; 4] = [
    Problem::Thermal,
    Problem::Tension {
        top: TopEdge::Plane,
    },
    Problem::Tension { top: TopEdge::Free },
    Problem::Shear,
];

/// Contrast 1: ETC = lambda, E* = E, nu* = nu, G* = G to round-off, both methods, every
/// supported problem, structured and fitted meshes.
#[test]
fn homogeneous_cell_is_exact() {
    for kind in [MeshKind::Structured, MeshKind::Fitted] {
        let config = config_with(24, kind, Diagonal::Uniform);
        for periodic in [false, true] {
            let method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
            for problem in PROBLEMS {
                if !method.supports(&problem) {
                    assert!(periodic && problem == Problem::Tension { top: TopEdge::Free });
                    continue;
                }
                let case = config.case(problem, 1.0).unwrap();
                let eff = method.solve(&case).unwrap();
                assert!(eff.info.dofs.is_some());
                for (p, v) in &eff.values {
                    let expected = if *p == Property::Poisson {
                        config.matrix.poisson
                    } else {
                        1.0
                    };
                    assert!(
                        (v - expected).abs() < 1e-10,
                        "{kind:?} {} {} {}: {v} != {expected}",
                        method.id(),
                        problem.name(),
                        p.name()
                    );
                }
            }
        }
    }
}

/// Stripes aligned with mesh lines (phase 1 for y < L/2, both phases in every row of
/// squares parallel to x): the periodic tensors equal the exact laminate values to
/// round-off: lambda_xx the arithmetic, lambda_yy the harmonic mean; the stiffness from
/// continuity of (syy, sxy) and of exx across the layers.
#[test]
fn laminate_is_exact() {
    let (k0, k1) = (30.0, 3000.0);
    let mat = |e: f64, nu: f64| demhom::core::case::Material {
        conductivity: 1.0,
        density: 1.0,
        specific_heat: 1.0,
        young: e,
        poisson: nu,
    };
    let (m0, m1) = (mat(65e9, 0.3), mat(6.5e12, 0.2));
    for diagonal in [Diagonal::Uniform, Diagonal::Mirrored] {
        let mut mesh = Mesh::structured(0.035, 10, diagonal).unwrap();
        mesh.set_phases(|_, y| u8::from(y < 0.5 * 0.035));
        let mesh = Arc::new(mesh);
        let thermal = Prepared::new(mesh.clone(), Bvp::PeriodicThermal, TEMPS, 1.0).unwrap();
        let sol = thermal.solve(&Physics::Conduction(vec![k0, k1])).unwrap();
        let Outcome::ConductivityTensor(k) = sol.outcome else {
            panic!("expected a tensor")
        };
        let (arith, harm) = (0.5 * (k0 + k1), 2.0 / (1.0 / k0 + 1.0 / k1));
        assert!(
            (k[0][0] - arith).abs() < 1e-11 * arith,
            "{diagonal:?} kxx {}",
            k[0][0]
        );
        assert!(
            (k[1][1] - harm).abs() < 1e-11 * harm,
            "{diagonal:?} kyy {}",
            k[1][1]
        );
        assert!(k[0][1].abs() < 1e-11 * arith && k[1][0].abs() < 1e-11 * arith);

        let d = [m0.plane_stress_stiffness(), m1.plane_stress_stiffness()];
        let elastic = Prepared::new(mesh.clone(), Bvp::PeriodicElastic, TEMPS, 1.0).unwrap();
        let sol = elastic.solve(&Physics::Elasticity(d.to_vec())).unwrap();
        let Outcome::Stiffness(c) = sol.outcome else {
            panic!("expected a stiffness")
        };
        let exact = laminate_stiffness(&d);
        for r in 0..3 {
            for s in 0..3 {
                assert!(
                    (c[r][s] - exact[r][s]).abs() < 1e-10 * exact[0][0],
                    "{diagonal:?} C{r}{s}: {} vs {}",
                    c[r][s],
                    exact[r][s]
                );
            }
        }
    }
}

/// Exact stiffness of two equal-fraction layers normal to y: exx common, (syy, sxy)
/// common, the layer averages of (eyy, gxy) equal to the macroscopic ones.
fn laminate_stiffness(d: &[[[f64; 3]; 3]; 2]) -> [[f64; 3]; 3] {
    use nalgebra::{Matrix4, Vector4};
    let mut out = [[0.0; 3]; 3];
    for col in 0..3 {
        let mut e = [0.0; 3];
        e[col] = 1.0;
        // unknowns: eyy_0, gxy_0, eyy_1, gxy_1
        let mut a = Matrix4::zeros();
        let mut b = Vector4::zeros();
        // averages
        a[(0, 0)] = 0.5;
        a[(0, 2)] = 0.5;
        b[0] = e[1];
        a[(1, 1)] = 0.5;
        a[(1, 3)] = 0.5;
        b[1] = e[2];
        // continuity of syy (row 1) and sxy (row 2)
        for (eq, row) in [(2, 1), (3, 2)] {
            a[(eq, 0)] = d[0][row][1];
            a[(eq, 1)] = d[0][row][2];
            a[(eq, 2)] = -d[1][row][1];
            a[(eq, 3)] = -d[1][row][2];
            b[eq] = -(d[0][row][0] - d[1][row][0]) * e[0];
        }
        let x = a.lu().solve(&b).expect("solvable");
        let strains = [[e[0], x[0], x[1]], [e[0], x[2], x[3]]];
        for r in 0..3 {
            out[r][col] = 0.5
                * (0..2)
                    .map(|p| (0..3).map(|s| d[p][r][s] * strains[p][s]).sum::<f64>())
                    .sum::<f64>();
        }
    }
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// On the mirrored mesh (the cell's mirror symmetries): periodic conductivity isotropic
/// with zero off-diagonal, stiffness with square symmetry, and the DEM-style problems
/// (Dirichlet-Neumann thermal, `plane` tension, anti-symmetric shear) equal to the
/// periodic ones, all to round-off.
#[test]
fn mirrored_mesh_dem_style_equals_periodic() {
    let config = config_with(40, MeshKind::Structured, Diagonal::Mirrored);
    let fem = FemMethod::new(config.fem.clone(), false, &config.homogeneous_test);
    let sfem = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    for c in [0.01, 10.0] {
        let case = config.case(Problem::Thermal, c).unwrap();
        let p = sfem.solve(&case).unwrap();
        let k = p.tensor.clone().unwrap();
        assert!(rel(k[0][0], k[1][1]) < 1e-12, "c={c}: {k:?}");
        assert!(k[0][1].abs() < 1e-12 * k[0][0] && k[1][0].abs() < 1e-12 * k[0][0]);
        let d = fem.solve(&case).unwrap();
        let (a, b) = (d.values[0].1, p.values[0].1);
        assert!(rel(a, b) < 1e-11, "c={c}: DN {a} vs periodic {b}");

        let tension = config
            .case(
                Problem::Tension {
                    top: TopEdge::Plane,
                },
                c,
            )
            .unwrap();
        let p = sfem.solve(&tension).unwrap();
        let s = p.tensor.clone().unwrap();
        assert!(rel(s[0][0], s[1][1]) < 1e-12, "c={c}: C11 != C22: {s:?}");
        for (r, t) in [(0, 2), (1, 2), (2, 0), (2, 1)] {
            assert!(
                s[r][t].abs() < 1e-12 * s[0][0],
                "c={c}: C{r}{t} = {}",
                s[r][t]
            );
        }
        let d = fem.solve(&tension).unwrap();
        for prop in [Property::Young, Property::Poisson] {
            let (a, b) = (d.get(prop).unwrap(), p.get(prop).unwrap());
            assert!(
                rel(a, b) < 1e-10,
                "c={c} {}: FEM {a} vs 2SFEM {b}",
                prop.name()
            );
        }
        let shear = config.case(Problem::Shear, c).unwrap();
        let (a, b) = (
            fem.solve(&shear).unwrap().values[0].1,
            sfem.solve(&shear).unwrap().values[0].1,
        );
        assert!(rel(a, b) < 1e-10, "c={c} shear: FEM {a} vs 2SFEM {b}");
    }
}

/// On the uniform-diagonal mesh the x <-> y symmetry still makes the periodic conductivity
/// isotropic (lambda_xx = lambda_yy to round-off), and the Dirichlet-Neumann ETC and the
/// periodic one, equal in the continuum for this mirror-symmetric cell, differ by the
/// mesh's broken mirror symmetry only: measured 1.1e-5, 8.7e-7 and 9.1e-7 at n = 25, 50
/// and 100 (6.6e-9 at n = 700, `fem_paper.rs`); band 2e-6 at n = 100.
#[test]
fn uniform_mesh_isotropy_and_dn_periodic_gap() {
    let mut gaps = Vec::new();
    for n in [25, 50, 100] {
        let config = config_with(n, MeshKind::Structured, Diagonal::Uniform);
        let case = config.case(Problem::Thermal, 100.0).unwrap();
        let p = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test)
            .solve(&case)
            .unwrap();
        let k = p.tensor.clone().unwrap();
        assert!(rel(k[0][0], k[1][1]) < 1e-12, "n={n}: {k:?}");
        let d = FemMethod::new(config.fem.clone(), false, &config.homogeneous_test)
            .solve(&case)
            .unwrap();
        gaps.push((d.values[0].1 - p.values[0].1).abs());
    }
    assert!(gaps[2] < 2e-6, "gaps {gaps:?}");
    assert!(gaps[2] < gaps[0], "gap does not shrink: {gaps:?}");
}

/// Bad input gets a clear error, never a panic or a value.
#[test]
fn bad_input_is_rejected() {
    let mut config = Config::default();
    config.fem.mesh_n = 1;
    assert!(config.fem.validate().is_err());
    assert!(Mesh::structured(1.0, 1, Diagonal::Uniform).is_err());
    assert!(Mesh::structured(1.0, 11, Diagonal::Mirrored).is_err());
    config.fem.mesh_n = 20;
    let method = FemMethod::new(config.fem.clone(), false, &config.homogeneous_test);
    let good = config.case(Problem::Shear, 2.0).unwrap();
    let mut bad: Case = good.clone();
    bad.inclusion.young = -1.0;
    let err = method.solve(&bad).unwrap_err().to_string();
    assert!(err.contains("Young"), "{err}");
    let mut bad = good.clone();
    bad.matrix.young = 0.0;
    assert!(method.solve(&bad).is_err());
    let mut bad = good.clone();
    bad.inclusion.poisson = 0.5;
    let err = method.solve(&bad).unwrap_err().to_string();
    assert!(err.contains("Poisson"), "{err}");
    let mut bad = good.clone();
    bad.matrix.poisson = -1.0;
    assert!(method.solve(&bad).is_err());
    // The periodic method does not answer the free-top tension.
    let periodic = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    let free = Problem::Tension { top: TopEdge::Free };
    assert!(!periodic.supports(&free));
    assert!(periodic.solve(&config.case(free, 2.0).unwrap()).is_err());
    // A sweep reports the errors per case.
    let answers = std::sync::Mutex::new(Vec::new());
    method.solve_sweep(&[good, bad], &|k, r| {
        answers.lock().unwrap().push((k, r.is_ok()))
    });
    let mut answers = answers.into_inner().unwrap();
    answers.sort();
    assert_eq!(answers, vec![(0, true), (1, false)]);
}

/// The sweep (one symbolic factorization) gives bit-identical answers to single solves,
/// also with two contrasts factorized concurrently.
#[test]
fn sweep_equals_single_solves() {
    let mut config = config_with(30, MeshKind::Structured, Diagonal::Uniform);
    config.fem.concurrent_solves = 2;
    for periodic in [false, true] {
        let method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
        let cases: Vec<Case> = [0.1, 1.0, 10.0]
            .iter()
            .map(|&c| config.case(Problem::Shear, c).unwrap())
            .collect();
        let answers = std::sync::Mutex::new(vec![None; cases.len()]);
        method.solve_sweep(&cases, &|k, r| {
            answers.lock().unwrap()[k] = Some(r.unwrap())
        });
        for (case, a) in cases.iter().zip(answers.into_inner().unwrap()) {
            assert_eq!(a.unwrap().values, method.solve(case).unwrap().values);
        }
    }
}

#[test]
fn prepared_rejects_wrong_physics() {
    let mesh = Arc::new(Mesh::structured(1.0, 4, Diagonal::Uniform).unwrap());
    let p = Prepared::new(mesh, Bvp::Thermal, TEMPS, 1.0).unwrap();
    let case = Config::default().case(Problem::Shear, 2.0).unwrap();
    assert!(p.solve(&physics_of(&case)).is_err());
}

/// The report artifacts (quick profile): VTK fields and the convergence table.
#[test]
fn artifacts_quick_profile() {
    let dir = tempfile::tempdir().unwrap();
    let config = Config::default().quick();
    let setup = config.setup().unwrap();
    let art = demhom::studies::fem::run(&demhom::studies::StudyInput {
        setup: &setup,
        context: &demhom::core::context::RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    })
    .unwrap();
    assert!(art.files.iter().all(|f| dir.path().join(f).exists()));
    let vtk: Vec<_> = art.files.iter().filter(|f| f.ends_with(".vtk")).collect();
    assert_eq!(vtk.len(), 4, "{vtk:?}");
    let text = std::fs::read_to_string(dir.path().join(vtk[0])).unwrap();
    assert!(text.starts_with("# vtk DataFile Version 3.0"));
    assert!(text.contains("heat_flux") || text.contains("stress_xx"));
    assert!(art.markdown().contains("mesh convergence"));
    let csv = std::fs::read_to_string(dir.path().join("fem_convergence.csv")).unwrap();
    assert!(csv.lines().count() > 10);
}
