//! Explicit dynamics to quasi-static equilibrium (paper eqs. 8-9).
//!
//! - Masses: m_i = rho V_poly e (the Voronoi cell's mass, eq. 4's mass conservation) and
//!   rotational inertia J_i = m_i R_i^2 / 2 (a disk of radius R_i and mass m_i). An
//!   unknown shared by several particles (the `plane` top edge) carries their summed mass.
//! - Integrator: velocity Verlet in its leapfrog form with viscous damping c = 2 zeta
//!   omega_0 m (centred in time):
//!   v_{n+1/2} = [(1 - c dt / 2m) v_{n-1/2} + dt F_n / m] / (1 + c dt / 2m),
//!   q_{n+1} = q_n + dt v_{n+1/2}, F_n the resultant of the bond forces (computed bond
//!   by bond, matrix-free) and of the imposed displacements.
//! - omega_0, the lowest frequency, is estimated by the Rayleigh quotient of the trial
//!   shape u_x = u_y = sin(pi x / L) sin(pi y / L) on the unknowns (an upper bound of the
//!   fundamental, so the damping ratio of the slowest mode is at least zeta).
//! - Time step: dt = safety * 2 / omega_max, omega_max^2 bounded by Gershgorin on
//!   M^-1/2 K M^-1/2.
//! - Loading ramp: the prescribed displacement follows delta (1 - cos(pi t / t_r)) / 2
//!   for t < t_r = ramp_periods * 2 pi / omega_0, then delta.
//! - Equilibrium: after the ramp, ||F_free||_2 <= tolerance * ||F_prescribed||_2 (the
//!   out-of-balance force on the unknowns over the reactions on the imposed DOFs).

use std::time::Instant;

use super::lattice::Lattice;
use super::loading::{Constraints, Dof};
use crate::core::error::{Error, Result};

/// Settings of the explicit solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExplicitSettings {
    /// Density rho (kg/m^3).
    pub density: f64,
    /// Damping ratio zeta relative to omega_0.
    pub damping_ratio: f64,
    /// Fraction of the stable step 2 / omega_max.
    pub safety: f64,
    /// Ramp duration in periods 2 pi / omega_0.
    pub ramp_periods: f64,
    /// Equilibrium tolerance on ||F_free|| / ||F_prescribed||.
    pub tolerance: f64,
    /// Step limit.
    pub max_steps: usize,
}

impl ExplicitSettings {
    /// The explicit solver's settings of `config` for material density `density`
    /// (kg/m^3).
    pub fn of(config: &super::DemElasticConfig, density: f64) -> ExplicitSettings {
        ExplicitSettings {
            density,
            damping_ratio: config.damping_ratio,
            safety: config.explicit_safety,
            ramp_periods: config.ramp_periods,
            tolerance: config.explicit_tolerance,
            max_steps: config.explicit_max_steps,
        }
    }
}

/// The outcome of an explicit run.
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitResult {
    /// Global displacement (m, rad).
    pub u: Vec<f64>,
    pub steps: usize,
    /// Final ||F_free|| / ||F_prescribed||.
    pub residual: f64,
    /// Time step (s).
    pub dt: f64,
    /// Estimated lowest circular frequency (rad/s).
    pub omega_min: f64,
    /// Bound on the highest circular frequency (rad/s).
    pub omega_max: f64,
    /// Wall-clock time (s).
    pub seconds: f64,
}

/// Runs the damped explicit dynamics of `lattice` under `c` to equilibrium.
pub fn solve_explicit(
    lattice: &Lattice,
    c: &Constraints,
    s: &ExplicitSettings,
) -> Result<ExplicitResult> {
    let start = Instant::now();
    if c.has_bodies() {
        return Err(Error::invalid(
            "the explicit lattice solver does not integrate rigid fibres (contrast inf); use \
             the static solver",
        ));
    }
    crate::core::error::require_positive("density", s.density)?;
    crate::core::error::require_positive("damping ratio", s.damping_ratio)?;
    crate::core::error::require_positive("explicit tolerance", s.tolerance)?;
    crate::core::error::require_positive("ramp periods", s.ramp_periods)?;
    if !(s.safety > 0.0 && s.safety < 1.0) {
        return Err(Error::invalid(format!(
            "explicit safety factor must lie in (0, 1), got {}",
            s.safety
        )));
    }
    let n = lattice.len();
    let ndof = lattice.dofs();
    // Global masses.
    let mut mass = vec![0.0; ndof];
    for k in 0..n {
        let m = s.density * lattice.areas[k] * lattice.thickness;
        if !(m > 0.0 && m.is_finite()) {
            return Err(Error::invalid(format!(
                "particle {k} has a non-positive cell area: no mass"
            )));
        }
        mass[3 * k] = m;
        mass[3 * k + 1] = m;
        mass[3 * k + 2] = 0.5 * m * lattice.radii[k] * lattice.radii[k];
    }
    let mut m_free = vec![0.0; c.free];
    for (d, map) in c.map.iter().enumerate() {
        if let Dof::Free(p) = *map {
            m_free[p] += mass[d];
        }
    }
    // omega_max: Gershgorin bound of M^-1/2 K M^-1/2 (global, conservative).
    let mut row = vec![0.0; ndof];
    for bond in &lattice.bonds {
        let idx = bond.dofs();
        for (r, &gr) in idx.iter().enumerate() {
            for (col, &gc) in idx.iter().enumerate() {
                row[gr] += bond.stiffness[r][col].abs() / (mass[gr] * mass[gc]).sqrt();
            }
        }
    }
    let omega_max = row.iter().cloned().fold(0.0, f64::max).sqrt();
    // omega_0: Rayleigh quotient of the sine bump on the unknowns.
    let l = lattice.side;
    let mut trial = vec![0.0; ndof];
    let mut counts = vec![0usize; c.free];
    for map in &c.map {
        if let Dof::Free(p) = *map {
            counts[p] += 1;
        }
    }
    for k in 0..n {
        let [x, y] = lattice.centres[k];
        let b = (std::f64::consts::PI * x / l).sin() * (std::f64::consts::PI * y / l).sin();
        for r in 0..2 {
            if let Dof::Free(p) = c.map[3 * k + r] {
                if counts[p] == 1 {
                    trial[3 * k + r] = b;
                }
            }
        }
    }
    let mut g = vec![0.0; ndof];
    lattice.apply(&trial, &mut g);
    let num: f64 = trial.iter().zip(&g).map(|(a, b)| a * b).sum();
    let den: f64 = trial.iter().zip(&mass).map(|(a, m)| a * a * m).sum();
    let omega_0 = (num / den).sqrt();
    if !(omega_0.is_finite() && omega_0 > 0.0 && omega_max.is_finite()) {
        return Err(Error::numerical(
            "explicit solver: cannot estimate the lattice frequencies",
        ));
    }
    let dt = s.safety * 2.0 / omega_max;
    let t_ramp = s.ramp_periods * 2.0 * std::f64::consts::PI / omega_0;
    let damp: Vec<f64> = m_free
        .iter()
        .map(|m| 2.0 * s.damping_ratio * omega_0 * m * dt / (2.0 * m))
        .collect();
    let mut q = vec![0.0; c.free];
    let mut v = vec![0.0; c.free];
    let mut u = vec![0.0; ndof];
    let mut force = vec![0.0; c.free];
    let mut residual = f64::INFINITY;
    for step in 0..s.max_steps {
        let t = step as f64 * dt;
        let load = if t < t_ramp {
            0.5 * (1.0 - (std::f64::consts::PI * t / t_ramp).cos())
        } else {
            1.0
        };
        c.expand(&q, load, &mut u);
        lattice.apply(&u, &mut g);
        force.iter_mut().for_each(|f| *f = 0.0);
        let mut reaction2 = 0.0;
        for (d, map) in c.map.iter().enumerate() {
            match *map {
                Dof::Free(p) => force[p] -= g[d],
                Dof::Prescribed(_) => reaction2 += g[d] * g[d],
                Dof::Body { .. } => {}
            }
        }
        if t >= t_ramp {
            let f2: f64 = force.iter().map(|f| f * f).sum();
            residual = (f2 / reaction2).sqrt();
            if residual <= s.tolerance {
                return Ok(ExplicitResult {
                    u,
                    steps: step,
                    residual,
                    dt,
                    omega_min: omega_0,
                    omega_max,
                    seconds: start.elapsed().as_secs_f64(),
                });
            }
        }
        for p in 0..c.free {
            let a = damp[p];
            v[p] = ((1.0 - a) * v[p] + dt * force[p] / m_free[p]) / (1.0 + a);
            q[p] += dt * v[p];
        }
    }
    Err(Error::NotConverged {
        solver: "DEM explicit (damped velocity Verlet)".into(),
        iterations: s.max_steps,
        residual,
        tolerance: s.tolerance,
    })
}
