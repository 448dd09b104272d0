//! The DEM's convergence in the particle count N, at N = 1000 ... 10000 (extended: up to
//! 50000; quick: 300, 1000), several packing seeds each, as mean and 95 % interval over
//! the seeds, with the fitted rate |error| ~ N^-p of the mean:
//! - `dem_periodic`: periodic packings of the run's cell (no walls); the conductivity at
//!   c = 0.01 and 100 against the exact square-array value (Rayleigh multipole solution),
//!   E and G against the periodic FE of the run's records;
//! - `dem_walls`: the plate between walls (the paper's DEM, DEM-style conditions); every
//!   quantity against the FE with the same conditions (the run's `fem` records).

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Problem, Property, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::figure::{series_colour, Axis, Corner, Figure, Layer, Marker, Panel};
use crate::core::statistics::Ensemble;
use crate::core::table::{Entry, Format, Table};
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::packing::PackingBoundary;

/// The contrasts of the study.
const CONTRASTS: [f64; 2] = [0.01, 100.0];

/// The particle counts the extended profile adds to the full profile's.
const EXTENDED_COUNTS: [usize; 2] = [20000, 50000];

fn particle_counts(quick: bool, extended: bool) -> Vec<usize> {
    if quick {
        // The quick profile's own particle count last (its seed-1 row is then the run's
        // DEM record between walls).
        return vec![300, 1000];
    }
    let mut counts = vec![1000, 2000, 5000, 10000];
    if extended {
        counts.extend(EXTENDED_COUNTS);
    }
    counts
}

fn seeds(quick: bool) -> Vec<u64> {
    if quick {
        vec![1, 2]
    } else {
        vec![1, 2, 3, 4]
    }
}

/// What the periodic study's output depends on.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({
        "cell": setup.cell,
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "packing": setup.packing,
        "dem_thermal": setup.dem_thermal,
        "dem_elastic": setup.dem_elastic,
        "particles": particle_counts(quick, setup.extended),
        "reference_fem": super::reference::reference_fem(quick),
        "seeds": seeds(quick),
    })
}

/// What the walled study's output depends on.
pub fn settings_walls(setup: &Setup, quick: bool) -> serde_json::Value {
    let mut value = settings(setup, quick);
    value["boundary"] = serde_json::json!("walls");
    value
}

/// The quantities of the study: (problem, property, contrast, label).
fn quantities() -> Vec<(Problem, Property, f64, String)> {
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    let mut q = Vec::new();
    for (problem, property, name) in [
        (Problem::Thermal, Property::Conductivity, "lambda"),
        (tension, Property::Young, "E"),
        (Problem::Shear, Property::Shear, "G"),
    ] {
        for c in CONTRASTS {
            q.push((problem, property, c, format!("{name} (c = {c})")));
        }
    }
    q
}

/// Least-squares slope of log |error| against log N: the rate p of |error| ~ N^-p
/// (`None` with fewer than two finite points).
fn fitted_rate(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(n, e)| *n > 0.0 && e.abs() > 0.0 && e.is_finite())
        .map(|(n, e)| (n.ln(), e.abs().ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let m = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / m, sy / m);
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| -sxy / sxx)
}

/// Writes `dem_periodic.csv`, the convergence figure and the report section. Runs on
/// the square array (the paper's cell), whose exact conductivity is known.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    run_convergence(input, PackingBoundary::Periodic)
}

/// Writes `dem_walls.csv`, its convergence figure and report section.
pub fn run_walls(input: &StudyInput<'_>) -> Result<StudyOutput> {
    run_convergence(input, PackingBoundary::Walls)
}

/// The names of the study of `boundary`: (file stem, what it converges).
fn names(boundary: PackingBoundary) -> (&'static str, &'static str) {
    match boundary {
        PackingBoundary::Periodic => ("dem_periodic", "periodic DEM"),
        PackingBoundary::Walls => ("dem_walls", "DEM between walls"),
    }
}

/// What the study measured: the DEM value of every (particle count, seed) and quantity,
/// and the reference of each quantity.
struct Measured {
    /// (particle count, seed) of each job.
    jobs: Vec<(usize, u64)>,
    /// values[job][quantity].
    values: Vec<Vec<f64>>,
    /// The reference of each quantity: exact (periodic conductivity) or the conforming
    /// P2 FE with its stated error.
    references: Vec<super::reference::Reference>,
}

impl Measured {
    /// The ensemble over the seeds of quantity `q` at each particle count.
    fn ensembles(&self, counts: &[usize], q: usize) -> Vec<(usize, Ensemble)> {
        counts
            .iter()
            .filter_map(|&n| {
                let sample: Vec<f64> = self
                    .jobs
                    .iter()
                    .zip(&self.values)
                    .filter(|((jn, _), _)| *jn == n)
                    .map(|(_, v)| v[q])
                    .collect();
                Ensemble::of(&sample).map(|e| (n, e))
            })
            .collect()
    }
}

/// Packs, tessellates and solves every (particle count, seed) of the study, and the
/// references: periodic, exact for the conductivity and the periodic conforming P2 FE
/// for the moduli; between walls, the conforming P2 FE with the same conditions.
fn measure(input: &StudyInput<'_>, boundary: PackingBoundary) -> Result<Measured> {
    let setup = input.setup;
    let periodic = boundary == PackingBoundary::Periodic;
    let (_, what) = names(boundary);
    let quantities = quantities();
    let counts = particle_counts(input.quick, setup.extended);
    let mut jobs: Vec<(usize, u64)> = counts
        .iter()
        .flat_map(|&n| seeds(input.quick).into_iter().map(move |s| (n, s)))
        .collect();
    // The largest packings first, so that both cores stay busy to the end.
    jobs.sort_by_key(|&(n, s)| (std::cmp::Reverse(n), s));
    let references = quantities
        .par_iter()
        .map(|&(problem, property, c, _)| {
            if periodic && problem == Problem::Thermal {
                let exact = rayleigh_conductivity(Lattice::Square, setup.cell.fraction(), c)?;
                return Ok(super::reference::Reference {
                    value: exact.tensor[1][1],
                    error_estimate: Some(0.0),
                });
            }
            super::reference::fe_reference(input, &setup.case(problem, c)?, property, periodic)
        })
        .collect::<Result<Vec<_>>>()
        .map_err(|e| Error::numerical(format!("{what}, the FE reference: {e}")))?;
    let values: Vec<Vec<f64>> = jobs
        .par_iter()
        .map(|&(n, seed)| {
            let mut packing = setup.packing.clone();
            packing.particles = n;
            packing.seed = seed;
            packing.boundary = boundary;
            let dem = super::dem_pair::dem_methods(
                setup,
                packing,
                setup.dem_elastic.clone(),
                input.context,
            );
            let cases = quantities
                .iter()
                .map(|&(problem, _, c, _)| setup.case(problem, c))
                .collect::<Result<Vec<_>>>()?;
            let properties: Vec<Property> = quantities.iter().map(|q| q.1).collect();
            dem.values(&cases, &properties)
                .map_err(|e| Error::numerical(format!("{what}, {n} particles, seed {seed}: {e}")))
        })
        .collect::<Result<_>>()?;
    Ok(Measured {
        jobs,
        values,
        references,
    })
}

/// The data file: one line per (particle count, seed, quantity).
fn csv(measured: &Measured) -> String {
    let mut csv = String::from("particles,seed,quantity,contrast,value\n");
    let mut order: Vec<usize> = (0..measured.jobs.len()).collect();
    order.sort_by_key(|&j| measured.jobs[j]);
    let quantities = quantities();
    let mut by_count: Vec<usize> = measured.jobs.iter().map(|j| j.0).collect();
    by_count.sort_unstable();
    by_count.dedup();
    for n in by_count {
        for (q, (_, _, c, label)) in quantities.iter().enumerate() {
            for &j in &order {
                let (jn, seed) = measured.jobs[j];
                if jn == n {
                    let v = measured.values[j][q];
                    let _ = writeln!(csv, "{jn},{seed},{label},{c},{v:.10e}");
                }
            }
        }
    }
    csv
}

/// The convergence study of the DEM with `boundary`: measure, write the data, describe.
fn run_convergence(input: &StudyInput<'_>, boundary: PackingBoundary) -> Result<StudyOutput> {
    let mut out = StudyOutput::default();
    let (name, what) = names(boundary);
    if !input.setup.cell.is_square_array() {
        out.report = format!(
            "## Convergence of the {what}\n\nThe convergence study of the {what} runs on \
             the square array only.\n"
        );
        return Ok(out);
    }
    let measured = measure(input, boundary)?;
    out.write(input, &format!("{name}.csv"), csv(&measured).as_bytes())?;
    describe(input, boundary, &measured, &mut out);
    Ok(out)
}

/// The report section, its table and its figure.
fn describe(
    input: &StudyInput<'_>,
    boundary: PackingBoundary,
    measured: &Measured,
    out: &mut StudyOutput,
) {
    let (name, what) = names(boundary);
    let counts = particle_counts(input.quick, input.setup.extended);
    let seeds = seeds(input.quick).len();
    let largest = counts.last().copied().unwrap_or(0);
    let extended = if input.setup.extended {
        format!("This is the extended profile (up to N = {largest}).")
    } else {
        format!(
            "The default run stops at N = {largest}; `make reproduce-extended` \
             (`demhom reproduce --extended`) adds N = {}.",
            EXTENDED_COUNTS
                .iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let mut report = if boundary == PackingBoundary::Periodic {
        format!(
            "## Periodic DEM: convergence in the particle count\n\n\
             Periodic packings of the cell (no walls), {seeds} seeds per particle count, \
             the conductivity on the periodic Voronoi network and the moduli of the \
             periodic beam lattice (calibrated on its own homogeneous periodic packing). \
             Mean and 95 % interval over the seeds; the error is that of the mean against \
             the exact square array (conductivity) or the periodic conforming P2 FE (E, G; \
             its stated error is the Richardson estimate of its refinement check). {extended} \
             Data: `{name}.csv`.\n\n"
        )
    } else {
        format!(
            "## The DEM between walls: convergence in the particle count\n\n\
             The plate between walls (the DEM of the tables, DEM-style conditions, the \
             lattice calibrated on its homogeneous plate), {seeds} seeds per particle count. \
             Mean and 95 % interval over the seeds; the error is that of the mean against \
             the conforming P2 FE with the same conditions (its stated error is the \
             Richardson estimate of its refinement check). The wall layer (the edge \
             particles' centres carry the wall's displacement or temperature) is of the \
             order of a particle diameter, so its error falls as N^-1/2 at best. \
             {extended} Data: `{name}.csv`.\n\n"
        )
    };
    let mut headers = vec!["quantity".to_string(), "reference".to_string()];
    headers.extend(counts.iter().map(|n| format!("N = {n}")));
    headers.push("rate p".into());
    let mut table = Table::new(name, headers);
    let mut layers = Vec::new();
    let mut all_errors = Vec::new();
    for (q, (_, _, _, label)) in quantities().iter().enumerate() {
        let reference = measured.references[q];
        let mut row = vec![Entry::text(label.clone()), reference_entry(reference)];
        let mut points = Vec::new();
        for (n, e) in measured.ensembles(&counts, q) {
            let ci = e.half_width.unwrap_or(0.0);
            let error = e.mean / reference.value - 1.0;
            points.push((n as f64, error));
            row.push(
                Entry::interval(e.mean, ci, Format::Fixed(5))
                    .with_note(Entry::number(error, Format::SignedPercent(2))),
            );
        }
        row.push(match fitted_rate(&points) {
            Some(p) => Entry::number(p, Format::Fixed(2)),
            None => Entry::text("-"),
        });
        table.push(row);
        let line: Vec<[f64; 2]> = points
            .iter()
            .filter(|(_, e)| e.abs() > 0.0)
            .map(|(n, e)| [*n, e.abs()])
            .collect();
        if !line.is_empty() {
            all_errors.extend(line.iter().map(|p| p[1]));
            let colour = series_colour(q);
            layers.push(Layer::labelled_line(label, line.clone(), colour, 2));
            layers.push(Layer::markers(line, colour, 4, Marker::Dot));
        }
    }
    report.push_str(&out.table(table));
    if !layers.is_empty() {
        let lo = all_errors.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = all_errors.iter().cloned().fold(0.0, f64::max);
        let nmin = *counts.first().unwrap_or(&1) as f64;
        let nmax = *counts.last().unwrap_or(&2) as f64;
        let panel = Panel::chart(
            &format!("{what}: |mean error| against the particle count"),
            Axis::log("particles N", 0.8 * nmin, 1.25 * nmax),
            Axis::log("|relative error of the mean|", 0.5 * lo, 2.0 * hi),
            layers,
            Corner::UpperRight,
        );
        let figure = format!("fig_{name}_convergence.png");
        report.push_str(&format!("\n![]({figure})\n"));
        out.figures
            .push(Figure::new(&figure, 900, 600, vec![panel]));
    }
    out.report = report;
}

/// A reference value with its stated relative error: `1.23456 (± 1.2e-6)`, the exact
/// value alone.
pub fn reference_entry(reference: super::reference::Reference) -> Entry {
    let value = Entry::number(reference.value, Format::Fixed(5));
    match reference.error_estimate {
        Some(e) if e > 0.0 => value.with_note(Entry::Joined(vec![
            Entry::text("±"),
            Entry::number(e / reference.value.abs(), Format::Scientific(1)),
        ])),
        _ => value,
    }
}

#[cfg(test)]
mod tests {
    use super::fitted_rate;

    #[test]
    fn fitted_rate_of_a_power_law() {
        let points: Vec<(f64, f64)> = [1e3, 2e3, 5e3, 1e4]
            .iter()
            .map(|&n: &f64| (n, -3.0 * n.powf(-0.75)))
            .collect();
        assert!((fitted_rate(&points).unwrap() - 0.75).abs() < 1e-12);
        assert_eq!(fitted_rate(&points[..1]), None);
    }
}
