//! Studies: what the report shows beyond the contrast tables (packing statistics over
//! seeds, the network, interface-rule comparisons, the calibration, FE mesh convergence,
//! transient profiles, static against explicit). Each study takes a [`Setup`] (the
//! settings of the run, by stage) and writes its files and a Markdown section.

pub mod dem_elastic;
pub mod dem_thermal;
pub mod fem;
pub mod packing;
pub mod tessellation;

use std::path::Path;

use serde::Serialize;

use crate::core::case::{Case, Cell, HomogeneousTestConfig, Material, Problem};
use crate::core::error::Result;
use crate::core::method::Artifacts;
use crate::stages::dem::elastic::DemElasticConfig;
use crate::stages::dem::thermal::DemThermalConfig;
use crate::stages::fem::FemConfig;
use crate::stages::fft::FftConfig;
use crate::stages::packing::PackingConfig;

/// The settings a study depends on: the cell, the phases, the sweep and each stage's
/// section (the application builds it from its configuration).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setup {
    pub cell: Cell,
    pub matrix: Material,
    /// Poisson ratio of the fibre.
    pub inclusion_poisson: f64,
    /// The contrasts of the sweep.
    pub contrasts: Vec<f64>,
    pub homogeneous_test: HomogeneousTestConfig,
    pub packing: PackingConfig,
    pub dem_thermal: DemThermalConfig,
    pub dem_elastic: DemElasticConfig,
    pub fem: FemConfig,
    pub fft: FftConfig,
}

impl Setup {
    /// The cell.
    pub fn cell(&self) -> Cell {
        self.cell
    }

    /// The matrix material.
    pub fn matrix(&self) -> Material {
        self.matrix
    }

    /// The single-inclusion case at `contrast` for `problem`.
    pub fn case(&self, problem: Problem, contrast: f64) -> Result<Case> {
        Case::single_inclusion(
            self.cell,
            self.matrix,
            self.inclusion_poisson,
            contrast,
            problem,
        )
    }

    /// The homogeneous case (contrast 1) for `problem`.
    pub fn homogeneous_case(&self, problem: Problem) -> Result<Case> {
        self.case(problem, 1.0)
    }
}

/// A study: its files and report section written into the output folder (`quick` is the
/// CI profile: fewer seeds and smaller meshes).
pub type Study = fn(setup: &Setup, out: &Path, quick: bool) -> Result<Artifacts>;

/// Every study, in report order: (name, study).
pub const STUDIES: [(&str, Study); 5] = [
    ("packing", packing::artifacts),
    ("tessellation", tessellation::artifacts),
    ("fem", fem::artifacts),
    ("dem_thermal", dem_thermal::artifacts),
    ("dem_elastic", dem_elastic::artifacts),
];
