//! The Rayleigh multipole solution of the square and hexagonal arrays: exact limits,
//! dilute expansions, reciprocity, bounds, lattice sums, the Perrins formula, the fitted
//! FE mesh, the near-touching asymptotic, bad input and the command line.

use std::f64::consts::PI;

use demhom::app::config::Config;
use demhom::core::case::{Microstructure, Problem};
use demhom::core::method::Method;
use demhom::stages::analytic::rayleigh::{
    conductivity_at_order, lattice_sums, rayleigh_conductivity, Lattice, MAX_ORDER,
};
use demhom::stages::analytic::{hashin_conductivity, hs_conductivity, perrins_conductivity};
use demhom::stages::fem::{Diagonal, FemMethod, MeshKind};
use demhom::Error;

const LATTICES: [Lattice; 2] = [Lattice::Square, Lattice::Hexagonal];

/// Gamma(1/4) and Gamma(1/3) to double precision.
const GAMMA_QUARTER: f64 = 3.625_609_908_221_908;
const GAMMA_THIRD: f64 = 2.678_938_534_707_747_6;

fn sigma(lattice: Lattice, f: f64, c: f64) -> f64 {
    rayleigh_conductivity(lattice, f, c).unwrap().conductivity()
}

fn beta(c: f64) -> f64 {
    if c.is_infinite() {
        1.0
    } else {
        (c - 1.0) / (c + 1.0)
    }
}

/// Maxwell-Garnett 1 + 2 f beta / (1 - f beta).
fn maxwell_garnett(f: f64, c: f64) -> f64 {
    let b = beta(c);
    1.0 + 2.0 * f * b / (1.0 - f * b)
}

/// Square lattice S_4 = Gamma(1/4)^8 / (960 pi^2) (lemniscatic case).
fn square_s4() -> f64 {
    GAMMA_QUARTER.powi(8) / (960.0 * PI * PI)
}

/// Hexagonal lattice (unit nearest-neighbour distance) S_6 = Gamma(1/3)^18 / (140 (2 pi)^6).
fn hexagonal_s6() -> f64 {
    GAMMA_THIRD.powi(18) / (140.0 * (2.0 * PI).powi(6))
}

/// The coefficient of the first correction to Maxwell-Garnett in the denominator:
/// 3 S_4^2 / pi^4 (square, times beta^2 f^4) and 5 S_6^2 (A_c / pi)^6 (hexagonal, times
/// beta^2 f^6), from the multipole system truncated at orders {1, 3} and {1, 5}.
fn kappa(lattice: Lattice) -> f64 {
    match lattice {
        Lattice::Square => 3.0 * square_s4().powi(2) / PI.powi(4),
        Lattice::Hexagonal => 5.0 * hexagonal_s6().powi(2) * (0.5 * 3f64.sqrt() / PI).powi(6),
    }
}

/// Brute-force sum of Re z^-n over the lattice points 0 < |z| <= radius.
fn disc_sum(lattice: Lattice, n: i32, radius: f64) -> f64 {
    let (ex, ey) = match lattice {
        Lattice::Square => ([1.0, 0.0], [0.0, 1.0]),
        Lattice::Hexagonal => ([1.0, 0.0], [0.5, 0.5 * 3f64.sqrt()]),
    };
    let k = (2.0 * radius).ceil() as i64 + 1;
    let mut sum = 0.0;
    for i in -k..=k {
        for j in -k..=k {
            if i == 0 && j == 0 {
                continue;
            }
            let x = i as f64 * ex[0] + j as f64 * ey[0];
            let y = i as f64 * ex[1] + j as f64 * ey[1];
            let r = x.hypot(y);
            if r <= radius {
                sum += r.powi(-n) * (f64::from(n) * y.atan2(x)).cos();
            }
        }
    }
    sum
}

/// c = 1 gives exactly 1 on both lattices at every fraction.
#[test]
fn unit_contrast_is_exactly_one() {
    for lattice in LATTICES {
        for frac in [0.01, 0.3, 0.7, 0.99, 0.999] {
            let f = frac * lattice.touching_fraction();
            assert_eq!(sigma(lattice, f, 1.0), 1.0, "{lattice:?} f = {f}");
        }
    }
}

/// The truncated systems are the classical formulas: order 1 is Maxwell-Garnett and
/// orders {1, 3} (square) / {1, 5} (hexagonal) add kappa beta^2 f^4 / f^6 to its
/// denominator, to 1e-14 relative.
#[test]
fn truncated_systems_are_maxwell_garnett_and_rayleigh() {
    for lattice in LATTICES {
        for f in [0.1, 0.4] {
            for c in [0.0, 0.05, 20.0, f64::INFINITY] {
                let mg = maxwell_garnett(f, c);
                let order1 = conductivity_at_order(lattice, f, c, 1).unwrap();
                assert!(
                    (order1 / mg - 1.0).abs() < 1e-14,
                    "{lattice:?} {order1} {mg}"
                );
                let (order, power) = match lattice {
                    Lattice::Square => (3, 4),
                    Lattice::Hexagonal => (5, 6),
                };
                let b = beta(c);
                let rayleigh =
                    1.0 + 2.0 * f * b / (1.0 - f * b - kappa(lattice) * b * b * f.powi(power));
                let v = conductivity_at_order(lattice, f, c, order).unwrap();
                assert!(
                    (v / rayleigh - 1.0).abs() < 1e-14,
                    "{lattice:?} {v} {rayleigh}"
                );
            }
        }
    }
    // The coefficients Perrins, McKenzie and McPhedran print: 0.305827 and 0.075422.
    assert!((kappa(Lattice::Square) - 0.305827).abs() < 1e-6);
    assert!((kappa(Lattice::Hexagonal) - 0.075422).abs() < 1e-6);
}

/// Dilute limit: sigma - MG = 2 kappa beta^3 f^5 / (1 - beta f)^2 (1 + O(f^4)) on the
/// square array and 2 kappa beta^3 f^7 / (1 - beta f)^2 (1 + O(f^6)) on the hexagonal
/// one, so (sigma - MG) / f^2 -> 0 and (sigma - MG) / f^5 (resp. f^7) tends to
/// 2 kappa beta^3; checked to 1e-4 relative at fractions where the neglected terms are
/// below 1e-5.
#[test]
fn dilute_limit_follows_maxwell_garnett_and_its_first_correction() {
    for (lattice, power, fractions) in [
        (Lattice::Square, 5, [0.02, 0.05]),
        (Lattice::Hexagonal, 7, [0.1, 0.15]),
    ] {
        for c in [0.0, 0.02, 50.0, f64::INFINITY] {
            let b = beta(c);
            for f in fractions {
                let diff = sigma(lattice, f, c) - maxwell_garnett(f, c);
                assert!((diff / (f * f)).abs() < 1e-3, "{lattice:?}: {diff}");
                let expected = 2.0 * kappa(lattice) * b.powi(3) / (1.0 - b * f).powi(2);
                let measured = diff / f.powi(power);
                assert!(
                    (measured / expected - 1.0).abs() < 1e-4,
                    "{lattice:?} f = {f} c = {c}: {measured} against {expected}"
                );
            }
        }
    }
}

/// Keller's reciprocity sigma(c) sigma(1/c) = 1 (2D, isotropic array) to 1e-12, and
/// sigma(0) sigma(inf) = 1.
#[test]
fn keller_reciprocity() {
    for lattice in LATTICES {
        for f in [0.1, 0.4, 0.7] {
            for c in [0.01, 0.3, 2.0, 50.0, 1000.0] {
                let p = sigma(lattice, f, c) * sigma(lattice, f, 1.0 / c);
                assert!((p - 1.0).abs() < 1e-12, "{lattice:?} f = {f} c = {c}: {p}");
            }
            let p = sigma(lattice, f, 0.0) * sigma(lattice, f, f64::INFINITY);
            assert!((p - 1.0).abs() < 1e-12, "{lattice:?} f = {f}: {p}");
        }
    }
}

/// The 2D Hashin-Shtrikman bounds hold on both lattices (to 1e-12 relative), up to
/// 99 % of the touching fraction, for contrasts 0 to inf.
#[test]
fn hashin_shtrikman_bounds_hold() {
    for lattice in LATTICES {
        for frac in [0.05, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 0.99] {
            let f = frac * lattice.touching_fraction();
            for c in [0.0, 0.01, 0.5, 2.0, 100.0, f64::INFINITY] {
                let v = sigma(lattice, f, c);
                let (k, w) = ([1.0, c], [1.0 - f, f]);
                let (lower, upper) = if c.is_infinite() {
                    (maxwell_garnett(f, c), f64::INFINITY)
                } else {
                    (
                        hs_conductivity(&k, &w, 1f64.min(c)),
                        hs_conductivity(&k, &w, 1f64.max(c)),
                    )
                };
                assert!(
                    v >= lower * (1.0 - 1e-12) && v <= upper * (1.0 + 1e-12),
                    "{lattice:?} f = {f} c = {c}: {v} not in [{lower}, {upper}]"
                );
            }
        }
    }
}

/// The lattice sums: S_4 (square) and S_6 (hexagonal) from the Eisenstein q-series
/// against their Gamma closed forms to 1e-14; S_2 = pi / A_c; the zero sums vanish.
#[test]
fn lattice_sums_match_closed_forms() {
    let s = lattice_sums(Lattice::Square, 12);
    assert!((s[4] / square_s4() - 1.0).abs() < 1e-14, "{}", s[4]);
    assert_eq!(s[2], PI);
    assert_eq!(s[6], 0.0);
    let h = lattice_sums(Lattice::Hexagonal, 12);
    assert!((h[6] / hexagonal_s6() - 1.0).abs() < 1e-14, "{}", h[6]);
    assert!((h[2] - 2.0 * PI / 3f64.sqrt()).abs() < 1e-15);
    assert_eq!(h[4], 0.0);
    assert_eq!(h[8], 0.0);
}

/// Brute-force disc sums agree with the lattice sums within their truncation error,
/// bounded by the tail integral 2 pi R^{2-n} / ((n - 2) A_c) (plus 1e-13 of round-off);
/// at large n a disc of radius 6 is exact to double precision and checks the
/// Weierstrass recurrence to 1e-11 relative up to n = 2000.
#[test]
fn lattice_sums_match_disc_sums() {
    for lattice in LATTICES {
        let sums = lattice_sums(lattice, 2000);
        let area = lattice.cell_area();
        let radius = 150.0;
        for n in [4usize, 6, 8, 10, 12, 16, 18, 24, 30, 36] {
            let brute = disc_sum(lattice, n as i32, radius);
            let tail = 2.0 * PI * radius.powi(2 - n as i32) / ((n as f64 - 2.0) * area);
            assert!(
                (brute - sums[n]).abs() <= tail + 1e-13,
                "{lattice:?} S_{n}: disc {brute}, lattice sum {}, tail bound {tail:e}",
                sums[n]
            );
        }
        for n in [60usize, 120, 300, 600, 1002, 1998] {
            let brute = disc_sum(lattice, n as i32, 6.0);
            let scale = brute.abs().max(1.0);
            assert!(
                (brute - sums[n]).abs() <= 1e-11 * scale,
                "{lattice:?} S_{n}: disc {brute}, recurrence {}",
                sums[n]
            );
        }
    }
}

/// At the paper's fraction f = pi/16 the Perrins formula equals the Rayleigh solution to
/// 1e-6 relative at the paper's 13 contrasts (measured worst 2.4e-8).
#[test]
fn perrins_formula_at_the_paper_fraction() {
    let f = PI / 16.0;
    let contrasts = Config::default().sweep.contrasts;
    assert_eq!(contrasts.len(), 13);
    for c in contrasts {
        let r = sigma(Lattice::Square, f, c);
        let p = perrins_conductivity(c, f);
        assert!(
            (p / r - 1.0).abs() < 1e-6,
            "c = {c}: perrins {p}, rayleigh {r}"
        );
        // Hashin is within 0.03 % at this fraction.
        assert!((hashin_conductivity(c, f) / r - 1.0).abs() < 3e-4);
    }
}

/// The periodic FE on the fitted mesh n = 160 (a few seconds) is within 2.5e-4 of the
/// exact value at c = 0.01 and 100 (its measured error there: 1.1e-4 and 1.9e-5; it
/// converges like h^2 with the fibre boundary resolved).
#[test]
fn fitted_fe_agrees_with_rayleigh() {
    let mut config = Config::default();
    config.fem.mesh_n = 160;
    config.fem.mesh = MeshKind::Fitted;
    config.fem.diagonal = Diagonal::Uniform;
    let f = config.cell().unwrap().fraction();
    let method = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    for c in [0.01, 100.0] {
        let v = method
            .solve(&config.case(Problem::Thermal, c).unwrap())
            .unwrap()
            .values[0]
            .1;
        let exact = sigma(Lattice::Square, f, c);
        assert!(
            (v / exact - 1.0).abs() < 2.5e-4,
            "c = {c}: FE {v}, rayleigh {exact}"
        );
    }
}

/// Near touching, perfectly conducting square array: Keller (1963) gives
/// sigma ~ pi sqrt(R / g) = pi^{3/2} / (2 sqrt(pi/4 - f)) for the gap g between
/// neighbours (the flux through the lubrication gap g + x^2 / R). The O(1) remainder
/// cancels in the difference between the gaps g = 1e-2 R and 1e-3 R: it follows the law
/// to 1 %, and the ratio to the asymptotic value tends to 1 (within 3 % at 1e-3).
#[test]
fn near_touching_follows_keller() {
    let fraction = |gap: f64| PI / (2.0 + gap).powi(2);
    let keller = |gap: f64| PI / gap.sqrt();
    let (g1, g2) = (1e-2, 1e-3);
    let (s1, s2) = (
        sigma(Lattice::Square, fraction(g1), f64::INFINITY),
        sigma(Lattice::Square, fraction(g2), f64::INFINITY),
    );
    let slope = (s2 - s1) / (keller(g2) - keller(g1));
    assert!((slope - 1.0).abs() < 0.01, "{s1} {s2}: slope {slope}");
    let (r1, r2) = (s1 / keller(g1), s2 / keller(g2));
    assert!((r2 - 1.0).abs() < 0.03 && (r2 - 1.0).abs() < (r1 - 1.0).abs());
    // The f form of the same law.
    let f = fraction(g2);
    let keller_f = PI.powf(1.5) / (2.0 * (PI / 4.0 - f).sqrt());
    assert!((keller_f / keller(g2) - 1.0).abs() < 1e-3);
}

/// Bad input gives clear errors, never a value.
#[test]
fn bad_input_is_refused() {
    for lattice in LATTICES {
        let fc = lattice.touching_fraction();
        for f in [fc, 1.01 * fc, 0.0, -0.1, f64::NAN, f64::INFINITY] {
            let e = rayleigh_conductivity(lattice, f, 2.0)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("fibre fraction") && e.contains(lattice.name()),
                "{e}"
            );
        }
        for c in [f64::NAN, -1.0, -f64::INFINITY] {
            let e = rayleigh_conductivity(lattice, 0.3, c)
                .unwrap_err()
                .to_string();
            assert!(e.contains("contrast must be >= 0"), "{e}");
        }
    }
    // Within 1e-9 of touching at c = inf the order needed exceeds the maximum.
    let f = Lattice::Hexagonal.touching_fraction() * (1.0 - 1e-9);
    match rayleigh_conductivity(Lattice::Hexagonal, f, f64::INFINITY) {
        Err(Error::NotConverged {
            iterations, solver, ..
        }) => {
            assert!(iterations <= MAX_ORDER && solver.contains("maximum multipole order"));
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

/// Cases: the hexagonal cell and contrasts 0 and inf are accepted by case construction
/// and by `rayleigh`, refused by the other methods with a message naming `rayleigh`;
/// the default cell's JSON has no microstructure key (the default kind, `single`).
#[test]
fn perrins_takes_the_limits_and_refuses_other_lattices() {
    let mut config = Config::default();
    let json = serde_json::to_string(&config.cell().unwrap()).unwrap();
    assert_eq!(
        json,
        r#"{"geometry":{"lx":0.035,"ly":0.035,"circles":[{"centre":[0.0175,0.0175],"radius":0.00875}]},"thickness":1.0}"#
    );
    let rayleigh = demhom::app::registry::find(&config, "rayleigh", &Problem::Thermal).unwrap();
    let perrins = demhom::app::registry::find(&config, "perrins", &Problem::Thermal).unwrap();
    // The paper's cell (f = 0.196): the Perrins formula at the limits agrees with the
    // multipole solution to its published accuracy (measured 1e-6 at f = 0.2).
    for c in [0.0, f64::INFINITY] {
        let case = config.case(Problem::Thermal, c).unwrap();
        let exact = rayleigh.solve(&case).unwrap().values[0].1;
        let pmm = perrins.solve(&case).unwrap().values[0].1;
        assert!(
            (pmm - exact).abs() < 1e-5 * exact,
            "c = {c}: {pmm} vs {exact}"
        );
    }
    config.cell.microstructure = Microstructure::Hexagonal.into();
    let case = config.case(Problem::Thermal, 10.0).unwrap();
    let answer = rayleigh.solve(&case).unwrap();
    let exact = sigma(Lattice::Hexagonal, case.plane().unwrap().fraction(), 10.0);
    assert_eq!(answer.values[0].1, exact);
    assert!(answer.info.extra["multipole_order"] >= 7.0);
    let e = perrins.solve(&case).unwrap_err().to_string();
    assert!(e.contains("hexagonal") && e.contains("square array"), "{e}");
    for c in [f64::NAN, -2.0] {
        let e = config.case(Problem::Thermal, c).unwrap_err().to_string();
        assert!(e.contains("contrast must be >= 0"), "{e}");
    }
}

/// The command line: one JSON line with the value and the multipole order.
#[test]
fn command_line_json() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_demhom"))
        .args([
            "thermal",
            "--method",
            "rayleigh",
            "--microstructure",
            "hexagonal",
            "--fraction",
            "0.5",
            "--contrast",
            "inf",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let line: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    let value = line["value"].as_f64().unwrap();
    let exact = sigma(Lattice::Hexagonal, 0.5, f64::INFINITY);
    assert!((value - exact).abs() < 1e-15, "{value} {exact}");
    let order = line["multipole_order"].as_f64().unwrap();
    assert!(order >= 7.0 && order.fract() == 0.0, "{order}");
    assert_eq!(line["row"], "RAY");
    assert_eq!(line["contrast"], "inf");
}

/// The adaptive stop is honest near touching: doubling the order reached changes the
/// value by less than 1e-12 relative (square and hexagonal, c = inf and 0, up to 99.9 %
/// of touching), and sigma(0) sigma(inf) = 1 still holds to 1e-11 there.
#[test]
fn adaptive_order_is_converged_near_touching() {
    for lattice in LATTICES {
        for frac in [0.9, 0.99, 0.999] {
            let f = frac * lattice.touching_fraction();
            let mut product = 1.0;
            for c in [f64::INFINITY, 0.0] {
                let r = rayleigh_conductivity(lattice, f, c).unwrap();
                let finer = conductivity_at_order(lattice, f, c, 2 * r.order + 1).unwrap();
                let d = (finer / r.conductivity() - 1.0).abs();
                assert!(d < 1e-12, "{lattice:?} f/fc = {frac} c = {c}: {d:e}");
                product *= r.conductivity();
            }
            assert!(
                (product - 1.0).abs() < 1e-11,
                "{lattice:?} f/fc = {frac}: {product}"
            );
        }
    }
}
