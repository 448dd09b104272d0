//! Studies: what the report shows beyond the contrast tables (packing statistics over
//! seeds, the network, interface-rule comparisons, the calibration, FE mesh convergence,
//! transient profiles, static against explicit, the DEM across thin ligaments). Each study reads a [`StudyInput`] (the
//! settings of the run by stage, the run context, the case results) and returns a
//! [`StudyOutput`]: the data files it wrote, its figures as data and a Markdown section.
//! Studies compute; the report renders.

pub mod dem_elastic;
pub mod dem_ligaments;
pub mod dem_pair;
pub mod dem_periodic;
pub mod dem_seeds;
pub mod dem_thermal;
pub mod fem;
pub mod fft;
pub mod microstructure;
pub mod packing;
pub mod reference;
pub mod registry;
pub mod tessellation;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::core::case::{Case, Cell, HomogeneousTestConfig, Material, Problem};
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::figure::Figure;
use crate::core::results::CaseRecord;
use crate::core::table::Table;
use crate::stages::dem::elastic::config::DemElasticConfig;
use crate::stages::dem::thermal::config::DemThermalConfig;
use crate::stages::fem::config::FemConfig;
use crate::stages::fft::config::FftConfig;
use crate::stages::packing::config::PackingConfig;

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
    /// The extended profile (`reproduce --extended`): the studies' largest particle
    /// counts, beyond the default run's.
    #[serde(default)]
    pub extended: bool,
}

impl Setup {
    /// The cell.
    pub fn cell(&self) -> Cell {
        self.cell.clone()
    }

    /// The matrix material.
    pub fn matrix(&self) -> Material {
        self.matrix
    }

    /// The single-inclusion case at `contrast` for `problem`.
    pub fn case(&self, problem: Problem, contrast: f64) -> Result<Case> {
        Case::single_inclusion(
            self.cell.clone(),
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

/// What a study reads: the run's settings, its shared intermediate results and its case
/// results (a study takes a value from a record instead of solving it again).
pub struct StudyInput<'a> {
    pub setup: &'a Setup,
    pub context: &'a std::sync::Arc<RunContext>,
    pub results: &'a [CaseRecord],
    /// The CI profile: fewer seeds and smaller meshes.
    pub quick: bool,
    /// The folder the study writes its data files into.
    pub out: &'a Path,
}

/// What a study leaves: the data files it wrote (CSV, JSON, VTK; names relative to the
/// output folder), the figures for the report to render, its tables as data, and its
/// Markdown section (figures and files linked by name, each table standing as its
/// placeholder line, [`Table::placeholder`], which the report replaces by the table).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StudyOutput {
    pub files: Vec<String>,
    pub figures: Vec<Figure>,
    #[serde(default)]
    pub tables: Vec<Table>,
    pub report: String,
}

impl StudyOutput {
    /// Writes `bytes` as `input.out/name` (atomically) and lists the file.
    pub fn write(&mut self, input: &StudyInput<'_>, name: &str, bytes: &[u8]) -> Result<()> {
        crate::core::io::write_atomic(&input.out.join(name), bytes)?;
        self.files.push(name.to_string());
        Ok(())
    }

    /// Adds `table` and returns its placeholder line (with its newline) for the Markdown.
    pub fn table(&mut self, table: Table) -> String {
        let line = format!("{}\n", table.placeholder());
        self.tables.push(table);
        line
    }

    /// The Markdown section with every table in place (what the report shows).
    pub fn markdown(&self) -> String {
        crate::core::table::fill(&self.report, &self.tables)
    }

    /// Lists the files at `paths` (written by a stage's writer into the output folder).
    pub fn add_paths(&mut self, paths: impl IntoIterator<Item = std::path::PathBuf>) {
        self.files.extend(paths.into_iter().map(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        }));
    }
}

/// A study: its name, the settings its output depends on, its source file, the methods
/// whose case records it reads, and the computation. A stored output is reused only when
/// the settings, the code the source file reaches (`core::code`) and the records it may
/// read are all unchanged.
#[derive(Clone, Copy)]
pub struct Study {
    pub name: &'static str,
    pub settings: fn(setup: &Setup, quick: bool) -> serde_json::Value,
    /// The file that implements the study (`file!()` there).
    pub source: &'static str,
    /// The ids of the methods whose case records the study reads: the harness hands it
    /// those records only, so that it cannot depend on a record its key does not hold.
    pub reads: &'static [&'static str],
    pub run: fn(input: &StudyInput<'_>) -> Result<StudyOutput>,
}
