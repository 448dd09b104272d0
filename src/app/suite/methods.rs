//! The methods of a suite instance: built-in methods with their merged settings, or
//! external commands, each wrapped under the suite's method id.

use std::sync::Arc;

use crate::app::config::Config;
use crate::core::case::{Case, Effective, Problem};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::method::Method;
use crate::harness::external::{ExternalMethod, ExternalSpec, DEFAULT_TIMEOUT};

use super::*;

/// A method under a suite's id and row, answering only the suite's problems.
struct SuiteMethod {
    inner: Box<dyn Method>,
    id: &'static str,
    row: &'static str,
    problems: Option<Vec<Problem>>,
}

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

impl Method for SuiteMethod {
    fn id(&self) -> &'static str {
        self.id
    }
    fn row(&self) -> &'static str {
        self.row
    }
    fn description(&self) -> &'static str {
        self.inner.description()
    }
    fn is_bound(&self) -> bool {
        self.inner.is_bound()
    }
    fn is_exact(&self) -> bool {
        self.inner.is_exact()
    }
    fn takes_dim(&self, dim: usize) -> bool {
        self.inner.takes_dim(dim)
    }
    fn supports(&self, problem: &Problem) -> bool {
        self.inner.supports(problem) && self.problems.as_ref().is_none_or(|p| p.contains(problem))
    }
    fn takes_contrast(&self, problem: &Problem, contrast: f64) -> bool {
        self.inner.takes_contrast(problem, contrast)
    }
    fn declined(&self, problem: &Problem, contrast: f64) -> String {
        self.inner.declined(problem, contrast)
    }
    fn settings(&self) -> serde_json::Value {
        self.inner.settings()
    }
    fn code(&self) -> Result<String> {
        self.inner.code()
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        self.inner.solve(case)
    }
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        self.inner.solve_sweep(cases, done)
    }
}

/// The methods of `entry` for the cell `cell_spec`, packing seed `packing_seed` and
/// ladder rung `rung` (`None`: the base settings).
pub(super) fn build_methods(
    entry: &MethodEntry,
    base: &Config,
    suite: &Suite,
    packing_seed: Option<u64>,
    rung: Option<usize>,
    context: &Arc<RunContext>,
) -> Result<Vec<Box<dyn Method>>> {
    let what = format!("suite `{}`, method `{}`", suite.file.name, entry.id);
    let empty = toml::Table::new();
    let settings = entry.settings.as_ref().unwrap_or(&empty);
    let rung_table = rung.map(|k| &entry.ladder[k]);
    if entry.is_external() {
        if entry.method.is_some() {
            return Err(Error::invalid(format!(
                "{what}: an external method (with a `command`) takes no `method`"
            )));
        }
        let mut value = toml::Value::Table(settings.clone());
        if let Some(r) = rung_table {
            merge(&mut value, r);
        }
        let json = serde_json::to_value(&value)
            .map_err(|e| Error::invalid(format!("{what}: settings: {e}")))?;
        let spec = ExternalSpec {
            id: entry.id.clone(),
            row: entry.row.clone(),
            description: entry.description.clone(),
            command: entry.command.clone(),
            problems: entry.problems.clone(),
            timeout: entry.timeout.unwrap_or(DEFAULT_TIMEOUT),
            settings: json,
            working_dir: Some(suite.dir.clone()),
        };
        return Ok(vec![Box::new(ExternalMethod::new(spec)?)]);
    }
    let builtin = entry.method.as_deref().unwrap_or(&entry.id);
    let mut layers = vec![settings];
    if let Some(r) = rung_table {
        layers.push(r);
    }
    let mut config = merged_config(base, &layers, &what)?;
    if let Some(seed) = packing_seed {
        config.packing.seed = seed;
    }
    let problems = if entry.problems.is_empty() {
        None
    } else {
        Some(problems_of(&what, &entry.problems)?)
    };
    let all = crate::app::registry::registry(&config, context);
    let known: Vec<&str> = all.iter().map(|m| m.id()).collect();
    let known = known.join(", ");
    let found: Vec<Box<dyn Method>> = all.into_iter().filter(|m| m.id() == builtin).collect();
    if found.is_empty() {
        return Err(Error::invalid(format!(
            "{what}: unknown method id `{builtin}` (built-in: {known}; an external method needs a `command`)"
        )));
    }
    let id = leak(entry.id.clone());
    Ok(found
        .into_iter()
        .map(|inner| {
            let row = match (&entry.row, builtin == entry.id) {
                (Some(r), _) => leak(r.clone()),
                (None, true) => inner.row(),
                (None, false) => id,
            };
            Box::new(SuiteMethod {
                inner,
                id,
                row,
                problems: problems.clone(),
            }) as Box<dyn Method>
        })
        .collect())
}

/// The methods of one instance and, for a ladder instance, (method entry, rung).
pub(super) type Variant = (Option<(usize, usize)>, Vec<Box<dyn Method>>);
