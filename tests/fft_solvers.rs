//! FFT solvers: exact cases, symmetry, agreement between schemes, bad input.
//! CI sizes only; the N = 1024 accuracy checks are in `fft_accuracy.rs` behind `#[ignore]`.

use demhom::app::config::Config;
use demhom::core::case::{Cell, Problem, TopEdge};
use demhom::core::method::Method;
use demhom::stages::fft::{
    mandel_to_voigt, FftConfig, FftMethod, Iso, PixelMap, PixelRule, Scheme, SolveOptions, Solver,
};
use demhom::Error;

const SCHEMES: [Scheme; 3] = [Scheme::Basic, Scheme::EyreMilton, Scheme::Cg];

fn options(scheme: Scheme, tolerance: f64) -> SolveOptions {
    SolveOptions {
        scheme,
        stopping: demhom::stages::fft::Stopping::Equilibrium,
        tolerance,
        max_iterations: 20_000,
    }
}

fn unit_cell() -> Cell {
    Cell::single(1.0, 0.25, 1.0)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Contrast 1: one Green-operator application, the matrix value to round-off.
#[test]
fn homogeneous_cell_converges_in_one_iteration() {
    for n in [16usize, 15] {
        let k = 30.0;
        let m2 = PixelMap::<2>::from_phases(n, vec![Iso::conductor(k)], |_, _| 0).unwrap();
        let p = Iso::elastic(65e9, 0.3);
        let m3 = PixelMap::<3>::from_phases(n, vec![p], |_, _| 0).unwrap();
        for scheme in SCHEMES {
            let mut s2 = Solver::<2>::new(n, scheme).unwrap();
            let t = s2.effective_tensor(&m2, &options(scheme, 1e-6)).unwrap();
            for sol in &t.solutions {
                assert_eq!(sol.iterations, 1, "{scheme:?}");
            }
            assert!(rel(t.tensor[0][0], k) < 1e-14 && rel(t.tensor[1][1], k) < 1e-14);
            assert!(t.tensor[0][1].abs() < 1e-14 * k);
            let mut s3 = Solver::<3>::new(n, scheme).unwrap();
            let t = s3.effective_tensor(&m3, &options(scheme, 1e-6)).unwrap();
            let exact = p.tensor::<3>();
            for sol in &t.solutions {
                assert_eq!(sol.iterations, 1, "{scheme:?}");
            }
            for i in 0..3 {
                for j in 0..3 {
                    assert!((t.tensor[i][j] - exact[i][j]).abs() < 1e-14 * exact[0][0]);
                }
            }
        }
    }
}

/// Stripes normal to x (fraction 5/16 of phase 1): the exact laminate values in both
/// directions, to 1e-8, for every scheme, also for odd and non-power-of-two N.
#[test]
fn laminate_cell_gives_the_exact_laminate_values() {
    for n in [16usize, 24, 15] {
        let width = 5 * n / 16;
        let f = width as f64 / n as f64;
        let (k1, k2) = (1.0, 20.0);
        let map2 =
            PixelMap::<2>::from_phases(n, vec![Iso::conductor(k1), Iso::conductor(k2)], |ix, _| {
                usize::from(ix < width)
            })
            .unwrap();
        let harmonic = 1.0 / ((1.0 - f) / k1 + f / k2);
        let arithmetic = (1.0 - f) * k1 + f * k2;
        let (e1, nu1, e2, nu2) = (1.0, 0.3, 20.0, 0.2);
        let map3 = PixelMap::<3>::from_phases(
            n,
            vec![Iso::elastic(e1, nu1), Iso::elastic(e2, nu2)],
            |ix, _| usize::from(ix < width),
        )
        .unwrap();
        // Plane-stress laminate with normal x: s_xx, s_xy, e_yy continuous.
        let a = |e: f64, nu: f64| e / (1.0 - nu * nu);
        let mean = |g: &dyn Fn(f64, f64) -> f64| (1.0 - f) * g(e1, nu1) + f * g(e2, nu2);
        let inv_a = mean(&|e, nu| 1.0 / a(e, nu));
        let nu_bar = mean(&|_, nu| nu);
        let c11 = 1.0 / inv_a;
        let c12 = nu_bar / inv_a;
        let c22 = nu_bar * nu_bar / inv_a + mean(&|e, _| e);
        let c66 = 1.0 / mean(&|e, nu| 2.0 * (1.0 + nu) / e);
        for scheme in SCHEMES {
            let mut s = Solver::<2>::new(n, scheme).unwrap();
            let t = s.effective_tensor(&map2, &options(scheme, 1e-10)).unwrap();
            assert!(
                rel(t.tensor[0][0], harmonic) < 1e-8,
                "{scheme:?} n={n} {t:?}"
            );
            assert!(rel(t.tensor[1][1], arithmetic) < 1e-8, "{scheme:?} n={n}");
            let mut s = Solver::<3>::new(n, scheme).unwrap();
            let t = s.effective_tensor(&map3, &options(scheme, 1e-10)).unwrap();
            let c = mandel_to_voigt(&t.tensor);
            for (got, want) in [
                (c[0][0], c11),
                (c[0][1], c12),
                (c[1][1], c22),
                (c[2][2], c66),
            ] {
                assert!(rel(got, want) < 1e-8, "{scheme:?} n={n}: {got} vs {want}");
            }
        }
    }
}

/// The centred fibre: symmetric tensors, lambda_xx = lambda_yy, C11 = C22, no coupling.
#[test]
fn fibre_tensors_have_square_symmetry() {
    let cell = unit_cell();
    for (n, rule) in [(64usize, PixelRule::Centre), (48, PixelRule::Composite)] {
        let map2 = PixelMap::<2>::fibre(&cell, n, Iso::conductor(1.0), Iso::conductor(50.0), rule)
            .unwrap();
        let mut s = Solver::<2>::new(n, Scheme::EyreMilton).unwrap();
        let k = s
            .effective_tensor(&map2, &options(Scheme::EyreMilton, 1e-8))
            .unwrap()
            .tensor;
        assert!(rel(k[0][0], k[1][1]) < 1e-10, "{k:?}");
        assert!(k[0][1].abs() < 1e-10 * k[0][0] && k[1][0].abs() < 1e-10 * k[0][0]);
        let map3 = PixelMap::<3>::fibre(
            &cell,
            n,
            Iso::elastic(1.0, 0.3),
            Iso::elastic(0.02, 0.3),
            rule,
        )
        .unwrap();
        let mut s = Solver::<3>::new(n, Scheme::Cg).unwrap();
        let c = s
            .effective_tensor(&map3, &options(Scheme::Cg, 1e-8))
            .unwrap()
            .tensor;
        assert!(rel(c[0][0], c[1][1]) < 1e-10, "{c:?}");
        assert!(rel(c[0][1], c[1][0]) < 1e-7, "{c:?}");
        for i in 0..2 {
            assert!(c[i][2].abs() < 1e-10 * c[0][0] && c[2][i].abs() < 1e-10 * c[0][0]);
        }
    }
}

/// The three schemes agree within 1e-5 relative; at contrast 100 Eyre-Milton and CG need
/// several times fewer iterations than the basic scheme.
#[test]
fn schemes_agree_and_accelerated_schemes_are_faster() {
    let cell = unit_cell();
    let n = 64;
    for contrast in [0.01, 100.0] {
        let map2 = PixelMap::<2>::fibre(
            &cell,
            n,
            Iso::conductor(1.0),
            Iso::conductor(contrast),
            PixelRule::Centre,
        )
        .unwrap();
        let map3 = PixelMap::<3>::fibre(
            &cell,
            n,
            Iso::elastic(1.0, 0.3),
            Iso::elastic(contrast, 0.3),
            PixelRule::Centre,
        )
        .unwrap();
        let mut values2 = Vec::new();
        let mut values3 = Vec::new();
        for scheme in SCHEMES {
            let opts = options(scheme, 1e-6);
            let sol = Solver::<2>::new(n, scheme)
                .unwrap()
                .solve(&map2, [0.0, 1.0], &opts)
                .unwrap();
            values2.push((sol.mean[1], sol.iterations));
            let sol = Solver::<3>::new(n, scheme)
                .unwrap()
                .solve(&map3, [1.0, 0.0, 0.0], &opts)
                .unwrap();
            values3.push((sol.mean[0], sol.iterations));
        }
        eprintln!("contrast {contrast}: conductivity {values2:?}, stiffness {values3:?}");
        for values in [&values2, &values3] {
            for (v, _) in values.iter() {
                assert!(rel(*v, values[1].0) < 1e-5, "{values:?}");
            }
            if contrast == 100.0 {
                let basic = values[0].1 as f64;
                assert!(basic > 3.0 * values[1].1 as f64, "{values:?}");
                assert!(basic > 3.0 * values[2].1 as f64, "{values:?}");
            }
        }
    }
}

/// Bad input gets a clear error; the iteration limit gives NotConverged with the residual.
#[test]
fn bad_input_and_iteration_limit() {
    assert!(matches!(
        Solver::<2>::new(7, Scheme::Basic),
        Err(Error::InvalidInput(_))
    ));
    assert!(matches!(
        PixelMap::<2>::from_phases(16, vec![Iso::conductor(0.0)], |_, _| 0),
        Err(Error::InvalidInput(_))
    ));
    assert!(matches!(
        PixelMap::<3>::from_phases(16, vec![Iso::elastic(-1.0, 0.3)], |_, _| 0),
        Err(Error::InvalidInput(_))
    ));
    let map = PixelMap::<2>::fibre(
        &unit_cell(),
        16,
        Iso::conductor(1.0),
        Iso::conductor(100.0),
        PixelRule::Centre,
    )
    .unwrap();
    for scheme in SCHEMES {
        let mut s = Solver::<2>::new(16, scheme).unwrap();
        for tol in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                s.solve(&map, [1.0, 0.0], &options(scheme, tol)),
                Err(Error::InvalidInput(_))
            ));
        }
        let limited = SolveOptions {
            scheme,
            stopping: demhom::stages::fft::Stopping::Equilibrium,
            tolerance: 1e-12,
            max_iterations: 3,
        };
        match s.solve(&map, [1.0, 0.0], &limited) {
            Err(Error::NotConverged {
                iterations,
                residual,
                ..
            }) => {
                assert!(iterations <= 4 && residual > 1e-12 && residual.is_finite());
            }
            other => panic!("{scheme:?}: expected NotConverged, got {other:?}"),
        }
    }
    let mut config = FftConfig {
        resolution: 4,
        ..FftConfig::default()
    };
    assert!(config.validate().is_err());
    config.resolution = 16;
    config.tolerance = 0.0;
    assert!(config.validate().is_err());
}

/// The method's one-load answers (square symmetry) equal the full-tensor answers.
#[test]
fn method_shortcuts_match_the_full_tensor() {
    let mut config = Config::default();
    config.fft.resolution = 32;
    config.fft.tolerance = 1e-9;
    for problem in [
        Problem::Thermal,
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let case = config.case(problem, 20.0).unwrap();
        let short = FftMethod::new(config.fft.clone()).solve(&case).unwrap();
        let mut full_cfg = config.fft.clone();
        full_cfg.full_tensor = true;
        let full = FftMethod::new(full_cfg).solve(&case).unwrap();
        assert_eq!(short.values.len(), full.values.len());
        for ((p, a), (q, b)) in short.values.iter().zip(&full.values) {
            assert_eq!(p, q);
            assert!(
                (a - b).abs() < 1e-8 * b.abs(),
                "{problem:?} {p:?}: {a} vs {b}"
            );
        }
        assert!(short.info.iterations.unwrap() > 1);
        assert!(short.info.residual.unwrap() < 1e-9);
    }
    let method = FftMethod::new(config.fft.clone());
    assert!(!method.supports(&Problem::Tension { top: TopEdge::Free }));
    let case = config.case(Problem::Thermal, 1.0).unwrap();
    let v = method.solve(&case).unwrap().values[0].1;
    assert!((v - 1.0).abs() < 1e-14);
}
