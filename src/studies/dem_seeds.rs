//! The DEM over packing seeds: the plate between walls (the DEM rows of the tables) and
//! the periodic cell, each at the run's particle count over several packing seeds (full
//! profile 4, quick 2), at every contrast of the run. Per property and boundary: the
//! mean, the 95 % Student t half-width and the error of the mean against the reference
//! of the same question: between walls the FE with the same (DEM-style) conditions, in
//! the periodic cell the exact square array for the conductivity (Rayleigh multipole
//! solution) and the periodic FE for the moduli.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use std::fmt::Write as _;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::case::{Problem, Property, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::statistics::Ensemble;
use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use crate::stages::dem::elastic::SectionRule;
use crate::stages::packing::{Compaction, PackingBoundary, PackingStats};
use crate::stages::tessellation::{packed_network, periodic_network};

fn seeds(quick: bool) -> Vec<u64> {
    if quick {
        vec![1, 2]
    } else {
        vec![1, 2, 3, 4]
    }
}

/// One DEM variant of the study.
struct Variant {
    boundary: PackingBoundary,
    section: SectionRule,
    compaction: Compaction,
    name: &'static str,
}

/// The variants: walls and periodic cell (the first two, tabled per contrast), beam
/// sections from the faces, and the packing compressed past jamming to the target
/// compacity. The section rule changes only the lattice: the face-section variants
/// answer the elastic problems alone.
const VARIANTS: [Variant; 5] = [
    Variant {
        boundary: PackingBoundary::Walls,
        section: SectionRule::Radii,
        compaction: Compaction::OverlapFree,
        name: "walls",
    },
    Variant {
        boundary: PackingBoundary::Periodic,
        section: SectionRule::Radii,
        compaction: Compaction::OverlapFree,
        name: "periodic",
    },
    Variant {
        boundary: PackingBoundary::Walls,
        section: SectionRule::Face,
        compaction: Compaction::OverlapFree,
        name: "walls, face sections",
    },
    Variant {
        boundary: PackingBoundary::Periodic,
        section: SectionRule::Face,
        compaction: Compaction::OverlapFree,
        name: "periodic, face sections",
    },
    Variant {
        boundary: PackingBoundary::Walls,
        section: SectionRule::Radii,
        compaction: Compaction::Jammed,
        name: "walls, jammed packing",
    },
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
        // The walled conduction test reads only the imposed temperatures.
        "temperatures": [
            setup.homogeneous_test.t_bottom,
            setup.homogeneous_test.t_top,
            setup.homogeneous_test.t_initial
        ],
        "seeds": seeds(quick),
        "variants": VARIANTS.iter().map(|v| v.name).collect::<Vec<_>>(),
    })
}

/// Writes `dem_seeds.csv` and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let mut out = StudyOutput::default();
    let seeds = seeds(input.quick);
    let contrasts = &setup.contrasts;
    let square = setup.cell.is_square_array();
    let jobs: Vec<(usize, u64)> = (0..VARIANTS.len())
        .flat_map(|b| seeds.iter().map(move |&s| (b, s)))
        .collect();
    // values[job][quantity][contrast]; NaN where a variant does not answer (thermal with
    // face sections: the same as with the radii).
    let values: Vec<Result<(PackingStats, Vec<Vec<f64>>)>> = jobs
        .par_iter()
        .map(|&(b, seed)| {
            let Variant {
                boundary,
                section,
                compaction,
                ..
            } = VARIANTS[b];
            let mut packing = setup.packing.clone();
            packing.seed = seed;
            packing.boundary = boundary;
            packing.compaction = compaction;
            let mut elastic_config = setup.dem_elastic.clone();
            elastic_config.section = section;
            let stats = match boundary {
                PackingBoundary::Walls => {
                    let side = setup.cell.square_side("dem")?;
                    packed_network(input.context, &packing, side)?
                        .0
                        .stats
                        .clone()
                }
                PackingBoundary::Periodic => {
                    let lengths = [setup.cell.lx(), setup.cell.ly()];
                    periodic_network(input.context, &packing, lengths)?
                        .0
                        .stats
                        .clone()
                }
            };
            let dem = setup.dem_methods(packing, elastic_config, input.context);
            let values = quantities()
                .iter()
                .map(|&(problem, property)| {
                    contrasts
                        .iter()
                        .map(|&c| {
                            if problem == Problem::Thermal && section != SectionRule::Radii {
                                return Ok(f64::NAN);
                            }
                            let case = setup.case(problem, c)?;
                            dem.value(&case, property)
                        })
                        .collect()
                })
                .collect::<Result<Vec<Vec<f64>>>>()?;
            Ok((stats, values))
        })
        .collect();
    let mut per_job = Vec::with_capacity(jobs.len());
    let mut packing_stats = Vec::with_capacity(jobs.len());
    for (&(b, seed), v) in jobs.iter().zip(values) {
        let (stats, v) =
            v.map_err(|e| Error::numerical(format!("DEM {}, seed {seed}: {e}", VARIANTS[b].name)))?;
        per_job.push(v);
        packing_stats.push(stats);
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
                    VARIANTS[b].name,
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
        if VARIANTS[b].boundary == PackingBoundary::Periodic {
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
    for v in &VARIANTS {
        let _ = write!(report, " {} |", v.name);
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
    // The packings of the variants (the face-section variants share the radii's).
    report.push_str(
        "\nThe packings (means over the seeds; overlaps relative to the smaller radius of \
         the pair; coordination without rattlers):\n\n\
         | packing | compacity | coordination | rattlers | largest overlap | mean overlap |\n\
         |---|---|---|---|---|---|\n",
    );
    for (b, v) in VARIANTS.iter().enumerate() {
        if v.section != SectionRule::Radii {
            continue;
        }
        let of = |f: &dyn Fn(&PackingStats) -> f64| {
            let xs: Vec<f64> = jobs
                .iter()
                .zip(&packing_stats)
                .filter(|((jb, _), _)| *jb == b)
                .map(|(_, st)| f(st))
                .collect();
            xs.iter().sum::<f64>() / xs.len().max(1) as f64
        };
        let largest = jobs
            .iter()
            .zip(&packing_stats)
            .filter(|((jb, _), _)| *jb == b)
            .map(|(_, st)| st.max_overlap)
            .fold(0.0, f64::max);
        let _ = writeln!(
            report,
            "| {} | {:.4} | {:.3} | {:.1} | {largest:.2e} | {:.2e} |",
            v.name,
            of(&|st| st.compacity),
            of(&|st| st.coordination_contacts),
            of(&|st| st.rattlers as f64),
            of(&|st| st.mean_overlap)
        );
    }
    out.report = report;
    Ok(out)
}
