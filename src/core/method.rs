//! The one interface through which every method answers a case, and the registry.
//!
//! The harness loops over the application's registry of methods and never special-cases
//! a method: a new method implements [`Method`] and is added to that registry.

use crate::core::case::{Case, Effective, Problem};
use crate::core::error::{Error, Result};
use crate::core::fields::Fields;

/// A homogenization method: a case in, effective properties out.
pub trait Method: Send + Sync {
    /// Command-line name, e.g. `hashin`, `fft`, `dem`.
    fn id(&self) -> &'static str;
    /// Row label in the comparison tables, e.g. `HM`, `FFT`, `DEM`.
    fn row(&self) -> &'static str;
    /// One line for `--help` and the report.
    fn description(&self) -> &'static str;
    /// True for a bound (e.g. Hashin-Shtrikman) rather than an estimate: listed in the
    /// tables, left out of the figures, whose scale it would dwarf.
    fn is_bound(&self) -> bool {
        false
    }
    /// True when the answers are the exact effective properties of the case's cell to
    /// round-off (e.g. the converged multipole solution of an array), so that a report
    /// says "exact" where other methods state an estimated error or none. False by
    /// default; a model (Hashin, Mori-Tanaka) is not exact for a cell.
    fn is_exact(&self) -> bool {
        false
    }
    /// Whether the method answers this problem.
    fn supports(&self, problem: &Problem) -> bool;
    /// Whether the method takes this contrast for `problem` with its settings: every
    /// finite positive contrast by default; a method that models pores (c = 0) or rigid
    /// and perfectly conducting fibres (c = inf) says so. Plans (suites) leave out the
    /// cases a method does not take; asked anyway, the method refuses them with a message.
    fn takes_contrast(&self, problem: &Problem, contrast: f64) -> bool {
        let _ = problem;
        contrast.is_finite() && contrast > 0.0
    }
    /// Why the method does not take `contrast` for `problem` ([`Method::takes_contrast`]
    /// false), in a few words for a table cell: `not taken` by default; a bound that is
    /// trivial there says `trivial (0)` or `trivial (inf)`.
    fn declined(&self, problem: &Problem, contrast: f64) -> String {
        let _ = (problem, contrast);
        "not taken".to_string()
    }
    /// The settings that determine the answer (hashed for resume, printed in the report).
    fn settings(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    /// Solves one case.
    fn solve(&self, case: &Case) -> Result<Effective>;
    /// Solves several cases that differ only by contrast and reports each answer to
    /// `done(index, answer)` as soon as it is known (the harness writes it to disk then).
    /// A method may share work between the cases (one packing, one symbolic
    /// factorization) and may call `done` from several threads. The default loops.
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        for (k, case) in cases.iter().enumerate() {
            done(k, self.solve(case));
        }
    }
    /// The solution fields of one solve of `case` (e.g. the FFT's pixel gradient and flux,
    /// the DEM's particle temperatures or displacements), computed by the same code path
    /// as [`Method::solve`], so that the values the fields belong to are the ones `solve`
    /// returns. A method without fields (the default) returns a clear error.
    fn fields(&self, case: &Case) -> Result<Vec<Fields>> {
        let _ = case;
        Err(Error::invalid(format!(
            "method `{}` gives no fields (only its effective properties); fields come from \
             `fft` and `dem`",
            self.id()
        )))
    }
}
