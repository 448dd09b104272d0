//! The application: the aggregate configuration, the method registry and the command line.

pub mod args;
pub mod cli;
pub mod config;
pub mod registry;
pub mod run;
pub mod solve;
pub mod suite;
pub mod verify;
