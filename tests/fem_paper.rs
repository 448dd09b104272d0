//! The FE rows against the paper's Table 2 and the fitted mesh against the exact
//! square-array conductivity (Perrins et al. 1979).
//!
//! CI: n = 100 (structured) and n = 160 (fitted), bands measured and stated below.
//! Full size (n = 700, about 1 min each on 2 cores):
//! `cargo test --release --test fem_paper -- --ignored`.

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::Problem;
use demhom::core::method::Method;
use demhom::stages::analytic::perrins_conductivity;
use demhom::stages::fem::{Diagonal, FemMethod, MeshKind};

/// The paper's Table 2 row `label` (normalized ETC, printed to 3 decimals) at the 13
/// contrasts, from references/paper_table2.csv.
fn paper_row(label: &str) -> Vec<f64> {
    let table = demhom::harness::check::PaperTable::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("references"),
    )
    .unwrap();
    PAPER_CONTRASTS
        .iter()
        .map(|&c| {
            table
                .value(label, c)
                .unwrap_or_else(|| panic!("no {label} value at c = {c}"))
        })
        .collect()
}

fn sweep(config: &Config, periodic: bool) -> Vec<f64> {
    let method = FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test);
    let cases: Vec<_> = PAPER_CONTRASTS
        .iter()
        .map(|&c| config.case(Problem::Thermal, c).unwrap())
        .collect();
    let out = std::sync::Mutex::new(vec![f64::NAN; cases.len()]);
    method.solve_sweep(&cases, &|k, r| {
        out.lock().unwrap()[k] = r.unwrap().values[0].1
    });
    out.into_inner().unwrap()
}

fn check_rows(n: usize, tol: f64) {
    let mut config = Config::default();
    config.fem.mesh_n = n;
    for (periodic, label) in [(false, "FEM"), (true, "2SFEM")] {
        let paper = paper_row(label);
        let ours = sweep(&config, periodic);
        let worst = ours
            .iter()
            .zip(&paper)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("n = {n} {label}: worst gap to the paper {worst:.5}");
        for ((c, a), b) in PAPER_CONTRASTS.iter().zip(&ours).zip(paper) {
            assert!(
                (a - b).abs() <= tol,
                "n={n} periodic={periodic} c={c}: {a:.5} vs paper {b} (tol {tol})"
            );
        }
    }
}

/// n = 100: the structured (staircase) interface overestimates the conductive fibre's
/// effect; measured worst gaps to the paper 0.0101 (FEM, c = 100: 1.48808 vs 1.478) and
/// 0.0111 (2SFEM, c = 100, against 1.477), so the CI band is 0.012 (as the quick FE bands
/// of references/bands/fem.csv).
#[test]
fn thermal_rows_near_paper_at_n100() {
    check_rows(100, 0.012);
}

/// n = 700, the paper's mesh size: both rows within 0.002 of the paper at every contrast.
/// The paper prints 3 decimals (0.0005) and its own FEM and 2SFEM rows differ by 0.001 at
/// c = 100 (1.478 and 1.477) although the two problems coincide for this cell (ours agree
/// to 7e-9 at n = 700): its mesh details are not ours. Measured worst gaps 0.00086 (FEM)
/// and 0.0016 (2SFEM, c = 100).
#[test]
#[ignore = "n = 700: about 1 min on 2 cores"]
fn thermal_rows_match_paper_at_n700() {
    check_rows(700, 0.002);
}

fn fitted_gap(n: usize, contrasts: &[f64]) -> f64 {
    let mut config = Config::default();
    config.fem.mesh_n = n;
    config.fem.mesh = MeshKind::Fitted;
    config.fem.diagonal = Diagonal::Uniform;
    let f = config.cell().unwrap().fraction();
    let method = FemMethod::new(config.fem.clone(), true, &config.homogeneous_test);
    contrasts
        .iter()
        .map(|&c| {
            let v = method
                .solve(&config.case(Problem::Thermal, c).unwrap())
                .unwrap()
                .values[0]
                .1;
            let exact = perrins_conductivity(c, f);
            (v - exact).abs() / exact
        })
        .fold(0.0, f64::max)
}

/// The fitted mesh converges to the exact square-array value; at n = 160 the measured
/// worst relative gap over c = 0.01 and 100 is 1.06e-4 (c = 0.01; 1.9e-5 at c = 100),
/// the CI band 2.5e-4.
#[test]
fn fitted_mesh_near_perrins_at_n160() {
    let gap = fitted_gap(160, &[0.01, 100.0]);
    println!("fitted n = 160: worst relative gap to Perrins {gap:.2e}");
    assert!(gap < 2.5e-4, "relative gap to Perrins {gap:e}");
}

/// n = 700: the fitted mesh converges at second order (tests/artifact_content.rs), so the
/// CI band carried from n = 160 is 2.5e-4 (160 / 700)^2 = 1.3e-5; band 2e-5 at every
/// contrast (measured worst 9.6e-6).
#[test]
#[ignore = "n = 700: about 1 min on 2 cores"]
fn fitted_mesh_matches_perrins_at_n700() {
    let gap = fitted_gap(700, &PAPER_CONTRASTS);
    println!("fitted n = 700: worst relative gap to Perrins {gap:.2e}");
    assert!(gap < 2e-5, "relative gap to Perrins {gap:e}");
}

/// Uniform mesh at n = 700: the Dirichlet-Neumann and periodic ETC, equal in the continuum
/// for this mirror-symmetric cell, within 1e-7 (measured 6.6e-9, against 9.1e-7 at
/// n = 100 in `fem_exact.rs`).
#[test]
#[ignore = "n = 700: about 1 min on 2 cores"]
fn dn_and_periodic_agree_at_n700() {
    let mut config = Config::default();
    config.fem.mesh_n = 700;
    let a = sweep(&config, false);
    let b = sweep(&config, true);
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!("n = 700: worst |DN - periodic| {worst:.2e}");
    for ((c, x), y) in PAPER_CONTRASTS.iter().zip(&a).zip(&b) {
        assert!((x - y).abs() < 1e-7, "c={c}: {x} vs {y}");
    }
}

/// The fitted mesh: no inverted triangle and the fibre's area within O((h/R)^2) of the
/// circle's (an inscribed polygon falls short by at most chord^2 / (6 R^2); the few edges
/// the conflict rule leaves crossing may tip it slightly over).
#[test]
fn fitted_mesh_is_valid_and_follows_the_circle() {
    let cell = Config::default().cell().unwrap();
    for n in [20, 27, 40, 101, 256] {
        for diagonal in [Diagonal::Uniform, Diagonal::Mirrored] {
            if diagonal == Diagonal::Mirrored && n % 2 == 1 {
                continue;
            }
            let mesh =
                demhom::stages::fem::Mesh::for_cell(&cell, n, MeshKind::Fitted, diagonal).unwrap();
            let ratio = mesh.min_area_ratio();
            assert!(ratio > 0.01, "n={n} {diagonal:?}: min area ratio {ratio}");
            let exact = std::f64::consts::PI * cell.single_fibre().unwrap().radius.powi(2);
            let h = cell.lx() / n as f64;
            let deficit = (exact - mesh.phase_area(1)) / exact;
            // chord <= sqrt(2) h: area deficit of an inscribed polygon <= chord^2 / (6 R^2)
            let bound = 2.0 * h * h / (6.0 * cell.single_fibre().unwrap().radius.powi(2));
            assert!(
                deficit.abs() <= bound,
                "n={n} {diagonal:?}: area deficit {deficit:e} (bound {bound:e})"
            );
        }
    }
}
