//! Granular packing of polydisperse disks in the square (issue 4): Lubachevsky-Stillinger
//! event-driven growth, then soft-contact DEM compaction.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};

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
    /// Target compacity (disk area / L^2). Paper: 0.85.
    pub target_compacity: f64,
}

impl Default for PackingConfig {
    fn default() -> Self {
        PackingConfig {
            particles: 5000,
            cv: 0.3,
            seed: 1,
            target_compacity: 0.85,
        }
    }
}

impl PackingConfig {
    /// Checks N >= 2 and 0 <= CV < 1.
    pub fn validate(&self) -> Result<()> {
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
        if !(self.target_compacity > 0.0 && self.target_compacity < 0.9069) {
            return Err(Error::invalid(format!(
                "target compacity must lie in (0, 0.9069), got {}",
                self.target_compacity
            )));
        }
        Ok(())
    }
}

/// Command-line overrides of [`PackingConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PackingArgs {
    /// Particles of the DEM packing.
    #[arg(long)]
    pub particles: Option<usize>,
    /// Packing seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Radius coefficient of variation.
    #[arg(long)]
    pub cv: Option<f64>,
}

impl PackingArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.particles {
            config.packing.particles = v;
        }
        if let Some(v) = self.seed {
            config.packing.seed = v;
        }
        if let Some(v) = self.cv {
            config.packing.cv = v;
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
    /// Mean coordination of the contact network, rattlers excluded.
    pub coordination_contacts: f64,
    /// Particles with fewer than 2 contacts (excluded from the mean coordination).
    pub rattlers: usize,
    /// Gap below which two disks (or a disk and a wall) count as in contact (m).
    pub contact_tolerance: f64,
    /// Measured radius coefficient of variation.
    pub cv: f64,
    /// Measured mean radius (m).
    pub mean_radius: f64,
    /// Fabric tensor of contact normals, sum n n^T / count (identity/2 when isotropic).
    pub fabric: [[f64; 2]; 2],
    /// Largest relative overlap left, max (r_i + r_j - d_ij) / min(r_i, r_j).
    pub max_overlap: f64,
    /// Events of the Lubachevsky-Stillinger stage.
    pub events: u64,
    /// Steps of the soft-contact DEM stage.
    pub dem_steps: u64,
    /// Wall-clock time (s).
    pub seconds: f64,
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
