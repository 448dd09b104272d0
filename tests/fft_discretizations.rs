//! The rotated and staggered discretizations of the `fft` method (finite differences
//! solved by FFT-preconditioned CG): exact patch solutions, the limits contrast 0
//! (pores, primal form) and inf (rigid / perfectly conducting fibres, dual form) against
//! the exact Rayleigh values, Keller's reciprocity, continuity of the limits,
//! convergence at a finite contrast, and the refusals.
//!
//! Tolerances: patch tests are round-off (1e-10 relative, the CG tolerance 1e-12);
//! discretization comparisons are bounded with a margin over the errors measured at the
//! grids used here (quoted in each test's comment).

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Effective, Microstructure, Problem, Property, TopEdge};
use demhom::core::method::Method;
use demhom::core::microstructure::{PeriodicCell, PhaseImage};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fft::discrete::invert;
use demhom::stages::fft::{
    mandel_to_voigt, DiscreteSolver, Discretization, FftConfig, FftMethod, Formulation, GridLaws,
    Iso, PixelMap, Scheme, SolveOptions, Solver,
};
use demhom::stages::microstructure::{hexagonal, square_array};

const TENSION: Problem = Problem::Tension {
    top: TopEdge::Plane,
};
const FINITE_DIFFERENCES: [Discretization; 2] =
    [Discretization::Rotated, Discretization::Staggered];

fn config(discretization: Discretization, resolution: usize) -> FftConfig {
    FftConfig {
        resolution,
        scheme: Scheme::Cg,
        discretization,
        tolerance: 1e-8,
        max_iterations: 5000,
        ..FftConfig::default()
    }
}

fn method(discretization: Discretization, resolution: usize) -> FftMethod {
    FftMethod::new(config(discretization, resolution))
}

fn case(cell: &Cell, problem: Problem, contrast: f64) -> Case {
    Config::default().case_on(cell, problem, contrast).unwrap()
}

fn solve(m: &FftMethod, cell: &Cell, problem: Problem, contrast: f64) -> Effective {
    m.solve(&case(cell, problem, contrast))
        .unwrap_or_else(|e| panic!("contrast {contrast}: {e}"))
}

fn conductivity(m: &FftMethod, cell: &Cell, contrast: f64) -> f64 {
    solve(m, cell, Problem::Thermal, contrast)
        .get(Property::Conductivity)
        .unwrap()
}

fn square(fraction: f64) -> Cell {
    Cell::new(
        Microstructure::SquareArray,
        square_array(1.0, fraction).unwrap(),
        1.0,
    )
}

fn hex(fraction: f64) -> Cell {
    Cell::new(
        Microstructure::Hexagonal,
        hexagonal(1.0, fraction).unwrap(),
        1.0,
    )
}

fn exact(lattice: Lattice, fraction: f64, contrast: f64) -> f64 {
    rayleigh_conductivity(lattice, fraction, contrast)
        .unwrap()
        .conductivity()
}

fn tight() -> SolveOptions {
    SolveOptions {
        scheme: Scheme::Cg,
        stopping: demhom::stages::fft::Stopping::Equilibrium,
        tolerance: 1e-12,
        max_iterations: 2000,
    }
}

/// The exact plane-stress laminate of layers normal to x (Voigt stiffness, engineering
/// shear): sigma_xx, sigma_xy and eps_yy are uniform; fractions `f` of phases `p`.
fn laminate_stiffness(p: &[Iso], f: &[f64]) -> [[f64; 3]; 3] {
    let avg = |g: &dyn Fn(&Iso) -> f64| p.iter().zip(f).map(|(q, w)| w * g(q)).sum::<f64>();
    let c11 = |q: &Iso| q.k + q.mu;
    let c12 = |q: &Iso| q.k - q.mu;
    let inv11 = avg(&|q| 1.0 / c11(q));
    let r12 = avg(&|q| c12(q) / c11(q));
    let a = 1.0 / inv11;
    // sigma_xx = a (E11 + r12 E22); sigma_yy = <c12 eps_xx> + <c11> E22 with
    // eps_xx = (sigma_xx - c12 E22) / c11.
    let s21 = a * r12;
    let s22 = a * r12 * r12 + avg(&|q| c11(q) - c12(q) * c12(q) / c11(q));
    let g = 1.0 / avg(&|q| 1.0 / q.mu);
    [[a, a * r12, 0.0], [s21, s22, 0.0], [0.0, 0.0, g]]
}

/// Homogeneous cells and pixel-aligned laminates (layers normal to x, 3/8 of phase 1 at
/// contrast 10) are exact to round-off for every discretization, in both forms for the
/// finite differences: conductivity (harmonic across, arithmetic along) and the
/// plane-stress laminate stiffness. Measured: at most 2e-14 relative (bound 1e-10).
#[test]
fn homogeneous_and_laminate_are_exact() {
    let (nx, ny) = (16usize, 12usize);
    let periods = [1.3, 0.9];
    let layer = |i: usize, _j: usize| usize::from(i < 6);
    let f1 = 6.0 / 16.0;
    let mut worst = 0.0f64;
    let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale;
    // Conduction.
    let cond = [Iso::conductor(1.0), Iso::conductor(10.0)];
    for laminate in [false, true] {
        let phase_of = |i: usize, j: usize| if laminate { layer(i, j) } else { 0 };
        let (kxx, kyy) = if laminate {
            (1.0 / (f1 / 10.0 + (1.0 - f1) / 1.0), f1 * 10.0 + (1.0 - f1))
        } else {
            (1.0, 1.0)
        };
        let map = PixelMap::<2>::from_phases_rectangular(nx, ny, periods, cond.to_vec(), phase_of)
            .unwrap();
        let mut fourier = Solver::<2>::rectangular(nx, ny, Scheme::Cg).unwrap();
        let t = fourier.effective_tensor(&map, &tight()).unwrap().tensor;
        worst = worst
            .max(rel(t[0][0], kxx, kyy))
            .max(rel(t[1][1], kyy, kyy));
        worst = worst.max(rel(t[0][1], 0.0, kyy));
        let ids: Vec<u32> = map.ids.clone();
        for d in FINITE_DIFFERENCES {
            let mut s = DiscreteSolver::<2>::new(nx, ny, d).unwrap();
            for form in [Formulation::Primal, Formulation::Dual] {
                let laws =
                    GridLaws::<2>::from_phases(nx, ny, periods, &cond, &ids, d, form).unwrap();
                let mut t = s.effective_tensor(&laws, &tight()).unwrap().tensor;
                if form == Formulation::Dual {
                    t = invert(&t).unwrap();
                }
                let e = rel(t[0][0], kxx, kyy)
                    .max(rel(t[1][1], kyy, kyy))
                    .max(rel(t[0][1], 0.0, kyy));
                assert!(e < 1e-10, "{d:?} {form:?} laminate {laminate}: {t:?}");
                worst = worst.max(e);
            }
        }
    }
    // Plane-stress elasticity.
    let el = [Iso::elastic(1.0, 0.3), Iso::elastic(10.0, 0.2)];
    for laminate in [false, true] {
        let phase_of = |i: usize, j: usize| if laminate { layer(i, j) } else { 0 };
        let want = if laminate {
            laminate_stiffness(&el, &[1.0 - f1, f1])
        } else {
            laminate_stiffness(&el[..1], &[1.0])
        };
        let map =
            PixelMap::<3>::from_phases_rectangular(nx, ny, periods, el.to_vec(), phase_of).unwrap();
        let ids: Vec<u32> = map.ids.clone();
        let check = |t: [[f64; 3]; 3], what: &str| {
            let c = mandel_to_voigt(&t);
            let mut e = 0.0f64;
            for i in 0..3 {
                for j in 0..3 {
                    e = e.max(rel(c[i][j], want[i][j], want[0][0]));
                }
            }
            assert!(e < 1e-10, "{what} laminate {laminate}: {c:?} vs {want:?}");
            e
        };
        let mut fourier = Solver::<3>::rectangular(nx, ny, Scheme::Cg).unwrap();
        worst = worst.max(check(
            fourier.effective_tensor(&map, &tight()).unwrap().tensor,
            "fourier",
        ));
        for d in FINITE_DIFFERENCES {
            let mut s = DiscreteSolver::<3>::new(nx, ny, d).unwrap();
            for form in [Formulation::Primal, Formulation::Dual] {
                let laws = GridLaws::<3>::from_phases(nx, ny, periods, &el, &ids, d, form).unwrap();
                let mut t = s.effective_tensor(&laws, &tight()).unwrap().tensor;
                if form == Formulation::Dual {
                    t = invert(&t).unwrap();
                }
                worst = worst.max(check(t, &format!("{d:?} {form:?}")));
            }
        }
    }
    eprintln!("patch tests: worst relative error {worst:.2e}");
}

/// Square array f = 0.3 and hexagonal array f = 0.5 at contrast 0 and inf against the
/// exact Rayleigh values (centre pixels, N = 256; the hexagonal cell 256 x 441), within
/// 1 %. Measured relative errors (c = 0 / inf): rotated square -2.07e-3 / +2.08e-3,
/// hexagonal -3.71e-3 / +3.65e-3; staggered square -4.44e-3 / +1.12e-3, hexagonal
/// -7.74e-3 / +1.90e-3 (12 to 40 CG iterations).
#[test]
fn limits_match_rayleigh() {
    let n = 256;
    for d in FINITE_DIFFERENCES {
        let m = method(d, n);
        for (name, cell, lattice, f) in [
            ("square", square(0.3), Lattice::Square, 0.3),
            ("hexagonal", hex(0.5), Lattice::Hexagonal, 0.5),
        ] {
            for c in [0.0, f64::INFINITY] {
                let eff = solve(&m, &cell, Problem::Thermal, c);
                let v = eff.get(Property::Conductivity).unwrap();
                let r = exact(lattice, f, c);
                let err = (v - r) / r;
                eprintln!(
                    "{d:?} {name} c = {c}: {v:.6} rayleigh {r:.6} error {err:+.3e} ({} iterations)",
                    eff.info.iterations.unwrap()
                );
                if c == 0.0 {
                    assert!(v > 0.0 && v < 1.0);
                }
                assert!(err.abs() < 0.01, "{d:?} {name} c = {c}: error {err}");
            }
        }
    }
}

/// Keller's reciprocity on the square array (f = 0.3, N = 256):
/// lambda*(0) lambda*(inf) = 1 up to the discretization error, bound 6e-3. Measured:
/// staggered 0.99667 (its dual lives on the corner lattice, a different pixelization);
/// rotated 1 to 1e-10 (its primal and dual operators share the lattice, so the grid
/// keeps the duality exactly).
#[test]
fn keller_reciprocity() {
    for d in FINITE_DIFFERENCES {
        let m = method(d, 256);
        let cell = square(0.3);
        let p = conductivity(&m, &cell, 0.0) * conductivity(&m, &cell, f64::INFINITY);
        eprintln!("{d:?}: lambda(0) lambda(inf) = {p:.10}");
        assert!((p - 1.0).abs() < 6e-3, "{d:?}: product {p}");
    }
}

/// Contrast 1e-6 (primal) is within 2e-5 of contrast 0, and 1e6 (primal) of inf (dual),
/// for the conductivity, the plane-stress Young modulus, Poisson ratio and shear modulus
/// (square array f = 0.3, N = 64; and the hexagonal array f = 0.5, 64 x 112 pixels, whose
/// elastic answers come from the full tensor): the difference is of order the contrast (1e-6) plus
/// the solver tolerance 1e-8. Measured: 6e-7 to 9.8e-6.
#[test]
fn limits_are_continuous() {
    for d in FINITE_DIFFERENCES {
        let m = method(d, 64);
        for (cell, problem) in [
            (square(0.3), Problem::Thermal),
            (square(0.3), TENSION),
            (square(0.3), Problem::Shear),
            (hex(0.5), Problem::Thermal),
            (hex(0.5), Problem::Shear),
        ] {
            let cell = &cell;
            for (near, limit) in [(1e-6, 0.0), (1e6, f64::INFINITY)] {
                let a = solve(&m, cell, problem, near);
                let b = solve(&m, cell, problem, limit);
                for (p, v) in &b.values {
                    let w = a.get(*p).unwrap();
                    let diff = (w - v).abs() / v.abs();
                    eprintln!(
                        "{d:?} {} {} c = {near} vs {limit}: {w:.7} vs {v:.7} ({diff:.2e}; {} / {} iterations)",
                        cell.microstructure.name(),
                        p.name(),
                        a.info.iterations.unwrap(),
                        b.info.iterations.unwrap()
                    );
                    assert!(diff < 2e-5, "{d:?} {} {near}: {w} vs {v}", p.name());
                }
            }
        }
    }
}

/// At contrast 10 both discretizations converge to the exact square-array value as N
/// doubles (N = 64 .. 1024, f = 0.3). Measured relative errors: rotated 1.97e-3,
/// 8.8e-4, 1.01e-3, 3.7e-4, 1.9e-4; staggered 7.3e-4, 4.5e-4, 3.7e-4, 5.4e-5, 2.7e-5.
#[test]
fn finite_contrast_converges_to_rayleigh() {
    let cell = square(0.3);
    let r = exact(Lattice::Square, 0.3, 10.0);
    for d in FINITE_DIFFERENCES {
        let errors: Vec<f64> = [64usize, 128, 256, 512, 1024]
            .iter()
            .map(|&n| (conductivity(&method(d, n), &cell, 10.0) - r).abs() / r)
            .collect();
        eprintln!("{d:?} c = 10 errors at N = 64 .. 1024: {errors:?}");
        // Centre pixels: the error is first order with the pixelated area's jitter, so
        // the test compares octaves: N = 512, 1024 against N = 64, 128.
        assert!(errors[3] < 0.5 * errors[1], "{d:?}: {errors:?}");
        assert!(errors[4] < 0.25 * errors[0], "{d:?}: {errors:?}");
        assert!(errors[4] < 1e-3, "{d:?}: {errors:?}");
    }
}

/// CG iterations at contrast 0 and inf stay bounded as N doubles (thermal and tension,
/// square array f = 0.3, N = 64, 128, 256): the count at 256 is at most 1.5 times the
/// count at 64. Measured (N = 64, 128, 256): rotated thermal 20, 20, 19 (both limits),
/// tension 37, 42, 40 (c = 0) and 35, 38, 40 (inf); staggered thermal 12 (0) and 15
/// (inf), tension 23 (0) and 34, 35, 34 (inf).
#[test]
fn limit_iterations_are_bounded_in_n() {
    let cell = square(0.3);
    for d in FINITE_DIFFERENCES {
        for problem in [Problem::Thermal, TENSION] {
            for c in [0.0, f64::INFINITY] {
                let its: Vec<usize> = [64usize, 128, 256]
                    .iter()
                    .map(|&n| {
                        solve(&method(d, n), &cell, problem, c)
                            .info
                            .iterations
                            .unwrap()
                    })
                    .collect();
                eprintln!("{d:?} {} c = {c}: iterations {its:?}", problem.name());
                assert!(
                    its[2] as f64 <= 1.5 * its[0] as f64,
                    "{d:?} {} c = {c}: {its:?}",
                    problem.name()
                );
            }
        }
    }
}

/// The stripe image: columns 20..30 of a 64 x 64 image are the inclusion.
fn stripe() -> Cell {
    let (nx, ny) = (64, 64);
    let labels = (0..nx * ny)
        .map(|p| u8::from((20..30).contains(&(p % nx))))
        .collect();
    Cell::new(
        Microstructure::File,
        PeriodicCell::with_image(1.0, 1.0, PhaseImage { nx, ny, labels }),
        1.0,
    )
}

/// Refusals: the Fourier discretization at contrast 0 and inf names the alternative;
/// a rotated or staggered discretization with another scheme names `--scheme cg`; a
/// percolating limit (a rigid stripe across the cell at inf, a pore stripe cutting the
/// matrix at 0) is refused at once.
#[test]
fn bad_input_is_refused_with_the_alternative() {
    let fourier = FftMethod::new(FftConfig {
        resolution: 64,
        ..FftConfig::default()
    });
    for c in [0.0, f64::INFINITY] {
        let e = fourier
            .solve(&case(&square(0.3), Problem::Thermal, c))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--discretization rotated|staggered"), "{e}");
    }
    let em = FftMethod::new(FftConfig {
        resolution: 64,
        discretization: Discretization::Staggered,
        ..FftConfig::default()
    });
    let e = em
        .solve(&case(&square(0.3), Problem::Thermal, 10.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("--scheme cg"), "{e}");
    for d in FINITE_DIFFERENCES {
        let m = method(d, 64);
        for (c, needle) in [(f64::INFINITY, "connect around"), (0.0, "do not connect")] {
            for problem in [Problem::Thermal, TENSION] {
                let e = m
                    .solve(&case(&stripe(), problem, c))
                    .unwrap_err()
                    .to_string();
                assert!(e.contains(needle), "{d:?} c = {c}: {e}");
                // Refused before any iteration: the error is not a convergence failure.
                assert!(!e.contains("iterations"), "{e}");
            }
        }
        // The same stripe at a finite contrast has an answer.
        let v = conductivity(&m, &stripe(), 10.0);
        assert!(v > 1.0 && v.is_finite());
    }
}

/// Elasticity at the limits, two independent discretizations: rotated and staggered
/// agree on E, nu (tension) and G (shear) of the square array (f = 0.3) at contrast 0
/// and inf, and each of their values lies on the right side of the matrix value (below
/// it for pores, above for rigid fibres), N = 256. Bound 2.5 % on the difference.
/// Measured: E 3.6e-3 (c = 0) and 1.1e-3 (inf), nu 5.8e-3 and 3.1e-3, G 1.6e-2 and
/// 5.8e-4; the largest, G at c = 0, is the staggered corner law's first-order bias (the
/// harmonic mean makes every corner touching a pore shear-free: the pore grows by
/// about half a pixel in shear).
#[test]
fn elastic_limits_agree_across_discretizations() {
    let cell = square(0.3);
    let rotated = method(Discretization::Rotated, 256);
    let staggered = method(Discretization::Staggered, 256);
    for problem in [TENSION, Problem::Shear] {
        for c in [0.0, f64::INFINITY] {
            let a = solve(&rotated, &cell, problem, c);
            let b = solve(&staggered, &cell, problem, c);
            for (p, v) in &a.values {
                let w = b.get(*p).unwrap();
                let diff = (v - w).abs() / v.abs();
                eprintln!(
                    "{} c = {c}: rotated {v:.6} staggered {w:.6} (difference {diff:.2e})",
                    p.name()
                );
                assert!(diff < 0.025, "{} c = {c}: {v} vs {w}", p.name());
                if *p != Property::Poisson {
                    assert!(if c == 0.0 {
                        *v < 1.0 && w < 1.0
                    } else {
                        *v > 1.0 && w > 1.0
                    });
                }
            }
        }
    }
}

/// The settings (and so the settings hash) name the discretization only when it is not
/// `fourier`; rotated composite pixels at contrast 10 are more accurate than centre
/// pixels (N = 128, square array f = 0.3; measured relative errors 1.10e-4 against
/// 8.79e-4, bound: half); staggered pixels and the limits refuse composite pixels.
#[test]
fn settings_and_composite_pixels() {
    let default = FftMethod::new(FftConfig::default()).settings();
    assert!(default.get("discretization").is_none(), "{default}");
    let staggered = method(Discretization::Staggered, 64).settings();
    assert_eq!(staggered["discretization"], "staggered");
    let cell = square(0.3);
    let r = exact(Lattice::Square, 0.3, 10.0);
    let composite = FftMethod::new(FftConfig {
        pixels: demhom::stages::fft::PixelRule::Composite,
        ..config(Discretization::Rotated, 128)
    });
    let e_centre = (conductivity(&method(Discretization::Rotated, 128), &cell, 10.0) - r).abs() / r;
    let e_composite = (conductivity(&composite, &cell, 10.0) - r).abs() / r;
    eprintln!("rotated N = 128, c = 10: centre {e_centre:.3e}, composite {e_composite:.3e}");
    assert!(e_composite < 0.5 * e_centre, "{e_composite} vs {e_centre}");
    // Staggered and the limits refuse composite pixels.
    for (d, c) in [
        (Discretization::Staggered, 10.0),
        (Discretization::Rotated, 0.0),
    ] {
        let m = FftMethod::new(FftConfig {
            pixels: demhom::stages::fft::PixelRule::Composite,
            ..config(d, 64)
        });
        let e = m
            .solve(&case(&cell, Problem::Thermal, c))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--pixels centre"), "{e}");
    }
}
