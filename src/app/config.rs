//! Every parameter of a run in one TOML file, with the paper's values as defaults.
//!
//! Each stage owns its section type (`packing`, `dem_thermal`, `dem_elastic`, `fft`, `fem`);
//! this file only gathers them. Unknown keys are rejected so that a typo is an error.

use serde::{Deserialize, Serialize};

use crate::core::case::{Case, Cell, HomogeneousTestConfig, Material, Problem};
use crate::core::error::{Error, Result};

/// The paper's 13 contrasts (Table 2 columns).
pub const PAPER_CONTRASTS: [f64; 13] = [
    0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0,
];

/// The fibre's properties that the contrast does not set.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct InclusionConfig {
    /// Poisson ratio of the fibre (paper: 0.3, as the matrix).
    pub poisson: f64,
}

impl Default for InclusionConfig {
    fn default() -> Self {
        InclusionConfig { poisson: 0.3 }
    }
}

/// The contrast sweep.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SweepConfig {
    /// Contrasts c = lambda_i/lambda_m = E_i/E_m.
    pub contrasts: Vec<f64>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            contrasts: PAPER_CONTRASTS.to_vec(),
        }
    }
}

/// Overrides of the `--quick` profile (CI): smaller discretizations, wider bands.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct QuickConfig {
    /// Particles of the DEM packing.
    pub particles: usize,
    /// FFT grid N (N pixels along x, about N Ly / Lx along y).
    pub fft_resolution: usize,
    /// FE mesh n (2 n^2 triangles).
    pub fem_mesh_n: usize,
}

impl Default for QuickConfig {
    fn default() -> Self {
        QuickConfig {
            particles: 1000,
            fft_resolution: 256,
            fem_mesh_n: 100,
        }
    }
}

/// The whole configuration (`demhom config --print-default`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The cell: its kind and how it is made (the paper's cell by default).
    pub cell: crate::stages::microstructure::CellSpec,
    /// Matrix phase (paper Table 1 and section "Elastic properties").
    pub matrix: MatrixConfig,
    pub inclusion: InclusionConfig,
    pub sweep: SweepConfig,
    pub homogeneous_test: HomogeneousTestConfig,
    pub packing: crate::stages::packing::PackingConfig,
    pub dem_thermal: crate::stages::dem::thermal::DemThermalConfig,
    pub dem_elastic: crate::stages::dem::elastic::DemElasticConfig,
    pub fft: crate::stages::fft::FftConfig,
    pub fem: crate::stages::fem::FemConfig,
    pub quick: QuickConfig,
}

/// The matrix material with the paper's values.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct MatrixConfig {
    /// W/(m K). Paper: 30.
    pub conductivity: f64,
    /// kg/m^3. Paper: 2600.
    pub density: f64,
    /// J/(kg K). Paper: 900.
    pub specific_heat: f64,
    /// Pa. Paper: 65 GPa.
    pub young: f64,
    /// Paper: 0.3.
    pub poisson: f64,
}

impl Default for MatrixConfig {
    fn default() -> Self {
        MatrixConfig {
            conductivity: 30.0,
            density: 2600.0,
            specific_heat: 900.0,
            young: 65e9,
            poisson: 0.3,
        }
    }
}

impl Config {
    /// Reads a TOML file; missing keys take the defaults, unknown keys are errors.
    pub fn from_file(path: &std::path::Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Config::from_toml(&text).map_err(|e| match e {
            Error::InvalidInput(m) => Error::invalid(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses TOML text and validates it.
    pub fn from_toml(text: &str) -> Result<Config> {
        let config: Config = toml::from_str(text).map_err(|e| {
            Error::invalid(format!("malformed config: {}", e.message()).replace('\n', " "))
        })?;
        config.validate()?;
        Ok(config)
    }

    /// The default configuration as TOML.
    pub fn default_toml() -> String {
        toml::to_string_pretty(&Config::default()).expect("the default config serializes")
    }

    /// The cell, generated or read as `[cell]` says (a random cell is grown, a file
    /// read, at each call: build it once per run).
    pub fn cell(&self) -> Result<Cell> {
        self.cell.build()
    }

    /// The configured cell or box ([`crate::stages::microstructure::CellSpec::build_domain`]).
    pub fn domain(&self) -> Result<crate::core::case::Domain> {
        self.cell.build_domain()
    }

    /// The matrix material.
    pub fn matrix(&self) -> Material {
        let m = &self.matrix;
        Material {
            conductivity: m.conductivity,
            density: m.density,
            specific_heat: m.specific_heat,
            young: m.young,
            poisson: m.poisson,
        }
    }

    /// The case at `contrast` for `problem` on the configured cell.
    pub fn case(&self, problem: Problem, contrast: f64) -> Result<Case> {
        self.case_on(self.domain()?, problem, contrast)
    }

    /// The case at `contrast` for `problem` on `cell`, with the configured phases.
    pub fn case_on(
        &self,
        domain: impl Into<crate::core::case::Domain>,
        problem: Problem,
        contrast: f64,
    ) -> Result<Case> {
        Case::single_inclusion(
            domain,
            self.matrix(),
            self.inclusion.poisson,
            contrast,
            problem,
        )
    }

    /// The homogeneous case (contrast 1) for `problem`.
    pub fn homogeneous_case(&self, problem: Problem) -> Result<Case> {
        self.case(problem, 1.0)
    }

    /// The settings of the studies.
    pub fn setup(&self) -> Result<crate::studies::Setup> {
        Ok(self.setup_on(self.cell()?))
    }

    /// The settings of the studies on the cell `cell` (built once by the caller).
    pub fn setup_on(&self, cell: Cell) -> crate::studies::Setup {
        crate::studies::Setup {
            cell,
            matrix: self.matrix(),
            inclusion_poisson: self.inclusion.poisson,
            contrasts: self.sweep.contrasts.clone(),
            homogeneous_test: self.homogeneous_test.clone(),
            // The studies choose their own seeds; `packing.seeds` is the DEM rows' ensemble.
            packing: crate::stages::packing::PackingConfig {
                seeds: Vec::new(),
                ..self.packing.clone()
            },
            dem_thermal: self.dem_thermal.clone(),
            dem_elastic: self.dem_elastic.clone(),
            fem: self.fem.clone(),
            fft: self.fft.clone(),
            extended: false,
        }
    }

    /// Applies the `--quick` profile's overrides.
    pub fn quick(mut self) -> Config {
        self.packing.particles = self.quick.particles;
        self.fft.resolution = self.quick.fft_resolution;
        self.fem.mesh_n = self.quick.fem_mesh_n;
        self
    }

    /// Checks every section.
    pub fn validate(&self) -> Result<()> {
        self.domain()?;
        self.matrix().validate("matrix")?;
        let mut inclusion = self.matrix();
        inclusion.poisson = self.inclusion.poisson;
        inclusion.validate("inclusion")?;
        if self.sweep.contrasts.is_empty() {
            return Err(Error::invalid("sweep.contrasts is empty"));
        }
        for &c in &self.sweep.contrasts {
            crate::core::error::require_positive("contrast", c)?;
        }
        let h = &self.homogeneous_test;
        if !(h.t_bottom.is_finite() && h.t_top.is_finite() && h.t_initial.is_finite()) {
            return Err(Error::invalid(
                "homogeneous_test temperatures must be finite",
            ));
        }
        if h.t_top == h.t_bottom {
            return Err(Error::invalid(
                "homogeneous_test: Delta T = t_top - t_bottom must not be 0",
            ));
        }
        for &t in &h.profile_times {
            if !(t.is_finite() && t >= 0.0) {
                return Err(Error::invalid(format!(
                    "profile time {t} must be finite and >= 0"
                )));
            }
        }
        self.packing.validate()?;
        self.dem_thermal.validate()?;
        self.dem_elastic.validate()?;
        self.fft.validate()?;
        self.fem.validate()?;
        Ok(())
    }
}
