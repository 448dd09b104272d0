//! `REPORT.md`: every table and figure, the published values beside ours, the stages'
//! sections (packing statistics, calibration, transient test), the solver settings, the
//! timings, the band check and the failed cases.

pub mod figures;
pub mod plot;
pub mod render;
pub mod tables;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::core::case::Property;
use crate::core::method::Method;
use crate::harness::check::{CheckReport, PaperTable};
use crate::harness::store::CaseRecord;
use crate::harness::studies::StudyRun;
use crate::harness::RunLog;
use crate::report::tables::{markdown_header, Table};
use crate::studies::Setup;

/// Everything the report shows.
pub struct ReportInput<'a> {
    pub setup: &'a Setup,
    pub quick: bool,
    pub methods: &'a [Box<dyn Method>],
    pub tables: &'a [Table],
    pub paper: Option<&'a PaperTable>,
    pub records: &'a [CaseRecord],
    pub studies: &'a [StudyRun],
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
        "Ours minus the paper's printed value, in units of 1e-3 (the paper rounds to 1e-3):\n\n",
    );
    s.push_str(&markdown_header("row", &table.contrasts));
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
    let mut p = markdown_header("row", &table.contrasts);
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
        input.setup.cell.side,
        input.setup.cell.fibre_radius,
        input.setup.cell().fraction(),
        input.setup.matrix.conductivity,
        input.setup.matrix.young / 1e9,
        input.setup.matrix.poisson,
        input.setup.inclusion_poisson,
        input.setup.contrasts
    );
    if !input.log.missing.is_empty() {
        let _ = writeln!(
            s,
            "**Partial run**: merged with `--allow-partial`; {} planned case(s) are in no shard folder: {}.\n",
            input.log.missing.len(),
            input.log.missing.join(", ")
        );
    }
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
                "{} checked values; {} failing their `{}` bands (outside, missing, not finite or checked by no band):\n",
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
            if table.row(crate::report::tables::REFERENCE_ROW).is_some() {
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

    for study in input.studies {
        match &study.outcome {
            Ok(record) => {
                let report = &record.output.report;
                s.push_str(report);
                if !report.ends_with('\n') {
                    s.push('\n');
                }
                s.push('\n');
            }
            Err(e) => {
                let _ = writeln!(s, "## {}\n\nThis study failed: {e}\n", study.name);
            }
        }
    }

    s.push_str(&perrins_against_rayleigh());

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
    let _ = writeln!(
        s,
        "\nStudies (run in parallel after the cases; a study whose settings did not change since its stored output is reused):\n\n| study | seconds | this run |\n|---|---|---|"
    );
    for study in input.studies {
        if let Ok(record) = &study.outcome {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {} |",
                study.name,
                record.seconds,
                if study.computed { "computed" } else { "reused" }
            );
        }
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

/// The section "Perrins formula against the Rayleigh solution": perrins / rayleigh - 1
/// on the square array over fractions and contrasts, computed at render time.
fn perrins_against_rayleigh() -> String {
    use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
    let fractions = [
        0.1,
        0.2,
        std::f64::consts::PI / 16.0,
        0.3,
        0.4,
        0.5,
        0.6,
        0.636,
        0.7,
        0.75,
    ];
    let contrasts = [0.01, 0.1, 10.0, 100.0];
    let mut s = String::from(
        "## Perrins formula against the Rayleigh solution\n\nRelative difference perrins / rayleigh - 1 on the square array (touching at f = pi/4 = 0.7854); the Rayleigh multipole solution is converged to 1e-12.\n\n| f |",
    );
    for c in contrasts {
        let _ = write!(s, " c = {c} |");
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(contrasts.len()));
    s.push('\n');
    for f in fractions {
        let _ = write!(s, "| {f:.4} |");
        for c in contrasts {
            match rayleigh_conductivity(Lattice::Square, f, c) {
                Ok(r) => {
                    let d = crate::stages::analytic::perrins_conductivity(c, f) / r.conductivity()
                        - 1.0;
                    let _ = write!(s, " {d:+.2e} |");
                }
                Err(e) => {
                    let _ = write!(s, " {e} |");
                }
            }
        }
        s.push('\n');
    }
    s.push('\n');
    s
}

/// Where and why we differ from the paper (facts measured on this code; the numbers of
/// a given run are in the tables above).
const DIFFERENCES: &str = "## Where we differ from the paper\n\n\
- **The yardstick.** For this mirror-symmetric cell the DEM-style boundary conditions give exactly the periodic problem (FEM and 2SFEM agree to about 1e-8 here), so the exact square-array conductivity (the Rayleigh multipole solution, row RAY; the formula of Perrins, McKenzie and McPhedran, row PMM, agrees with it to 2.4e-8 at this fraction) is the reference of every conductivity row. Hashin (HM) is within 0.02 % of it and reproduces the paper's HM row to its printed 3 decimals.\n\
- **FE on the paper's structured mesh** converges to PMM only like h (staircase interface): 1.4881, 1.4825, 1.4800, 1.4786, 1.4781 at c = 100 for n = 100, 200, 400, 700, 1000 against the exact 1.47692; the fitted mesh (`--mesh fitted`) is within 1e-5 of PMM at n = 700. Our FEM and 2SFEM rows match the paper's to within 0.002.\n\
- **The paper's FFT value 1.472 at c = 100** is 0.33 % below the exact 1.47692; our Eyre-Milton FFT with the same centre-inside pixels at 1024^2 gives 1.4777 (+0.056 %), and composite pixels bring the worst error over the sweep to 0.009 %. The paper's value looks under-converged.\n\
- **DEM conductivity.** The interface rule of the spec (two conductances in series, split at the fibre circle) reads 1.1-1.4 % low at c <= 0.05 on 5000 particles: the bonds cut by an insulating fibre make it act larger. The default rule `matrix-bound` mixes each cut bond on the matrix side of the bounds (series when the fibre conducts better, parallel when it conducts worse) and lands within 0.4 % of PMM at every contrast on every packing seed we measured (the remaining error is mostly packing-to-packing scatter, largest at c = 0.01). `--interface series|harmonic|centre` give the others; the DEM thermal section above compares all four.\n\
- **Homogeneous ETC.** With the imposed temperatures acting through the wall faces of the boundary cells, a linear field is exact and the ETC is 30 to round-off, both from the boundary heat flow and from the eq. 12 average (the paper reports 30.008 and 64303 W/m^2; ours is 64285.7 = 30 x 75 / 0.035). With the paper-style rule (boundary particles held at the wall temperature) the boundary ETC is about 30.5.\n\
- **Packing coordination.** Our jammed frictionless packings reach the compacity target (0.842-0.844 against 0.85 +- 0.01) but a contact coordination of 3.94-3.96 at a contact gap of 1 % of the mean radius, not 4.5: a jammed frictionless packing is isostatic (z = 4 on its load-bearing network, slightly less with wall contacts excluded). 4.5 needs friction, finite overlaps or a loose contact tolerance (10 % of the mean radius gives 4.50); the packing section lists coordination against tolerance. After Delaunay densification the coordination is 5.89, the paper's 5.9.\n\
- **Calibration relations.** The beam lattice is linear: E_M is exactly proportional to E_mu (E_M / E_mu constant to 1e-13) and nu_M does not depend on E_mu; nu_M falls with r_mu, roughly quadratically. The paper words it as \"EYM linearly depends on r_mu and quadratically depends on E_mu\".\n\
- **Mori-Tanaka is isotropic, the square array is not**: MT differs from the periodic E* by about 3 % at c = 100 and 6 % at c = 0.01, and from the periodic G* by much more, so DEM is compared with FE under the same boundary conditions, never with MT.\n\
- **DEM elastic interface.** The spec's rule for a bond cut by the fibre circle (two half-beams in series) makes a soft inclusion act larger, as for conduction: E 1.7 % and G 6.2 % below FE at c = 0.01 on 5000 particles. The default `matrix-bound` rule keeps series half-beams for a stiffer fibre and gives a cut bond the Voigt modulus f E_f + (1 - f) E_m of its segment for a softer one; it changes nothing for c >= 1 and brings the worst E to 0.6 % and the worst G to 4.6 % (both at c = 0.01). `--interface series|harmonic` give the others; the DEM elasticity section above compares all three.\n\
- **DEM shear modulus.** The calibrated lattice reproduces E and nu of the matrix exactly but its homogeneous shear modulus is about 1.7 % below E / (2 (1 + nu)) (a disordered beam lattice is only statistically isotropic); this offset runs through the whole G row, and the soft-inclusion cases fall further below FE (4.6 % at c = 0.01). The Young modulus is within 1 % of FE at every contrast. Both are discretization errors that shrink with N (seed 1, against the n = 700 FE): with 20000 particles the homogeneous G is 0.9 % low (1.0 % with seed 2; at 5000: 1.65 % and 1.0 %), G at c = 0.01 is 1.9 % below FE (4.7 % at 5000) and E within 0.4 % at c = 0.01 and 100.\n";
