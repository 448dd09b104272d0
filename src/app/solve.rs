//! One method over a list of contrasts on one cell, and its result lines: what
//! `demhom thermal` and `demhom elastic` print with `--format json`, and what the Python
//! package returns (the same JSON objects, so both give the same bits).
//!
//! A line has the keys `method`, `row`, `problem`, `property`, `contrast` (a number, or
//! the string `"inf"`: JSON has no infinity), `value` (the normalized effective property),
//! `seconds`, the method's diagnostics and, when the method gives it, `tensor` (the
//! normalized 2x2 conductivity or 3x3 Voigt stiffness). Over packing seeds, `value` and
//! `tensor` are the means and the line adds `std`, `ci95` (null for one seed) and
//! `seeds`.

use std::sync::Arc;
use std::time::Instant;

use crate::app::config::Config;
use crate::core::case::{Case, Domain, Effective, Problem, Property};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::method::Method;

/// What to solve.
pub struct Request<'a> {
    /// The configuration the method is built from (its sections and the phases).
    pub config: &'a Config,
    /// The cell or box (built once by the caller, from the configuration or given
    /// directly).
    pub domain: &'a Domain,
    /// Method id (`demhom methods`).
    pub method: &'a str,
    pub problem: Problem,
    /// Contrasts; empty means the configuration's sweep.
    pub contrasts: &'a [f64],
    /// Packing seeds (replacing `config.packing.seeds` when not empty): the DEM answers
    /// the mean over one packing per seed.
    pub seeds: &'a [u64],
    /// Where packings, calibrations and solves are shared between cases and calls.
    pub context: &'a Arc<RunContext>,
}

/// Per case index: the answer and its wall time (s).
pub type Answers = Vec<(usize, Result<Effective>, f64)>;

/// How the cases of one method are run: the command line hands the whole list to
/// [`Method::solve_sweep`] ([`sweep_runner`]); the Python package solves them one at a
/// time so that an interrupt is seen between cases. An `Err` stops the whole request.
pub type Runner<'r> = dyn FnMut(&dyn Method, &[Case]) -> Result<Answers> + 'r;

/// The result lines of a request and the cases that failed, each with where it failed
/// (`dem at contrast 0.5 (seed 2)`), in case order.
#[derive(Debug, Default)]
pub struct Outcome {
    pub lines: Vec<serde_json::Value>,
    pub errors: Vec<(String, Error)>,
}

impl Outcome {
    /// The first error, or the lines when every case succeeded.
    pub fn into_result(self) -> Result<Vec<serde_json::Value>> {
        match self.errors.into_iter().next() {
            Some((_, e)) => Err(e),
            None => Ok(self.lines),
        }
    }
}

/// Runs `cases` through [`Method::solve_sweep`], timing each answer from the previous.
pub fn sweep_runner(method: &dyn Method, cases: &[Case]) -> Result<Answers> {
    let answers = std::sync::Mutex::new(Vec::new());
    let last = std::sync::Mutex::new(Instant::now());
    method.solve_sweep(cases, &|k, answer| {
        let mut t = last.lock().unwrap_or_else(|p| p.into_inner());
        let seconds = t.elapsed().as_secs_f64();
        *t = Instant::now();
        answers
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push((k, answer, seconds));
    });
    let mut answers = answers.into_inner().unwrap_or_default();
    answers.sort_by_key(|a| a.0);
    Ok(answers)
}

/// Validates the request, builds the method and the cases, runs them with `runner` and
/// returns the lines; with seeds, the method is the mean over one packing per seed.
pub fn solve(request: &Request<'_>, runner: &mut Runner<'_>) -> Result<Outcome> {
    let mut config = request.config.clone();
    if !request.seeds.is_empty() {
        config.packing.seeds = request.seeds.to_vec();
    }
    config.validate()?;
    let (method, cases) = prepare(request, &config)?;
    let answers = runner(&*method, &cases)?;
    Ok(answer_lines(&*method, &cases, request.problem, answers))
}

/// The method of `request` built from `config` (the request's seeds aside), and its
/// validated cases.
pub fn prepare(request: &Request<'_>, config: &Config) -> Result<(Box<dyn Method>, Vec<Case>)> {
    let method =
        crate::app::registry::find_in(config, request.method, &request.problem, request.context)?;
    let contrasts = if request.contrasts.is_empty() {
        &config.sweep.contrasts[..]
    } else {
        request.contrasts
    };
    let dim = request.domain.dim();
    if !method.takes_dim(dim) {
        return Err(Error::invalid(format!(
            "method '{}' does not model {dim}D cells (the {} cell is {dim}D; methods that \
             take it: {})",
            method.id(),
            request.domain.kind_name(),
            crate::app::registry::registry(config, request.context)
                .iter()
                .filter(|m| m.takes_dim(dim) && m.supports(&request.problem))
                .map(|m| m.id())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let cases = contrasts
        .iter()
        .map(|&c| config.case_on(request.domain, request.problem, c))
        .collect::<Result<Vec<_>>>()?;
    for case in &cases {
        case.validate_general()?;
    }
    Ok((method, cases))
}

/// JSON has no inf: a perfect conductor's contrast is the string "inf".
pub fn contrast_json(contrast: f64) -> serde_json::Value {
    if contrast.is_finite() {
        serde_json::json!(contrast)
    } else {
        serde_json::json!("inf")
    }
}

/// The keys every result line starts with.
fn base_line(
    method: &dyn Method,
    problem: Problem,
    property: Property,
    contrast: f64,
    value: f64,
    seconds: f64,
) -> serde_json::Map<String, serde_json::Value> {
    let line = serde_json::json!({
        "method": method.id(),
        "row": method.row(),
        "problem": problem.name(),
        "property": property.name(),
        "contrast": contrast_json(contrast),
        "value": value,
        "seconds": seconds,
    });
    match line {
        serde_json::Value::Object(map) => map,
        _ => unreachable!("json! of an object literal is an object"),
    }
}

/// One line per property of each answer, with the method's diagnostics (the `extra`
/// map flattened) and the normalized tensor.
pub fn answer_lines(
    method: &dyn Method,
    cases: &[Case],
    problem: Problem,
    answers: Answers,
) -> Outcome {
    let mut outcome = Outcome::default();
    for (k, answer, seconds) in answers {
        let case = &cases[k];
        let effective = match answer {
            Ok(e) => e,
            Err(e) => {
                let at = format!("{} at contrast {}", method.id(), case.contrast);
                outcome.errors.push((at, e));
                continue;
            }
        };
        for (property, value) in &effective.values {
            let mut line = base_line(method, problem, *property, case.contrast, *value, seconds);
            line.insert("dim".into(), case.dim().into());
            if let Ok(serde_json::Value::Object(info)) = serde_json::to_value(&effective.info) {
                for (key, v) in info {
                    match (key.as_str(), v) {
                        ("extra", serde_json::Value::Object(extra)) => line.extend(extra),
                        (_, v) => {
                            line.insert(key, v);
                        }
                    }
                }
            }
            // A refinement check's figures of this property (the FFT's): `error_estimate`,
            // `observed_order` and `converged` (true or false).
            let name = property.name();
            for key in ["error_estimate", "observed_order"] {
                if let Some(v) = line.get(&format!("{key}_{name}")).cloned() {
                    line.insert(key.into(), v);
                }
            }
            if let Some(v) = line
                .get(&format!("converged_{name}"))
                .and_then(|v| v.as_f64())
            {
                line.insert("converged".into(), serde_json::Value::Bool(v != 0.0));
            }
            if let Some(t) = &effective.tensor {
                line.insert(
                    "tensor".into(),
                    serde_json::json!(case.normalized_tensor(t)),
                );
            }
            if effective.info.seeds.is_some() {
                // A mean over packings: this property's spread as `std` and `ci95`.
                let name = property.name();
                let std = line.remove(&format!("std_{name}"));
                let ci95 = line.remove(&format!("ci95_{name}"));
                line.retain(|k, _| !(k.starts_with("std_") || k.starts_with("ci95_")));
                line.insert("std".into(), std.unwrap_or(serde_json::Value::Null));
                line.insert("ci95".into(), ci95.unwrap_or(serde_json::Value::Null));
            }
            outcome.lines.push(serde_json::Value::Object(line));
        }
    }
    outcome
}
