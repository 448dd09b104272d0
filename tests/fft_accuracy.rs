//! Accuracy of the FFT conductivity against the exact square-array value (Perrins,
//! McKenzie and McPhedran 1979) and the paper's FFT row.
//!
//! CI runs the small grids (first-order convergence of the centre-inside rule, the gain of
//! composite pixels). The paper's resolution N = 1024 is checked by the ignored tests:
//! `cargo test --release --test fft_accuracy -- --ignored` (about a minute on 2 cores).

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::Cell;
use demhom::stages::analytic::perrins_conductivity;
use demhom::stages::fft::{Iso, PixelMap, PixelRule, Scheme, SolveOptions, Solver};

/// The paper's Table 2 FFT row (Eyre-Milton, 1024^2 pixels, printed to 3 decimals) at
/// the 13 contrasts, from references/paper_table2.csv.
fn paper_fft() -> Vec<f64> {
    let table = demhom::harness::check::PaperTable::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("references"),
    )
    .unwrap();
    PAPER_CONTRASTS
        .iter()
        .map(|&c| table.value("FFT", c).expect("the paper's FFT row"))
        .collect()
}

fn cell() -> Cell {
    Config::default().cell().unwrap()
}

/// lambda_yy / lambda_m at `contrast` on an `n` grid.
fn normalized(solver: &mut Solver<2>, n: usize, contrast: f64, rule: PixelRule) -> f64 {
    let map = PixelMap::<2>::fibre(
        &cell(),
        n,
        Iso::conductor(1.0),
        Iso::conductor(contrast),
        rule,
    )
    .unwrap();
    let options = SolveOptions {
        scheme: solver.scheme(),
        stopping: demhom::stages::fft::Stopping::Equilibrium,
        tolerance: 1e-8,
        max_iterations: 5000,
    };
    solver.solve(&map, [0.0, 1.0], &options).unwrap().mean[1]
}

fn error(v: f64, contrast: f64) -> f64 {
    let exact = perrins_conductivity(contrast, cell().fraction());
    (v - exact) / exact
}

/// Centre-inside pixels converge at first order (the error halves when N doubles: band
/// 1.6-2.4 on the ratio, measured 1.93 and 1.94) and composite pixels are several times
/// more accurate at the same N (measured 0.13-0.16 of the centre rule's error; band 0.25).
/// Measured errors at N = 128: centre 5.4e-3, composite 7.0e-4 (band 1e-3), at both
/// c = 0.01 and 100.
#[test]
fn pixel_rules_converge_to_perrins() {
    for contrast in [0.01, 100.0] {
        let mut errors = Vec::new();
        for n in [64usize, 128] {
            let mut s = Solver::<2>::new(n, Scheme::EyreMilton).unwrap();
            let centre = error(normalized(&mut s, n, contrast, PixelRule::Centre), contrast);
            let composite = error(
                normalized(&mut s, n, contrast, PixelRule::Composite),
                contrast,
            );
            eprintln!("c = {contrast}, N = {n}: centre {centre:+.3e}, composite {composite:+.3e}");
            assert!(composite.abs() < 0.25 * centre.abs());
            errors.push((centre, composite));
        }
        let order_centre = errors[0].0 / errors[1].0;
        eprintln!("c = {contrast}: centre-rule error ratio N 64 -> 128 {order_centre:.3}");
        assert!(
            (1.6..2.4).contains(&order_centre),
            "centre-rule error ratio {order_centre} for N 64 -> 128"
        );
        // Composite pixels: within 0.1 % of the exact value already at N = 128.
        assert!(errors[1].1.abs() < 1e-3, "{errors:?}");
    }
}

/// N = 1024, centre-inside pixels: within 0.1 % of Perrins at every contrast (first order
/// from the CI test's 5.4e-3 at N = 128: 5.4e-3 x 128 / 1024 = 6.8e-4; measured 5.6e-4),
/// and within 0.002 of the paper's FFT row (its 3-decimal rounding 0.0005 plus our 0.1 %
/// of 1.48) wherever that row is itself within 0.002 of Perrins (all but c = 100, where
/// the paper prints 1.472 against the exact 1.4769).
#[test]
#[ignore = "N = 1024: run with --ignored"]
fn centre_pixels_at_1024_match_perrins_and_the_paper() {
    let n = 1024;
    let paper = paper_fft();
    let mut s = Solver::<2>::new(n, Scheme::EyreMilton).unwrap();
    for (k, &c) in PAPER_CONTRASTS.iter().enumerate() {
        let v = normalized(&mut s, n, c, PixelRule::Centre);
        let exact = perrins_conductivity(c, cell().fraction());
        eprintln!(
            "c = {c}: {v:.5} (Perrins {exact:.5}, paper {}), error {:+.4} %",
            paper[k],
            100.0 * (v - exact) / exact
        );
        assert!(error(v, c).abs() < 1e-3, "c = {c}: {v} vs {exact}");
        if (paper[k] - exact).abs() <= 0.002 {
            assert!((v - paper[k]).abs() <= 0.002, "c = {c}: {v} vs paper");
        }
    }
}

/// N = 1024, composite pixels: first order too (7.0e-4 at N = 128 in the CI test, so
/// 8.8e-5 at N = 1024); band 1.5e-4 of Perrins at every contrast (measured worst 8.6e-5,
/// c = 100).
#[test]
#[ignore = "N = 1024: run with --ignored"]
fn composite_pixels_at_1024_match_perrins() {
    let n = 1024;
    let mut s = Solver::<2>::new(n, Scheme::EyreMilton).unwrap();
    for &c in &PAPER_CONTRASTS {
        let v = normalized(&mut s, n, c, PixelRule::Composite);
        eprintln!("c = {c}: composite {v:.6}, error {:+.2e}", error(v, c));
        assert!(error(v, c).abs() < 1.5e-4, "c = {c}: {v}");
    }
}
