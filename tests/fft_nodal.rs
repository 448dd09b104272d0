//! The nodal discretization of the FFT method: bilinear elements on the pixel grid,
//! solved by CG preconditioned with the FFT inverse of the reference operator.
//!
//! - Pixel-aligned laminates are exact (the fields are piecewise linear between nodes):
//!   the arithmetic (Voigt) and harmonic (Reuss) means to 1e-10, thermal and elastic.
//! - A homogeneous cell gives its own law (the patch test) in one iteration.
//! - The effective tensor of a random cell is symmetric, and its couplings, taken from
//!   the energies of pairs of iterates, are within the energy bound (not its square root).
//! - It converges to the exact square-array conductivity (Rayleigh multipoles) as the
//!   grid is refined, from above (a conforming displacement form is stiffer than the
//!   cell it samples) within 1 % at N = 128, closer at each doubling.
//! - Its iteration count neither grows with the grid (within 20 % from N = 128 to 1024
//!   at c = 100) nor much with contrast (at most 30 up to c = 1e6; the Fourier
//!   discretization with composite pixels needs about ten times as many at c = 1e4).
//! - The energy rule holds: the default tolerance against 1e-12, within 1e-6.
//! - Pores (contrast 0) are the limit of vanishing fibre conductivity: the answer at
//!   c = 0 (equilibrium rule, no spectral floor) is that at c = 1e-9 to 1e-6, and it
//!   is within 0.5 % of the exact pore array (Rayleigh), closer than the staggered grid.

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Effective, Microstructure, Problem, Property};
use demhom::core::method::Method;
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fft::nodal::{NodalLaws, NodalSolver};
use demhom::stages::fft::{
    Discretization, FftConfig, FftMethod, Iso, PixelRule, Scheme, SolveOptions, Stopping,
};
use demhom::stages::microstructure::{random, square_array, RandomFibres};

fn options(tolerance: f64) -> SolveOptions {
    SolveOptions {
        scheme: Scheme::Cg,
        stopping: Stopping::Energy,
        tolerance,
        max_iterations: 1000,
    }
}

fn nodal(resolution: usize, tolerance: f64) -> FftMethod {
    FftMethod::new(FftConfig {
        resolution,
        scheme: Scheme::Cg,
        discretization: Discretization::Nodal,
        pixels: PixelRule::Centre,
        tolerance,
        stopping: Stopping::Energy,
        ..FftConfig::default()
    })
}

fn solve(m: &FftMethod, cell: &Cell, problem: Problem, contrast: f64) -> Effective {
    let case: Case = Config::default().case_on(cell, problem, contrast).unwrap();
    m.solve(&case)
        .unwrap_or_else(|e| panic!("contrast {contrast}: {e}"))
}

/// Layers normal to x: pixel columns 0..nx/4 of phase 1 (fraction 1/4).
fn laminate_ids(nx: usize, ny: usize) -> Vec<u32> {
    (0..nx * ny).map(|p| u32::from(p % nx < nx / 4)).collect()
}

#[test]
fn pixel_aligned_laminates_are_exact() {
    // Eight rows: one block of the element pass, whose rows all wrap onto each other.
    let (nx, ny) = (32, 8);
    let ids = laminate_ids(nx, ny);
    let f = 0.25;
    // Conduction: k_xx harmonic, k_yy arithmetic.
    let (k0, k1) = (1.0, 37.0);
    let phases = [Iso::conductor(k0), Iso::conductor(k1)];
    let laws = NodalLaws::<2>::from_pixels(nx, ny, [2.0, 1.0], &phases, &ids).unwrap();
    let mut s = NodalSolver::<2, 1>::new(nx, ny).unwrap();
    let t = s.effective_tensor(&laws, &options(1e-13)).unwrap().tensor;
    let reuss = 1.0 / ((1.0 - f) / k0 + f / k1);
    let voigt = (1.0 - f) * k0 + f * k1;
    assert!((t[0][0] - reuss).abs() <= 1e-10 * reuss, "{t:?}");
    assert!((t[1][1] - voigt).abs() <= 1e-10 * voigt, "{t:?}");
    assert!(t[0][1].abs() <= 1e-10 * voigt, "{t:?}");
    // Plane-stress elasticity: the shear modulus across the layers is harmonic, the
    // stiffness along them (at free transverse stress averaged) is checked against the
    // laminate formula of the pixel module.
    let (m0, m1) = (Iso::elastic(1.0, 0.3), Iso::elastic(20.0, 0.2));
    let laws = NodalLaws::<3>::from_pixels(nx, ny, [2.0, 1.0], &[m0, m1], &ids).unwrap();
    let mut s = NodalSolver::<3, 2>::new(nx, ny).unwrap();
    let c = s.effective_tensor(&laws, &options(1e-13)).unwrap().tensor;
    let exact = demhom::stages::fft::pixels::laminate::<3>(&m0, &m1, f, [1.0, 0.0]);
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (c[i][j] - exact[i][j]).abs() <= 1e-10 * exact[0][0],
                "C[{i}][{j}] = {} against {}",
                c[i][j],
                exact[i][j]
            );
        }
    }
}

#[test]
fn a_homogeneous_cell_gives_its_law_at_once() {
    let (nx, ny) = (16, 24);
    let m = Iso::elastic(3.0, 0.25);
    let laws = NodalLaws::<3>::from_pixels(nx, ny, [1.0, 1.5], &[m], &vec![0; nx * ny]).unwrap();
    let mut s = NodalSolver::<3, 2>::new(nx, ny).unwrap();
    let t = s.effective_tensor(&laws, &options(1e-10)).unwrap();
    let exact = m.tensor::<3>();
    for i in 0..3 {
        for j in 0..3 {
            assert!((t.tensor[i][j] - exact[i][j]).abs() <= 1e-12 * exact[0][0]);
        }
    }
    // One restart pass per load: the starting residual is zero.
    assert_eq!(t.iterations, 3, "{t:?}", t = t.iterations);
}

#[test]
fn the_random_cell_tensor_is_symmetric_and_its_couplings_converge_like_the_bound() {
    let spec = RandomFibres::new(0.35, 6, 0.2, 11);
    let cell = Cell::new(
        Microstructure::Random,
        random(1.0, &spec).unwrap().cell,
        1.0,
    );
    let tensor = |tolerance: f64| {
        let eff = solve(&nodal(128, tolerance), &cell, Problem::Thermal, 30.0);
        let t = eff.tensor.clone().expect("the full tensor");
        assert_eq!(t.len(), 2);
        (t, eff.info.extra["stopping_energy_error"])
    };
    let (loose, bound) = tensor(1e-6);
    let (tight, _) = tensor(1e-12);
    // Taken from the energies of pairs of iterates, each coupling is off by at most the
    // product of the two loads' error norms: the bound times sqrt(k_xx k_yy).
    assert_eq!(loose[0][1], loose[1][0]);
    let scale = (tight[0][0] * tight[1][1]).sqrt();
    let error = (loose[0][1] - tight[0][1]).abs() / scale;
    assert!(
        error <= bound,
        "k_xy {} against {}: {error:.2e} of sqrt(k_xx k_yy), bound {bound:.2e}",
        loose[0][1],
        tight[0][1]
    );
}

#[test]
fn it_converges_to_the_exact_square_array_from_above() {
    let f = 0.4;
    let c = 20.0;
    let cell = Cell::new(
        Microstructure::SquareArray,
        square_array(1.0, f).unwrap(),
        1.0,
    );
    let exact = rayleigh_conductivity(Lattice::Square, f, c)
        .unwrap()
        .conductivity();
    let mut previous = f64::INFINITY;
    for n in [128, 256, 512] {
        let v = solve(&nodal(n, 1e-9), &cell, Problem::Thermal, c)
            .get(Property::Conductivity)
            .unwrap();
        let error = (v - exact) / exact;
        assert!(
            error > 0.0 && error < 1e-2 && error < previous,
            "N = {n}: {v} against {exact}, relative {error:.2e} (previous {previous:.2e})"
        );
        previous = error;
    }
}

#[test]
fn iterations_are_flat_in_the_grid_and_in_contrast() {
    let cell = Config::default().cell().unwrap();
    let iterations = |n: usize, c: f64| {
        solve(&nodal(n, 1e-6), &cell, Problem::Thermal, c)
            .info
            .iterations
            .unwrap()
    };
    let counts: Vec<usize> = [128, 256, 512, 1024]
        .iter()
        .map(|&n| iterations(n, 100.0))
        .collect();
    let (lo, hi) = (
        *counts.iter().min().unwrap() as f64,
        *counts.iter().max().unwrap() as f64,
    );
    assert!(hi <= 1.2 * lo, "iterations over N = 128..1024: {counts:?}");
    for c in [1e2, 1e4, 1e6, 1e-4] {
        let it = iterations(256, c);
        assert!(it <= 30, "c = {c}: {it} iterations");
    }
}

#[test]
fn the_energy_rule_bounds_the_error_of_the_value() {
    let cell = Config::default().cell().unwrap();
    for (problem, property, c) in [
        (Problem::Thermal, Property::Conductivity, 100.0),
        (Problem::Shear, Property::Shear, 50.0),
    ] {
        let loose = solve(&nodal(256, 1e-6), &cell, problem, c);
        let tight = solve(&nodal(256, 1e-12), &cell, problem, c);
        let (v, w) = (loose.get(property).unwrap(), tight.get(property).unwrap());
        let error = (v - w).abs() / w;
        assert!(error <= 1e-6, "{property:?}: {v} against {w}, {error:.2e}");
        assert!(error <= loose.info.extra["stopping_energy_error"] + 1e-15);
    }
}

#[test]
fn pores_are_the_limit_of_a_vanishing_fibre() {
    let cell = Config::default().cell().unwrap();
    let value = |m: &FftMethod, c: f64| {
        solve(m, &cell, Problem::Thermal, c)
            .get(Property::Conductivity)
            .unwrap()
    };
    let m = nodal(256, 1e-9);
    let (pores, nearly) = (value(&m, 0.0), value(&m, 1e-9));
    assert!(
        (pores - nearly).abs() <= 1e-6 * nearly,
        "c = 0: {pores}, c = 1e-9: {nearly}"
    );
    let staggered = FftMethod::new(FftConfig {
        resolution: 256,
        scheme: Scheme::Cg,
        discretization: Discretization::Staggered,
        ..FftConfig::default()
    });
    let other = value(&staggered, 0.0);
    let exact = rayleigh_conductivity(Lattice::Square, cell.fraction(), 0.0)
        .unwrap()
        .conductivity();
    // Measured at N = 256: nodal -1.7e-3, staggered -4.1e-3.
    let error = (pores - exact).abs() / exact;
    assert!(
        error <= 5e-3 && error < (other - exact).abs() / exact,
        "nodal {pores}, staggered {other}, exact {exact}"
    );
}
