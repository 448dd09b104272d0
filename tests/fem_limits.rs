//! The FE at the contrast limits: pores or insulating fibres (c = 0) and perfectly
//! conducting or rigid fibres (c = inf; rigid fibres have more tests in fem_rigid.rs). Each test compares with an exact value
//! (Rayleigh, a laminate), with the same mesh at a large finite contrast (the limit is
//! the limit of the discrete problems), or checks a refusal; the comments give what was
//! measured.

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Microstructure, Problem, TopEdge};
use demhom::core::method::Method;
use demhom::core::microstructure::{PeriodicCell, PhaseImage};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fem::{Diagonal, FemConfig, FemMethod, MeshKind};
use demhom::stages::microstructure::{hexagonal, square_array};

fn config(n: usize, mesh: MeshKind) -> Config {
    Config {
        fem: FemConfig {
            mesh_n: n,
            mesh,
            diagonal: Diagonal::Uniform,
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

fn case(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Case {
    config.case_on(cell, problem, contrast).unwrap()
}

/// The periodic conductivity tensor / lambda_m.
fn tensor(config: &Config, cell: &Cell, contrast: f64) -> Vec<Vec<f64>> {
    let case = case(config, cell, Problem::Thermal, contrast);
    let method = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    let eff = method.solve(&case).unwrap();
    case.normalized_tensor(eff.tensor.as_ref().unwrap())
}

/// The DEM-style (`fem`) normalized value.
fn dem_style(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> f64 {
    let method = FemMethod::new(config.fem.clone(), false, &config.homogeneous_test);
    method
        .solve(&case(config, cell, problem, contrast))
        .unwrap()
        .values[0]
        .1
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

fn max_rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let scale = a[0][0].abs().max(a[1][1].abs());
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

/// Square array f = 0.3 on the fitted mesh n = 200: both limits within 3e-4 of Rayleigh
/// (measured 7e-5 and 1.3e-5 at the paper's f = 0.196), Keller's reciprocity
/// sigma(0) sigma(inf) = 1 to the same accuracy, and the DEM-style value equal to the
/// periodic one (the cell is mirror symmetric; measured 4e-11).
#[test]
fn square_array_limits_match_rayleigh_and_keller() {
    let config = config(200, MeshKind::Fitted);
    let cell = Cell::new(
        Microstructure::SquareArray,
        square_array(1.0, 0.3).unwrap(),
        1.0,
    );
    let mut product = 1.0;
    for c in [0.0, f64::INFINITY] {
        let exact = rayleigh_conductivity(Lattice::Square, 0.3, c)
            .unwrap()
            .conductivity();
        let k = tensor(&config, &cell, c);
        let err = (k[1][1] - exact).abs() / exact;
        assert!(err < 3e-4, "c = {c}: {} vs {exact} ({err:.2e})", k[1][1]);
        assert!((k[0][1] - k[1][0]).abs() < 1e-12, "{k:?}");
        let dem = dem_style(&config, &cell, Problem::Thermal, c);
        assert!(
            (dem - k[1][1]).abs() < 1e-8 * dem,
            "c = {c}: {dem} vs {}",
            k[1][1]
        );
        product *= k[1][1];
    }
    assert!(
        (product - 1.0).abs() < 6e-4,
        "sigma(0) sigma(inf) = {product}"
    );
}

/// The limits are the limits of the same discrete problem: on the hexagonal array
/// (fibres crossing the cell boundary) and on the same cell shifted so that a fibre
/// holds the periodic problem's pinned corner node, the tensors at c = 1e-5, 1e-6 and
/// 1e5, 1e6 approach the c = 0 and c = inf ones like 1/c or c (each step a factor of
/// about 10: measured 8.3e-5 then 8.1e-6 at c = 1e5, 1e6), to within 2e-5 at 1e-6 and
/// 1e6. (Beyond 1e7 the round-off of the ill-conditioned finite system dominates.) The
/// limits are within 2e-3 and 1e-2 of Rayleigh on this stepped mesh (measured at
/// n = 400: 5.8e-4 and 4.6e-3, first order in h).
#[test]
fn hexagonal_limits_are_the_limits_of_the_discrete_problem() {
    let config = config(200, MeshKind::Structured);
    let hex = hexagonal(1.0, 0.5).unwrap();
    let corner = hex.shifted(-0.25 * hex.lx, -0.25 * hex.ly);
    for geometry in [hex, corner] {
        let cell = Cell::new(Microstructure::Hexagonal, geometry, 1.0);
        for (limit, far, near) in [(0.0, 1e-5, 1e-6), (f64::INFINITY, 1e5, 1e6)] {
            let k = tensor(&config, &cell, limit);
            let d_far = max_rel_diff(&k, &tensor(&config, &cell, far));
            let d_near = max_rel_diff(&k, &tensor(&config, &cell, near));
            assert!(d_near < 2e-5, "c = {limit}: {d_near:.2e} at c = {near}");
            let ratio = d_far / d_near;
            assert!(
                (5.0..20.0).contains(&ratio),
                "c = {limit}: {d_far:.2e} / {d_near:.2e}"
            );
        }
    }
    let cell = Cell::new(Microstructure::Hexagonal, hexagonal(1.0, 0.5).unwrap(), 1.0);
    let config = self::config(400, MeshKind::Structured);
    for (c, tol) in [(0.0, 2e-3), (f64::INFINITY, 1e-2)] {
        let exact = rayleigh_conductivity(Lattice::Hexagonal, 0.5, c)
            .unwrap()
            .conductivity();
        let k = tensor(&config, &cell, c);
        let err = (k[1][1] - exact).abs() / exact;
        assert!(err < tol, "c = {c}: {} vs {exact} ({err:.2e})", k[1][1]);
    }
}

/// A laminate image (a band of fibre phase across x, a quarter of the height): with
/// insulating fibres the tensor is exact, lambda_xx = 3/4 and lambda_yy = 0 (series with
/// a zero conductivity), to round-off; perfectly conducting fibres then form a path
/// across the cell and the infinite answer is refused. An inclusion ring enclosing a
/// matrix island leaves the island floating at c = 0: refused.
#[test]
fn laminates_are_exact_and_percolation_is_refused() {
    let config = config(8, MeshKind::Structured);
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
    let k = tensor(&config, &cell, 0.0);
    assert!((k[0][0] - 0.75).abs() < 1e-12, "{k:?}");
    assert!(k[1][1].abs() < 1e-12 && k[0][1].abs() < 1e-12, "{k:?}");
    let e = error_of(&config, &cell, Problem::Thermal, f64::INFINITY, true);
    assert!(
        e.contains("connected path") && e.contains("infinite"),
        "{e}"
    );
    // A ring of inclusion pixels (the border of a 4 x 4 block) around a matrix island.
    let ring = PhaseImage {
        nx: 8,
        ny: 8,
        labels: (0..64)
            .map(|k| {
                let (i, j) = (k % 8, k / 8);
                let inside = (2..6).contains(&i) && (2..6).contains(&j);
                let core = (3..5).contains(&i) && (3..5).contains(&j);
                u8::from(inside && !core)
            })
            .collect(),
    };
    let cell = Cell::new(
        Microstructure::File,
        PeriodicCell::with_image(1.0, 1.0, ring),
        1.0,
    );
    for periodic in [true, false] {
        let e = error_of(&config, &cell, Problem::Thermal, 0.0, periodic);
        assert!(e.contains("separate pieces"), "{e}");
    }
}

/// Pores and rigid fibres in elasticity: the DEM-style moduli at c = 0 are the limits of
/// c = 1e-8 (within 1e-6) and lie in (0, 1); those at c = inf the limits of c = 1e6 and
/// above 1.
#[test]
fn pores_and_rigid_fibres_in_elasticity() {
    let config = config(60, MeshKind::Structured);
    let cell = config.cell().unwrap();
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        let (zero, near) = (
            dem_style(&config, &cell, problem, 0.0),
            dem_style(&config, &cell, problem, 1e-8),
        );
        assert!(zero > 0.0 && zero < 1.0, "{problem:?}: {zero}");
        assert!(
            (zero - near).abs() < 1e-6 * zero,
            "{problem:?}: {zero} vs {near}"
        );
        // Rigid fibres: the c = inf value is the limit of c = 1e6 (within 1e-4, about
        // 1 / c; measured 6.8e-7 (tension) and 4.6e-7 (shear)) and above 1.
        let (rigid, stiff) = (
            dem_style(&config, &cell, problem, f64::INFINITY),
            dem_style(&config, &cell, problem, 1e6),
        );
        println!("{problem:?}: c = inf {rigid}, c = 1e6 {stiff}");
        assert!(rigid > 1.0, "{problem:?}: {rigid}");
        assert!(
            (rigid - stiff).abs() < 1e-4 * rigid,
            "{problem:?}: {rigid} vs {stiff}"
        );
    }
}
