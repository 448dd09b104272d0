//! FFT solver benchmark: prints plain tables.
//!
//! `cargo bench --bench fft -- [MAX_N] [perf] [accuracy] [sweep] [elastic] [no-basic]`
//! - MAX_N (default 2048) limits the grid sizes 128, 256, ..., 2048;
//! - `perf`: per N, the time of the transforms of one iteration, and per scheme and
//!   contrast (0.01, 10, 100) the iterations to 1e-6, the time per iteration and the
//!   total solve time (conductivity, y gradient, centre-inside pixels). The transform
//!   time (forward + inverse of the 2 components, through the same engine with trivial
//!   pointwise work) is measured right after each solve so both see the same load;
//! - `accuracy`: normalized conductivity error against Perrins at the 13 contrasts for
//!   both pixel rules, N = 64 .. MAX_N (Eyre-Milton, tolerance 1e-8);
//! - `sweep`: the 13-contrast conductivity sweep of the `fft` method at N = min(1024, MAX_N);
//! - `elastic`: as `perf` for plane-stress elasticity (x strain), Eyre-Milton and CG.
//!
//! With no section named, all are run. Timings are wall-clock on a shared machine.

use std::time::Instant;

use demhom::app::config::{Config, PAPER_CONTRASTS};
use demhom::core::case::{Cell, Problem};
use demhom::core::method::Method;
use demhom::stages::analytic::perrins_conductivity;
use demhom::stages::fft::transform::{Grid, SUMS};
use demhom::stages::fft::{FftMethod, Iso, PixelMap, PixelRule, Scheme, SolveOptions, Solver};

fn cell() -> Cell {
    let c = Config::default();
    c.cell().expect("the default cell")
}

/// CPU seconds (user + system, all threads) of this process, from /proc/self/stat
/// (clock ticks of 1/100 s, the Linux default); 0 where unavailable.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    let Some(after) = stat.rfind(')').map(|i| &stat[i + 1..]) else {
        return 0.0;
    };
    let fields: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 (utime) and 15 (stime) of proc(5); `after` starts at field 3.
    let ticks = |k: usize| fields.get(k - 3).and_then(|v| v.parse::<f64>().ok());
    match (ticks(14), ticks(15)) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => 0.0,
    }
}

/// Forward + inverse transform of a `D`-component field through the solvers' engine with
/// trivial pointwise work: (median wall seconds, CPU seconds per pair). Repeats until
/// 0.5 CPU s have been spent (at least 5 pairs) so the 10 ms CPU clock resolves it.
fn fft_pair_time<const D: usize>(n: usize) -> (f64, f64) {
    let mut g = Grid::<D>::new(n, 1, false).expect("grid");
    for (i, v) in g.state.iter_mut().enumerate() {
        *v = ((i * 7919) % 1000) as f64 * 1e-3;
    }
    let scale = 1.0 / (n * n) as f64;
    let mut times = Vec::new();
    let cpu0 = cpu_seconds();
    while times.len() < 5 || (cpu_seconds() - cpu0 < 0.5 && times.len() < 5000) {
        let t = Instant::now();
        g.forward_rows(|_, _, state, out| {
            out.copy_from_slice(state);
            [0.0; SUMS]
        });
        g.columns(true, |_, v, _, _| {
            for z in v.iter_mut() {
                *z *= scale;
            }
        });
        g.inverse_rows(|_, _, state, field| {
            state.copy_from_slice(field);
            [0.0; SUMS]
        });
        times.push(t.elapsed().as_secs_f64());
    }
    let cpu = (cpu_seconds() - cpu0) / times.len() as f64;
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], cpu)
}

/// One row of a performance table: solves, then times the transforms.
fn perf_row<const D: usize>(
    n: usize,
    scheme: Scheme,
    contrast: f64,
    solver: &mut Solver<D>,
    map: &PixelMap<D>,
    load: [f64; D],
) {
    let options = SolveOptions {
        scheme,
        stopping: demhom::stages::fft::Stopping::Equilibrium,
        tolerance: 1e-6,
        max_iterations: 20_000,
    };
    let cpu0 = cpu_seconds();
    let t = Instant::now();
    let sol = solver.solve(map, load, &options).expect("solve");
    let total = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - cpu0;
    // Measured right after the solve, so both see the same machine load.
    let (fft_wall, fft_cpu) = fft_pair_time::<D>(n);
    let it = sol.iterations as f64;
    println!(
        "| {n} | {} | {contrast} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} |",
        scheme_name(scheme),
        sol.iterations,
        total / it * 1e3,
        fft_wall * 1e3,
        total / it / fft_wall,
        cpu / it * 1e3,
        fft_cpu * 1e3,
        cpu / it / fft_cpu,
        total
    );
}

const PERF_HEADER: &str = "| N | scheme | contrast | iterations | ms/iteration | fft pair ms | ratio | cpu ms/iteration | cpu fft pair ms | cpu ratio | solve (s) |\n|---|---|---|---|---|---|---|---|---|---|---|";

fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Basic => "basic",
        Scheme::EyreMilton => "eyre-milton",
        Scheme::Cg => "cg",
    }
}

fn perf(sizes: &[usize], schemes: &[Scheme]) {
    println!("\n## Conductivity, centre-inside pixels, y gradient, tolerance 1e-6");
    println!("{PERF_HEADER}");
    let cell = cell();
    for &n in sizes {
        for &scheme in schemes {
            let mut solver = Solver::<2>::new(n, scheme).expect("solver");
            for contrast in [0.01, 10.0, 100.0] {
                let map = PixelMap::<2>::fibre(
                    &cell,
                    n,
                    Iso::conductor(30.0),
                    Iso::conductor(30.0 * contrast),
                    PixelRule::Centre,
                )
                .expect("map");
                perf_row(n, scheme, contrast, &mut solver, &map, [0.0, 1.0]);
            }
        }
    }
}

fn elastic(sizes: &[usize]) {
    println!("\n## Plane-stress elasticity, centre-inside pixels, x strain, tolerance 1e-6");
    println!("{PERF_HEADER}");
    let cell = cell();
    for &n in sizes {
        for scheme in [Scheme::EyreMilton, Scheme::Cg] {
            let mut solver = Solver::<3>::new(n, scheme).expect("solver");
            for contrast in [0.01, 10.0, 100.0] {
                let map = PixelMap::<3>::fibre(
                    &cell,
                    n,
                    Iso::elastic(65e9, 0.3),
                    Iso::elastic(65e9 * contrast, 0.3),
                    PixelRule::Centre,
                )
                .expect("map");
                perf_row(n, scheme, contrast, &mut solver, &map, [1.0, 0.0, 0.0]);
            }
        }
    }
}

fn accuracy(max_n: usize) {
    let cell = cell();
    let f = cell.fraction();
    let sizes: Vec<usize> = [64usize, 128, 256, 512, 1024, 2048]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    for rule in [PixelRule::Centre, PixelRule::Composite] {
        println!(
            "\n## Relative error of lambda*/lambda_m against Perrins (%), {} pixels, Eyre-Milton, tol 1e-8",
            match rule {
                PixelRule::Centre => "centre-inside",
                PixelRule::Composite => "composite",
            }
        );
        let header: Vec<String> = PAPER_CONTRASTS.iter().map(|c| format!("{c}")).collect();
        println!("| N | {} | max |abs| |", header.join(" | "));
        println!("|---|{}---|", "---|".repeat(PAPER_CONTRASTS.len()));
        for &n in &sizes {
            let mut solver = Solver::<2>::new(n, Scheme::EyreMilton).expect("solver");
            let mut row = Vec::new();
            let mut worst = 0.0f64;
            for &c in &PAPER_CONTRASTS {
                let map =
                    PixelMap::<2>::fibre(&cell, n, Iso::conductor(1.0), Iso::conductor(c), rule)
                        .expect("map");
                let options = SolveOptions {
                    scheme: Scheme::EyreMilton,
                    stopping: demhom::stages::fft::Stopping::Equilibrium,
                    tolerance: 1e-8,
                    max_iterations: 20_000,
                };
                let v = solver
                    .solve(&map, [0.0, 1.0], &options)
                    .expect("solve")
                    .mean[1];
                let exact = perrins_conductivity(c, f);
                let err = 100.0 * (v - exact) / exact;
                worst = worst.max(err.abs());
                row.push(format!("{err:+.4}"));
            }
            println!("| {n} | {} | {worst:.4} |", row.join(" | "));
        }
    }
}

fn sweep(n: usize) {
    println!("\n## 13-contrast conductivity sweep of the fft method, N = {n}");
    println!(
        "| scheme | pixels | total (s) | cpu (s) | iterations (sum) | max |error vs Perrins| (%) |"
    );
    println!("|---|---|---|---|---|---|");
    for (scheme, pixels) in [
        (Scheme::EyreMilton, PixelRule::Centre),
        (Scheme::Cg, PixelRule::Centre),
        (Scheme::EyreMilton, PixelRule::Composite),
    ] {
        let mut config = Config::default();
        config.fft.resolution = n;
        config.fft.scheme = scheme;
        config.fft.pixels = pixels;
        let cases: Vec<_> = PAPER_CONTRASTS
            .iter()
            .map(|&c| config.case(Problem::Thermal, c).expect("case"))
            .collect();
        let method = FftMethod::new(config.fft.clone());
        let results = std::sync::Mutex::new(vec![None; cases.len()]);
        let t = Instant::now();
        let cpu0 = cpu_seconds();
        method.solve_sweep(&cases, &|k, r| {
            results.lock().expect("lock")[k] = Some(r.expect("solve"));
        });
        let total = t.elapsed().as_secs_f64();
        let cpu = cpu_seconds() - cpu0;
        let results = results.into_inner().expect("lock");
        let f = config.cell().unwrap().fraction();
        let mut iterations = 0;
        let mut worst = 0.0f64;
        for (case, r) in cases.iter().zip(results) {
            let r = r.expect("answered");
            iterations += r.info.iterations.unwrap_or(0);
            let exact = perrins_conductivity(case.contrast, f);
            worst = worst.max((r.values[0].1 - exact).abs() / exact * 100.0);
        }
        println!(
            "| {} | {:?} | {total:.2} | {cpu:.2} | {iterations} | {worst:.4} |",
            scheme_name(scheme),
            pixels
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let max_n = args
        .iter()
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(2048);
    let sections = ["perf", "accuracy", "sweep", "elastic"];
    let named: Vec<&str> = sections
        .iter()
        .copied()
        .filter(|s| args.iter().any(|a| a == s))
        .collect();
    let run = |s: &str| named.is_empty() || named.contains(&s);
    let sizes: Vec<usize> = [128usize, 256, 512, 1024, 2048]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    println!(
        "# fft benchmark (rayon threads: {}, sizes up to {max_n})",
        rayon::current_num_threads()
    );
    // `no-basic` skips the (slow) basic scheme in the performance table.
    let schemes: Vec<Scheme> = if args.iter().any(|a| a == "no-basic") {
        vec![Scheme::EyreMilton, Scheme::Cg]
    } else {
        vec![Scheme::Basic, Scheme::EyreMilton, Scheme::Cg]
    };
    if args.iter().any(|a| a == "passes") {
        for &n in &sizes {
            let mut g = Grid::<1>::new(n, 1, false).expect("grid");
            let scale = 1.0 / (n * n) as f64;
            let mut t = [0.0; 3];
            for _ in 0..5 {
                // Per-pass wall times.
                let t0 = Instant::now();
                g.forward_rows(|_, _, state, out| {
                    out.copy_from_slice(state);
                    [0.0; SUMS]
                });
                let t1 = Instant::now();
                g.columns(true, |_, v, _, _| {
                    for z in v.iter_mut() {
                        *z *= scale;
                    }
                });
                let t2 = Instant::now();
                g.inverse_rows(|_, _, state, field| {
                    state.copy_from_slice(field);
                    [0.0; SUMS]
                });
                let t3 = Instant::now();
                t[0] += (t1 - t0).as_secs_f64() / 5.0;
                t[1] += (t2 - t1).as_secs_f64() / 5.0;
                t[2] += (t3 - t2).as_secs_f64() / 5.0;
            }
            println!(
                "N = {n}: rows fwd {:.2} ms, columns {:.2} ms, rows inv {:.2} ms",
                t[0] * 1e3,
                t[1] * 1e3,
                t[2] * 1e3
            );
        }
        return;
    }
    if args.iter().any(|a| a == "pair") {
        for &n in &sizes {
            let (w1, c1) = fft_pair_time::<1>(n);
            let (w2, c2) = fft_pair_time::<2>(n);
            println!(
                "N = {n}: forward + inverse pair, 1 component {:.2} ms ({:.2} cpu ms), 2 components {:.2} ms ({:.2} cpu ms)",
                w1 * 1e3, c1 * 1e3, w2 * 1e3, c2 * 1e3
            );
        }
        return;
    }
    if run("perf") {
        perf(&sizes, &schemes);
    }
    if run("elastic") {
        elastic(&sizes);
    }
    if run("accuracy") {
        accuracy(max_n);
    }
    if run("sweep") {
        sweep(max_n.min(1024));
    }
}
