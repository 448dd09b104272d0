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
    // Perrins minus Hashin (Maxwell-Garnett) is, to leading order, the dipole-octupole
    // coupling 2 kappa beta^3 f^5 / (1 - beta f)^2 with beta = (c - 1) / (c + 1) and
    // kappa = 0.305827 (the coefficient of the formula below; derived from the lattice sum
    // S_4 in tests/rayleigh.rs); the next terms are smaller by O(f^4) relative. Checked at
    // f = pi/16 (largest |Perrins / Hashin - 1| over the paper's contrasts: 1.75e-4 at
    // c = 100) and for smaller fractions.
    let leading = |c: f64, f: f64| {
        let b = (c - 1.0) / (c + 1.0);
        2.0 * 0.305827 * b.powi(3) * f.powi(5) / (1.0 - b * f).powi(2)
    };
    for c in PAPER_CONTRASTS {
        let (p, h) = (perrins_conductivity(c, F), hashin_conductivity(c, F));
        let d = leading(c, F);
        assert!(
            (p - h - d).abs() <= F.powi(4) * d.abs() + 1e-15,
            "c = {c}: {p} vs {h}, leading difference {d}"
        );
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
    // Tends to Hashin as f -> 0 with that f^5 law (measured relative deviation from the
    // leading term 3e-5 at f = 0.1, 2.6e-7 at f = 0.03: below f^4).
    for c in [0.01, 100.0] {
        for f in [0.2, 0.1, 0.03] {
            let d = perrins_conductivity(c, f) - hashin_conductivity(c, f);
            let lead = leading(c, f);
            assert!(
                (d / lead - 1.0).abs() < f.powi(4),
                "c = {c} f = {f}: difference {d}, leading term {lead}"
            );
        }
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
    // Slowest mode decays as exp(-alpha pi^2 t / L^2), time constant L^2 / (pi^2 alpha) =
    // 9.7 s: at 1000 s its amplitude (48 C) is below 1e-40 C.
    for k in 0..=10 {
        let y = s.length * k as f64 / 10.0;
        assert!((s.temperature(y, 1000.0) - s.steady(y)).abs() < 1e-9);
    }
}

/// Explicit FTCS on `n` intervals, dt = 0.25 dx^2 / alpha (stable below 0.5).
fn finite_difference(s: &SlabProblem, times: &[f64], n: usize) -> Vec<Vec<f64>> {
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

/// FTCS with dt proportional to dx^2 is second order in dx, so its distance to the exact
/// solution drops 4-fold from 200 to 400 intervals. Against the series that holds at
/// 3 s and 30 s (measured ratios 4.0; errors 4.6e-4 C and 2.8e-5 C at 400 intervals): a
/// series off by d would show ratios (4 e + d) / (e + d) < 4, so a ratio of at least 3.5
/// bounds d below e / 5. At 150 s both are within 1e-9 C of the steady line.
#[test]
fn series_matches_fine_finite_differences() {
    let s = slab();
    let times = [3.0, 30.0, 150.0];
    let worst = |n: usize| -> Vec<f64> {
        let fd = finite_difference(&s, &times, n);
        times
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                (0..=n)
                    .map(|i| (fd[k][i] - s.temperature(s.length * i as f64 / n as f64, t)).abs())
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    let (coarse, fine) = (worst(200), worst(400));
    for (k, &t) in times.iter().enumerate() {
        eprintln!(
            "t = {t}: max |FD - series| {:.2e} C (200 intervals), {:.2e} C (400)",
            coarse[k], fine[k]
        );
        if t < 100.0 {
            let ratio = coarse[k] / fine[k];
            assert!(ratio > 3.5 && ratio < 4.5, "t = {t}: error ratio {ratio}");
            assert!(fine[k] < 1e-3, "t = {t}: max |FD - series| = {} C", fine[k]);
        } else {
            assert!(fine[k] < 1e-9, "t = {t}: max |FD - series| = {} C", fine[k]);
        }
    }
}
