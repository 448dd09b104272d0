//! `REPORT.md`: every table and figure, the published values beside ours, the stages'
//! sections (packing statistics, calibration, transient test), the solver settings, the
//! timings, the band check and the failed cases.

pub mod figures;
pub mod plot;
pub mod render;
pub mod suite;
pub mod tables;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::core::case::{Problem, Property, TopEdge};
use crate::core::choice::Choice;
use crate::core::method::Method;
use crate::core::results::find;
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
        "Profile: **{profile}**. Cell: {}, {} x {} m, {} (fraction f = {:.6}), matrix lambda = {} W/(m K), E = {} GPa, nu = {}; inclusion nu = {}. Contrasts: {:?}.\n",
        input.setup.cell.microstructure.name(),
        input.setup.cell.lx(),
        input.setup.cell.ly(),
        match (input.setup.cell.single_fibre(), input.setup.cell.geometry.circles()) {
            (Some(c), _) => format!("fibre radius {} m", c.radius),
            (None, Some(c)) => format!("{} fibres", c.len()),
            (None, None) => "a phase image".to_string(),
        },
        input.setup.cell.fraction(),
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
                let report = record.output.markdown();
                s.push_str(&report);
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
    let phases = &input.log.phase_seconds;
    let _ = writeln!(
        s,
        "\nPhases of this run: wall-clock seconds, and the CPU seconds of the process (every \
         thread) over the phase; CPU over the cores is the wall time on idle cores.\n\n\
         | phase | wall seconds | CPU seconds |\n|---|---|---|\n\
         | cases | {:.1} | {:.1} |\n| studies | {:.1} | {:.1} |\n| figures | {:.1} | {:.1} |",
        phases.cases,
        phases.cases_cpu,
        phases.studies,
        phases.studies_cpu,
        phases.figures,
        phases.figures_cpu
    );
    let _ = writeln!(
        s,
        "\nStudies (run in parallel after the cases, sharing their packings, calibrations and FE references through the run context; a study whose settings did not change since its stored output is reused; the seconds are those of the run that computed it, and overlap; CPU seconds only when the studies ran one at a time, `DEMHOM_STUDIES_ONE_BY_ONE=1`):\n\n| study | seconds | CPU seconds | this run |\n|---|---|---|---|"
    );
    for study in input.studies {
        if let Ok(record) = &study.outcome {
            let cpu = input
                .log
                .studies
                .iter()
                .find(|t| t.name == study.name)
                .and_then(|t| t.cpu_seconds)
                .map_or("-".to_string(), |c| format!("{c:.1}"));
            let _ = writeln!(
                s,
                "| {} | {:.2} | {cpu} | {} |",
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
    s.push_str(&differences(input));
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

/// The normalized value of `property` of `method` for `problem` at `contrast`.
fn value_of(input: &ReportInput<'_>, method: &str, problem: Problem, contrast: f64) -> Option<f64> {
    find(input.records, method, problem, contrast)?.value(problem.properties()[0])
}

/// The largest |a / b - 1| over the sweep for `problem` (with its contrast), if any
/// contrast has both values.
fn worst_ratio(input: &ReportInput<'_>, a: &str, b: &str, problem: Problem) -> Option<(f64, f64)> {
    input
        .setup
        .contrasts
        .iter()
        .filter_map(|&c| {
            let d = value_of(input, a, problem, c)? / value_of(input, b, problem, c)? - 1.0;
            d.is_finite().then_some((d, c))
        })
        .max_by(|x, y| x.0.abs().total_cmp(&y.0.abs()))
}

/// "+1.23 % at c = 0.01", or "not in this run".
fn percent_at(worst: Option<(f64, f64)>) -> String {
    match worst {
        Some((d, c)) => format!("{:+.2} % at c = {c}", 100.0 * d),
        None => "not in this run".to_string(),
    }
}

/// "1.2e-8", or "not in this run".
fn magnitude(worst: Option<(f64, f64)>) -> String {
    match worst {
        Some((d, _)) => format!("{:.1e}", d.abs()),
        None => "not in this run".to_string(),
    }
}

/// The largest |ours - paper| of `row` (method `method`) over the paper's contrasts.
fn worst_against_paper(input: &ReportInput<'_>, row: &str, method: &str) -> Option<f64> {
    let paper = input.paper?;
    input
        .setup
        .contrasts
        .iter()
        .filter_map(|&c| {
            Some((value_of(input, method, Problem::Thermal, c)? - paper.value(row, c)?).abs())
        })
        .reduce(f64::max)
}

/// Where and why we differ from the paper: every number is computed from this run's
/// records, settings and the paper's table.
fn differences(input: &ReportInput<'_>) -> String {
    let thermal = Problem::Thermal;
    let plane = Problem::Tension {
        top: TopEdge::Plane,
    };
    let f = input.setup.cell().fraction();
    let mut s = String::from("## Where we differ from the paper\n\n");
    let _ = writeln!(
        s,
        "- **The yardstick.** For this mirror-symmetric cell the DEM-style boundary conditions give the periodic problem (FEM and 2SFEM differ by at most {} here), so the exact square-array conductivity (the Rayleigh multipole solution, row RAY; the formula of Perrins, McKenzie and McPhedran, row PMM, differs from it by at most {} at this fraction) is the reference of every conductivity row. Hashin (HM) differs from it by at most {}{}.",
        magnitude(worst_ratio(input, "fem", "fem-periodic", thermal)),
        magnitude(worst_ratio(input, "perrins", "rayleigh", thermal)),
        percent_at(worst_ratio(input, "hashin", "rayleigh", thermal)),
        match worst_against_paper(input, "HM", "hashin") {
            Some(d) => format!(" and from the paper's HM row by at most {d:.1e} (the paper prints 3 decimals)"),
            None => String::new(),
        }
    );
    let fe_rows: Vec<String> = [("FEM", "fem"), ("2SFEM", "fem-periodic")]
        .iter()
        .filter_map(|(row, id)| {
            worst_against_paper(input, row, id).map(|d| format!("{row} {d:.4}"))
        })
        .collect();
    let _ = writeln!(
        s,
        "- **FE on the paper's structured mesh** converges only like h (a staircase interface); the fitted mesh moves nodes onto the fibre boundary (the FE section's convergence table shows both against Perrins). The run's FE mesh is `{}` with n = {}; the largest differences of our FE rows from the paper's: {}.",
        input.setup.fem.mesh.choice_name(),
        input.setup.fem.mesh_n,
        if fe_rows.is_empty() { "not in this run".to_string() } else { fe_rows.join(", ") }
    );
    let exact_100 = crate::stages::analytic::rayleigh::rayleigh_conductivity(
        crate::stages::analytic::rayleigh::Lattice::Square,
        f,
        100.0,
    )
    .ok()
    .map(|r| r.conductivity());
    if let (Some(paper), Some(exact)) = (input.paper.and_then(|p| p.value("FFT", 100.0)), exact_100)
    {
        let _ = writeln!(
            s,
            "- **The paper's FFT value {paper} at c = 100** is {:+.2} % from the exact {exact:.5}. Our Eyre-Milton FFT ({} pixels, N = {}) differs from RAY by at most {} over the sweep.",
            100.0 * (paper / exact - 1.0),
            input.setup.fft.pixels.choice_name(),
            input.setup.fft.resolution,
            percent_at(worst_ratio(input, "fft", "rayleigh", thermal))
        );
    }
    let _ = writeln!(
        s,
        "- **DEM conductivity.** With the `{}` interface rule the DEM row differs from RAY by at most {}; the interface rule of the paper (two conductances in series, split at the fibre circle) makes an insulating fibre act larger. The DEM heat conduction section compares all four rules over the sweep on this packing; the remaining error is partly packing-to-packing scatter (run other `--seed`s to see it).",
        input.setup.dem_thermal.interface.choice_name(),
        percent_at(worst_ratio(input, "dem", "rayleigh", thermal))
    );
    let h = &input.setup.homogeneous_test;
    let m = &input.setup.matrix;
    let _ = writeln!(
        s,
        "- **Homogeneous ETC.** With the imposed temperatures acting through the wall faces of the boundary cells a linear field is exact: the ETC is lambda_m = {} and the flux lambda_m |T_top - T_bottom| / L = {:.1} W/m^2, both to round-off (the DEM heat conduction section); the paper reports 30.008 and 64303 W/m^2. The paper-style rule (boundary particles held at the wall temperature) is listed beside it.",
        m.conductivity,
        m.conductivity * (h.t_top - h.t_bottom).abs() / input.setup.cell.ly()
    );
    let densified = find(input.records, "dem", thermal, 1.0)
        .and_then(|r| Some(2.0 * r.info.bonds? as f64 / r.info.particles? as f64));
    let _ = writeln!(
        s,
        "- **Packing coordination.** A jammed frictionless packing is isostatic (z = 4 on its load-bearing network, less with wall contacts excluded), so our packings reach the compacity target but not the paper's contact coordination 4.5, which needs friction, finite overlaps or a loose contact tolerance: the packing section lists the coordination against the tolerance. After Delaunay densification the coordination 2 B / N is {} (the paper's 5.9).",
        densified.map(|z| format!("{z:.2}")).unwrap_or_else(|| "not in this run".into())
    );
    let _ = writeln!(
        s,
        "- **Calibration relations.** The beam lattice is linear: E_M is proportional to E_mu and nu_M does not depend on E_mu; nu_M falls with r_mu (the DEM elasticity section gives the measured spreads and the fit). The paper words it as \"EYM linearly depends on r_mu and quadratically depends on E_mu\"."
    );
    let _ = writeln!(
        s,
        "- **Mori-Tanaka is isotropic, the square array is not**: MT differs from the periodic E* (2SFEM) by at most {} and from the periodic G* by at most {}, so DEM is compared with FE under the same boundary conditions, never with MT.",
        percent_at(worst_ratio(input, "mori-tanaka", "fem-periodic", plane)),
        percent_at(worst_ratio(input, "mori-tanaka", "fem-periodic", Problem::Shear))
    );
    let homogeneous_g = value_of(input, "dem", Problem::Shear, 1.0);
    let _ = writeln!(
        s,
        "- **DEM elasticity.** With the `{}` interface rule the DEM E* differs from FEM by at most {} and G* by at most {}. The calibrated lattice reproduces E and nu of the matrix but its homogeneous shear modulus is {} from E / (2 (1 + nu)) (a disordered beam lattice is only statistically isotropic), an offset that runs through the whole G row. Both are discretization errors of the packing; the DEM elasticity section compares the interface rules.",
        input.setup.dem_elastic.interface.choice_name(),
        percent_at(worst_ratio(input, "dem", "fem", plane)),
        percent_at(worst_ratio(input, "dem", "fem", Problem::Shear)),
        homogeneous_g
            .map(|g| format!("{:+.2} %", 100.0 * (g - 1.0)))
            .unwrap_or_else(|| "not in this run".into())
    );
    s
}
