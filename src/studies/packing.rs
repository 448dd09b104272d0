//! The packing study: the ECD statistics of the case packing over seeds (`packing.csv`)
//! and the report section.

/// This file, whose code fingerprint keys the study's stored record.
pub const SOURCE: &str = file!();

use crate::core::table::{Entry, Format, Table};
use std::sync::Arc;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::error::Result;
use crate::stages::packing::{
    pack, pack_periodic, stats, Domain, PackingBoundary, PackingConfig, PackingStats, CSV_HEADER,
    TOLERANCE_SWEEP,
};
use crate::stages::tessellation::packed_network;

/// One `packing.csv` row for a packing made with `seed`.
fn csv_row(seed: u64, s: &PackingStats) -> String {
    let [low, high] = stats::eigenvalues(&s.fabric);
    format!(
        "{seed},{},{:.6},{:.4},{},{:.6e},{:.5},{:.6e},{:.5},{:.5},{:.5},{:.4},{:.3e},{},{},{:.3},{:.3e}",
        s.particles,
        s.compacity,
        s.coordination_contacts,
        s.rattlers,
        s.contact_tolerance,
        s.cv,
        s.mean_radius,
        s.fabric[0][0],
        s.fabric[0][1],
        s.fabric[1][1],
        (high - low) / high,
        s.max_overlap,
        s.events,
        s.dem_steps,
        s.seconds,
        s.mean_overlap
    )
}

/// A packing of the study: its box (m), centres, radii and statistics.
struct Sample {
    domain: Domain,
    centres: Vec<[f64; 2]>,
    radii: Vec<f64>,
    stats: PackingStats,
}

/// What the study depends on: the packing settings, the cell side and the profile.
pub fn settings(setup: &Setup, quick: bool) -> serde_json::Value {
    serde_json::json!({ "packing": setup.packing, "side": setup.cell.lx(), "quick": quick })
}

/// Writes `packing.csv` (the ECD statistics of the packing of the configured settings,
/// one row per seed: the configured seed, plus two more in the full profile, packed in
/// parallel) and a report section. The configured seed's packing is the run's.
pub fn run(input: &StudyInput<'_>) -> Result<StudyOutput> {
    let setup = input.setup;
    let seeds: Vec<u64> = if input.quick {
        vec![setup.packing.seed]
    } else {
        (0..3).map(|k| setup.packing.seed + k).collect()
    };
    let periodic = setup.packing.boundary == PackingBoundary::Periodic;
    let samples: Vec<Arc<Sample>> = seeds
        .par_iter()
        .map(|&seed| {
            let config = PackingConfig {
                seed,
                ..setup.packing.clone()
            };
            if periodic {
                // The periodic cell of the case, no walls.
                let lengths = [setup.cell.lx(), setup.cell.ly()];
                let p = pack_periodic(&config, lengths)?;
                return Ok(Arc::new(Sample {
                    domain: Domain {
                        lengths,
                        periodic: true,
                    },
                    centres: p.centres,
                    radii: p.radii,
                    stats: p.stats,
                }));
            }
            let side = setup.cell.square_side("dem")?;
            let p = if seed == setup.packing.seed {
                packed_network(input.context, &setup.packing, side)?
                    .0
                    .clone()
            } else {
                pack(&config, side)?
            };
            Ok(Arc::new(Sample {
                domain: Domain::walls(side),
                centres: p.centres,
                radii: p.radii,
                stats: p.stats,
            }))
        })
        .collect::<Result<_>>()?;
    let mut csv = String::from(CSV_HEADER);
    csv.push('\n');
    let boundary = if periodic {
        "a periodic cell (no walls, nearest periodic copies)"
    } else {
        "the square between walls"
    };
    let last = match setup.packing.compaction {
        crate::stages::packing::Compaction::OverlapFree => {
            "overlap released by a uniform shrink".to_string()
        }
        crate::stages::packing::Compaction::Jammed => format!(
            "then compressed past jamming to the target compacity {} and relaxed, \
             leaving small overlaps",
            setup.packing.target_compacity
        ),
    };
    let mut report = format!(
        "## Packing (Equivalent Continuous Domain)\n\n\
         Lubachevsky-Stillinger growth then soft-contact DEM compaction to jamming in \
         {boundary}, {last}. Contact: gap below the stated tolerance; \
         rattlers (fewer than 3 contacts, walls included) excluded from the coordination. \
         Overlaps relative to the smaller radius of the pair. \
         Targets (paper): compacity 0.85, coordination 4.5, CV 0.3.\n\n",
    );
    let mut output = StudyOutput::default();
    let mut table = Table::new(
        "packing_seeds",
        [
            "seed",
            "N",
            "compacity",
            "coordination",
            "rattlers",
            "CV",
            "fabric anisotropy",
            "max overlap",
            "mean overlap",
            "events",
            "DEM steps",
            "s",
        ],
    );
    for (seed, p) in seeds.iter().zip(&samples) {
        let s = &p.stats;
        let [low, high] = stats::eigenvalues(&s.fabric);
        csv.push_str(&csv_row(*seed, s));
        csv.push('\n');
        let count = |n: f64| Entry::number(n, Format::Plain);
        table.push(vec![
            count(*seed as f64),
            count(s.particles as f64),
            Entry::number(s.compacity, Format::Fixed(4)),
            Entry::number(s.coordination_contacts, Format::Fixed(3)),
            count(s.rattlers as f64),
            Entry::number(s.cv, Format::Fixed(4)),
            Entry::number((high - low) / high, Format::Fixed(3)),
            Entry::number(s.max_overlap, Format::Scientific(2)),
            Entry::number(s.mean_overlap, Format::Scientific(2)),
            count(s.events as f64),
            count(s.dem_steps as f64),
            Entry::number(s.seconds, Format::Fixed(2)),
        ]);
    }
    report.push_str(&output.table(table));
    if let Some(p) = samples.first() {
        report.push_str(
            "\nCoordination versus the contact tolerance (first packing; gap below the \
             tolerance times the mean radius counts as a contact):\n\n",
        );
        let mut sweep = Table::new(
            "packing_tolerance",
            ["tolerance / mean radius", "coordination", "rattlers"],
        );
        for tol in TOLERANCE_SWEEP {
            let s = stats::measure_in(&p.domain, &p.centres, &p.radii, tol * p.stats.mean_radius);
            sweep.push(vec![
                Entry::number(tol, Format::Plain),
                Entry::number(s.coordination_contacts, Format::Fixed(3)),
                Entry::number(s.rattlers as f64, Format::Plain),
            ]);
        }
        report.push_str(&output.table(sweep));
        report.push_str(
            "\nA frictionless jammed packing is isostatic (z = 4 on the load-bearing \
             network, fewer next to the walls): the paper's 4.5 needs either friction, a \
             compressed packing with overlaps, or a loose contact tolerance.\n",
        );
    }
    report.push_str("\nStatistics: `packing.csv`. Packing times: the wall-clock time of each packing, alone or beside others on a shared machine.\n");
    output.report = report;
    output.write(input, "packing.csv", csv.as_bytes())?;
    Ok(output)
}
