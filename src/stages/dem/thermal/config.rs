//! The thermal DEM's settings: the `[dem_thermal]` section of a configuration, its
//! choices and their checks. Kept apart from the solver (imports of the core and the
//! shared DEM settings only), so that code holding the settings without solving (a
//! study's setup) does not depend on the solver's code.

use serde::{Deserialize, Serialize};

use crate::core::error::{require_positive, Error, Result};

/// Steady (direct sparse solve) or transient (explicit eq. 5) solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThermalSolver {
    Steady,
    Transient,
}

impl crate::core::choice::Choice for ThermalSolver {
    const NAMES: &'static [(Self, &'static str)] = &[
        (ThermalSolver::Steady, "steady"),
        (ThermalSolver::Transient, "transient"),
    ];
}

impl ThermalSolver {
    /// Name reported in `info.solver`.
    pub fn name(&self) -> &'static str {
        match self {
            ThermalSolver::Steady => "steady-cholesky",
            ThermalSolver::Transient => "transient-explicit",
        }
    }
}

pub use crate::stages::dem::config::InterfaceRule;

/// Where the imposed temperatures act.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryRule {
    /// Through the wall faces of the boundary cells, conductance s_wall e lambda / (centre
    /// to wall distance): a linear field is reproduced exactly.
    WallFaces,
    /// The paper's reading: the particles whose cells touch the bottom or top wall are
    /// held at the wall temperature.
    Particles,
}

impl crate::core::choice::Choice for BoundaryRule {
    const NAMES: &'static [(Self, &'static str)] = &[
        (BoundaryRule::WallFaces, "wall-faces"),
        (BoundaryRule::Particles, "particles"),
    ];
}

/// Estimate of the explicit scheme's stability limit dt < 2 / lambda_max(C^-1 K).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StabilityEstimate {
    /// Gershgorin bound on lambda_max: a guaranteed-stable step (up to 2x conservative).
    Gershgorin,
    /// Power iteration: a sharp estimate from below; keep the safety factor below 1.
    Power,
}

impl crate::core::choice::Choice for StabilityEstimate {
    const NAMES: &'static [(Self, &'static str)] = &[
        (StabilityEstimate::Gershgorin, "gershgorin"),
        (StabilityEstimate::Power, "power"),
    ];
}

/// Parameters of the DEM thermal model.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DemThermalConfig {
    pub solver: ThermalSolver,
    pub interface: InterfaceRule,
    pub boundary: BoundaryRule,
    /// Stability estimate of the explicit scheme.
    pub stability: StabilityEstimate,
    /// dt = safety_factor * 2 / lambda_max, in (0, 1].
    pub safety_factor: f64,
    /// A forced explicit time step (s); an error if above the stability limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// Stationary state of the explicit scheme: max_i |dT_i/dt| L^2 / (pi^2 alpha_min)
    /// <= tolerance * |Delta T| (the remaining deviation, relative to Delta T).
    pub stationary_tolerance: f64,
    /// Step limit of the explicit scheme (an error when reached).
    pub max_steps: u64,
}

impl Default for DemThermalConfig {
    fn default() -> Self {
        DemThermalConfig {
            solver: ThermalSolver::Steady,
            interface: InterfaceRule::MatrixBound,
            boundary: BoundaryRule::WallFaces,
            stability: StabilityEstimate::Gershgorin,
            safety_factor: 0.9,
            time_step: None,
            stationary_tolerance: 1e-9,
            max_steps: 100_000_000,
        }
    }
}

impl DemThermalConfig {
    /// Checks 0 < safety_factor <= 1, time_step > 0 if set, 0 < stationary_tolerance < 1,
    /// max_steps > 0.
    pub fn validate(&self) -> Result<()> {
        if !(self.safety_factor > 0.0 && self.safety_factor <= 1.0) {
            return Err(Error::invalid(format!(
                "dem_thermal.safety_factor must lie in (0, 1], got {}",
                self.safety_factor
            )));
        }
        if let Some(dt) = self.time_step {
            require_positive("dem_thermal.time_step", dt)?;
        }
        if !(self.stationary_tolerance > 0.0 && self.stationary_tolerance < 1.0) {
            return Err(Error::invalid(format!(
                "dem_thermal.stationary_tolerance must lie in (0, 1), got {}",
                self.stationary_tolerance
            )));
        }
        if self.max_steps == 0 {
            return Err(Error::invalid("dem_thermal.max_steps must be > 0"));
        }
        Ok(())
    }
}
