//! Packing and tessellation benchmark: packing time, events and DEM steps, then the
//! tessellation time (best of 3) of the same packing, versus N, with growth exponents.
//!
//! `cargo bench --bench packing [-- MAX_N]` (default MAX_N = 20000; sizes 1000, 2000,
//! 5000, 10000, 20000 up to MAX_N). One run per size, seed 1, CV 0.3.

use std::time::Instant;

use demhom::stages::packing::{pack, PackingConfig};
use demhom::stages::tessellation::tessellate;

fn main() {
    let max_n: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(20_000);
    let sizes: Vec<usize> = [1000, 2000, 5000, 10_000, 20_000]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    println!(
        "{:>7} {:>9} {:>11} {:>9} {:>9} {:>7} {:>8} {:>10} {:>10} {:>8} {:>7}",
        "N",
        "seconds",
        "events",
        "ev/N",
        "steps",
        "phi",
        "z",
        "rattlers",
        "tess_ms",
        "bonds",
        "z_bond"
    );
    let mut log_n = Vec::new();
    let mut log_t = Vec::new();
    let mut log_e = Vec::new();
    let mut log_tess = Vec::new();
    for n in sizes {
        let config = PackingConfig {
            particles: n,
            seed: 1,
            ..Default::default()
        };
        let start = Instant::now();
        match pack(&config, 0.035) {
            Ok(p) => {
                let t = start.elapsed().as_secs_f64();
                // Tessellation (Delaunay, densification, clipped Voronoi): best of 3.
                let mut tess = f64::INFINITY;
                let mut network = None;
                for _ in 0..3 {
                    let t0 = Instant::now();
                    let net = tessellate(&p).expect("tessellation of a valid packing");
                    tess = tess.min(t0.elapsed().as_secs_f64());
                    network = Some(net);
                }
                let net = network.expect("three runs");
                let s = &p.stats;
                println!(
                    "{:>7} {:>9.2} {:>11} {:>9.0} {:>9} {:>7.4} {:>8.3} {:>10} {:>10.2} {:>8} {:>7.3}",
                    n,
                    t,
                    s.events,
                    s.events as f64 / n as f64,
                    s.dem_steps,
                    s.compacity,
                    s.coordination_contacts,
                    s.rattlers,
                    1e3 * tess,
                    net.stats.bonds,
                    net.stats.coordination
                );
                log_n.push((n as f64).ln());
                log_t.push(t.ln());
                log_e.push((s.events as f64).ln());
                log_tess.push(tess.ln());
            }
            Err(e) => println!("{n:>7} error: {e}"),
        }
    }
    if log_n.len() >= 2 {
        println!(
            "growth exponent (least squares, log-log): packing time ~ N^{:.2}, events ~ N^{:.2}, tessellation time ~ N^{:.2}",
            slope(&log_n, &log_t),
            slope(&log_n, &log_e),
            slope(&log_n, &log_tess)
        );
    }
}

fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}
