//! What a suite run writes: each instance's results, the suite's tables, figures,
//! `REPORT.md` and band check.

use crate::core::case::{Domain, Problem};
use crate::core::error::{Error, Result};
use crate::core::io::write_atomic;
use crate::harness::store::{self};
use crate::harness::suite::{self as aggregate, Sample};
use crate::report::suite::Declined;

use super::*;

/// A short description of a rung (`fft.resolution=64`), or `base`.
fn rung_label(file: &SuiteFile, method: &str, rung: Option<usize>) -> String {
    let Some(k) = rung else {
        return "base".to_string();
    };
    let Some(table) = file
        .methods
        .iter()
        .find(|m| m.id == method)
        .and_then(|m| m.ladder.get(k))
    else {
        return format!("rung {}", k + 1);
    };
    fn leaves(prefix: &str, table: &toml::Table, out: &mut Vec<String>) {
        for (key, value) in table {
            let name = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            match value {
                toml::Value::Table(t) => leaves(&name, t, out),
                other => out.push(format!("{name}={other}")),
            }
        }
    }
    let mut parts = Vec::new();
    leaves("", table, &mut parts);
    parts.join(" ")
}

/// Reads the records of every instance (the planned ones with a matching key), writes
/// each instance's `results.csv`, then the suite's CSV tables, figures, `REPORT.md`
/// and `suite_check.txt`.
pub(super) fn write_suite_outputs(
    file: &SuiteFile,
    instances: &[Instance],
    profile: &str,
    options: &SuiteOptions,
    log: &mut SuiteLog,
) -> Result<()> {
    let out = &options.out;
    let mut samples = Vec::new();
    let mut missing = Vec::new();
    for inst in instances {
        let folder = out.join(&inst.id);
        let mut records = Vec::new();
        for spec in &inst.specs {
            match store::load_matching(&folder, spec).ok() {
                Some(record) => records.push(record),
                None => {
                    for p in spec.case.problem.properties() {
                        missing.push(format!(
                            "{}/{} {} {} c={}",
                            inst.id,
                            spec.method,
                            spec.case.problem.name(),
                            p.name(),
                            spec.case.contrast
                        ));
                    }
                }
            }
        }
        write_atomic(
            &folder.join("results.csv"),
            crate::report::tables::results_csv(&records).as_bytes(),
        )?;
        let exact: Vec<&str> = inst
            .methods
            .iter()
            .filter(|m| m.is_exact())
            .map(|m| m.id())
            .collect();
        for r in &records {
            for (property, value) in &r.values {
                samples.push(Sample {
                    microstructure: inst.microstructure.clone(),
                    instance: inst.id.clone(),
                    method: r.method.clone(),
                    row: r.row.clone(),
                    rung: inst.rung.as_ref().map(|(_, k)| *k),
                    problem: r.problem.name().to_string(),
                    property: *property,
                    contrast: r.contrast,
                    geometry_seed: inst.geometry_seed,
                    packing_seed: inst.packing_seed,
                    value: *value,
                    error_estimate: aggregate::stated_error_estimate(&r.info, *property),
                    exact: exact.contains(&r.method.as_str()),
                    seconds: r.seconds,
                });
            }
        }
    }
    let reference = |micro: &str, problem: &str| -> Option<String> {
        let m = file.microstructures.iter().find(|m| m.id == micro)?;
        let spec = m.reference.as_ref().or(file.reference.as_ref())?;
        spec.of(Problem::from_name(problem).ok()?)
            .map(str::to_string)
    };
    let entries = aggregate::aggregate(&samples, reference);
    let cost = aggregate::cost_points(&entries, |m, r| rung_label(file, m, r));
    let check = aggregate::check(&entries, &file.bands, profile, &missing);

    // Figures: each microstructure (its first instance's cell), the accuracy-cost plot.
    let mut figures = Vec::new();
    let mut micros = Vec::new();
    for m in &file.microstructures {
        let Some(inst) = instances.iter().find(|i| i.microstructure == m.id) else {
            continue;
        };
        let figure_file = format!("microstructure_{}.png", m.id);
        let seeds = &m.geometry_seeds;
        let seed = match inst.geometry_seed {
            Some(g) => format!(", geometry seed {g}"),
            None => String::new(),
        };
        let f = inst.domain.fraction();
        let kind = inst.domain.kind_name();
        let (title, drawn, [lx, ly], lz, fibres) = match &inst.domain {
            Domain::Plane(cell) => (
                format!("{}: {kind}, f = {f:.4}{seed}", m.id),
                cell.geometry.clone(),
                [cell.lx(), cell.ly()],
                None,
                cell.geometry.circles().map(|c| c.len()),
            ),
            Domain::Solid(cell) => {
                let [lx, ly, lz] = cell.geometry.periods();
                (
                    format!(
                        "{}: {kind}, f = {f:.4}{seed}, the slice z = {:.4}",
                        m.id,
                        0.5 * lz
                    ),
                    mid_slice(&cell.geometry),
                    [lx, ly],
                    Some(lz),
                    cell.geometry.inclusions(),
                )
            }
        };
        figures.push(crate::studies::microstructure::figure(
            &drawn,
            &figure_file,
            &title,
        ));
        micros.push(crate::report::suite::MicrostructureInfo {
            id: m.id.clone(),
            kind: kind.to_string(),
            lx,
            ly,
            lz,
            fraction: f,
            fibres,
            geometry_seeds: seeds.clone(),
            figure: figure_file,
        });
    }
    if let Some(fig) = crate::report::suite::cost_figure(&cost, "accuracy_cost.png") {
        figures.push(fig);
    }
    crate::report::render::render_all(&figures, out)?;
    let declined: Vec<Declined> = instances
        .iter()
        .flat_map(|i| i.declined.iter().cloned())
        .collect();
    let input = crate::report::suite::SuiteReportInput {
        name: &file.name,
        description: &file.description,
        profile,
        contrasts: &file.contrasts,
        packing_seeds: &file.packing_seeds,
        microstructures: &micros,
        entries: &entries,
        cost: &cost,
        check: &check,
        failed: &log.failed,
        instances: instances.len(),
        computed: log.computed,
        reused: log.reused,
        has_cost_figure: !cost.is_empty(),
        rung_label: &|m, r| rung_label(file, m, r),
        declined: &declined,
    };
    write_atomic(
        &out.join("suite_values.csv"),
        crate::report::suite::values_csv(&entries, &|m, r| rung_label(file, m, r)).as_bytes(),
    )?;
    for m in &micros {
        let rows: Vec<_> = entries
            .iter()
            .filter(|e| e.microstructure == m.id)
            .cloned()
            .collect();
        write_atomic(
            &out.join(format!("table_{}.csv", m.id)),
            crate::report::suite::values_csv(&rows, &|m, r| rung_label(file, m, r)).as_bytes(),
        )?;
    }
    write_atomic(
        &out.join("accuracy_cost.csv"),
        crate::report::suite::cost_csv(&cost).as_bytes(),
    )?;
    write_atomic(
        &out.join("REPORT.md"),
        crate::report::suite::render(&input).as_bytes(),
    )?;
    let mut text = String::new();
    for v in &check.violations {
        text.push_str(v);
        text.push('\n');
    }
    text.push_str(&format!(
        "{} values checked against the {} bands of suite {}, {} failing\n",
        check.checked,
        profile,
        file.name,
        check.violations.len()
    ));
    write_atomic(&out.join("suite_check.txt"), text.as_bytes())?;
    let summary =
        serde_json::to_string_pretty(&*log).map_err(|e| Error::numerical(e.to_string()))?;
    write_atomic(&out.join("suite_log.json"), summary.as_bytes())?;
    log.check = Some(check);
    Ok(())
}

/// The plane section z = Lz / 2 of a box ([`BoxGeometry::slice`] normal to z), for
/// the figures of a box in suites.
///
/// [`BoxGeometry::slice`]: crate::core::box_cell::BoxGeometry::slice
pub(crate) fn mid_slice(
    geometry: &crate::core::box_cell::BoxGeometry,
) -> std::sync::Arc<crate::core::microstructure::PeriodicCell> {
    std::sync::Arc::new(geometry.slice(2))
}
