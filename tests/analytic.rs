//! Analytical models: published values, limits, bounds, and the transient
//! series against an independent finite-difference solution.

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::Material;
use demhom::harness::check::PaperTable;
use demhom::stages::analytic::transient::SlabProblem;
use demhom::stages::analytic::{
    hashin_conductivity, hs_conductivity, hs_moduli, mori_tanaka, perrins_conductivity, Moduli2d,
};

const F: f64 = std::f64::consts::PI / 16.0;

fn paper() -> PaperTable {
    PaperTable::load(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("references")
            .as_path(),
    )
    .expect("references/paper_table2.csv")
}

#[test]
fn hashin_matches_paper_hm_row_to_its_printed_digits() {
    let table = paper();
    for c in PAPER_CONTRASTS {
        let ours = hashin_conductivity(c, F);
        let published = table.value("HM", c).expect("HM value");
        assert!(
            (ours - published).abs() <= 0.0005,
            "c = {c}: {ours} vs {published}"
        );
    }
}

#[test]
fn perrins_limits_and_published_value() {
    assert!((perrins_conductivity(1.0, F) - 1.0).abs() < 1e-15);
    // Within 0.03 % of Hashin at f = pi/16 for every contrast.
    for c in PAPER_CONTRASTS {
        let (p, h) = (perrins_conductivity(c, F), hashin_conductivity(c, F));
        assert!(((p - h) / h).abs() < 3e-4, "c = {c}: {p} vs {h}");
    }
    // Perrins, McKenzie and McPhedran (1979), square array of cylinders, written here in
    // its published form with T = (1 + c) / (1 - c):
    // lambda*/lambda_m = 1 - 2 f / (T + f - 0.305827 f^4 T / (T^2 - 1.402958 f^8) - 0.013362 f^8).
    for c in [0.01, 0.5, 2.0, 100.0] {
        let t: f64 = (1.0 + c) / (1.0 - c);
        let published = 1.0
            - 2.0 * F
                / (t + F
                    - 0.305827 * F.powi(4) * t / (t * t - 1.402958 * F.powi(8))
                    - 0.013362 * F.powi(8));
        let ours = perrins_conductivity(c, F);
        assert!(
            (ours - published).abs() < 1e-12,
            "c = {c}: {ours} vs {published}"
        );
    }
    // Tends to Hashin as f -> 0: the difference is O(f^4), far below f.
    for f in [1e-1, 1e-2, 1e-3] {
        let d = (perrins_conductivity(100.0, f) - hashin_conductivity(100.0, f)).abs();
        assert!(d < 2.0 * f.powi(4), "f = {f}: difference {d}");
    }
}

#[test]
fn conductivity_hs_bounds_bracket_the_square_array() {
    for c in PAPER_CONTRASTS {
        let k = [1.0, c];
        let f = [1.0 - F, F];
        let lower = hs_conductivity(&k, &f, 1.0f64.min(c));
        let upper = hs_conductivity(&k, &f, 1.0f64.max(c));
        let p = perrins_conductivity(c, F);
        assert!(lower <= p + 1e-12 && p <= upper + 1e-12, "c = {c}");
        // Hashin is the bound with the matrix as reference.
        let matrix_side = if c >= 1.0 { lower } else { upper };
        assert!((matrix_side - hashin_conductivity(c, F)).abs() < 1e-12);
    }
}

fn matrix() -> Material {
    Config::default().matrix()
}

fn inclusion(c: f64) -> Material {
    let mut m = matrix();
    m.young *= c;
    m
}

#[test]
fn mori_tanaka_limits_bounds_and_consistency() {
    let m = matrix();
    let at_one = mori_tanaka(&m, &m, F);
    assert!((at_one.bulk / m.bulk_2d() - 1.0).abs() < 1e-14);
    assert!((at_one.shear / m.shear() - 1.0).abs() < 1e-14);
    assert!((at_one.young() / m.young - 1.0).abs() < 1e-14);
    assert!((at_one.poisson() - m.poisson).abs() < 1e-14);
    for c in PAPER_CONTRASTS {
        let i = inclusion(c);
        let mt = mori_tanaka(&m, &i, F);
        let phases = [Moduli2d::of(&m), Moduli2d::of(&i)];
        let f = [1.0 - F, F];
        let (soft, stiff) = if c >= 1.0 {
            (phases[0], phases[1])
        } else {
            (phases[1], phases[0])
        };
        let lower = hs_moduli(&phases, &f, soft);
        let upper = hs_moduli(&phases, &f, stiff);
        let tol = 1e-12 * m.young;
        assert!(
            lower.bulk - tol <= mt.bulk && mt.bulk <= upper.bulk + tol,
            "c = {c}"
        );
        assert!(
            lower.shear - tol <= mt.shear && mt.shear <= upper.shear + tol,
            "c = {c}"
        );
        // Equal to the bound on the matrix side.
        let matrix_side = if c >= 1.0 { lower } else { upper };
        assert!(
            (matrix_side.bulk - mt.bulk).abs() < tol && (matrix_side.shear - mt.shear).abs() < tol
        );
        // E and nu consistent with K and G (plane stress).
        let (e, nu) = (mt.young(), mt.poisson());
        assert!((e / (2.0 * (1.0 - nu)) / mt.bulk - 1.0).abs() < 1e-13);
        assert!((e / (2.0 * (1.0 + nu)) / mt.shear - 1.0).abs() < 1e-13);
        // Fraction 0 gives the matrix, fraction 1 the inclusion.
        let none = mori_tanaka(&m, &i, 0.0);
        let all = mori_tanaka(&m, &i, 1.0);
        assert!((none.young() / m.young - 1.0).abs() < 1e-13);
        assert!((all.young() / i.young - 1.0).abs() < 1e-12, "c = {c}");
        assert!((all.poisson() - i.poisson).abs() < 1e-12);
    }
}

fn slab() -> SlabProblem {
    let config = Config::default();
    SlabProblem {
        length: config.cell.side,
        diffusivity: config.matrix().diffusivity(),
        t_bottom: 25.0,
        t_top: 100.0,
        t_initial: 25.0,
    }
}

#[test]
fn series_boundary_values_and_steady_limit() {
    let s = slab();
    for t in [0.01, 3.0, 30.0, 150.0] {
        assert!((s.temperature(0.0, t) - 25.0).abs() < 1e-9);
        assert!((s.temperature(s.length, t) - 100.0).abs() < 1e-9);
    }
    // Slowest mode decays as exp(-alpha pi^2 t / L^2), time constant ~9.7 s.
    for k in 0..=10 {
        let y = s.length * k as f64 / 10.0;
        assert!((s.temperature(y, 1000.0) - s.steady(y)).abs() < 1e-9);
    }
}

/// Explicit FTCS on 400 intervals, dt = 0.25 dx^2 / alpha (stable below 0.5).
fn finite_difference(s: &SlabProblem, times: &[f64]) -> Vec<Vec<f64>> {
    let n = 400;
    let dx = s.length / n as f64;
    let dt_max = 0.25 * dx * dx / s.diffusivity;
    let mut u = vec![s.t_initial; n + 1];
    u[0] = s.t_bottom;
    u[n] = s.t_top;
    let mut next = u.clone();
    let mut t = 0.0;
    let mut out = Vec::new();
    for &target in times {
        let steps = ((target - t) / dt_max).ceil() as usize;
        let dt = (target - t) / steps as f64;
        let r = s.diffusivity * dt / (dx * dx);
        for _ in 0..steps {
            for i in 1..n {
                next[i] = u[i] + r * (u[i - 1] - 2.0 * u[i] + u[i + 1]);
            }
            std::mem::swap(&mut u, &mut next);
            u[0] = s.t_bottom;
            u[n] = s.t_top;
        }
        t = target;
        out.push(u.clone());
    }
    out
}

#[test]
fn series_matches_fine_finite_differences() {
    let s = slab();
    let times = [3.0, 30.0, 150.0];
    let fd = finite_difference(&s, &times);
    for (k, &t) in times.iter().enumerate() {
        let n = fd[k].len() - 1;
        let worst = (0..=n)
            .map(|i| (fd[k][i] - s.temperature(s.length * i as f64 / n as f64, t)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "t = {t}: max |FD - series| = {worst} C");
    }
}
