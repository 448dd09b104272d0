//! The physics: each stage takes its own config section and typed inputs and returns
//! plain data. Stages depend on [`crate::core`] and on earlier stages only.

pub mod analytic;
pub mod dem;
pub mod fem;
pub mod fft;
pub mod microstructure;
pub mod packing;
pub mod tessellation;
