//! The DEM thermal method on the real packing pipeline (pack -> tessellate -> solve).
//!
//! CI: a small packing (N = 300) through the `Method` interface. The seed studies behind
//! the quick and full bands of references/bands/dem_thermal.csv (12 packings each of
//! N = 1000 and N = 5000, about 1.5 min) are `#[ignore]`d: run them with
//! `cargo test --release --test dem_thermal_packing -- --ignored --nocapture`.

use std::sync::Mutex;

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::{Problem, Property};
use demhom::core::method::Method;
use demhom::stages::analytic::{hs_conductivity, perrins_conductivity};
use demhom::stages::dem::thermal::{
    bond_phases, flux_summary, solve_steady, BoundaryRule, DemThermal, InterfaceRule,
    ThermalNetwork,
};

#[test]
fn method_sweep_equals_single_solves_and_reports_info() {
    let mut config = Config::default();
    config.packing.particles = 300;
    let method = DemThermal::new(
        config.dem_thermal.clone(),
        config.packing.clone(),
        &config.homogeneous_test,
    );
    assert_eq!(method.id(), "dem");
    assert!(method.supports(&Problem::Thermal));
    assert!(!method.supports(&Problem::Shear));
    let contrasts = [0.1, 1.0, 10.0];
    let cases: Vec<_> = contrasts
        .iter()
        .map(|&c| config.case(Problem::Thermal, c).unwrap())
        .collect();
    let answers = Mutex::new(vec![None; cases.len()]);
    method.solve_sweep(&cases, &|k, r| {
        answers.lock().unwrap()[k] = Some(r.unwrap());
    });
    let answers = answers.into_inner().unwrap();
    for (case, swept) in cases.iter().zip(answers) {
        let swept = swept.unwrap();
        let single = method.solve(case).unwrap();
        // Same packing, same network, same factorization pattern: bit-identical.
        assert_eq!(swept.values, single.values);
        let v = swept.get(Property::Conductivity).unwrap();
        if case.contrast == 1.0 {
            assert!((v - 1.0).abs() < 1e-10, "homogeneous: {v}");
        }
        let info = &swept.info;
        assert_eq!(info.particles, Some(300));
        assert!(info.bonds.unwrap() > 600);
        assert_eq!(info.solver.as_deref(), Some("steady-cholesky"));
        let rel = info.extra["etc_relative_difference"];
        assert!(
            rel.abs() < 1e-9,
            "wall faces: eq. 12 and boundary ETC differ by {rel}"
        );
    }
    assert!(method
        .solve(&config.case(Problem::Shear, 2.0).unwrap())
        .is_err());
}

fn table(n: usize, seed: u64, rule: InterfaceRule) -> Vec<f64> {
    let mut config = Config::default();
    config.packing.particles = n;
    config.packing.seed = seed;
    let shared = demhom::stages::tessellation::packed_network(
        &demhom::core::context::RunContext::default(),
        &config.packing,
        config.cell.side,
    )
    .unwrap();
    let network = &shared.1;
    PAPER_CONTRASTS
        .iter()
        .map(|&c| {
            let case = config.case(Problem::Thermal, c).unwrap();
            let phases = bond_phases(network, case.plane().unwrap());
            let net = ThermalNetwork::build(
                network,
                &phases,
                &case,
                rule,
                BoundaryRule::WallFaces,
                25.0,
                100.0,
            )
            .unwrap();
            let sol = solve_steady(&net).unwrap();
            flux_summary(&net, &sol.temperatures).etc_eq12 / 30.0
        })
        .collect()
}

/// Signed relative errors DEM / exact - 1 at each of the paper's contrasts.
fn errors_vs_exact(values: &[f64]) -> Vec<f64> {
    let f = Config::default().cell().unwrap().fraction();
    PAPER_CONTRASTS
        .iter()
        .zip(values)
        .map(|(&c, v)| v / perrins_conductivity(c, f) - 1.0)
        .collect()
}

/// The largest relative excursion of `values` outside the Hashin-Shtrikman bounds of
/// their contrasts (0 when every value lies between them).
fn hs_excursion(values: &[f64]) -> f64 {
    let f = Config::default().cell().unwrap().fraction();
    PAPER_CONTRASTS
        .iter()
        .zip(values)
        .map(|(&c, &v)| {
            let (k, w) = ([1.0, c], [1.0 - f, f]);
            let a = hs_conductivity(&k, &w, 1.0);
            let b = hs_conductivity(&k, &w, c);
            let (lo, hi) = (a.min(b), a.max(b));
            ((lo - v) / lo).max((v - hi) / hi).max(0.0)
        })
        .fold(0.0, f64::max)
}

/// The relative half-width of the `dem` conductivity band of `profile` with centre
/// `centre` in references/bands/dem_thermal.csv.
fn reference_band(profile: &str, centre: &str) -> f64 {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("references")
        .join("bands")
        .join("dem_thermal.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let prefix = format!("{profile},dem,conductivity,*,{centre},");
    let line = text
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no {prefix} band in {}", path.display()));
    let fields: Vec<&str> = line.split(',').collect();
    assert_eq!(fields[5], "0", "the band is relative: {line}");
    fields[6].parse().unwrap()
}

/// Mean and sample standard deviation.
fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.len() as f64;
    let mean = v.iter().sum::<f64>() / m;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    (mean, sd)
}

/// The seed study behind the DEM conductivity bands of a profile: for each seed the
/// packing of `n` particles and the 13 contrasts with the default matrix-bound rule; every
/// seed's worst relative error against the exact value must lie in the profile's
/// `rayleigh` band and its worst excursion outside the HS bounds in the `hs-bracket` band
/// (the bands cover the packing realization, not only the configured seed). Prints the
/// errors and their mean and sample standard deviation at c = 0.01, where the error is
/// largest.
fn seed_study(profile: &str, n: usize, seeds: std::ops::RangeInclusive<u64>) {
    let (band, slack) = (
        reference_band(profile, "rayleigh"),
        reference_band(profile, "hs-bracket"),
    );
    let (mut at_low, mut worsts, mut outsides) = (Vec::new(), Vec::new(), Vec::new());
    let mut failures = Vec::new();
    for seed in seeds {
        let values = table(n, seed, InterfaceRule::MatrixBound);
        let e = errors_vs_exact(&values);
        let worst = e.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let outside = hs_excursion(&values);
        println!(
            "N = {n} seed {seed}: worst {:.3} % (c = 0.01 {:+.3} %, c = 100 {:+.3} %), outside HS {:.3} %",
            100.0 * worst,
            100.0 * e[0],
            100.0 * e[12],
            100.0 * outside
        );
        if worst >= band || outside > slack {
            failures.push(seed);
        }
        at_low.push(e[0]);
        worsts.push(worst);
        outsides.push(outside);
    }
    for (what, v) in [
        ("error at c = 0.01", &at_low),
        ("worst |error|", &worsts),
        ("excursion outside HS", &outsides),
    ] {
        let (mean, sd) = mean_sd(v);
        println!(
            "N = {n}, {what} over {} seeds: mean {:+.3} %, sample standard deviation {:.3} %, mean + 3 sd {:.3} %",
            v.len(),
            100.0 * mean,
            100.0 * sd,
            100.0 * (mean + 3.0 * sd)
        );
    }
    assert!(
        failures.is_empty(),
        "N = {n}: seeds {failures:?} outside the {profile} bands ({:.2} % of the exact value, {:.2} % outside HS)",
        100.0 * band,
        100.0 * slack
    );
}

/// N = 1000, the quick profile's packing. Measured over seeds 1-12: per-seed worst
/// |error| 0.20-0.91 % (seed 5, c = 0.01; the configured seed 1: 0.24 %), mean 0.40 %,
/// sample standard deviation 0.20 %; at c = 0.01 alone the mean is -0.14 % and the
/// standard deviation 0.37 %. Largest excursion outside HS 0.58 % (seed 2). The quick
/// bands (1.05 % and 0.75 %) are max(worst seed, mean + 3 sd) rounded up to 0.05 %.
#[test]
#[ignore]
fn single_inclusion_n1000_within_the_quick_bands_over_seeds() {
    seed_study("quick", 1000, 1..=12);
}

/// N = 5000, the full profile's packing (the paper claims 0.6 % at every contrast).
/// Measured over seeds 1-12: per-seed worst |error| 0.09-0.39 % (seed 1, the configured
/// seed, c = 0.01), mean 0.175 %, sample standard deviation 0.092 %; at c = 0.01 alone
/// the mean is -0.12 % and the standard deviation 0.14 %. Largest excursion outside HS
/// 0.18 % (seed 5). The full bands (0.5 % and 0.25 %) are max(worst seed, mean + 3 sd)
/// rounded up to 0.05 %; an aim of 0.3 % would be missed by seed 1.
#[test]
#[ignore]
fn single_inclusion_n5000_within_the_full_bands_over_seeds() {
    seed_study("full", 5000, 1..=12);
}
