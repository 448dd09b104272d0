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
use crate::core::table::{Entry, Format, Table};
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
        "reference_fem": super::reference::reference_fem(quick),
        "variants": VARIANTS.iter().map(|v| v.name).collect::<Vec<_>>(),
    })
}

/// What the study measured.
struct Measured {
    /// (variant, seed) of each job.
    jobs: Vec<(usize, u64)>,
    /// The packing statistics of each job.
    packings: Vec<PackingStats>,
    /// values[job][quantity][contrast]; NaN where a variant does not answer (thermal
    /// with face sections: the same as with the radii).
    values: Vec<Vec<Vec<f64>>>,
    /// references[boundary][quantity][contrast]: walls (0) and periodic (1).
    references: [Vec<Vec<super::reference::Reference>>; 2],
}

impl Measured {
    /// The ensemble over the seeds of variant `b`, quantity `q`, contrast `k`.
    fn ensemble(&self, b: usize, q: usize, k: usize) -> Option<Ensemble> {
        let sample: Vec<f64> = self
            .jobs
            .iter()
            .zip(&self.values)
            .filter(|((jb, _), v)| *jb == b && !v[q][k].is_nan())
            .map(|(_, v)| v[q][k])
            .collect();
        Ensemble::of(&sample)
    }

    /// The reference of variant `b`'s question.
    fn reference(&self, b: usize, q: usize, k: usize) -> super::reference::Reference {
        let periodic = VARIANTS[b].boundary == PackingBoundary::Periodic;
        self.references[usize::from(periodic)][q][k]
    }

    /// The mean over variant `b`'s seeds of a packing statistic.
    fn packing_mean(&self, b: usize, f: &dyn Fn(&PackingStats) -> f64) -> f64 {
        let xs: Vec<f64> = self
            .jobs
            .iter()
            .zip(&self.packings)
            .filter(|((jb, _), _)| *jb == b)
            .map(|(_, st)| f(st))
            .collect();
        xs.iter().sum::<f64>() / xs.len().max(1) as f64
    }
}

/// The references of every quantity and contrast: between walls the conforming P2 FE
/// with the DEM-style conditions; periodic, the exact square array for the conductivity
/// (when the cell is one) and the periodic conforming P2 FE otherwise.
fn references(
    input: &StudyInput<'_>,
    periodic: bool,
) -> Result<Vec<Vec<super::reference::Reference>>> {
    let setup = input.setup;
    let square = setup.cell.is_square_array();
    quantities()
        .par_iter()
        .map(|&(problem, property)| {
            setup
                .contrasts
                .par_iter()
                .map(|&c| {
                    if periodic && property == Property::Conductivity && square {
                        let exact =
                            rayleigh_conductivity(Lattice::Square, setup.cell.fraction(), c)?;
                        return Ok(super::reference::Reference {
                            value: exact.tensor[1][1],
                            error_estimate: Some(0.0),
                        });
                    }
                    super::reference::fe_reference(
                        input,
                        &setup.case(problem, c)?,
                        property,
                        periodic,
                    )
                })
                .collect()
        })
        .collect()
}

/// Packs and solves every variant and seed, and the references.
fn measure(input: &StudyInput<'_>) -> Result<Measured> {
    let setup = input.setup;
    let seeds = seeds(input.quick);
    let contrasts = &setup.contrasts;
    let jobs: Vec<(usize, u64)> = (0..VARIANTS.len())
        .flat_map(|b| seeds.iter().map(move |&s| (b, s)))
        .collect();
    let outcomes: Vec<Result<(PackingStats, Vec<Vec<f64>>)>> = jobs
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
            let dem = super::dem_pair::dem_methods(setup, packing, elastic_config, input.context);
            // Every answered (quantity, contrast) as one list, solved by problem as sweeps.
            let mut cases = Vec::new();
            let mut properties = Vec::new();
            let mut slots = Vec::new();
            for (q, &(problem, property)) in quantities().iter().enumerate() {
                if problem == Problem::Thermal && section != SectionRule::Radii {
                    continue;
                }
                for (k, &c) in contrasts.iter().enumerate() {
                    cases.push(setup.case(problem, c)?);
                    properties.push(property);
                    slots.push((q, k));
                }
            }
            let solved = dem.values(&cases, &properties)?;
            let mut values = vec![vec![f64::NAN; contrasts.len()]; quantities().len()];
            for ((q, k), v) in slots.into_iter().zip(solved) {
                values[q][k] = v;
            }
            Ok((stats, values))
        })
        .collect();
    let mut values = Vec::with_capacity(jobs.len());
    let mut packings = Vec::with_capacity(jobs.len());
    for (&(b, seed), v) in jobs.iter().zip(outcomes) {
        let (stats, v) =
            v.map_err(|e| Error::numerical(format!("DEM {}, seed {seed}: {e}", VARIANTS[b].name)))?;
        values.push(v);
        packings.push(stats);
    }
    let references = [references(input, false)?, references(input, true)?];
    Ok(Measured {
        jobs,
        packings,
        values,
        references,
    })
}

/// The data file: one line per variant, seed, quantity and contrast answered.
fn csv(measured: &Measured, contrasts: &[f64]) -> String {
    let mut csv = String::from("variant,seed,problem,property,contrast,value\n");
    for (&(b, seed), v) in measured.jobs.iter().zip(&measured.values) {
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
    csv
}

/// Writes `dem_seeds.csv` and the report section.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let mut out = StudyOutput::default();
    let measured = measure(input)?;
    out.write(
        input,
        "dem_seeds.csv",
        csv(&measured, &input.setup.contrasts).as_bytes(),
    )?;
    describe(input, &measured, &mut out);
    Ok(out)
}

/// The report section and its tables.
fn describe(input: &StudyInput<'_>, measured: &Measured, out: &mut StudyOutput) {
    let setup = input.setup;
    let seeds = seeds(input.quick);
    let square = setup.cell.is_square_array();
    let mut report = String::from("## The DEM over packing seeds: walls and periodic cell\n\n");
    let _ = writeln!(
        report,
        "{} packings of {} particles (seeds {:?}) for each variant: between walls (the DEM \
         of the tables, DEM-style conditions) and in the periodic cell (no walls; the \
         lattice calibrated on its own homogeneous periodic packing), the beam sections \
         from the particle radii (eq. 6, the default) or proportional to the shared \
         Voronoi face (`face sections`, elastic only). Mean ± the 95 % half-width over the \
         seeds, and the error of the mean against the reference of the same question: \
         between walls the conforming P2 FE with the DEM-style conditions, in the periodic \
         cell {} and the periodic conforming P2 FE for the moduli (the FE's stated error \
         in parentheses: the Richardson estimate of its refinement check, relative). Data: \
         `dem_seeds.csv`.",
        seeds.len(),
        setup.packing.particles,
        seeds,
        if square {
            "the exact square array for the conductivity"
        } else {
            "the periodic conforming P2 FE for the conductivity"
        }
    );
    for (q, (problem, property)) in quantities().iter().enumerate() {
        let _ = writeln!(report, "\n**{}** ({})\n", property.name(), problem.name());
        let mut table = Table::new(
            &format!("dem_seeds_{}_{}", problem.name(), property.name()),
            [
                "contrast",
                "walls",
                "FE",
                "error",
                "periodic",
                "reference",
                "error",
            ],
        );
        for (k, &c) in setup.contrasts.iter().enumerate() {
            let mut row = vec![Entry::number(c, Format::Plain)];
            for b in 0..TABLED {
                match measured.ensemble(b, q, k) {
                    None => row.extend(["-", "-", "-"].map(Entry::from)),
                    Some(e) => {
                        let r = measured.reference(b, q, k);
                        row.push(Entry::interval(
                            e.mean,
                            e.half_width.unwrap_or(0.0),
                            Format::Fixed(5),
                        ));
                        row.push(super::dem_periodic::reference_entry(r));
                        row.push(Entry::number(
                            e.mean / r.value - 1.0,
                            Format::SignedPercent(2),
                        ));
                    }
                }
            }
            table.push(row);
        }
        report.push_str(&out.table(table));
    }
    report.push_str("\nLargest |error of the mean| over the sweep:\n\n");
    let mut headers = vec!["property".to_string()];
    headers.extend(VARIANTS.iter().map(|v| v.name.to_string()));
    let mut worst_table = Table::new("dem_seeds_worst", headers);
    for (q, (_, property)) in quantities().iter().enumerate() {
        let mut row = vec![Entry::text(property.name())];
        for b in 0..VARIANTS.len() {
            let worst = (0..setup.contrasts.len())
                .filter_map(|k| {
                    let e = measured.ensemble(b, q, k)?;
                    Some((e.mean / measured.reference(b, q, k).value - 1.0).abs())
                })
                .reduce(f64::max);
            row.push(match worst {
                Some(w) => Entry::number(w, Format::Percent(2)),
                None => Entry::text("-"),
            });
        }
        worst_table.push(row);
    }
    report.push_str(&out.table(worst_table));
    // The packings of the variants (the face-section variants share the radii's).
    report.push_str(
        "\nThe packings (means over the seeds; overlaps relative to the smaller radius of \
         the pair; coordination without rattlers):\n\n",
    );
    let mut packings = Table::new(
        "dem_seeds_packings",
        [
            "packing",
            "compacity",
            "coordination",
            "rattlers",
            "largest overlap",
            "mean overlap",
        ],
    );
    for (b, v) in VARIANTS.iter().enumerate() {
        if v.section != SectionRule::Radii {
            continue;
        }
        let largest = measured
            .jobs
            .iter()
            .zip(&measured.packings)
            .filter(|((jb, _), _)| *jb == b)
            .map(|(_, st)| st.max_overlap)
            .fold(0.0, f64::max);
        packings.push(vec![
            Entry::text(v.name),
            Entry::number(
                measured.packing_mean(b, &|st| st.compacity),
                Format::Fixed(4),
            ),
            Entry::number(
                measured.packing_mean(b, &|st| st.coordination_contacts),
                Format::Fixed(3),
            ),
            Entry::number(
                measured.packing_mean(b, &|st| st.rattlers as f64),
                Format::Fixed(1),
            ),
            Entry::number(largest, Format::Scientific(2)),
            Entry::number(
                measured.packing_mean(b, &|st| st.mean_overlap),
                Format::Scientific(2),
            ),
        ]);
    }
    report.push_str(&out.table(packings));
    out.report = report;
}
