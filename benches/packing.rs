//! Packing benchmark: time, events per particle and the cost counters of the
//! event-driven growth versus N, walls and periodic, then (walls) the tessellation time
//! (best of 3) of the same packing, with growth exponents.
//!
//! `cargo bench --bench packing [-- MAX_N] [walls|periodic] [nolists]` (default MAX_N =
//! 20000, both boundaries; sizes 1000, 5000, 20000, 100000 up to MAX_N; `nolists`: the
//! growth without its neighbour lists, the same packing). One run per size, seed
//! 1, CV 0.3, the default settings (periodic: the square cell of the same side). Run with
//! `RAYON_NUM_THREADS=1` for single-core figures (the packing itself is sequential).
//! Columns: CPU and wall-clock seconds of the packing, CPU microseconds per particle and
//! per event (flat in N for a linear cost), the wall-clock seconds of its growth and DEM
//! stages, events per particle, the share of stale events, pair tests per
//! prediction, the share of predictions answered from the neighbour lists, DEM steps,
//! compacity, coordination, radius CV, rattlers, tessellation.

use std::time::Instant;

use demhom::stages::packing::{pack, pack_periodic, PackingBoundary, PackingConfig, PackingStats};
use demhom::stages::tessellation::tessellate;

const SIDE: f64 = 0.035;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let max_n: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(20_000);
    let boundaries: Vec<PackingBoundary> = if args.iter().any(|a| a == "walls") {
        vec![PackingBoundary::Walls]
    } else if args.iter().any(|a| a == "periodic") {
        vec![PackingBoundary::Periodic]
    } else {
        vec![PackingBoundary::Walls, PackingBoundary::Periodic]
    };
    let lists = !args.iter().any(|a| a == "nolists");
    let sizes: Vec<usize> = [1000, 5000, 20_000, 100_000]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    println!(
        "{:>8} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7} {:>7} {:>6} {:>8} {:>7} {:>7} {:>7} {:>6} {:>8}",
        "boundary",
        "N",
        "cpu_s",
        "seconds",
        "us/N",
        "us/ev",
        "lsa_s",
        "dem_s",
        "ev/N",
        "stale%",
        "tests/p",
        "list%",
        "steps",
        "phi",
        "z",
        "cv",
        "ratt%",
        "tess_ms"
    );
    for &boundary in &boundaries {
        let mut log_n = Vec::new();
        let mut log_t = Vec::new();
        let mut log_e = Vec::new();
        for &n in &sizes {
            let config = PackingConfig {
                particles: n,
                seed: 1,
                boundary,
                lsa_neighbour_lists: lists,
                ..Default::default()
            };
            let start = Instant::now();
            let cpu_start = cpu_seconds();
            let (stats, tess): (PackingStats, f64) = match boundary {
                PackingBoundary::Walls => match pack(&config, SIDE) {
                    Ok(p) => {
                        let mut tess = f64::INFINITY;
                        for _ in 0..3 {
                            let t0 = Instant::now();
                            tessellate(&p).expect("tessellation of a valid packing");
                            tess = tess.min(t0.elapsed().as_secs_f64());
                        }
                        (p.stats, tess)
                    }
                    Err(e) => {
                        println!("{n:>7} error: {e}");
                        continue;
                    }
                },
                PackingBoundary::Periodic => match pack_periodic(&config, [SIDE, SIDE]) {
                    Ok(p) => (p.stats, f64::NAN),
                    Err(e) => {
                        println!("{n:>7} error: {e}");
                        continue;
                    }
                },
            };
            let t = stats.seconds.min(start.elapsed().as_secs_f64());
            // The packing's CPU time (the tessellation, best of 3, taken out by its time).
            let tess_total = if tess.is_finite() { 3.0 * tess } else { 0.0 };
            let cpu = (cpu_seconds() - cpu_start - tess_total).max(0.0);
            let pr = &stats.profile.growth;
            println!(
                "{:>8} {:>7} {:>8.2} {:>8.2} {:>8.1} {:>8.3} {:>8.2} {:>8.2} {:>7.0} {:>7.1} {:>7.1} {:>6.1} {:>8} {:>7.4} {:>7.3} {:>7.4} {:>6.1} {:>8.1}",
                format!("{boundary:?}").to_lowercase(),
                n,
                cpu,
                t,
                1e6 * cpu / n as f64,
                1e6 * cpu / stats.events.max(1) as f64,
                stats.profile.lsa_seconds,
                stats.profile.dem_seconds,
                stats.events as f64 / n as f64,
                100.0 * pr.stale_events as f64 / stats.events.max(1) as f64,
                pr.pair_tests as f64 / pr.predictions.max(1) as f64,
                100.0 * pr.list_predictions as f64 / pr.predictions.max(1) as f64,
                stats.dem_steps,
                stats.compacity,
                stats.coordination_contacts,
                stats.cv,
                100.0 * stats.rattlers as f64 / n as f64,
                1e3 * tess
            );
            log_n.push((n as f64).ln());
            log_t.push(if cpu > 0.0 { cpu.ln() } else { t.ln() });
            log_e.push((stats.events as f64).ln());
        }
        if log_n.len() >= 2 {
            println!(
                "{boundary:?}: growth exponent (least squares, log-log): CPU time ~ N^{:.2}, events ~ N^{:.2}",
                slope(&log_n, &log_t),
                slope(&log_n, &log_e),
            );
        }
    }
}

/// CPU time of this process (user + system, s) from /proc/self/stat (Linux; NaN
/// elsewhere): on a shared machine the wall-clock time also counts the waits.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name: utime and stime are the 12th and
    // 13th, in clock ticks of 1/100 s.
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let tick = |k: usize| fields.get(k).and_then(|f| f.parse::<f64>().ok());
    match (tick(11), tick(12)) {
        (Some(user), Some(system)) => (user + system) / 100.0,
        _ => f64::NAN,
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
