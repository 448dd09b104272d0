//! Rayleigh multipole solution for the effective conductivity of the square and the
//! hexagonal arrays of circular fibres, at any fraction below touching and any contrast
//! c = lambda_i / lambda_m in [0, inf].
//!
//! # Conventions and units
//!
//! Lengths are in units of the lattice constant (the nearest-neighbour distance d = 1):
//! the square lattice has periods 1 and i (cell area A_c = 1), the hexagonal lattice
//! periods 1 and e^{i pi/3} (A_c = sqrt(3)/2). The fibre radius is a < 1/2, the fraction
//! f = pi a^2 / A_c; touching is at f_c = pi/4 (square) and pi/(2 sqrt 3) (hexagonal).
//! Conductivities are normalized by the matrix conductivity. Both lattices have a
//! rotation symmetry of order 4 or 6, so their 2D conductivity tensor is isotropic
//! (xx = yy, xy = 0); the solver computes the xx component and returns the tensor.
//!
//! # Formulation (Rayleigh 1892; Perrins, McKenzie and McPhedran 1979)
//!
//! Near the fibre at the origin the potential is V = Re phi, with, for an applied field
//! along x and lattices symmetric under z -> conj(z) and z -> -z,
//!
//! phi(z) = sum_{n odd} (A_n z^n + B_n z^-n)  (matrix),  sum_{n odd} C_n z^n  (fibre).
//!
//! Continuity of the potential and of the normal flux on |z| = a gives
//! B_n = -beta a^{2n} A_n with the contrast parameter beta = (c - 1)/(c + 1), written so
//! that c = 0 (beta = -1) and c = inf (beta = +1) are exact. The Rayleigh identity
//! expands the multipoles of every other fibre about the origin:
//!
//! A_n = E delta_{n1} - sum_{m odd} binom(m + n - 1, n) S_{m+n} B_m,
//!
//! with the lattice sums S_k = sum'_p z_p^-k over the nonzero lattice points. S_2 is
//! only conditionally convergent; the value consistent with a macroscopic field E
//! (the mean potential gradient over a period) follows from the quasi-periods of the
//! Weierstrass zeta function: for a lattice with a rotation symmetry of order > 2 the
//! quasi-period is eta(omega) = pi conj(omega) / A_c (Legendre's relation), hence
//! S_2 = pi / A_c (pi for the unit square lattice, 2 pi / sqrt 3 for the unit hexagonal
//! lattice) and S_2 a^2 = f. By symmetry S_k = 0 unless 4 | k (square) or 6 | k
//! (hexagonal, k > 2); in the hexagonal array only the orders n = 6j +- 1 couple to the
//! dipole, and the solver keeps only those.
//!
//! With the scaled unknowns u_n = B_n / (a^{n+1} E) the system reads
//!
//! u_n - beta sum_m binom(m + n - 1, n) a^{m+n} S_{m+n} u_m = -beta delta_{n1},
//!
//! whose entries stay O(1) up to touching (a^k S_k = O((2a)^k 2^-k) and the binomial
//! grows like 2^{m+n}). The mean flux over a cell, <J> = E + (c - 1) f C_1 with
//! C_1 = A_1 (1 - beta), gives
//!
//! lambda* / lambda_m = 1 + 2 f beta A_1 / E = 1 - 2 f u_1.
//!
//! Keeping only the dipole gives Maxwell-Garnett, 1 + 2 f beta / (1 - f beta); keeping
//! orders 1 and 3 on the square lattice gives Rayleigh's
//! 1 + 2 f beta / (1 - f beta - 3 S_4^2 / pi^4 beta^2 f^4), 3 S_4^2 / pi^4 = 0.305827,
//! the first correction of the formula of Perrins, McKenzie and McPhedran; on the
//! hexagonal lattice orders 1 and 5 give the correction 5 S_6^2 27 / (64 pi^6) beta^2 f^6
//! = 0.075422 beta^2 f^6 (Perrins et al. 1979, hexagonal array).
//!
//! The system is truncated at a multipole order N (the largest n kept) that grows by
//! about 30 % per step until the effective value changes by less than
//! [`TOLERANCE`] relative; beyond [`MAX_ORDER`] the solver returns
//! [`Error::NotConverged`]. The order needed grows like (1 - f/f_c)^{-1/2} near touching
//! (`cargo bench --bench rayleigh` measures it), so the maximum is reached only very
//! close to touching. The dense system is
//! solved by LU with partial pivoting (nalgebra).
//!
//! # Lattice sums
//!
//! S_4 and S_6 come from the Eisenstein series in q = exp(2 pi i tau) of the lattice
//! Z + tau Z (Apostol, Modular functions and Dirichlet series, ch. 1):
//! G_4 = (pi^4 / 45) (1 + 240 sum sigma_3(k) q^k), G_6 = (2 pi^6 / 945)
//! (1 - 504 sum sigma_5(k) q^k), tau = i (square, q = e^{-2 pi}) and tau = e^{i pi/3}
//! (hexagonal, q = -e^{-pi sqrt 3}); |q| < 5e-3, so 12 terms reach double precision.
//! The higher sums follow from the Laurent coefficients of the Weierstrass function,
//! P(z) = z^-2 + sum_{k>=1} c_k z^{2k}, c_k = (2k + 1) S_{2k+2}, c_1 = g_2 / 20,
//! c_2 = g_3 / 28 with g_2 = 60 S_4, g_3 = 140 S_6, and for k >= 3
//! c_k = 3 / ((2k + 3)(k - 2)) sum_{m=1}^{k-2} c_m c_{k-1-m}
//! (Abramowitz and Stegun 18.5.3). Closed forms used as checks in the tests:
//! S_4 = Gamma(1/4)^8 / (960 pi^2) (square; lemniscatic case, A&S 18.14) and
//! S_4 = 0, S_6 = Gamma(1/3)^18 / (140 (2 pi)^6) (hexagonal; equianharmonic case,
//! A&S 18.13).
//!
//! # Sources
//!
//! - Lord Rayleigh, On the influence of obstacles arranged in rectangular order upon the
//!   properties of a medium, Phil. Mag. 34 (1892) 481.
//! - W. T. Perrins, D. R. McKenzie, R. C. McPhedran, Transport properties of regular
//!   arrays of cylinders, Proc. R. Soc. Lond. A 369 (1979) 207.
//! - The lattice-sum papers of N. A. Nicorovici and R. C. McPhedran, which express the
//!   sums of the Rayleigh method through the Weierstrass invariants of the lattice.
//! - M. Abramowitz, I. A. Stegun, Handbook of Mathematical Functions, ch. 18.
//! - J. B. Keller, Conductivity of a medium containing a dense array of perfectly
//!   conducting spheres or cylinders or nonconducting cylinders, J. Appl. Phys. 34 (1963)
//!   991: near touching the perfectly conducting square array behaves as
//!   pi^{3/2} / (2 sqrt(pi/4 - f)) (the tests check this trend).

use crate::core::error::{Error, Result};

/// Relative change of the effective value between two truncation orders at which the
/// solver stops.
pub const TOLERANCE: f64 = 1e-12;

/// Largest multipole order the solver tries before it reports non-convergence.
pub const MAX_ORDER: usize = 3001;

/// First truncation order of the adaptive loop.
const START_ORDER: usize = 7;

/// The periodic array of fibres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Lattice {
    /// Square array: periods 1 and i.
    Square,
    /// Hexagonal (triangular) array: periods 1 and e^{i pi/3}.
    Hexagonal,
}

impl Lattice {
    /// Name used in messages: `square` or `hexagonal`.
    pub fn name(&self) -> &'static str {
        match self {
            Lattice::Square => "square",
            Lattice::Hexagonal => "hexagonal",
        }
    }

    /// Area of the primitive cell for unit nearest-neighbour distance.
    pub fn cell_area(&self) -> f64 {
        match self {
            Lattice::Square => 1.0,
            Lattice::Hexagonal => 0.5 * 3f64.sqrt(),
        }
    }

    /// Fraction at which neighbouring fibres touch: pi/4 or pi/(2 sqrt 3).
    pub fn touching_fraction(&self) -> f64 {
        std::f64::consts::PI * 0.25 / self.cell_area()
    }

    /// Fibre radius (in units of the nearest-neighbour distance) at fraction `f`.
    pub fn radius(&self, fraction: f64) -> f64 {
        (fraction * self.cell_area() / std::f64::consts::PI).sqrt()
    }

    /// Multipole orders that couple to the dipole, up to `order` inclusive.
    fn orders(&self, order: usize) -> Vec<usize> {
        (1..=order)
            .step_by(2)
            .filter(|n| *self == Lattice::Square || n % 3 != 0)
            .collect()
    }
}

/// The converged Rayleigh solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayleighSolution {
    /// Normalized conductivity tensor lambda*/lambda_m (isotropic: xx = yy, xy = 0).
    pub tensor: [[f64; 2]; 2],
    /// Multipole order reached (the largest n kept).
    pub order: usize,
    /// Relative change of the value between the last two orders.
    pub last_change: f64,
}

impl RayleighSolution {
    /// The scalar normalized conductivity lambda*/lambda_m.
    pub fn conductivity(&self) -> f64 {
        self.tensor[0][0]
    }
}

/// The contrast parameter beta = (c - 1)/(c + 1) for c in [0, inf]: -1 at c = 0 and +1
/// at c = inf exactly. Negative or NaN contrasts are refused.
pub fn contrast_parameter(contrast: f64) -> Result<f64> {
    if contrast.is_nan() || contrast < 0.0 {
        return Err(Error::invalid(format!(
            "contrast must be >= 0 (0 for insulating fibres, inf for perfect conductors), got {contrast}"
        )));
    }
    if contrast == f64::INFINITY {
        return Ok(1.0);
    }
    Ok((contrast - 1.0) / (contrast + 1.0))
}

fn check_fraction(lattice: Lattice, fraction: f64) -> Result<()> {
    let fc = lattice.touching_fraction();
    if !(fraction.is_finite() && fraction > 0.0 && fraction < fc) {
        return Err(Error::invalid(format!(
            "fibre fraction of the {} array must lie in (0, {fc:.6}) (touching fibres at the upper end), got {fraction}",
            lattice.name()
        )));
    }
    Ok(())
}

/// Eisenstein series G_4 and G_6 of the unit lattice by their q-series.
fn eisenstein_4_6(lattice: Lattice) -> (f64, f64) {
    use std::f64::consts::PI;
    // q = exp(2 pi i tau) is real for both lattices.
    let q = match lattice {
        Lattice::Square => (-2.0 * PI).exp(),
        Lattice::Hexagonal => -(-PI * 3f64.sqrt()).exp(),
    };
    let (mut e4, mut e6) = (0.0, 0.0);
    let mut qk = 1.0;
    for k in 1..=12u32 {
        qk *= q;
        let (mut s3, mut s5) = (0.0, 0.0);
        for d in 1..=k {
            if k % d == 0 {
                let d = f64::from(d);
                s3 += d.powi(3);
                s5 += d.powi(5);
            }
        }
        e4 += s3 * qk;
        e6 += s5 * qk;
    }
    let g4 = PI.powi(4) / 45.0 * (1.0 + 240.0 * e4);
    let g6 = 2.0 * PI.powi(6) / 945.0 * (1.0 - 504.0 * e6);
    match lattice {
        // Exact zeros by symmetry (S_6 under z -> iz, S_4 under z -> e^{i pi/3} z).
        Lattice::Square => (g4, 0.0),
        Lattice::Hexagonal => (0.0, g6),
    }
}

/// Lattice sums S_k = sum' z_p^-k of the unit lattice for k = 0..=max (index k; S_0 and
/// the odd sums are 0, S_2 = pi / A_c is the macroscopic-field value).
pub fn lattice_sums(lattice: Lattice, max: usize) -> Vec<f64> {
    let mut s = vec![0.0; max + 1];
    if max >= 2 {
        s[2] = std::f64::consts::PI / lattice.cell_area();
    }
    let (g4, g6) = eisenstein_4_6(lattice);
    // Laurent coefficients c_k = (2k + 1) S_{2k+2}, k >= 1.
    let kmax = max.saturating_sub(2) / 2;
    let mut c = vec![0.0; kmax + 1];
    for k in 1..=kmax {
        c[k] = match k {
            1 => 3.0 * g4,
            2 => 5.0 * g6,
            _ => {
                let sum: f64 = (1..=k - 2).map(|m| c[m] * c[k - 1 - m]).sum();
                3.0 * sum / ((2 * k + 3) as f64 * (k - 2) as f64)
            }
        };
        s[2 * k + 2] = c[k] / (2 * k + 1) as f64;
    }
    s
}

/// The normalized conductivity with the system truncated at multipole order `order`
/// (no convergence check; the orders kept are the odd n <= `order` that couple to the
/// dipole).
pub fn conductivity_at_order(
    lattice: Lattice,
    fraction: f64,
    contrast: f64,
    order: usize,
) -> Result<f64> {
    check_fraction(lattice, fraction)?;
    let beta = contrast_parameter(contrast)?;
    let sums = lattice_sums(lattice, 2 * order.max(1));
    solve_truncated(lattice, fraction, beta, order.max(1), &sums)
}

fn solve_truncated(
    lattice: Lattice,
    fraction: f64,
    beta: f64,
    order: usize,
    sums: &[f64],
) -> Result<f64> {
    if beta == 0.0 {
        return Ok(1.0);
    }
    let a = lattice.radius(fraction);
    let orders = lattice.orders(order);
    let size = orders.len();
    // index[n] = position of order n among the unknowns.
    let mut index = vec![usize::MAX; order + 1];
    for (i, &n) in orders.iter().enumerate() {
        index[n] = i;
    }
    let mut matrix = nalgebra::DMatrix::<f64>::identity(size, size);
    // T(m, n) = binom(m + n - 1, n) a^{m+n} by the scaled Pascal rule
    // T(m, n) = a (T(m - 1, n) + T(m, n - 1)), row m = 0 being (1, 0, 0, ...).
    let mut row = vec![0.0; order + 1];
    row[0] = 1.0;
    for m in 1..=order {
        let mut left = 0.0;
        for value in row.iter_mut() {
            let t = a * (*value + left);
            *value = t;
            left = t;
        }
        let j = index[m];
        if j == usize::MAX {
            continue;
        }
        for (i, &n) in orders.iter().enumerate() {
            let s = sums[m + n];
            if s != 0.0 {
                matrix[(i, j)] -= beta * row[n] * s;
            }
        }
    }
    let mut rhs = nalgebra::DVector::<f64>::zeros(size);
    rhs[0] = -beta;
    let u = matrix
        .lu()
        .solve(&rhs)
        .ok_or_else(|| Error::numerical("singular Rayleigh multipole system"))?;
    let value = 1.0 - 2.0 * fraction * u[0];
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::numerical(format!(
            "non-finite Rayleigh conductivity at order {order}"
        )))
    }
}

/// The effective conductivity of the `lattice` array of fibres at area fraction
/// `fraction` and contrast `contrast` (0 and inf allowed), converged to [`TOLERANCE`].
pub fn rayleigh_conductivity(
    lattice: Lattice,
    fraction: f64,
    contrast: f64,
) -> Result<RayleighSolution> {
    check_fraction(lattice, fraction)?;
    let beta = contrast_parameter(contrast)?;
    let finish = |value: f64, order: usize, last_change: f64| RayleighSolution {
        tensor: [[value, 0.0], [0.0, value]],
        order,
        last_change,
    };
    if beta == 0.0 {
        return Ok(finish(1.0, 1, 0.0));
    }
    let mut order = START_ORDER;
    let mut sums = lattice_sums(lattice, 2 * order);
    let mut previous = solve_truncated(lattice, fraction, beta, order, &sums)?;
    let mut last_change = f64::INFINITY;
    loop {
        let next = (order + order.div_ceil(3)) | 1;
        if next > MAX_ORDER {
            return Err(Error::NotConverged {
                solver: format!(
                    "Rayleigh multipole solution ({} array, f = {fraction}, c = {contrast}; maximum multipole order {MAX_ORDER}, too close to touching)",
                    lattice.name()
                ),
                iterations: order,
                residual: last_change,
                tolerance: TOLERANCE,
            });
        }
        if sums.len() < 2 * next + 1 {
            sums = lattice_sums(lattice, 2 * next);
        }
        let value = solve_truncated(lattice, fraction, beta, next, &sums)?;
        last_change = (value - previous).abs() / value.abs();
        order = next;
        previous = value;
        if last_change <= TOLERANCE {
            return Ok(finish(value, order, last_change));
        }
    }
}
