//! The report of a benchmark suite: per microstructure, the table of every method
//! against the reference (value or ensemble mean with its 95 % confidence interval,
//! relative error) per problem, property and contrast; the reference values with their
//! estimated discretization error; the figure of each microstructure; the
//! accuracy-versus-cost figure of the resolution ladders; the band check and the failed
//! cases. Renders only: the values come from [`crate::harness::suite`].

use std::fmt::Write as _;

use crate::core::figure::{series_colour, Axis, Corner, Figure, Layer, Marker, Panel};
use crate::harness::suite::{Accuracy, CostPoint, Entry, SuiteCheck};

/// What the report says of one microstructure.
#[derive(Debug, Clone, PartialEq)]
pub struct MicrostructureInfo {
    pub id: String,
    /// Kind (`square-array`, `hexagonal`, `random`, ...).
    pub kind: String,
    /// Cell periods (m); `lz` for a box.
    pub lx: f64,
    pub ly: f64,
    pub lz: Option<f64>,
    /// Fibre area (plane) or sphere volume (box) fraction of the first instance's cell.
    pub fraction: f64,
    /// Number of fibres or spheres (`None` for an image).
    pub fibres: Option<usize>,
    pub geometry_seeds: Vec<u64>,
    /// Its figure (PNG in the output folder).
    pub figure: String,
}

/// Describes a rung of a method's ladder (`base` for its base settings).
pub type RungLabel<'a> = &'a dyn Fn(&str, Option<usize>) -> String;

/// Everything the suite report shows.
pub struct SuiteReportInput<'a> {
    pub name: &'a str,
    pub description: &'a str,
    /// `full` or `quick`.
    pub profile: &'a str,
    pub contrasts: &'a [f64],
    pub packing_seeds: &'a [u64],
    pub microstructures: &'a [MicrostructureInfo],
    pub entries: &'a [Entry],
    pub cost: &'a [CostPoint],
    pub check: &'a SuiteCheck,
    /// `instance/case file` and the error.
    pub failed: &'a [(String, String)],
    pub instances: usize,
    pub computed: usize,
    pub reused: usize,
    pub has_cost_figure: bool,
    pub rung_label: RungLabel<'a>,
    /// The contrasts a method does not take, with its reason (shown in the cell).
    pub declined: &'a [Declined],
}

/// A contrast a method of a suite does not take for a problem on a microstructure
/// (never planned), with the method's reason in a few words (`trivial (inf)`,
/// `not taken`, see [`crate::core::method::Method::declined`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Declined {
    pub microstructure: String,
    pub method: String,
    /// Problem name (`thermal`, `tension-plane`, ...).
    pub problem: String,
    pub contrast: f64,
    pub note: String,
}

fn opt(v: Option<f64>, format: impl Fn(f64) -> String) -> String {
    v.map(format).unwrap_or_default()
}

/// Long-form CSV of `entries`: one line per microstructure, method, rung, problem,
/// property and contrast, with the ensemble (n, mean, sd, 95 % interval), the
/// reference's mean, the relative error, the mean seconds per case, then the stated
/// discretization errors: `error_estimate` (this value's, the largest over its
/// ensemble, absolute), `reference_error_estimate` (the same of the reference's value)
/// and `reference_accuracy` (`exact`, `estimated` or `not estimated`); an estimate
/// column is empty where no estimate is stated.
pub fn values_csv(entries: &[Entry], rung_label: RungLabel<'_>) -> String {
    let mut s = String::from(
        "microstructure,method,row,rung,problem,property,contrast,n,mean,sd,ci95_low,ci95_high,reference,reference_mean,rel_error,seconds,error_estimate,reference_error_estimate,reference_accuracy\n",
    );
    for e in entries {
        let ens = &e.ensemble;
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{:e},{},{},{},{},{},{},{:.4},{},{},{}",
            e.microstructure,
            e.method,
            e.row,
            rung_label(&e.method, e.rung),
            e.problem,
            e.property.name(),
            e.contrast,
            ens.n,
            ens.mean,
            opt(ens.sd, |v| format!("{v:e}")),
            opt(ens.half_width, |h| format!("{:e}", ens.mean - h)),
            opt(ens.half_width, |h| format!("{:e}", ens.mean + h)),
            e.reference_method.as_deref().unwrap_or(""),
            opt(e.reference.map(|r| r.mean), |v| format!("{v:e}")),
            opt(e.rel_error(), |v| format!("{v:e}")),
            e.seconds,
            opt(e.accuracy.largest(), |v| format!("{v:e}")),
            opt(e.reference_accuracy.and_then(|a| a.largest()), |v| format!(
                "{v:e}"
            )),
            e.reference_accuracy.map(|a| a.name()).unwrap_or("")
        );
    }
    s
}

/// CSV of the accuracy-versus-cost points.
pub fn cost_csv(points: &[CostPoint]) -> String {
    let mut s =
        String::from("method,kind,rung,settings,seconds_per_case,mean_abs_rel_error,entries\n");
    for p in points {
        let _ = writeln!(
            s,
            "{},{},{},\"{}\",{:.6},{:e},{}",
            p.method,
            p.kind,
            p.rung
                .map(|k| (k + 1).to_string())
                .unwrap_or_else(|| "base".into()),
            p.label.replace('"', "'"),
            p.seconds,
            p.error,
            p.entries
        );
    }
    s
}

/// The headline figure: mean |relative error| against the reference versus wall time
/// per case (s), log-log, one curve per laddered method over its rungs (sorted by
/// time), one panel per problem kind with points; `None` without points.
pub fn cost_figure(points: &[CostPoint], file: &str) -> Option<Figure> {
    let mut panels = Vec::new();
    for kind in ["thermal", "elastic"] {
        let here: Vec<&CostPoint> = points
            .iter()
            .filter(|p| p.kind == kind && p.seconds > 0.0 && p.error > 0.0)
            .collect();
        if here.is_empty() {
            continue;
        }
        let mut methods: Vec<&str> = Vec::new();
        for p in &here {
            if !methods.contains(&p.method.as_str()) {
                methods.push(&p.method);
            }
        }
        let mut layers = Vec::new();
        for (k, method) in methods.iter().enumerate() {
            let mut pts: Vec<[f64; 2]> = here
                .iter()
                .filter(|p| p.method == *method)
                .map(|p| [p.seconds, p.error])
                .collect();
            pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
            let colour = series_colour(k);
            layers.push(Layer::labelled_line(method, pts.clone(), colour, 2));
            layers.push(Layer::markers(pts, colour, 4, Marker::Dot));
        }
        let span = |values: Vec<f64>| {
            let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            // Half a decade of margin on a log axis.
            (lo / 3.0, hi * 3.0)
        };
        let (x0, x1) = span(here.iter().map(|p| p.seconds).collect());
        let (y0, y1) = span(here.iter().map(|p| p.error).collect());
        panels.push(Panel::chart(
            &format!("{kind} problems"),
            Axis::log("wall time per case (s)", x0, x1),
            Axis::log("mean |relative error| against the reference", y0, y1),
            layers,
            Corner::UpperRight,
        ));
    }
    if panels.is_empty() {
        return None;
    }
    let width = 700 * panels.len() as u32;
    Some(Figure {
        title: Some("Accuracy against cost over the resolution ladders".to_string()),
        ..Figure::new(file, width, 650, panels)
    })
}

/// "1.2345", or "1.2345 +- 0.0012 (n = 8)" for an ensemble.
fn value_text(e: &Entry) -> String {
    let ens = &e.ensemble;
    match ens.half_width {
        Some(h) => format!("{:.4} ± {h:.4} (n={})", ens.mean, ens.n),
        None => format!("{:.4}", ens.mean),
    }
}

/// The stated error of a reference value: "± 3.1e-6 est." (the largest estimate over
/// the ensemble, with "k of n" when not every value carries one), "exact" or "not
/// estimated".
fn accuracy_text(accuracy: &Accuracy, n: usize) -> String {
    match accuracy {
        Accuracy::Exact => "exact".to_string(),
        Accuracy::NotEstimated => "not estimated".to_string(),
        Accuracy::Estimated {
            largest, estimated, ..
        } if *estimated < n => format!("± {largest:.1e} est. ({estimated} of {n} estimated)"),
        Accuracy::Estimated { largest, .. } => format!("± {largest:.1e} est."),
    }
}

/// The section of the reference values and their stated errors: per microstructure,
/// problem and property, the reference's mean at each contrast with the largest
/// estimated discretization error over its ensemble and that error relative to the
/// mean, or "exact", or "not estimated".
fn reference_error_section(input: &SuiteReportInput<'_>) -> String {
    let mut s = String::new();
    let refs: Vec<&Entry> = input
        .entries
        .iter()
        .filter(|e| e.rung.is_none() && e.reference_method.as_deref() == Some(e.method.as_str()))
        .collect();
    if refs.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "## Reference values and their estimated error\n\nThe reference of each table with the discretization error its method states (`info.extra[\"error_estimate_<property>\"]`; for the FE with the refinement check, the Richardson estimate from the solve at half the element size). Over an ensemble the estimate shown is the **largest** over its values (a bound on the error of the mean when each bounds its own), absolute, then relative to the mean in brackets; `exact` for a method that declares its answers exact, `not estimated` where the method states none. CSV: columns `reference_error_estimate` and `reference_accuracy` of `suite_values.csv`.\n"
    );
    let _ = write!(s, "| microstructure | problem | property | reference |");
    for c in input.contrasts {
        let _ = write!(s, " c = {c} |");
    }
    s.push_str("\n|---|---|---|---|");
    s.push_str(&"---|".repeat(input.contrasts.len()));
    s.push('\n');
    let mut rows: Vec<(&str, &str, crate::core::case::Property, &str)> = Vec::new();
    for e in &refs {
        let key = (
            e.microstructure.as_str(),
            e.problem.as_str(),
            e.property,
            e.method.as_str(),
        );
        if !rows.contains(&key) {
            rows.push(key);
        }
    }
    for (micro, problem, property, method) in rows {
        let _ = write!(
            s,
            "| {micro} | {problem} | {} | {method} |",
            property.name()
        );
        for &c in input.contrasts {
            let found = refs.iter().find(|e| {
                e.microstructure == micro
                    && e.problem == problem
                    && e.property == property
                    && e.method == method
                    && e.contrast == c
            });
            match found {
                Some(e) => {
                    let relative = match e.accuracy.largest() {
                        Some(a) if e.ensemble.mean != 0.0 => {
                            format!(" ({:.1e})", a / e.ensemble.mean.abs())
                        }
                        _ => String::new(),
                    };
                    let _ = write!(
                        s,
                        " {:.6} {}{relative} |",
                        e.ensemble.mean,
                        accuracy_text(&e.accuracy, e.ensemble.n)
                    );
                }
                None => s.push_str(" - |"),
            }
        }
        s.push('\n');
    }
    s.push('\n');
    s
}

/// The Markdown text of the suite's `REPORT.md`.
pub fn render(input: &SuiteReportInput<'_>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# demhom benchmark suite `{}`\n", input.name);
    if !input.description.is_empty() {
        let _ = writeln!(s, "{}\n", input.description.trim());
    }
    let _ = writeln!(
        s,
        "Profile: **{}**. Contrasts: {:?}. {} instances (run folders), {} cases computed and {} reused by this run{}.\n",
        input.profile,
        input.contrasts,
        input.instances,
        input.computed,
        input.reused,
        if input.packing_seeds.is_empty() {
            String::new()
        } else {
            format!("; packing seeds {:?}", input.packing_seeds)
        }
    );
    let _ = writeln!(
        s,
        "Values are normalized by the matrix (the Poisson ratio as is). Over geometry and packing seeds a value is the ensemble mean ± the half-width of its 95 % confidence interval (Student t, n - 1 degrees of freedom); the relative error is mean / reference mean - 1. All values: `suite_values.csv`; per microstructure: `table_<id>.csv`.\n"
    );

    let _ = writeln!(s, "## Band check\n");
    let c = input.check;
    if c.violations.is_empty() {
        let _ = writeln!(
            s,
            "All {} checked values lie in their `{}` bands and no planned value is missing.\n",
            c.checked, c.profile
        );
    } else {
        let _ = writeln!(
            s,
            "{} checked values; {} failing (outside their `{}` band, without a reference value, or missing):\n",
            c.checked,
            c.violations.len(),
            c.profile
        );
        for v in &c.violations {
            let _ = writeln!(s, "- {v}");
        }
        s.push('\n');
    }

    s.push_str(&reference_error_section(input));

    if input.has_cost_figure {
        let _ = writeln!(
            s,
            "## Accuracy against cost\n\nMean |relative error| against the reference versus wall time per case, one curve per method over its resolution ladder (the base settings and every rung, on the microstructures where the ladder ran). Points: `accuracy_cost.csv`.\n\n![accuracy against cost](accuracy_cost.png)\n"
        );
        let _ = writeln!(
            s,
            "| method | problems | settings | seconds per case | mean abs. rel. error | values |\n|---|---|---|---|---|---|"
        );
        for p in input.cost {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.4} | {:.2e} | {} |",
                p.method, p.kind, p.label, p.seconds, p.error, p.entries
            );
        }
        s.push('\n');
    }

    for m in input.microstructures {
        let _ = writeln!(s, "## Microstructure `{}`\n", m.id);
        let _ = writeln!(
            s,
            "{}, {} m, {}{} fraction f = {:.4}{}.\n\n![{}]({})\n",
            m.kind,
            match m.lz {
                Some(lz) => format!("{} x {} x {lz}", m.lx, m.ly),
                None => format!("{} x {}", m.lx, m.ly),
            },
            match (m.fibres, m.lz) {
                (Some(n), Some(_)) => format!("{n} sphere(s), "),
                (Some(n), None) => format!("{n} fibre(s), "),
                (None, _) => "a phase image, ".to_string(),
            },
            if m.lz.is_some() { "volume" } else { "fibre" },
            m.fraction,
            if m.geometry_seeds.is_empty() {
                String::new()
            } else {
                format!(
                    "; geometry seeds {:?} (the figure shows seed {})",
                    m.geometry_seeds, m.geometry_seeds[0]
                )
            },
            m.id,
            m.figure
        );
        let here: Vec<&Entry> = input
            .entries
            .iter()
            .filter(|e| e.microstructure == m.id && e.rung.is_none())
            .collect();
        let mut tables: Vec<(String, crate::core::case::Property)> = Vec::new();
        for e in &here {
            if !tables.iter().any(|t| t.0 == e.problem && t.1 == e.property) {
                tables.push((e.problem.clone(), e.property));
            }
        }
        for (problem, property) in tables {
            let rows: Vec<&&Entry> = here
                .iter()
                .filter(|e| e.problem == problem && e.property == property)
                .collect();
            let reference = rows
                .iter()
                .find_map(|e| e.reference_method.clone())
                .unwrap_or_else(|| "none".to_string());
            let _ = writeln!(
                s,
                "**{} ({problem})**, reference `{reference}`; each cell: value, relative error (the reference's own cell: `ref` and its estimated error).\n",
                property.name()
            );
            let _ = write!(s, "| method |");
            for c in input.contrasts {
                let _ = write!(s, " c = {c} |");
            }
            s.push_str("\n|---|");
            s.push_str(&"---|".repeat(input.contrasts.len()));
            s.push('\n');
            let mut methods: Vec<&str> = Vec::new();
            for e in &rows {
                if !methods.contains(&e.method.as_str()) {
                    methods.push(&e.method);
                }
            }
            for method in methods {
                let label = rows
                    .iter()
                    .find(|e| e.method == method)
                    .map(|e| e.row.clone())
                    .unwrap_or_default();
                let _ = write!(s, "| {method} ({label}) |");
                for &c in input.contrasts {
                    match rows.iter().find(|e| e.method == method && e.contrast == c) {
                        Some(e) => {
                            let err = match e.rel_error() {
                                Some(_) if e.reference_method.as_deref() == Some(method) => {
                                    format!("ref {}", accuracy_text(&e.accuracy, e.ensemble.n))
                                }
                                Some(d) => format!("{:+.2e}", d),
                                None => "-".to_string(),
                            };
                            let _ = write!(s, " {}, {err} |", value_text(e));
                        }
                        None => {
                            let note = input.declined.iter().find(|d| {
                                d.microstructure == m.id
                                    && d.method == method
                                    && d.problem == problem
                                    && d.contrast == c
                            });
                            let _ = write!(s, " {} |", note.map_or("missing", |d| d.note.as_str()));
                        }
                    }
                }
                s.push('\n');
            }
            s.push('\n');
        }
        let ladder: Vec<&Entry> = input
            .entries
            .iter()
            .filter(|e| e.microstructure == m.id && e.rung.is_some())
            .collect();
        if !ladder.is_empty() {
            let mut rungs: Vec<(String, usize)> = Vec::new();
            for e in &ladder {
                let key = (e.method.clone(), e.rung.unwrap_or_default());
                if !rungs.contains(&key) {
                    rungs.push(key);
                }
            }
            let _ = writeln!(
                s,
                "Ladder rungs on this microstructure (largest |relative error| over its values, mean seconds per case):\n\n| method | rung | settings | max abs. rel. error | seconds per case |\n|---|---|---|---|---|"
            );
            for (method, k) in rungs {
                let mine: Vec<&&Entry> = ladder
                    .iter()
                    .filter(|e| e.method == method && e.rung == Some(k))
                    .collect();
                let worst = mine
                    .iter()
                    .filter_map(|e| e.rel_error())
                    .map(f64::abs)
                    .fold(None, |a: Option<f64>, d| Some(a.map_or(d, |a| a.max(d))));
                let seconds = mine.iter().map(|e| e.seconds).sum::<f64>() / mine.len() as f64;
                let _ = writeln!(
                    s,
                    "| {method} | {} | {} | {} | {seconds:.4} |",
                    k + 1,
                    (input.rung_label)(&method, Some(k)),
                    worst
                        .map(|w| format!("{w:.2e}"))
                        .unwrap_or_else(|| "-".into())
                );
            }
            s.push('\n');
        }
    }

    if !input.failed.is_empty() {
        let _ = writeln!(s, "## Failed cases\n");
        for (f, e) in input.failed {
            let _ = writeln!(s, "- `{f}`: {e}");
        }
        s.push('\n');
    }
    s
}
