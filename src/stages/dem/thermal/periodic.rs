//! Periodic homogenization on the Voronoi network of a periodic packing.
//!
//! The temperature is T(x) = G.x + w(x) with G the macroscopic gradient (K/m) and w
//! periodic. Bond b joins particle i to the image of j at x_j + s L (branch vector
//! l_b = x_j + s L - x_i); it carries the heat flow H_b dT_b with
//! dT_b = w_j - w_i + G.l_b and H_b = s_b e lambda_b / d_b (paper eq. 1, the bond
//! conductivity from the interface rule). The fluctuations minimize the network energy
//! (1/2) sum_b H_b dT_b^2 (one particle's w pinned to 0: w is defined up to a
//! constant), and the effective conductivity (W/(m K)) is the energy density
//!
//!   G . Lambda G' = (1 / (Lx Ly e)) sum_b H_b dT_b(G) dT_b(G'),
//!
//! symmetric by construction. At equilibrium it equals the mean flux
//! Lambda G = (1 / (Lx Ly e)) sum_b H_b dT_b l_b (reported as a check). On the
//! homogeneous network w = 0 and Lambda = lambda_m I exactly, because a periodic Voronoi
//! tessellation has sum_b s_b d_b n_b n_b = Lx Ly I.
//!
//! Limits: at c = 0 the particles that no conducting bond joins to the matrix network
//! (inside insulating fibres) leave it. At c = inf the particles joined by bonds of
//! infinite conductance form one body with one temperature T_beta; a body that crosses
//! the cell boundary is unwrapped (each member k gets the lattice shift o_k that places
//! it in the body's frame) and its members' fluctuations are w_k = T_beta - G.(x_k +
//! o_k L). A body that wraps around the torus has no finite answer and is refused.

use faer::sparse::Triplet;

use super::network::{bond_conductivity, BondPhases};
use super::InterfaceRule;
use crate::core::case::Case;
use crate::core::error::{Error, Result};
use crate::core::graph::{unwrapped_pieces, DisjointSets};
use crate::core::linalg::{lower_from_triplets, Par, SpdSymbolic, SupernodalThreshold};
use crate::stages::tessellation::Network;

/// The effective conductivity of a periodic network.
#[derive(Debug, Clone, PartialEq)]
pub struct PeriodicConduction {
    /// Effective conductivity tensor (W/(m K)), symmetric.
    pub tensor: [[f64; 2]; 2],
    /// Unknowns of the linear system.
    pub dofs: usize,
    /// Particles left out at c = 0.
    pub dropped: usize,
    /// Perfectly conducting bodies at c = inf.
    pub bodies: usize,
    /// max |mean-flux tensor - energy tensor| / trace of the energy tensor: round-off
    /// at equilibrium (without bodies, whose inner flows are not resolved).
    pub flux_difference: Option<f64>,
    /// Particle temperatures T_k = G.x_k + w_k (K) for the unit gradients G = (1, 0) and
    /// (0, 1) K/m (x_k the centre in the cell, m; w pinned to 0 at the first kept
    /// particle; w = 0 for the particles left out at c = 0).
    pub temperatures: [Vec<f64>; 2],
}

/// The periodic effective conductivity of `case` on the periodic `network` (see the
/// module doc). `phases` comes from [`super::bond_phases`].
pub fn periodic_conductivity(
    network: &Network,
    phases: &[BondPhases],
    case: &Case,
    interface: InterfaceRule,
) -> Result<PeriodicConduction> {
    case.validate_general()?;
    let Some([lx, ly]) = network.period else {
        return Err(Error::invalid(
            "periodic homogenization needs a periodic network (tessellate_periodic)",
        ));
    };
    let n = network.len();
    if n < 2 || phases.len() != network.bonds.len() {
        return Err(Error::invalid(
            "the periodic network needs at least 2 particles and one phase record per bond",
        ));
    }
    let e = case.plane()?.thickness;
    let (lm, lf) = (case.matrix.conductivity, case.inclusion.conductivity);
    // Conductance of each bond (W/K): inf for a bond inside a perfect conductor.
    let conductance: Vec<f64> = network
        .bonds
        .iter()
        .zip(phases)
        .map(|(b, ph)| {
            let lambda = bond_conductivity(interface, ph, lm, lf);
            if lambda == f64::INFINITY {
                if b.face_length > 0.0 {
                    f64::INFINITY
                } else {
                    0.0
                }
            } else {
                b.face_length * e * lambda / b.distance
            }
        })
        .collect();

    // Bodies (c = inf), unwrapped.
    let rigid: Vec<(usize, usize, [i32; 2])> = network
        .bonds
        .iter()
        .zip(&conductance)
        .filter(|(_, &h)| h == f64::INFINITY)
        .map(|(b, _)| (b.i, b.j, b.shift))
        .collect();
    let (body, offset) = unwrapped_pieces(n, &rigid).map_err(|k| {
        Error::invalid(format!(
            "dem: the perfectly conducting phase wraps around the periodic cell (through \
             particle {k}): touching fibres at contrast inf have no finite conductivity"
        ))
    })?;
    let bodies = body.iter().flatten().max().map_or(0, |b| b + 1);

    // Connected pieces through conducting bonds; all but the largest leave (c = 0).
    let mut sets = DisjointSets::new(n);
    for (b, &h) in network.bonds.iter().zip(&conductance) {
        if h > 0.0 {
            sets.union(b.i, b.j);
        }
    }
    let roots = sets.roots();
    let mut size = vec![0usize; n];
    for &r in &roots {
        size[r] += 1;
    }
    let main = (0..n)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
        .unwrap_or(0);
    let kept: Vec<bool> = roots.iter().map(|&r| r == main).collect();
    let dropped = kept.iter().filter(|k| !**k).count();
    if dropped > 0 && case.contrast != 0.0 {
        return Err(Error::invalid(format!(
            "the periodic network is disconnected ({dropped} particles are not linked to \
             the rest): singular conductance matrix"
        )));
    }

    // Unknowns: one per free kept particle, one per body; the first is pinned.
    let mut unknown = vec![usize::MAX; n];
    let mut body_unknown = vec![usize::MAX; bodies];
    let mut count = 0;
    for k in (0..n).filter(|&k| kept[k]) {
        match body[k] {
            Some(b) if body_unknown[b] != usize::MAX => unknown[k] = body_unknown[b],
            Some(b) => {
                body_unknown[b] = count;
                unknown[k] = count;
                count += 1;
            }
            None => {
                unknown[k] = count;
                count += 1;
            }
        }
    }
    let dofs = count.saturating_sub(1);
    let reduced = |u: usize| u.checked_sub(1);
    // a_k: w_k = u_k + a_k . G, with a_k = -(x_k + o_k L) for body members.
    let affine = |k: usize| -> [f64; 2] {
        if body[k].is_some() {
            let x = network.centres[k];
            [
                -(x[0] + f64::from(offset[k][0]) * lx),
                -(x[1] + f64::from(offset[k][1]) * ly),
            ]
        } else {
            [0.0, 0.0]
        }
    };
    // dT_b = u_j - u_i + g_b . G for the finite conducting bonds between kept particles.
    struct Link {
        i: usize,
        j: usize,
        h: f64,
        g: [f64; 2],
        branch: [f64; 2],
    }
    let links: Vec<Link> = network
        .bonds
        .iter()
        .zip(&conductance)
        .filter(|(b, &h)| h > 0.0 && h < f64::INFINITY && kept[b.i] && kept[b.j])
        .map(|(b, &h)| {
            let branch = [b.distance * b.normal[0], b.distance * b.normal[1]];
            let (ai, aj) = (affine(b.i), affine(b.j));
            Link {
                i: unknown[b.i],
                j: unknown[b.j],
                h,
                g: [branch[0] + aj[0] - ai[0], branch[1] + aj[1] - ai[1]],
                branch,
            }
        })
        .collect();

    let mut triplets = Vec::with_capacity(3 * links.len() + dofs);
    let mut rhs = vec![vec![0.0; dofs]; 2];
    for l in links.iter().filter(|l| l.i != l.j) {
        // A bond within one body has dT = g.G: a constant energy, no equation.
        let (ri, rj) = (reduced(l.i), reduced(l.j));
        if let Some(p) = ri {
            triplets.push(Triplet::new(p, p, l.h));
        }
        if let Some(q) = rj {
            triplets.push(Triplet::new(q, q, l.h));
        }
        if let (Some(p), Some(q)) = (ri, rj) {
            if p != q {
                triplets.push(Triplet::new(p.max(q), p.min(q), -l.h));
            }
        }
        // Energy (1/2) h (u_j - u_i + g.G)^2: rows i get + h g.G, rows j get - h g.G.
        for (c, col) in rhs.iter_mut().enumerate() {
            let f = l.h * l.g[c];
            if let Some(p) = ri {
                col[p] += f;
            }
            if let Some(q) = rj {
                col[q] -= f;
            }
        }
    }
    if dofs > 0 {
        let a = lower_from_triplets(dofs, &triplets)?;
        let symbolic = SpdSymbolic::analyse(a.symbolic(), None, SupernodalThreshold::AUTO)?;
        let factor = symbolic.factorize(a.as_ref(), Par::Seq)?;
        factor.solve_columns(&mut rhs, Par::Seq)?;
    }
    let value = |col: &[f64], u: usize| reduced(u).map_or(0.0, |p| col[p]);
    let drop = |c: usize, l: &Link| value(&rhs[c], l.j) - value(&rhs[c], l.i) + l.g[c];
    let volume = lx * ly * e;
    let mut tensor = [[0.0; 2]; 2];
    let mut flux = [[0.0; 2]; 2];
    for l in &links {
        let dt = [drop(0, l), drop(1, l)];
        for r in 0..2 {
            for c in 0..2 {
                tensor[r][c] += l.h * dt[r] * dt[c] / volume;
                flux[r][c] += l.h * dt[c] * l.branch[r] / volume;
            }
        }
    }
    if tensor.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::numerical(
            "non-finite periodic conductivity of the DEM network",
        ));
    }
    let temperatures = std::array::from_fn(|c| {
        (0..n)
            .map(|k| {
                let w = if kept[k] {
                    value(&rhs[c], unknown[k]) + affine(k)[c]
                } else {
                    0.0
                };
                network.centres[k][c] + w
            })
            .collect()
    });
    let trace = tensor[0][0] + tensor[1][1];
    let flux_difference = (bodies == 0).then(|| {
        (0..4)
            .map(|k| (flux[k / 2][k % 2] - tensor[k / 2][k % 2]).abs())
            .fold(0.0, f64::max)
            / trace
    });
    Ok(PeriodicConduction {
        tensor,
        dofs,
        dropped,
        bodies,
        flux_difference,
        temperatures,
    })
}
