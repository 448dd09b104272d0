//! Granular packing of polydisperse disks in the square between walls ([`pack`]) or in a
//! periodic rectangle ([`pack_periodic`]): Lubachevsky-Stillinger event-driven growth,
//! then soft-contact DEM compaction (the paper's "Equivalent Continuous Domain", section
//! "Numerical model").
//!
//! Pipeline: radii from a Gaussian truncated at +-2 parent sigmas, the parent sigma
//! chosen so that the truncated law has mean 1 and the requested CV ([`radii`], portable
//! seeded ChaCha20 generator); random sequential addition at compacity 0.4; event-driven
//! hard-disk growth with hard walls or periodic images, cell grid and an indexed event
//! queue, stopped when the reduced pressure Z = PA/(NkT) exceeds 1e5 ([`events`], the
//! engine the random fibre cells also grow with); pressure-controlled soft-contact DEM
//! (linear springs, dashpots, velocity Verlet, growing radii) until jammed ([`dem`]);
//! then either the overlap release by one uniform shrink of all radii (no overlap left,
//! `max_overlap` 0 to rounding: `compaction = "overlap-free"`, the default) or the
//! compression of the jammed packing to `target_compacity` with small overlaps
//! (`compaction = "jammed"`); statistics ([`stats`]).
//!
//! A frictionless jammed packing is isostatic: z = 2 d = 4 on its load-bearing network,
//! slightly less here because wall disks lean on the walls (wall contacts are not counted
//! in z), so the paper's contact coordination 4.5 needs friction, a compressed packing
//! with finite overlaps, or a loose contact tolerance. The jammed compaction to 0.85
//! gives about 4.2 (N = 1000 to 5000). The packing study measures the compacity,
//! coordination and overlaps over seeds and tabulates z against the tolerance.
//!
//! Cost: the event-driven stage dominates (about 97 % of a 5000-disk packing); about
//! 750 events per disk, spread evenly over the velocity-rescaling windows while Z climbs
//! from 1 to 1e5, so half of them are spent above Z = 1e3 (the last 0.15 % of
//! compacity), which the contact statistics need: stopped at Z = 1e3 the DEM finishes
//! at the same compacity but with twice the rattlers. Within the stage, the predictions
//! (27 pair tests each over the 3 x 3 cells, fewer when the neighbour lists answer) take
//! most of the time and the event queue most of the rest.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::core::error::{Error, Result};

pub mod config;
pub mod dem;
pub mod events;
pub mod grid;
pub mod radii;
pub mod stats;

pub use config::{Compaction, PackingBoundary, PackingConfig, MAX_CV, TRUNCATION_SIGMAS};

/// The box of a packing: the rectangle [0, Lx] x [0, Ly] with walls, or periodic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Sides [Lx, Ly].
    pub lengths: [f64; 2],
    /// Periodic boundaries (no walls; distances to the nearest periodic copy).
    pub periodic: bool,
}

impl Domain {
    /// The square [0, L]^2 with walls.
    pub fn walls(side: f64) -> Domain {
        Domain {
            lengths: [side, side],
            periodic: false,
        }
    }

    /// Lx Ly.
    pub fn area(&self) -> f64 {
        self.lengths[0] * self.lengths[1]
    }

    /// A neighbour grid over the box with cells at least `min_width` wide.
    pub fn grid(&self, min_width: f64) -> grid::Grid {
        grid::Grid::rectangle(self.lengths, min_width, self.periodic)
    }

    /// Periodic box: every position wrapped into [0, Lx) x [0, Ly); walls: unchanged.
    pub fn wrap(&self, positions: &mut [[f64; 2]]) {
        if self.periodic {
            for p in positions.iter_mut() {
                for (x, &l) in p.iter_mut().zip(&self.lengths) {
                    *x = crate::core::microstructure::wrap_coordinate(*x, l);
                }
            }
        }
    }
}

/// Measured statistics of a packing (the ECD criteria).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct PackingStats {
    /// Number of disks.
    pub particles: usize,
    /// Disk area / L^2.
    pub compacity: f64,
    /// Mean coordination of the contact network (disk-disk contacts per disk), rattlers
    /// excluded.
    pub coordination_contacts: f64,
    /// Rattlers: disks with fewer than 3 contacts (walls included), removed iteratively;
    /// excluded from the mean coordination.
    pub rattlers: usize,
    /// Gap below which two disks (or a disk and a wall) count as in contact (m).
    pub contact_tolerance: f64,
    /// Measured radius coefficient of variation.
    pub cv: f64,
    /// Measured mean radius (m).
    pub mean_radius: f64,
    /// Fabric tensor of contact normals, sum n n^T / count (identity/2 when isotropic).
    pub fabric: [[f64; 2]; 2],
    /// Largest relative overlap left, max (r_i + r_j - d_ij) / min(r_i, r_j) (walls:
    /// (r_i - wall distance) / r_i); 0 when nothing overlaps.
    pub max_overlap: f64,
    /// Mean relative overlap (r_i + r_j - d_ij) / min(r_i, r_j) over the overlapping disk
    /// pairs; 0 when none overlaps.
    #[serde(default)]
    pub mean_overlap: f64,
    /// Overlapping disk pairs.
    #[serde(default)]
    pub overlapping_pairs: usize,
    /// Events of the Lubachevsky-Stillinger stage (disk and wall collisions, cell
    /// crossings, re-predictions after a stale event).
    pub events: u64,
    /// Steps of the soft-contact DEM stage.
    pub dem_steps: u64,
    /// Wall-clock time (s).
    pub seconds: f64,
    /// Where the time went (counters of the event-driven stage, stage times).
    #[serde(default)]
    pub profile: PackingProfile,
}

/// Cost of a packing: the counters of the event-driven growth and the stage times.
/// Equality compares the counters of the dynamics, not the times (which vary between runs
/// of the same packing) nor the pair search's own cost counters
/// ([`events::GrowthOutcome::dynamics`]), which depend on the search.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PackingProfile {
    /// Wall-clock time of the event-driven growth (s).
    pub lsa_seconds: f64,
    /// Wall-clock time of the soft-contact DEM and the compaction (s).
    pub dem_seconds: f64,
    /// What the event-driven growth did (events by kind, predictions, pair tests).
    pub growth: events::GrowthOutcome,
}

impl PartialEq for PackingProfile {
    fn eq(&self, other: &Self) -> bool {
        self.growth.dynamics() == other.growth.dynamics()
    }
}

/// Polydisperse disks in the square [0, L]^2 with hard walls.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Packing {
    /// Side L of the square (m).
    pub side: f64,
    /// Disk centres (m).
    pub centres: Vec<[f64; 2]>,
    /// Disk radii (m).
    pub radii: Vec<f64>,
    pub stats: PackingStats,
}

/// Packs `config.particles` polydisperse disks in the square [0, side]^2 with hard walls.
///
/// Stages: (1) relative radii a_i from the Gaussian truncated at +-2 parent sigmas
/// ([`radii`]); (2) random sequential addition at compacity `initial_compacity`;
/// (3) Lubachevsky-Stillinger event-driven growth until the reduced pressure reaches
/// `lsa_stop_pressure` ([`events`]); (4) soft-contact DEM compaction to jamming ([`dem`]);
/// (5) overlap-free compaction: all radii scaled by the common factor that leaves no
/// overlap ([`dem::release_overlaps`]), so the final radii scale (hence the mean radius
/// and the compacity) is the jamming point, measured, not imposed; or, jammed
/// compaction, the radii grown (or shrunk) to `target_compacity` and the soft contacts
/// relaxed with the overlaps this leaves ([`dem::compress`]). Contacts: gap below
/// `contact_tolerance` times the mean radius. Same seed, same packing, bit for bit.
///
/// An error for `boundary = "periodic"`: the plate has walls (see [`pack_periodic`]).
pub fn pack(config: &PackingConfig, side: f64) -> Result<Packing> {
    if config.boundary != PackingBoundary::Walls {
        return Err(Error::invalid(
            "the packing of the DEM plate has walls: packing.boundary must be \"walls\" \
             (a periodic packing is made by pack_periodic)",
        ));
    }
    crate::core::error::require_positive("side L of the packing", side)?;
    let (centres, radii, stats) = pack_in(config, Domain::walls(side))?;
    Ok(Packing {
        side,
        centres,
        radii,
        stats,
    })
}

/// Polydisperse disks in the periodic rectangle [0, Lx) x [0, Ly): no walls, every
/// distance to the nearest periodic copy.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PeriodicPacking {
    /// Sides [Lx, Ly] of the periodic cell (m).
    pub lengths: [f64; 2],
    /// Disk centres in [0, Lx) x [0, Ly) (m).
    pub centres: Vec<[f64; 2]>,
    /// Disk radii (m).
    pub radii: Vec<f64>,
    /// Statistics under the minimum image (no wall contacts).
    pub stats: PackingStats,
}

/// Packs `config.particles` polydisperse disks in the periodic rectangle of sides
/// `lengths` = [Lx, Ly] (m): the stages of [`pack`] with periodic images instead of
/// walls (random sequential addition in the cell, periodic event-driven growth, periodic
/// soft-contact DEM, overlap-free or jammed compaction). The cell must hold at least
/// three of the largest contact distances along each side (lower the particle count or
/// widen the cell otherwise). Same seed, same packing, bit for bit. `config.boundary`
/// is not read.
pub fn pack_periodic(config: &PackingConfig, lengths: [f64; 2]) -> Result<PeriodicPacking> {
    crate::core::error::require_positive("side Lx of the periodic packing", lengths[0])?;
    crate::core::error::require_positive("side Ly of the periodic packing", lengths[1])?;
    let domain = Domain {
        lengths,
        periodic: true,
    };
    let (centres, radii, stats) = pack_in(config, domain)?;
    Ok(PeriodicPacking {
        lengths,
        centres,
        radii,
        stats,
    })
}

/// The pipeline of [`pack`] in `domain` (m): centres, radii (m) and statistics.
fn pack_in(
    config: &PackingConfig,
    domain: Domain,
) -> Result<(Vec<[f64; 2]>, Vec<f64>, PackingStats)> {
    config.validate()?;
    let n = config.particles;
    crate::core::memory::require_memory(
        &format!("a packing of {n} particles"),
        memory_estimate(n),
        "lower --particles",
    )?;
    let start = Instant::now();
    let mut rng = radii::Rng::new(config.seed);
    let a = radii::truncated_gaussian_radii(n, config.cv, &mut rng);
    // Internal units: box area N (the square of side sqrt(N)), mean spacing of order 1.
    let to_internal = (n as f64 / domain.area()).sqrt();
    let lengths = if domain.periodic {
        [
            domain.lengths[0] * to_internal,
            domain.lengths[1] * to_internal,
        ]
    } else {
        let box_side = (n as f64).sqrt();
        [box_side, box_side]
    };
    let inner = Domain {
        lengths,
        periodic: domain.periodic,
    };
    let area_relative: f64 = a.iter().map(|&ai| std::f64::consts::PI * ai * ai).sum();
    let a_max = a.iter().cloned().fold(0.0, f64::max);
    // The growth may not pass the hexagonal compacity; cells wider than the largest
    // contact distance it can reach.
    let sigma_max = (0.9069 * lengths[0] * lengths[1] / area_relative).sqrt();
    let reach_max = 2.0 * a_max * sigma_max * 1.001;
    if domain.periodic && 3.0 * reach_max > lengths[0].min(lengths[1]) {
        return Err(Error::invalid(format!(
            "a periodic packing of {n} particles in a {} x {} cell is too narrow: each side \
             must hold 3 of the largest contact distances (more particles or a squarer cell)",
            domain.lengths[0], domain.lengths[1]
        )));
    }
    let mut scale = (config.initial_compacity * lengths[0] * lengths[1] / area_relative).sqrt();
    let mut positions = random_sequential_addition(&inner, &a, scale, &mut rng)?;
    let cells = |l: f64| ((l / reach_max).floor() as usize).max(1);
    let growth_params = events::GrowthParams {
        lengths,
        boundary: if domain.periodic {
            events::Boundary::Periodic
        } else {
            events::Boundary::Walls
        },
        masses: events::Masses::RadiusSquared,
        cells: [cells(lengths[0]), cells(lengths[1])],
        growth_rate: config.lsa_growth_rate,
        stop_scale: sigma_max * 0.999,
        stop_pressure: config.lsa_stop_pressure,
        max_events_per_disk: config.lsa_max_events_per_particle,
    };
    let lsa_start = Instant::now();
    let search = if config.lsa_batched_search && config.lsa_neighbour_lists {
        events::PairSearch::Listed
    } else if config.lsa_batched_search {
        events::PairSearch::Batched
    } else {
        events::PairSearch::Reference
    };
    let lsa = events::grow_with(
        &mut positions,
        &a,
        &mut scale,
        &growth_params,
        &mut rng,
        search,
    );
    let lsa_seconds = lsa_start.elapsed().as_secs_f64();
    let params = dem::DemParams {
        target_overlap: config.dem_target_overlap,
        kinetic_tolerance: config.dem_kinetic_tolerance,
        growth_rate: config.dem_growth_rate,
        max_steps: config.dem_max_steps,
        damping_ratio: 0.5,
        drag: 0.03,
    };
    let dem_start = Instant::now();
    let mut outcome = dem::compact(&inner, &mut positions, &a, &mut scale, &params)?;
    let scale = match config.compaction {
        Compaction::OverlapFree => dem::release_overlaps(&inner, &positions, &a, scale),
        Compaction::Jammed => {
            let target = (config.target_compacity * inner.area() / area_relative).sqrt();
            let relaxed = dem::compress(&inner, &mut positions, &a, scale, target, &params)?;
            outcome.steps += relaxed.steps;
            target
        }
    };
    let dem_seconds = dem_start.elapsed().as_secs_f64();

    let to_metres = 1.0 / to_internal;
    let to_metres = if domain.periodic {
        to_metres
    } else {
        domain.lengths[0] / lengths[0]
    };
    let mut centres: Vec<[f64; 2]> = positions
        .iter()
        .map(|p| [p[0] * to_metres, p[1] * to_metres])
        .collect();
    domain.wrap(&mut centres);
    let radii: Vec<f64> = a.iter().map(|&ai| ai * scale * to_metres).collect();
    let mean_radius = radii.iter().sum::<f64>() / n as f64;
    let mut stats = stats::measure_in(
        &domain,
        &centres,
        &radii,
        config.contact_tolerance * mean_radius,
    );
    stats.events = lsa.events;
    stats.dem_steps = outcome.steps;
    stats.seconds = start.elapsed().as_secs_f64();
    stats.profile = PackingProfile {
        lsa_seconds,
        dem_seconds,
        growth: lsa,
    };
    Ok((centres, radii, stats))
}

/// Bytes a packing of `n` particles and its tessellation hold, slightly generous: a fixed
/// amount per particle for the radii, positions, velocities and forces, the cell lists,
/// the event queue of the growth and the Voronoi cells with their contact network,
/// calibrated on the peak resident size of packings of 2 000 and 20 000 particles and
/// doubled; plus 64 MiB.
pub fn memory_estimate(n: usize) -> u64 {
    (n as u64)
        .saturating_mul(PER_PARTICLE_BYTES)
        .saturating_add(64 << 20)
}

/// Bytes per particle of a packing and its tessellation (see [`memory_estimate`]).
const PER_PARTICLE_BYTES: u64 = 2048;

/// Random sequential addition: disks of radii a_i * scale placed, largest first, at
/// uniform random positions inside the box (walls) or anywhere in the cell (periodic),
/// rejecting positions that overlap a placed disk (cell lists; the nearest periodic copy).
/// An error if a disk finds no room in 100 000 attempts.
fn random_sequential_addition(
    domain: &Domain,
    a: &[f64],
    scale: f64,
    rng: &mut radii::Rng,
) -> Result<Vec<[f64; 2]>> {
    let n = a.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a[j].total_cmp(&a[i]).then(i.cmp(&j)));
    let a_max = a[order[0]];
    let grid = domain.grid(2.0 * a_max * scale);
    let (gx, gy) = (grid.n as isize, grid.ny as isize);
    let mut cells: Vec<Vec<usize>> = vec![Vec::new(); grid.n * grid.ny];
    let mut positions = vec![[0.0; 2]; n];
    let [lx, ly] = domain.lengths;
    for &i in &order {
        let r = a[i] * scale;
        let mut placed = false;
        for _ in 0..100_000 {
            let p = if domain.periodic {
                [lx * rng.uniform(), ly * rng.uniform()]
            } else {
                [
                    r + (lx - 2.0 * r) * rng.uniform(),
                    r + (ly - 2.0 * r) * rng.uniform(),
                ]
            };
            let home = grid.cell_of(p);
            let (cx, cy) = ((home % grid.n) as isize, (home / grid.n) as isize);
            let mut free = true;
            'search: for ny in cy - 1..=cy + 1 {
                for nx in cx - 1..=cx + 1 {
                    let (wx, wy) = if domain.periodic {
                        (nx.rem_euclid(gx), ny.rem_euclid(gy))
                    } else if nx < 0 || ny < 0 || nx >= gx || ny >= gy {
                        continue;
                    } else {
                        (nx, ny)
                    };
                    for &j in &cells[(wy * gx + wx) as usize] {
                        let [dx, dy] = if domain.periodic {
                            grid::min_image(p, positions[j], domain.lengths)
                        } else {
                            [positions[j][0] - p[0], positions[j][1] - p[1]]
                        };
                        let reach = (a[i] + a[j]) * scale;
                        if dx * dx + dy * dy < reach * reach {
                            free = false;
                            break 'search;
                        }
                    }
                }
            }
            if free {
                positions[i] = p;
                cells[home].push(i);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(Error::numerical(
                "random sequential addition found no room: lower packing.initial_compacity",
            ));
        }
    }
    Ok(positions)
}

/// The json line of `demhom pack` (the lead adds `coordination_delaunay`).
pub fn json_line(packing: &Packing) -> serde_json::Value {
    let s = &packing.stats;
    serde_json::json!({
        "particles": s.particles,
        "compacity": s.compacity,
        "coordination_contacts": s.coordination_contacts,
        "rattlers": s.rattlers,
        "cv": s.cv,
        "seconds": s.seconds,
    })
}

/// Contact tolerances (relative to the mean radius) of the report's coordination table.
pub const TOLERANCE_SWEEP: [f64; 5] = [0.001, 0.003, 0.01, 0.02, 0.05];

/// Columns of `packing.csv`, one row per packing.
pub const CSV_HEADER: &str = "seed,particles,compacity,coordination_contacts,rattlers,\
contact_tolerance_m,cv,mean_radius_m,fabric_xx,fabric_xy,fabric_yy,fabric_anisotropy,\
max_overlap,events,dem_steps,seconds,mean_overlap";
