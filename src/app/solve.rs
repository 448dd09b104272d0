//! One method over a list of contrasts on one cell, and its result lines: what
//! `demhom thermal` and `demhom elastic` print with `--format json`, and what the Python
//! package returns (the same JSON objects, so both give the same bits).
//!
//! A line has the keys `method`, `row`, `problem`, `property`, `contrast` (a number, or
//! the string `"inf"`: JSON has no infinity), `value` (the normalized effective property),
//! `seconds`, the method's diagnostics and, when the method gives it, `tensor` (the
//! normalized 2x2 conductivity or 3x3 Voigt stiffness). Over packing seeds, `value` and
//! `tensor` are the means and the line adds `std`, `ci95` and `seeds`.

use std::sync::Arc;
use std::time::Instant;

use crate::app::config::Config;
use crate::core::case::{Case, Cell, Effective, Problem, Property};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::method::Method;
use crate::core::statistics::Ensemble;

/// What to solve.
pub struct Request<'a> {
    /// The configuration the method is built from (its sections and the phases).
    pub config: &'a Config,
    /// The cell (built once by the caller, from the configuration or given directly).
    pub cell: &'a Cell,
    /// Method id (`demhom methods`).
    pub method: &'a str,
    pub problem: Problem,
    /// Contrasts; empty means the configuration's sweep.
    pub contrasts: &'a [f64],
    /// Packing seeds: empty for one run with `config.packing.seed`; otherwise one run
    /// per seed and the lines over the seeds.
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

/// Validates the request, builds the method and the cases, runs them with `runner`
/// (once per seed when seeds are given) and returns the lines.
pub fn solve(request: &Request<'_>, runner: &mut Runner<'_>) -> Result<Outcome> {
    request.config.validate()?;
    if request.seeds.is_empty() {
        let (method, cases) = prepare(request, request.config)?;
        let answers = runner(&*method, &cases)?;
        return Ok(answer_lines(&*method, &cases, request.problem, answers));
    }
    let mut runs = Vec::with_capacity(request.seeds.len());
    for &seed in request.seeds {
        let mut config = request.config.clone();
        config.packing.seed = seed;
        let (method, cases) = prepare(request, &config)?;
        let answers = runner(&*method, &cases)?;
        runs.push((method, cases, answers));
    }
    Ok(seed_lines(&runs, request.seeds, request.problem))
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
    let cases = contrasts
        .iter()
        .map(|&c| config.case_on(request.cell, request.problem, c))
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
            if let Some(t) = &effective.tensor {
                line.insert(
                    "tensor".into(),
                    serde_json::json!(case.normalized_tensor(t)),
                );
            }
            outcome.lines.push(serde_json::Value::Object(line));
        }
    }
    outcome
}

/// Per case and property, the mean over the seeds' runs (`value`, and the elementwise
/// mean `tensor`), the sample standard deviation `std`, the 95 % Student t half-width
/// `ci95` (the interval is value +- ci95; both null for one seed) and the `seeds`; the
/// summed `seconds`. A case that fails for any seed is an error and has no line.
pub fn seed_lines(
    runs: &[(Box<dyn Method>, Vec<Case>, Answers)],
    seeds: &[u64],
    problem: Problem,
) -> Outcome {
    let mut outcome = Outcome::default();
    let Some((method, cases, _)) = runs.first() else {
        return outcome;
    };
    for (k, case) in cases.iter().enumerate() {
        let mut answers = Vec::with_capacity(runs.len());
        let mut seconds = 0.0;
        for ((_, _, run), &seed) in runs.iter().zip(seeds) {
            let at = format!(
                "{} at contrast {} (seed {seed})",
                method.id(),
                case.contrast
            );
            match run.iter().find(|a| a.0 == k) {
                Some((_, Ok(e), s)) => {
                    answers.push(e);
                    seconds += s;
                }
                Some((_, Err(e), _)) => outcome.errors.push((at, e.duplicate())),
                None => outcome
                    .errors
                    .push((at.clone(), Error::numerical(format!("{at}: no answer")))),
            }
        }
        if answers.len() != runs.len() {
            continue;
        }
        for (property, _) in &answers[0].values {
            let values: Vec<f64> = answers.iter().filter_map(|e| e.get(*property)).collect();
            let Some(ensemble) = Ensemble::of(&values).filter(|e| e.n == runs.len()) else {
                continue;
            };
            let mut line = base_line(
                &**method,
                problem,
                *property,
                case.contrast,
                ensemble.mean,
                seconds,
            );
            line.insert("std".into(), serde_json::json!(ensemble.sd));
            line.insert("ci95".into(), serde_json::json!(ensemble.half_width));
            line.insert("seeds".into(), serde_json::json!(seeds));
            let tensors: Vec<Vec<Vec<f64>>> = answers
                .iter()
                .filter_map(|e| e.tensor.as_ref().map(|t| case.normalized_tensor(t)))
                .collect();
            if tensors.len() == answers.len() {
                line.insert("tensor".into(), serde_json::json!(mean_tensor(&tensors)));
            }
            outcome.lines.push(serde_json::Value::Object(line));
        }
    }
    outcome
}

/// The elementwise mean of equally shaped tensors (at least one).
fn mean_tensor(tensors: &[Vec<Vec<f64>>]) -> Vec<Vec<f64>> {
    let n = tensors.len() as f64;
    (0..tensors[0].len())
        .map(|r| {
            (0..tensors[0][r].len())
                .map(|c| tensors.iter().map(|t| t[r][c]).sum::<f64>() / n)
                .collect()
        })
        .collect()
}
