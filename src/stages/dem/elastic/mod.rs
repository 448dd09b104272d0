//! DEM elasticity: the cohesive Euler-Bernoulli beam lattice (paper eqs. 6-9).
//!
//! Pipeline: packing -> Delaunay/Voronoi network -> one beam per bond ([`beam`], eqs. 6-7,
//! assembled by [`lattice`]) -> the tests of the paper's Fig. 5 ([`loading`]) solved
//! directly ([`static_solver`], sparse Cholesky) or by damped explicit dynamics
//! ([`explicit`], eqs. 8-9) -> E, nu or G. The microscopic parameters (r_mu, E_mu) are
//! calibrated on the homogeneous packing ([`calibration`], Fig. 6) unless given.
//!
//! Units: SI (m, Pa, N per thickness e). Plane stress; the section of a beam is e x h.

// Small dense element matrices read best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod beam;
pub mod calibration;
pub mod config;
pub mod explicit;
pub mod fixtures;
pub mod lattice;
pub mod loading;
pub mod periodic;
pub mod static_solver;
#[cfg(test)]
mod tests;
pub mod vtk;

use std::sync::Arc;

use rayon::prelude::*;

use crate::core::case::{Case, Effective, Problem, Property};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::fields::{names, FieldKind, Fields};
use crate::core::method::Method;
use crate::stages::packing::PackingConfig;
use crate::stages::tessellation::Network;
use crate::stages::tessellation::{packed_network, PackedNetwork};

pub use calibration::{calibrate, Calibration, CalibrationPoint, CalibrationTarget};
pub use config::{Calibrate, DemElasticConfig, ElasticSolver, MicroParameter, SectionRule};
pub use explicit::{solve_explicit, ExplicitResult, ExplicitSettings};
pub use lattice::{BeamParameters, InterfaceRule, Lattice};
pub use loading::{measure, Constraints, Edges, Measured};
pub use periodic::{periodic_stiffness, PeriodicElasticity};
pub use static_solver::StaticSolver;
pub use vtk::write_vtk;

/// The calibration target of `config` for a matrix of Young modulus `young` (Pa) and
/// Poisson ratio `poisson`.
pub fn calibration_target(
    config: &DemElasticConfig,
    young: f64,
    poisson: f64,
) -> CalibrationTarget {
    CalibrationTarget {
        young,
        poisson,
        fixed_r_mu: config.r_mu.value(),
        fixed_e_mu: config.e_mu.value(),
        r_grid: config.calibration_r_mu.clone(),
        e_grid: config.calibration_e_mu.clone(),
        strain: config.strain,
        section: config.section,
    }
}

/// The calibration of `network` for `target`, computed once per run context and packing
/// (`key` names the packing).
pub fn cached_calibration(
    context: &RunContext,
    key: &str,
    network: &Network,
    cell: &crate::core::case::Cell,
    target: &CalibrationTarget,
) -> Result<Arc<Calibration>> {
    // The calibration is homogeneous: it depends on the plate, not on the fibres.
    let side = cell.square_side("dem")?;
    let key = format!("{key}|{side:e}|{:e}|{target:?}", cell.thickness);
    let plate = crate::core::case::Cell::single(side, 0.25 * side, cell.thickness);
    context.get_or_compute(&key, || calibrate(network, plate, target))
}

/// The beam parameters of `case` from the calibration (fibre E_mu = E_mu E_i / E_m).
pub fn case_parameters(
    case: &Case,
    cal: &Calibration,
    interface: InterfaceRule,
) -> Result<BeamParameters> {
    if (case.inclusion.poisson - case.matrix.poisson).abs() > 1e-12 {
        return Err(Error::invalid(
            "the DEM lattice uses one r_mu for both phases: the fibre's Poisson ratio must equal the matrix's",
        ));
    }
    let p = BeamParameters {
        r_mu: cal.r_mu,
        e_mu_matrix: cal.e_mu,
        e_mu_inclusion: cal.e_mu * case.inclusion.young / case.matrix.young,
        interface,
        section: cal.section,
    };
    p.validate()?;
    Ok(p)
}

/// A solved test on one lattice.
#[derive(Debug, Clone)]
pub struct ElasticSolution {
    pub lattice: Lattice,
    pub constraints: Constraints,
    /// Global displacement (m, rad).
    pub u: Vec<f64>,
    /// Holding forces g = K u (N, N m): the reactions on the prescribed DOFs, round-off
    /// (static) or the residual (explicit) elsewhere.
    pub g: Vec<f64>,
    pub measured: Measured,
    /// Diagnostics of the explicit run.
    pub explicit: Option<ExplicitResult>,
}

impl ElasticSolution {
    /// The reactions: g on the prescribed DOFs, zero on the unknowns.
    pub fn reactions(&self) -> Vec<f64> {
        self.g
            .iter()
            .zip(&self.constraints.map)
            .map(|(g, d)| match d {
                loading::Dof::Prescribed(_) => *g,
                loading::Dof::Free(_) | loading::Dof::Body { .. } => 0.0,
            })
            .collect()
    }

    /// Stored energy 1/2 u . K u = 1/2 u . g (J; g = K u the internal forces).
    pub fn strain_energy(&self) -> f64 {
        0.5 * self.u.iter().zip(&self.g).map(|(a, b)| a * b).sum::<f64>()
    }

    /// Half the work of the reactions on the imposed displacements, 1/2 r . u (J); equals
    /// [`Self::strain_energy`] at equilibrium (Clapeyron).
    pub fn reaction_work(&self) -> f64 {
        0.5 * self
            .reactions()
            .iter()
            .zip(&self.u)
            .map(|(r, u)| r * u)
            .sum::<f64>()
    }

    /// Love-Weber stress per particle (Pa), Voigt (s_xx, s_yy, s_xy).
    pub fn stress(&self) -> Vec<[f64; 3]> {
        self.lattice.love_weber_stress(
            &self.u,
            &self.reactions(),
            &self.constraints.edges.wall_branch,
        )
    }

    /// The answer to `case`: normalized E and nu (tension) or G (shear).
    pub fn effective(&self, case: &Case) -> Result<Effective> {
        let m = &self.measured;
        let values = match case.problem {
            Problem::Tension { .. } => vec![
                (Property::Young, case.normalize(Property::Young, m.modulus)),
                (Property::Poisson, m.poisson),
            ],
            Problem::Shear => vec![(Property::Shear, case.normalize(Property::Shear, m.modulus))],
            Problem::Thermal => return Err(Error::invalid("not an elastic problem")),
        };
        let mut eff = Effective::new(values)?;
        eff.info.particles = Some(self.lattice.len());
        eff.info.bonds = Some(self.lattice.bonds.len());
        eff.info.dofs = Some(self.constraints.free);
        let e = &self.constraints.edges;
        eff.info.extra.insert("gauge_x_m".into(), e.gauge_x);
        eff.info.extra.insert("gauge_y_m".into(), e.gauge_y);
        eff.info.extra.insert("reaction_n".into(), m.reaction);
        match &self.explicit {
            Some(x) => {
                eff.info.solver = Some("explicit".into());
                eff.info.iterations = Some(x.steps);
                eff.info.residual = Some(x.residual);
                eff.info.extra.insert("explicit_dt_s".into(), x.dt);
                eff.info.extra.insert("explicit_seconds".into(), x.seconds);
            }
            None => eff.info.solver = Some("static".into()),
        }
        Ok(eff)
    }
}

/// Solves `problem` on `network` in the case's cell with beams `params`, by `solver`
/// (the static solver may be given to reuse its symbolic factorization).
pub fn solve_network(
    network: &Network,
    case: &Case,
    params: &BeamParameters,
    config: &DemElasticConfig,
    solver: ElasticSolver,
    prepared: Option<&(Constraints, StaticSolver)>,
) -> Result<ElasticSolution> {
    let lattice = Lattice::new(network, case.plane()?, params)?;
    // Pores and rigid fibres change the unknowns: the shared factorization is that of a
    // finite contrast.
    let limit = params.e_mu_inclusion == 0.0 || params.e_mu_inclusion == f64::INFINITY;
    let prepared = prepared.filter(|_| !limit);
    let constraints = match prepared {
        Some((c, _)) => c.clone(),
        None => {
            let c = Constraints::new(
                case.problem,
                config.strain * case.plane()?.lx(),
                lattice.len(),
                Edges::new(network)?,
            )?;
            if params.e_mu_inclusion == 0.0 {
                c.without_particles(&lattice.floating_particles())
            } else if params.e_mu_inclusion == f64::INFINITY {
                c.with_bodies(&lattice.rigid_bodies(), &lattice.centres)?
            } else {
                c
            }
        }
    };
    let (u, explicit) = match solver {
        ElasticSolver::Static => {
            let u = match prepared {
                Some((_, s)) => s.solve(&lattice, &constraints)?,
                None => StaticSolver::new(&lattice, &constraints)?.solve(&lattice, &constraints)?,
            };
            (u, None)
        }
        ElasticSolver::Explicit => {
            // The masses use the matrix density (the quasi-static answer does not
            // depend on the masses).
            let density = case.matrix.density;
            let r = solve_explicit(
                &lattice,
                &constraints,
                &ExplicitSettings::of(config, density),
            )?;
            (r.u.clone(), Some(r))
        }
    };
    let mut g = vec![0.0; u.len()];
    lattice.apply(&u, &mut g);
    let measured = measure(&lattice, &constraints, &u, &g)?;
    Ok(ElasticSolution {
        lattice,
        constraints,
        u,
        g,
        measured,
        explicit,
    })
}

/// The DEM beam-lattice method.
pub struct DemElastic {
    packing: PackingConfig,
    config: DemElasticConfig,
    context: Arc<RunContext>,
}

impl DemElastic {
    /// The method on the packing of `packing` with the lattice settings `config`, in a
    /// context of its own.
    pub fn new(packing: PackingConfig, config: DemElasticConfig) -> DemElastic {
        DemElastic {
            packing,
            config,
            context: RunContext::shared(),
        }
    }

    /// The same method sharing the packings and calibrations of `context`.
    pub fn in_context(mut self, context: &Arc<RunContext>) -> DemElastic {
        self.context = context.clone();
        self
    }

    /// Network and calibration for cases in `cell` with matrix `matrix`.
    pub fn prepare(
        &self,
        cell: &crate::core::case::Cell,
        matrix: &crate::core::case::Material,
    ) -> Result<(PackedNetwork, Arc<Calibration>)> {
        let network = packed_network(&self.context, &self.packing, cell.square_side("dem")?)?;
        crate::stages::dem::check_resolution(cell, &network.1.radii)?;
        let target = calibration_target(&self.config, matrix.young, matrix.poisson);
        let key = crate::core::context::key_of(&self.packing);
        let cal = cached_calibration(&self.context, &key, &network.1, cell, &target)?;
        Ok((network, cal))
    }

    fn solve_one(
        &self,
        network: &Network,
        cal: &Calibration,
        case: &Case,
        prepared: Option<&(Constraints, StaticSolver)>,
    ) -> Result<Effective> {
        Ok(self.solve_one_with_state(network, cal, case, prepared)?.0)
    }

    /// [`DemElastic::solve_one`] with the solved test (the test along x).
    fn solve_one_with_state(
        &self,
        network: &Network,
        cal: &Calibration,
        case: &Case,
        prepared: Option<&(Constraints, StaticSolver)>,
    ) -> Result<(Effective, ElasticSolution)> {
        case.validate_general()?;
        let cfg = &self.config;
        let params = case_parameters(case, cal, cfg.interface)?;
        let sol = solve_network(network, case, &params, cfg, cfg.solver, prepared)?;
        if let Some(dir) = &cfg.vtk_dir {
            let path = std::path::Path::new(dir).join(format!(
                "dem_elastic_{}_c{}.vtk",
                case.problem.name(),
                case.contrast
            ));
            write_vtk(&sol, &path)?;
        }
        let mut eff = sol.effective(case)?;
        // Tension along y too on any cell but the centred fibre: the tension test of the
        // transposed network and cell.
        if matches!(case.problem, Problem::Tension { .. }) && !case.plane()?.is_centred_fibre() {
            let transposed = case.transposed()?;
            let along_y = solve_network(
                &network.transposed(),
                &transposed,
                &params,
                cfg,
                cfg.solver,
                None,
            )?
            .effective(&transposed)?;
            let extra = &mut eff.info.extra;
            extra.insert("young_x".into(), eff.values[0].1);
            extra.insert("young_y".into(), along_y.values[0].1);
            extra.insert("poisson_yx".into(), along_y.values[1].1);
        }
        eff.info.extra.insert("r_mu".into(), cal.r_mu);
        eff.info.extra.insert("e_mu_pa".into(), cal.e_mu);
        Ok((eff, sol))
    }
}

impl DemElastic {
    /// True when the packing is periodic: the method then answers the periodic
    /// homogenization problem ([`periodic`]) instead of the plate between walls.
    pub fn is_periodic(&self) -> bool {
        self.packing.boundary == crate::stages::packing::PackingBoundary::Periodic
    }

    /// The periodic network of `cell` and the calibration on its homogeneous periodic
    /// lattice (each computed once per run context).
    #[allow(clippy::type_complexity)]
    pub fn prepare_periodic(
        &self,
        cell: &crate::core::case::Cell,
        matrix: &crate::core::case::Material,
    ) -> Result<(
        Arc<(crate::stages::packing::PeriodicPacking, Network)>,
        Arc<Calibration>,
    )> {
        let lengths = [cell.lx(), cell.ly()];
        let packed =
            crate::stages::tessellation::periodic_network(&self.context, &self.packing, lengths)?;
        crate::stages::dem::check_resolution(cell, &packed.1.radii)?;
        let target = calibration_target(&self.config, matrix.young, matrix.poisson);
        let key = crate::core::context::key_of(&(
            "periodic-calibration",
            &self.packing,
            lengths,
            cell.thickness,
            format!("{target:?}"),
        ));
        let network = &packed.1;
        let cal = self.context.get_or_compute(&key, || {
            // The lattice is linear in E_mu: one solve per r_mu at E_mu = 1 Pa, scaled.
            let unit = std::cell::RefCell::new(Vec::<CalibrationPoint>::new());
            calibration::calibrate_with(
                |r, e| {
                    let known = unit.borrow().iter().find(|p| p.r_mu == r).copied();
                    let p = match known {
                        Some(p) => p,
                        None => {
                            let p = periodic::periodic_calibration_point(
                                network,
                                cell,
                                r,
                                1.0,
                                target.section,
                            )?;
                            unit.borrow_mut().push(p);
                            p
                        }
                    };
                    Ok(CalibrationPoint {
                        e_mu: e,
                        young: p.young * e,
                        ..p
                    })
                },
                &target,
            )
        })?;
        Ok((packed.clone(), cal))
    }

    /// The periodic problem: the full stiffness tensor of the periodic lattice of the
    /// cell, read as E_x and nu_xy (tension) or G (shear) like the other periodic methods.
    fn solve_periodic(&self, case: &Case) -> Result<Effective> {
        Ok(self.solve_periodic_with_state(case)?.0)
    }

    /// [`DemElastic::solve_periodic`] with the lattice and the solution it read.
    fn solve_periodic_with_state(
        &self,
        case: &Case,
    ) -> Result<(Effective, Lattice, PeriodicElasticity)> {
        case.validate_general()?;
        if !self.supports(&case.problem) {
            return Err(Error::invalid(format!(
                "the elastic DEM (dem) does not solve the {} problem",
                case.problem.name()
            )));
        }
        if self.config.solver != ElasticSolver::Static {
            return Err(Error::invalid(
                "the periodic DEM lattice is solved by the static solver only: use --solver static",
            ));
        }
        let (packed, cal) = self.prepare_periodic(case.plane()?, &case.matrix)?;
        let network = &packed.1;
        let params = case_parameters(case, &cal, self.config.interface)?;
        let lattice = Lattice::new(network, case.plane()?, &params)?;
        let period = [case.plane()?.lx(), case.plane()?.ly()];
        let k = periodic_stiffness(&lattice, period)?;
        let moduli = crate::core::case::plane_stress_moduli(k.tensor)?;
        let mut eff = Effective::from_stiffness(case, k.tensor)?;
        let info = &mut eff.info;
        info.particles = Some(lattice.len());
        info.bonds = Some(lattice.bonds.len());
        info.dofs = Some(k.dofs);
        info.solver = Some("periodic-static".into());
        let x = &mut info.extra;
        x.insert(
            "young_x".into(),
            case.normalize(Property::Young, moduli.young_x),
        );
        x.insert(
            "young_y".into(),
            case.normalize(Property::Young, moduli.young_y),
        );
        x.insert("poisson_xy".into(), moduli.poisson_xy);
        x.insert(
            "shear_xy".into(),
            case.normalize(Property::Shear, moduli.shear),
        );
        x.insert("r_mu".into(), cal.r_mu);
        x.insert("e_mu_pa".into(), cal.e_mu);
        if k.dropped > 0 {
            x.insert("dropped_particles".into(), k.dropped as f64);
        }
        if k.bodies > 0 {
            x.insert("rigid_bodies".into(), k.bodies as f64);
        }
        Ok((eff, lattice, k))
    }

    /// The answer to `case` and its particle fields, by the code path of
    /// [`Method::solve`] (the answer is the one `solve` returns): see
    /// [`DemElastic::fields`].
    pub fn solve_with_fields(&self, case: &Case) -> Result<(Effective, Vec<Fields>)> {
        if !self.supports(&case.problem) {
            return Err(Error::invalid(format!(
                "the elastic DEM (dem) does not solve the {} problem",
                case.problem.name()
            )));
        }
        let displacement = |lattice: &Lattice, data, load, meaning: &str| Fields {
            kind: FieldKind::Particles {
                centres: lattice.centres.clone(),
                radii: lattice.radii.clone(),
            },
            name: "displacement".into(),
            components: names(&["ux", "uy", "rotation"]),
            units: "m, m, rad".into(),
            data,
            load,
            load_meaning: meaning.into(),
        };
        let (eff, fields) = if self.is_periodic() {
            let (eff, lattice, k) = self.solve_periodic_with_state(case)?;
            let (column, load) = match case.problem {
                Problem::Shear => (2, vec![0.0, 0.0, 1.0]),
                _ => (0, vec![1.0, 0.0, 0.0]),
            };
            let field = displacement(
                &lattice,
                k.displacements[column].clone(),
                load,
                "the macroscopic Voigt strain E (exx, eyy, gxy): u = E x + u~, u~ periodic \
                 and 0 at the pinned particle, rotations periodic",
            );
            (eff, vec![field])
        } else {
            let (network, cal) = self.prepare(case.plane()?, &case.matrix)?;
            let (eff, sol) = self.solve_one_with_state(&network.1, &cal, case, None)?;
            let meaning = match case.problem {
                Problem::Shear => {
                    "the imposed displacement delta (m): u_x = 0 on the bottom edge, u_y = 0 \
                     on the left, u_x = delta on the top, u_y = delta on the right"
                }
                _ => {
                    "the imposed displacement delta (m): u_x = 0 on the left edge, u_y = 0 \
                     on the bottom, u_x = delta on the right, the top edge plane (one common \
                     u_y) or free as the problem says"
                }
            };
            let load = vec![sol.constraints.delta];
            let stress = Fields {
                name: "stress".into(),
                components: names(&["sxx", "syy", "sxy"]),
                units: "Pa".into(),
                data: sol.stress().into_iter().flatten().collect(),
                load_meaning: format!("{meaning}; the Love-Weber stress of each particle"),
                ..displacement(&sol.lattice, Vec::new(), load.clone(), "")
            };
            let field = displacement(&sol.lattice, sol.u, load, meaning);
            (eff, vec![field, stress])
        };
        for f in &fields {
            f.validate()?;
        }
        Ok((eff, fields))
    }
}

impl Method for DemElastic {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    /// Pores (c = 0) always; rigid fibres (c = inf) with the static solver.
    fn takes_contrast(&self, _problem: &Problem, contrast: f64) -> bool {
        contrast >= 0.0 && (contrast < f64::INFINITY || self.config.solver == ElasticSolver::Static)
    }
    fn id(&self) -> &'static str {
        "dem"
    }

    fn row(&self) -> &'static str {
        "DEM"
    }

    fn description(&self) -> &'static str {
        "DEM cohesive Euler-Bernoulli beam lattice on the Delaunay network of the densified packing (paper eqs. 6-9), between walls or periodic, calibrated on the homogeneous packing"
    }

    fn supports(&self, problem: &Problem) -> bool {
        matches!(problem, Problem::Tension { .. } | Problem::Shear)
    }

    fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "dem_elastic": self.config,
            "packing": self.packing,
        })
    }

    /// The particle displacements of the test (the one along x for tension), with the
    /// packing's centres and radii: `displacement` (ux, uy in m, rotation in rad,
    /// counter-clockwise).
    /// - Between walls: the solved test under the imposed edge displacement delta =
    ///   `strain` L (m, the `load`), and `stress` (sxx, syy, sxy; Pa), the Love-Weber
    ///   stress of each particle. Particles cut off at c = 0 are held at 0.
    /// - Periodic: under the macroscopic Voigt strain E = (1, 0, 0) (tension) or
    ///   (0, 0, 1) (shear, gamma_xy = 1) (the `load`), the full u = E x + u~ (x the centre
    ///   in the cell) with the periodic fluctuation u~ pinned to 0 at one particle, and
    ///   the (periodic) rotations. Particles cut off at c = 0 have u~ = 0 and rotation 0.
    fn fields(&self, case: &Case) -> Result<Vec<Fields>> {
        Ok(self.solve_with_fields(case)?.1)
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        if self.is_periodic() {
            return self.solve_periodic(case);
        }
        let (network, cal) = self.prepare(case.plane()?, &case.matrix)?;
        self.solve_one(&network.1, &cal, case, None)
    }

    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        if cases.is_empty() {
            return;
        }
        if self.is_periodic() {
            // The packing and calibration are cached in the context: one solve per case.
            cases
                .par_iter()
                .enumerate()
                .for_each(|(k, case)| done(k, self.solve(case)));
            return;
        }
        // Cases of one sweep share the cell and matrix; group by problem so that each
        // group reuses one symbolic factorization.
        let first = &cases[0];
        let prepared = first
            .plane()
            .and_then(|cell| self.prepare(cell, &first.matrix));
        let (network, cal) = match prepared {
            Ok(p) => p,
            Err(e) => {
                let msg = e.to_string();
                for k in 0..cases.len() {
                    done(
                        k,
                        Err(Error::numerical(format!("DEM elastic setup: {msg}"))),
                    );
                }
                return;
            }
        };
        let mut by_problem: Vec<(Problem, Result<(Constraints, StaticSolver)>)> = Vec::new();
        // The limits change the unknowns or are refused: they solve on their own.
        for case in cases.iter().filter(|c| !c.is_limit()) {
            if by_problem.iter().any(|(p, _)| *p == case.problem) || !self.supports(&case.problem) {
                continue;
            }
            let setup = (|| {
                let params = case_parameters(case, &cal, self.config.interface)?;
                let lattice = Lattice::new(&network.1, case.plane()?, &params)?;
                let c = Constraints::new(
                    case.problem,
                    self.config.strain * case.plane()?.lx(),
                    lattice.len(),
                    Edges::new(&network.1)?,
                )?;
                let s = StaticSolver::new(&lattice, &c)?;
                Ok((c, s))
            })();
            by_problem.push((case.problem, setup));
        }
        cases.par_iter().enumerate().for_each(|(k, case)| {
            let result = if !self.supports(&case.problem) {
                Err(Error::invalid(format!(
                    "the elastic DEM (dem) does not solve the {} problem",
                    case.problem.name()
                )))
            } else if case.domain != first.domain || case.matrix != first.matrix || case.is_limit()
            {
                self.solve(case)
            } else {
                match by_problem.iter().find(|(p, _)| *p == case.problem) {
                    Some((_, Ok(prep))) => self.solve_one(&network.1, &cal, case, Some(prep)),
                    Some((_, Err(e))) => Err(Error::numerical(format!("DEM elastic setup: {e}"))),
                    None => self.solve(case),
                }
            };
            done(k, result);
        });
    }
}
