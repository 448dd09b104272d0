//! `REPORT.md`: every table and figure, the published values beside ours, the stages'
//! sections (packing statistics, calibration, transient test), the solver settings, the
//! timings, the band check and the failed cases.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::case::Property;
use crate::config::Config;
use crate::harness::check::{CheckReport, PaperTable};
use crate::harness::store::CaseRecord;
use crate::harness::tables::Table;
use crate::harness::RunLog;
use crate::method::{Artifacts, Method};

/// Everything the report shows.
pub struct ReportInput<'a> {
    pub config: &'a Config,
    pub quick: bool,
    pub methods: &'a [Box<dyn Method>],
    pub tables: &'a [Table],
    pub paper: Option<&'a PaperTable>,
    pub records: &'a [CaseRecord],
    pub sections: &'a [(String, std::result::Result<Artifacts, String>)],
    pub check: Option<&'a crate::Result<CheckReport>>,
    pub log: &'a RunLog,
}

/// Our value minus the paper's, in thousandths, for every row the paper also has.
fn paper_comparison(table: &Table, paper: &PaperTable) -> Option<String> {
    let rows: Vec<_> = table
        .rows
        .iter()
        .filter(|r| {
            table
                .contrasts
                .iter()
                .any(|&c| paper.value(&r.label, c).is_some())
        })
        .collect();
    if rows.is_empty() {
        return None;
    }
    let mut s = String::from(
        "Ours minus the paper's printed value, in units of 1e-3 (the paper rounds to 1e-3):\n\n| row |",
    );
    for c in &table.contrasts {
        let _ = write!(s, " {c} |");
    }
    s.push_str("\n|---|");
    for _ in &table.contrasts {
        s.push_str("---|");
    }
    s.push('\n');
    for row in rows {
        let _ = write!(s, "| {} |", row.label);
        for (k, &c) in table.contrasts.iter().enumerate() {
            match (row.values[k], paper.value(&row.label, c)) {
                (Some(v), Some(p)) => {
                    let _ = write!(s, " {:+.1} |", 1e3 * (v - p));
                }
                _ => s.push_str(" - |"),
            }
        }
        s.push('\n');
    }
    let _ = writeln!(s, "\nThe paper's rows:\n");
    let mut p = String::from("| row |");
    for c in &table.contrasts {
        let _ = write!(p, " {c} |");
    }
    p.push_str("\n|---|");
    for _ in &table.contrasts {
        p.push_str("---|");
    }
    p.push('\n');
    let mut labels: Vec<&str> = Vec::new();
    for (label, _, _) in &paper.entries {
        if !labels.contains(&label.as_str()) {
            labels.push(label);
        }
    }
    for label in labels {
        let _ = write!(p, "| {label} (paper) |");
        for &c in &table.contrasts {
            match paper.value(label, c) {
                Some(v) => {
                    let _ = write!(p, " {v:.3} |");
                }
                None => p.push_str(" - |"),
            }
        }
        p.push('\n');
    }
    s.push_str(&p);
    Some(s)
}

/// The Markdown text of the report.
pub fn render(input: &ReportInput<'_>) -> String {
    let mut s = String::new();
    let profile = if input.quick {
        "quick (CI: small discretizations, wide bands)"
    } else {
        "full (the paper's resolutions)"
    };
    let _ = writeln!(s, "# demhom: reproduction report\n");
    let _ = writeln!(
        s,
        "Profile: **{profile}**. Cell: L = {} m, fibre radius {} m (fraction f = {:.6}), matrix lambda = {} W/(m K), E = {} GPa, nu = {}; inclusion nu = {}. Contrasts: {:?}.\n",
        input.config.cell.side,
        input.config.cell.fibre_radius,
        input.config.cell().fraction(),
        input.config.matrix.conductivity,
        input.config.matrix.young / 1e9,
        input.config.matrix.poisson,
        input.config.inclusion.poisson,
        input.config.sweep.contrasts
    );
    let _ = writeln!(s, "Produced by `demhom reproduce`; regenerate with `make reproduce-tables` (full) or `demhom reproduce --quick`.\n");

    let _ = writeln!(s, "## Band check\n");
    match input.check {
        Some(Ok(r)) if r.violations.is_empty() => {
            let _ = writeln!(
                s,
                "All {} checked values lie in their `{}` bands (`references/bands/`).\n",
                r.checked, r.profile
            );
        }
        Some(Ok(r)) => {
            let _ = writeln!(
                s,
                "{} checked values, {} outside their `{}` bands or missing:\n",
                r.checked,
                r.violations.len(),
                r.profile
            );
            for v in &r.violations {
                let _ = writeln!(s, "- {v}");
            }
            s.push('\n');
        }
        Some(Err(e)) => {
            let _ = writeln!(s, "The check could not run: {e}\n");
        }
        None => {
            let _ = writeln!(s, "No references folder: not checked.\n");
        }
    }

    for table in input.tables {
        let _ = writeln!(s, "## {}\n", table.spec.title);
        s.push_str(&table.to_markdown(4));
        let _ = writeln!(
            s,
            "\nCSV: `{0}.csv`{1}. Figure: `{0}.png`.\n",
            table.spec.stem,
            if table.row(crate::harness::tables::REFERENCE_ROW).is_some() {
                format!(
                    ", relative differences to FEM: `{}_reldiff.csv`",
                    table.spec.stem
                )
            } else {
                String::new()
            }
        );
        let _ = writeln!(s, "![{}]({}.png)\n", table.spec.title, table.spec.stem);
        if table.spec.stem == "table_young" {
            let _ = writeln!(
                s,
                "The paper's Fig. 8 layout (c <= 1 and c >= 1):\n\n![Fig. 8](fig8_young.png)\n"
            );
        }
        if table.spec.property == Property::Conductivity {
            if let Some(cmp) = input.paper.and_then(|p| paper_comparison(table, p)) {
                s.push_str(&cmp);
                s.push('\n');
            }
        }
    }

    for (name, section) in input.sections {
        match section {
            Ok(a) => {
                s.push_str(&a.report);
                if !a.report.ends_with('\n') {
                    s.push('\n');
                }
                s.push('\n');
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "## {name}\n\nThis stage could not write its artifacts: {e}\n"
                );
            }
        }
    }

    let _ = writeln!(s, "## Solver settings\n");
    for m in input.methods {
        let settings = m.settings();
        if settings.is_null() {
            let _ = writeln!(
                s,
                "- `{}` ({}): {}; no parameters.",
                m.id(),
                m.row(),
                m.description()
            );
        } else {
            let _ = writeln!(
                s,
                "- `{}` ({}): {}; `{}`",
                m.id(),
                m.row(),
                m.description(),
                settings
            );
        }
    }
    s.push('\n');

    let _ = writeln!(s, "## Timings\n\nWall-clock seconds per method and problem (sum over the contrasts; cases of one method run as one sweep that shares set-up work, e.g. packing or symbolic factorization, so the first case carries it). Per case: `timings.csv`.\n");
    let mut totals: BTreeMap<(String, String), (usize, f64)> = BTreeMap::new();
    for r in input.records {
        let e = totals
            .entry((r.method.clone(), r.problem.name().to_string()))
            .or_default();
        e.0 += 1;
        e.1 += r.seconds;
    }
    let _ = writeln!(
        s,
        "| method | problem | cases | seconds |\n|---|---|---|---|"
    );
    for ((m, p), (n, t)) in &totals {
        let _ = writeln!(s, "| {m} | {p} | {n} | {t:.2} |");
    }
    s.push('\n');
    if !input.log.failed.is_empty() {
        let _ = writeln!(s, "## Failed cases\n");
        for (f, e) in &input.log.failed {
            let _ = writeln!(s, "- `{f}`: {e}");
        }
        s.push('\n');
    }
    s.push_str(DIFFERENCES);
    s
}

/// Where and why we differ from the paper.
const DIFFERENCES: &str = "## Where we differ from the paper\n\n\
- **Reference values.** For this mirror-symmetric cell the DEM-style boundary conditions give exactly the periodic problem, so the exact square-array conductivity (Perrins, McKenzie and McPhedran, row PMM) is the yardstick of every conductivity row. The paper's Hashin row (HM) is reproduced to its printed 3 decimals; Hashin is within 0.02 % of PMM at f = pi/16.\n\
- **The paper's FFT value 1.472 at c = 100** is 0.33 % below the exact 1.47692; a converged FFT with centre-inside pixels at 1024^2 lands within 0.1 % of PMM, and composite pixels within 0.05 %.\n\
- **Mori-Tanaka is isotropic, the square array is not**: MT differs from the periodic E* by about 3 % at c = 100 and 6 % at c = 0.01, so DEM is compared with FE under the same boundary conditions, never with MT.\n\
- **Calibration relations.** A linear beam lattice makes E_M exactly proportional to E_mu and nu_M independent of E_mu; the paper words this differently (\"EYM quadratically depends on E_mu\").\n";
