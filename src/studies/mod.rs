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
use crate::core::table::Table;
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
    /// The extended profile (`reproduce --extended`): the studies' largest particle
    /// counts, beyond the default run's.
    #[serde(default)]
    pub extended: bool,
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

impl DemPair {
    /// The DEM's `properties[k]` for `cases[k]`, every case of one problem solved as one
    /// sweep of its method (the packing, the calibration and the symbolic factorization
    /// shared across the contrasts).
    pub fn values(&self, cases: &[Case], properties: &[Property]) -> Result<Vec<f64>> {
        use crate::core::method::Method;
        let answers: Vec<std::sync::Mutex<Option<Result<f64>>>> =
            cases.iter().map(|_| std::sync::Mutex::new(None)).collect();
        for thermal in [true, false] {
            let picked: Vec<usize> = (0..cases.len())
                .filter(|&k| (cases[k].problem == Problem::Thermal) == thermal)
                .collect();
            if picked.is_empty() {
                continue;
            }
            let group: Vec<Case> = picked.iter().map(|&k| cases[k].clone()).collect();
            let done = |i: usize, answer: Result<crate::core::case::Effective>| {
                let k = picked[i];
                let value = answer.and_then(|a| {
                    a.get(properties[k]).ok_or_else(|| {
                        crate::core::error::Error::numerical(format!(
                            "no {} in the DEM",
                            properties[k].name()
                        ))
                    })
                });
                *answers[k].lock().unwrap_or_else(|p| p.into_inner()) = Some(value);
            };
            if thermal {
                self.thermal.solve_sweep(&group, &done);
            } else {
                self.elastic.solve_sweep(&group, &done);
            }
        }
        answers
            .into_iter()
            .map(|a| {
                a.into_inner()
                    .unwrap_or_else(|p| p.into_inner())
                    .unwrap_or_else(|| {
                        Err(crate::core::error::Error::numerical(
                            "a DEM case was not solved",
                        ))
                    })
            })
            .collect()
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

/// The FE of the studies' references: conforming mesh (fibres as mesh edges), curved P2
/// elements, h = 0.03 of the cell width with the refinement check at h / 2, whose
/// Richardson estimate is each value's stated error; quick: h = 0.06 without the check.
/// The paper's FE rows (the contrast tables) keep the structured mesh of the cases.
pub fn reference_fem(quick: bool) -> FemConfig {
    FemConfig {
        mesh: crate::stages::fem::MeshKind::Conforming,
        element: crate::stages::fem::ElementKind::P2,
        mesh_size: Some(if quick { 0.06 } else { 0.03 }),
        refine_check: !quick,
        ..FemConfig::default()
    }
}

/// An FE reference value: the value and the error the FE states for it (absolute, the
/// Richardson estimate of the refinement check; `None` without the check).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub value: f64,
    pub error_estimate: Option<f64>,
}

impl StudyInput<'_> {
    /// The FE reference of `case`'s `property` ([`reference_fem`]): periodic when
    /// `periodic`, else with the DEM-style conditions of the plate. Solved once per run
    /// context, so every study asking for the same case shares the solve.
    pub fn fe_reference(
        &self,
        case: &Case,
        property: Property,
        periodic: bool,
    ) -> Result<Reference> {
        use crate::core::method::Method;
        let fem = crate::stages::fem::FemMethod::new(
            reference_fem(self.quick),
            periodic,
            &self.setup.homogeneous_test,
        )
        .in_context(self.context);
        let answer = fem.solve(case)?;
        let value = answer.get(property).ok_or_else(|| {
            crate::core::error::Error::numerical(format!(
                "no {} in the FE reference",
                property.name()
            ))
        })?;
        let name = format!("{property:?}").to_lowercase();
        let error_estimate = answer
            .info
            .extra
            .get(&format!("error_estimate_{name}"))
            .copied();
        Ok(Reference {
            value,
            error_estimate,
        })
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

#[cfg(test)]
mod tests {
    use super::*;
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
            let r = input
                .fe_reference(&case, Property::Conductivity, true)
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
            let dem = setup.dem_methods(packing, setup.dem_elastic.clone(), &context);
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
