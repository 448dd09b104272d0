//! `demhom reproduce` and `demhom merge`: the harness runs the cases, the studies write
//! their files, the report renders the tables, figures and `REPORT.md`.

use std::path::{Path, PathBuf};

use crate::app::config::Config;
use crate::app::registry::registry;
use crate::core::error::{Error, Result};
use crate::harness::store::{self, CaseRecord};
use crate::harness::{
    add_to_plan, check, plan, planned_cases, run_cases, shard_of, write_run_info, RunLog, Shard,
};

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

/// The effective configuration of a run (quick overrides applied for the CI profile).
pub fn effective_config(config: &Config, quick: bool) -> Config {
    if quick {
        config.clone().quick()
    } else {
        config.clone()
    }
}

/// What `run.json` records: the profile, the cell's fraction, the sweep, the Poisson
/// ratios and the planned cases (`partial` when a merge misses some of them).
fn run_info(
    config: &Config,
    quick: bool,
    plan: Vec<check::PlannedCases>,
    partial: bool,
) -> check::RunInfo {
    check::RunInfo {
        profile: if quick { "quick" } else { "full" }.to_string(),
        fraction: config.cell().fraction(),
        contrasts: config.sweep.contrasts.clone(),
        poisson: Some((config.matrix.poisson, config.inclusion.poisson)),
        plan: Some(plan),
        partial,
    }
}

/// Runs the cases of the sweep (this shard's part), writing each record as it finishes;
/// then, when not sharded, writes every output. Returns what was computed and reused.
pub fn reproduce(config: &Config, options: &Options) -> Result<RunLog> {
    let config = effective_config(config, options.quick);
    config.validate()?;
    let methods = registry(&config);
    let mut specs = plan(
        &methods,
        &options.methods,
        &config.sweep.contrasts,
        |p, c| config.case(p, c),
    )?;
    let planned = planned_cases(&specs);
    if let Some(shard) = options.shard {
        specs = shard_of(specs, shard);
    }
    std::fs::create_dir_all(&options.out).map_err(|e| Error::io(&options.out, e))?;
    write_run_info(
        &run_info(&config, options.quick, planned, false),
        &options.out,
    )?;
    let log = run_cases(&methods, specs, &options.out, options.force)?;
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
    std::fs::create_dir_all(store::cases_dir(out)).map_err(|e| Error::io(out, e))?;
    write_run_info(&run_info(&config, quick, planned, !missing.is_empty()), out)?;
    let methods = registry(&config);
    let specs = plan(&methods, &[], &config.sweep.contrasts, |p, c| {
        config.case(p, c)
    })?;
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
    let log = RunLog {
        missing,
        ..RunLog::default()
    };
    write_outputs(&config, quick, out, references, &kept, &log)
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
    let setup = config.setup();
    for (name, study) in crate::studies::STUDIES {
        match study(&setup, out, quick) {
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
        setup: &setup,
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
