//! Rotated and staggered discretizations of the FFT method against the Fourier one, on
//! the paper's cell (one centred fibre, the default configuration): prints plain tables.
//!
//! `cargo bench --bench fft_discretizations -- [MAX_N] [thermal] [tension] [accuracy] [contrast]`
//! - MAX_N (default 1024) limits the grids 128, 256, 512, 1024;
//! - `thermal` / `tension`: per N, CG iterations and wall seconds of the `fft` method at
//!   contrast 0 (primal) and inf (dual) for each finite-difference discretization, and of
//!   Eyre-Milton with the Fourier discretization at contrast 100; the ratio column is the
//!   limit's time over the Eyre-Milton time (the bar: at most 3 at N = 1024);
//! - `accuracy`: the conductivity error against the exact square-array value (Rayleigh)
//!   at contrast 10 for fourier (Eyre-Milton), rotated and staggered (CG), N = 256 .. MAX_N;
//! - `contrast`: per N, CG iterations at contrast 100 and 1e4, the relative error at 100
//!   against the exact square-array value and milliseconds per iteration, for the Fourier
//!   and rotated discretizations with composite pixels, the staggered one with centre
//!   pixels and the nodal one with both (accuracy against conditioning).
//!
//! Every solve uses the method's default tolerance 1e-6 (the Fourier error measure carries
//! one power of the frequency, the finite-difference one none: see the module docs).
//! With no section named, all are run. Timings are wall-clock on a shared machine.

use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::{Cell, Problem, Property, TopEdge};
use demhom::core::method::Method;
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fft::{Discretization, FftConfig, FftMethod, PixelRule, Scheme};

fn method(n: usize, discretization: Discretization, scheme: Scheme) -> FftMethod {
    FftMethod::new(FftConfig {
        resolution: n,
        discretization,
        scheme,
        ..FftConfig::default()
    })
}

/// (value, iterations, wall seconds) of one solve.
fn run(m: &FftMethod, cell: &Cell, problem: Problem, contrast: f64) -> (f64, usize, f64) {
    let case = Config::default()
        .case_on(cell, problem, contrast)
        .expect("the case");
    let start = Instant::now();
    let eff = m
        .solve(&case)
        .unwrap_or_else(|e| panic!("c = {contrast}: {e}"));
    let seconds = start.elapsed().as_secs_f64();
    let property = match problem {
        Problem::Thermal => Property::Conductivity,
        _ => Property::Young,
    };
    (
        eff.get(property).expect("the value"),
        eff.info.iterations.unwrap_or(0),
        seconds,
    )
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let max_n = args
        .iter()
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(1024);
    let named = |s: &str| args.iter().any(|a| a == s);
    let all = !["thermal", "tension", "accuracy", "contrast"]
        .iter()
        .any(|s| named(s));
    let cell = Config::default().cell().expect("the default cell");
    let sizes: Vec<usize> = [128, 256, 512, 1024]
        .into_iter()
        .filter(|&n| n <= max_n)
        .collect();
    println!(
        "paper cell: one centred fibre, fraction {:.4}, centre pixels, tolerance 1e-6",
        cell.fraction()
    );
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    for (name, problem) in [("thermal", Problem::Thermal), ("tension", tension)] {
        if !(all || named(name)) {
            continue;
        }
        println!("\n{name}: iterations / wall s (ratio to Eyre-Milton fourier c = 100)");
        println!(
            "{:>6} {:>22} {:>28} {:>28} {:>28} {:>28}",
            "N",
            "EM fourier c=100",
            "rotated c=0",
            "rotated c=inf",
            "staggered c=0",
            "staggered c=inf"
        );
        for &n in &sizes {
            let (_, em_it, em_s) = run(
                &method(n, Discretization::Fourier, Scheme::EyreMilton),
                &cell,
                problem,
                100.0,
            );
            let mut line = format!("{n:>6} {:>12} {:>9.3}", em_it, em_s);
            for d in [Discretization::Rotated, Discretization::Staggered] {
                let m = method(n, d, Scheme::Cg);
                for c in [0.0, f64::INFINITY] {
                    let (_, it, s) = run(&m, &cell, problem, c);
                    line += &format!(" {it:>10} {s:>9.3} ({:>5.2})", s / em_s);
                }
            }
            println!("{line}");
        }
    }
    if all || named("accuracy") {
        let f = cell.fraction();
        let exact = rayleigh_conductivity(Lattice::Square, f, 10.0)
            .expect("rayleigh")
            .conductivity();
        println!("\naccuracy: conductivity at c = 10, relative error against Rayleigh {exact:.8}");
        println!(
            "{:>6} {:>14} {:>14} {:>14}",
            "N", "fourier (EM)", "rotated", "staggered"
        );
        for &n in sizes.iter().filter(|&&n| n >= 256) {
            let mut line = format!("{n:>6}");
            for (d, scheme) in [
                (Discretization::Fourier, Scheme::EyreMilton),
                (Discretization::Rotated, Scheme::Cg),
                (Discretization::Staggered, Scheme::Cg),
            ] {
                let (v, _, _) = run(&method(n, d, scheme), &cell, Problem::Thermal, 10.0);
                line += &format!(" {:>+14.3e}", (v - exact) / exact);
            }
            println!("{line}");
        }
    }
    if all || named("contrast") {
        let exact = rayleigh_conductivity(Lattice::Square, cell.fraction(), 100.0)
            .expect("rayleigh")
            .conductivity();
        println!(
            "\ncontrast: CG iterations at c = 100 / 1e4, relative error at 100 against \
             {exact:.8}, ms per iteration"
        );
        let variants = [
            (
                "fourier composite",
                Discretization::Fourier,
                PixelRule::Composite,
            ),
            (
                "rotated composite",
                Discretization::Rotated,
                PixelRule::Composite,
            ),
            (
                "staggered centre",
                Discretization::Staggered,
                PixelRule::Centre,
            ),
            ("nodal centre", Discretization::Nodal, PixelRule::Centre),
            (
                "nodal composite",
                Discretization::Nodal,
                PixelRule::Composite,
            ),
        ];
        println!(
            "{:>6} {:>20} {:>8} {:>8} {:>11} {:>9}",
            "N", "discretization", "c=100", "c=1e4", "error", "ms/it"
        );
        for &n in &sizes {
            for (name, d, pixels) in variants {
                let m = FftMethod::new(FftConfig {
                    resolution: n,
                    discretization: d,
                    scheme: Scheme::Cg,
                    pixels,
                    ..FftConfig::default()
                });
                let (v, it, s) = run(&m, &cell, Problem::Thermal, 100.0);
                let (_, it_high, _) = run(&m, &cell, Problem::Thermal, 1e4);
                println!(
                    "{n:>6} {name:>20} {it:>8} {it_high:>8} {:>+11.3e} {:>9.2}",
                    (v - exact) / exact,
                    1e3 * s / it as f64
                );
            }
        }
    }
}
