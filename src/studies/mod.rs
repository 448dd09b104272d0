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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::case::Property;
    use crate::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};

    fn input<'a>(setup: &'a Setup, context: &'a std::sync::Arc<RunContext>) -> StudyInput<'a> {
        StudyInput {
            setup,
            context,
            results: &[],
            quick: false,
            out: Path::new("."),
        }
    }

    /// The studies' FE reference of the paper's cell (a square array) meets the exact
    /// Rayleigh conductivity within its stated error (times a safety factor of 10), and
    /// that error is small against the DEM errors it judges (1e-4).
    #[test]
    fn fe_reference_meets_the_exact_conductivity_within_its_stated_error() {
        let setup = crate::app::config::Config::default().setup().unwrap();
        let context = RunContext::shared();
        let input = input(&setup, &context);
        for c in [0.01, 100.0] {
            let case = setup.case(Problem::Thermal, c).unwrap();
            let r = super::reference::fe_reference(&input, &case, Property::Conductivity, true)
                .unwrap();
            let exact = rayleigh_conductivity(Lattice::Square, setup.cell.fraction(), c)
                .unwrap()
                .tensor[1][1];
            let estimate = r
                .error_estimate
                .expect("the refinement check states an error");
            assert!(estimate < 1e-4 * exact, "c = {c}: estimate {estimate:e}");
            assert!(
                (r.value - exact).abs() <= 10.0 * estimate + 1e-12 * exact,
                "c = {c}: FE {} vs exact {exact} (stated error {estimate:e})",
                r.value
            );
        }
    }

    /// The DEM values solved as sweeps (shared calibration and symbolic factorization)
    /// are the values of one solve per case, to round-off (1e-12 relative).
    #[test]
    fn dem_values_as_sweeps_match_single_solves() {
        let setup = crate::app::config::Config::default().setup().unwrap();
        let context = RunContext::shared();
        let tension = Problem::Tension {
            top: crate::core::case::TopEdge::Plane,
        };
        for boundary in [
            crate::stages::packing::PackingBoundary::Walls,
            crate::stages::packing::PackingBoundary::Periodic,
        ] {
            let mut packing = setup.packing.clone();
            packing.particles = 400;
            packing.boundary = boundary;
            let dem =
                super::dem_pair::dem_methods(&setup, packing, setup.dem_elastic.clone(), &context);
            let mut cases = Vec::new();
            let mut properties = Vec::new();
            for (problem, property) in [
                (Problem::Thermal, Property::Conductivity),
                (tension, Property::Young),
                (tension, Property::Poisson),
                (Problem::Shear, Property::Shear),
            ] {
                for c in [0.01, 10.0, 100.0] {
                    cases.push(setup.case(problem, c).unwrap());
                    properties.push(property);
                }
            }
            let swept = dem.values(&cases, &properties).unwrap();
            for ((case, &property), v) in cases.iter().zip(&properties).zip(swept) {
                let single = dem.value(case, property).unwrap();
                assert!(
                    (v - single).abs() <= 1e-12 * single.abs(),
                    "{boundary:?} {property:?} c = {}: sweep {v} vs single {single}",
                    case.contrast
                );
            }
        }
    }
}
