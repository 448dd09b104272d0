//! The reproduction harness: plans every case of the sweep for every registered method,
//! runs them in parallel with one answer file per case (atomic, resumable, shardable),
//! then writes the tables, figures, `results.csv`, `timings.csv` and `REPORT.md`.

pub mod check;
pub mod external;
pub mod store;
pub mod studies;
pub mod suite;
pub mod verify;

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::core::case::{Case, Problem, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::method::Method;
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

/// What a run did.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunLog {
    /// Case files computed by this run.
    pub computed: Vec<String>,
    /// Why each case planned for computing was not reused (`new`, `settings changed`,
    /// `code changed`, `forced`), by case file.
    #[serde(default)]
    pub reasons: BTreeMap<String, String>,
    /// Case files reused from an earlier run.
    pub reused: Vec<String>,
    /// Cases that failed, with the error.
    pub failed: Vec<(String, String)>,
    /// Planned cases that `merge --allow-partial` found in no shard folder.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<String>,
    /// Studies computed by this run.
    #[serde(default)]
    pub studies_computed: Vec<String>,
    /// Studies whose stored output was reused.
    #[serde(default)]
    pub studies_reused: Vec<String>,
    /// Why each computed study was not reused (as for the cases, or `inputs changed`:
    /// a case record it reads changed), by study.
    #[serde(default)]
    pub study_reasons: BTreeMap<String, String>,
    /// Wall-clock seconds of the phases of the run: the cases, the studies, the figures.
    #[serde(default)]
    pub phase_seconds: PhaseSeconds,
    /// Each study of the run: its seconds (of the computation that made its record:
    /// this run's when computed, an earlier run's when reused) and whether this run
    /// computed it.
    #[serde(default)]
    pub studies: Vec<StudyTiming>,
    /// When each sweep (one method, one problem) ran, in seconds from the start of the
    /// cases phase: how the work filled the cores.
    #[serde(default)]
    pub sweeps: Vec<SweepTiming>,
}

/// The wall-clock interval of one sweep of a run.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SweepTiming {
    pub method: String,
    pub problem: String,
    pub cases: usize,
    pub start: f64,
    pub end: f64,
}

/// One study in a run's log.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct StudyTiming {
    pub name: String,
    /// Wall-clock seconds of its computation (the studies run in parallel, so they
    /// overlap).
    pub seconds: f64,
    /// True when this run computed it, false when its stored record was reused.
    pub computed: bool,
    /// CPU seconds (user + system) of its computation when the studies ran one at a
    /// time (`DEMHOM_STUDIES_ONE_BY_ONE`); absent when they ran in parallel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
}

/// Wall-clock seconds of the phases of a run, and the process's CPU seconds (user +
/// system, every thread) in each: CPU over the cores is the wall time the phase would
/// take on idle cores.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PhaseSeconds {
    pub cases: f64,
    pub studies: f64,
    pub figures: f64,
    #[serde(default)]
    pub cases_cpu: f64,
    #[serde(default)]
    pub studies_cpu: f64,
    #[serde(default)]
    pub figures_cpu: f64,
}

/// CPU seconds (user + system) of this process so far, every thread; 0 where the
/// system does not say.
pub fn process_cpu_seconds() -> f64 {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: getrusage writes into the zeroed struct it is given and reads nothing else.
        let usage = unsafe {
            let mut usage: libc::rusage = std::mem::zeroed();
            if libc::getrusage(libc::RUSAGE_SELF, &mut usage) != 0 {
                return 0.0;
            }
            usage
        };
        let seconds = |t: libc::timeval| t.tv_sec as f64 + 1e-6 * t.tv_usec as f64;
        seconds(usage.ru_utime) + seconds(usage.ru_stime)
    }
    #[cfg(not(target_os = "linux"))]
    {
        0.0
    }
}

/// Every case of the sweep for the registered methods (filtered by id when given).
/// `case(problem, contrast)` builds each case; `contrasts` is the sweep.
pub fn plan(
    methods: &[Box<dyn Method>],
    only: &[String],
    contrasts: &[f64],
    case: impl Fn(Problem, f64) -> Result<Case>,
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
            for &contrast in contrasts {
                let case = case(problem, contrast)?;
                if !method.takes_dim(case.dim()) {
                    continue;
                }
                specs.push(CaseSpec::new(index, method.as_ref(), case)?);
            }
        }
    }
    Ok(specs)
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

/// Runs the cases of `specs` (in parallel, one sweep per method and problem), writing
/// each record into `out` as soon as it is known. A case whose record exists with the same
/// key is reused unless `force`. Returns what was computed, reused and failed.
pub fn run_cases(
    methods: &[Box<dyn Method>],
    specs: Vec<CaseSpec>,
    out: &Path,
    force: bool,
) -> Result<RunLog> {
    let phase_start = Instant::now();
    let cpu_start = process_cpu_seconds();
    std::fs::create_dir_all(store::cases_dir(out)).map_err(|e| Error::io(out, e))?;
    store::remove_stale_temporaries(out);
    let mut log = RunLog::default();
    let mut groups: BTreeMap<(usize, &'static str), Vec<CaseSpec>> = BTreeMap::new();
    for spec in specs {
        let matching = match force {
            true => Err(store::Recompute::Forced),
            false => store::load_matching(out, &spec),
        };
        if let Err(reason) = matching {
            log.reasons
                .insert(spec.file_name(), reason.reason().to_string());
            groups
                .entry((spec.method_index, spec.case.problem.name()))
                .or_default()
                .push(spec);
        } else {
            log.reused.push(spec.file_name());
        }
    }
    report_code_changes(&log.reasons, "case");
    let names: Vec<(String, usize)> = groups
        .iter()
        .map(|((m, p), v)| (format!("{} {p}", methods[*m].id()), v.len()))
        .collect();
    let (_multi, bars, terminal) = progress_bars(&names);
    let computed = Mutex::new(Vec::new());
    let sweeps = Mutex::new(Vec::new());
    let failed = Mutex::new(Vec::new());
    let io_errors = Mutex::new(Vec::new());
    let groups: Vec<_> = groups.into_iter().collect();
    groups
        .par_iter()
        .zip(bars.par_iter())
        .for_each(|(((m, _), specs), bar)| {
            let method = &methods[*m];
            let cases: Vec<_> = specs.iter().map(|s| s.case.clone()).collect();
            let started = Instant::now();
            let start = started.duration_since(phase_start).as_secs_f64();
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
                        match store::save(out, spec, &record) {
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
            sweeps
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(SweepTiming {
                    method: method.id().to_string(),
                    problem: specs[0].case.problem.name().to_string(),
                    cases: specs.len(),
                    start,
                    end: phase_start.elapsed().as_secs_f64(),
                });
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
    log.phase_seconds.cases = phase_start.elapsed().as_secs_f64();
    log.phase_seconds.cases_cpu = process_cpu_seconds() - cpu_start;
    log.sweeps = sweeps.into_inner().unwrap_or_default();
    log.sweeps.sort_by(|a, b| a.start.total_cmp(&b.start));
    let text = serde_json::to_string_pretty(&log).map_err(|e| Error::numerical(e.to_string()))?;
    crate::core::io::write_atomic(&out.join("run_log.json"), text.as_bytes())?;
    Ok(log)
}

/// Says on stderr how many records of `what` (cases, studies) are recomputed because
/// their code changed, naming a few.
pub fn report_code_changes(reasons: &BTreeMap<String, String>, what: &str) {
    let changed: Vec<&str> = reasons
        .iter()
        .filter(|(_, r)| r.as_str() == store::Recompute::CodeChanged.reason())
        .map(|(name, _)| name.as_str())
        .collect();
    if let Some(first) = changed.first() {
        let more = match changed.len() {
            1 => String::new(),
            n => format!(" and {} more", n - 1),
        };
        eprintln!("recomputing {what} {first}{more}: code changed");
    }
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

/// The part `shard` of `specs` (every `count`-th case from `index - 1`).
pub fn shard_of(specs: Vec<CaseSpec>, shard: Shard) -> Vec<CaseSpec> {
    specs
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard.count == shard.index - 1)
        .map(|(_, s)| s)
        .collect()
}

/// Writes `run.json`: the profile, the fibre fraction and the contrasts of the sweep.
pub fn write_run_info(info: &check::RunInfo, out: &Path) -> Result<()> {
    let text = serde_json::to_string_pretty(info).map_err(|e| Error::numerical(e.to_string()))?;
    crate::core::io::write_atomic(&out.join("run.json"), text.as_bytes())
}

/// Adds the case (`method`, `problem`, `contrast`) to `plan`, grouped by method and
/// problem in the order first seen; a contrast already planned is not repeated.
pub fn add_to_plan(
    plan: &mut Vec<check::PlannedCases>,
    method: &str,
    problem: &str,
    contrast: f64,
) {
    match plan
        .iter_mut()
        .find(|p| p.method == method && p.problem == problem)
    {
        Some(p) if p.contrasts.contains(&contrast) => {}
        Some(p) => p.contrasts.push(contrast),
        None => plan.push(check::PlannedCases {
            method: method.to_string(),
            problem: problem.to_string(),
            contrasts: vec![contrast],
        }),
    }
}

/// The plan of `specs` grouped by method and problem, in plan order.
pub fn planned_cases(specs: &[CaseSpec]) -> Vec<check::PlannedCases> {
    let mut planned = Vec::new();
    for spec in specs {
        add_to_plan(
            &mut planned,
            spec.method,
            spec.case.problem.name(),
            spec.case.contrast,
        );
    }
    planned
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
