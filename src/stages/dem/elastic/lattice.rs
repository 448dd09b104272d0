//! Assembly of the beam lattice on the densified network (3 DOF per particle).
//!
//! Global unknowns: particle k carries (u_x, u_y, theta) at indices 3k, 3k + 1, 3k + 2.
//! The phase of a particle is where its centre lies (`Cell::inclusion_at`). A bond between
//! phases follows [`InterfaceRule`].

use super::beam::{
    local_stiffness, mul6, rigid_end_stiffness, series_stiffness, to_global, BeamSection, Mat6,
    SectionRule,
};
use crate::core::case::Cell;
use crate::core::error::{Error, Result};
use crate::core::geometry::{self, segment_circle_roots};
use crate::core::graph::DisjointSets;
use crate::stages::tessellation::Network;

pub use crate::stages::dem::InterfaceRule;

/// Microscopic beam parameters of one lattice.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamParameters {
    /// Dimensionless radius r_mu of eq. 6, in (0, 1].
    pub r_mu: f64,
    /// Beam modulus E_mu of the matrix bonds (Pa).
    pub e_mu_matrix: f64,
    /// Beam modulus of the fibre bonds (Pa): E_mu of the matrix times the contrast.
    pub e_mu_inclusion: f64,
    pub interface: InterfaceRule,
    /// Height of the beam sections: from the radii (eq. 6) or the Voronoi face.
    pub section: SectionRule,
}

impl BeamParameters {
    /// Checks 0 < r_mu <= 1, a positive finite matrix modulus and a fibre modulus >= 0
    /// (0 for pores: the fibre's beams carry nothing; inf for rigid fibres).
    pub fn validate(&self) -> Result<()> {
        if !(self.r_mu.is_finite() && self.r_mu > 0.0 && self.r_mu <= 1.0) {
            return Err(Error::invalid(format!(
                "r_mu must lie in (0, 1], got {}",
                self.r_mu
            )));
        }
        crate::core::error::require_positive("E_mu (matrix beams)", self.e_mu_matrix)?;
        if self.e_mu_inclusion == 0.0 || self.e_mu_inclusion == f64::INFINITY {
            return Ok(());
        }
        crate::core::error::require_positive("E_mu (fibre beams)", self.e_mu_inclusion)
    }
}

/// One beam of the lattice with its global 6 x 6 stiffness.
#[derive(Debug, Clone, PartialEq)]
pub struct LatticeBond {
    pub i: usize,
    pub j: usize,
    /// Vector from centre i to centre j (m), or to j's periodic image.
    pub branch: [f64; 2],
    /// Periodic shift of j's image ([0, 0] between walls).
    pub shift: [i32; 2],
    /// Stiffness in global axes on (u_x^i, u_y^i, theta_i, u_x^j, u_y^j, theta_j).
    pub stiffness: Mat6,
    /// True when the two end particles lie in different phases.
    pub interface: bool,
    /// True for a rigid beam (inside a rigid fibre, contrast inf): its ends move as one
    /// rigid body and `stiffness` is zero (the beam stores no energy).
    pub rigid: bool,
}

impl LatticeBond {
    /// The global indices of the six degrees of freedom of `stiffness`, in its order.
    pub fn dofs(&self) -> [usize; 6] {
        let (i, j) = (3 * self.i, 3 * self.j);
        [i, i + 1, i + 2, j, j + 1, j + 2]
    }
}

/// The beam lattice of one case: geometry, phases and bond stiffnesses.
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice {
    /// Side L (m).
    pub side: f64,
    /// Thickness e (m).
    pub thickness: f64,
    pub centres: Vec<[f64; 2]>,
    pub radii: Vec<f64>,
    /// Voronoi cell areas V_poly / e (m^2).
    pub areas: Vec<f64>,
    /// True for particles whose centre lies in the fibre.
    pub in_fibre: Vec<bool>,
    pub bonds: Vec<LatticeBond>,
}

/// Parameter t in (0, 1) where the segment a + t (b - a) crosses the circle of radius
/// `radius` about `centre`, for `a` and `b` on opposite sides of it: the exit root when `a`
/// is inside, the entry root otherwise ([`segment_circle_roots`]), kept 1e-9 away from
/// the ends. A segment that only touches the circle (no root) gives the tangent point's
/// parameter, the projection of the centre on the segment.
pub fn circle_crossing(a: [f64; 2], b: [f64; 2], centre: [f64; 2], radius: f64) -> f64 {
    let t = match segment_circle_roots(a, b, centre, radius) {
        Some([enter, exit]) => {
            if enter < 0.0 {
                exit
            } else {
                enter
            }
        }
        None => {
            let d = [b[0] - a[0], b[1] - a[1]];
            let dd = d[0] * d[0] + d[1] * d[1];
            if dd > 0.0 {
                ((centre[0] - a[0]) * d[0] + (centre[1] - a[1]) * d[1]) / dd
            } else {
                0.5
            }
        }
    };
    t.clamp(1e-9, 1.0 - 1e-9)
}

/// Parameter t in (0, 1) where the interface bond a-b leaves the phase of one end: for
/// circles, [`circle_crossing`] with the periodic copy of the circle that holds the end
/// inside the inclusion; for an image, the first pixel edge where the label changes.
/// 0.5 when no crossing is found (an end on the boundary itself).
pub fn phase_crossing(cell: &Cell, a: [f64; 2], b: [f64; 2]) -> f64 {
    let geometry = &cell.geometry;
    if geometry.circles().is_none() {
        return geometry
            .first_phase_change(a, b)
            .unwrap_or(0.5)
            .clamp(1e-9, 1.0 - 1e-9);
    }
    let copies = geometry.circle_images_near_segment(a, b);
    let holds = |p: [f64; 2], c: &crate::core::microstructure::CircleImage| {
        let (dx, dy) = (p[0] - c.centre[0], p[1] - c.centre[1]);
        dx * dx + dy * dy < c.radius * c.radius
    };
    copies
        .iter()
        .find(|c| holds(a, c) || holds(b, c))
        .or(copies.first())
        .map_or(0.5, |c| circle_crossing(a, b, c.centre, c.radius))
}

impl Lattice {
    /// Builds the lattice of `network` in `cell` with beams of parameters `p`.
    ///
    /// Fails on bad parameters, on a network whose side differs from the cell's, on a
    /// particle without any bond, and on a disconnected network (a singular stiffness).
    pub fn new(network: &Network, cell: &Cell, p: &BeamParameters) -> Result<Lattice> {
        p.validate()?;
        let n = network.centres.len();
        if n < 2 {
            return Err(Error::invalid("the lattice needs at least 2 particles"));
        }
        if network.radii.len() != n || network.cells.len() != n {
            return Err(Error::invalid(
                "network: centres, radii and cells differ in length",
            ));
        }
        let side = match network.period {
            Some([lx, ly]) => {
                if ((lx - cell.lx()) / lx).abs() > 1e-12 || ((ly - cell.ly()) / ly).abs() > 1e-12 {
                    return Err(Error::invalid(format!(
                        "network periods {lx} x {ly} differ from the cell {} x {}",
                        cell.lx(),
                        cell.ly()
                    )));
                }
                lx
            }
            None => {
                let side = cell.square_side("dem")?;
                if ((network.side - side) / side).abs() > 1e-12 {
                    return Err(Error::invalid(format!(
                        "network side {} differs from the cell side {side}",
                        network.side
                    )));
                }
                side
            }
        };
        check_connected(n, network)?;
        let in_fibre: Vec<bool> = network
            .centres
            .iter()
            .map(|c| cell.inclusion_at(c[0], c[1]))
            .collect();
        let mut bonds = Vec::with_capacity(network.bonds.len());
        for b in &network.bonds {
            if b.i >= n || b.j >= n || (b.i == b.j && b.shift == [0, 0]) {
                return Err(Error::invalid(format!(
                    "network bond ({}, {}) refers to a missing particle",
                    b.i, b.j
                )));
            }
            let (xi, xj) = (network.centres[b.i], network.image_of_j(b));
            let branch = [xj[0] - xi[0], xj[1] - xi[1]];
            let length = geometry::length(branch[0], branch[1]);
            if !(length.is_finite() && length > 0.0) {
                return Err(Error::invalid(format!(
                    "bond ({}, {}) has zero length",
                    b.i, b.j
                )));
            }
            let normal = [branch[0] / length, branch[1] / length];
            let section = match p.section {
                SectionRule::Radii => BeamSection::new(
                    p.r_mu,
                    network.radii[b.i],
                    network.radii[b.j],
                    cell.thickness,
                ),
                SectionRule::Face => BeamSection::of_height(p.r_mu * b.face_length, cell.thickness),
            };
            let e_of = |fibre: bool| {
                if fibre {
                    p.e_mu_inclusion
                } else {
                    p.e_mu_matrix
                }
            };
            let (ei, ej) = (e_of(in_fibre[b.i]), e_of(in_fibre[b.j]));
            let interface = in_fibre[b.i] != in_fibre[b.j];
            let mid = [0.5 * (xi[0] + xj[0]), 0.5 * (xi[1] + xj[1])];
            let rigid = (!interface && ei == f64::INFINITY)
                || (interface
                    && p.interface == InterfaceRule::Centre
                    && e_of(cell.inclusion_at(mid[0], mid[1])) == f64::INFINITY);
            let local = if rigid {
                [[0.0; 6]; 6]
            } else if !interface || ei == ej {
                local_stiffness(ei, section, length)
            } else {
                let softer_fibre = p.e_mu_inclusion < p.e_mu_matrix;
                match p.interface {
                    // The limit of the harmonic mean with a rigid side: twice the other.
                    InterfaceRule::Harmonic if ei.max(ej) == f64::INFINITY => {
                        local_stiffness(2.0 * ei.min(ej), section, length)
                    }
                    InterfaceRule::Harmonic => {
                        local_stiffness(2.0 * ei * ej / (ei + ej), section, length)
                    }
                    InterfaceRule::Centre => {
                        local_stiffness(e_of(cell.inclusion_at(mid[0], mid[1])), section, length)
                    }
                    InterfaceRule::Series | InterfaceRule::MatrixBound
                        if ei.max(ej) == f64::INFINITY =>
                    {
                        // The rigid fibre's part of the segment moves with its particle.
                        let t = phase_crossing(cell, xi, xj);
                        if ej == f64::INFINITY {
                            rigid_end_stiffness(ei, section, length, t, true)
                        } else {
                            rigid_end_stiffness(ej, section, length, 1.0 - t, false)
                        }
                    }
                    InterfaceRule::MatrixBound if softer_fibre => {
                        // t is the fraction of the segment on i's side.
                        let f = cell.geometry.segment_inclusion_fraction(xi, xj);
                        let voigt = f * p.e_mu_inclusion + (1.0 - f) * p.e_mu_matrix;
                        local_stiffness(voigt, section, length)
                    }
                    InterfaceRule::Series | InterfaceRule::MatrixBound => {
                        let t = phase_crossing(cell, xi, xj);
                        series_stiffness(ei, ej, section, length, t)
                    }
                }
            };
            bonds.push(LatticeBond {
                i: b.i,
                j: b.j,
                branch,
                shift: b.shift,
                stiffness: to_global(&local, normal),
                interface,
                rigid,
            });
        }
        Ok(Lattice {
            side,
            thickness: cell.thickness,
            centres: network.centres.clone(),
            radii: network.radii.clone(),
            areas: network.cells.iter().map(|c| c.area).collect(),
            in_fibre,
            bonds,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True when there is no particle.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// Global degrees of freedom 3 N.
    pub fn dofs(&self) -> usize {
        3 * self.len()
    }

    /// The element displacement vector of a bond from the global vector `u`.
    #[inline]
    pub fn element_displacement(bond: &LatticeBond, u: &[f64]) -> [f64; 6] {
        let (a, b) = (3 * bond.i, 3 * bond.j);
        [u[a], u[a + 1], u[a + 2], u[b], u[b + 1], u[b + 2]]
    }

    /// g = K u: the external generalized forces (N, N m) that hold the lattice at the
    /// global displacement `u`, summed bond by bond in a fixed order (matrix-free; the
    /// DEM force loop of eqs. 8-9 with the sign reversed).
    pub fn apply(&self, u: &[f64], g: &mut [f64]) {
        g.iter_mut().for_each(|x| *x = 0.0);
        for bond in &self.bonds {
            let f = mul6(&bond.stiffness, &Self::element_displacement(bond, u));
            let (a, b) = (3 * bond.i, 3 * bond.j);
            for r in 0..3 {
                g[a + r] += f[r];
                g[b + r] += f[r + 3];
            }
        }
    }

    /// The full (unconstrained) stiffness as a dense matrix (small lattices, tests).
    pub fn dense_stiffness(&self) -> nalgebra::DMatrix<f64> {
        let n = self.dofs();
        let mut k = nalgebra::DMatrix::zeros(n, n);
        for bond in &self.bonds {
            let idx = bond.dofs();
            for (r, &gr) in idx.iter().enumerate() {
                for (c, &gc) in idx.iter().enumerate() {
                    k[(gr, gc)] += bond.stiffness[r][c];
                }
            }
        }
        k
    }

    /// Love-Weber stress of each particle (Pa), Voigt (s_xx, s_yy, s_xy):
    /// sigma_i = 1 / V_i sum_c sym(x_c (x) f_c), with V_i = area e, f_c the force on
    /// particle i from bond c (minus the bond's holding force) acting at the bond's
    /// midpoint (where the Voronoi face cuts the segment), and the external forces
    /// `external` (global vector, the reactions) acting at the particle's wall faces,
    /// branch `wall_branch[i]` (m) from the centre (zero where there is none).
    pub fn love_weber_stress(
        &self,
        u: &[f64],
        external: &[f64],
        wall_branch: &[[f64; 2]],
    ) -> Vec<[f64; 3]> {
        let mut s = vec![[0.0; 3]; self.len()];
        let mut add = |k: usize, x: [f64; 2], f: [f64; 2]| {
            s[k][0] += x[0] * f[0];
            s[k][1] += x[1] * f[1];
            s[k][2] += 0.5 * (x[0] * f[1] + x[1] * f[0]);
        };
        for bond in &self.bonds {
            let g = mul6(&bond.stiffness, &Self::element_displacement(bond, u));
            let half = [0.5 * bond.branch[0], 0.5 * bond.branch[1]];
            // Force on i from the bond is -g_i; on j it is -g_j.
            add(bond.i, half, [-g[0], -g[1]]);
            add(bond.j, [-half[0], -half[1]], [-g[3], -g[4]]);
        }
        for k in 0..self.len() {
            add(k, wall_branch[k], [external[3 * k], external[3 * k + 1]]);
        }
        for (k, sk) in s.iter_mut().enumerate() {
            let v = self.areas[k] * self.thickness;
            for x in sk.iter_mut() {
                *x /= v;
            }
        }
        s
    }
}

impl Lattice {
    /// The rigid body of each particle: particles joined by rigid beams (contrast inf)
    /// move as one body, numbered in order of their first particle; `None` elsewhere.
    pub fn rigid_bodies(&self) -> Vec<Option<usize>> {
        let mut sets = DisjointSets::new(self.len());
        let mut in_body = vec![false; self.len()];
        for b in self.bonds.iter().filter(|b| b.rigid) {
            in_body[b.i] = true;
            in_body[b.j] = true;
            sets.union(b.i, b.j);
        }
        sets.numbered(|k| in_body[k])
    }

    /// The particles outside the largest group joined by beams that carry load (any
    /// non-zero stiffness): with pores (fibre beams of zero modulus) the particles inside
    /// a pore, which leave the lattice. None at a finite contrast.
    pub fn floating_particles(&self) -> Vec<bool> {
        let n = self.len();
        let mut sets = DisjointSets::new(n);
        for b in &self.bonds {
            if b.stiffness.iter().flatten().any(|&v| v != 0.0) {
                sets.union(b.i, b.j);
            }
        }
        let roots = sets.roots();
        let mut size = vec![0usize; n];
        for &r in &roots {
            size[r] += 1;
        }
        let largest = (0..n)
            .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
            .unwrap_or(0);
        roots.iter().map(|&r| r != largest).collect()
    }
}

/// Fails when a particle has no bond or when the bond graph has several components.
fn check_connected(n: usize, network: &Network) -> Result<()> {
    let mut degree = vec![0usize; n];
    let mut sets = DisjointSets::new(n);
    for b in &network.bonds {
        if b.i >= n || b.j >= n {
            return Err(Error::invalid(format!(
                "network bond ({}, {}) refers to a missing particle",
                b.i, b.j
            )));
        }
        degree[b.i] += 1;
        degree[b.j] += 1;
        sets.union(b.i, b.j);
    }
    if let Some(k) = degree.iter().position(|&d| d == 0) {
        return Err(Error::invalid(format!(
            "particle {k} has no bond: the lattice stiffness is singular"
        )));
    }
    let r0 = sets.find(0);
    if let Some(k) = (0..n).find(|&k| sets.find(k) != r0) {
        return Err(Error::invalid(format!(
            "the bond network is disconnected (particle {k} is not linked to particle 0): singular stiffness"
        )));
    }
    Ok(())
}
