//! The packing study: the ECD statistics of the case packing over seeds (`packing.csv`)
//! and the report section.

use std::sync::Arc;

use rayon::prelude::*;

use super::{Setup, StudyInput, StudyOutput};
use crate::core::error::Result;
use crate::stages::packing::{
    pack, stats, Packing, PackingConfig, PackingStats, CSV_HEADER, TOLERANCE_SWEEP,
};
use crate::stages::tessellation::packed_network;

/// One `packing.csv` row for a packing made with `seed`.
fn csv_row(seed: u64, s: &PackingStats) -> String {
    let [low, high] = stats::eigenvalues(&s.fabric);
    format!(
        "{seed},{},{:.6},{:.4},{},{:.6e},{:.5},{:.6e},{:.5},{:.5},{:.5},{:.4},{:.3e},{},{},{:.3}",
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
        s.seconds
    )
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
    let side = setup.cell.square_side("dem")?;
    let packings: Vec<Arc<Packing>> = seeds
        .par_iter()
        .map(|&seed| {
            if seed == setup.packing.seed {
                packed_network(input.context, &setup.packing, side)
                    .map(|shared| Arc::new(shared.0.clone()))
            } else {
                let config = PackingConfig {
                    seed,
                    ..setup.packing.clone()
                };
                pack(&config, side).map(Arc::new)
            }
        })
        .collect::<Result<_>>()?;
    let mut csv = String::from(CSV_HEADER);
    csv.push('\n');
    let mut report = String::from(
        "## Packing (Equivalent Continuous Domain)\n\n\
         Lubachevsky-Stillinger growth then soft-contact DEM compaction to jamming, \
         overlap released by a uniform shrink. Contact: gap below the stated tolerance; \
         rattlers (fewer than 3 contacts, walls included) excluded from the coordination. \
         Targets (paper): compacity 0.85, coordination 4.5, CV 0.3.\n\n\
         | seed | N | compacity | coordination | rattlers | CV | fabric anisotropy | events | DEM steps | s |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (seed, p) in seeds.iter().zip(&packings) {
        let s = &p.stats;
        let [low, high] = stats::eigenvalues(&s.fabric);
        csv.push_str(&csv_row(*seed, s));
        csv.push('\n');
        report.push_str(&format!(
            "| {seed} | {} | {:.4} | {:.3} | {} | {:.4} | {:.3} | {} | {} | {:.2} |\n",
            s.particles,
            s.compacity,
            s.coordination_contacts,
            s.rattlers,
            s.cv,
            (high - low) / high,
            s.events,
            s.dem_steps,
            s.seconds
        ));
    }
    if let Some(p) = packings.first() {
        report.push_str(
            "\nCoordination versus the contact tolerance (first packing; gap below the \
             tolerance times the mean radius counts as a contact):\n\n\
             | tolerance / mean radius | coordination | rattlers |\n|---|---|---|\n",
        );
        for tol in TOLERANCE_SWEEP {
            let s = stats::measure(p.side, &p.centres, &p.radii, tol * p.stats.mean_radius);
            report.push_str(&format!(
                "| {tol} | {:.3} | {} |\n",
                s.coordination_contacts, s.rattlers
            ));
        }
        report.push_str(
            "\nA frictionless jammed packing is isostatic (z = 4 on the load-bearing \
             network, fewer next to the walls): the paper's 4.5 needs either friction, a \
             compressed packing with overlaps, or a loose contact tolerance.\n",
        );
    }
    report.push_str("\nStatistics: `packing.csv`. Packing times: the wall-clock time of each packing, alone or beside others on a shared machine.\n");
    let mut output = StudyOutput {
        report,
        ..StudyOutput::default()
    };
    output.write(input, "packing.csv", csv.as_bytes())?;
    Ok(output)
}
