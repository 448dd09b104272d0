//! The `fft` method on every periodic microstructure: square arrays (both kinds), random
//! cells (shifted and rotated), hexagonal arrays (rectangular cells, against the exact
//! Rayleigh value), phase images, the resolution guards and the pixel fractions.
//!
//! Tolerances: "solver tolerance" comparisons use tolerance 1e-8 on the equilibrium
//! error; "discretization" comparisons are measured at the grids used here and bounded
//! with a margin (the measured values are in the comments).

use demhom::app::config::Config;
use demhom::core::case::{
    plane_stress_moduli, Case, Cell, Effective, Microstructure, Problem, TopEdge,
};
use demhom::core::method::Method;
use demhom::core::microstructure::{Circle, PeriodicCell};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fft::{FftConfig, FftMethod, FibreGeometry, PixelRule};
use demhom::stages::microstructure::{hexagonal, random, square_array, RandomFibres};
use demhom::Error;

const TENSION: Problem = Problem::Tension {
    top: TopEdge::Plane,
};

fn fft(resolution: usize, pixels: PixelRule, full_tensor: bool) -> FftMethod {
    FftMethod::new(FftConfig {
        resolution,
        pixels,
        tolerance: 1e-8,
        full_tensor,
        ..FftConfig::default()
    })
}

fn cell(kind: Microstructure, geometry: PeriodicCell) -> Cell {
    Cell::new(kind, geometry, 1.0)
}

fn case(cell: &Cell, problem: Problem, contrast: f64) -> Case {
    Config::default().case_on(cell, problem, contrast).unwrap()
}

fn solve(method: &FftMethod, cell: &Cell, problem: Problem, contrast: f64) -> Effective {
    method.solve(&case(cell, problem, contrast)).unwrap()
}

/// The full SI tensor of an answer.
fn tensor(eff: &Effective) -> Vec<Vec<f64>> {
    eff.tensor
        .clone()
        .expect("the fft answer carries its tensor")
}

/// Largest entry difference of two tensors over the largest entry of the first.
fn tensor_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let scale = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn random_cell(seed: u64) -> Cell {
    let spec = RandomFibres::new(0.3, 8, 0.2, seed);
    cell(Microstructure::Random, random(1.0, &spec).unwrap().cell)
}

/// `single` and `square-array` are the same cell: the same loads are solved (the
/// symmetry shortcut), bit for bit the same answers.
#[test]
fn single_and_square_array_give_identical_answers() {
    let geometry = square_array(1.0, 0.4).unwrap();
    let single = cell(Microstructure::Single, geometry.clone());
    let array = cell(Microstructure::SquareArray, geometry);
    for rule in [PixelRule::Centre, PixelRule::Composite] {
        let method = fft(48, rule, false);
        for problem in [Problem::Thermal, TENSION, Problem::Shear] {
            let a = solve(&method, &single, problem, 20.0);
            let b = solve(&method, &array, problem, 20.0);
            assert_eq!(a.values, b.values, "{problem:?} {rule:?}");
            for eff in [&a, &b] {
                let name = eff.info.solver.as_deref().unwrap();
                assert!(!name.contains("full-tensor"), "{name}");
            }
        }
    }
}

/// A periodic shift by (0.37 Lx, 0.21 Ly) of a random cell (8 fibres, f = 0.3, c = 10)
/// changes only the discretization: composite pixels give the same conductivity tensor
/// at N = 128 within 1e-4 of its largest entry (measured 2.3e-5) and the same stiffness
/// at N = 96 within 3e-4 (measured 7.0e-5). A shift by whole pixels rolls the pixel map:
/// the same tensor to solver tolerance (bound 1e-9; measured 8.5e-18, round-off).
#[test]
fn shifted_random_cell_has_the_same_tensor() {
    let original = random_cell(7);
    let shift = |dx: f64, dy: f64| {
        cell(
            Microstructure::Random,
            original
                .geometry
                .shifted(dx * original.lx(), dy * original.ly()),
        )
    };
    let method = fft(128, PixelRule::Composite, false);
    let base = tensor(&solve(&method, &original, Problem::Thermal, 10.0));
    let moved = tensor(&solve(&method, &shift(0.37, 0.21), Problem::Thermal, 10.0));
    let whole = tensor(&solve(
        &method,
        &shift(5.0 / 128.0, 9.0 / 128.0),
        Problem::Thermal,
        10.0,
    ));
    let (fractional, rolled) = (
        tensor_difference(&base, &moved),
        tensor_difference(&base, &whole),
    );
    eprintln!("conductivity: fractional shift {fractional:.2e}, whole pixels {rolled:.2e}");
    assert!(fractional < 1e-4, "{base:?} vs {moved:?}");
    assert!(rolled < 1e-9, "{base:?} vs {whole:?}");
    // The random cell is anisotropic: the tensor is not the symmetric shortcut's.
    assert!(
        (base[0][0] - base[1][1]).abs() > 1e-3 * base[0][0],
        "{base:?}"
    );

    let method = fft(96, PixelRule::Composite, false);
    let base = tensor(&solve(&method, &original, Problem::Shear, 10.0));
    let moved = tensor(&solve(&method, &shift(0.37, 0.21), Problem::Shear, 10.0));
    let fractional = tensor_difference(&base, &moved);
    eprintln!("stiffness: fractional shift {fractional:.2e}");
    assert!(fractional < 3e-4, "{base:?} vs {moved:?}");
}

/// A quarter turn (x, y) -> (L - y, x) of a square random cell maps the pixel grid onto
/// itself: lambda_xx and lambda_yy swap and lambda_xy changes sign; C11 and C22 swap,
/// C12 and C66 stay, C16 -> -C26 and C26 -> -C16, all to solver tolerance (bound 1e-9
/// of the largest entry; measured 1.4e-16 and 1.8e-17, round-off). The answers of this
/// anisotropic cell are read from its full tensors.
#[test]
fn rotated_random_cell_swaps_the_axes() {
    let original = random_cell(3);
    let side = original.lx();
    let circles = original
        .geometry
        .circles()
        .unwrap()
        .iter()
        .map(|c| Circle {
            centre: [side - c.centre[1], c.centre[0]],
            radius: c.radius,
        })
        .collect();
    let rotated = cell(
        Microstructure::Random,
        PeriodicCell::with_circles(side, side, circles),
    );
    let method = fft(64, PixelRule::Composite, false);
    let k = tensor(&solve(&method, &original, Problem::Thermal, 10.0));
    let kr = tensor(&solve(&method, &rotated, Problem::Thermal, 10.0));
    let expected = vec![vec![k[1][1], -k[1][0]], vec![-k[0][1], k[0][0]]];
    let thermal = tensor_difference(&expected, &kr);
    let c = tensor(&solve(&method, &original, Problem::Shear, 10.0));
    let cr = tensor(&solve(&method, &rotated, Problem::Shear, 10.0));
    let expected = vec![
        vec![c[1][1], c[1][0], -c[1][2]],
        vec![c[0][1], c[0][0], -c[0][2]],
        vec![-c[2][1], -c[2][0], c[2][2]],
    ];
    let elastic = tensor_difference(&expected, &cr);
    eprintln!("rotation: conductivity {thermal:.2e}, stiffness {elastic:.2e}");
    assert!(thermal < 1e-9, "{k:?} vs {kr:?}");
    assert!(elastic < 1e-9, "{c:?} vs {cr:?}");
    // The random cell is anisotropic: the rotation test is not trivially met.
    assert!(k[0][1].abs() > 1e-3 * k[0][0], "{k:?}");
    // Its answers come from the full tensor: lambda_yy, E_x = 1/S11, nu_xy = -S12/S11,
    // G = 1/S66 (the same solves, so equal to round-off).
    let cm = [0, 1, 2].map(|i| [0, 1, 2].map(|j| c[i][j]));
    let moduli = plane_stress_moduli(cm).unwrap();
    let matrix = Config::default().matrix();
    let tension = solve(&method, &original, TENSION, 10.0);
    let shear = solve(&method, &original, Problem::Shear, 10.0);
    let thermal = solve(&method, &original, Problem::Thermal, 10.0);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(tension.values[0].1, moduli.young_x / matrix.young));
    assert!(close(tension.values[1].1, moduli.poisson_xy));
    assert!(close(shear.values[0].1, moduli.shear / matrix.shear()));
    assert!(close(thermal.values[0].1, k[1][1] / matrix.conductivity));
}

/// The hexagonal array (cell 1 x sqrt 3, two fibres, f = 0.5, c = 10) with composite
/// pixels converges to the exact Rayleigh value at first order (relative errors of
/// lambda_xx, lambda_yy measured 4.4e-4, 6.4e-4 at N = 64 (64 x 112), 1.4e-4, 1.5e-4 at
/// N = 256; bound: N = 256 below 0.4 times N = 64 and below 3e-4). On the 128 x 224 grid (ny the fast FFT length nearest 128 sqrt 3):
/// the conductivity is isotropic to discretization accuracy (|xx - yy| / xx measured
/// 3.8e-5, bound 2e-4), xy = 0 to round-off (the mirror x -> Lx/2 - x maps the grid onto
/// itself; measured 5e-17, bound 1e-9), both within 1e-3 of Rayleigh (measured 2.6e-4,
/// 2.9e-4). The plane-stress stiffness is isotropic too: C22 = C11 and C12 + 2 C66 = C11
/// within 8e-4 of C11 (measured 7.3e-5 and 2.4e-4), C16 = C26 = 0 (measured 6e-17,
/// bound 1e-9 of C11).
#[test]
fn hexagonal_array_is_isotropic_and_matches_rayleigh() {
    let hex = cell(Microstructure::Hexagonal, hexagonal(1.0, 0.5).unwrap());
    let exact = rayleigh_conductivity(Lattice::Hexagonal, hex.fraction(), 10.0)
        .unwrap()
        .conductivity();
    let lambda_m = Config::default().matrix().conductivity;
    // Convergence to the exact value: the errors of lambda_xx and lambda_yy.
    let errors = |n: usize| {
        let k = tensor(&solve(
            &fft(n, PixelRule::Composite, false),
            &hex,
            Problem::Thermal,
            10.0,
        ));
        [0, 1].map(|i| (k[i][i] / lambda_m - exact).abs() / exact)
    };
    let (coarse, fine) = (errors(64), errors(256));
    eprintln!("hexagonal errors against Rayleigh: N = 64 {coarse:?}, N = 256 {fine:?}");
    for (c, f) in coarse.iter().zip(&fine) {
        assert!(*f < 0.4 * c && *f < 3e-4, "{coarse:?} -> {fine:?}");
    }
    let method = fft(128, PixelRule::Composite, false);
    let eff = solve(&method, &hex, Problem::Thermal, 10.0);
    let name = eff.info.solver.as_deref().unwrap();
    assert!(
        name.contains("grid=128x224") && name.contains("full-tensor"),
        "{name}"
    );
    let k = tensor(&eff);
    let (xx, yy) = (k[0][0] / lambda_m, k[1][1] / lambda_m);
    let anisotropy = (xx - yy).abs() / xx;
    let (err_xx, err_yy) = ((xx - exact).abs() / exact, (yy - exact).abs() / exact);
    eprintln!(
        "hexagonal conductivity: xx {xx:.8} yy {yy:.8} xy {:.2e} rayleigh {exact:.8}: \
         |xx-yy|/xx {anisotropy:.2e}, errors {err_xx:.2e} {err_yy:.2e}",
        k[0][1] / lambda_m
    );
    assert!(anisotropy < 2e-4, "{k:?}");
    assert!(k[0][1].abs() < 1e-9 * k[0][0] && k[1][0].abs() < 1e-9 * k[0][0]);
    assert!(err_xx < 1e-3 && err_yy < 1e-3, "{xx} {yy} vs {exact}");
    // The reported value is lambda_yy.
    assert_eq!(eff.values[0].1, yy);

    let c = tensor(&solve(&method, &hex, Problem::Shear, 10.0));
    let c11 = c[0][0];
    let (axes, shear) = (
        (c[1][1] - c11).abs() / c11,
        (c[0][1] + 2.0 * c[2][2] - c11).abs() / c11,
    );
    let coupling = [c[0][2], c[1][2], c[2][0], c[2][1]]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        / c11;
    eprintln!("hexagonal stiffness: |C22-C11| {axes:.2e}, |C12+2C66-C11| {shear:.2e}, C16,C26 {coupling:.2e}");
    assert!(axes < 8e-4 && shear < 8e-4, "{c:?}");
    assert!(coupling < 1e-9, "{c:?}");
}

/// A phase image of the cell, pixel for pixel at the grid's size, is the cell with centre
/// pixels: the same pixel map and the same answers to round-off (bound 1e-13 relative),
/// for the paper's square cell (whose circle answer takes the symmetry shortcut for the
/// thermal value) and for the rectangular hexagonal cell. An image of another size is
/// resampled, and the answer says so.
#[test]
fn image_of_the_cell_gives_the_circle_answer() {
    let paper = Config::default().cell().unwrap();
    let hex = cell(Microstructure::Hexagonal, hexagonal(1.0, 0.5).unwrap());
    for (analytic, n) in [(&paper, 64usize), (&hex, 40)] {
        let geometry = FibreGeometry::new(analytic, n).unwrap();
        let image = analytic
            .geometry
            .pixelate(geometry.nx, geometry.ny)
            .unwrap();
        let (lx, ly) = (analytic.lx(), analytic.ly());
        let pictured = cell(
            Microstructure::File,
            PeriodicCell::with_image(lx, ly, image),
        );
        let from_image = FibreGeometry::new(&pictured, n).unwrap();
        assert!(!from_image.resampled);
        assert_eq!(geometry.centre_inside, from_image.centre_inside);
        for full in [false, true] {
            let method = fft(n, PixelRule::Centre, full);
            for problem in [Problem::Thermal, TENSION, Problem::Shear] {
                if !full && problem.is_elastic() {
                    // The shortcut reads the elastic answer from fewer loads: equal to
                    // solver tolerance only, checked with `full` below.
                    continue;
                }
                let a = solve(&method, analytic, problem, 30.0);
                let b = solve(&method, &pictured, problem, 30.0);
                for ((_, va), (_, vb)) in a.values.iter().zip(&b.values) {
                    assert!(
                        (va - vb).abs() <= 1e-13 * va.abs(),
                        "{problem:?}: {va} vs {vb}"
                    );
                }
                assert_eq!(b.info.extra.get("resampled"), Some(&0.0));
            }
        }
    }
    // The paper's cell as a 100 x 100 image on the 64 x 64 grid: resampled, and the value
    // stays within the discretization error of the centre rule (measured 0.31 % from the
    // circles at N = 64; bound 1 %).
    let image = paper.geometry.pixelate(100, 100).unwrap();
    let pictured = cell(
        Microstructure::File,
        PeriodicCell::with_image(paper.lx(), paper.ly(), image),
    );
    let method = fft(64, PixelRule::Centre, false);
    let b = solve(&method, &pictured, Problem::Thermal, 30.0);
    assert_eq!(b.info.extra.get("resampled"), Some(&1.0));
    let a = solve(&method, &paper, Problem::Thermal, 30.0);
    let (va, vb) = (a.values[0].1, b.values[0].1);
    eprintln!("resampled image: {vb} vs circles {va}");
    assert!((va - vb).abs() < 0.01 * va, "{va} vs {vb}");
}

/// The smallest resolution the error names from the message "use --resolution K".
fn suggested_resolution(err: &Error) -> usize {
    let text = err.to_string();
    let tail = text
        .split("--resolution ")
        .nth(1)
        .unwrap_or_else(|| panic!("no --resolution in: {text}"));
    tail.split_whitespace().next().unwrap().parse().unwrap()
}

/// Grids too coarse for the fibres, for a gap or for a flat cell are invalid input naming
/// `--resolution` and the smallest value that passes (the value passes, one less fails).
#[test]
fn coarse_grids_are_refused_naming_the_resolution() {
    let small_fibres = cell(
        Microstructure::SquareArray,
        square_array(1.0, 0.01).unwrap(),
    );
    let narrow_gap = cell(
        Microstructure::SquareArray,
        square_array(1.0, 0.78).unwrap(),
    );
    let small_hex = cell(Microstructure::Hexagonal, hexagonal(1.0, 0.02).unwrap());
    let flat = cell(
        Microstructure::File,
        PeriodicCell::with_circles(
            1.0,
            0.05,
            vec![Circle {
                centre: [0.5, 0.02],
                radius: 0.02,
            }],
        ),
    );
    for (cell, n, what) in [
        (&small_fibres, 16, "fibre diameter"),
        (&narrow_gap, 64, "gap"),
        (&small_hex, 16, "fibre diameter"),
        (&flat, 64, "along y"),
    ] {
        let err =
            match fft(n, PixelRule::Composite, false).solve(&case(cell, Problem::Thermal, 5.0)) {
                Err(e) => e,
                Ok(_) => panic!("N = {n} accepted for {what}"),
            };
        assert!(matches!(err, Error::InvalidInput(_)), "{err}");
        let text = err.to_string();
        assert!(text.contains(what), "{text}");
        let need = suggested_resolution(&err);
        eprintln!("{what}: N = {n} refused, needs {need}");
        assert!(need > n);
        assert!(FibreGeometry::new(cell, need).is_ok(), "{text}");
        assert!(FibreGeometry::new(cell, need - 1).is_err(), "{text}");
    }
}

/// The pixel fractions of cells of many circles, some crossing the cell boundary, add
/// up to the exact inclusion fraction (1e-12), on square and rectangular grids.
#[test]
fn pixel_fractions_sum_to_the_inclusion_fraction() {
    let random = random_cell(11);
    let hex = cell(Microstructure::Hexagonal, hexagonal(1.0, 0.6).unwrap());
    let corners = cell(
        Microstructure::File,
        PeriodicCell::with_circles(
            2.0,
            1.3,
            vec![
                Circle {
                    centre: [0.05, 0.1],
                    radius: 0.3,
                },
                Circle {
                    centre: [1.0, 1.25],
                    radius: 0.2,
                },
                Circle {
                    centre: [1.2, 0.6],
                    radius: 0.25,
                },
                Circle {
                    centre: [1.95, 0.65],
                    radius: 0.1,
                },
            ],
        ),
    );
    for c in [&random, &hex, &corners] {
        let circles = c.geometry.circles().unwrap();
        let crossing = circles.iter().filter(|k| {
            let [x, y] = k.centre;
            x < k.radius || y < k.radius || x + k.radius > c.lx() || y + k.radius > c.ly()
        });
        assert!(crossing.count() > 0, "{circles:?}");
        for n in [64usize, 101] {
            let g = FibreGeometry::new(c, n).unwrap();
            let total = g.fraction.iter().sum::<f64>() / (g.nx * g.ny) as f64;
            eprintln!("{} x {}: {total} vs {}", g.nx, g.ny, c.fraction());
            assert!(
                (total - c.fraction()).abs() < 1e-12,
                "{total} vs {}",
                c.fraction()
            );
        }
    }
}

/// In one run context the tension and shear tests of a random cell share one solve of
/// the full stiffness: both carry the same tensor, bit for bit, equal to what separate
/// methods (each with its own context) compute.
#[test]
fn tension_and_shear_share_one_stiffness_solve() {
    let geometry = random(1.0, &RandomFibres::new(0.3, 8, 0.2, 5))
        .unwrap()
        .cell;
    let random_cell = cell(Microstructure::Random, geometry);
    let context = demhom::core::context::RunContext::shared();
    let shared = fft(64, PixelRule::Composite, false).in_context(&context);
    let tension = solve(&shared, &random_cell, TENSION, 10.0);
    let shear = solve(&shared, &random_cell, Problem::Shear, 10.0);
    assert_eq!(tension.tensor, shear.tensor);
    assert_eq!(tension.info.iterations, shear.info.iterations);
    let alone = solve(
        &fft(64, PixelRule::Composite, false),
        &random_cell,
        Problem::Shear,
        10.0,
    );
    assert_eq!(alone.tensor, shear.tensor);
    assert_eq!(alone.values, shear.values);
}
