//! FFT solver benchmark (issue 3): prints plain tables.
//!
//! `cargo bench --bench fft -- [MAX_N] [perf] [accuracy] [sweep] [elastic]`
//! - MAX_N (default 2048) limits the grid sizes 128, 256, ..., 2048;
//! - `perf`: per N, the time of the transforms of one iteration, and per scheme and
//!   contrast (0.01, 10, 100) the iterations to 1e-6, the time per iteration and the
//!   total solve time (conductivity, y gradient, centre-inside pixels);
//! - `accuracy`: normalized conductivity error against Perrins at the 13 contrasts for
//!   both pixel rules, N = 64 .. MAX_N (Eyre-Milton, tolerance 1e-8);
//! - `sweep`: the 13-contrast conductivity sweep of the `fft` method at N = min(1024, MAX_N);
//! - `elastic`: as `perf` for plane-stress elasticity (x strain), Eyre-Milton and CG.
//!
//! With no section named, all are run. Timings are wall-clock on a shared machine.

use std::time::Instant;

use demhom::analytic::perrins_conductivity;
use demhom::case::{Cell, Problem};
use demhom::config::{Config, PAPER_CONTRASTS};
use demhom::fft::transform::{Grid, SUMS};
use demhom::fft::{FftMethod, Iso, PixelMap, PixelRule, Scheme, SolveOptions, Solver};
use demhom::method::Method;

fn cell() -> Cell {
    let c = Config::default();
    c.cell()
}

/// Seconds per forward + inverse transform of a `D`-component field (median of `reps`).
fn fft_pair_time<const D: usize>(n: usize, reps: usize) -> f64 {
    let mut g = Grid::<D>::new(n, 1, false).expect("grid");
    for (i, v) in g.state.iter_mut().enumerate() {
        *v = ((i * 7919) % 1000) as f64 * 1e-3;
    }
    let scale = 1.0 / (n * n) as f64;
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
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
    times.sort_by(f64::total_cmp);
    times[reps / 2]
}

fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Basic => "basic",
        Scheme::EyreMilton => "eyre-milton",
        Scheme::Cg => "cg",
    }
}

fn perf(sizes: &[usize]) {
    println!("\n## Conductivity, centre-inside pixels, y gradient, tolerance 1e-6");
    println!("| N | scheme | fft pair (ms) | contrast | iterations | ms/iteration | ratio to fft | solve (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    let cell = cell();
    for &n in sizes {
        let reps = if n >= 2048 { 5 } else { 11 };
        let fft = fft_pair_time::<2>(n, reps);
        for scheme in [Scheme::Basic, Scheme::EyreMilton, Scheme::Cg] {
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
                let options = SolveOptions {
                    scheme,
                    tolerance: 1e-6,
                    max_iterations: 20_000,
                };
                let t = Instant::now();
                let sol = solver.solve(&map, [0.0, 1.0], &options).expect("solve");
                let total = t.elapsed().as_secs_f64();
                let per = total / sol.iterations as f64;
                println!(
                    "| {n} | {} | {:.2} | {contrast} | {} | {:.2} | {:.2} | {:.3} |",
                    scheme_name(scheme),
                    fft * 1e3,
                    sol.iterations,
                    per * 1e3,
                    per / fft,
                    total
                );
            }
        }
    }
}

fn elastic(sizes: &[usize]) {
    println!("\n## Plane-stress elasticity, centre-inside pixels, x strain, tolerance 1e-6");
    println!("| N | scheme | fft pair (ms) | contrast | iterations | ms/iteration | ratio to fft | solve (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    let cell = cell();
    for &n in sizes {
        let fft = fft_pair_time::<3>(n, 7);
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
                let options = SolveOptions {
                    scheme,
                    tolerance: 1e-6,
                    max_iterations: 20_000,
                };
                let t = Instant::now();
                let sol = solver
                    .solve(&map, [1.0, 0.0, 0.0], &options)
                    .expect("solve");
                let total = t.elapsed().as_secs_f64();
                let per = total / sol.iterations as f64;
                println!(
                    "| {n} | {} | {:.2} | {contrast} | {} | {:.2} | {:.2} | {:.3} |",
                    scheme_name(scheme),
                    fft * 1e3,
                    sol.iterations,
                    per * 1e3,
                    per / fft,
                    total
                );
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
    println!("| scheme | pixels | total (s) | iterations (sum) | max |error vs Perrins| (%) |");
    println!("|---|---|---|---|---|");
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
        method.solve_sweep(&cases, &|k, r| {
            results.lock().expect("lock")[k] = Some(r.expect("solve"));
        });
        let total = t.elapsed().as_secs_f64();
        let results = results.into_inner().expect("lock");
        let f = config.cell().fraction();
        let mut iterations = 0;
        let mut worst = 0.0f64;
        for (case, r) in cases.iter().zip(results) {
            let r = r.expect("answered");
            iterations += r.info.iterations.unwrap_or(0);
            let exact = perrins_conductivity(case.contrast, f);
            worst = worst.max((r.values[0].1 - exact).abs() / exact * 100.0);
        }
        println!(
            "| {} | {:?} | {total:.2} | {iterations} | {worst:.4} |",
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
    if run("perf") {
        perf(&sizes);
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
