//! DEM heat conduction on Voronoi cells (paper eqs. 1-5, 10-12).
//!
//! Each particle of the densified packing owns its clipped Voronoi cell (area V_poly); bond
//! i-j conducts H_ij = s_ij e lambda / d_ij (eq. 1) through the shared face of length s_ij.
//! The plate [0, L]^2 has T = `t_bottom` on y = 0 and `t_top` on y = L, adiabatic lateral
//! walls. The steady state is solved directly (sparse Cholesky, [`solve::SteadySolver`]) or
//! reached by the explicit scheme of eq. 5 ([`solve::solve_transient`]); the heat-flux
//! density of eq. 12 gives the ETC of eq. 10, lambda = phi L / Delta T
//! ([`solve::flux_summary`]), cross-checked against the boundary heat flow.
//!
//! Sign conventions: heat flux density phi = -lambda grad T (W/m^2); with T_top > T_bottom
//! phi_y < 0 and the ETC -phi_y L / Delta T is positive. Heat flows are per the thickness e
//! given in the cell (results per unit thickness when e = 1 m).

pub mod config;
pub mod network;
pub mod periodic;
pub mod solve;

use std::sync::Arc;

use crate::core::case::{Case, Effective, Problem, Property};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::fields::{names, FieldKind, Fields};
use crate::core::method::Method;
use crate::stages::tessellation::Network;

pub use config::{BoundaryRule, DemThermalConfig, InterfaceRule, StabilityEstimate, ThermalSolver};
pub use network::{bond_phases, square_lattice_network, BondPhases, ThermalNetwork};
pub use periodic::{periodic_conductivity, PeriodicConduction};
pub use solve::{
    flux_summary, solve_steady, solve_transient, FluxSummary, SteadySolver, TransientRun,
    TransientSettings,
};

/// The transient settings of `config` for a run from `t_initial` recording `profile_times`.
pub fn transient_settings(
    config: &DemThermalConfig,
    t_initial: f64,
    profile_times: Vec<f64>,
) -> TransientSettings {
    TransientSettings {
        t_initial,
        safety: config.safety_factor,
        estimate: config.stability,
        time_step: config.time_step,
        profile_times,
        stationary_tolerance: Some(config.stationary_tolerance),
        max_steps: config.max_steps,
    }
}

/// The DEM thermal method (Table 2's DEM row).
pub struct DemThermal {
    config: DemThermalConfig,
    packing: crate::stages::packing::PackingConfig,
    t_bottom: f64,
    t_top: f64,
    t_initial: f64,
    context: Arc<RunContext>,
}

impl DemThermal {
    /// The method with its settings, the packing's and the imposed temperatures of `test`.
    pub fn new(
        config: DemThermalConfig,
        packing: crate::stages::packing::PackingConfig,
        test: &crate::core::case::HomogeneousTestConfig,
    ) -> DemThermal {
        DemThermal {
            config,
            packing,
            t_bottom: test.t_bottom,
            t_top: test.t_top,
            t_initial: test.t_initial,
            context: RunContext::shared(),
        }
    }

    /// The same method sharing the packings of `context`.
    pub fn in_context(mut self, context: &Arc<RunContext>) -> DemThermal {
        self.context = context.clone();
        self
    }

    /// The network for a cell of side `side` (built once per run context, shared).
    pub fn network(&self, side: f64) -> Result<crate::stages::tessellation::PackedNetwork> {
        crate::stages::tessellation::packed_network(&self.context, &self.packing, side)
    }

    fn thermal_network(&self, network: &Network, case: &Case) -> Result<ThermalNetwork> {
        if case.problem != Problem::Thermal {
            return Err(Error::invalid(
                "the DEM thermal method answers the thermal problem only",
            ));
        }
        let phases = bond_phases(network, case.plane()?);
        ThermalNetwork::build(
            network,
            &phases,
            case,
            self.config.interface,
            self.config.boundary,
            self.t_bottom,
            self.t_top,
        )
    }

    fn answer(
        &self,
        case: &Case,
        net: &ThermalNetwork,
        temperatures: &[f64],
        bonds: usize,
        mut info: crate::core::case::SolveInfo,
    ) -> Result<Effective> {
        let flux = flux_summary(net, temperatures);
        // With perfectly conducting bodies the flows inside them are not known, so the
        // plate sum of eq. 12 is incomplete: the value is the wall-flow ETC, which equals
        // the eq. 12 value to round-off with wall faces at any finite contrast.
        let value = if net.has_bodies() {
            flux.etc_boundary
        } else {
            flux.etc_eq12
        };
        let mut eff = Effective::new(vec![(
            Property::Conductivity,
            case.normalize(Property::Conductivity, value),
        )])?;
        info.particles = Some(net.len());
        info.bonds = Some(bonds);
        info.solver = Some(self.config.solver.name().to_string());
        let x = &mut info.extra;
        if net.has_bodies() {
            let bodies = net.body.iter().flatten().max().map_or(0, |b| b + 1);
            x.insert("conducting_bodies".into(), bodies as f64);
        } else {
            x.insert("etc_eq12".into(), flux.etc_eq12);
        }
        if net.dropped > 0 {
            x.insert("dropped_particles".into(), net.dropped as f64);
        }
        x.insert("etc_boundary".into(), flux.etc_boundary);
        x.insert("etc_relative_difference".into(), flux.relative_difference());
        x.insert("flow_top".into(), flux.flow_top);
        x.insert("flow_bottom".into(), flux.flow_bottom);
        x.insert("mean_flux_x".into(), flux.mean_flux[0]);
        x.insert("mean_flux_y".into(), flux.mean_flux[1]);
        eff.info = info;
        Ok(eff)
    }

    /// Solves `case` on `network` (heat along y); on any cell but the centred fibre also
    /// along x, on the transposed network and cell, reported as the diagnostics
    /// `conductivity_x` and `conductivity_y` (normalized by the matrix).
    fn solve_on(
        &self,
        network: &Network,
        case: &Case,
        steady: Option<&SteadySolver>,
    ) -> Result<Effective> {
        Ok(self.solve_on_with_state(network, case, steady)?.0)
    }

    /// [`DemThermal::solve_on`] with the network and particle temperatures of the test
    /// along y.
    fn solve_on_with_state(
        &self,
        network: &Network,
        case: &Case,
        steady: Option<&SteadySolver>,
    ) -> Result<(Effective, ThermalNetwork, Vec<f64>)> {
        let (mut along_y, net, temperatures) = self.solve_along_y(network, case, steady)?;
        if !case.plane()?.is_centred_fibre() {
            let (along_x, _, _) =
                self.solve_along_y(&network.transposed(), &case.transposed()?, None)?;
            let extra = &mut along_y.info.extra;
            extra.insert("conductivity_x".into(), along_x.values[0].1);
            extra.insert("conductivity_y".into(), along_y.values[0].1);
        }
        Ok((along_y, net, temperatures))
    }

    fn solve_along_y(
        &self,
        network: &Network,
        case: &Case,
        steady: Option<&SteadySolver>,
    ) -> Result<(Effective, ThermalNetwork, Vec<f64>)> {
        let net = self.thermal_network(network, case)?;
        let mut info = crate::core::case::SolveInfo::default();
        let temperatures = match self.config.solver {
            ThermalSolver::Steady => {
                let sol = match steady.filter(|s| s.analysed(&net)) {
                    Some(s) => s.solve(&net)?,
                    None => solve_steady(&net)?,
                };
                info.residual = Some(sol.residual);
                info.dofs = Some(sol.dofs);
                sol.temperatures
            }
            ThermalSolver::Transient => {
                let run = solve_transient(
                    &net,
                    &transient_settings(&self.config, self.t_initial, Vec::new()),
                )?;
                info.iterations = Some(run.steps as usize);
                info.dofs = Some(net.fixed.iter().filter(|f| f.is_none()).count());
                info.extra.insert("time_step".into(), run.time_step);
                info.extra
                    .insert("stability_limit".into(), run.stability_limit);
                info.extra.insert("end_time".into(), run.time);
                run.temperatures
            }
        };
        let eff = self.answer(case, &net, &temperatures, network.bonds.len(), info)?;
        Ok((eff, net, temperatures))
    }
}

impl DemThermal {
    /// True when the packing is periodic: the method then answers the periodic
    /// homogenization problem ([`periodic`]) instead of the plate between walls.
    pub fn is_periodic(&self) -> bool {
        self.packing.boundary == crate::stages::packing::PackingBoundary::Periodic
    }

    /// The periodic network of `cell` (packed and tessellated once per run context).
    pub fn periodic_network(
        &self,
        cell: &crate::core::case::Cell,
    ) -> Result<Arc<(crate::stages::packing::PeriodicPacking, Network)>> {
        crate::stages::tessellation::periodic_network(
            &self.context,
            &self.packing,
            [cell.lx(), cell.ly()],
        )
    }

    /// The periodic problem: the full conductivity tensor of the periodic network of the
    /// cell (value lambda_yy / lambda_m, as the other periodic methods).
    fn solve_periodic(&self, case: &Case) -> Result<Effective> {
        Ok(self.solve_periodic_with_state(case)?.0)
    }

    /// [`DemThermal::solve_periodic`] with the network and the solution it read.
    #[allow(clippy::type_complexity)]
    fn solve_periodic_with_state(
        &self,
        case: &Case,
    ) -> Result<(
        Effective,
        Arc<(crate::stages::packing::PeriodicPacking, Network)>,
        PeriodicConduction,
    )> {
        if self.config.solver != ThermalSolver::Steady {
            return Err(Error::invalid(
                "the periodic DEM solves the steady problem only: use --solver steady",
            ));
        }
        let packed = self.periodic_network(case.plane()?)?;
        let network = &packed.1;
        crate::stages::dem::check_resolution(case.plane()?, &network.radii)?;
        let phases = bond_phases(network, case.plane()?);
        let k = periodic_conductivity(network, &phases, case, self.config.interface)?;
        let mut eff = Effective::from_conductivity_tensor(case, k.tensor)?;
        let info = &mut eff.info;
        info.particles = Some(network.len());
        info.bonds = Some(network.bonds.len());
        info.dofs = Some(k.dofs);
        info.solver = Some("periodic-cholesky".into());
        let x = &mut info.extra;
        let lm = case.matrix.conductivity;
        x.insert("conductivity_x".into(), k.tensor[0][0] / lm);
        x.insert("conductivity_y".into(), k.tensor[1][1] / lm);
        x.insert("conductivity_xy".into(), k.tensor[0][1] / lm);
        if let Some(d) = k.flux_difference {
            x.insert("flux_energy_difference".into(), d);
        }
        if k.dropped > 0 {
            x.insert("dropped_particles".into(), k.dropped as f64);
        }
        if k.bodies > 0 {
            x.insert("conducting_bodies".into(), k.bodies as f64);
        }
        Ok((eff, packed, k))
    }

    /// The answer to `case` and its particle fields, by the code path of
    /// [`Method::solve`] (the answer is the one `solve` returns): see
    /// [`DemThermal::fields`].
    pub fn solve_with_fields(&self, case: &Case) -> Result<(Effective, Vec<Fields>)> {
        if !self.supports(&case.problem) {
            return Err(Error::invalid(
                "the DEM thermal method answers the thermal problem only",
            ));
        }
        case.validate_general()?;
        let particles = |network: &Network| FieldKind::Particles {
            centres: network.centres.clone(),
            radii: network.radii.clone(),
        };
        let (eff, fields) = if self.is_periodic() {
            let (eff, packed, k) = self.solve_periodic_with_state(case)?;
            let field = Fields {
                kind: particles(&packed.1),
                name: "temperature".into(),
                components: names(&["T"]),
                units: "K".into(),
                data: k.temperatures[1].clone(),
                load: vec![0.0, 1.0],
                load_meaning: "the macroscopic temperature gradient G (K/m): T = G.x + w, \
                               w periodic and 0 at the pinned first particle"
                    .into(),
            };
            (eff, vec![field])
        } else {
            let network = self.network(case.plane()?.square_side(self.id())?)?;
            let (eff, net, temperatures) = self.solve_on_with_state(&network.1, case, None)?;
            let flux = flux_summary(&net, &temperatures).particle_flux;
            let load = vec![self.t_bottom, self.t_top];
            let meaning = "the imposed temperatures (deg C) on the bottom (y = 0) and top \
                           (y = L) walls, lateral walls adiabatic";
            let fields = vec![
                Fields {
                    kind: particles(&network.1),
                    name: "temperature".into(),
                    components: names(&["T"]),
                    units: "deg C".into(),
                    data: temperatures,
                    load: load.clone(),
                    load_meaning: meaning.into(),
                },
                Fields {
                    kind: particles(&network.1),
                    name: "heat_flux".into(),
                    components: names(&["qx", "qy"]),
                    units: "W/m^2".into(),
                    data: flux.into_iter().flatten().collect(),
                    load,
                    load_meaning: format!(
                        "{meaning}; the particle flux density of eq. 12, q = -lambda grad T"
                    ),
                },
            ];
            (eff, fields)
        };
        for f in &fields {
            f.validate()?;
        }
        Ok((eff, fields))
    }
}

impl Method for DemThermal {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    /// Insulating fibres (c = 0) always; perfect conductors (c = inf) with the steady
    /// solver.
    fn takes_contrast(&self, _problem: &Problem, contrast: f64) -> bool {
        contrast >= 0.0 && (contrast < f64::INFINITY || self.config.solver == ThermalSolver::Steady)
    }
    fn id(&self) -> &'static str {
        "dem"
    }
    fn row(&self) -> &'static str {
        "DEM"
    }
    fn description(&self) -> &'static str {
        "DEM heat conduction on the Voronoi cells of a densified granular packing (paper eqs. 1-5, 10-12), between walls or periodic"
    }
    fn supports(&self, problem: &Problem) -> bool {
        matches!(problem, Problem::Thermal)
    }
    fn settings(&self) -> serde_json::Value {
        serde_json::json!({
            "dem_thermal": self.config,
            "packing": self.packing,
            "t_bottom": self.t_bottom,
            "t_top": self.t_top,
            "t_initial": self.t_initial,
        })
    }
    /// The particle temperatures of the solve, with the packing's centres and radii:
    /// - between walls (`boundary = walls`), the test along y: `temperature` (deg C, the
    ///   imposed temperatures' unit; particles cut off at c = 0 are held at the mean wall
    ///   temperature) and `heat_flux` (qx, qy, W/m^2, the particle flux density of eq. 12);
    ///   `load` is [t_bottom, t_top];
    /// - periodic: `temperature` (K) under the macroscopic gradient G = (0, 1) K/m, the
    ///   full T = G.x + w with the periodic fluctuation w pinned to 0 at the first
    ///   particle (particles cut off at c = 0 have w = 0); `load` is G.
    fn fields(&self, case: &Case) -> Result<Vec<Fields>> {
        Ok(self.solve_with_fields(case)?.1)
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        if !self.supports(&case.problem) {
            return Err(Error::invalid(
                "the DEM thermal method answers the thermal problem only",
            ));
        }
        case.validate_general()?;
        if self.is_periodic() {
            return self.solve_periodic(case);
        }
        let network = self.network(case.plane()?.square_side(self.id())?)?;
        self.solve_on(&network.1, case, None)
    }
    /// One packing and tessellation for all cases, one symbolic factorization for all
    /// contrasts (the bond pattern does not depend on them), cases in parallel.
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        use rayon::prelude::*;
        let Some(first) = cases.first() else {
            return;
        };
        if self.is_periodic() {
            // One packing per cell (cached in the context), one solve per case.
            (0..cases.len())
                .into_par_iter()
                .for_each(|k| done(k, self.solve(&cases[k])));
            return;
        }
        let network = match cases
            .iter()
            .find(|c| c.domain != first.domain)
            .map_or(Ok(()), |_| {
                Err(Error::invalid("a DEM sweep needs one cell for all cases"))
            })
            .and_then(|_| first.plane())
            .and_then(|cell| cell.square_side(self.id()))
            .and_then(|side| self.network(side))
        {
            Ok(n) => n,
            Err(e) => {
                for k in 0..cases.len() {
                    done(k, Err(e.duplicate()));
                }
                return;
            }
        };
        // The limits change the unknowns (bodies, dropped particles): the shared
        // factorization is that of a finite contrast, the limits get their own.
        let finite = cases.iter().find(|c| !c.is_limit()).unwrap_or(first);
        let steady = match self.config.solver {
            ThermalSolver::Steady => self
                .thermal_network(&network.1, finite)
                .and_then(|net| SteadySolver::new(&net))
                .ok(),
            ThermalSolver::Transient => None,
        };
        (0..cases.len()).into_par_iter().for_each(|k| {
            let case = &cases[k];
            let result = case
                .validate_general()
                .and_then(|_| self.solve_on(&network.1, case, steady.as_ref()));
            done(k, result);
        });
    }
}
