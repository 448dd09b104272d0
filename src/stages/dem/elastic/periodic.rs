//! Periodic homogenization of the beam lattice of a periodic packing.
//!
//! Under the macroscopic strain E (Voigt (eps_xx, eps_yy, gamma_xy), engineering shear)
//! the displacement is u(x) = E x + u~(x) with u~ periodic, and the rotations theta are
//! periodic. Bond b joins particle i to the image of j at x_j + s L (branch l_b); since a
//! beam's forces are invariant under a rigid translation, its element vector is
//! (u~_i, theta_i, u~_j + E l_b, theta_j) in global axes. The fluctuations minimize the
//! lattice energy (1/2) sum_b v_b . K_b v_b, with one particle's u~ pinned (u~ is defined
//! up to a translation), and the effective plane-stress stiffness (Pa) is the energy
//! density
//!
//!   E . C E' = (1 / (Lx Ly e)) sum_b v_b(E) . K_b v_b(E'),
//!
//! symmetric by construction.
//!
//! Limits: at c = 0 the particles no load-carrying beam ties to the lattice (inside a
//! pore) leave it. At c = inf the particles joined by rigid beams move as one rigid body
//! (U, Theta) (small rotations): a member k at its unwrapped position y_k = x_k + o_k L
//! (o_k the lattice shift that places it in the body's frame) has total displacement
//! U + Theta e_z x (y_k - y_0), so u~_k = U + Theta e_z x (y_k - y_0) - E y_k and
//! theta_k = Theta. A rigid phase that wraps around the torus is refused.

use faer::sparse::Triplet;

use super::beam::mul6;
use super::lattice::Lattice;
use crate::core::error::{Error, Result};
use crate::core::graph::unwrapped_pieces;
use crate::core::linalg::{lower_from_triplets, Par, SpdSymbolic, SupernodalThreshold};

/// The effective stiffness of a periodic lattice.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicElasticity {
    /// Plane-stress Voigt stiffness (Pa), (xx, yy, xy) with engineering shear, symmetric.
    pub tensor: [[f64; 3]; 3],
    /// Unknowns of the linear system.
    pub dofs: usize,
    /// Particles left out at c = 0.
    pub dropped: usize,
    /// Rigid bodies at c = inf.
    pub bodies: usize,
    /// Per unit strain column (eps_xx, eps_yy, gamma_xy = 1), the particle displacements
    /// `[ux, uy, theta]` of particle k at `[3 k..3 k + 3]` (m, m, rad): the full
    /// u = E x_k + u~_k (x_k the centre in the cell) with u~ pinned to 0 at the first free
    /// particle, and the periodic rotation theta; u~ = 0 and theta = 0 for the particles
    /// left out at c = 0.
    pub displacements: [Vec<f64>; 3],
}

/// E y for the unit strain `column` (0: eps_xx, 1: eps_yy, 2: gamma_xy = 1) (m per unit
/// strain).
fn strained(column: usize, y: [f64; 2]) -> [f64; 2] {
    match column {
        0 => [y[0], 0.0],
        1 => [0.0, y[1]],
        _ => [0.5 * y[1], 0.5 * y[0]],
    }
}

/// One global degree of freedom as an expression of the unknowns: up to two terms
/// (unknown, coefficient) and an affine part per unit strain column.
#[derive(Debug, Clone, Copy, Default)]
struct DofExpression {
    terms: [(usize, f64); 2],
    count: usize,
    affine: [f64; 3],
}

/// The periodic effective stiffness of `lattice`, whose bonds carry their branch vectors
/// to the periodic images, in the cell of periods `period` (m) (see the module doc).
pub fn periodic_stiffness(lattice: &Lattice, period: [f64; 2]) -> Result<PeriodicElasticity> {
    let n = lattice.len();
    if n < 2 {
        return Err(Error::invalid(
            "the periodic lattice needs at least 2 particles",
        ));
    }
    let [lx, ly] = period;
    let dropped_flags = lattice.floating_particles();
    let dropped = dropped_flags.iter().filter(|d| **d).count();
    let rigid: Vec<(usize, usize, [i32; 2])> = lattice
        .bonds
        .iter()
        .filter(|b| b.rigid)
        .map(|b| (b.i, b.j, b.shift))
        .collect();
    let (body, offset) = unwrapped_pieces(n, &rigid).map_err(|k| {
        Error::invalid(format!(
            "dem: the rigid phase wraps around the periodic cell (through particle {k}): \
             touching rigid fibres have no finite stiffness"
        ))
    })?;
    let bodies = body.iter().flatten().max().map_or(0, |b| b + 1);
    let unwrapped = |k: usize| {
        let x = lattice.centres[k];
        [
            x[0] + f64::from(offset[k][0]) * lx,
            x[1] + f64::from(offset[k][1]) * ly,
        ]
    };

    // Unknowns: 3 per free kept particle, 3 per body; the first free particle's
    // translations are pinned.
    let pinned = (0..n).find(|&k| !dropped_flags[k] && body[k].is_none());
    let Some(pinned) = pinned else {
        return Err(Error::invalid(
            "the periodic lattice has no particle outside the rigid bodies",
        ));
    };
    let mut map = vec![DofExpression::default(); 3 * n];
    let mut body_first: Vec<Option<(usize, [f64; 2])>> = vec![None; bodies];
    let mut count = 0usize;
    let mut next = |how_many: usize| {
        let first = count;
        count += how_many;
        first
    };
    let single = |u: usize| DofExpression {
        terms: [(u, 1.0), (0, 0.0)],
        count: 1,
        affine: [0.0; 3],
    };
    for k in 0..n {
        if dropped_flags[k] {
            continue;
        }
        match body[k] {
            None if k == pinned => map[3 * k + 2] = single(next(1)),
            None => {
                let u = next(3);
                for r in 0..3 {
                    map[3 * k + r] = single(u + r);
                }
            }
            Some(b) => {
                let (u, y0) = match body_first[b] {
                    Some(v) => v,
                    None => {
                        let v = (next(3), unwrapped(k));
                        body_first[b] = Some(v);
                        v
                    }
                };
                let y = unwrapped(k);
                let arm = [y[0] - y0[0], y[1] - y0[1]];
                let ey = |c: usize| strained(c, y);
                // u~_x = U_x - Theta arm_y - (E y)_x; u~_y = U_y + Theta arm_x - (E y)_y.
                map[3 * k] = DofExpression {
                    terms: [(u, 1.0), (u + 2, -arm[1])],
                    count: 2,
                    affine: [-ey(0)[0], -ey(1)[0], -ey(2)[0]],
                };
                map[3 * k + 1] = DofExpression {
                    terms: [(u + 1, 1.0), (u + 2, arm[0])],
                    count: 2,
                    affine: [-ey(0)[1], -ey(1)[1], -ey(2)[1]],
                };
                map[3 * k + 2] = single(u + 2);
            }
        }
    }
    let dofs = count;

    // Element vectors: v = sum of terms + affine part; the macroscopic E l_b at j's
    // translations.
    let mut triplets = Vec::with_capacity(lattice.bonds.len() * 36);
    let mut rhs = vec![vec![0.0; dofs]; 3];
    let element_affine = |bond: &super::lattice::LatticeBond| -> [[f64; 6]; 3] {
        let idx = bond.dofs();
        let mut a = [[0.0; 6]; 3];
        for (c, col) in a.iter_mut().enumerate() {
            let el = strained(c, bond.branch);
            for (r, &g) in idx.iter().enumerate() {
                col[r] = map[g].affine[c];
            }
            col[3] += el[0];
            col[4] += el[1];
        }
        a
    };
    let loaded = |bond: &&super::lattice::LatticeBond| {
        !bond.rigid && !dropped_flags[bond.i] && !dropped_flags[bond.j]
    };
    for bond in lattice.bonds.iter().filter(loaded) {
        let idx = bond.dofs();
        let affine = element_affine(bond);
        for (r, &gr) in idx.iter().enumerate() {
            let row = &map[gr];
            for &(p, a) in &row.terms[..row.count] {
                for (c, &gc) in idx.iter().enumerate() {
                    let k = bond.stiffness[r][c];
                    if k == 0.0 {
                        continue;
                    }
                    let col = &map[gc];
                    for &(q, b) in &col.terms[..col.count] {
                        if p >= q {
                            triplets.push(Triplet::new(p, q, a * k * b));
                        }
                    }
                }
                for (s, column) in rhs.iter_mut().enumerate() {
                    let f: f64 = (0..6).map(|c| bond.stiffness[r][c] * affine[s][c]).sum();
                    column[p] -= a * f;
                }
            }
        }
    }
    let a = lower_from_triplets(dofs, &triplets)?;
    let symbolic = SpdSymbolic::analyse(a.symbolic(), None, SupernodalThreshold::AUTO)?;
    let factor = symbolic.factorize(a.as_ref(), Par::Seq).map_err(|e| {
        Error::numerical(format!(
            "the periodic lattice stiffness is singular (a floating piece?): {e}"
        ))
    })?;
    factor.solve_columns(&mut rhs, Par::Seq)?;

    let volume = lx * ly * lattice.thickness;
    let mut tensor = [[0.0; 3]; 3];
    for bond in lattice.bonds.iter().filter(loaded) {
        let idx = bond.dofs();
        let affine = element_affine(bond);
        let v: Vec<[f64; 6]> = (0..3)
            .map(|s| {
                let mut v = affine[s];
                for (r, &g) in idx.iter().enumerate() {
                    let e = &map[g];
                    v[r] += e.terms[..e.count]
                        .iter()
                        .map(|&(p, a)| a * rhs[s][p])
                        .sum::<f64>();
                }
                v
            })
            .collect();
        let kv: Vec<[f64; 6]> = v.iter().map(|x| mul6(&bond.stiffness, x)).collect();
        for r in 0..3 {
            for c in 0..3 {
                tensor[r][c] += (0..6).map(|m| v[r][m] * kv[c][m]).sum::<f64>() / volume;
            }
        }
    }
    if tensor.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::numerical(
            "non-finite periodic stiffness of the DEM lattice",
        ));
    }
    let displacements = std::array::from_fn(|s| {
        (0..3 * n)
            .map(|g| {
                let e = &map[g];
                let fluctuation = e.terms[..e.count]
                    .iter()
                    .map(|&(p, a)| a * rhs[s][p])
                    .sum::<f64>()
                    + e.affine[s];
                let k = g / 3;
                match g % 3 {
                    2 => fluctuation,
                    r => strained(s, lattice.centres[k])[r] + fluctuation,
                }
            })
            .collect()
    });
    Ok(PeriodicElasticity {
        tensor,
        dofs,
        dropped,
        bodies,
        displacements,
    })
}

/// (E_M, nu_M) of the homogeneous periodic lattice of `network` in `cell` with beam
/// parameters (r_mu, E_mu): the isotropic reading of its compliance S = C^-1,
/// E_M = 2 / (S11 + S22) and nu_M = -2 S12 / (S11 + S22) (a random packing is isotropic
/// only statistically). The calibration point of the periodic lattice.
pub fn periodic_calibration_point(
    network: &crate::stages::tessellation::Network,
    cell: &crate::core::case::Cell,
    r_mu: f64,
    e_mu: f64,
    section: super::beam::SectionRule,
) -> Result<super::CalibrationPoint> {
    let Some(period) = network.period else {
        return Err(Error::invalid(
            "the periodic calibration needs a periodic network",
        ));
    };
    let lattice = Lattice::new(
        network,
        cell,
        &super::calibration::params(r_mu, e_mu, section),
    )?;
    let c = periodic_stiffness(&lattice, period)?.tensor;
    let s = nalgebra::Matrix3::from_fn(|i, j| c[i][j])
        .try_inverse()
        .ok_or_else(|| {
            Error::numerical("singular periodic stiffness of the homogeneous lattice")
        })?;
    let mean = 0.5 * (s[(0, 0)] + s[(1, 1)]);
    Ok(super::CalibrationPoint {
        r_mu,
        e_mu,
        young: 1.0 / mean,
        poisson: -s[(0, 1)] / mean,
    })
}
