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
use crate::stages::dem::elastic::{DemElastic, SectionRule};
use crate::stages::dem::thermal::DemThermal;
use crate::stages::packing::PackingBoundary;

fn seeds(quick: bool) -> Vec<u64> {
    if quick {
        vec![1, 2]
    } else {
        vec![1, 2, 3, 4]
    }
}

/// The DEM variants: boundary, beam section rule, name. The section rule changes only
/// the lattice: the face-section variants answer the elastic problems alone.
const VARIANTS: [(PackingBoundary, SectionRule, &str); 4] = [
    (PackingBoundary::Walls, SectionRule::Radii, "walls"),
    (PackingBoundary::Periodic, SectionRule::Radii, "periodic"),
    (
        PackingBoundary::Walls,
        SectionRule::Face,
        "walls, face sections",
    ),
    (
        PackingBoundary::Periodic,
        SectionRule::Face,
        "periodic, face sections",
    ),
];

/// The variants shown in the per-property tables (the others in the summary only).
const TABLED: usize = 2;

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
    let jobs: Vec<(usize, u64)> = (0..VARIANTS.len())
        .flat_map(|b| seeds.iter().map(move |&s| (b, s)))
        .collect();
    // values[job][quantity][contrast]; NaN where a variant does not answer (thermal with
    // face sections: the same as with the radii).
    let values: Vec<Result<Vec<Vec<f64>>>> = jobs
        .par_iter()
        .map(|&(b, seed)| {
            let (boundary, section, _) = VARIANTS[b];
            let mut packing = setup.packing.clone();
            packing.seed = seed;
            packing.boundary = boundary;
            let thermal = DemThermal::new(
                setup.dem_thermal.clone(),
                packing.clone(),
                &setup.homogeneous_test,
            )
            .in_context(input.context);
            let mut elastic_config = setup.dem_elastic.clone();
            elastic_config.section = section;
            let elastic = DemElastic::new(packing, elastic_config).in_context(input.context);
            quantities()
                .iter()
                .map(|&(problem, property)| {
                    contrasts
                        .iter()
                        .map(|&c| {
                            if problem == Problem::Thermal && section != SectionRule::Radii {
                                return Ok(f64::NAN);
                            }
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
            v.map_err(|e| Error::numerical(format!("DEM {}, seed {seed}: {e}", VARIANTS[b].2)))?,
        );
    }

    let mut csv = String::from("variant,seed,problem,property,contrast,value\n");
    for (&(b, seed), v) in jobs.iter().zip(&per_job) {
        for (q, (problem, property)) in quantities().iter().enumerate() {
            for (k, c) in contrasts.iter().enumerate() {
                if v[q][k].is_nan() {
                    continue;
                }
                let _ = writeln!(
                    csv,
                    "{},{seed},{},{},{c},{:.10e}",
                    VARIANTS[b].2,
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
        if VARIANTS[b].0 == PackingBoundary::Periodic {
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
        "{} packings of {} particles (seeds {:?}) for each variant: between walls (the DEM \
         of the tables, DEM-style conditions) and in the periodic cell (no walls; the \
         lattice calibrated on its own homogeneous periodic packing), the beam sections \
         from the particle radii (eq. 6, the default) or proportional to the shared \
         Voronoi face (`face sections`, elastic only). Mean ± the 95 % half-width over the \
         seeds, and the error of the mean against the reference of the same question: \
         between walls the FE with the DEM-style conditions (`fem`), in the periodic cell \
         {} and the periodic FE (`fem-periodic`) for the moduli. Data: `dem_seeds.csv`.",
        seeds.len(),
        setup.packing.particles,
        seeds,
        if square {
            "the exact square array for the conductivity"
        } else {
            "the periodic FE for the conductivity"
        }
    );
    // worst[quantity][variant]: the largest |error of the mean| over the sweep.
    let mut worst = vec![[None::<f64>; VARIANTS.len()]; quantities().len()];
    for (q, (problem, property)) in quantities().iter().enumerate() {
        let _ = writeln!(
            report,
            "\n**{}** ({})\n\n| contrast | walls | FE | error | periodic | reference | error |\n\
             |---|---|---|---|---|---|---|",
            property.name(),
            problem.name()
        );
        for (k, &c) in contrasts.iter().enumerate() {
            let mut row = format!("| {c} |");
            for (b, worst) in worst[q].iter_mut().enumerate() {
                let sample: Vec<f64> = jobs
                    .iter()
                    .zip(&per_job)
                    .filter(|((jb, _), v)| *jb == b && !v[q][k].is_nan())
                    .map(|(_, v)| v[q][k])
                    .collect();
                let ensemble = Ensemble::of(&sample);
                let reference = reference(b, *problem, *property, c);
                if let (Some(e), Some(r)) = (ensemble, reference) {
                    let error = (e.mean / r - 1.0).abs();
                    *worst = Some(worst.map_or(error, |w: f64| w.max(error)));
                }
                if b >= TABLED {
                    continue;
                }
                match (ensemble, reference) {
                    (None, _) => row.push_str(" - | - | - |"),
                    (Some(e), r) => {
                        let _ =
                            write!(row, " {:.5} ± {:.5} |", e.mean, e.half_width.unwrap_or(0.0));
                        match r {
                            Some(r) => {
                                let _ =
                                    write!(row, " {r:.5} | {:+.2} % |", 100.0 * (e.mean / r - 1.0));
                            }
                            None => row.push_str(" not in this run | - |"),
                        }
                    }
                }
            }
            let _ = writeln!(report, "{row}");
        }
    }
    report.push_str("\nLargest |error of the mean| over the sweep:\n\n| property |");
    for (_, _, name) in VARIANTS {
        let _ = write!(report, " {name} |");
    }
    report.push_str("\n|---|");
    for _ in VARIANTS {
        report.push_str("---|");
    }
    report.push('\n');
    for (q, (_, property)) in quantities().iter().enumerate() {
        let _ = write!(report, "| {} |", property.name());
        for w in &worst[q] {
            match w {
                Some(w) => {
                    let _ = write!(report, " {:.2} % |", 100.0 * w);
                }
                None => report.push_str(" - |"),
            }
        }
        report.push('\n');
    }
    out.report = report;
    Ok(out)
}
