//! The reproduction harness: sweeps, case store, tables, plots, report, band checks.
