//! The packing's settings: the `[packing]` section of a configuration, its choices and
//! their checks. Kept apart from the packer (imports of the core only), so that code
//! holding the settings without packing (a study's setup) does not depend on the
//! packer's code.

use serde::{Deserialize, Serialize};

use crate::core::error::{Error, Result};

/// Truncation of the Gaussian, in units of the parent standard deviation: samples
/// outside `mean +- TRUNCATION_SIGMAS * sigma_parent` are rejected (and redrawn).
pub const TRUNCATION_SIGMAS: f64 = 2.0;

/// Largest radius CV this distribution reaches while keeping the smallest radius at
/// least 10 % of the mean: the lower bound is mean (1 - 2 CV / 0.8796).
pub const MAX_CV: f64 = 0.4;

/// The boundary of a packing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PackingBoundary {
    /// The square plate between hard walls (the DEM plate of the paper).
    #[default]
    Walls,
    /// A periodic rectangle: no walls, distances to the nearest periodic copy.
    Periodic,
}

impl crate::core::choice::Choice for PackingBoundary {
    const NAMES: &'static [(Self, &'static str)] = &[
        (PackingBoundary::Walls, "walls"),
        (PackingBoundary::Periodic, "periodic"),
    ];
}

/// The last stage of a packing, after the soft-contact DEM has jammed it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Compaction {
    /// All radii shrunk by the one factor that leaves no overlap: the compacity is the
    /// jamming point, measured.
    #[default]
    OverlapFree,
    /// The radii scaled to the target compacity (past jamming: compressed) and the soft
    /// contacts relaxed, leaving small overlaps.
    Jammed,
}

impl crate::core::choice::Choice for Compaction {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Compaction::OverlapFree, "overlap-free"),
        (Compaction::Jammed, "jammed"),
    ];
}

/// Parameters of the packing.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PackingConfig {
    /// Number of disks. Paper: about 5000.
    pub particles: usize,
    /// Coefficient of variation of the radii. Paper: 0.3.
    pub cv: f64,
    /// Seed of the random generator.
    pub seed: u64,
    /// Packing seeds of the DEM methods of a run: when not empty, every DEM case is
    /// solved once per seed (replacing `seed`) and answered by the mean, with its
    /// standard deviation and 95 % interval. Empty (the default): one packing, `seed`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<u64>,
    /// Target compacity (disk area / box area) of the ECD criteria. Paper: 0.85. Imposed
    /// by the jammed compaction only; the overlap-free packing is grown to jamming and its
    /// compacity measured against this target.
    pub target_compacity: f64,
    /// Boundary: "walls" (the plate, default) or "periodic" (see [`super::pack_periodic`]).
    pub boundary: PackingBoundary,
    /// Last stage: "overlap-free" (default) or "jammed" (compressed to
    /// `target_compacity` with small overlaps).
    pub compaction: Compaction,
    /// Contact rule: two disks (or a disk and a wall) are in contact when their gap is
    /// below this fraction of the mean radius.
    pub contact_tolerance: f64,
    /// Compacity of the random sequential addition that seeds the dynamics.
    pub initial_compacity: f64,
    /// Lubachevsky-Stillinger stage: growth rate of the radius scale in units of the
    /// thermal speed (internal box of side sqrt(N), mean relative radius 1, T = 1).
    pub lsa_growth_rate: f64,
    /// Lubachevsky-Stillinger stage: reduced pressure Z = PA/(NkT) at which it stops.
    pub lsa_stop_pressure: f64,
    /// Lubachevsky-Stillinger stage: event budget per particle (it stops when spent).
    pub lsa_max_events_per_particle: u64,
    /// Lubachevsky-Stillinger stage: time the candidate partners of each prediction in
    /// one vectorized batch (true, default) or one at a time (false, the reference
    /// search). The packing is the same bit for bit; only the run time differs. Left out
    /// of the serialized settings when true, so the keys of earlier runs stay valid.
    #[serde(skip_serializing_if = "is_true")]
    pub lsa_batched_search: bool,
    /// Lubachevsky-Stillinger stage, batched search only: answer the predictions from
    /// neighbour lists when a displacement bound proves that no other disk comes earlier
    /// (true, default), or always scan the 3 x 3 cells (false). The packing is the same
    /// bit for bit. Left out of the serialized settings when true.
    #[serde(skip_serializing_if = "is_true")]
    pub lsa_neighbour_lists: bool,
    /// DEM stage: target summed relative overlap per particle P* (pressure control).
    pub dem_target_overlap: f64,
    /// DEM stage: jamming threshold on the mean kinetic energy per particle, relative to
    /// the elastic energy scale k (P* r_mean)^2 / 2.
    pub dem_kinetic_tolerance: f64,
    /// DEM stage: largest relative growth rate of the radii per internal time unit.
    pub dem_growth_rate: f64,
    /// DEM stage: step limit per particle-independent run (an error when reached).
    pub dem_max_steps: u64,
}

impl Default for PackingConfig {
    fn default() -> Self {
        PackingConfig {
            particles: 5000,
            cv: 0.3,
            seed: 1,
            seeds: Vec::new(),
            target_compacity: 0.85,
            boundary: PackingBoundary::Walls,
            compaction: Compaction::OverlapFree,
            contact_tolerance: 0.01,
            initial_compacity: 0.4,
            lsa_growth_rate: 0.01,
            lsa_stop_pressure: 1e5,
            lsa_max_events_per_particle: 5000,
            lsa_batched_search: true,
            lsa_neighbour_lists: true,
            dem_target_overlap: 1e-5,
            dem_kinetic_tolerance: 1.0,
            dem_growth_rate: 1e-3,
            dem_max_steps: 2_000_000,
        }
    }
}

fn is_true(value: &bool) -> bool {
    *value
}

impl PackingConfig {
    /// Checks N >= 2, 0 <= CV <= [`MAX_CV`] and the numerical controls.
    pub fn validate(&self) -> Result<()> {
        for (k, seed) in self.seeds.iter().enumerate() {
            if self.seeds[..k].contains(seed) {
                return Err(Error::invalid(format!(
                    "packing.seeds: seed {seed} is given twice"
                )));
            }
        }
        if self.particles < 2 {
            return Err(Error::invalid(format!(
                "a packing needs at least 2 particles, got {}",
                self.particles
            )));
        }
        if !(self.cv.is_finite() && (0.0..1.0).contains(&self.cv)) {
            return Err(Error::invalid(format!(
                "radius CV must lie in [0, 1), got {}",
                self.cv
            )));
        }
        if self.cv > MAX_CV {
            return Err(Error::invalid(format!(
                "radius CV {} too large: a Gaussian truncated at +-{TRUNCATION_SIGMAS} sigma \
                 keeps radii above 9 % of the mean only for CV <= {MAX_CV}",
                self.cv
            )));
        }
        if !(self.target_compacity > 0.0 && self.target_compacity < 0.9069) {
            return Err(Error::invalid(format!(
                "target compacity must lie in (0, 0.9069), got {}",
                self.target_compacity
            )));
        }
        if !(self.initial_compacity > 0.0 && self.initial_compacity <= 0.5) {
            return Err(Error::invalid(format!(
                "packing.initial_compacity must lie in (0, 0.5], got {}",
                self.initial_compacity
            )));
        }
        for (name, v) in [
            ("packing.lsa_growth_rate", self.lsa_growth_rate),
            ("packing.lsa_stop_pressure", self.lsa_stop_pressure),
            ("packing.contact_tolerance", self.contact_tolerance),
            ("packing.dem_target_overlap", self.dem_target_overlap),
            ("packing.dem_kinetic_tolerance", self.dem_kinetic_tolerance),
            ("packing.dem_growth_rate", self.dem_growth_rate),
        ] {
            crate::core::error::require_positive(name, v)?;
        }
        if self.lsa_max_events_per_particle == 0 {
            return Err(Error::invalid(
                "packing.lsa_max_events_per_particle must be > 0",
            ));
        }
        if self.dem_max_steps == 0 {
            return Err(Error::invalid("packing.dem_max_steps must be > 0"));
        }
        Ok(())
    }
}
