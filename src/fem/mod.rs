//! Finite element reference (issue 7): P1 triangles, the DEM-style tests (FEM row) and
//! periodic homogenization (2SFEM row), thermal and plane-stress elastic.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};

/// Mesh of the square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum MeshKind {
    /// n x n squares split in two triangles; phase by triangle centroid (the paper's).
    Structured,
    /// Structured mesh with nodes near the fibre moved onto the circle.
    Fitted,
}

/// Parameters of the FE solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FemConfig {
    /// Squares per side n (2 n^2 triangles). Paper: 700.
    pub mesh_n: usize,
    pub mesh: MeshKind,
}

impl Default for FemConfig {
    fn default() -> Self {
        FemConfig {
            mesh_n: 700,
            mesh: MeshKind::Structured,
        }
    }
}

impl FemConfig {
    /// Checks n >= 2.
    pub fn validate(&self) -> Result<()> {
        if self.mesh_n < 2 {
            return Err(Error::invalid(format!(
                "fem mesh_n must be >= 2, got {}",
                self.mesh_n
            )));
        }
        Ok(())
    }
}

/// Command-line overrides of [`FemConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FemArgs {
    /// FE mesh size n (2 n^2 triangles).
    #[arg(long)]
    pub mesh_n: Option<usize>,
    /// FE mesh kind.
    #[arg(long, value_enum)]
    pub mesh: Option<MeshKind>,
}

impl FemArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.mesh_n {
            config.fem.mesh_n = v;
        }
        if let Some(v) = self.mesh {
            config.fem.mesh = v;
        }
    }
}
