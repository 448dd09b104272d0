//! `demhom`: effective thermoelastic properties of a 2D fibre composite by DEM (granular
//! packing, Voronoi heat conduction, cohesive beams), side by side with FFT, FE and
//! analytical homogenization, after Leclerc, Haddad, Machado and Guessasma.
//!
//! Layers depend only downward: [`core`] (cases, results, errors, I/O) <- [`stages`]
//! (packing, tessellation, DEM, FFT, FE, analytic: physics only) <- [`studies`] <-
//! [`harness`] (plan, run, store, check) <- [`report`] (renders, never solves) <- [`app`]
//! (configuration, method registry, command line). Every method answers a
//! [`core::case::Case`] through the [`core::method::Method`] trait.

pub mod app;
pub mod core;
pub mod harness;
pub mod report;
pub mod stages;
pub mod studies;

pub use crate::core::error::{Error, Result};
