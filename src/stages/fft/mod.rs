//! FFT-based homogenization of the periodic cell: Moulinec-Suquet,
//! Eyre-Milton and conjugate-gradient solvers of the Lippmann-Schwinger equation for
//! scalar conductivity and plane-stress elasticity on an nx x ny pixel grid of any
//! periodic cell: circles (any number, crossing the cell boundary) or a phase image, in a
//! square or a rectangle Lx x Ly (nx = N, ny the fast FFT length nearest N Ly / Lx, see [`FftConfig`]).
//!
//! - [`pixels`]: pixel maps (centre-inside and composite laminate pixels);
//! - [`transform`]: the r2c/c2r transform engine (plans and buffers made once, rayon);
//! - [`solver`]: the three schemes, their reference media and stopping rules (the
//!   continuous, `fourier`, Green operator);
//! - [`discrete`]: the `rotated` and `staggered` finite-difference discretizations solved
//!   by CG in a primal (gradient / strain) or dual (flux / stress) form, which also
//!   answer contrast 0 (pores) and inf (rigid or perfectly conducting fibres); the
//!   method's path through them is in `finite_difference.rs`;
//! - [`FftMethod`]: the `fft` method of the harness (row `FFT`).
//!
//! Accuracy against the exact square-array value is measured by the report (the
//! conductivity table's relative differences) and by `tests/fft_accuracy.rs`; other
//! cells (hexagonal against Rayleigh, shifted and rotated random cells, images) by
//! `tests/microstructure_fft.rs`.
//!
//! The answers: the thermal value is lambda_yy / lambda_m, the tension test (top edge
//! `plane`) is the uniaxial stress E_x = 1/S11, nu_xy = -S12/S11, and the shear test is
//! G = 1/S66, all from the periodic effective tensor (returned in `Effective::tensor`).
//! Only for the centred single fibre of a square cell (kinds `single` and `square-array`),
//! whose pixel map has the square's symmetry, are some loads left out
//! ([`FftConfig::full_tensor`]); every other cell solves every unit load.

pub mod config;
pub mod discrete;
mod finite_difference;
pub mod nodal;
pub mod pixels;
pub mod progress;
mod solid;
pub mod solver;
pub mod transform;
pub mod voxels;

use crate::core::choice::Choice;

use crate::core::case::{Case, Cell, Effective, Problem, Property, TopEdge};
use crate::core::error::{Error, Result};
use crate::core::fields::{names, FieldKind, Fields};
use crate::core::method::Method;

pub use config::{Discretization, FftConfig, PixelRule, Scheme, SolveOptions, Stopping};
pub use discrete::{DiscreteSolver, Formulation, GridLaws};
pub use pixels::{FibreGeometry, Iso, PixelMap};
pub use solid::box_memory_estimate;
pub use solver::{mandel_to_voigt, LoadField, LoadSolution, Solver, TensorSolution};
pub use voxels::{box_shape, laminate_law, VoxelGeometry};

/// The FFT method of the harness.
pub struct FftMethod {
    config: FftConfig,
    /// True for the `fem-voxel` method: the same solver held to the nodal discretization
    /// (the voxel or pixel finite elements), under its own name.
    voxel_elements: bool,
    /// Where the full stiffness of a cell is kept once solved: the tension and shear
    /// tests of a cell without the square's symmetry both read it, so it is solved once
    /// per cell, phases and contrast.
    context: std::sync::Arc<crate::core::context::RunContext>,
}

/// The full effective stiffness of one solve (Mandel form, Pa) with its solver figures:
/// what the tension and shear tests share.
#[derive(Debug, Clone, Copy)]
struct StiffnessSolve {
    tensor: [[f64; 3]; 3],
    iterations: usize,
    residual: f64,
    energy_error: Option<f64>,
}

impl FftMethod {
    /// The method with the given settings (and a context of its own).
    pub fn new(config: FftConfig) -> FftMethod {
        FftMethod {
            config,
            voxel_elements: false,
            context: crate::core::context::RunContext::shared(),
        }
    }

    /// The `fem-voxel` method: multilinear finite elements on the pixel or voxel grid
    /// (bilinear quadrilaterals in 2D, trilinear hexahedra in 3D) solved by CG with the
    /// FFT preconditioner ([`nodal`]), with the grid, pixel rule, tolerance and error
    /// estimate of `config` and its discretization and schemes set to the nodal one and CG.
    pub fn voxel_elements(mut config: FftConfig) -> FftMethod {
        config.discretization = Discretization::Nodal;
        config.scheme = Scheme::Cg;
        config.box_grid.scheme = Scheme::Cg;
        FftMethod {
            voxel_elements: true,
            ..FftMethod::new(config)
        }
    }

    /// The same method sharing the run's context (the full stiffness of a cell solved
    /// for one elastic test answers the other).
    pub fn in_context(
        mut self,
        context: &std::sync::Arc<crate::core::context::RunContext>,
    ) -> Self {
        self.context = context.clone();
        self
    }
}

/// Plans, buffers and pixel geometry reused by the cases of a sweep.
#[derive(Default)]
struct Workspace {
    geometry: Option<(Cell, FibreGeometry)>,
    thermal: Option<Solver<2>>,
    elastic: Option<Solver<3>>,
    discrete_thermal: Option<DiscreteSolver<2>>,
    discrete_elastic: Option<DiscreteSolver<3>>,
    nodal_thermal: Option<nodal::NodalSolver<2, 1>>,
    nodal_elastic: Option<nodal::NodalSolver<3, 2>>,
    /// The geometry at 2N (the quadrants of the nodal composite laws).
    quadrants: Option<(Cell, FibreGeometry)>,
}

impl Workspace {
    fn geometry(&mut self, cell: &Cell, n: usize) -> Result<&FibreGeometry> {
        let stale = match &self.geometry {
            Some((c, g)) => c != cell || g.resolution != n,
            None => true,
        };
        if stale {
            self.geometry = Some((cell.clone(), FibreGeometry::new(cell, n)?));
        }
        Ok(&self.geometry.as_ref().expect("set above").1)
    }

    /// The geometry of `cell` on its grid of resolution 2 `n`.
    fn quadrants(&mut self, cell: &Cell, n: usize) -> Result<&FibreGeometry> {
        let stale = match &self.quadrants {
            Some((c, g)) => c != cell || g.resolution != 2 * n,
            None => true,
        };
        if stale {
            self.quadrants = Some((cell.clone(), FibreGeometry::new(cell, 2 * n)?));
        }
        Ok(&self.quadrants.as_ref().expect("set above").1)
    }
}

/// Bytes a solve on an `nx` x `ny` grid holds with `components` components per field
/// (2 thermal, 3 elastic), slightly generous. Per pixel: the fibre geometry (flag, area
/// fraction, normal: 25 bytes, twice as the workspace keeps a copy), the law ids
/// (4 bytes), and per component the grid's f64 row buffers, its complex half-spectrum
/// rows, spectrum columns and the spectral store of Eyre-Milton and CG (8 bytes each per
/// pixel), the state fields (8 bytes each: 1 basic and Eyre-Milton, 3 CG) and, for CG,
/// the kept fluctuation of every unit load of a full tensor (8 bytes per component and
/// load); plus 10 %
/// and 64 MiB for everything of size nx or ny or smaller (an image cell's own labels
/// are counted by its reader).
pub fn memory_estimate(nx: usize, ny: usize, scheme: Scheme, components: usize) -> u64 {
    let (fields, store, kept) = match scheme {
        Scheme::Basic => (1, 0, 0),
        Scheme::EyreMilton => (1, 1, 0),
        Scheme::Cg => (3, 1, components as u64),
    };
    let per_pixel = 2 * 25 + 4 + 8 * components as u64 * (4 + store + fields + kept);
    let pixels = (nx as u64).saturating_mul(ny as u64);
    pixels
        .saturating_mul(per_pixel)
        .saturating_add(pixels.saturating_mul(per_pixel) / 10)
        .saturating_add(64 << 20)
}

fn solver<'a, const D: usize>(
    slot: &'a mut Option<Solver<D>>,
    config: &FftConfig,
    (nx, ny): (usize, usize),
) -> Result<&'a mut Solver<D>> {
    let fresh = match slot {
        Some(s) => s.shape() != (nx, ny) || s.scheme() != config.scheme,
        None => true,
    };
    if fresh {
        *slot = Some(Solver::rectangular(nx, ny, config.scheme)?);
    }
    Ok(slot.as_mut().expect("set above"))
}

/// The run-context key of the effective stiffness of `case` under `cfg`: everything but
/// the problem, so that the tension and shear cases of one cell share one solve.
fn stiffness_key(cfg: &FftConfig, case: &Case) -> String {
    format!(
        "fft-stiffness|{}|{:?}|{:?}|{:?}|{}",
        serde_json::to_string(cfg).unwrap_or_default(),
        case.domain,
        case.matrix,
        case.inclusion,
        case.contrast
    )
}

/// The Richardson estimate of the error of v_h from the differences `fine` = v_h - v_2h
/// and `coarse` = v_2h - v_4h: (estimate, observed order, converged), see
/// [`FftMethod::solve_refine_check`]. Both differences zero: estimate 0, converged, no
/// order.
fn refine_estimate(fine: f64, coarse: f64) -> (f64, Option<f64>, bool) {
    const FLOOR: f64 = 0.5;
    let at_floor = fine.abs() / (2f64.powf(FLOOR) - 1.0);
    if fine == 0.0 && coarse == 0.0 {
        return (0.0, None, true);
    }
    if fine == 0.0 || coarse == 0.0 || fine.signum() != coarse.signum() {
        return (at_floor.max(coarse.abs()), None, false);
    }
    let order = (coarse / fine).log2();
    if order < FLOOR {
        return (at_floor, Some(order), false);
    }
    (fine.abs() / (2f64.powf(order) - 1.0), Some(order), true)
}

/// Writes the refinement figures of `eff` (the answer at N) from the same solve at N/2
/// (`half`) and, when it was solved, N/4 (`quarter`) into its diagnostics, per value:
/// `refined_half_<property>`, `refined_quarter_<property>`, `error_estimate_<property>`,
/// `observed_order_<property>` and `converged_<property>` ([`refine_estimate`]; with
/// N/2 only, the estimate 2 |v_h - v_2h| and not converged), `refine_levels`, and the
/// first value's estimate in [`crate::core::case::SolveInfo::error_estimate`].
fn attach_refinement(eff: &mut Effective, half: &Effective, quarter: Option<&Effective>) {
    let mut first = None;
    for (k, (property, v)) in eff.values.clone().iter().enumerate() {
        let name = property.name();
        let w = half.values[k].1;
        let fine = v - w;
        let (estimate, order, converged) = match quarter {
            Some(q) => refine_estimate(fine, w - q.values[k].1),
            None => (2.0 * fine.abs(), None, false),
        };
        let extra = &mut eff.info.extra;
        extra.insert(format!("refined_half_{name}"), w);
        if let Some(q) = quarter {
            extra.insert(format!("refined_quarter_{name}"), q.values[k].1);
        }
        extra.insert(format!("error_estimate_{name}"), estimate);
        if let Some(p) = order {
            extra.insert(format!("observed_order_{name}"), p);
        }
        extra.insert(format!("converged_{name}"), f64::from(u8::from(converged)));
        first.get_or_insert(estimate);
    }
    eff.info.extra.insert(
        "refine_levels".into(),
        if quarter.is_some() { 3.0 } else { 2.0 },
    );
    eff.info.error_estimate = first;
}

/// Whether a solve of `case` under `cfg` solves every unit load: always but for the
/// centred single fibre of a square cell, whose square symmetry gives the answer from one
/// load (unless `full_tensor` is set).
fn solves_full_tensor(cfg: &FftConfig, case: &Case) -> bool {
    cfg.full_tensor || !case.plane().is_ok_and(|c| c.is_centred_fibre())
}

/// What one solve reports: its iterations, the residual its stopping rule compared with
/// the tolerance and, under the energy rule, the largest bound of the relative energy
/// error of its loads.
struct SolveFigures {
    iterations: usize,
    residual: f64,
    energy_error: Option<f64>,
}

/// Writes a solve's figures into `eff`: the iterations, the residual (what the stopping
/// rule bounds: the relative energy error bound under the energy rule, the equilibrium
/// error otherwise), the unknowns (one per pixel), the stopping rule's figures
/// (`stopping_tolerance`; `stopping_energy_rule` 1 energy, 0 equilibrium, the latter for
/// the other schemes or a zero law leaving CG without a spectral floor; with the energy
/// rule `stopping_energy_error`) and the solver name
/// `<head> N=<n>[ grid=<nx>x<ny>] <settings>[ full-tensor] stopping=<rule>:<tol>` (the
/// grid part left out for a square grid of a square cell).
fn record_solve(
    eff: &mut Effective,
    case: &Case,
    cfg: &FftConfig,
    (nx, ny): (usize, usize),
    figures: SolveFigures,
    [head, settings]: [&str; 2],
) {
    let energy_rule = figures.energy_error.is_some();
    eff.info.iterations = Some(figures.iterations);
    eff.info.residual = Some(figures.energy_error.unwrap_or(figures.residual));
    eff.info.dofs = Some(nx * ny);
    let extra = &mut eff.info.extra;
    extra.insert("stopping_tolerance".into(), cfg.tolerance);
    extra.insert(
        "stopping_energy_rule".into(),
        f64::from(u8::from(energy_rule)),
    );
    if let Some(e) = figures.energy_error {
        extra.insert("stopping_energy_error".into(), e);
    }
    let grid = if nx == ny && case.plane().is_ok_and(|c| c.is_square()) {
        String::new()
    } else {
        format!(" grid={nx}x{ny}")
    };
    let rule = if energy_rule {
        Stopping::Energy
    } else {
        Stopping::Equilibrium
    };
    let full_tensor = solves_full_tensor(cfg, case);
    eff.info.solver = Some(format!(
        "{head} N={}{grid} {settings}{} stopping={}:{:e}",
        cfg.resolution,
        if full_tensor { " full-tensor" } else { "" },
        rule.choice_name(),
        cfg.tolerance
    ));
}

impl FftMethod {
    /// Refuses a problem the method does not answer (the free top edge).
    fn check_supported(&self, problem: &Problem) -> Result<()> {
        if self.supports(problem) {
            return Ok(());
        }
        Err(Error::invalid(format!(
            "fft answers the periodic problems (thermal, tension with the plane top, \
             shear), not '{}'",
            problem.name()
        )))
    }

    /// The pixel grid (nx, ny) of `case` at the configured resolution, refused when the
    /// solve would not fit in memory: the fields of `scheme` ([`memory_estimate`]) plus
    /// `extra_bytes(nx, ny, components)` (bytes).
    fn checked_grid(
        &self,
        case: &Case,
        scheme: Scheme,
        extra_bytes: impl Fn(usize, usize, usize) -> u64,
    ) -> Result<(usize, usize)> {
        let n = self.config.resolution;
        let (nx, ny) = pixels::grid_shape(case.plane()?, n)?;
        let components = match case.problem {
            Problem::Thermal => 2,
            _ => 3,
        };
        let grid_name = if nx == ny {
            format!("{n}^2 pixels")
        } else {
            format!("{nx} x {ny} pixels")
        };
        crate::core::memory::require_memory(
            &format!("FFT at {grid_name}"),
            memory_estimate(nx, ny, scheme, components)
                .saturating_add(extra_bytes(nx, ny, components)),
            "lower --resolution",
        )?;
        Ok((nx, ny))
    }

    fn solve_in(&self, case: &Case, ws: &mut Workspace) -> Result<Effective> {
        if let crate::core::case::Domain::Solid(cell) = &case.domain {
            return self.solve_box(case, cell);
        }
        if self.config.refine_check {
            return self.solve_refine_check(case, ws);
        }
        if !self.config.discretization.is_fourier() {
            return self.solve_discrete(case, ws);
        }
        Ok(self.solve_fourier(case, ws, false)?.0)
    }

    /// The answer at N with its convergence under grid refinement (`--refine-check`):
    /// the same solve at N/2 and N/4 (pixel side h, 2h, 4h), per value v_h, the observed
    /// order p = log2((v_2h - v_4h) / (v_h - v_2h)) and the Richardson estimate of the
    /// error of v_h, |v_h - v_2h| / (2^p - 1), as `error_estimate_<property>`,
    /// `observed_order_<property>` and `converged_<property>` (1 or 0), the first value's
    /// estimate in [`crate::core::case::SolveInfo::error_estimate`].
    ///
    /// Not converged (0): when p < 0.5, the estimate then taken at p = 0.5,
    /// |v_h - v_2h| / (2^0.5 - 1); or when the two differences change sign or one is zero
    /// (erratic, no order stated), the estimate then the larger of that and
    /// |v_2h - v_4h|. When N/4 is refused (too few pixels across a fibre or a gap) only
    /// N/2 is solved: the estimate is 2 |v_h - v_2h| (order 1 assumed, none observed) and
    /// the answer is not called converged.
    fn solve_refine_check(&self, case: &Case, ws: &mut Workspace) -> Result<Effective> {
        let n = self.config.resolution;
        let at = |m: usize, ws: &mut Workspace| {
            let mut level = FftMethod {
                config: self.config.clone(),
                voxel_elements: self.voxel_elements,
                context: self.context.clone(),
            };
            level.config.refine_check = false;
            level.config.resolution = m;
            level.solve_in(case, ws)
        };
        let mut eff = at(n, ws)?;
        let half = at(n / 2, &mut Workspace::default()).map_err(|e| {
            Error::invalid(format!(
                "fft --refine-check: the solve at N/2 = {} failed ({e}); raise --resolution",
                n / 2
            ))
        })?;
        let quarter = at(n / 4, &mut Workspace::default()).ok();
        attach_refinement(&mut eff, &half, quarter.as_ref());
        Ok(eff)
    }

    /// The Fourier-discretization solve of `case`; with `want_field`, also the pixel
    /// fields of the load the answer reads ([`FIELD_LOADS`]), in the solver's form.
    fn solve_fourier(
        &self,
        case: &Case,
        ws: &mut Workspace,
        want_field: bool,
    ) -> Result<(Effective, Option<LoadField>)> {
        if case.contrast == 0.0 || case.contrast == f64::INFINITY {
            case.validate_general()?;
            return Err(Error::invalid(format!(
                "fft: contrast {} (pores or rigid / perfectly conducting fibres) has no \
                 converging answer with the Fourier discretization (its reference medium \
                 degenerates and its ringing fields do not settle); use \
                 --discretization rotated|staggered --scheme cg, or --method fem",
                case.contrast
            )));
        }
        case.validate()?;
        self.config.validate()?;
        self.check_supported(&case.problem)?;
        let cfg = &self.config;
        let options = cfg.options();
        let n = cfg.resolution;
        // The fields: the gradient and the flux, 8 bytes per component each.
        let field_bytes = |nx: usize, ny: usize, components: usize| {
            u64::from(want_field) * 16 * (nx as u64 * ny as u64 * components as u64)
        };
        let shape = self.checked_grid(case, cfg.scheme, field_bytes)?;
        let started = std::time::Instant::now();
        let geometry = ws.geometry(case.plane()?, n)?.clone();
        let full_tensor = solves_full_tensor(cfg, case);
        let mut field = None;
        let energy_error;
        let (mut eff, iterations, residual, mixed) = match case.problem {
            Problem::Thermal => {
                let map = PixelMap::<2>::from_geometry(
                    &geometry,
                    Iso::conductor(case.matrix.conductivity),
                    Iso::conductor(case.inclusion.conductivity),
                    cfg.pixels,
                )?;
                let s = solver(&mut ws.thermal, cfg, shape)?;
                let load = [0.0, 1.0];
                let (k, it, res) = if full_tensor {
                    let (t, kept) =
                        s.effective_tensor_keeping(&map, &options, want_field.then_some(1))?;
                    field = kept;
                    energy_error = t.energy_error();
                    (t.tensor, t.iterations, t.residual)
                } else {
                    let sol = s.solve(&map, load, &options)?;
                    if want_field {
                        field = Some(s.field(&map, load)?);
                    }
                    energy_error = sol.energy_error;
                    let (kxy, kyy) = (sol.mean[0], sol.mean[1]);
                    ([[kyy, kxy], [kxy, kyy]], sol.iterations, sol.residual())
                };
                (
                    Effective::from_conductivity_tensor(case, k)?,
                    it,
                    res,
                    map.mixed_pixels,
                )
            }
            Problem::Tension { .. } | Problem::Shear => {
                let map = PixelMap::<3>::from_geometry(
                    &geometry,
                    Iso::elastic(case.matrix.young, case.matrix.poisson),
                    Iso::elastic(case.inclusion.young, case.inclusion.poisson),
                    cfg.pixels,
                )?;
                let s = solver(&mut ws.elastic, cfg, shape)?;
                let stiffness = |t: TensorSolution<3>| StiffnessSolve {
                    tensor: t.tensor,
                    iterations: t.iterations,
                    residual: t.residual,
                    energy_error: t.energy_error(),
                };
                if full_tensor {
                    let t = if want_field {
                        // The same solve as the cached one, keeping the answer's load.
                        let j = if matches!(case.problem, Problem::Shear) {
                            2
                        } else {
                            0
                        };
                        let (t, kept) = s.effective_tensor_keeping(&map, &options, Some(j))?;
                        field = kept;
                        std::sync::Arc::new(stiffness(t))
                    } else {
                        let key = stiffness_key(cfg, case);
                        self.context.get_or_compute(&key, || {
                            Ok(stiffness(s.effective_tensor(&map, &options)?))
                        })?
                    };
                    let c = mandel_to_voigt(&t.tensor);
                    energy_error = t.energy_error;
                    (
                        Effective::from_stiffness(case, c)?,
                        t.iterations,
                        t.residual,
                        map.mixed_pixels,
                    )
                } else if matches!(case.problem, Problem::Shear) {
                    // Mandel shear load 1: gamma_xy = sqrt 2; C66 (Voigt) = s_m / 2.
                    let load = [0.0, 0.0, 1.0];
                    let sol = s.solve(&map, load, &options)?;
                    if want_field {
                        field = Some(s.field(&map, load)?);
                    }
                    let c66 = 0.5 * sol.mean[2];
                    energy_error = sol.energy_error;
                    let mut eff = Effective::new(vec![(
                        Property::Shear,
                        case.normalize(Property::Shear, c66),
                    )])?;
                    eff.info.extra.insert("c66".into(), c66);
                    eff.info
                        .extra
                        .insert("c16".into(), sol.mean[0] * std::f64::consts::FRAC_1_SQRT_2);
                    (eff, sol.iterations, sol.residual(), map.mixed_pixels)
                } else {
                    // Unit e_xx: the first column (C11, C21, C31). With C22 = C11 and
                    // C13 = C23 = 0 (square symmetry), S11 = C11 / (C11^2 - C12^2) and
                    // -S12 / S11 = C12 / C11, whatever C66.
                    let load = [1.0, 0.0, 0.0];
                    let sol = s.solve(&map, load, &options)?;
                    if want_field {
                        field = Some(s.field(&map, load)?);
                    }
                    let (c11, c12) = (sol.mean[0], sol.mean[1]);
                    energy_error = sol.energy_error;
                    let young = (c11 * c11 - c12 * c12) / c11;
                    let mut eff = Effective::new(vec![
                        (Property::Young, case.normalize(Property::Young, young)),
                        (Property::Poisson, c12 / c11),
                    ])?;
                    eff.info.extra.insert("c11".into(), c11);
                    eff.info.extra.insert("c12".into(), c12);
                    eff.info
                        .extra
                        .insert("c16".into(), sol.mean[2] * std::f64::consts::FRAC_1_SQRT_2);
                    (eff, sol.iterations, sol.residual(), map.mixed_pixels)
                }
            }
        };
        record_solve(
            &mut eff,
            case,
            cfg,
            shape,
            SolveFigures {
                iterations,
                residual,
                energy_error,
            },
            [
                cfg.scheme.choice_name(),
                &format!("pixels={}", cfg.pixels.choice_name()),
            ],
        );
        eff.info.extra.insert("mixed_pixels".into(), mixed as f64);
        if case.plane()?.geometry.image().is_some() {
            // 1 when the image was sampled at the grid's pixel centres, 0 when the grid
            // is the image itself.
            eff.info
                .extra
                .insert("resampled".into(), f64::from(u8::from(geometry.resampled)));
        }
        eff.info
            .extra
            .insert("seconds".into(), started.elapsed().as_secs_f64());
        Ok((eff, field))
    }

    /// The answer to `case` and its solution fields, by the code path of
    /// [`Method::solve`] (the answer is the one `solve` returns): see [`FftMethod::fields`].
    pub fn solve_with_fields(&self, case: &Case) -> Result<(Effective, Vec<Fields>)> {
        if let crate::core::case::Domain::Solid(cell) = &case.domain {
            return self.box_with_fields(case, cell);
        }
        if !self.config.discretization.is_fourier() {
            return Err(Error::invalid(format!(
                "fft: fields are given for the fourier discretization only, not {} \
                 (use --discretization fourier)",
                self.config.discretization.choice_name()
            )));
        }
        let (eff, field) = self.solve_fourier(case, &mut Workspace::default(), true)?;
        let field = field.ok_or_else(|| Error::numerical("fft: the solve kept no field"))?;
        let cell = case.plane()?;
        let (nx, ny) = pixels::grid_shape(cell, self.config.resolution)?;
        let kind = FieldKind::Grid {
            nx,
            ny,
            lx: cell.lx(),
            ly: cell.ly(),
        };
        let fields = grid_fields(case, kind, field)?;
        for f in &fields {
            f.validate()?;
        }
        Ok((eff, fields))
    }
}

/// The unit macroscopic load of each problem's fields on a plane cell: the gradient
/// (0, 1) K/m (heat along y, the direction of the DEM and FE tests and of the reported
/// lambda_yy), the Voigt strain (1, 0, 0) (tension) and (0, 0, 1) (shear, gamma_xy = 1).
pub const FIELD_LOADS: [(&str, &[f64]); 3] = [
    ("thermal", &[0.0, 1.0]),
    ("tension", &[1.0, 0.0, 0.0]),
    ("shear", &[0.0, 0.0, 1.0]),
];

/// The same loads on a box: the gradient (0, 1, 0) K/m, the Voigt strains
/// (1, 0, 0, 0, 0, 0) and (0, 0, 0, 0, 0, 1) (gamma_xy = 1; order xx, yy, zz, yz, xz, xy).
pub const BOX_FIELD_LOADS: [(&str, &[f64]); 3] = [
    ("thermal", &[0.0, 1.0, 0.0]),
    ("tension", &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ("shear", &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
];

/// The unit load (component index of the solver's Mandel or gradient vector) whose
/// fields [`FftMethod::fields`] returns: y for heat, xx for tension, xy for shear.
fn field_load_index(problem: &Problem, dim: usize) -> usize {
    match problem {
        Problem::Thermal => 1,
        Problem::Shear if dim == 3 => 5,
        Problem::Shear => 2,
        _ => 0,
    }
}

/// The [`Fields`] of one solved load of `case` on the pixel or voxel grid `kind` (see
/// [`FftMethod::fields`]); Mandel components become Voigt (engineering shear), and the
/// shear load, solved as the Mandel strain of unit xy component (gamma_xy = sqrt 2), is
/// scaled to gamma_xy = 1 (the problem is linear).
fn grid_fields(case: &Case, kind: FieldKind, field: LoadField) -> Result<Vec<Fields>> {
    let dim = if matches!(kind, FieldKind::Voxels { .. }) {
        3
    } else {
        2
    };
    let loads = if dim == 3 {
        BOX_FIELD_LOADS
    } else {
        FIELD_LOADS
    };
    let LoadField {
        mut gradient,
        mut flux,
    } = field;
    let make = |name: &str, components: &[&str], units: &str, data, load: &[f64], meaning| Fields {
        kind: kind.clone(),
        name: name.into(),
        components: names(components),
        units: units.into(),
        data,
        load: load.to_vec(),
        load_meaning: meaning,
    };
    Ok(match case.problem {
        Problem::Thermal => {
            let load = loads[0].1;
            for q in &mut flux {
                *q = -*q;
            }
            let meaning = "the macroscopic temperature gradient G (K/m): the field is \
                           periodic with mean G, heat flowing along -y"
                .to_string();
            let (gradients, fluxes): (&[&str], &[&str]) = if dim == 3 {
                (&["dT/dx", "dT/dy", "dT/dz"], &["qx", "qy", "qz"])
            } else {
                (&["dT/dx", "dT/dy"], &["qx", "qy"])
            };
            vec![
                make(
                    "temperature_gradient",
                    gradients,
                    "K/m",
                    gradient,
                    load,
                    meaning.clone(),
                ),
                make(
                    "heat_flux",
                    fluxes,
                    "W/m^2",
                    flux,
                    load,
                    format!("{meaning}; q = -lambda grad T, so mean(q) = -Lambda G"),
                ),
            ]
        }
        _ => {
            let shear = matches!(case.problem, Problem::Shear);
            let load = loads[if shear { 2 } else { 1 }].1;
            let scale = if shear {
                std::f64::consts::FRAC_1_SQRT_2
            } else {
                1.0
            };
            let sqrt2 = std::f64::consts::SQRT_2;
            // Voigt width and the first shear component: (xx, yy, xy) or
            // (xx, yy, zz, yz, xz, xy).
            let (width, first_shear) = if dim == 3 { (6, 3) } else { (3, 2) };
            for (k, v) in gradient.iter_mut().enumerate() {
                *v *= if k % width >= first_shear {
                    scale * sqrt2
                } else {
                    scale
                };
            }
            for (k, v) in flux.iter_mut().enumerate() {
                *v *= if k % width >= first_shear {
                    scale / sqrt2
                } else {
                    scale
                };
            }
            let (strains, stresses, law): (&[&str], &[&str], &str) = if dim == 3 {
                (
                    &["exx", "eyy", "ezz", "gyz", "gxz", "gxy"],
                    &["sxx", "syy", "szz", "syz", "sxz", "sxy"],
                    "",
                )
            } else {
                (
                    &["exx", "eyy", "gxy"],
                    &["sxx", "syy", "sxy"],
                    " (plane stress)",
                )
            };
            let meaning = format!(
                "the macroscopic Voigt strain E ({}), strain-controlled: the strain is \
                 periodic with mean E",
                strains.join(", ")
            );
            vec![
                make("strain", strains, "1", gradient, load, meaning.clone()),
                make(
                    "stress",
                    stresses,
                    "Pa",
                    flux,
                    load,
                    format!("{meaning}; mean(stress) = C E{law}"),
                ),
            ]
        }
    })
}

impl Method for FftMethod {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    /// Finite contrasts with the Fourier discretization; every contrast in [0, inf] with
    /// the rotated and staggered ones (CG, centre pixels); [0, inf) with the nodal one.
    fn takes_contrast(&self, _problem: &Problem, contrast: f64) -> bool {
        if contrast.is_finite() && contrast > 0.0 {
            return true;
        }
        contrast >= 0.0
            && !self.config.discretization.is_fourier()
            && self.config.scheme == Scheme::Cg
            && self.config.pixels == PixelRule::Centre
            && !(contrast == f64::INFINITY && self.config.discretization == Discretization::Nodal)
    }
    /// Plane cells and boxes.
    fn takes_dim(&self, dim: usize) -> bool {
        dim == 2 || dim == 3
    }
    fn id(&self) -> &'static str {
        if self.voxel_elements {
            "fem-voxel"
        } else {
            "fft"
        }
    }
    fn row(&self) -> &'static str {
        if self.voxel_elements {
            "FEV"
        } else {
            "FFT"
        }
    }
    fn description(&self) -> &'static str {
        if self.voxel_elements {
            return "voxel finite elements: bilinear quadrilaterals on the pixels (2D) or \
                    trilinear hexahedra on the voxels (3D), periodic fluctuations, solved by \
                    CG preconditioned with the FFT inverse of the homogeneous reference operator";
        }
        "FFT-based periodic homogenization (Eyre-Milton / Moulinec-Suquet / CG; Fourier, rotated or staggered gradient, or bilinear elements on the pixels) on a pixel grid of the periodic cell"
    }
    fn supports(&self, problem: &Problem) -> bool {
        !matches!(problem, Problem::Tension { top: TopEdge::Free })
    }
    fn settings(&self) -> serde_json::Value {
        serde_json::to_value(&self.config).unwrap_or(serde_json::Value::Null)
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        self.solve_in(case, &mut Workspace::default())
    }
    /// The pixel fields of the load the answer reads ([`FIELD_LOADS`]), on the
    /// `(ny, nx, components)` grid of the solve (Fourier discretization, every scheme and
    /// pixel rule); on a box the voxel fields `(nz, ny, nx, components)` of the
    /// [`BOX_FIELD_LOADS`] at the `[fft.box]` resolution, with three gradient or six Voigt
    /// components (xx, yy, zz, yz, xz, xy):
    /// - thermal, macroscopic gradient G = (0, 1) K/m: `temperature_gradient`
    ///   (dT/dx, dT/dy; K/m, mean G) and `heat_flux` (qx, qy = -lambda grad T; W/m^2,
    ///   mean -Lambda G, so qy < 0 and -mean(qy) = lambda_yy);
    /// - tension, macroscopic strain E = (1, 0, 0), and shear, E = (0, 0, 1) (Voigt,
    ///   engineering shear, strain-controlled: periodic strain of mean E):
    ///   `strain` (exx, eyy, gxy; dimensionless) and `stress` (sxx, syy, sxy; Pa, mean C E).
    ///
    /// The gradient or strain of the basic and CG schemes is that of the returned
    /// iterate; Eyre-Milton's is recovered from its state w = s + C0 e and has its mean
    /// set to E ([`Solver::field`]). The mean flux or stress is the answer's tensor
    /// column, except for a CG full tensor, which is taken from the energies of pairs of
    /// iterates: the field's mean is then within the energy norm of its iterate's error
    /// of it (the square root of the stated `stopping_energy_error`, relative).
    fn fields(&self, case: &Case) -> Result<Vec<Fields>> {
        Ok(self.solve_with_fields(case)?.1)
    }
    /// Solves the cases one after the other with one set of plans and buffers and one
    /// pixel geometry (each solve already uses every core).
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        let mut ws = Workspace::default();
        for (k, case) in cases.iter().enumerate() {
            done(k, self.solve_in(case, &mut ws));
        }
    }
}
