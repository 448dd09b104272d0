//! `demhom reproduce` and `demhom merge`: the harness runs the cases, the studies write
//! their files, the report renders the tables, figures and `REPORT.md`.

use std::path::{Path, PathBuf};

use crate::app::config::Config;
use crate::app::registry::registry;
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::io::write_atomic;
use crate::harness::store::{self, CaseRecord};
use crate::harness::studies::{run_studies, StudyRun};
use crate::harness::{
    add_to_plan, check, plan, planned_cases, run_cases, shard_of, write_run_info, RunLog, Shard,
};
use crate::studies::StudyInput;

/// Options of `demhom reproduce`.
#[derive(Debug, Clone)]
pub struct Options {
    pub out: PathBuf,
    /// The CI profile: the config's quick overrides and the quick bands.
    pub quick: bool,
    /// The extended profile of the studies (their largest particle counts).
    pub extended: bool,
    /// Recompute every case even when its record exists.
    pub force: bool,
    pub shard: Option<Shard>,
    /// Only these method ids (all when empty).
    pub methods: Vec<String>,
    /// The references folder (bands, paper values), checked after the run if present.
    pub references: PathBuf,
}

/// The effective configuration of the paper's reproduction: the quick overrides for
/// the CI profile, and the bundled paper suite's packing seeds for the DEM rows unless
/// the configuration sets `packing.seeds`.
pub fn effective_config(config: &Config, quick: bool) -> Config {
    let mut config = if quick {
        config.clone().quick()
    } else {
        config.clone()
    };
    if config.packing.seeds.is_empty() {
        config.packing.seeds = crate::app::suite::Suite::load("paper")
            .map(|s| s.file.packing_seeds)
            .unwrap_or_default();
    }
    config
}

/// What `run.json` records: the profile, the cell's fraction, the sweep, the Poisson
/// ratios and the planned cases (`partial` when a merge misses some of them).
fn run_info(
    config: &Config,
    setup: &crate::studies::Setup,
    quick: bool,
    plan: Vec<check::PlannedCases>,
    partial: bool,
) -> check::RunInfo {
    check::RunInfo {
        profile: if quick { "quick" } else { "full" }.to_string(),
        fraction: setup.cell.fraction(),
        contrasts: config.sweep.contrasts.clone(),
        poisson: Some((config.matrix.poisson, config.inclusion.poisson)),
        plan: Some(plan),
        partial,
    }
}

/// What a reproduction works with, built once from its configuration: the effective
/// configuration (checked), the shared run context, the registry's methods on it and the
/// studies' settings.
pub struct Prepared {
    pub config: Config,
    pub context: std::sync::Arc<RunContext>,
    pub methods: Vec<Box<dyn crate::core::method::Method>>,
    pub setup: crate::studies::Setup,
}

impl Prepared {
    /// The run of `config` in the profile of `quick`, with the studies' extended profile
    /// when `extended`.
    pub fn new(config: &Config, quick: bool, extended: bool) -> Result<Prepared> {
        let config = effective_config(config, quick);
        config.validate()?;
        let context = RunContext::shared();
        let methods = registry(&config, &context);
        let mut setup = config.setup()?;
        setup.extended = extended;
        Ok(Prepared {
            config,
            context,
            methods,
            setup,
        })
    }

    /// The cases of the methods `only` (every method when empty) over the sweep.
    pub fn plan(&self, only: &[String]) -> Result<Vec<crate::harness::store::CaseSpec>> {
        plan(&self.methods, only, &self.config.sweep.contrasts, |p, c| {
            self.config.case_on(&self.setup.cell, p, c)
        })
    }
}

/// Runs the cases of the sweep (this shard's part), writing each record as it finishes;
/// then, when not sharded, writes every output. Returns what was computed and reused.
pub fn reproduce(config: &Config, options: &Options) -> Result<RunLog> {
    let prepared = Prepared::new(config, options.quick, options.extended)?;
    let mut specs = prepared.plan(&options.methods)?;
    let Prepared {
        config,
        context,
        methods,
        setup,
    } = prepared;
    let planned = planned_cases(&specs);
    if let Some(shard) = options.shard {
        specs = shard_of(specs, shard);
    }
    std::fs::create_dir_all(&options.out).map_err(|e| Error::io(&options.out, e))?;
    write_run_info(
        &run_info(&config, &setup, options.quick, planned, false),
        &options.out,
    )?;
    if options.shard.is_some() {
        return run_cases(&methods, specs, &options.out, options.force);
    }
    let outputs = Outputs {
        config: &config,
        setup: &setup,
        quick: options.quick,
        out: &options.out,
        references: &options.references,
        context: &context,
        force: options.force,
    };
    let mut log = run_cases(&methods, specs, &options.out, options.force)?;
    // Then the studies, on the same run context (the packing, the calibration and the FE
    // solves of the cases) and the case records just written.
    let records = store::load_all(&options.out)?;
    let started = std::time::Instant::now();
    let cpu = crate::harness::process_cpu_seconds();
    let studies = run_all_studies(&outputs, &records, &mut log);
    log.phase_seconds.studies = started.elapsed().as_secs_f64();
    log.phase_seconds.studies_cpu = crate::harness::process_cpu_seconds() - cpu;
    write_outputs(&outputs, &records, &studies, &mut log)?;
    Ok(log)
}

/// Builds the outputs of `out` from the case records of the shard folders `dirs`. The
/// plan is the union of the shards' plans; shard folders that together miss a planned
/// case are refused (naming the cases) unless `allow_partial`, and then `run.json` and
/// `REPORT.md` say the run is partial.
pub fn merge(
    config: &Config,
    out: &Path,
    dirs: &[PathBuf],
    references: &Path,
    allow_partial: bool,
) -> Result<()> {
    if dirs.is_empty() {
        return Err(Error::invalid("merge needs at least one shard folder"));
    }
    let mut profile = None;
    let mut records = Vec::new();
    let mut planned: Vec<check::PlannedCases> = Vec::new();
    for dir in dirs {
        let path = dir.join("run.json");
        let info = check::RunInfo::load(dir)?;
        if profile.as_ref().is_some_and(|p| p != &info.profile) {
            return Err(Error::invalid("merge: the shards ran different profiles"));
        }
        let plan = info.plan.ok_or_else(|| {
            Error::invalid(format!(
                "{}: no plan recorded (written by an older demhom); rerun the shard",
                path.display()
            ))
        })?;
        for cases in plan {
            for c in cases.contrasts {
                add_to_plan(&mut planned, &cases.method, &cases.problem, c);
            }
        }
        profile = Some(info.profile);
        records.extend(store::load_all(dir)?);
    }
    let missing: Vec<String> = planned
        .iter()
        .flat_map(|p| {
            p.contrasts
                .iter()
                .map(move |&c| (p.method.as_str(), p.problem.as_str(), c))
        })
        .filter(|&(m, p, c)| {
            !records
                .iter()
                .any(|r| r.method == m && r.problem.name() == p && r.contrast == c)
        })
        .map(|(m, p, c)| format!("{m}__{p}__c{c}"))
        .collect();
    if !missing.is_empty() && !allow_partial {
        return Err(Error::invalid(format!(
            "merge: the shard folders miss {} planned case(s): {} (are all shards there? --allow-partial builds a partial report)",
            missing.len(),
            missing.join(", ")
        )));
    }
    let quick = profile.as_deref() == Some("quick");
    let config = effective_config(config, quick);
    let setup = config.setup()?;
    std::fs::create_dir_all(store::cases_dir(out)).map_err(|e| Error::io(out, e))?;
    write_run_info(
        &run_info(&config, &setup, quick, planned, !missing.is_empty()),
        out,
    )?;
    let context = RunContext::shared();
    let methods = registry(&config, &context);
    let specs = plan(&methods, &[], &config.sweep.contrasts, |p, c| {
        config.case_on(&setup.cell, p, c)
    })?;
    let mut kept = Vec::new();
    for record in records {
        if kept.iter().any(|r: &CaseRecord| r.key == record.key) {
            continue;
        }
        if let Some(spec) = specs
            .iter()
            .find(|s| s.key == record.key && s.code == record.code)
        {
            store::save(out, spec, &record)?;
        }
        kept.push(record);
    }
    let mut log = RunLog {
        missing,
        ..RunLog::default()
    };
    let outputs = Outputs {
        config: &config,
        setup: &setup,
        quick,
        out,
        references,
        context: &context,
        force: false,
    };
    let started = std::time::Instant::now();
    let cpu = crate::harness::process_cpu_seconds();
    let studies = run_all_studies(&outputs, &kept, &mut log);
    log.phase_seconds.studies = started.elapsed().as_secs_f64();
    log.phase_seconds.studies_cpu = crate::harness::process_cpu_seconds() - cpu;
    write_outputs(&outputs, &kept, &studies, &mut log)
}

/// Runs (or reuses) every study of [`crate::studies::registry::STUDIES`] with the case records
/// `records`, in parallel, and lists each in `log.studies`. With the environment
/// variable `DEMHOM_STUDIES_ONE_BY_ONE` set, one study at a time instead, each with the
/// CPU seconds it took (for profiling: parallel studies share the cores).
pub fn run_all_studies(
    outputs: &Outputs<'_>,
    records: &[CaseRecord],
    log: &mut RunLog,
) -> Vec<StudyRun> {
    let input = StudyInput {
        setup: outputs.setup,
        context: outputs.context,
        results: records,
        quick: outputs.quick,
        out: outputs.out,
    };
    let one_by_one = std::env::var_os("DEMHOM_STUDIES_ONE_BY_ONE").is_some();
    let (studies, cpu): (Vec<StudyRun>, Vec<Option<f64>>) = if one_by_one {
        crate::studies::registry::STUDIES
            .iter()
            .map(|study| {
                let before = crate::harness::process_cpu_seconds();
                let run = run_studies(std::slice::from_ref(study), &input, outputs.force)
                    .pop()
                    .expect("one study in, one run out");
                let cpu = crate::harness::process_cpu_seconds() - before;
                (run, Some(cpu))
            })
            .unzip()
    } else {
        let runs = run_studies(&crate::studies::registry::STUDIES, &input, outputs.force);
        let cpu = vec![None; runs.len()];
        (runs, cpu)
    };
    for (study, cpu) in studies.iter().zip(cpu) {
        if let Ok(record) = &study.outcome {
            log.studies.push(crate::harness::StudyTiming {
                name: study.name.clone(),
                seconds: record.seconds,
                computed: study.computed,
                cpu_seconds: cpu.filter(|_| study.computed),
            });
        }
    }
    studies
}

/// Where and how [`write_outputs`] writes.
pub struct Outputs<'a> {
    pub config: &'a Config,
    /// The settings of the studies, with the run's cell (built once).
    pub setup: &'a crate::studies::Setup,
    pub quick: bool,
    pub out: &'a Path,
    /// The references folder (bands, paper values).
    pub references: &'a Path,
    /// The run's shared intermediate results (the studies reuse the methods' packing,
    /// calibration and solves).
    pub context: &'a std::sync::Arc<RunContext>,
    /// Run every study even when its stored output is still valid.
    pub force: bool,
}

/// Writes `results.csv`, `timings.csv`, the tables (+ relative differences), renders
/// every figure (the tables' and the studies') and writes `REPORT.md` and `run_log.json`
/// (with the studies computed and reused added to `log`).
pub fn write_outputs(
    outputs: &Outputs<'_>,
    records: &[CaseRecord],
    studies: &[StudyRun],
    log: &mut RunLog,
) -> Result<()> {
    let Outputs {
        config,
        quick,
        out,
        references,
        ..
    } = *outputs;
    let methods = registry(config, &RunContext::shared());
    let order: Vec<&str> = methods.iter().map(|m| m.id()).collect();
    write_atomic(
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
    write_atomic(&out.join("timings.csv"), timings.as_bytes())?;

    let bounds: Vec<&str> = methods
        .iter()
        .filter(|m| m.is_bound())
        .map(|m| m.row())
        .collect();
    let mut built = Vec::new();
    let mut figures = Vec::new();
    for spec in crate::report::tables::TABLES {
        let table =
            crate::report::tables::Table::build(spec, &config.sweep.contrasts, &order, records);
        if table.rows.is_empty() {
            continue;
        }
        write_atomic(
            &out.join(format!("{}.csv", spec.stem)),
            table.to_csv().as_bytes(),
        )?;
        if let Some(half_widths) = table.half_width_csv() {
            write_atomic(
                &out.join(format!("{}_ci95.csv", spec.stem)),
                half_widths.as_bytes(),
            )?;
        }
        if let Some(rel) = table.reldiff_csv() {
            write_atomic(
                &out.join(format!("{}_reldiff.csv", spec.stem)),
                rel.as_bytes(),
            )?;
        }
        let reference = [crate::report::tables::REFERENCE_ROW, "PMM", "MT"]
            .into_iter()
            .find(|r| table.row(r).is_some());
        figures.push(crate::report::figures::table_figure(
            &table,
            reference,
            &bounds,
            &format!("{}.png", spec.stem),
        ));
        if spec.stem == "table_young" {
            figures.push(crate::report::figures::two_panel_figure(
                &table,
                &bounds,
                "fig8_young.png",
            ));
        }
        built.push(table);
    }

    let setup = outputs.setup;
    for study in studies {
        if let Ok(record) = &study.outcome {
            figures.extend(record.output.figures.iter().cloned());
        }
        if study.computed {
            log.studies_computed.push(study.name.clone());
            if let Some(reason) = study.reason {
                log.study_reasons
                    .insert(study.name.clone(), reason.to_string());
            }
        } else if study.outcome.is_ok() {
            log.studies_reused.push(study.name.clone());
        }
    }
    let started = std::time::Instant::now();
    let cpu = crate::harness::process_cpu_seconds();
    crate::report::render::render_all(&figures, out)?;
    log.phase_seconds.figures = started.elapsed().as_secs_f64();
    log.phase_seconds.figures_cpu = crate::harness::process_cpu_seconds() - cpu;
    let text = serde_json::to_string_pretty(&*log).map_err(|e| Error::numerical(e.to_string()))?;
    write_atomic(&out.join("run_log.json"), text.as_bytes())?;

    let paper = check::PaperTable::load(references).ok();
    let checked = if references.join("bands").is_dir() {
        // results.csv and run.json were written above.
        Some(check::check(references, out))
    } else {
        None
    };
    let text = crate::report::render(&crate::report::ReportInput {
        setup,
        quick,
        methods: &methods,
        tables: &built,
        paper: paper.as_ref(),
        records,
        studies,
        check: checked.as_ref(),
        log,
    });
    write_atomic(&out.join("REPORT.md"), text.as_bytes())?;
    if let Some(study) = studies.iter().find(|s| s.outcome.is_err()) {
        return Err(Error::numerical(format!(
            "study {} failed: {}",
            study.name,
            study
                .outcome
                .as_ref()
                .err()
                .map(String::as_str)
                .unwrap_or("")
        )));
    }
    Ok(())
}
