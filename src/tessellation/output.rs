//! Output of packings and networks: JSON, CSV, VTK, the Fig. 1 PNG, and the artifacts.

use std::path::Path;

use crate::config::Config;
use crate::error::Result;
use crate::method::Artifacts;

/// The stage's artifacts (placeholder until the writers land).
pub fn artifacts(_config: &Config, _out: &Path, _quick: bool) -> Result<Artifacts> {
    Ok(Artifacts::default())
}
