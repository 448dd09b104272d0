//! The FFT solver's settings: the `[fft]` section of a configuration, its choices, the
//! stopping rule and their checks. Kept apart from the solver (imports of the core
//! only), so that code holding the settings without solving (a study's setup) does not
//! depend on the solver's code.

use serde::{Deserialize, Serialize};

use crate::core::choice::Choice;
use crate::core::error::{Error, Result};

/// Pixel map of the cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PixelRule {
    /// A pixel takes the phase of its centre (the paper's rule).
    Centre,
    /// Pixels cut by the fibre boundary mix both phases (laminate rule).
    Composite,
}

impl crate::core::choice::Choice for PixelRule {
    const NAMES: &'static [(Self, &'static str)] = &[
        (PixelRule::Centre, "centre"),
        (PixelRule::Composite, "composite"),
    ];
}

/// Iterative scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Moulinec-Suquet basic fixed-point scheme.
    Basic,
    /// Eyre-Milton accelerated scheme.
    EyreMilton,
    /// Conjugate gradient on the Lippmann-Schwinger equation.
    Cg,
}

impl crate::core::choice::Choice for Scheme {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Scheme::Basic, "basic"),
        (Scheme::EyreMilton, "eyre-milton"),
        (Scheme::Cg, "cg"),
    ];
}

/// What the tolerance of a solve bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Stopping {
    /// `energy` for CG, `equilibrium` for the other schemes (left out of the settings).
    #[default]
    Auto,
    /// The equilibrium (and, Eyre-Milton, compatibility) error of the iterate.
    Equilibrium,
    /// CG only: the bound of the relative error of the energy E . C_eff E of the unit
    /// load, that is of the effective value that load gives (`solver::EnergyMonitor`).
    Energy,
}

impl crate::core::choice::Choice for Stopping {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Stopping::Auto, "auto"),
        (Stopping::Equilibrium, "equilibrium"),
        (Stopping::Energy, "energy"),
    ];
}

impl Stopping {
    /// True for `auto` (left out of the settings).
    pub fn is_auto(&self) -> bool {
        *self == Stopping::Auto
    }

    /// The rule `scheme` runs under: `auto` resolved.
    pub fn resolve(self, scheme: Scheme) -> Stopping {
        match (self, scheme) {
            (Stopping::Auto, Scheme::Cg) => Stopping::Energy,
            (Stopping::Auto, _) => Stopping::Equilibrium,
            (rule, _) => rule,
        }
    }
}

/// Parameters of the FFT solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FftConfig {
    /// Grid resolution N >= 8 (any N, not only powers of two): a cell Lx x Ly gets
    /// nx = N pixels along x and, along y, the integer nearest to N Ly / Lx with no prime
    /// factor above 7 (ny = N for a square cell; ny must be >= 8), pixels hx = Lx / nx by
    /// hy = Ly / ny. Paper: 1024 (square cell).
    pub resolution: usize,
    /// Pixel map: `centre` (the paper's) or `composite` (laminate boundary pixels).
    pub pixels: PixelRule,
    /// Iterative scheme: `eyre-milton` (default, the paper's), `basic` or `cg`.
    pub scheme: Scheme,
    /// Relative tolerance (dimensionless), default 1e-6: with the `equilibrium` rule on
    /// the equilibrium error (RMS divergence of the flux or stress over its mean, length
    /// unit sqrt(Lx Ly): the cell side of a square) and, for Eyre-Milton, on the
    /// compatibility error; with the `energy` rule on the estimated relative error of
    /// each unit load's energy, i.e. of the diagonal effective value it gives (an
    /// off-diagonal term read from the same load converges like the square root of it).
    pub tolerance: f64,
    /// What the tolerance bounds: `auto` (default: `energy` for CG, `equilibrium`
    /// otherwise), `equilibrium` or `energy` (CG only). Left out of the settings when
    /// `auto`.
    #[serde(skip_serializing_if = "Stopping::is_auto")]
    pub stopping: Stopping,
    /// Iteration limit (Green-operator applications per load); reaching it is an error.
    pub max_iterations: usize,
    /// Solve every unit load and report the full tensor. When false (default) and the
    /// cell is the centred single fibre of a square (kind `single` or `square-array`, see
    /// [`crate::core::case::Cell::is_centred_fibre`]), only the loads the answer needs are solved, the rest
    /// following exactly from the square symmetry of its pixel map (mirror: no
    /// normal-shear coupling and lambda_xy = 0; 90-degree rotation: lambda_xx = lambda_yy,
    /// C11 = C22): thermal solves the y gradient, tension the x strain, shear the shear
    /// strain. Every other cell always solves every unit load (2 thermal, 3 elastic).
    pub full_tensor: bool,
    /// Gradient operator: `fourier` (default: the continuous Green operator, every
    /// scheme), or the finite differences `rotated` or `staggered` ([`super::discrete`]),
    /// solved by `cg` only, which also take contrast 0 (primal form) and inf (dual form)
    /// with centre pixels. Left out of the settings when `fourier`.
    #[serde(skip_serializing_if = "Discretization::is_fourier")]
    pub discretization: Discretization,
    /// Also solve at N/2 and N/4 (the grids of the same cell with twice and four times the
    /// pixel side) and state the observed convergence order and the Richardson estimate
    /// of the error of the value at N (`error_estimate`, `observed_order`, `converged`).
    /// Left out of the settings when false.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub refine_check: bool,
    /// The voxel grid and scheme of a 3D box (`[fft.box]`); the tolerance, stopping rule
    /// and iteration limit above serve both. Left out of the settings when default.
    #[serde(rename = "box", skip_serializing_if = "BoxGridConfig::is_default")]
    pub box_grid: BoxGridConfig,
}

/// How the FFT discretizes a 3D box.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct BoxGridConfig {
    /// Voxels along x, >= 8 (the other axes follow the periods, as in 2D). Default 128.
    pub resolution: usize,
    /// Voxel map: `composite` (default: exact sphere volume per cut voxel, laminate law
    /// along the radial normal) or `centre`.
    pub voxels: PixelRule,
    /// Iterative scheme: `cg` (default), `eyre-milton` or `basic`.
    pub scheme: Scheme,
    /// Also solve at N/2 and N/4 and state the Richardson estimate of the error of each
    /// value (as `fft.refine_check` does in 2D). Default true: every 3D answer carries
    /// its estimate, at about 1/7 more cost.
    pub refine_check: bool,
}

impl Default for BoxGridConfig {
    fn default() -> Self {
        BoxGridConfig {
            resolution: 128,
            voxels: PixelRule::Composite,
            scheme: Scheme::Cg,
            refine_check: true,
        }
    }
}

impl BoxGridConfig {
    /// True for the default settings.
    pub fn is_default(&self) -> bool {
        *self == BoxGridConfig::default()
    }
}

impl Default for FftConfig {
    fn default() -> Self {
        FftConfig {
            resolution: 1024,
            pixels: PixelRule::Centre,
            scheme: Scheme::EyreMilton,
            tolerance: 1e-6,
            stopping: Stopping::Auto,
            max_iterations: 10_000,
            full_tensor: false,
            refine_check: false,
            discretization: Discretization::Fourier,
            box_grid: BoxGridConfig::default(),
        }
    }
}

impl FftConfig {
    /// The stopping rule of these settings.
    pub fn options(&self) -> SolveOptions {
        SolveOptions {
            scheme: self.scheme,
            stopping: self.stopping.resolve(self.scheme),
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
        }
    }

    /// Checks N >= 8, tolerance > 0, max_iterations > 0.
    pub fn validate(&self) -> Result<()> {
        if self.resolution < 8 {
            return Err(Error::invalid(format!(
                "fft resolution must be >= 8, got {}",
                self.resolution
            )));
        }
        crate::core::error::require_positive("fft tolerance", self.tolerance)?;
        if self.max_iterations == 0 {
            return Err(Error::invalid("fft max_iterations must be > 0"));
        }
        if self.box_grid.resolution < 8 {
            return Err(Error::invalid(format!(
                "fft box resolution must be >= 8, got {}",
                self.box_grid.resolution
            )));
        }
        if self.stopping == Stopping::Energy && self.scheme != Scheme::Cg {
            return Err(Error::invalid(format!(
                "fft: the energy stopping rule needs --scheme cg (the {} iterates are not \
                 energy minimizers); use --stopping equilibrium",
                self.scheme.choice_name()
            )));
        }
        if !self.discretization.is_fourier() && self.scheme != Scheme::Cg {
            return Err(Error::invalid(format!(
                "fft: the {} discretization is solved by conjugate gradient only; use \
                 --scheme cg (or --discretization fourier for {})",
                self.discretization.choice_name(),
                self.scheme.choice_name()
            )));
        }
        Ok(())
    }
}

/// The gradient (strain) operator of the FFT solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Discretization {
    /// The continuous Fourier derivative (Moulinec-Suquet Green operator); contrast 0
    /// and inf refused.
    #[default]
    Fourier,
    /// Willot's rotated finite differences (gradient at pixel centres from corner values).
    Rotated,
    /// The staggered grid (face fluxes, corner shear), see [`super::discrete`].
    Staggered,
    /// Bilinear finite elements on the pixel grid (nodal unknowns, 2 x 2 Gauss points
    /// with a law each), see [`super::nodal`].
    Nodal,
}

impl crate::core::choice::Choice for Discretization {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Discretization::Fourier, "fourier"),
        (Discretization::Rotated, "rotated"),
        (Discretization::Staggered, "staggered"),
        (Discretization::Nodal, "nodal"),
    ];
}

impl Discretization {
    /// True for the default `fourier` (left out of the settings so that existing
    /// settings hashes stay unchanged).
    pub fn is_fourier(&self) -> bool {
        *self == Discretization::Fourier
    }
}

/// Stopping rule of a solve.
#[derive(Debug, Clone, Copy)]
pub struct SolveOptions {
    pub scheme: Scheme,
    /// What the tolerance bounds: the equilibrium (and compatibility) error, or (CG only)
    /// the relative error of the energy, i.e. of the effective value the load gives.
    /// [`Stopping::Auto`] is taken as the equilibrium rule.
    pub stopping: Stopping,
    /// Relative tolerance, > 0 (dimensionless).
    pub tolerance: f64,
    /// Green-operator applications allowed; reaching it without convergence is an error.
    pub max_iterations: usize,
}
