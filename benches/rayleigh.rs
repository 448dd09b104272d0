//! Rayleigh multipole benchmark: time per converged value (median of repeats) and the
//! multipole order needed versus the fraction, for the square and hexagonal arrays, at
//! c = inf (the hardest contrast) and c = 100, from f = 0.1 up to 99.9 % of touching.
//!
//! `cargo bench --bench rayleigh -- [repeats]` (default 7).

use std::time::Instant;

use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};

fn main() {
    let repeats: usize = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with("--"))
        .and_then(|s| s.parse().ok())
        .unwrap_or(7)
        .max(1);
    println!(
        "{:<10} {:>10} {:>9} {:>6} {:>20} {:>6} {:>10} {:>12}",
        "lattice", "f", "f/f_c", "c", "value", "order", "change", "median ms"
    );
    for lattice in [Lattice::Square, Lattice::Hexagonal] {
        let fc = lattice.touching_fraction();
        let mut fractions: Vec<f64> = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
            .into_iter()
            .filter(|&f| f < fc)
            .collect();
        fractions.extend([0.9, 0.95, 0.99, 0.995, 0.999].map(|r| r * fc));
        for f in fractions {
            for c in [f64::INFINITY, 100.0] {
                let mut times = Vec::with_capacity(repeats);
                let mut last = None;
                for _ in 0..repeats {
                    let start = Instant::now();
                    let r = rayleigh_conductivity(lattice, f, c);
                    times.push(start.elapsed().as_secs_f64());
                    last = Some(r);
                }
                times.sort_by(f64::total_cmp);
                let median = times[times.len() / 2];
                match last {
                    Some(Ok(r)) => println!(
                        "{:<10} {:>10.6} {:>9.4} {:>6} {:>20.15} {:>6} {:>10.1e} {:>12.3}",
                        lattice.name(),
                        f,
                        f / fc,
                        c,
                        r.conductivity(),
                        r.order,
                        r.last_change,
                        1e3 * median
                    ),
                    Some(Err(e)) => println!("{:<10} {f:>10.6} c = {c}: {e}", lattice.name()),
                    None => {}
                }
            }
        }
    }
}
