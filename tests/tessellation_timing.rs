//! Tessellation time versus N (a table, no timed assertion). Ignored in CI; run with
//! `cargo test --release --test tessellation_timing -- --ignored --nocapture`.

use std::time::Instant;

use demhom::tessellation::{synthetic_packing, tessellate};

#[test]
#[ignore = "timing table; run by hand"]
fn tessellation_time_versus_particles() {
    let side = 0.035;
    let mut rows = Vec::new();
    println!("tessellation time (best of 3) on jittered-grid stand-in packings");
    println!(
        "{:>7} {:>10} {:>8} {:>7} {:>8} {:>8}",
        "N", "seconds", "bonds", "z", "dropped", "hull"
    );
    for per_side in [32usize, 45, 71, 100, 141] {
        let packing = synthetic_packing(per_side, side, 0.4, 1).unwrap();
        let mut best = f64::INFINITY;
        let mut net = None;
        for _ in 0..3 {
            let t = Instant::now();
            let n = tessellate(&packing).unwrap();
            best = best.min(t.elapsed().as_secs_f64());
            net = Some(n);
        }
        let net = net.unwrap();
        let n = packing.centres.len();
        println!(
            "{:>7} {:>10.5} {:>8} {:>7.3} {:>8} {:>8}",
            n,
            best,
            net.stats.bonds,
            net.stats.coordination,
            net.stats.dropped_edges,
            net.stats.dropped_hull_edges
        );
        rows.push((n as f64, best));
    }
    // Least-squares slope of log t against log N.
    let m = rows.len() as f64;
    let (sx, sy) = rows
        .iter()
        .fold((0.0, 0.0), |(a, b), &(n, t)| (a + n.ln(), b + t.ln()));
    let (mx, my) = (sx / m, sy / m);
    let (num, den) = rows.iter().fold((0.0, 0.0), |(a, b), &(n, t)| {
        (a + (n.ln() - mx) * (t.ln() - my), b + (n.ln() - mx).powi(2))
    });
    println!("growth exponent d log t / d log N = {:.2}", num / den);
}
