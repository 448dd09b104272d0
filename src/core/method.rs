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
    /// Whether the method answers cells of space dimension `dim` (2: a plane cell, 3: a
    /// box). The plane only by default; plans leave out the cases of the other
    /// dimension, and asked anyway the method refuses them with a message.
    fn takes_dim(&self, dim: usize) -> bool {
        dim == 2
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
    /// The fingerprint of the code that computes the answers, stored in every record so
    /// that a record is reused only by the same code: `crate::core::code::of(file!())` in
    /// the file that implements the method (the fingerprint of everything that file
    /// reaches); a method wrapping another gives the inner method's.
    fn code(&self) -> Result<String>;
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

/// A method whose answer depends on a packing seed, answered over several seeds: one
/// member per seed (built by the caller with that seed), and per case the mean of the
/// members' values and tensors, with, in `info.extra`, `std_<property>` (the sample
/// standard deviation) and `ci95_<property>` (the 95 % Student t half-width, the interval
/// being mean +- ci95; neither for one seed), and the seeds in `info.seeds`. The other
/// diagnostics are the first member's. A case that fails for any seed fails.
pub struct OverSeeds {
    seeds: Vec<u64>,
    members: Vec<Box<dyn Method>>,
}

impl OverSeeds {
    /// The ensemble of `members[k]`, each built with packing seed `seeds[k]`; they must
    /// be the same method (id, row, settings but for the seed).
    pub fn new(seeds: Vec<u64>, members: Vec<Box<dyn Method>>) -> OverSeeds {
        assert!(
            !members.is_empty() && members.len() == seeds.len(),
            "one member per seed, at least one"
        );
        OverSeeds { seeds, members }
    }

    fn first(&self) -> &dyn Method {
        &*self.members[0]
    }

    /// The mean answer of the members' `answers` to one case.
    fn combine(&self, answers: Vec<Result<Effective>>) -> Result<Effective> {
        let mut answers = answers
            .into_iter()
            .zip(&self.seeds)
            .map(|(a, seed)| {
                a.map_err(|e| match e {
                    crate::core::error::Error::InvalidInput(m) => {
                        crate::core::error::Error::InvalidInput(format!(
                            "{m} (packing seed {seed})"
                        ))
                    }
                    crate::core::error::Error::Numerical(m) => {
                        crate::core::error::Error::Numerical(format!("{m} (packing seed {seed})"))
                    }
                    other => other,
                })
            })
            .collect::<Result<Vec<Effective>>>()?;
        let mut mean = answers.swap_remove(0);
        answers.insert(0, mean.clone());
        let n = answers.len() as f64;
        for (property, value) in mean.values.iter_mut() {
            let values: Vec<f64> = answers.iter().filter_map(|a| a.get(*property)).collect();
            let ensemble = crate::core::statistics::Ensemble::of(&values)
                .filter(|e| e.n == answers.len())
                .ok_or_else(|| {
                    crate::core::error::Error::numerical(format!(
                        "{}: not every packing seed gave the {}",
                        self.id(),
                        property.name()
                    ))
                })?;
            *value = ensemble.mean;
            let name = property.name();
            let extra = &mut mean.info.extra;
            if let (Some(sd), Some(half_width)) = (ensemble.sd, ensemble.half_width) {
                extra.insert(format!("std_{name}"), sd);
                extra.insert(format!("ci95_{name}"), half_width);
            }
        }
        if let Some(tensor) = mean.tensor.as_mut() {
            for (r, row) in tensor.iter_mut().enumerate() {
                for (c, entry) in row.iter_mut().enumerate() {
                    let sum: Option<f64> = answers
                        .iter()
                        .map(|a| a.tensor.as_ref().map(|t| t[r][c]))
                        .sum();
                    *entry = sum.ok_or_else(|| {
                        crate::core::error::Error::numerical("a packing seed gave no tensor")
                    })? / n;
                }
            }
        }
        mean.info.seeds = Some(self.seeds.clone());
        Ok(mean)
    }
}

impl Method for OverSeeds {
    fn id(&self) -> &'static str {
        self.first().id()
    }
    fn row(&self) -> &'static str {
        self.first().row()
    }
    fn description(&self) -> &'static str {
        self.first().description()
    }
    fn is_bound(&self) -> bool {
        self.first().is_bound()
    }
    fn is_exact(&self) -> bool {
        self.first().is_exact()
    }
    fn takes_dim(&self, dim: usize) -> bool {
        self.first().takes_dim(dim)
    }
    fn supports(&self, problem: &Problem) -> bool {
        self.first().supports(problem)
    }
    fn takes_contrast(&self, problem: &Problem, contrast: f64) -> bool {
        self.first().takes_contrast(problem, contrast)
    }
    fn declined(&self, problem: &Problem, contrast: f64) -> String {
        self.first().declined(problem, contrast)
    }
    fn code(&self) -> Result<String> {
        self.first().code()
    }
    /// The members' settings (each with its own seed) and the seeds.
    fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "over_packing_seeds": self.seeds,
            "members": self.members.iter().map(|m| m.settings()).collect::<Vec<_>>(),
        })
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        self.combine(self.members.iter().map(|m| m.solve(case)).collect())
    }
    /// Each member's own sweep in turn (sharing its packing across the contrasts), then
    /// the combined answers, in case order.
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        let mut per_case: Vec<Vec<Option<Result<Effective>>>> =
            (0..cases.len()).map(|_| Vec::new()).collect();
        for member in &self.members {
            let answers: std::sync::Mutex<Vec<Option<Result<Effective>>>> =
                std::sync::Mutex::new((0..cases.len()).map(|_| None).collect());
            member.solve_sweep(cases, &|k, a| {
                answers.lock().unwrap_or_else(|p| p.into_inner())[k] = Some(a);
            });
            let answers = answers.into_inner().unwrap_or_else(|p| p.into_inner());
            for (k, a) in answers.into_iter().enumerate() {
                per_case[k].push(a);
            }
        }
        for (k, answers) in per_case.into_iter().enumerate() {
            let answers = answers
                .into_iter()
                .map(|a| {
                    a.unwrap_or_else(|| {
                        Err(crate::core::error::Error::numerical(
                            "a packing seed gave no answer",
                        ))
                    })
                })
                .collect();
            done(k, self.combine(answers));
        }
    }
    fn fields(&self, case: &Case) -> Result<Vec<crate::core::fields::Fields>> {
        let _ = case;
        Err(crate::core::error::Error::invalid(format!(
            "{}: fields belong to one packing: give one packing seed, not several",
            self.id()
        )))
    }
}
