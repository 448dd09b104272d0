//! The cohesive beam of a bond (paper eqs. 6-7): the 2D Euler-Bernoulli frame element.
//!
//! Local axes of bond i -> j: n = (cos a, sin a) from centre i to centre j, t = (-sin a,
//! cos a). Local degrees of freedom, in this order: (u_n^i, u_t^i, theta_i, u_n^j, u_t^j,
//! theta_j), displacements in m, rotations in rad (counter-clockwise positive). The
//! element forces are the generalized forces the beam exerts on its end particles'
//! supports, i.e. `f = K u` is the load that must act on the ends to hold the displacement
//! `u` (N for forces, N m for moments, per the thickness e of the section).

use nalgebra::{Matrix3, SMatrix};

/// A 6 x 6 element matrix, row-major.
pub type Mat6 = [[f64; 6]; 6];

pub use super::config::SectionRule;

/// Cross-section of a bond's beam (eq. 6): rectangle e x h with h = r_mu (R_i + R_j) / 2
/// (or h = r_mu s_ij, [`SectionRule::Face`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Area A = e h (m^2).
    pub area: f64,
    /// Second moment of area I = e h^3 / 12 (m^4).
    pub inertia: f64,
}

impl BeamSection {
    /// The section of eq. 6 for dimensionless radius `r_mu`, end radii `ri`, `rj` (m) and
    /// thickness `e` (m).
    pub fn new(r_mu: f64, ri: f64, rj: f64, e: f64) -> BeamSection {
        BeamSection::of_height(r_mu * 0.5 * (ri + rj), e)
    }

    /// The rectangle e x h (m).
    pub fn of_height(h: f64, e: f64) -> BeamSection {
        BeamSection {
            area: e * h,
            inertia: e * h * h * h / 12.0,
        }
    }
}

/// The local frame element of eq. 7 for a uniform beam of modulus `young` (Pa), section
/// `s` and length `length` (m): axial EA/L; bending 12EI/L^3, 6EI/L^2, 4EI/L, 2EI/L.
pub fn local_stiffness(young: f64, s: BeamSection, length: f64) -> Mat6 {
    let l = length;
    let ea = young * s.area / l;
    let ei = young * s.inertia;
    let b12 = 12.0 * ei / (l * l * l);
    let b6 = 6.0 * ei / (l * l);
    let b4 = 4.0 * ei / l;
    let b2 = 2.0 * ei / l;
    [
        [ea, 0.0, 0.0, -ea, 0.0, 0.0],
        [0.0, b12, b6, 0.0, -b12, b6],
        [0.0, b6, b4, 0.0, -b6, b2],
        [-ea, 0.0, 0.0, ea, 0.0, 0.0],
        [0.0, -b12, -b6, 0.0, b12, -b6],
        [0.0, b6, b2, 0.0, -b6, b4],
    ]
}

/// The stiffness of a beam made of two uniform segments in series along its axis: the
/// first of length `fraction * length` and modulus `young_i` (attached to particle i), the
/// second of length `(1 - fraction) * length` and modulus `young_j`; same section. The
/// inner node where the segments meet is statically condensed out (exact for the
/// piecewise-uniform Euler-Bernoulli beam). `fraction` must lie in (0, 1).
pub fn series_stiffness(
    young_i: f64,
    young_j: f64,
    s: BeamSection,
    length: f64,
    fraction: f64,
) -> Mat6 {
    let a = local_stiffness(young_i, s, fraction * length);
    let b = local_stiffness(young_j, s, (1.0 - fraction) * length);
    // Nodes: i = 0..3, inner m = 3..6, j = 6..9. Segment a couples (i, m), b couples (m, j).
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    for r in 0..6 {
        for c in 0..6 {
            k[(r, c)] += a[r][c];
            k[(r + 3, c + 3)] += b[r][c];
        }
    }
    let outer = [0usize, 1, 2, 6, 7, 8];
    let kmm = Matrix3::from_fn(|r, c| k[(r + 3, c + 3)]);
    // kmm is the sum of two positive definite end blocks: always invertible.
    let kmm_inv = kmm.try_inverse().unwrap_or_else(Matrix3::zeros);
    let mut out = [[0.0; 6]; 6];
    for (r, &gr) in outer.iter().enumerate() {
        for (c, &gc) in outer.iter().enumerate() {
            let mut v = k[(gr, gc)];
            for p in 0..3 {
                for q in 0..3 {
                    v -= k[(gr, p + 3)] * kmm_inv[(p, q)] * k[(q + 3, gc)];
                }
            }
            out[r][c] = v;
        }
    }
    // Symmetrize away the round-off of the condensation.
    for r in 0..6 {
        for c in 0..r {
            let m = 0.5 * (out[r][c] + out[c][r]);
            out[r][c] = m;
            out[c][r] = m;
        }
    }
    out
}

/// Rotates a local element matrix to global axes: K_g = T^T K_l T with
/// T = diag(R, R), R = [[c, s, 0], [-s, c, 0], [0, 0, 1]], n = (c, s) the bond normal.
/// Global degrees of freedom: (u_x^i, u_y^i, theta_i, u_x^j, u_y^j, theta_j).
pub fn to_global(local: &Mat6, normal: [f64; 2]) -> Mat6 {
    let (c, s) = (normal[0], normal[1]);
    let mut t = [[0.0; 6]; 6];
    for b in 0..2 {
        let o = 3 * b;
        t[o][o] = c;
        t[o][o + 1] = s;
        t[o + 1][o] = -s;
        t[o + 1][o + 1] = c;
        t[o + 2][o + 2] = 1.0;
    }
    let mut kt = [[0.0; 6]; 6];
    for r in 0..6 {
        for col in 0..6 {
            kt[r][col] = (0..6).map(|p| local[r][p] * t[p][col]).sum();
        }
    }
    let mut g = [[0.0; 6]; 6];
    for r in 0..6 {
        for col in 0..6 {
            g[r][col] = (0..6).map(|p| t[p][r] * kt[p][col]).sum();
        }
    }
    g
}

/// y = K x for a 6 x 6 element matrix.
#[inline]
pub fn mul6(k: &Mat6, x: &[f64; 6]) -> [f64; 6] {
    let mut y = [0.0; 6];
    for (yr, row) in y.iter_mut().zip(k) {
        *yr = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
    y
}

/// The stiffness of a beam whose part of length `(1 - elastic_fraction) * length` at one
/// end is rigid (inside a rigid fibre): the elastic segment of modulus `young` and length
/// `elastic_fraction * length` runs from the other end to the inner node m, which the
/// rigid segment carries with the rigid end r (local axes: u_n^m = u_n^r,
/// u_t^m = u_t^r -+ l_r theta_r, theta_m = theta_r, l_r the rigid length). `rigid_end_j`
/// puts the rigid part at particle j (else at i). Exact for the Euler-Bernoulli beam with
/// a rigid end zone: K = T^T K_segment T.
pub fn rigid_end_stiffness(
    young: f64,
    s: BeamSection,
    length: f64,
    elastic_fraction: f64,
    rigid_end_j: bool,
) -> Mat6 {
    let segment = local_stiffness(young, s, elastic_fraction * length);
    let rigid = (1.0 - elastic_fraction) * length;
    // T maps the bond's (i, j) dofs to the segment's end dofs. The segment runs i -> m
    // (rigid end j, m at distance `rigid` before j: u_t^m = u_t^j - rigid theta_j) or
    // m -> j (rigid end i, m after i: u_t^m = u_t^i + rigid theta_i).
    let mut t = [[0.0; 6]; 6];
    for (k, row) in t.iter_mut().enumerate() {
        row[k] = 1.0;
    }
    if rigid_end_j {
        t[4][5] = -rigid;
    } else {
        t[1][2] = rigid;
    }
    let mut out = [[0.0; 6]; 6];
    for r in 0..6 {
        for c in 0..6 {
            let mut v = 0.0;
            for a in 0..6 {
                for b in 0..6 {
                    v += t[a][r] * segment[a][b] * t[b][c];
                }
            }
            out[r][c] = v;
        }
    }
    out
}
