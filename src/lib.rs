//! `demhom`: effective thermoelastic properties of a 2D fibre composite by DEM (granular
//! packing, Voronoi heat conduction, cohesive beams), side by side with FFT, FE and
//! analytical homogenization, after Leclerc, Haddad, Machado and Guessasma.
//!
//! Data flows one way: [`case`] and [`config`] -> [`packing`] -> [`tessellation`] ->
//! [`dem`] | [`fft`] | [`fem`] | [`analytic`] -> [`harness`]. Every method answers a
//! [`case::Case`] through the [`method::Method`] trait.

pub mod analytic;
pub mod case;
pub mod cli;
pub mod config;
pub mod dem;
pub mod error;
pub mod fem;
pub mod fft;
pub mod harness;
pub mod io;
pub mod memo;
pub mod method;
pub mod packing;
pub mod plot;
pub mod tessellation;

pub use error::{Error, Result};
