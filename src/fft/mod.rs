//! FFT-based homogenization of the periodic cell (issue 3): Moulinec-Suquet, Eyre-Milton
//! and conjugate-gradient solvers of the Lippmann-Schwinger equation.

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::error::{Error, Result};

/// Pixel map of the cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PixelRule {
    /// A pixel takes the phase of its centre (the paper's rule).
    Centre,
    /// Pixels cut by the fibre boundary mix both phases (laminate rule).
    Composite,
}

/// Iterative scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Moulinec-Suquet basic fixed-point scheme.
    Basic,
    /// Eyre-Milton accelerated scheme.
    EyreMilton,
    /// Conjugate gradient on the Lippmann-Schwinger equation.
    Cg,
}

/// Parameters of the FFT solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FftConfig {
    /// Grid N (N x N pixels). Paper: 1024.
    pub resolution: usize,
    pub pixels: PixelRule,
    pub scheme: Scheme,
    /// Relative equilibrium (and compatibility) tolerance.
    pub tolerance: f64,
    /// Iteration limit; reaching it is an error.
    pub max_iterations: usize,
}

impl Default for FftConfig {
    fn default() -> Self {
        FftConfig {
            resolution: 1024,
            pixels: PixelRule::Centre,
            scheme: Scheme::EyreMilton,
            tolerance: 1e-6,
            max_iterations: 10_000,
        }
    }
}

impl FftConfig {
    /// Checks N >= 8, tolerance > 0, max_iterations > 0.
    pub fn validate(&self) -> Result<()> {
        if self.resolution < 8 {
            return Err(Error::invalid(format!(
                "fft resolution must be >= 8, got {}",
                self.resolution
            )));
        }
        crate::error::require_positive("fft tolerance", self.tolerance)?;
        if self.max_iterations == 0 {
            return Err(Error::invalid("fft max_iterations must be > 0"));
        }
        Ok(())
    }
}

/// Command-line overrides of [`FftConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FftArgs {
    /// FFT grid N (N x N pixels).
    #[arg(long)]
    pub resolution: Option<usize>,
    /// FFT pixel rule.
    #[arg(long, value_enum)]
    pub pixels: Option<PixelRule>,
    /// FFT scheme.
    #[arg(long, value_enum)]
    pub scheme: Option<Scheme>,
    /// FFT relative tolerance.
    #[arg(long)]
    pub tol: Option<f64>,
}

impl FftArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        let c = &mut config.fft;
        if let Some(v) = self.resolution {
            c.resolution = v;
        }
        if let Some(v) = self.pixels {
            c.pixels = v;
        }
        if let Some(v) = self.scheme {
            c.scheme = v;
        }
        if let Some(v) = self.tol {
            c.tolerance = v;
        }
    }
}
