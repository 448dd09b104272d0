//! DEM elasticity: the cohesive Euler-Bernoulli beam lattice (paper eqs. 6-9), issue 6.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::Result;

/// Static (sparse direct) or explicit (damped velocity Verlet, eqs. 8-9) solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ElasticSolver {
    Static,
    Explicit,
}

/// Parameters of the DEM beam lattice.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DemElasticConfig {
    pub solver: ElasticSolver,
}

impl Default for DemElasticConfig {
    fn default() -> Self {
        DemElasticConfig {
            solver: ElasticSolver::Static,
        }
    }
}

impl DemElasticConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// Command-line overrides of [`DemElasticConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DemElasticArgs {
    /// DEM elastic solver.
    #[arg(long, value_enum)]
    pub solver: Option<ElasticSolver>,
}

impl DemElasticArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.solver {
            config.dem_elastic.solver = v;
        }
    }
}
