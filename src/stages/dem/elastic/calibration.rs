//! Calibration of the microscopic beam parameters (paper Fig. 6).
//!
//! On the homogeneous packing, the tension test (`plane` top edge, see [`super::loading`])
//! gives the macroscopic E_M and nu_M of a lattice with parameters (r_mu, E_mu). The
//! lattice is linear in E_mu: every bond stiffness is proportional to E_mu, so the
//! displacement field does not depend on E_mu and E_M is exactly proportional to it, and
//! nu_M depends on r_mu only. The inversion therefore solves nu_M(r_mu) = nu by bracketed
//! false position (Illinois) on r_mu, then scales E_mu to hit E_M = E exactly.

use serde::{Deserialize, Serialize};

use super::beam::SectionRule;
use super::lattice::{BeamParameters, InterfaceRule, Lattice};
use super::loading::{measure, Constraints, Edges};
use super::static_solver::StaticSolver;
use crate::core::case::{Cell, Problem, TopEdge};
use crate::core::error::{Error, Result};
use crate::stages::tessellation::Network;

/// One point of the calibration map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalibrationPoint {
    pub r_mu: f64,
    /// Beam modulus (Pa).
    pub e_mu: f64,
    /// Macroscopic Young modulus E_M (Pa).
    pub young: f64,
    /// Macroscopic Poisson ratio nu_M.
    pub poisson: f64,
}

/// The calibrated parameters and the map they were read from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Calibrated r_mu.
    pub r_mu: f64,
    /// Calibrated E_mu (Pa).
    pub e_mu: f64,
    /// The height rule of the beam sections the parameters are for.
    #[serde(default)]
    pub section: SectionRule,
    /// E_M reached with them (Pa).
    pub young: f64,
    /// nu_M reached with them.
    pub poisson: f64,
    /// The (r_mu, E_mu) grid swept.
    pub grid: Vec<CalibrationPoint>,
    /// Static solves used by the inversion (grid excluded).
    pub evaluations: usize,
}

/// What to calibrate for.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationTarget {
    /// Target E_M (Pa).
    pub young: f64,
    /// Target nu_M.
    pub poisson: f64,
    /// A fixed r_mu instead of inverting nu_M.
    pub fixed_r_mu: Option<f64>,
    /// A fixed E_mu (Pa) instead of inverting E_M.
    pub fixed_e_mu: Option<f64>,
    /// r_mu values of the map (also the brackets of the nu inversion).
    pub r_grid: Vec<f64>,
    /// E_mu values of the map (Pa).
    pub e_grid: Vec<f64>,
    /// Imposed strain delta / L of the test.
    pub strain: f64,
    /// Height rule of the beam sections.
    pub section: SectionRule,
}

/// The homogeneous tension test on one network, with its reusable factorization.
pub struct HomogeneousTest<'a> {
    network: &'a Network,
    cell: Cell,
    constraints: Constraints,
    solver: StaticSolver,
    section: SectionRule,
}

impl<'a> HomogeneousTest<'a> {
    /// Prepares the `plane` tension test of `network` in `cell` at strain `strain`.
    pub fn new(
        network: &'a Network,
        cell: Cell,
        strain: f64,
        section: SectionRule,
    ) -> Result<HomogeneousTest<'a>> {
        let edges = Edges::new(network)?;
        let problem = Problem::Tension {
            top: TopEdge::Plane,
        };
        let constraints =
            Constraints::new(problem, strain * cell.lx(), network.centres.len(), edges)?;
        let lattice = Lattice::new(network, &cell, &params(0.5, 1e9, section))?;
        let solver = StaticSolver::new(&lattice, &constraints)?;
        Ok(HomogeneousTest {
            network,
            cell,
            constraints,
            solver,
            section,
        })
    }

    /// (E_M, nu_M) of the homogeneous lattice with parameters (r_mu, E_mu).
    pub fn measure(&self, r_mu: f64, e_mu: f64) -> Result<CalibrationPoint> {
        let lattice = Lattice::new(self.network, &self.cell, &params(r_mu, e_mu, self.section))?;
        let u = self.solver.solve(&lattice, &self.constraints)?;
        let mut g = vec![0.0; u.len()];
        lattice.apply(&u, &mut g);
        let m = measure(&lattice, &self.constraints, &u, &g)?;
        Ok(CalibrationPoint {
            r_mu,
            e_mu,
            young: m.modulus,
            poisson: m.poisson,
        })
    }
}

/// The homogeneous beam parameters (r_mu, E_mu) of the calibration, sections by
/// `section`.
pub fn params(r_mu: f64, e_mu: f64, section: SectionRule) -> BeamParameters {
    BeamParameters {
        r_mu,
        e_mu_matrix: e_mu,
        e_mu_inclusion: e_mu,
        interface: InterfaceRule::Series,
        section,
    }
}

/// Sweeps the grid and inverts the map for `target` on the homogeneous `network` (the
/// tension test of the plate between walls).
pub fn calibrate(network: &Network, cell: Cell, target: &CalibrationTarget) -> Result<Calibration> {
    let test = HomogeneousTest::new(network, cell, target.strain, target.section)?;
    calibrate_with(|r, e| test.measure(r, e), target)
}

/// Sweeps the grid and inverts the map for `target` with `measure(r_mu, E_mu)`, the
/// (E_M, nu_M) of the homogeneous lattice (linear in E_mu, nu_M a function of r_mu).
pub fn calibrate_with(
    measure: impl Fn(f64, f64) -> Result<CalibrationPoint>,
    target: &CalibrationTarget,
) -> Result<Calibration> {
    crate::core::error::require_positive("target Young modulus", target.young)?;
    if !(target.poisson > -1.0 && target.poisson < 0.5) {
        return Err(Error::invalid(format!(
            "target Poisson ratio must lie in (-1, 0.5), got {}",
            target.poisson
        )));
    }
    if target.r_grid.len() < 2 || target.e_grid.is_empty() {
        return Err(Error::invalid(
            "calibration grids need at least 2 r_mu values and 1 E_mu value",
        ));
    }
    let mut grid = Vec::with_capacity(target.r_grid.len() * target.e_grid.len());
    for &r in &target.r_grid {
        for &e in &target.e_grid {
            grid.push(measure(r, e)?);
        }
    }
    let e_ref = target.e_grid[0];
    let mut evaluations = 0usize;
    let r_mu =
        match target.fixed_r_mu {
            Some(r) => r,
            None => {
                // nu_M(r) at E_mu = e_ref, from the grid, then refined.
                let nu_at = |r: f64, evals: &mut usize| -> Result<f64> {
                    *evals += 1;
                    Ok(measure(r, e_ref)?.poisson - target.poisson)
                };
                let mut pts: Vec<(f64, f64)> = grid
                    .iter()
                    .filter(|p| p.e_mu == e_ref)
                    .map(|p| (p.r_mu, p.poisson - target.poisson))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let bracket =
                    pts.windows(2)
                        .find(|w| w[0].1 == 0.0 || w[0].1.signum() != w[1].1.signum())
                        .map(|w| (w[0], w[1]))
                        .ok_or_else(|| {
                            Error::invalid(format!(
                        "nu_M = {} is not reached on the r_mu grid (nu_M from {:.4} to {:.4})",
                        target.poisson,
                        pts.first().map(|p| p.1 + target.poisson).unwrap_or(f64::NAN),
                        pts.last().map(|p| p.1 + target.poisson).unwrap_or(f64::NAN)
                    ))
                        })?;
                let ((mut a, mut fa), (mut b, mut fb)) = bracket;
                let mut r = a;
                if fa != 0.0 {
                    let mut side = 0i32;
                    for _ in 0..60 {
                        r = (a * fb - b * fa) / (fb - fa);
                        let fr = nu_at(r, &mut evaluations)?;
                        if fr.abs() < 1e-9 || (b - a).abs() < 1e-12 {
                            break;
                        }
                        if fr.signum() == fb.signum() {
                            b = r;
                            fb = fr;
                            if side == -1 {
                                fa *= 0.5;
                            }
                            side = -1;
                        } else {
                            a = r;
                            fa = fr;
                            if side == 1 {
                                fb *= 0.5;
                            }
                            side = 1;
                        }
                    }
                }
                r
            }
        };
    let probe = measure(r_mu, e_ref)?;
    evaluations += 1;
    let e_mu = match target.fixed_e_mu {
        Some(e) => e,
        None => e_ref * target.young / probe.young,
    };
    let reached = measure(r_mu, e_mu)?;
    evaluations += 1;
    Ok(Calibration {
        r_mu,
        e_mu,
        section: target.section,
        young: reached.young,
        poisson: reached.poisson,
        grid,
        evaluations,
    })
}

impl Calibration {
    /// `calibration.csv`: r_mu, E_mu (GPa), E_M (GPa), nu_M, E_M / E_mu.
    pub fn csv(&self) -> String {
        let mut s = String::from("r_mu,e_mu_gpa,young_gpa,poisson,young_over_e_mu\n");
        for p in &self.grid {
            s.push_str(&format!(
                "{},{},{:.9e},{:.9},{:.9e}\n",
                p.r_mu,
                p.e_mu * 1e-9,
                p.young * 1e-9,
                p.poisson,
                p.young / p.e_mu
            ));
        }
        s
    }

    /// The largest relative spread of E_M / E_mu over the E_mu grid at fixed r_mu and
    /// the largest spread of nu_M over E_mu (both round-off for a linear lattice).
    pub fn linearity(&self) -> (f64, f64) {
        let mut ratio_spread: f64 = 0.0;
        let mut nu_spread: f64 = 0.0;
        for p in &self.grid {
            for q in self.grid.iter().filter(|q| q.r_mu == p.r_mu) {
                let (a, b) = (p.young / p.e_mu, q.young / q.e_mu);
                ratio_spread = ratio_spread.max(((a - b) / a).abs());
                nu_spread = nu_spread.max((p.poisson - q.poisson).abs());
            }
        }
        (ratio_spread, nu_spread)
    }

    /// Least-squares fit nu_M = c0 + c1 r + c2 r^2 on the grid (first E_mu).
    pub fn poisson_fit(&self) -> [f64; 3] {
        let e0 = self.grid.first().map(|p| p.e_mu).unwrap_or(0.0);
        let pts: Vec<&CalibrationPoint> = self.grid.iter().filter(|p| p.e_mu == e0).collect();
        let mut a = nalgebra::Matrix3::<f64>::zeros();
        let mut b = nalgebra::Vector3::<f64>::zeros();
        for p in pts {
            let v = [1.0, p.r_mu, p.r_mu * p.r_mu];
            for r in 0..3 {
                for c in 0..3 {
                    a[(r, c)] += v[r] * v[c];
                }
                b[r] += v[r] * p.poisson;
            }
        }
        match a.try_inverse() {
            Some(inv) => {
                let x = inv * b;
                [x[0], x[1], x[2]]
            }
            None => [f64::NAN; 3],
        }
    }
}
