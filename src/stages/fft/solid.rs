//! The `fft` method on a 3D box ([`crate::core::case::Domain::Solid`]): the voxel grid
//! of `[fft.box]`, the same Lippmann-Schwinger solvers as the plane (written once over
//! the grid's dimension), the full 3x3 conductivity or 6x6 stiffness, and by default the
//! Richardson estimate of each value's discretization error from the solves at N/2 and
//! N/4.
//!
//! The answers follow the plane's: the thermal value is lambda_yy / lambda_m; tension is
//! the uniaxial stress E_x = 1/S11, nu_xy = -S12/S11; shear is G_xy = 1/S66 (Voigt order
//! xx, yy, zz, yz, xz, xy, engineering shear), see
//! [`crate::core::case::Effective::from_stiffness_3d`]. Every unit load is solved (3
//! thermal, 6 elastic), and the tension and shear cases of one box share one stiffness
//! solve through the run context.

use crate::core::box_cell::Cell3d;
use crate::core::case::{Case, Effective};
use crate::core::choice::Choice;
use crate::core::error::{Error, Result};
use crate::core::fields::{FieldKind, Fields};

use super::nodal::{NodalLaws, NodalSolver};
use super::{
    attach_refinement, voxels, Discretization, FftMethod, Iso, LoadField, PixelMap, PixelRule,
    Scheme, SolveOptions, Solver, Stopping, TensorSolution, VoxelGeometry,
};

/// Bytes a box solve on `voxels` voxels holds with `components` unknowns per voxel
/// (3 thermal, 6 elastic), slightly generous: per voxel and component the fields of the
/// scheme (3 basic, 4 Eyre-Milton, 6 CG f64s: the grid's lines and half spectrum, the
/// state and, for CG, the kept iterate of each load), the voxel geometry and law ids
/// (48 bytes), plus 10 % and 64 MiB. Calibrated on the peak resident size of 256^3
/// solves (97, 145 and 289 bytes per voxel for thermal Eyre-Milton, thermal CG and
/// elastic CG).
pub fn box_memory_estimate(voxels: usize, scheme: Scheme, components: usize) -> u64 {
    let per_component = match scheme {
        Scheme::Basic => 3,
        Scheme::EyreMilton => 4,
        Scheme::Cg => 6,
    };
    let per_voxel = 48 + 8 * per_component * components as u64;
    let bytes = (voxels as u64).saturating_mul(per_voxel);
    bytes.saturating_add(bytes / 10).saturating_add(64 << 20)
}

/// Bytes a voxel-element box solve on `voxels` voxels holds with `components` unknowns
/// per node's law vector (3 thermal, 6 elastic), slightly generous: per voxel the voxel
/// geometry (33 bytes), the laws of its 8 Gauss points (32 bytes) and, with composite
/// voxels, the geometry and map of the grid at 2N (8 x 37 bytes); per node and
/// displacement (temperature) component the five CG fields, the kept iterate of each
/// load and the transform's lines and half spectrum (8 bytes each); plus 10 % and
/// 64 MiB.
pub fn nodal_box_memory_estimate(voxels: usize, components: usize, rule: PixelRule) -> u64 {
    let unknowns = if components == 6 { 3 } else { 1 };
    let octants = if rule == PixelRule::Composite {
        8 * 37
    } else {
        0
    };
    let per_voxel = 33 + 32 + octants + 8 * unknowns * (5 + components as u64 + 3);
    let bytes = (voxels as u64).saturating_mul(per_voxel);
    bytes.saturating_add(bytes / 10).saturating_add(64 << 20)
}

/// Elements of `laws` with a mixed (laminate) law at one of their Gauss points.
fn mixed_elements<const D: usize>(laws: &NodalLaws<D, 3>) -> usize {
    laws.ids
        .chunks(8)
        .filter(|points| points.iter().any(|&id| id >= 2))
        .count()
}

/// The full effective tensor of one box solve, Voigt form (SI units; the 3x3
/// conductivity in the leading block of a thermal solve), with its figures.
#[derive(Debug, Clone)]
struct BoxSolve {
    tensor: [[f64; 6]; 6],
    iterations: usize,
    residual: f64,
    energy_error: Option<f64>,
    mixed_voxels: usize,
    /// The voxel fields of the kept unit load, when asked for.
    field: Option<LoadField>,
}

impl BoxSolve {
    fn of<const D: usize>(
        (t, field): (TensorSolution<D>, Option<LoadField>),
        mixed_voxels: usize,
        voigt: [f64; D],
    ) -> Self {
        let mut tensor = [[0.0; 6]; 6];
        for i in 0..D {
            for j in 0..D {
                tensor[i][j] = voigt[i] * t.tensor[i][j] * voigt[j];
            }
        }
        BoxSolve {
            tensor,
            iterations: t.iterations,
            residual: t.residual,
            energy_error: t.energy_error(),
            mixed_voxels,
            field,
        }
    }
}

/// One box solve on the voxel grid, for either law size: `D` = 3 (conductivity) or 6
/// (Mandel stiffness).
struct VoxelSolve<'a> {
    geometry: &'a VoxelGeometry,
    /// The grid at 2N of the composite Gauss-point laws of the voxel elements (dropped
    /// once the laws are made, before the solve).
    octants: Option<VoxelGeometry>,
    rule: PixelRule,
    scheme: Scheme,
    shape: [usize; 3],
    options: &'a SolveOptions,
    keep: Option<usize>,
}

impl VoxelSolve<'_> {
    /// The Fourier (Lippmann-Schwinger) solve of the `D` unit loads, keeping the fields
    /// of `keep`; `voigt` scales the Mandel tensor to Voigt.
    fn fourier<const D: usize>(&self, phases: [Iso; 2], voigt: [f64; D]) -> Result<BoxSolve> {
        let map = PixelMap::<D, 3>::from_voxels(self.geometry, phases[0], phases[1], self.rule)?;
        let mut solver = Solver::<D, 3>::with_shape(self.shape, self.scheme)?;
        let t = solver.effective_tensor_keeping(&map, self.options, self.keep)?;
        Ok(BoxSolve::of(t, map.mixed_pixels, voigt))
    }

    /// The voxel-element solve (`U` unknowns per node: 1 temperature or 3 displacements)
    /// of the `D` unit loads; it keeps no fields.
    fn elements<const D: usize, const U: usize>(
        mut self,
        phases: [Iso; 2],
        voigt: [f64; D],
    ) -> Result<BoxSolve> {
        let laws = NodalLaws::<D, 3>::from_voxels(
            self.geometry,
            self.octants.as_ref(),
            &phases,
            self.rule,
        )?;
        self.octants = None;
        let mixed = mixed_elements(&laws);
        let t = NodalSolver::<D, U, 3>::with_shape(self.shape)?
            .effective_tensor(&laws, self.options)?;
        Ok(BoxSolve::of((t, None), mixed, voigt))
    }
}

impl FftMethod {
    /// The answer to the box case `case` on `cell`: the solve at the `[fft.box]`
    /// resolution N and, with `refine_check` (default), at N/2 and N/4 for the error
    /// estimate (N/4 left out when its grid is refused, as in 2D).
    pub(super) fn solve_box(&self, case: &Case, cell: &Cell3d) -> Result<Effective> {
        self.check_box(case)?;
        let grid = &self.config.box_grid;
        let n = grid.resolution;
        let mut eff = self.box_level(case, cell, n)?;
        if grid.refine_check {
            let half = self.box_level(case, cell, n / 2).map_err(|e| {
                Error::invalid(format!(
                    "fft: the error estimate's solve at N/2 = {} failed ({e}); raise \
                     --resolution or set fft.box.refine_check = false",
                    n / 2
                ))
            })?;
            let quarter = self.box_level(case, cell, n / 4).ok();
            attach_refinement(&mut eff, &half, quarter.as_ref());
        }
        Ok(eff)
    }

    /// Refuses what a box solve does not take: infinite or zero contrasts, the rotated
    /// and staggered discretizations, the voxel elements with another scheme than CG.
    fn check_box(&self, case: &Case) -> Result<()> {
        case.validate_finite(
            "in 3D the FFT answers finite contrasts only (the Fourier discretization); \
             the analytic models and `multipole` take 0 and inf",
        )?;
        self.config.validate()?;
        self.check_supported(&case.problem)?;
        let discretization = self.config.discretization;
        if !matches!(
            discretization,
            Discretization::Fourier | Discretization::Nodal
        ) {
            return Err(Error::invalid(format!(
                "fft: a 3D box is solved with the Fourier discretization or the voxel \
                 elements (nodal), not {} (use --discretization fourier|nodal)",
                discretization.choice_name()
            )));
        }
        if discretization == Discretization::Nodal && self.config.box_grid.scheme != Scheme::Cg {
            return Err(Error::invalid(format!(
                "fft: the voxel elements are solved by conjugate gradient, not {} (use \
                 --scheme cg)",
                self.config.box_grid.scheme.choice_name()
            )));
        }
        Ok(())
    }

    /// The answer to the box case `case` at the `[fft.box]` resolution N (no error
    /// estimate) and the voxel fields of the load it reads, `(nz, ny, nx, components)`:
    /// see [`FftMethod::fields`] (Fourier discretization only).
    pub(super) fn box_with_fields(
        &self,
        case: &Case,
        cell: &Cell3d,
    ) -> Result<(Effective, Vec<Fields>)> {
        self.check_box(case)?;
        if self.config.discretization != Discretization::Fourier {
            return Err(Error::invalid(
                "fft: fields of a box are given for the fourier discretization only, not \
                 the voxel elements (use --method fft)",
            ));
        }
        let n = self.config.box_grid.resolution;
        let keep = super::field_load_index(&case.problem, 3);
        let (eff, field) = self.box_level_keeping(case, cell, n, Some(keep))?;
        let field = field.ok_or_else(|| Error::numerical("fft: the box solve kept no field"))?;
        let shape = voxels::box_shape(cell.geometry.periods(), n)?;
        let [lx, ly, lz] = cell.geometry.periods();
        let kind = FieldKind::Voxels {
            nx: shape[0],
            ny: shape[1],
            nz: shape[2],
            lx,
            ly,
            lz,
        };
        let fields = super::grid_fields(case, kind, field)?;
        for f in &fields {
            f.validate()?;
        }
        Ok((eff, fields))
    }

    /// One box solve at resolution `n`.
    fn box_level(&self, case: &Case, cell: &Cell3d, n: usize) -> Result<Effective> {
        Ok(self.box_level_keeping(case, cell, n, None)?.0)
    }

    /// One box solve at resolution `n`, with the voxel fields of the unit load `keep`
    /// (component index of the solver's load vector), if given.
    fn box_level_keeping(
        &self,
        case: &Case,
        cell: &Cell3d,
        n: usize,
        keep: Option<usize>,
    ) -> Result<(Effective, Option<LoadField>)> {
        let cfg = &self.config;
        let grid = &cfg.box_grid;
        let stopping = cfg.stopping.resolve(grid.scheme);
        if stopping == Stopping::Energy && grid.scheme != Scheme::Cg {
            return Err(Error::invalid(format!(
                "fft: the energy stopping rule needs the cg scheme, and the box scheme is {}",
                grid.scheme.choice_name()
            )));
        }
        let options = SolveOptions {
            scheme: grid.scheme,
            stopping,
            tolerance: cfg.tolerance,
            max_iterations: cfg.max_iterations,
        };
        let shape = voxels::box_shape(cell.geometry.periods(), n)?;
        let points: usize = shape.iter().product();
        let components = if case.problem.is_elastic() { 6 } else { 3 };
        let nodal = cfg.discretization == Discretization::Nodal;
        // The kept fields: the gradient and the flux, 8 bytes per component each.
        let field_bytes =
            |points: usize| u64::from(keep.is_some()) * 16 * (points * components) as u64;
        let bytes = |points: usize| {
            field_bytes(points)
                + if nodal {
                    nodal_box_memory_estimate(points, components, grid.voxels)
                } else {
                    box_memory_estimate(points, grid.scheme, components)
                }
        };
        if let Err(refused) = crate::core::memory::require_memory(
            &format!("FFT at {} x {} x {} voxels", shape[0], shape[1], shape[2]),
            bytes(points),
            "lower --resolution",
        ) {
            // Name the largest resolution that fits, when the limit is known.
            let available = crate::core::memory::available_memory().ok().flatten();
            let fits = available.and_then(|limit| {
                (8..n).rev().find(|&m| {
                    voxels::box_shape(cell.geometry.periods(), m)
                        .is_ok_and(|s| bytes(s.iter().product()) <= limit)
                })
            });
            return Err(match fits {
                Some(m) => match refused {
                    Error::InvalidInput(message) => {
                        Error::invalid(format!("{message} (--resolution {m} fits)"))
                    }
                    other => other,
                },
                None => refused,
            });
        }
        let solve = || -> Result<BoxSolve> {
            let geometry = VoxelGeometry::of_box(&cell.geometry, n)?;
            let octants = if nodal && grid.voxels == PixelRule::Composite {
                Some(VoxelGeometry::of_box(&cell.geometry, 2 * n)?)
            } else {
                None
            };
            let (m, i) = (&case.matrix, &case.inclusion);
            let r = std::f64::consts::FRAC_1_SQRT_2;
            let voxels = VoxelSolve {
                geometry: &geometry,
                octants,
                rule: grid.voxels,
                scheme: grid.scheme,
                shape,
                options: &options,
                keep,
            };
            if case.problem.is_elastic() {
                let phases = [
                    Iso::elastic_3d(m.young, m.poisson),
                    Iso::elastic_3d(i.young, i.poisson),
                ];
                let voigt = [1.0, 1.0, 1.0, r, r, r];
                if nodal {
                    voxels.elements::<6, 3>(phases, voigt)
                } else {
                    voxels.fourier::<6>(phases, voigt)
                }
            } else {
                let phases = [
                    Iso::conductor(m.conductivity),
                    Iso::conductor(i.conductivity),
                ];
                if nodal {
                    voxels.elements::<3, 1>(phases, [1.0; 3])
                } else {
                    voxels.fourier::<3>(phases, [1.0; 3])
                }
            }
        };
        let mut solved = if case.problem.is_elastic() && keep.is_none() {
            // Tension and shear read one stiffness: solved once per box, phases, contrast.
            let key = format!("{}|box N={n}", super::stiffness_key(cfg, case));
            (*self.context.get_or_compute(&key, solve)?).clone()
        } else {
            solve()?
        };
        let field = solved.field.take();
        let mut eff = if case.problem.is_elastic() {
            let c: [[f64; 6]; 6] =
                std::array::from_fn(|i| std::array::from_fn(|j| solved.tensor[i][j]));
            Effective::from_stiffness_3d(case, c)?
        } else {
            let k: [[f64; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| solved.tensor[i][j]));
            Effective::from_conductivity_tensor(case, k)?
        };
        eff.info.iterations = Some(solved.iterations);
        eff.info.residual = Some(solved.energy_error.unwrap_or(solved.residual));
        eff.info.dofs = Some(points);
        let extra = &mut eff.info.extra;
        extra.insert("stopping_tolerance".into(), cfg.tolerance);
        extra.insert(
            "stopping_energy_rule".into(),
            f64::from(u8::from(solved.energy_error.is_some())),
        );
        if let Some(e) = solved.energy_error {
            extra.insert("stopping_energy_error".into(), e);
        }
        extra.insert("mixed_voxels".into(), solved.mixed_voxels as f64);
        let rule = if solved.energy_error.is_some() {
            Stopping::Energy
        } else {
            Stopping::Equilibrium
        };
        let voxel_rule = match grid.voxels {
            PixelRule::Centre => "centre",
            PixelRule::Composite => "composite",
        };
        eff.info.solver = Some(format!(
            "{} N={n} grid={}x{}x{} voxels={voxel_rule} scheme={} stopping={}:{:e}",
            if nodal { "voxel-elements" } else { "fft-box" },
            shape[0],
            shape[1],
            shape[2],
            grid.scheme.choice_name(),
            rule.choice_name(),
            cfg.tolerance
        ));
        Ok((eff, field))
    }
}
