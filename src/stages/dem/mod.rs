//! The DEM models on the densified packing: heat conduction on Voronoi cells and the
//! cohesive beam lattice, with the interface rule they share.

pub mod config;
pub mod elastic;
pub mod thermal;

pub use config::InterfaceRule;

use crate::core::case::Cell;
use crate::core::error::{Error, Result};

/// Fewest mean particle diameters across the smallest fibre diameter for which the DEM
/// answers: below it the staircase of whole particles no longer describes the fibre (3
/// particles in the paper's cell give a conductivity of 14 at c = 100, against 1.6).
pub const MIN_PARTICLES_ACROSS_FIBRE: f64 = 4.0;

/// Refuses a packing too coarse for the fibres of `cell`: the smallest fibre diameter
/// must hold [`MIN_PARTICLES_ACROSS_FIBRE`] mean particle diameters (`radii` in m). A
/// phase image has no fibre size and is not checked.
pub fn check_resolution(cell: &Cell, radii: &[f64]) -> Result<()> {
    let Some(fibre) = cell.geometry.smallest_radius() else {
        return Ok(());
    };
    if radii.is_empty() {
        return Err(Error::invalid("the DEM packing has no particle"));
    }
    let mean = radii.iter().sum::<f64>() / radii.len() as f64;
    let across = fibre / mean;
    if across < MIN_PARTICLES_ACROSS_FIBRE {
        let factor = (MIN_PARTICLES_ACROSS_FIBRE / across).powi(2);
        return Err(Error::invalid(format!(
            "the packing is too coarse for this cell: {across:.2} particles across the \
             smallest fibre (radius {fibre:.4e} m, mean particle radius {mean:.4e} m), fewer \
             than {MIN_PARTICLES_ACROSS_FIBRE}; use about {factor:.1} times more particles \
             (--particles {})",
            (radii.len() as f64 * factor).ceil() as usize
        )));
    }
    Ok(())
}
