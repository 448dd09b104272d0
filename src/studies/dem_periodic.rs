//! The DEM's convergence in the particle count N, at N = 1000 ... 50000 (quick: 300,
//! 1000), several packing seeds each, as mean and 95 % interval over the seeds, with the
//! fitted rate |error| ~ N^-p of the mean:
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
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::packing::PackingBoundary;

/// The contrasts of the study.
const CONTRASTS: [f64; 2] = [0.01, 100.0];

fn particle_counts(quick: bool) -> Vec<usize> {
    if quick {
        // The quick profile's own particle count last (its seed-1 row is then the run's
        // DEM record between walls).
        vec![300, 1000]
    } else {
        vec![1000, 2000, 5000, 10000, 20000, 50000]
    }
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
        "particles": particle_counts(quick),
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

/// The convergence study of the DEM with `boundary`.
fn run_convergence(input: &StudyInput<'_>, boundary: PackingBoundary) -> Result<StudyOutput> {
    let setup = input.setup;
    let mut out = StudyOutput::default();
    let periodic = boundary == PackingBoundary::Periodic;
    let (name, what) = if periodic {
        ("dem_periodic", "periodic DEM")
    } else {
        ("dem_walls", "DEM between walls")
    };
    if !setup.cell.is_square_array() {
        out.report = format!(
            "## Convergence of the {what}\n\nThe convergence study of the {what} runs on \
             the square array only.\n"
        );
        return Ok(out);
    }
    let fraction = setup.cell.fraction();
    let quantities = quantities();
    // References, periodic: exact for the conductivity, the periodic FE records for the
    // moduli; between walls: the FE records with the same conditions.
    let reference = |problem: Problem, property: Property, c: f64| -> Option<f64> {
        match (periodic, problem) {
            (true, Problem::Thermal) => rayleigh_conductivity(Lattice::Square, fraction, c)
                .ok()
                .map(|r| r.tensor[1][1]),
            (true, _) => crate::core::results::find(input.results, "fem-periodic", problem, c)
                .and_then(|r| r.value(property)),
            (false, _) => crate::core::results::find(input.results, "fem", problem, c)
                .and_then(|r| r.value(property)),
        }
    };
    let jobs: Vec<(usize, u64)> = particle_counts(input.quick)
        .into_iter()
        .flat_map(|n| seeds(input.quick).into_iter().map(move |s| (n, s)))
        .collect();
    // values[job][quantity]
    let values: Vec<Result<Vec<f64>>> = jobs
        .par_iter()
        .map(|&(n, seed)| {
            let mut packing = setup.packing.clone();
            packing.particles = n;
            packing.seed = seed;
            packing.boundary = boundary;
            let dem = setup.dem_methods(packing, setup.dem_elastic.clone(), input.context);
            quantities
                .iter()
                .map(|&(problem, property, c, _)| dem.value(&setup.case(problem, c)?, property))
                .collect()
        })
        .collect();

    let mut csv = String::from("particles,seed,quantity,contrast,value\n");
    let mut table: Vec<Vec<(usize, Ensemble)>> = vec![Vec::new(); quantities.len()];
    for n in particle_counts(input.quick) {
        for (q, (_, _, c, label)) in quantities.iter().enumerate() {
            let mut sample = Vec::new();
            for (job, &(jn, seed)) in jobs.iter().enumerate() {
                if jn != n {
                    continue;
                }
                let v = match &values[job] {
                    Ok(v) => v[q],
                    Err(e) => {
                        return Err(Error::numerical(format!(
                            "{what}, {jn} particles, seed {seed}: {e}"
                        )))
                    }
                };
                let _ = writeln!(csv, "{jn},{seed},{label},{c},{v:.10e}");
                sample.push(v);
            }
            if let Some(e) = Ensemble::of(&sample) {
                table[q].push((n, e));
            }
        }
    }
    out.write(input, &format!("{name}.csv"), csv.as_bytes())?;

    let mut report = if periodic {
        format!(
            "## Periodic DEM: convergence in the particle count\n\n\
             Periodic packings of the cell (no walls), {} seeds per particle count, the \
             conductivity on the periodic Voronoi network and the moduli of the periodic \
             beam lattice (calibrated on its own homogeneous periodic packing). Mean and \
             95 % interval over the seeds; the error is that of the mean against the exact \
             square array (conductivity) or the periodic FE of this run (E, G). Data: \
             `{name}.csv`.\n\n",
            seeds(input.quick).len()
        )
    } else {
        format!(
            "## The DEM between walls: convergence in the particle count\n\n\
             The plate between walls (the DEM of the tables, DEM-style conditions, the \
             lattice calibrated on its homogeneous plate), {} seeds per particle count. \
             Mean and 95 % interval over the seeds; the error is that of the mean against \
             the FE of this run with the same conditions (`fem`). The wall layer (the edge \
             particles' centres carry the wall's displacement or temperature) is of the \
             order of a particle diameter, so its error falls as N^-1/2 at best. Data: \
             `{name}.csv`.\n\n",
            seeds(input.quick).len()
        )
    };
    report.push_str("| quantity | reference |");
    let counts = particle_counts(input.quick);
    for n in &counts {
        let _ = write!(report, " N = {n} |");
    }
    report.push_str(" rate p |\n|---|---|");
    for _ in &counts {
        report.push_str("---|");
    }
    report.push_str("---|\n");
    let mut layers = Vec::new();
    let mut all_errors = Vec::new();
    for (q, (problem, property, c, label)) in quantities.iter().enumerate() {
        let reference = reference(*problem, *property, *c);
        let _ = write!(
            report,
            "| {label} | {} |",
            reference.map_or("not in this run".into(), |r| format!("{r:.5}"))
        );
        let mut points = Vec::new();
        for (n, e) in &table[q] {
            let ci = e.half_width.unwrap_or(0.0);
            match reference {
                Some(r) => {
                    let error = e.mean / r - 1.0;
                    points.push((*n as f64, error));
                    let _ = write!(
                        report,
                        " {:.5} ± {:.5} ({:+.2} %) |",
                        e.mean,
                        ci,
                        100.0 * error
                    );
                }
                None => {
                    let _ = write!(report, " {:.5} ± {:.5} |", e.mean, ci);
                }
            }
        }
        let rate = fitted_rate(&points);
        let _ = writeln!(
            report,
            " {} |",
            rate.map_or("-".into(), |p| format!("{p:.2}"))
        );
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
    Ok(out)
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
