//! DEM heat conduction on Voronoi cells (paper eqs. 1-5, 10-12), issue 5.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::Result;

/// Steady (direct sparse solve) or transient (explicit eq. 5) solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ThermalSolver {
    Steady,
    Transient,
}

/// Conductance of a bond whose particles lie in different phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceRule {
    /// Two conductances in series, split where the segment crosses the fibre boundary.
    Series,
    /// Harmonic mean of the two conductivities at mid-bond.
    Harmonic,
    /// Each cell conducts with the phase of its centre.
    Centre,
}

/// Parameters of the DEM thermal model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DemThermalConfig {
    pub solver: ThermalSolver,
    pub interface: InterfaceRule,
}

impl Default for DemThermalConfig {
    fn default() -> Self {
        DemThermalConfig {
            solver: ThermalSolver::Steady,
            interface: InterfaceRule::Series,
        }
    }
}

impl DemThermalConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// Command-line overrides of [`DemThermalConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DemThermalArgs {
    /// DEM thermal solver.
    #[arg(long, value_enum)]
    pub solver: Option<ThermalSolver>,
    /// DEM rule for bonds across the fibre boundary.
    #[arg(long, value_enum)]
    pub interface: Option<InterfaceRule>,
}

impl DemThermalArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.solver {
            config.dem_thermal.solver = v;
        }
        if let Some(v) = self.interface {
            config.dem_thermal.interface = v;
        }
    }
}
