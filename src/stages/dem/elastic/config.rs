//! The beam lattice's settings: the `[dem_elastic]` section of a configuration, its
//! choices (solver, microscopic parameters, interface and section rules) and their
//! checks. Kept apart from the solver (imports of the core and the shared DEM settings
//! only), so that code holding the settings without solving (a study's setup) does not
//! depend on the solver's code.

use serde::{Deserialize, Serialize};

use crate::core::case::TopEdge;
use crate::core::error::{Error, Result};
pub use crate::stages::dem::config::InterfaceRule;

/// Static (sparse direct) or explicit (damped velocity Verlet, eqs. 8-9) solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ElasticSolver {
    Static,
    Explicit,
}

impl crate::core::choice::Choice for ElasticSolver {
    const NAMES: &'static [(Self, &'static str)] = &[
        (ElasticSolver::Static, "static"),
        (ElasticSolver::Explicit, "explicit"),
    ];
}

impl ElasticSolver {
    /// `static` or `explicit`.
    pub fn name(&self) -> &'static str {
        match self {
            ElasticSolver::Static => "static",
            ElasticSolver::Explicit => "explicit",
        }
    }
}

/// The keyword `"calibrate"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Calibrate {
    Calibrate,
}

/// A microscopic parameter: a number, or `"calibrate"` (found on the homogeneous packing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MicroParameter {
    Value(f64),
    Calibrate(Calibrate),
}

impl MicroParameter {
    /// The number, if given.
    pub fn value(&self) -> Option<f64> {
        match self {
            MicroParameter::Value(v) => Some(*v),
            MicroParameter::Calibrate(_) => None,
        }
    }

    /// Parses a number or `calibrate`.
    pub fn parse(text: &str) -> std::result::Result<MicroParameter, String> {
        if text.eq_ignore_ascii_case("calibrate") {
            return Ok(MicroParameter::Calibrate(Calibrate::Calibrate));
        }
        text.parse::<f64>()
            .map(MicroParameter::Value)
            .map_err(|_| format!("expected a number or 'calibrate', got '{text}'"))
    }
}

/// Parameters of the DEM beam lattice.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DemElasticConfig {
    /// Solver of the tests: `static` (sparse Cholesky, the sweeps) or `explicit`.
    pub solver: ElasticSolver,
    /// Dimensionless beam radius r_mu of eq. 6 in (0, 1], or `"calibrate"` (nu_M = nu_m).
    pub r_mu: MicroParameter,
    /// Beam modulus E_mu of the matrix (Pa), or `"calibrate"` (E_M = E_m). The fibre's
    /// beams take E_mu times the contrast.
    pub e_mu: MicroParameter,
    /// Rule for bonds between phases: `matrix-bound` (default: series half-beams for a
    /// stiffer fibre, the Voigt mean of the segment for a softer one), `series` (two
    /// half-beams split at the fibre circle) or `harmonic`.
    pub interface: InterfaceRule,
    /// Height of the beam sections: `radii` (eq. 6, h = r_mu (R_i + R_j) / 2; the
    /// default) or `face` (h = r_mu s_ij, the shared Voronoi face length).
    pub section: SectionRule,
    /// Top edge of the tension test in the sweeps of the report's artifacts (the command
    /// line's `--top` sets the problem of `demhom elastic` itself).
    pub top: TopEdge,
    /// Imposed strain delta / L of the tests (dimensionless; the lattice is linear).
    pub strain: f64,
    /// Explicit solver: damping ratio zeta of the viscous damping c = 2 zeta omega_0 m.
    pub damping_ratio: f64,
    /// Explicit solver: time step as a fraction of the stability limit 2 / omega_max.
    pub explicit_safety: f64,
    /// Explicit solver: loading ramp duration in periods 2 pi / omega_0.
    pub ramp_periods: f64,
    /// Explicit solver: equilibrium when ||F_free|| <= tolerance ||F_prescribed||.
    pub explicit_tolerance: f64,
    /// Explicit solver: step limit.
    pub explicit_max_steps: usize,
    /// Calibration map: r_mu values (paper: [0.1, 0.9]).
    pub calibration_r_mu: Vec<f64>,
    /// Calibration map: E_mu values (Pa) (paper: [2, 1000] GPa).
    pub calibration_e_mu: Vec<f64>,
    /// Folder for a VTK file of every solved case (displacement, Love-Weber stress).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vtk_dir: Option<String>,
}

impl Default for DemElasticConfig {
    fn default() -> Self {
        DemElasticConfig {
            solver: ElasticSolver::Static,
            r_mu: MicroParameter::Calibrate(Calibrate::Calibrate),
            e_mu: MicroParameter::Calibrate(Calibrate::Calibrate),
            interface: InterfaceRule::MatrixBound,
            section: SectionRule::Radii,
            top: TopEdge::Plane,
            strain: 1e-3,
            damping_ratio: 1.0,
            explicit_safety: 0.9,
            ramp_periods: 0.5,
            explicit_tolerance: 1e-7,
            explicit_max_steps: 5_000_000,
            calibration_r_mu: vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],
            calibration_e_mu: [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0]
                .iter()
                .map(|g| g * 1e9)
                .collect(),
            vtk_dir: None,
        }
    }
}

impl DemElasticConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if let Some(r) = self.r_mu.value() {
            if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                return Err(Error::invalid(format!(
                    "dem_elastic.r_mu must lie in (0, 1], got {r}"
                )));
            }
        }
        if let Some(e) = self.e_mu.value() {
            crate::core::error::require_positive("dem_elastic.e_mu (Pa)", e)?;
        }
        if !(self.strain.is_finite() && self.strain != 0.0 && self.strain.abs() < 0.1) {
            return Err(Error::invalid(format!(
                "dem_elastic.strain (delta / L) must be non-zero, finite and below 0.1, got {}",
                self.strain
            )));
        }
        crate::core::error::require_positive("dem_elastic.damping_ratio", self.damping_ratio)?;
        if !(self.explicit_safety > 0.0 && self.explicit_safety < 1.0) {
            return Err(Error::invalid(format!(
                "dem_elastic.explicit_safety must lie in (0, 1), got {}",
                self.explicit_safety
            )));
        }
        crate::core::error::require_positive("dem_elastic.ramp_periods", self.ramp_periods)?;
        crate::core::error::require_positive(
            "dem_elastic.explicit_tolerance",
            self.explicit_tolerance,
        )?;
        if self.explicit_max_steps == 0 {
            return Err(Error::invalid("dem_elastic.explicit_max_steps must be > 0"));
        }
        if self.calibration_r_mu.len() < 2 || self.calibration_e_mu.is_empty() {
            return Err(Error::invalid(
                "dem_elastic: the calibration map needs at least 2 r_mu and 1 E_mu values",
            ));
        }
        for &r in &self.calibration_r_mu {
            if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                return Err(Error::invalid(format!(
                    "dem_elastic.calibration_r_mu values must lie in (0, 1], got {r}"
                )));
            }
        }
        for &e in &self.calibration_e_mu {
            crate::core::error::require_positive("dem_elastic.calibration_e_mu (Pa)", e)?;
        }
        Ok(())
    }
}

/// How the height h of a bond's beam section is set.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum SectionRule {
    /// The paper's eq. 6: h = r_mu (R_i + R_j) / 2 from the two particle radii.
    #[default]
    Radii,
    /// h = r_mu s_ij, proportional to the shared Voronoi face length s_ij, as in
    /// rigid-body-spring networks: the axial stiffness E e s_ij / d_ij of every bond is
    /// then that of the Voronoi tessellation, whose normal springs carry a uniform strain
    /// as a uniform stress.
    Face,
}

impl crate::core::choice::Choice for SectionRule {
    const NAMES: &'static [(Self, &'static str)] =
        &[(SectionRule::Radii, "radii"), (SectionRule::Face, "face")];
}
