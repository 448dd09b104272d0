//! Progress of long solves on stderr: the iteration, the residual and an estimate of the
//! time left, printed every [`PERIOD`] once a solve of one load has run that long. Off
//! unless the process asks for it ([`report_progress`]; the command line's
//! `--progress`), so that a library call or a test prints nothing.
//!
//! The time left assumes the residual keeps falling at the geometric rate it has kept
//! since the first iteration: iterations left = ln(residual / tolerance) / rate, rate =
//! ln(first / current) / iterations, each costing the mean time of one so far. It is a
//! guide, not a bound (CG's rate often improves late; a rule on the energy may stop
//! before the residual reaches the tolerance).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Time between two reports, and before the first.
pub const PERIOD: Duration = Duration::from_secs(5);

static ENABLED: AtomicBool = AtomicBool::new(false);

/// Turns the reports of long solves on or off for the whole process.
pub fn report_progress(on: bool) {
    ENABLED.store(on, Ordering::Relaxed);
}

/// The progress of one solve of one load.
pub struct Progress<L: Fn() -> String> {
    label: L,
    tolerance: f64,
    started: Instant,
    last: Instant,
    first: Option<f64>,
    enabled: bool,
}

impl<L: Fn() -> String> Progress<L> {
    /// A solve that stops below `tolerance`, named by `label` when it reports.
    pub fn new(label: L, tolerance: f64) -> Self {
        let now = Instant::now();
        Progress {
            label,
            tolerance,
            started: now,
            last: now,
            first: None,
            enabled: ENABLED.load(Ordering::Relaxed),
        }
    }

    /// Records the residual of `iteration` (1-based) and reports when it is time.
    pub fn step(&mut self, iteration: usize, residual: f64) {
        if !self.enabled {
            return;
        }
        let first = *self.first.get_or_insert(residual);
        let now = Instant::now();
        if now.duration_since(self.last) < PERIOD {
            return;
        }
        self.last = now;
        let elapsed = now.duration_since(self.started).as_secs_f64();
        let left = seconds_left(first, residual, self.tolerance, iteration, elapsed)
            .map(|s| format!(", about {s:.0} s left"))
            .unwrap_or_default();
        eprintln!(
            "{}: iteration {iteration}, residual {residual:.2e} (tolerance {:.0e}), {elapsed:.0} s{left}",
            (self.label)(),
            self.tolerance
        );
    }
}

/// The time left (s) of a solve whose residual fell from `first` to `residual` in
/// `iteration` iterations and `elapsed` seconds, at that geometric rate, down to
/// `tolerance` (module documentation); `None` when the residual has not fallen.
pub fn seconds_left(
    first: f64,
    residual: f64,
    tolerance: f64,
    iteration: usize,
    elapsed: f64,
) -> Option<f64> {
    let done = iteration.max(1) as f64;
    let rate = (first / residual).ln() / done;
    (rate.is_finite() && rate > 0.0 && residual > tolerance)
        .then(|| (residual / tolerance).ln() / rate * elapsed / done)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A residual that falls tenfold per iteration, 1 s per iteration: from 1e-3 after 3
    /// iterations to 1e-8 takes 5 more, 5 s; a residual that has not fallen gives none.
    #[test]
    fn time_left_at_a_geometric_rate() {
        let left = seconds_left(1.0, 1e-3, 1e-8, 3, 3.0).unwrap();
        assert!((left - 5.0).abs() < 1e-12, "{left}");
        assert_eq!(seconds_left(1.0, 2.0, 1e-8, 3, 3.0), None);
        assert_eq!(seconds_left(1.0, 1e-9, 1e-8, 3, 3.0), None);
    }
}
