//! The one interface through which every method answers a case, and the registry.
//!
//! The harness loops over [`registry`] and never special-cases a method: a new method
//! implements [`Method`] and adds one line to [`registry`].

use std::path::{Path, PathBuf};

use crate::app::config::Config;
use crate::core::case::{Case, Effective, Problem};
use crate::core::error::Result;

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
    /// Whether the method answers this problem.
    fn supports(&self, problem: &Problem) -> bool;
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
}

/// Every method, in table row order (the paper's: DEM, FEM, 2SFEM, FFT, then the
/// analytical rows), built from `config`.
pub fn registry(config: &Config) -> Vec<Box<dyn Method>> {
    let mut methods: Vec<Box<dyn Method>> = Vec::new();
    methods.extend(crate::stages::dem::thermal::methods(config));
    methods.extend(crate::stages::dem::elastic::methods(config));
    methods.extend(crate::stages::fem::methods(config));
    methods.extend(crate::stages::fft::methods(config));
    methods.extend(crate::stages::analytic::methods(config));
    methods
}

/// Finds the method with command-line name `id` that answers `problem` (two methods may
/// share an id when they answer different problems, e.g. the thermal and elastic DEM).
pub fn find(config: &Config, id: &str, problem: &Problem) -> Result<Box<dyn Method>> {
    let all = registry(config);
    let mut ids: Vec<&str> = all
        .iter()
        .filter(|m| m.supports(problem))
        .map(|m| m.id())
        .collect();
    ids.dedup();
    let joined = ids.join(", ");
    let known_elsewhere = all.iter().any(|m| m.id() == id);
    all.into_iter()
        .find(|m| m.id() == id && m.supports(problem))
        .ok_or_else(|| {
            if known_elsewhere {
                crate::core::error::Error::invalid(format!(
                    "method '{id}' does not solve the {} problem (methods that do: {joined})",
                    problem.name()
                ))
            } else {
                crate::core::error::Error::invalid(format!(
                    "unknown method '{id}' for the {} problem (known: {joined})",
                    problem.name()
                ))
            }
        })
}

/// What a stage writes beside the contrast tables: figures, CSV and VTK files, and a
/// section of REPORT.md (Markdown, figures linked by file name relative to the folder).
#[derive(Debug, Clone, Default)]
pub struct Artifacts {
    pub files: Vec<PathBuf>,
    pub report: String,
}

/// A stage's writer of [`Artifacts`] into the output folder (`quick` is the CI profile).
pub type ArtifactWriter = fn(config: &Config, out: &Path, quick: bool) -> Result<Artifacts>;

/// Every stage's artifact writer, in report order: (name, writer).
pub fn artifact_writers() -> Vec<(&'static str, ArtifactWriter)> {
    let mut writers: Vec<(&'static str, ArtifactWriter)> =
        vec![("packing", crate::stages::packing::artifacts)];
    writers.push(("tessellation", crate::stages::tessellation::artifacts));
    writers.push(("fem", crate::stages::fem::artifacts));
    writers.push(("dem_thermal", crate::stages::dem::thermal::artifacts));
    writers.push(("dem_elastic", crate::stages::dem::elastic::artifacts));
    writers
}
