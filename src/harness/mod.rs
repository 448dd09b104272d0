//! The reproduction harness: plans every case of the spec for every registered method,
//! runs them in parallel with one answer file per case (atomic, resumable, shardable),
//! then writes the tables, figures, `results.csv`, `timings.csv` and `REPORT.md`.

pub mod check;
pub mod store;

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::app::config::Config;
use crate::core::case::{Problem, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::method::{registry, Method};
use store::{CaseRecord, CaseSpec};

/// The problems of the sweep, in order.
pub const PROBLEMS: [Problem; 4] = [
    Problem::Thermal,
    Problem::Tension {
        top: TopEdge::Plane,
    },
    Problem::Shear,
    Problem::Tension { top: TopEdge::Free },
];

/// Part K of N of the case list (1-based), for cluster job arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard must be K/N, got '{s}'"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("bad shard index '{k}'"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("bad shard count '{n}'"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("shard K/N needs 1 <= K <= N, got {k}/{n}"));
        }
        Ok(Shard { index: k, count: n })
    }
}

/// Options of `demhom reproduce`.
#[derive(Debug, Clone)]
pub struct Options {
    pub out: PathBuf,
    /// The CI profile: the config's quick overrides and the quick bands.
    pub quick: bool,
    /// Recompute every case even when its record exists.
    pub force: bool,
    pub shard: Option<Shard>,
    /// Only these method ids (all when empty).
    pub methods: Vec<String>,
    /// The references folder (bands, paper values), checked after the run if present.
    pub references: PathBuf,
}

/// What a run did.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunLog {
    /// Case files computed by this run.
    pub computed: Vec<String>,
    /// Case files reused from an earlier run.
    pub reused: Vec<String>,
    /// Cases that failed, with the error.
    pub failed: Vec<(String, String)>,
}

/// Every case of the sweep for the registered methods (filtered by id when given).
pub fn plan(
    config: &Config,
    methods: &[Box<dyn Method>],
    only: &[String],
) -> Result<Vec<CaseSpec>> {
    for id in only {
        if !methods.iter().any(|m| m.id() == id) {
            let known: Vec<&str> = methods.iter().map(|m| m.id()).collect();
            return Err(Error::invalid(format!(
                "unknown method '{id}' (known: {})",
                known.join(", ")
            )));
        }
    }
    let mut specs = Vec::new();
    for (index, method) in methods.iter().enumerate() {
        if !only.is_empty() && !only.iter().any(|id| id == method.id()) {
            continue;
        }
        for problem in PROBLEMS {
            if !method.supports(&problem) {
                continue;
            }
            for &contrast in &config.sweep.contrasts {
                specs.push(CaseSpec::new(
                    index,
                    method.as_ref(),
                    config.case(problem, contrast)?,
                )?);
            }
        }
    }
    Ok(specs)
}

/// The effective configuration of a run (quick overrides applied for the CI profile).
pub fn effective_config(config: &Config, quick: bool) -> Config {
    if quick {
        config.clone().quick()
    } else {
        config.clone()
    }
}

fn progress_bars(groups: &[(String, usize)]) -> (MultiProgress, Vec<ProgressBar>, bool) {
    let terminal = std::io::stderr().is_terminal();
    let multi = MultiProgress::with_draw_target(if terminal {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    });
    let style =
        ProgressStyle::with_template("{prefix:>24} [{bar:30}] {pos}/{len} {elapsed} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    let bars = groups
        .iter()
        .map(|(name, len)| {
            let bar = multi.add(ProgressBar::new(*len as u64));
            bar.set_style(style.clone());
            bar.set_prefix(name.clone());
            bar
        })
        .collect();
    (multi, bars, terminal)
}

/// Runs the cases of the sweep (this shard's part), writing each record as it finishes;
/// then, when not sharded, writes every output. Returns what was computed and reused.
pub fn reproduce(config: &Config, options: &Options) -> Result<RunLog> {
    let config = effective_config(config, options.quick);
    config.validate()?;
    let methods = registry(&config);
    let mut specs = plan(&config, &methods, &options.methods)?;
    if let Some(shard) = options.shard {
        specs = specs
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % shard.count == shard.index - 1)
            .map(|(_, s)| s)
            .collect();
    }
    std::fs::create_dir_all(store::cases_dir(&options.out))
        .map_err(|e| Error::io(&options.out, e))?;
    store::remove_stale_temporaries(&options.out);
    write_run_info(&config, options.quick, &options.out)?;

    let mut log = RunLog::default();
    let mut groups: BTreeMap<(usize, &'static str), Vec<CaseSpec>> = BTreeMap::new();
    for spec in specs {
        if !options.force && store::load_matching(&options.out, &spec).is_some() {
            log.reused.push(spec.file_name());
        } else {
            groups
                .entry((spec.method_index, spec.case.problem.name()))
                .or_default()
                .push(spec);
        }
    }
    let names: Vec<(String, usize)> = groups
        .iter()
        .map(|((m, p), v)| (format!("{} {p}", methods[*m].id()), v.len()))
        .collect();
    let (_multi, bars, terminal) = progress_bars(&names);
    let computed = Mutex::new(Vec::new());
    let failed = Mutex::new(Vec::new());
    let io_errors = Mutex::new(Vec::new());
    let groups: Vec<_> = groups.into_iter().collect();
    groups
        .par_iter()
        .zip(bars.par_iter())
        .for_each(|(((m, _), specs), bar)| {
            let method = &methods[*m];
            let cases: Vec<_> = specs.iter().map(|s| s.case).collect();
            let started = Instant::now();
            let last = Mutex::new(started);
            method.solve_sweep(&cases, &|k, answer| {
                let seconds = {
                    let mut t = last.lock().unwrap_or_else(|p| p.into_inner());
                    let s = t.elapsed().as_secs_f64();
                    *t = Instant::now();
                    s
                };
                let spec = &specs[k];
                match answer {
                    Ok(effective) => {
                        let record = CaseRecord::new(spec, effective, seconds);
                        match store::save(&options.out, spec, &record) {
                            Ok(()) => computed
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .push(spec.file_name()),
                            Err(e) => io_errors
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .push(e.to_string()),
                        }
                    }
                    Err(e) => {
                        eprintln!(
                            "FAILED {} {} c={}: {e}",
                            spec.method,
                            spec.case.problem.name(),
                            spec.case.contrast
                        );
                        failed
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .push((spec.file_name(), e.to_string()));
                    }
                }
                bar.inc(1);
                if !terminal && seconds >= 1.0 {
                    // Plain progress lines with the sweep's position and ETA.
                    let finished = bar.position() as usize;
                    let eta =
                        match eta_seconds(started.elapsed().as_secs_f64(), finished, specs.len()) {
                            Some(s) => format!("{s:.0} s"),
                            None => "unknown".to_string(),
                        };
                    eprintln!(
                        "done {} {} c={} in {seconds:.2} s ({finished}/{}, eta {eta})",
                        spec.method,
                        spec.case.problem.name(),
                        spec.case.contrast,
                        specs.len(),
                    );
                }
            });
            bar.finish();
            if !terminal {
                eprintln!(
                    "finished {} {}: {} cases",
                    method.id(),
                    specs[0].case.problem.name(),
                    specs.len()
                );
            }
        });
    if let Some(e) = io_errors
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .next()
    {
        return Err(Error::numerical(format!("writing a case record: {e}")));
    }
    log.computed = computed.into_inner().unwrap_or_default();
    log.failed = failed.into_inner().unwrap_or_default();
    log.computed.sort();
    log.failed.sort();
    let text = serde_json::to_string_pretty(&log).map_err(|e| Error::numerical(e.to_string()))?;
    crate::core::io::write_atomic(&options.out.join("run_log.json"), text.as_bytes())?;
    if options.shard.is_none() {
        let records = store::load_all(&options.out)?;
        write_outputs(
            &config,
            options.quick,
            &options.out,
            &options.references,
            &records,
            &log,
        )?;
    }
    Ok(log)
}

/// Remaining time of a group of `total` cases of which `finished` are done after
/// `elapsed` seconds: the remaining cases times the mean time per finished case. `None`
/// (unknown) before the first case has finished.
fn eta_seconds(elapsed: f64, finished: usize, total: usize) -> Option<f64> {
    if finished == 0 || !elapsed.is_finite() {
        return None;
    }
    let remaining = total.saturating_sub(finished);
    Some(remaining as f64 * elapsed / finished as f64)
}

fn write_run_info(config: &Config, quick: bool, out: &Path) -> Result<()> {
    let info = check::RunInfo {
        profile: if quick { "quick" } else { "full" }.to_string(),
        fraction: config.cell().fraction(),
        contrasts: config.sweep.contrasts.clone(),
    };
    let text = serde_json::to_string_pretty(&info).map_err(|e| Error::numerical(e.to_string()))?;
    crate::core::io::write_atomic(&out.join("run.json"), text.as_bytes())
}

/// Builds the outputs of `out` from the case records of the shard folders `dirs`.
pub fn merge(config: &Config, out: &Path, dirs: &[PathBuf], references: &Path) -> Result<()> {
    if dirs.is_empty() {
        return Err(Error::invalid("merge needs at least one shard folder"));
    }
    let mut profile = None;
    let mut records = Vec::new();
    for dir in dirs {
        let path = dir.join("run.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let info: check::RunInfo = serde_json::from_str(&text)
            .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
        if profile.as_ref().is_some_and(|p| p != &info.profile) {
            return Err(Error::invalid("merge: the shards ran different profiles"));
        }
        profile = Some(info.profile);
        records.extend(store::load_all(dir)?);
    }
    let quick = profile.as_deref() == Some("quick");
    let config = effective_config(config, quick);
    std::fs::create_dir_all(store::cases_dir(out)).map_err(|e| Error::io(out, e))?;
    write_run_info(&config, quick, out)?;
    let methods = registry(&config);
    let specs = plan(&config, &methods, &[])?;
    let mut kept = Vec::new();
    for record in records {
        if kept.iter().any(|r: &CaseRecord| r.key == record.key) {
            continue;
        }
        if let Some(spec) = specs.iter().find(|s| s.key == record.key) {
            store::save(out, spec, &record)?;
        }
        kept.push(record);
    }
    write_outputs(&config, quick, out, references, &kept, &RunLog::default())
}

/// Writes `results.csv`, `timings.csv`, the tables (+ relative differences), their
/// figures, the stages' artifacts and `REPORT.md`.
pub fn write_outputs(
    config: &Config,
    quick: bool,
    out: &Path,
    references: &Path,
    records: &[CaseRecord],
    log: &RunLog,
) -> Result<()> {
    let methods = registry(config);
    let order: Vec<&str> = methods.iter().map(|m| m.id()).collect();
    crate::core::io::write_atomic(
        &out.join("results.csv"),
        crate::report::tables::results_csv(records).as_bytes(),
    )?;
    let mut timings: Vec<String> = records
        .iter()
        .map(|r| {
            format!(
                "{},{},{},{:.4}",
                r.method,
                r.problem.name(),
                r.contrast,
                r.seconds
            )
        })
        .collect();
    timings.sort();
    let timings = format!("method,problem,contrast,seconds\n{}\n", timings.join("\n"));
    crate::core::io::write_atomic(&out.join("timings.csv"), timings.as_bytes())?;

    let bounds: Vec<&str> = methods
        .iter()
        .filter(|m| m.is_bound())
        .map(|m| m.row())
        .collect();
    let mut built = Vec::new();
    for spec in crate::report::tables::TABLES {
        let table =
            crate::report::tables::Table::build(spec, &config.sweep.contrasts, &order, records);
        if table.rows.is_empty() {
            continue;
        }
        crate::core::io::write_atomic(
            &out.join(format!("{}.csv", spec.stem)),
            table.to_csv().as_bytes(),
        )?;
        if let Some(rel) = table.reldiff_csv() {
            crate::core::io::write_atomic(
                &out.join(format!("{}_reldiff.csv", spec.stem)),
                rel.as_bytes(),
            )?;
        }
        let reference = [crate::report::tables::REFERENCE_ROW, "PMM", "MT"]
            .into_iter()
            .find(|r| table.row(r).is_some());
        crate::report::figures::plot_table(
            &table,
            reference,
            &bounds,
            &out.join(format!("{}.png", spec.stem)),
        )?;
        if spec.stem == "table_young" {
            crate::report::figures::plot_two_panels(&table, &bounds, &out.join("fig8_young.png"))?;
        }
        built.push(table);
    }

    let mut sections = Vec::new();
    for (name, writer) in crate::core::method::artifact_writers() {
        match writer(config, out, quick) {
            Ok(a) => sections.push((name.to_string(), Ok(a))),
            Err(e) => sections.push((name.to_string(), Err(e.to_string()))),
        }
    }
    let paper = check::PaperTable::load(references).ok();
    let checked = if references.join("bands").is_dir() {
        // results.csv and run.json were written above.
        Some(check::check(references, out))
    } else {
        None
    };
    let text = crate::report::render(&crate::report::ReportInput {
        config,
        quick,
        methods: &methods,
        tables: &built,
        paper: paper.as_ref(),
        records,
        sections: &sections,
        check: checked.as_ref(),
        log,
    });
    crate::core::io::write_atomic(&out.join("REPORT.md"), text.as_bytes())?;
    if let Some((name, Err(e))) = sections.iter().find(|(_, a)| a.is_err()) {
        return Err(Error::numerical(format!(
            "stage {name} could not write its artifacts: {e}"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod eta_tests {
    use super::eta_seconds;

    #[test]
    fn eta_is_remaining_cases_times_mean_time() {
        // 3 of 10 cases in 6 s: 2 s per case, 7 left.
        let eta = eta_seconds(6.0, 3, 10).expect("known after a finished case");
        assert!((eta - 14.0).abs() < 1e-12, "eta {eta}");
        // The first case alone: its time times the remaining count.
        let eta = eta_seconds(2.5, 1, 5).expect("known");
        assert!((eta - 10.0).abs() < 1e-12, "eta {eta}");
        // The last case: nothing left.
        assert_eq!(eta_seconds(40.0, 8, 8), Some(0.0));
    }

    #[test]
    fn eta_is_unknown_before_the_first_case() {
        assert_eq!(eta_seconds(0.0, 0, 10), None);
        assert_eq!(eta_seconds(123.0, 0, 10), None);
    }
}
