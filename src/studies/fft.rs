//! The FFT discretizations side by side on the run's cell: the continuous (Fourier)
//! Green operator with the run's scheme, Willot's rotated finite differences and the
//! staggered grid (both with CG), at N = 128, 256, 512, 1024 (quick: 64, 128).
//!
//! - the thermal value at the contrast 10 against the exact square-array conductivity
//!   (Rayleigh multipole solution), every discretization;
//! - the limits c = 0 and inf, which only the two finite-difference discretizations
//!   take, for conduction, the plane-stress tension test (E*) and the shear test (G*),
//!   with iteration counts and wall times (one case: plans, pixel geometry and solve);
//!   the conductivity against Rayleigh, the moduli by their change from N/2 to N and the
//!   gap between the two discretizations;
//! - the cost of a limit against the Eyre-Milton (Fourier) solve at c = 100 on the
//!   finest grid: time(limit) / time(Eyre-Milton, c = 100), against the bar "at most 3".

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use std::fmt::Write as _;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Problem, Property, TopEdge};
use crate::core::choice::Choice;
use crate::core::error::Result;
use crate::core::method::Method;
use crate::core::table::{Entry, Format, Table};
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::fft::{Discretization, FftConfig, FftMethod, Scheme};

/// The finite contrast of the thermal comparison.
const FINITE: f64 = 10.0;
/// The contrast of the Eyre-Milton cost reference.
const EM_CONTRAST: f64 = 100.0;
/// The limits.
const LIMITS: [f64; 2] = [0.0, f64::INFINITY];
/// The bar on time(limit) / time(Eyre-Milton at c = 100).
const COST_BAR: f64 = 3.0;

const FINITE_DIFFERENCES: [Discretization; 2] =
    [Discretization::Rotated, Discretization::Staggered];

fn resolutions(quick: bool) -> Vec<usize> {
    if quick {
        vec![64, 128]
    } else {
        vec![128, 256, 512, 1024]
    }
}

fn problems() -> [Problem; 3] {
    [
        Problem::Thermal,
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ]
}

/// The value a problem's rows show: lambda*, E* or G* (normalized by the matrix).
fn property(problem: Problem) -> Property {
    problem.properties()[0]
}

/// What the output depends on.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({
        "cell": setup.cell,
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "fft": setup.fft,
        "resolutions": resolutions(quick),
        "limits": ["thermal", "tension-plane", "shear"],
        "eyre_milton_contrast": EM_CONTRAST,
    })
}

/// One solve of the study.
struct Row {
    discretization: Discretization,
    scheme: Scheme,
    n: usize,
    problem: Problem,
    contrast: f64,
    /// lambda*, E* or G*.
    value: f64,
    /// The exact conductivity (thermal rows).
    exact: Option<f64>,
    iterations: Option<usize>,
    /// Wall time of the case (plans, pixel geometry and solve), s.
    seconds: f64,
}

impl Row {
    fn error(&self) -> Option<f64> {
        self.exact.map(|e| self.value / e - 1.0)
    }
}

struct Runner<'a> {
    setup: &'a Setup,
    fraction: f64,
    rows: Vec<Row>,
    failures: Vec<String>,
}

impl Runner<'_> {
    /// Solves one case; a failure (e.g. the run's iteration limit) is listed, not fatal.
    fn solve(
        &mut self,
        discretization: Discretization,
        scheme: Scheme,
        n: usize,
        problem: Problem,
        contrast: f64,
    ) -> Result<()> {
        let config = FftConfig {
            resolution: n,
            discretization,
            scheme,
            ..self.setup.fft.clone()
        };
        let method = FftMethod::new(config);
        let case = self.setup.case(problem, contrast)?;
        let start = std::time::Instant::now();
        let answer = match method.solve(&case) {
            Ok(a) => a,
            Err(e) => {
                self.failures.push(format!(
                    "{} ({}) {} at N = {n}, c = {contrast}: {e}",
                    discretization.choice_name(),
                    scheme.choice_name(),
                    problem.name()
                ));
                return Ok(());
            }
        };
        let seconds = start.elapsed().as_secs_f64();
        let exact = (problem == Problem::Thermal)
            .then(|| rayleigh_conductivity(Lattice::Square, self.fraction, contrast).ok())
            .flatten()
            .map(|s| s.conductivity());
        self.rows.push(Row {
            discretization,
            scheme,
            n,
            problem,
            contrast,
            value: answer.get(property(problem)).unwrap_or(f64::NAN),
            exact,
            iterations: answer.info.iterations,
            seconds,
        });
        Ok(())
    }

    fn find(
        &self,
        discretization: Discretization,
        n: usize,
        problem: Problem,
        contrast: f64,
    ) -> Option<&Row> {
        self.rows.iter().find(|r| {
            r.discretization == discretization
                && r.n == n
                && r.problem == problem
                && r.contrast == contrast
        })
    }
}

fn iterations(r: &Row) -> String {
    r.iterations.map_or("-".into(), |i| i.to_string())
}

/// Writes `fft_discretizations.csv` and the report section. Only for the square array
/// (the paper's cell), whose exact value is known; other cells get a note.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let mut out = StudyOutput::default();
    if !setup.cell.is_square_array() {
        out.report = "## FFT discretizations\n\nThe discretization comparison runs on the \
                      square array only.\n"
            .into();
        return Ok(out);
    }
    let ns = resolutions(input.quick);
    let finest = *ns.last().expect("at least one resolution");
    let mut runner = Runner {
        setup,
        fraction: setup.cell.fraction(),
        rows: Vec::new(),
        failures: Vec::new(),
    };
    for &n in &ns {
        runner.solve(
            Discretization::Fourier,
            setup.fft.scheme,
            n,
            Problem::Thermal,
            FINITE,
        )?;
        for d in FINITE_DIFFERENCES {
            runner.solve(d, Scheme::Cg, n, Problem::Thermal, FINITE)?;
            for problem in problems() {
                for c in LIMITS {
                    runner.solve(d, Scheme::Cg, n, problem, c)?;
                }
            }
        }
    }
    // The cost reference: Eyre-Milton, Fourier, c = 100 on the finest grid. Its rows are
    // kept apart from the thermal table (another scheme, another contrast).
    let mut reference = Runner {
        setup,
        fraction: runner.fraction,
        rows: Vec::new(),
        failures: Vec::new(),
    };
    for problem in problems() {
        reference.solve(
            Discretization::Fourier,
            Scheme::EyreMilton,
            finest,
            problem,
            EM_CONTRAST,
        )?;
    }

    let mut csv = String::from(
        "discretization,scheme,resolution,problem,contrast,property,value,exact,relative_error,iterations,seconds\n",
    );
    for r in runner.rows.iter().chain(&reference.rows) {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.10},{},{},{},{:.3}",
            r.discretization.choice_name(),
            r.scheme.choice_name(),
            r.n,
            r.problem.name(),
            r.contrast,
            property(r.problem).name(),
            r.value,
            r.exact.map_or(String::new(), |e| format!("{e:.10}")),
            r.error().map_or(String::new(), |e| format!("{e:.4e}")),
            r.iterations.map_or(String::new(), |i| i.to_string()),
            r.seconds
        );
    }
    out.write(input, "fft_discretizations.csv", csv.as_bytes())?;

    let mut md = String::from(
        "## FFT discretizations: Fourier, rotated, staggered\n\nThermal value of the cell by each FFT discretization (centre pixels; `fourier` \
         with the run's scheme, `rotated` and `staggered` with CG) against the exact \
         square-array conductivity (Rayleigh multipole solution); the Fourier \
         discretization does not take contrast 0 or inf. Relative error (iterations):\n\n",
    );
    let mut errors = Table::new(
        "fft_discretizations_errors",
        ["contrast", "N", "fourier", "rotated", "staggered"],
    );
    for contrast in [FINITE, LIMITS[0], LIMITS[1]] {
        for &n in &ns {
            let cell = |d: Discretization| {
                runner
                    .find(d, n, Problem::Thermal, contrast)
                    .map_or(Entry::text("-"), |r| {
                        let err = r.error().unwrap_or(f64::NAN);
                        Entry::number(err, Format::SignedScientific(2))
                            .with_note(Entry::text(iterations(r)))
                    })
            };
            errors.push(vec![
                Entry::number(contrast, Format::Plain),
                Entry::number(n as f64, Format::Plain),
                cell(Discretization::Fourier),
                cell(Discretization::Rotated),
                cell(Discretization::Staggered),
            ]);
        }
    }
    md.push_str(&out.table(errors));

    let _ = writeln!(
        md,
        "\n### The limits c = 0 and inf: conduction and plane-stress elasticity\n\n\
         Rotated and staggered discretizations (CG, centre pixels): the normalized value \
         (lambda*, E* of the tension test, G* of the shear test) with its iterations and \
         wall time of the case (plans, pixel geometry and solve; a machine shared with \
         other jobs), its relative change from N/2 to N, and the gap rotated / staggered - 1. \
         The conductivity's error against Rayleigh is in the table above.\n"
    );
    let mut limits = Table::new(
        "fft_discretizations_limits",
        [
            "problem",
            "c",
            "N",
            "rotated (iterations, s)",
            "staggered (iterations, s)",
            "rotated change from N/2",
            "staggered change from N/2",
            "rotated / staggered - 1",
        ],
    );
    for problem in problems() {
        for c in LIMITS {
            for (k, &n) in ns.iter().enumerate() {
                let here = |d| runner.find(d, n, problem, c);
                let cell =
                    |d| {
                        here(d).map_or(Entry::text("-"), |r: &Row| {
                            Entry::number(r.value, Format::Fixed(5)).with_note(Entry::text(
                                format!("{}, {:.2} s", iterations(r), r.seconds),
                            ))
                        })
                    };
                let change = |d| {
                    let coarse = k
                        .checked_sub(1)
                        .and_then(|j| runner.find(d, ns[j], problem, c));
                    match (here(d), coarse) {
                        (Some(a), Some(b)) => {
                            Entry::number(a.value / b.value - 1.0, Format::SignedScientific(2))
                        }
                        _ => Entry::text("-"),
                    }
                };
                let gap = match (
                    here(Discretization::Rotated),
                    here(Discretization::Staggered),
                ) {
                    (Some(a), Some(b)) => {
                        Entry::number(a.value / b.value - 1.0, Format::SignedScientific(2))
                    }
                    _ => Entry::text("-"),
                };
                limits.push(vec![
                    Entry::text(problem.name()),
                    Entry::number(c, Format::Plain),
                    Entry::number(n as f64, Format::Plain),
                    cell(Discretization::Rotated),
                    cell(Discretization::Staggered),
                    change(Discretization::Rotated),
                    change(Discretization::Staggered),
                    gap,
                ]);
            }
        }
    }
    md.push_str(&out.table(limits));

    let _ = writeln!(
        md,
        "\n### Cost of a limit against Eyre-Milton at c = {EM_CONTRAST}, N = {finest}\n\n\
         The Fourier discretization with the Eyre-Milton scheme at c = {EM_CONTRAST} \
         (iterations, wall time of the case) and, for each limit, \
         time(limit) / time(Eyre-Milton); the bar is at most {COST_BAR}.\n"
    );
    let mut cost = Table::new(
        "fft_discretizations_cost",
        [
            "problem".to_string(),
            format!("Eyre-Milton c = {EM_CONTRAST} (iterations, s)"),
            "rotated c = 0".into(),
            "rotated c = inf".into(),
            "staggered c = 0".into(),
            "staggered c = inf".into(),
        ],
    );
    let (mut met, mut compared) = (0, 0);
    for problem in problems() {
        let em = reference.find(Discretization::Fourier, finest, problem, EM_CONTRAST);
        let mut line = vec![
            Entry::text(problem.name()),
            em.map_or(Entry::text("-"), |r| {
                Entry::text(iterations(r))
                    .with_note(Entry::number(r.seconds, Format::Fixed(2)).unit("s"))
            }),
        ];
        for d in FINITE_DIFFERENCES {
            for c in LIMITS {
                let cell = match (em, runner.find(d, finest, problem, c)) {
                    (Some(e), Some(r)) if e.seconds > 0.0 => {
                        let ratio = r.seconds / e.seconds;
                        compared += 1;
                        if ratio <= COST_BAR {
                            met += 1;
                        }
                        Entry::number(ratio, Format::Fixed(2)).with_note(Entry::text(
                            if ratio <= COST_BAR { "within" } else { "over" },
                        ))
                    }
                    _ => Entry::text("-"),
                };
                line.push(cell);
            }
        }
        cost.push(line);
    }
    md.push_str(&out.table(cost));
    let _ = writeln!(
        md,
        "\n{met} of {compared} limit solves at N = {finest} take at most {COST_BAR} times the \
         Eyre-Milton solve at c = {EM_CONTRAST}."
    );
    for f in runner.failures.iter().chain(&reference.failures) {
        let _ = writeln!(md, "\nNot solved: {f}.");
    }
    let _ = writeln!(md, "\nData: `fft_discretizations.csv`.");
    out.report = md;
    Ok(out)
}
