//! Figures, CSV, VTK and the report section of the DEM thermal stage.
use std::path::Path;

use crate::config::Config;
use crate::error::Result;
use crate::method::Artifacts;

/// Writes the DEM thermal artifacts.
pub fn artifacts(_config: &Config, _out: &Path, _quick: bool) -> Result<Artifacts> {
    Ok(Artifacts::default())
}
