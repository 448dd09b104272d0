//! The `fft` method with the rotated or staggered discretization ([`super::discrete`]):
//! the same answers as the Fourier path (lambda_yy / lambda_m, uniaxial E_x = 1/S11 and
//! nu_xy = -S12/S11, G = 1/S66), at any contrast in [0, inf]:
//! - 0 <= c < inf: primal form (gradient / strain unknown), the answer from the mean flux
//!   or stress;
//! - c = inf: dual form (flux / stress unknown, the fibre's resistivity or compliance 0),
//!   the answer from the mean gradient or strain (the effective resistivity or compliance,
//!   inverted).
//!
//! The limits take centre pixels only (a composite pixel mixing a zero or infinite law has
//! no finite laminate law), and are refused when the extreme phase percolates on the grid
//! (a rigid or perfectly conducting path wrapping around the cell at c = inf, with face or
//! diagonal neighbours; a matrix that does not wrap around the cell through face
//! neighbours at c = 0): the effective value is then infinite or zero.

use crate::core::case::{Case, Effective, Problem, Property};
use crate::core::choice::Choice;
use crate::core::error::{Error, Result};

use super::discrete::{invert, phase_wraps, DiscreteSolver, Discretization, Formulation, GridLaws};
use super::nodal::{NodalLaws, NodalSolver};
use super::pixels::{FibreGeometry, Iso, PixelMap};
use super::solver::{mandel_to_voigt, LoadSolution, TensorSolution};
use super::{FftMethod, PixelRule, Scheme, SolveOptions, StiffnessSolve, Workspace};

fn discrete_solver<const D: usize>(
    slot: &mut Option<DiscreteSolver<D>>,
    discretization: Discretization,
    (nx, ny): (usize, usize),
) -> Result<&mut DiscreteSolver<D>> {
    let fresh = match slot {
        Some(s) => s.shape() != (nx, ny) || s.discretization() != discretization,
        None => true,
    };
    if fresh {
        *slot = Some(DiscreteSolver::new(nx, ny, discretization)?);
    }
    Ok(slot.as_mut().expect("set above"))
}

fn nodal_solver<const D: usize, const U: usize>(
    slot: &mut Option<NodalSolver<D, U>>,
    (nx, ny): (usize, usize),
) -> Result<&mut NodalSolver<D, U>> {
    if slot.as_ref().is_none_or(|s| s.shape() != (nx, ny)) {
        *slot = Some(NodalSolver::new(nx, ny)?);
    }
    Ok(slot.as_mut().expect("set above"))
}

/// The conjugate gradient of one discretization bound to its laws: the rotated or
/// staggered grid (`D`-component fields) or the nodal elements (`U` unknowns per node).
enum CellCg<'a, const D: usize, const U: usize> {
    Grid(&'a mut DiscreteSolver<D>, GridLaws<D>),
    Nodal(&'a mut NodalSolver<D, U>, NodalLaws<D>),
}

impl<const D: usize, const U: usize> CellCg<'_, D, U> {
    fn solve(&mut self, load: [f64; D], options: &SolveOptions) -> Result<LoadSolution<D>> {
        match self {
            CellCg::Grid(s, laws) => s.solve(laws, load, options),
            CellCg::Nodal(s, laws) => s.solve(laws, load, options),
        }
    }

    fn effective_tensor(&mut self, options: &SolveOptions) -> Result<TensorSolution<D>> {
        match self {
            CellCg::Grid(s, laws) => s.effective_tensor(laws, options),
            CellCg::Nodal(s, laws) => s.effective_tensor(laws, options),
        }
    }
}

/// The solver of `cfg`'s discretization on the grid `shape` with the laws of `phases`
/// (from the centre pixels `ids` or the composite geometry; the nodal composite laws
/// from the grid at 2N, `quadrants`).
#[allow(clippy::too_many_arguments)]
fn cell_cg<'a, const D: usize, const U: usize>(
    cfg: &super::FftConfig,
    grid_slot: &'a mut Option<DiscreteSolver<D>>,
    nodal_slot: &'a mut Option<NodalSolver<D, U>>,
    geometry: &FibreGeometry,
    quadrants: Option<&FibreGeometry>,
    phases: &[Iso; 2],
    ids: &[u32],
    form: Formulation,
    shape: (usize, usize),
) -> Result<CellCg<'a, D, U>> {
    if cfg.discretization == Discretization::Nodal {
        let laws = NodalLaws::<D>::from_geometry(geometry, quadrants, phases, cfg.pixels)?;
        return Ok(CellCg::Nodal(nodal_solver(nodal_slot, shape)?, laws));
    }
    let laws = grid_laws::<D>(cfg, geometry, phases, ids, form)?;
    Ok(CellCg::Grid(
        discrete_solver(grid_slot, cfg.discretization, shape)?,
        laws,
    ))
}

/// The face and corner laws of the two phases on the grid: from the composite pixel map,
/// or from the centre pixels `ids` (0 matrix, 1 fibre) in the form `form`.
fn grid_laws<const D: usize>(
    cfg: &super::FftConfig,
    geometry: &FibreGeometry,
    phases: &[Iso; 2],
    ids: &[u32],
    form: Formulation,
) -> Result<GridLaws<D>> {
    if cfg.pixels == PixelRule::Composite {
        let map = PixelMap::<D>::from_geometry(geometry, phases[0], phases[1], cfg.pixels)?;
        GridLaws::from_pixel_map(&map, cfg.discretization)
    } else {
        GridLaws::<D>::from_phases(
            geometry.nx,
            geometry.ny,
            geometry.periods,
            phases,
            ids,
            cfg.discretization,
            form,
        )
    }
}

/// Bytes of the per-frequency constraint bases the CG keeps (one per half-spectrum
/// frequency: up to two complex columns of `components` entries and a tag).
fn basis_bytes(nx: usize, ny: usize, components: usize) -> u64 {
    ((nx / 2 + 1) as u64) * (ny as u64) * (32 * components as u64 + 16)
}

/// Refuses a limit contrast whose extreme phase percolates on the pixel grid.
fn check_percolation(case: &Case, geometry: &FibreGeometry, ids: &[u32]) -> Result<()> {
    let (nx, ny) = (geometry.nx, geometry.ny);
    let axes = |w: [bool; 2]| match w {
        [true, true] => "x and y",
        [true, false] => "x",
        _ => "y",
    };
    if case.contrast == f64::INFINITY {
        if let Some(gap) = case.plane()?.geometry.smallest_gap() {
            if gap <= 0.0 {
                return Err(Error::invalid(format!(
                    "fft: at contrast inf the fibres touch or overlap (smallest gap {gap:.3e} m): \
                     a rigid / perfectly conducting path has no finite effective value; use a \
                     finite contrast"
                )));
            }
        }
        let wraps = phase_wraps(ids, nx, ny, 1, true);
        if wraps.iter().any(|w| *w) {
            return Err(Error::invalid(format!(
                "fft: at contrast inf the fibre pixels connect around the {nx} x {ny} cell \
                 along {} (face or corner neighbours): a rigid / perfectly conducting path has \
                 no finite effective value; refine --resolution if the fibres do not touch, \
                 or use a finite contrast",
                axes(wraps)
            )));
        }
    } else if case.contrast == 0.0 {
        let wraps = phase_wraps(ids, nx, ny, 0, false);
        if !(wraps[0] && wraps[1]) {
            let missing = [!wraps[0], !wraps[1]];
            return Err(Error::invalid(format!(
                "fft: at contrast 0 the matrix pixels do not connect around the {nx} x {ny} \
                 cell along {} through face neighbours (the pores cut the matrix): the \
                 effective value is zero; refine --resolution if the pores do not touch, or \
                 use a positive contrast",
                axes(missing)
            )));
        }
    }
    Ok(())
}

impl FftMethod {
    /// The rotated / staggered path of [`FftMethod`] (module documentation).
    pub(super) fn solve_discrete(&self, case: &Case, ws: &mut Workspace) -> Result<Effective> {
        case.validate_general()?;
        self.config.validate()?;
        self.check_supported(&case.problem)?;
        let cfg = &self.config;
        let discretization = cfg.discretization;
        let limit = case.contrast == 0.0 || case.contrast == f64::INFINITY;
        let form = if case.contrast == f64::INFINITY {
            Formulation::Dual
        } else {
            Formulation::Primal
        };
        if discretization == Discretization::Nodal && case.contrast == f64::INFINITY {
            return Err(Error::invalid(
                "fft: the nodal discretization is a displacement (temperature) form and \
                 takes contrasts in [0, inf); for inf use --discretization rotated|staggered",
            ));
        }
        if cfg.pixels == PixelRule::Composite
            && (limit || discretization == Discretization::Staggered)
        {
            return Err(Error::invalid(format!(
                "fft: composite pixels are not available {}; use --pixels centre",
                if limit {
                    "at contrast 0 or inf (a laminate of a zero or infinite law)"
                } else {
                    "with the staggered discretization (its face and corner laws average pure pixels)"
                }
            )));
        }
        let options = cfg.options();
        let n = cfg.resolution;
        let shape = self.checked_grid(case, Scheme::Cg, basis_bytes)?;
        let started = std::time::Instant::now();
        let geometry = ws.geometry(case.plane()?, n)?.clone();
        let quadrants =
            if discretization == Discretization::Nodal && cfg.pixels == PixelRule::Composite {
                Some(ws.quadrants(case.plane()?, n)?.clone())
            } else {
                None
            };
        let ids: Vec<u32> = geometry
            .centre_inside
            .iter()
            .map(|&b| u32::from(b))
            .collect();
        if limit {
            check_percolation(case, &geometry, &ids)?;
        }
        let full_tensor = super::solves_full_tensor(cfg, case);
        let energy_error;
        let (mut eff, iterations, residual) = match case.problem {
            Problem::Thermal => {
                let phases = [
                    Iso::conductor(case.matrix.conductivity),
                    Iso::conductor(case.inclusion.conductivity),
                ];
                let mut s = cell_cg::<2, 1>(
                    cfg,
                    &mut ws.discrete_thermal,
                    &mut ws.nodal_thermal,
                    &geometry,
                    quadrants.as_ref(),
                    &phases,
                    &ids,
                    form,
                    shape,
                )?;
                let (t, it, res) = if full_tensor {
                    let t = s.effective_tensor(&options)?;
                    energy_error = t.energy_error();
                    (t.tensor, t.iterations, t.residual)
                } else {
                    let sol = s.solve([0.0, 1.0], &options)?;
                    energy_error = sol.energy_error;
                    let (txy, tyy) = (sol.mean[0], sol.mean[1]);
                    ([[tyy, txy], [txy, tyy]], sol.iterations, sol.residual())
                };
                let k = match form {
                    Formulation::Primal => t,
                    Formulation::Dual => invert(&t).ok_or_else(|| {
                        Error::numerical("fft: singular effective resistivity (dual form)")
                    })?,
                };
                (Effective::from_conductivity_tensor(case, k)?, it, res)
            }
            Problem::Tension { .. } | Problem::Shear => {
                let phases = [
                    Iso::elastic(case.matrix.young, case.matrix.poisson),
                    Iso::elastic(case.inclusion.young, case.inclusion.poisson),
                ];
                let mut s = cell_cg::<3, 2>(
                    cfg,
                    &mut ws.discrete_elastic,
                    &mut ws.nodal_elastic,
                    &geometry,
                    quadrants.as_ref(),
                    &phases,
                    &ids,
                    form,
                    shape,
                )?;
                if full_tensor {
                    let key = super::stiffness_key(cfg, case);
                    let t = self.context.get_or_compute(&key, || {
                        let t = s.effective_tensor(&options)?;
                        let tensor = match form {
                            Formulation::Primal => t.tensor,
                            Formulation::Dual => invert(&t.tensor).ok_or_else(|| {
                                Error::numerical("fft: singular effective compliance (dual form)")
                            })?,
                        };
                        Ok(StiffnessSolve {
                            tensor,
                            iterations: t.iterations,
                            residual: t.residual,
                            energy_error: t.energy_error(),
                        })
                    })?;
                    let c = mandel_to_voigt(&t.tensor);
                    energy_error = t.energy_error;
                    (
                        Effective::from_stiffness(case, c)?,
                        t.iterations,
                        t.residual,
                    )
                } else if matches!(case.problem, Problem::Shear) {
                    let sol: LoadSolution<3> = s.solve([0.0, 0.0, 1.0], &options)?;
                    energy_error = sol.energy_error;
                    // Mandel shear load 1: primal mean stress 2 C66 (Voigt), dual mean
                    // strain S33 (Mandel) = 1 / (2 G).
                    let c66 = match form {
                        Formulation::Primal => 0.5 * sol.mean[2],
                        Formulation::Dual => 0.5 / sol.mean[2],
                    };
                    let mut eff = Effective::new(vec![(
                        Property::Shear,
                        case.normalize(Property::Shear, c66),
                    )])?;
                    eff.info.extra.insert("c66".into(), c66);
                    (eff, sol.iterations, sol.residual())
                } else {
                    let sol = s.solve([1.0, 0.0, 0.0], &options)?;
                    energy_error = sol.energy_error;
                    let (young, poisson) = match form {
                        // As the Fourier path: the first stiffness column, square symmetry.
                        Formulation::Primal => {
                            let (c11, c12) = (sol.mean[0], sol.mean[1]);
                            ((c11 * c11 - c12 * c12) / c11, c12 / c11)
                        }
                        // Unit uniaxial stress: the first compliance column.
                        Formulation::Dual => {
                            let (s11, s12) = (sol.mean[0], sol.mean[1]);
                            (1.0 / s11, -s12 / s11)
                        }
                    };
                    let eff = Effective::new(vec![
                        (Property::Young, case.normalize(Property::Young, young)),
                        (Property::Poisson, poisson),
                    ])?;
                    (eff, sol.iterations, sol.residual())
                }
            }
        };
        super::record_solve(
            &mut eff,
            case,
            cfg,
            shape,
            super::SolveFigures {
                iterations,
                residual,
                energy_error,
            },
            [
                "cg",
                &format!(
                    "pixels={} discretization={} form={}",
                    cfg.pixels.choice_name(),
                    discretization.choice_name(),
                    form.name()
                ),
            ],
        );
        eff.info
            .extra
            .insert("seconds".into(), started.elapsed().as_secs_f64());
        Ok(eff)
    }
}
