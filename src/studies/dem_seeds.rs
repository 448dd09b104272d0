//! The DEM over packing seeds: the plate between walls (the DEM rows of the tables) and
//! the periodic cell, each at the run's particle count over several packing seeds (full
//! profile 4, quick 2), at every contrast of the run. Per property and boundary: the
//! mean, the 95 % Student t half-width and the error of the mean against the reference
//! of the same question: between walls the FE with the same (DEM-style) conditions, in
//! the periodic cell the exact square array for the conductivity (Rayleigh multipole
//! solution) and the periodic FE for the moduli.

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Problem, Property, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::method::Method;
use crate::core::microstructure::Microstructure;
use crate::core::statistics::Ensemble;
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::dem::elastic::DemElastic;
use crate::stages::dem::thermal::DemThermal;
use crate::stages::packing::PackingBoundary;

fn seeds(quick: bool) -> Vec<u64> {
    if quick {
        vec![1, 2]
    } else {
        vec![1, 2, 3, 4]
    }
}

const BOUNDARIES: [(PackingBoundary, &str); 2] = [
    (PackingBoundary::Walls, "walls"),
    (PackingBoundary::Periodic, "periodic"),
];

/// The answered quantities: (problem, property).
fn quantities() -> [(Problem, Property); 4] {
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    [
        (Problem::Thermal, Property::Conductivity),
        (tension, Property::Young),
        (tension, Property::Poisson),
        (Problem::Shear, Property::Shear),
    ]
}

/// What the output depends on.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({
        "cell": setup.cell,
        "matrix": setup.matrix,
        "inclusion_poisson": setup.inclusion_poisson,
        "contrasts": setup.contrasts,
        "packing": setup.packing,
        "dem_thermal": setup.dem_thermal,
        "dem_elastic": setup.dem_elastic,
        "homogeneous_test": setup.homogeneous_test,
        "seeds": seeds(quick),
    })
}

/// Writes `dem_seeds.csv` and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let mut out = StudyOutput::default();
    let seeds = seeds(input.quick);
    let contrasts = &setup.contrasts;
    let square = matches!(
        setup.cell.microstructure,
        Microstructure::Single | Microstructure::SquareArray
    ) && setup.cell.is_square();
    let jobs: Vec<(usize, u64)> = (0..BOUNDARIES.len())
        .flat_map(|b| seeds.iter().map(move |&s| (b, s)))
        .collect();
    // values[job][quantity][contrast]
    let values: Vec<Result<Vec<Vec<f64>>>> = jobs
        .par_iter()
        .map(|&(b, seed)| {
            let mut packing = setup.packing.clone();
            packing.seed = seed;
            packing.boundary = BOUNDARIES[b].0;
            let thermal = DemThermal::new(
                setup.dem_thermal.clone(),
                packing.clone(),
                &setup.homogeneous_test,
            )
            .in_context(input.context);
            let elastic =
                DemElastic::new(packing, setup.dem_elastic.clone()).in_context(input.context);
            quantities()
                .iter()
                .map(|&(problem, property)| {
                    contrasts
                        .iter()
                        .map(|&c| {
                            let case = setup.case(problem, c)?;
                            let answer = match problem {
                                Problem::Thermal => thermal.solve(&case)?,
                                _ => elastic.solve(&case)?,
                            };
                            answer.get(property).ok_or_else(|| {
                                Error::numerical(format!("no {} in the DEM", property.name()))
                            })
                        })
                        .collect()
                })
                .collect()
        })
        .collect();
    let mut per_job = Vec::with_capacity(jobs.len());
    for (&(b, seed), v) in jobs.iter().zip(values) {
        per_job.push(
            v.map_err(|e| Error::numerical(format!("DEM {}, seed {seed}: {e}", BOUNDARIES[b].1)))?,
        );
    }

    let mut csv = String::from("boundary,seed,problem,property,contrast,value\n");
    for (&(b, seed), v) in jobs.iter().zip(&per_job) {
        for (q, (problem, property)) in quantities().iter().enumerate() {
            for (k, c) in contrasts.iter().enumerate() {
                let _ = writeln!(
                    csv,
                    "{},{seed},{},{},{c},{:.10e}",
                    BOUNDARIES[b].1,
                    problem.name(),
                    property.name(),
                    v[q][k]
                );
            }
        }
    }
    out.write(input, "dem_seeds.csv", csv.as_bytes())?;

    // The reference of each boundary's question.
    let reference = |b: usize, problem: Problem, property: Property, c: f64| -> Option<f64> {
        if BOUNDARIES[b].0 == PackingBoundary::Periodic {
            if property == Property::Conductivity && square {
                return rayleigh_conductivity(Lattice::Square, setup.cell.fraction(), c)
                    .ok()
                    .map(|r| r.tensor[1][1]);
            }
            return crate::core::results::find(input.results, "fem-periodic", problem, c)
                .and_then(|r| r.value(property));
        }
        crate::core::results::find(input.results, "fem", problem, c).and_then(|r| r.value(property))
    };

    let mut report = String::from("## The DEM over packing seeds: walls and periodic cell\n\n");
    let _ = writeln!(
        report,
        "{} packings of {} particles (seeds {:?}) for each boundary: between walls (the DEM \
         of the tables, DEM-style conditions) and in the periodic cell (no walls; the \
         lattice calibrated on its own homogeneous periodic packing). Mean +- the 95 % \
         half-width over the seeds, and the error of the mean against the reference of \
         the same question: between walls the FE with the DEM-style conditions (`fem`), \
         in the periodic cell {} and the periodic FE (`fem-periodic`) for the moduli. \
         Data: `dem_seeds.csv`.\n",
        seeds.len(),
        setup.packing.particles,
        seeds,
        if square {
            "the exact square array for the conductivity"
        } else {
            "the periodic FE for the conductivity"
        }
    );
    let mut summary = String::from(
        "\nLargest |error of the mean| over the sweep:\n\n| property | walls | periodic |\n\
         |---|---|---|\n",
    );
    for (q, (problem, property)) in quantities().iter().enumerate() {
        let _ = writeln!(
            report,
            "\n**{}** ({})\n\n| contrast | walls | FE | error | periodic | reference | error |\n\
             |---|---|---|---|---|---|---|",
            property.name(),
            problem.name()
        );
        let mut largest = [None::<f64>; 2];
        for (k, &c) in contrasts.iter().enumerate() {
            let _ = write!(report, "| {c} |");
            for (b, worst) in largest.iter_mut().enumerate() {
                let sample: Vec<f64> = jobs
                    .iter()
                    .zip(&per_job)
                    .filter(|((jb, _), _)| *jb == b)
                    .map(|(_, v)| v[q][k])
                    .collect();
                let Some(e) = Ensemble::of(&sample) else {
                    report.push_str(" - | - | - |");
                    continue;
                };
                let _ = write!(
                    report,
                    " {:.5} ± {:.5} |",
                    e.mean,
                    e.half_width.unwrap_or(0.0)
                );
                match reference(b, *problem, *property, c) {
                    Some(r) => {
                        let error = e.mean / r - 1.0;
                        *worst = Some(worst.map_or(error.abs(), |w: f64| w.max(error.abs())));
                        let _ = write!(report, " {r:.5} | {:+.2} % |", 100.0 * error);
                    }
                    None => report.push_str(" not in this run | - |"),
                }
            }
            report.push('\n');
        }
        let cell = |w: Option<f64>| w.map_or("-".to_string(), |w| format!("{:.2} %", 100.0 * w));
        let _ = writeln!(
            summary,
            "| {} | {} | {} |",
            property.name(),
            cell(largest[0]),
            cell(largest[1])
        );
    }
    report.push_str(&summary);
    out.report = report;
    Ok(out)
}
