//! Studies: what the report shows beyond the contrast tables (packing statistics over
//! seeds, the network, interface-rule comparisons, the calibration, FE mesh convergence,
//! transient profiles, static against explicit, the DEM across thin ligaments). Each study reads a [`StudyInput`] (the
//! settings of the run by stage, the run context, the case results) and returns a
//! [`StudyOutput`]: the data files it wrote, its figures as data and a Markdown section.
//! Studies compute; the report renders.

pub mod dem_elastic;
pub mod dem_ligaments;
pub mod dem_periodic;
pub mod dem_seeds;
pub mod dem_thermal;
pub mod fem;
pub mod fft;
pub mod microstructure;
pub mod packing;
pub mod tessellation;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::core::case::{Case, Cell, HomogeneousTestConfig, Material, Problem, Property};
use crate::core::context::RunContext;
use crate::core::error::Result;
use crate::core::figure::Figure;
use crate::core::results::CaseRecord;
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

/// The thermal and elastic DEM of one packing (the studies that vary the packing).
pub struct DemPair {
    pub thermal: crate::stages::dem::thermal::DemThermal,
    pub elastic: crate::stages::dem::elastic::DemElastic,
}

impl DemPair {
    /// The DEM's `property` for `case`: the thermal DEM for the conduction problem, the
    /// lattice for the others.
    pub fn value(&self, case: &Case, property: Property) -> Result<f64> {
        use crate::core::method::Method;
        let answer = match case.problem {
            Problem::Thermal => self.thermal.solve(case)?,
            _ => self.elastic.solve(case)?,
        };
        answer.get(property).ok_or_else(|| {
            crate::core::error::Error::numerical(format!("no {} in the DEM", property.name()))
        })
    }
}

impl Setup {
    /// The thermal and elastic DEM of the run's settings on `packing`, with the lattice
    /// settings `elastic`, sharing `context` (the studies that vary the packing).
    pub fn dem_methods(
        &self,
        packing: PackingConfig,
        elastic: DemElasticConfig,
        context: &std::sync::Arc<crate::core::context::RunContext>,
    ) -> DemPair {
        let thermal = crate::stages::dem::thermal::DemThermal::new(
            self.dem_thermal.clone(),
            packing.clone(),
            &self.homogeneous_test,
        )
        .in_context(context);
        let elastic =
            crate::stages::dem::elastic::DemElastic::new(packing, elastic).in_context(context);
        DemPair { thermal, elastic }
    }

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
/// output folder), the figures for the report to render, and its Markdown section
/// (figures and files linked by name).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StudyOutput {
    pub files: Vec<String>,
    pub figures: Vec<Figure>,
    pub report: String,
}

impl StudyOutput {
    /// Writes `bytes` as `input.out/name` (atomically) and lists the file.
    pub fn write(&mut self, input: &StudyInput<'_>, name: &str, bytes: &[u8]) -> Result<()> {
        crate::core::io::write_atomic(&input.out.join(name), bytes)?;
        self.files.push(name.to_string());
        Ok(())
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

/// Every study, in report order.
pub const STUDIES: [Study; 10] = [
    Study {
        name: "packing",
        settings: packing::settings,
        source: packing::SOURCE,
        reads: &[],
        run: packing::run,
    },
    Study {
        name: "tessellation",
        settings: tessellation::settings,
        source: tessellation::SOURCE,
        reads: &[],
        run: tessellation::run,
    },
    Study {
        name: "fem",
        settings: fem::settings,
        source: fem::SOURCE,
        reads: &["fem", "fem-periodic"],
        run: fem::run,
    },
    Study {
        name: "fft",
        settings: fft::settings,
        source: fft::SOURCE,
        reads: &[],
        run: fft::run,
    },
    Study {
        name: "dem_thermal",
        settings: dem_thermal::settings,
        source: dem_thermal::SOURCE,
        reads: &["dem"],
        run: dem_thermal::run,
    },
    Study {
        name: "dem_elastic",
        settings: dem_elastic::settings,
        source: dem_elastic::SOURCE,
        reads: &["dem"],
        run: dem_elastic::run,
    },
    Study {
        name: "dem_periodic",
        settings: dem_periodic::settings,
        source: dem_periodic::SOURCE,
        reads: &["fem", "fem-periodic"],
        run: dem_periodic::run,
    },
    Study {
        name: "dem_walls",
        settings: dem_periodic::settings_walls,
        source: dem_periodic::SOURCE,
        reads: &["fem", "fem-periodic"],
        run: dem_periodic::run_walls,
    },
    Study {
        name: "dem_seeds",
        settings: dem_seeds::settings,
        source: dem_seeds::SOURCE,
        reads: &["fem", "fem-periodic"],
        run: dem_seeds::run,
    },
    Study {
        name: "dem_ligaments",
        settings: dem_ligaments::settings,
        source: dem_ligaments::SOURCE,
        reads: &[],
        run: dem_ligaments::run,
    },
];
