//! Benchmark suites: a TOML file that lists microstructures, methods (built-in, with
//! settings overrides and resolution ladders, or external commands), contrasts,
//! references and bands; `demhom reproduce --suite` runs every instance (microstructure
//! x geometry seed x packing seed x ladder rung) into its own run folder and writes the
//! suite's tables, figures, report and check. The format is documented in README.md.

use std::path::{Path, PathBuf};

use crate::app::config::Config;
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::harness::store::CaseSpec;
use crate::harness::suite::SuiteCheck;
use crate::harness::{run_cases, write_run_info, Shard};

mod config;
mod expand;
mod file;
mod methods;
mod output;

pub use expand::Instance;
pub use file::{parse, MethodEntry, MicrostructureEntry, QuickOverrides, ReferenceSpec, SuiteFile};

use config::{merge, merged_config};
use expand::instances;
use file::{effective, problems_of};
use methods::{build_methods, Variant};
use output::write_suite_outputs;

/// The suites shipped with demhom: (name, TOML text).
pub const BUNDLED: [(&str, &str); 5] = [
    ("paper", include_str!("../../../suites/paper.toml")),
    ("arrays", include_str!("../../../suites/arrays.toml")),
    ("random", include_str!("../../../suites/random.toml")),
    ("arrays3d", include_str!("../../../suites/arrays3d.toml")),
    ("spheres", include_str!("../../../suites/spheres.toml")),
];

/// A suite and the folder its external commands run in.
#[derive(Debug, Clone)]
pub struct Suite {
    pub file: SuiteFile,
    /// The suite file's folder (the current folder for a bundled suite).
    pub dir: PathBuf,
}

impl Suite {
    /// The bundled suite `name`, or the suite file at path `arg`.
    pub fn load(arg: &str) -> Result<Suite> {
        if let Some((_, text)) = BUNDLED.iter().find(|(n, _)| *n == arg) {
            return Ok(Suite {
                file: parse(text, &format!("bundled suite `{arg}`"))?,
                dir: PathBuf::from("."),
            });
        }
        let path = Path::new(arg);
        if !path.is_file() {
            let names: Vec<&str> = BUNDLED.iter().map(|b| b.0).collect();
            return Err(Error::invalid(format!(
                "suite `{arg}`: neither a bundled suite ({}) nor a file",
                names.join(", ")
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Suite {
            file: parse(&text, &path.display().to_string())?,
            dir,
        })
    }

    /// True for the paper's reproduction (`reproduce` without a suite).
    pub fn is_paper(&self) -> bool {
        self.file.reproduction.as_deref() == Some("paper")
    }
}

/// Options of `demhom reproduce --suite`.
#[derive(Debug, Clone)]
pub struct SuiteOptions {
    pub out: PathBuf,
    pub quick: bool,
    pub force: bool,
    pub shard: Option<Shard>,
    /// Set by another thread to stop the run before its next instance (the finished
    /// cases stay stored): the run then returns an `interrupted` error.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// What a suite run did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SuiteLog {
    pub instances: usize,
    pub computed: usize,
    pub reused: usize,
    /// `instance/case file` and the error.
    pub failed: Vec<(String, String)>,
    pub seconds: f64,
    /// The band check (`None` for a shard).
    #[serde(skip)]
    pub check: Option<SuiteCheck>,
}

/// Runs the suite (this shard's part of its whole case list), each instance in
/// `out/<instance>/` as a normal run folder; then, when not sharded, writes the suite's
/// tables, figures and `REPORT.md` and checks its bands.
pub fn run_suite(base: &Config, suite: &Suite, options: &SuiteOptions) -> Result<SuiteLog> {
    let started = std::time::Instant::now();
    let file = effective(&suite.file, options.quick);
    let context = RunContext::shared();
    let mut all = instances(base, suite, &file, &context)?;
    let profile = if options.quick { "quick" } else { "full" };
    std::fs::create_dir_all(&options.out).map_err(|e| Error::io(&options.out, e))?;
    // The shard's part of the whole case list: (instance, case) in plan order.
    let mut flat: Vec<(usize, CaseSpec)> = Vec::new();
    for (k, inst) in all.iter().enumerate() {
        for spec in &inst.specs {
            flat.push((k, spec.clone()));
        }
    }
    if let Some(shard) = options.shard {
        flat = flat
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % shard.count == shard.index - 1)
            .map(|(_, s)| s)
            .collect();
    }
    let mut log = SuiteLog {
        instances: all.len(),
        ..SuiteLog::default()
    };
    for (k, inst) in all.iter_mut().enumerate() {
        let folder = options.out.join(&inst.id);
        std::fs::create_dir_all(&folder).map_err(|e| Error::io(&folder, e))?;
        let info = crate::harness::check::RunInfo {
            profile: profile.to_string(),
            fraction: inst.domain.fraction(),
            contrasts: file.contrasts.clone(),
            poisson: Some((base.matrix.poisson, base.inclusion.poisson)),
            plan: Some(crate::harness::planned_cases(&inst.specs)),
            partial: false,
        };
        write_run_info(&info, &folder)?;
        let stopped = options
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst));
        if stopped {
            return Err(Error::invalid(format!(
                "suite {}: interrupted before instance {} (the finished cases are stored)",
                file.name, inst.id
            )));
        }
        let specs: Vec<CaseSpec> = flat
            .iter()
            .filter(|(i, _)| *i == k)
            .map(|(_, s)| s.clone())
            .collect();
        if specs.is_empty() {
            continue;
        }
        let run = run_cases(&inst.methods, specs, &folder, options.force)?;
        log.computed += run.computed.len();
        log.reused += run.reused.len();
        log.failed.extend(
            run.failed
                .into_iter()
                .map(|(f, e)| (format!("{}/{f}", inst.id), e)),
        );
    }
    log.seconds = started.elapsed().as_secs_f64();
    if options.shard.is_some() {
        return Ok(log);
    }
    write_suite_outputs(&file, &all, profile, options, &mut log)?;
    log.seconds = started.elapsed().as_secs_f64();
    Ok(log)
}
