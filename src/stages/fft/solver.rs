//! Strain (gradient) based Lippmann-Schwinger solvers: Moulinec-Suquet basic scheme,
//! Eyre-Milton accelerated scheme and conjugate gradient.
//!
//! Unknown: the compatible field e (temperature gradient, or strain in Mandel form) with
//! prescribed mean E, such that the flux or stress s = C(x) e is divergence-free, on a
//! grid of S = 2 or 3 axes. With an isotropic reference C0 and its periodic Green
//! operator Gamma0 (Moulinec and Suquet 1998), e = E - Gamma0 * ((C - C0) e). In Fourier
//! space, with n = xi / |xi|:
//! - conductivity (2D or 3D): Gamma0(xi) tau = n (n . tau) / k0;
//! - elasticity (bulk K0, shear G0), with t = tau n and a = n . tau n:
//!   Gamma0(xi) tau = (n (x) t + t (x) n) / (2 G0) - beta a n (x) n, with
//!   beta = K0 / (G0 (K0 + G0)) for plane stress (2D bulk modulus) and
//!   beta = (K0 + G0/3) / (G0 (K0 + 4 G0 / 3)) in 3D (3D bulk modulus), i.e.
//!   (lambda + mu) / (mu (lambda + 2 mu)) with the Lame constants of each.
//!
//! Convergence is measured on the equilibrium error
//! sqrt(sum_xi |xi . s^(xi)|^2) / |s^(0)| (Moulinec-Suquet; with Parseval, the RMS of
//! div s over the mean flux or stress, with (L_1 ... L_S)^(1/S) as the length unit: the
//! cell side of a square or cubic cell, and the same for a rectangle and its rotations),
//! and for Eyre-Milton, whose iterates are neither compatible nor equilibrated, also on
//! the compatibility error sqrt(sum_xi |curl e^(xi)|^2) / |e^(0)| (conductivity: xi x e)
//! or the incompatibility X e X^T / |xi| with X the cross-product matrix of xi
//! (elasticity; in 2D its one component xi_y^2 e_xx + xi_x^2 e_yy - 2 xi_x xi_y e_xy), so
//! that both errors carry one power of xi. With even counts the Nyquist frequencies are
//! treated as in [`super::transform`] (a Nyquist component of xi is zeroed where another
//! index is non-zero), which keeps laminates exact and the equilibrium error from
//! stalling.
//!
//! Reference media (chosen for the fastest convergence, from the phase extremes):
//! - basic: k0 = (k_min + k_max) / 2 and likewise K0, G0 (Moulinec-Suquet);
//! - Eyre-Milton: k0 = sqrt(k_min k_max), K0 = sqrt(K_min K_max), G0 = sqrt(G_min G_max),
//!   for which the pointwise Cayley transform (C - C0)(C + C0)^-1 has the smallest norm,
//!   (sqrt(c) - 1) / (sqrt(c) + 1) for contrast c;
//! - CG: the same geometric means. CG minimizes in the C0 inner product on compatible
//!   fields, where the operator Gamma0 C is self-adjoint; C0 only sets that metric, and a
//!   C0 with the phases' K/G ratio makes the conditioning the contrast itself.

use realfft::num_complex::Complex64;

use rayon::prelude::*;

use crate::core::error::{Error, Result};

pub use super::config::SolveOptions;
use super::pixels::{law_kind, mandel_index, mandel_pair, Iso, LawKind, PixelMap};
use super::transform::{Freq, Grid, SUMS};
use super::{Scheme, Stopping};

/// The answer to one macroscopic load.
#[derive(Debug, Clone)]
pub struct LoadSolution<const D: usize> {
    /// Mean flux (W/m^2 per unit gradient) or Mandel stress (Pa) over the cell.
    pub mean: [f64; D],
    /// Green-operator applications (each one forward and one inverse transform of the
    /// field, plus for CG the final true-residual check).
    pub iterations: usize,
    /// Equilibrium error of the returned iterate.
    pub equilibrium: f64,
    /// Compatibility error of the returned iterate (Eyre-Milton only).
    pub compatibility: Option<f64>,
    /// The stopping criterion after each iteration (max of the two errors for Eyre-Milton).
    pub history: Vec<f64>,
    /// CG with the energy rule: the estimated relative error of the energy (the effective
    /// value E . C_eff E of the load) of the returned iterate, an over-estimate of
    /// (W_k - W) / W (primal; the complementary energy in the dual form).
    pub energy_error: Option<f64>,
}

impl<const D: usize> LoadSolution<D> {
    /// The residual the stopping rule compares with the tolerance.
    pub fn residual(&self) -> f64 {
        self.equilibrium.max(self.compatibility.unwrap_or(0.0))
    }
}

type Mat<const D: usize> = [[f64; D]; D];

/// The reference medium a scheme uses for phases `phases` (see the module docs).
pub fn reference_medium(scheme: Scheme, phases: &[Iso]) -> Iso {
    let fold = |f: fn(&Iso) -> f64| {
        phases
            .iter()
            .map(f)
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (k_lo, k_hi) = fold(|p| p.k);
    let (g_lo, g_hi) = fold(|p| p.mu);
    match scheme {
        Scheme::Basic => Iso {
            k: 0.5 * (k_lo + k_hi),
            mu: 0.5 * (g_lo + g_hi),
        },
        Scheme::EyreMilton | Scheme::Cg => Iso {
            k: (k_lo * k_hi).sqrt(),
            mu: (g_lo * g_hi).sqrt(),
        },
    }
}

/// The inverse law of an isotropic medium, as an isotropic medium: 1/k (conductivity);
/// for Mandel elasticity, whose law is S K P + 2 G (I - P) (P the spherical projector),
/// K' = 1/(S^2 K) and G' = 1/(4G).
fn inverse_iso<const D: usize, const S: usize>(r: &Iso) -> Iso {
    if matches!(law_kind::<D, S>(), Ok(LawKind::Conduction)) {
        Iso::conductor(1.0 / r.k)
    } else {
        Iso {
            k: 1.0 / ((S * S) as f64 * r.k),
            mu: 0.25 / r.mu,
        }
    }
}

fn to_dmatrix<const D: usize>(m: &Mat<D>) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(D, D, |i, j| m[i][j])
}

fn from_dmatrix<const D: usize>(m: &nalgebra::DMatrix<f64>) -> Mat<D> {
    let mut out = [[0.0; D]; D];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[(i, j)];
        }
    }
    out
}

#[inline(always)]
fn mat_vec<const D: usize>(m: &Mat<D>, v: &[f64; D]) -> [f64; D] {
    let mut out = [0.0; D];
    for i in 0..D {
        let mut s = 0.0;
        for j in 0..D {
            s += m[i][j] * v[j];
        }
        out[i] = s;
    }
    out
}

#[inline(always)]
fn cmat_vec<const D: usize>(m: &Mat<D>, v: &[Complex64; D]) -> [Complex64; D] {
    let mut out = [Complex64::new(0.0, 0.0); D];
    for i in 0..D {
        let mut s = Complex64::new(0.0, 0.0);
        for j in 0..D {
            s += v[j] * m[i][j];
        }
        out[i] = s;
    }
    out
}

const INV_SQRT2: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Gamma0(xi) tau for the isotropic reference `r` (module docs); zero at xi = 0.
#[inline(always)]
fn green<const D: usize, const S: usize>(
    xi: [f64; S],
    r: &Iso,
    tau: &[Complex64; D],
) -> [Complex64; D] {
    let mut out = [Complex64::new(0.0, 0.0); D];
    let norm2: f64 = xi.iter().map(|x| x * x).sum();
    if norm2 == 0.0 {
        return out;
    }
    let inv = 1.0 / norm2.sqrt();
    if S == 2 {
        let (nx, ny) = (xi[0] * inv, xi[1] * inv);
        if D == 2 {
            let a = (tau[0] * nx + tau[1] * ny) / r.k;
            out[0] = a * nx;
            out[1] = a * ny;
        } else {
            let txy = tau[2] * INV_SQRT2;
            let tx = tau[0] * nx + txy * ny;
            let ty = txy * nx + tau[1] * ny;
            let a = tx * nx + ty * ny;
            let beta = r.k / (r.mu * (r.k + r.mu));
            let inv_mu = 1.0 / r.mu;
            out[0] = tx * (nx * inv_mu) - a * (beta * nx * nx);
            out[1] = ty * (ny * inv_mu) - a * (beta * ny * ny);
            let gxy = (tx * ny + ty * nx) * (0.5 * inv_mu) - a * (beta * nx * ny);
            out[2] = gxy * std::f64::consts::SQRT_2;
        }
        return out;
    }
    let n: [f64; 3] = std::array::from_fn(|a| xi[a] * inv);
    if D == 3 {
        let a = (tau[0] * n[0] + tau[1] * n[1] + tau[2] * n[2]) / r.k;
        for (o, na) in out.iter_mut().zip(n) {
            *o = a * na;
        }
    } else {
        // 3D isotropic: e = (n (x) t + t (x) n) / (2 G) - beta (n . t) n (x) n with
        // t = tau n and beta = (K + G/3) / (G (K + 4G/3)).
        let t: [Complex64; 3] =
            std::array::from_fn(|i| (0..3).map(|j| mandel_3d(tau, i, j) * n[j]).sum());
        let a: Complex64 = (0..3).map(|i| t[i] * n[i]).sum();
        let beta = (r.k + r.mu / 3.0) / (r.mu * (r.k + 4.0 * r.mu / 3.0));
        let half_inv_mu = 0.5 / r.mu;
        for (c, o) in out.iter_mut().enumerate() {
            let (i, j) = mandel_pair::<3>(c);
            let e = (t[j] * n[i] + t[i] * n[j]) * half_inv_mu - a * (beta * n[i] * n[j]);
            *o = if i == j {
                e
            } else {
                e * std::f64::consts::SQRT_2
            };
        }
    }
    out
}

/// The matrix of Gamma0(xi) for the isotropic reference `r`: column j is
/// [`green`] of the j-th unit polarization (real and symmetric; zero at xi = 0).
pub(super) fn green_matrix<const D: usize, const S: usize>(xi: [f64; S], r: &Iso) -> Mat<D> {
    let mut out = [[0.0; D]; D];
    for j in 0..D {
        let mut unit = [Complex64::new(0.0, 0.0); D];
        unit[j] = Complex64::new(1.0, 0.0);
        let column = green(xi, r, &unit);
        for (row, v) in out.iter_mut().zip(column) {
            row[j] = v.re;
        }
    }
    out
}

/// Component (i, j) of the symmetric 3 x 3 tensor of the Mandel vector `v` (6 values).
#[inline(always)]
fn mandel_3d(v: &[Complex64], i: usize, j: usize) -> Complex64 {
    if i == j {
        v[i]
    } else {
        v[mandel_index::<3>(i, j)] * INV_SQRT2
    }
}

/// Gamma0 tau at frequency `f` ([`green`] with the frequency of [`Freq`]).
#[inline(always)]
fn gamma<const D: usize, const S: usize>(
    f: &Freq<S>,
    r: &Iso,
    tau: &[Complex64; D],
) -> [Complex64; D] {
    green(f.xi, r, tau)
}

/// Squared equilibrium defect at frequency `f`: |xi . s|^2 for a flux vector or a Mandel
/// stress.
#[inline(always)]
fn divergence2<const D: usize, const S: usize>(f: &Freq<S>, s: &[Complex64]) -> f64 {
    let xi = f.xi;
    if S == 2 {
        return if D == 2 {
            (s[0] * xi[0] + s[1] * xi[1]).norm_sqr()
        } else {
            let sxy = s[2] * INV_SQRT2;
            (s[0] * xi[0] + sxy * xi[1]).norm_sqr() + (sxy * xi[0] + s[1] * xi[1]).norm_sqr()
        };
    }
    if D == 3 {
        (s[0] * xi[0] + s[1] * xi[1] + s[2] * xi[2]).norm_sqr()
    } else {
        (0..3)
            .map(|i| {
                (0..3)
                    .map(|j| mandel_3d(s, i, j) * xi[j])
                    .sum::<Complex64>()
                    .norm_sqr()
            })
            .sum()
    }
}

/// Squared incompatibility of a gradient or Mandel strain, with one power of xi: the curl
/// xi x e of a gradient; for a strain, X e X^T / |xi| with X the cross-product matrix of
/// xi (in 2D its one component xi_y^2 e_xx + xi_x^2 e_yy - 2 xi_x xi_y e_xy).
#[inline(always)]
fn incompatibility2<const D: usize, const S: usize>(f: &Freq<S>, e: &[Complex64]) -> f64 {
    let xi = f.xi;
    if S == 2 {
        return if D == 2 {
            (e[1] * xi[0] - e[0] * xi[1]).norm_sqr()
        } else {
            let norm2 = xi[0] * xi[0] + xi[1] * xi[1];
            if norm2 == 0.0 {
                return 0.0;
            }
            let exy = e[2] * INV_SQRT2;
            let inc = e[0] * (xi[1] * xi[1]) + e[1] * (xi[0] * xi[0]) - exy * (2.0 * xi[0] * xi[1]);
            inc.norm_sqr() / norm2
        };
    }
    let cross = [
        [0.0, -xi[2], xi[1]],
        [xi[2], 0.0, -xi[0]],
        [-xi[1], xi[0], 0.0],
    ];
    if D == 3 {
        return (0..3)
            .map(|i| {
                (0..3)
                    .map(|j| e[j] * cross[i][j])
                    .sum::<Complex64>()
                    .norm_sqr()
            })
            .sum();
    }
    let norm2: f64 = xi.iter().map(|x| x * x).sum();
    if norm2 == 0.0 {
        return 0.0;
    }
    // X e (3 x 3), then (X e) X^T.
    let xe: [[Complex64; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| (0..3).map(|k| mandel_3d(e, k, j) * cross[i][k]).sum())
    });
    let mut total = 0.0;
    for row in &xe {
        for cross_row in &cross {
            let v: Complex64 = (0..3).map(|k| row[k] * cross_row[k]).sum();
            total += v.norm_sqr();
        }
    }
    total / norm2
}

fn dot<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm<const D: usize>(v: &[f64; D]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The mean flux or stress of a CG spectral pass (`sums[1..1 + D]`) and the relative
/// equilibrium error sqrt(sums[0]) / (|mean| / scale) (`scale` = 1 / pixels).
pub(super) fn mean_and_error<const D: usize>(sums: &[f64; SUMS], scale: f64) -> ([f64; D], f64) {
    let mut mean = [0.0; D];
    mean.copy_from_slice(&sums[1..1 + D]);
    let error = sums[0].sqrt() / (norm(&mean) / scale);
    (mean, error)
}

/// The pointwise pass over one block of grid rows `y0..y0 + rows`: for every pixel x,
/// `out = laws[id] e` with `e = field(state, r, x)` (r the row within the block; `out` laid
/// out `[row][component][x]`). Returns the sum of `e . laws[id] e` over the block (CG's
/// <p, C p>; ignored by the other passes, at no measurable cost per iteration).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn apply_laws<const D: usize>(
    ids: &[u32],
    laws: &[Mat<D>],
    nx: usize,
    y0: usize,
    rows: usize,
    state: &mut [f64],
    out: &mut [f64],
    field: impl Fn(&mut [f64], usize, usize) -> [f64; D],
) -> f64 {
    let mut energy = 0.0;
    for r in 0..rows {
        let row_ids = &ids[(y0 + r) * nx..][..nx];
        for (x, &id) in row_ids.iter().enumerate() {
            let e = field(state, r, x);
            let s = mat_vec(&laws[id as usize], &e);
            for c in 0..D {
                out[(r * D + c) * nx + x] = s[c];
                energy += e[c] * s[c];
            }
        }
    }
    energy
}

/// Index into the CG state: rows of `nx` pixels, per row the fields x (0), r (1), p (2),
/// each `D` components.
#[inline(always)]
fn cg_at<const D: usize>(nx: usize, r: usize, f: usize, c: usize, x: usize) -> usize {
    ((r * 3 + f) * D + c) * nx + x
}

/// CG restart in real space: r = p = the field just transformed back (the projected
/// residual). Returns <r, M r>, summed pixel by pixel by `add_norm(r, sum)` (M the
/// metric of the CG: the reference law).
pub(super) fn cg_restart_rows<const D: usize, const S: usize>(
    g: &mut Grid<D, S>,
    add_norm: impl Fn(&[f64; D], &mut f64) + Sync,
) -> f64 {
    let nx = g.nx;
    let at = |r, f, c, x| cg_at::<D>(nx, r, f, c, x);
    let sums = g.inverse_rows(|_y0, rows, state, field| {
        let mut rr = 0.0;
        for r in 0..rows {
            for x in 0..nx {
                let mut res = [0.0; D];
                for (c, v) in res.iter_mut().enumerate() {
                    *v = field[(r * D + c) * nx + x];
                    state[at(r, 1, c, x)] = *v;
                    state[at(r, 2, c, x)] = *v;
                }
                add_norm(&res, &mut rr);
            }
        }
        let mut s = [0.0; SUMS];
        s[0] = rr;
        s
    });
    sums[0]
}

/// CG direction: p = r + beta p, and the output L p of the pixel laws into the rows to
/// transform. Returns <p, L p>.
pub(super) fn cg_direction_rows<const D: usize, const S: usize>(
    g: &mut Grid<D, S>,
    ids: &[u32],
    laws: &[Mat<D>],
    beta: f64,
) -> f64 {
    let nx = g.nx;
    let at = |r, f, c, x| cg_at::<D>(nx, r, f, c, x);
    let sums = g.forward_rows(|y0, rows, state, out| {
        let pcp = apply_laws(ids, laws, nx, y0, rows, state, out, |state, r, x| {
            std::array::from_fn(|c| {
                let next = state[at(r, 1, c, x)] + beta * state[at(r, 2, c, x)];
                state[at(r, 2, c, x)] = next;
                next
            })
        });
        let mut s = [0.0; SUMS];
        s[0] = pcp;
        s
    });
    sums[0]
}

/// CG update in real space: x += alpha p, r -= alpha q (q the field just transformed
/// back). Returns the new <r, M r>, summed as in [`cg_restart_rows`].
pub(super) fn cg_update_rows<const D: usize, const S: usize>(
    g: &mut Grid<D, S>,
    alpha: f64,
    add_norm: impl Fn(&[f64; D], &mut f64) + Sync,
) -> f64 {
    let nx = g.nx;
    let at = |r, f, c, x| cg_at::<D>(nx, r, f, c, x);
    let sums = g.inverse_rows(|_y0, rows, state, field| {
        let mut rr = 0.0;
        for r in 0..rows {
            for x in 0..nx {
                let mut res = [0.0; D];
                for (c, v) in res.iter_mut().enumerate() {
                    state[at(r, 0, c, x)] += alpha * state[at(r, 2, c, x)];
                    let next = state[at(r, 1, c, x)] - alpha * field[(r * D + c) * nx + x];
                    state[at(r, 1, c, x)] = next;
                    *v = next;
                }
                add_norm(&res, &mut rr);
            }
        }
        let mut s = [0.0; SUMS];
        s[0] = rr;
        s
    });
    sums[0]
}

/// The Green step of the basic scheme and of CG's restart on the stress spectrum `v`:
/// adds |xi . s^|^2 to `sums[0]`, records the mean stress in `sums[1..1 + D]`, and
/// replaces `v` by -Gamma0 v scaled for the inverse transform (zero at xi = 0).
#[inline(always)]
fn minus_gamma_step<const D: usize, const S: usize>(
    f: &Freq<S>,
    reference: &Iso,
    scale: f64,
    v: &mut [Complex64; D],
    sums: &mut [f64; SUMS],
) {
    sums[0] += f.weight * divergence2::<D, S>(f, v);
    if f.mean {
        for c in 0..D {
            sums[1 + c] = v[c].re * scale;
            v[c] = Complex64::new(0.0, 0.0);
        }
    } else {
        let d = gamma(f, reference, v);
        for c in 0..D {
            v[c] = -d[c] * scale;
        }
    }
}

/// A load solution with the equilibrium error only (the basic scheme and CG).
pub(super) fn equilibrated<const D: usize>(
    mean: [f64; D],
    iterations: usize,
    history: Vec<f64>,
) -> LoadSolution<D> {
    LoadSolution {
        mean,
        iterations,
        equilibrium: *history.last().expect("one error per iteration"),
        compatibility: None,
        history,
        energy_error: None,
    }
}

/// The energy stopping rule of CG on an SPD system in the reference metric: a rigorous
/// upper bound of the error of the effective value the load gives.
///
/// For the unit load E, the energy W(x) = sum_pixels (E + x) . L (E + x) of the iterate
/// x_k falls to N W* (N pixels, W* = E . C_eff E), and W(x_k) - W* = ||x_k - x*||_A^2,
/// the squared energy norm of the error (A the operator CG sees, L seen through the
/// Green projection in the reference metric R). CG gives the exact decrease of each step,
/// alpha_k <r_k, R r_k> (Hestenes-Stiefel), so W(x_k) is known without a transform. The
/// remaining error is bounded by the Gauss-Radau rule of the CG-Lanczos quadrature with
/// the prescribed node mu = lambda_min, a lower bound of the spectrum of A: the smallest
/// eigenvalue of R^-1/2 L R^-1/2 over the laws (Rayleigh quotient <x, L x> / <x, R x>).
/// With beta_{k+1} = |r_{k+1}|^2 / |r_k|^2 and the pivots pi of the Jacobi matrix shifted
/// by mu, pi_1 = 1/alpha_0 - mu, pi_{k+1} = 1/alpha_k + beta_k/alpha_{k-1} - mu -
/// beta_k / (alpha_{k-1}^2 pi_k), the bound is
/// ||x_{k+1} - x*||_A^2 <= |r_{k+1}|^2 / (mu + beta_{k+1} / (alpha_k^2 pi_{k+1}) -
/// beta_{k+1} / alpha_k) (Golub and Meurant; Meurant and Tichy 2019, Numer. Algorithms),
/// never above the plain |r|^2 / mu. It is tight once the smallest Ritz value nears mu.
///
/// The solve stops when the bound b meets b <= tolerance (W(x_k) - b) / 2 and the
/// round-off check ([`EnergyMonitor::accept`]) passes within tolerance / 2: the relative
/// error of the value the load gives is then at most the tolerance. No bound exists when a law is zero (mu = 0): the solver then keeps the
/// equilibrium rule.
#[derive(Debug, Clone)]
struct EnergyMonitor {
    tolerance: f64,
    /// mu > 0, the spectral floor.
    lambda_min: f64,
    /// The current energy W(x_k) (pixel sums, law units).
    energy: f64,
    /// (alpha_{k-1}, beta_k, pi_k) of the previous step.
    previous: Option<(f64, f64, f64)>,
    /// The latest bound of W(x_k) - W* (pixel sums).
    bound: f64,
    /// The round-off check of the stopped iterate: the largest relative gap between its
    /// energy summed over the pixels, its tracked energy and the value read from it.
    defect: f64,
}

impl EnergyMonitor {
    /// The rule with relative `tolerance`, spectral floor `lambda_min` > 0 and the energy
    /// of the starting iterate (pixel sums).
    fn new(tolerance: f64, lambda_min: f64, energy: f64) -> EnergyMonitor {
        EnergyMonitor {
            tolerance,
            lambda_min,
            energy,
            previous: None,
            bound: f64::INFINITY,
            defect: 0.0,
        }
    }

    /// Half the tolerance goes to the bound, half to the round-off check.
    fn met(&self) -> bool {
        self.bound <= 0.5 * self.tolerance * (self.energy.abs() - self.bound)
    }

    /// The round-off check of an iterate the bound accepted, from its energy `energy`
    /// (sum over the pixels of (E + x) . L (E + x)) and the value read from it,
    /// `flux_energy` = N E . mean(L (E + x)). In exact arithmetic all three energies agree
    /// (Galerkin orthogonality; the exact decrease of each step); at high contrast the
    /// recursive residual of CG drifts from the true one and they part. True when they
    /// agree within half the tolerance; otherwise CG restarts from the true residual.
    fn accept(&mut self, energy: f64, flux_energy: f64) -> bool {
        let gap = (energy - flux_energy)
            .abs()
            .max((energy - self.energy).abs());
        self.defect = gap / energy.abs().max(f64::MIN_POSITIVE);
        self.defect <= 0.5 * self.tolerance
    }

    /// True when the starting iterate already meets the rule (or its residual is zero).
    fn converged_at_start(&mut self, rr: f64) -> bool {
        self.bound = rr / self.lambda_min;
        self.met()
    }

    /// Records the step `alpha` with residual norms `rr` (before) and `rr_next` (after);
    /// true when the new iterate meets the rule.
    fn step(&mut self, alpha: f64, rr: f64, rr_next: f64) -> bool {
        let mu = self.lambda_min;
        self.energy -= alpha * rr;
        let pivot = match self.previous {
            None => 1.0 / alpha - mu,
            Some((a, b, p)) => 1.0 / alpha + b / a - mu - b / (a * a * p),
        };
        let beta = rr_next / rr;
        let radau = mu + beta / (alpha * alpha * pivot) - beta / alpha;
        let plain = rr_next / mu;
        self.bound = if pivot > 0.0 && radau > 0.0 {
            (rr_next / radau).min(plain)
        } else {
            plain
        };
        self.previous = Some((alpha, beta, pivot));
        self.met()
    }

    /// The bound of the relative energy error of the current iterate.
    fn relative_error(&self) -> f64 {
        self.bound / (self.energy.abs() - self.bound).max(f64::MIN_POSITIVE) + self.defect
    }
}

/// The stopping decisions of a CG with restarts (the Fourier, finite-difference and
/// nodal loops): the energy rule of [`EnergyMonitor`] when `options` ask for it and the
/// laws have a positive spectral floor (no zero law), else the equilibrium rule on the
/// loop's own residual measure.
pub(super) struct CgStopping {
    tolerance: f64,
    /// The spectral floor; 0 for the equilibrium rule.
    lambda_min: f64,
    monitor: Option<EnergyMonitor>,
    /// True when the energy bound stopped the last CG sweep (its iterate awaits the
    /// round-off check of the restart).
    stopped: bool,
}

impl CgStopping {
    /// The rule for laws `laws` with reference `reference`.
    pub(super) fn new<const D: usize>(
        options: &SolveOptions,
        laws: &[Mat<D>],
        reference: &Mat<D>,
    ) -> CgStopping {
        let lambda_min = if options.stopping == Stopping::Energy {
            spectral_floor(laws, reference)
        } else {
            0.0
        };
        CgStopping {
            tolerance: options.tolerance,
            lambda_min,
            monitor: None,
            stopped: false,
        }
    }

    /// At a restart, from the iterate's true figures: its energy and flux energy (see
    /// [`EnergyMonitor::accept`]) and its equilibrium `error`. True when the iterate is
    /// the answer: the energy bound had stopped CG and the round-off check passes, or,
    /// under the equilibrium rule, `error` is below the tolerance. A false answer is
    /// followed by the loop's own give-up check and then [`CgStopping::start`].
    pub(super) fn at_restart(&mut self, energy: f64, flux_energy: f64, error: f64) -> bool {
        if std::mem::take(&mut self.stopped) {
            let m = self.monitor.as_mut().expect("stopped by the monitor");
            if m.accept(energy, flux_energy) {
                return true;
            }
        }
        self.lambda_min <= 0.0 && error < self.tolerance
    }

    /// Starts a CG sweep from the restarted iterate (energy, flux energy, preconditioned
    /// residual norm `rr`): under the energy rule a fresh bound; true when it already
    /// holds and the round-off check passes.
    pub(super) fn start(&mut self, energy: f64, flux_energy: f64, rr: f64) -> bool {
        if self.lambda_min <= 0.0 {
            return false;
        }
        let m = self
            .monitor
            .insert(EnergyMonitor::new(self.tolerance, self.lambda_min, energy));
        m.converged_at_start(rr) && m.accept(energy, flux_energy)
    }

    /// After the CG step `alpha` with residual norms `rr` (before) and `rr_next` (after)
    /// and the loop's equilibrium `error`: true when CG should restart to confirm its
    /// iterate.
    pub(super) fn after_step(&mut self, alpha: f64, rr: f64, rr_next: f64, error: f64) -> bool {
        match self.monitor.as_mut() {
            Some(m) => {
                self.stopped = m.step(alpha, rr, rr_next);
                self.stopped
            }
            None => error < self.tolerance,
        }
    }

    /// The bound of the relative energy error of the current iterate (energy rule).
    pub(super) fn energy_error(&self) -> Option<f64> {
        self.monitor.as_ref().map(EnergyMonitor::relative_error)
    }
}

/// The smallest eigenvalue of the laws relative to the reference `r` (symmetric
/// positive definite): min over `laws` of lambda_min(R^-1/2 L R^-1/2), >= 0.
fn spectral_floor<const D: usize>(laws: &[Mat<D>], r: &Mat<D>) -> f64 {
    let eig = nalgebra::SymmetricEigen::new(to_dmatrix(r));
    let mut half = nalgebra::DMatrix::<f64>::zeros(D, D);
    for k in 0..D {
        let v = eig.eigenvectors.column(k);
        half += (v * v.transpose()) / eig.eigenvalues[k].sqrt();
    }
    laws.iter()
        .map(|l| {
            let m = &half * to_dmatrix(l) * &half;
            nalgebra::SymmetricEigen::new(m).eigenvalues.min()
        })
        .fold(f64::INFINITY, f64::min)
        .max(0.0)
}

/// A grid size as "nx x ny[ x nz]".
fn dims_text(shape: &[usize]) -> String {
    let dims: Vec<String> = shape.iter().map(|n| n.to_string()).collect();
    dims.join(" x ")
}

/// The name of one load's solve in a progress report: the scheme, the grid and the unit
/// load's component (or the load vector).
pub(crate) fn load_label(scheme: &str, shape: &[usize], load: &[f64]) -> String {
    let component = match load.iter().filter(|v| **v != 0.0).count() {
        1 => format!(
            "load {}",
            load.iter().position(|v| *v != 0.0).unwrap_or(0) + 1
        ),
        _ => format!("load {load:?}"),
    };
    format!("{scheme} on {} voxels, {component}", dims_text(shape))
}

/// A solver for one grid size and scheme: plans and buffers are made once and reused by
/// every load and every map of that size (whatever the cell periods of the map).
pub struct Solver<const D: usize, const S: usize = 2> {
    grid: Grid<D, S>,
    scheme: Scheme,
}

impl<const D: usize> Solver<D, 2> {
    /// Plans the transforms and allocates the buffers of `scheme` on an `n` x `n` grid.
    pub fn new(n: usize, scheme: Scheme) -> Result<Solver<D>> {
        let (fields, store) = Self::buffers(scheme);
        Ok(Solver {
            grid: Grid::new(n, fields, store)?,
            scheme,
        })
    }

    /// As [`Solver::new`] on an `nx` x `ny` grid (nx pixels along x, ny along y).
    pub fn rectangular(nx: usize, ny: usize, scheme: Scheme) -> Result<Solver<D>> {
        Self::with_shape([nx, ny], scheme)
    }

    /// Grid size (nx, ny).
    pub fn shape(&self) -> (usize, usize) {
        (self.grid.nx, self.grid.ny)
    }
}

impl<const D: usize, const S: usize> Solver<D, S> {
    /// Plans the transforms and allocates the buffers of `scheme` on a grid of `shape`
    /// points (nx, ny[, nz]), each >= 8, for the law of `D` components on `S` axes.
    pub fn with_shape(shape: [usize; S], scheme: Scheme) -> Result<Solver<D, S>> {
        law_kind::<D, S>()?;
        let (fields, store) = Self::buffers(scheme);
        Ok(Solver {
            grid: Grid::with_shape(shape, fields, store)?,
            scheme,
        })
    }

    /// State fields per point and whether the scheme keeps a spectral store.
    fn buffers(scheme: Scheme) -> (usize, bool) {
        match scheme {
            Scheme::Basic => (1, false),
            Scheme::EyreMilton => (1, true),
            Scheme::Cg => (3, true),
        }
    }

    /// Grid size along each axis.
    pub fn dims(&self) -> [usize; S] {
        self.grid.shape
    }

    /// The scheme the buffers were made for.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// Solves for the macroscopic gradient or Mandel strain `load` (not all zero) on the
    /// cell of `map` (its grid size and periods).
    pub fn solve(
        &mut self,
        map: &PixelMap<D, S>,
        load: [f64; D],
        options: &SolveOptions,
    ) -> Result<LoadSolution<D>> {
        if map.shape != self.grid.shape {
            return Err(Error::invalid(format!(
                "fft: pixel map of {} pixels given to a solver of {}",
                dims_text(&map.shape),
                dims_text(&self.grid.shape)
            )));
        }
        if options.scheme != self.scheme {
            return Err(Error::invalid("fft: solver built for another scheme"));
        }
        check_solve_input(options, &load)?;
        for p in &map.phases {
            p.validate_law::<D, S>()?;
        }
        self.grid.set_periods(map.periods);
        let reference = reference_medium(self.scheme, &map.phases);
        let solution = match self.scheme {
            Scheme::Basic => self.basic(map, load, &reference, options),
            Scheme::EyreMilton => self.eyre_milton(map, load, &reference, options),
            Scheme::Cg => self.conjugate_gradient(map, load, &reference, options),
        }?;
        if !solution.mean.iter().all(|v| v.is_finite()) {
            return Err(Error::numerical("fft: non-finite mean flux or stress"));
        }
        Ok(solution)
    }

    fn scheme_name(&self) -> String {
        match self.scheme {
            Scheme::Basic => "fft basic scheme",
            Scheme::EyreMilton => "fft eyre-milton scheme",
            Scheme::Cg => "fft conjugate gradient",
        }
        .to_string()
    }

    fn not_converged(&self, iterations: usize, residual: f64, options: &SolveOptions) -> Error {
        if !residual.is_finite() {
            return Error::numerical(format!(
                "{} diverged (non-finite residual after {iterations} iterations)",
                self.scheme_name()
            ));
        }
        Error::NotConverged {
            solver: self.scheme_name(),
            iterations,
            residual,
            tolerance: options.tolerance,
        }
    }

    /// Moulinec-Suquet: e <- e - Gamma0 * (C e), mean kept at E.
    fn basic(
        &mut self,
        map: &PixelMap<D, S>,
        load: [f64; D],
        reference: &Iso,
        options: &SolveOptions,
    ) -> Result<LoadSolution<D>> {
        let (label_shape, label_scheme) = (self.dims(), self.scheme_name());
        let g = &mut self.grid;
        let (nx, lines) = (g.nx, g.lines);
        // e = E everywhere.
        for y in 0..lines {
            for (c, v) in load.iter().enumerate() {
                g.state[(y * D + c) * nx..][..nx].fill(*v);
            }
        }
        let scale = 1.0 / (nx * lines) as f64;
        let ids = &map.ids;
        let laws = &map.tensors;
        let mut progress = super::progress::Progress::new(
            || load_label(&label_scheme, &label_shape, &load),
            options.tolerance,
        );
        let mut history = Vec::with_capacity(options.max_iterations.min(1 << 16));
        for iteration in 1..=options.max_iterations {
            g.forward_rows(|y0, rows, state, out| {
                apply_laws(ids, laws, nx, y0, rows, state, out, |state, r, x| {
                    std::array::from_fn(|c| state[(r * D + c) * nx + x])
                });
                [0.0; SUMS]
            });
            let sums = g.columns(true, |f, v, _store, sums| {
                minus_gamma_step(&f, reference, scale, v, sums)
            });
            let mut mean = [0.0; D];
            mean.copy_from_slice(&sums[1..1 + D]);
            let error = sums[0].sqrt() / (norm(&mean) / scale);
            history.push(error);
            progress.step(iteration, error);
            if error < options.tolerance {
                return Ok(equilibrated(mean, iteration, history));
            }
            if !error.is_finite() || iteration == options.max_iterations {
                return Err(self.not_converged(iteration, error, options));
            }
            g.inverse_rows(|_y0, _rows, state, delta| {
                for (s, d) in state.iter_mut().zip(delta) {
                    *s += d;
                }
                [0.0; SUMS]
            });
        }
        unreachable!("the loop returns at max_iterations")
    }

    /// Eyre-Milton in the variable w = s + C0 e: v = Y w with
    /// Y = (C - C0)(C + C0)^-1 pointwise, then w^(xi) = v^ - 2 C0 Gamma0 v^ (xi != 0) and
    /// w^(0) = v^(0) + 2 C0 E. The store keeps w^ of the current iterate, so that
    /// s^ = (w^ + v^) / 2 and C0 e^ = (w^ - v^) / 2 give both errors without extra
    /// transforms.
    fn eyre_milton(
        &mut self,
        map: &PixelMap<D, S>,
        load: [f64; D],
        reference: &Iso,
        options: &SolveOptions,
    ) -> Result<LoadSolution<D>> {
        let (label_shape, label_scheme) = (self.dims(), self.scheme_name());
        let c0 = reference.law::<D, S>();
        let c0_inv = inverse_iso::<D, S>(reference).law::<D, S>();
        let c0m = to_dmatrix(&c0);
        let mut cayley: Vec<Mat<D>> = Vec::with_capacity(map.tensors.len());
        let mut plus: Vec<Mat<D>> = Vec::with_capacity(map.tensors.len());
        for t in &map.tensors {
            let c = to_dmatrix(t);
            let sum = &c + &c0m;
            let inv = sum
                .clone()
                .try_inverse()
                .ok_or_else(|| Error::numerical("fft: singular C + C0"))?;
            cayley.push(from_dmatrix(&((&c - &c0m) * inv)));
            plus.push(from_dmatrix(&sum));
        }
        let c0_load = mat_vec(&c0, &load);
        let g = &mut self.grid;
        let (nx, lines) = (g.nx, g.lines);
        let scale = 1.0 / (nx * lines) as f64;
        let ids = &map.ids;
        // w^0 = (C + C0) E, transformed once into the store.
        g.forward_rows(|y0, rows, state, out| {
            for r in 0..rows {
                let row_ids = &ids[(y0 + r) * nx..][..nx];
                for (x, &id) in row_ids.iter().enumerate() {
                    let w = mat_vec(&plus[id as usize], &load);
                    for (c, v) in w.iter().enumerate() {
                        out[(r * D + c) * nx + x] = *v;
                        state[(r * D + c) * nx + x] = *v;
                    }
                }
            }
            [0.0; SUMS]
        });
        g.columns(false, |_, v, store, _| store.copy_from_slice(&v[..]));
        let mut progress = super::progress::Progress::new(
            || load_label(&label_scheme, &label_shape, &load),
            options.tolerance,
        );
        let mut history = Vec::with_capacity(options.max_iterations.min(1 << 16));
        let load_norm = norm(&load);
        for iteration in 1..=options.max_iterations {
            g.forward_rows(|y0, rows, state, out| {
                apply_laws(ids, &cayley, nx, y0, rows, state, out, |state, r, x| {
                    std::array::from_fn(|c| state[(r * D + c) * nx + x])
                });
                [0.0; SUMS]
            });
            let sums = g.columns(true, |f, v, store, sums| {
                let w = f.weight;
                let mut stress = [Complex64::new(0.0, 0.0); D];
                let mut c0e = [Complex64::new(0.0, 0.0); D];
                for c in 0..D {
                    stress[c] = (store[c] + v[c]) * 0.5;
                    c0e[c] = (store[c] - v[c]) * 0.5;
                }
                let strain = cmat_vec(&c0_inv, &c0e);
                sums[0] += w * divergence2::<D, S>(&f, &stress);
                sums[1] += w * incompatibility2::<D, S>(&f, &strain);
                if f.mean {
                    for c in 0..D {
                        sums[2 + c] = stress[c].re * scale;
                        let next = v[c] + c0_load[c] * (2.0 / scale);
                        store[c] = next;
                        v[c] = next * scale;
                    }
                } else {
                    let gv = gamma(&f, reference, v);
                    let c0gv = cmat_vec(&c0, &gv);
                    for c in 0..D {
                        let next = v[c] - c0gv[c] * 2.0;
                        store[c] = next;
                        v[c] = next * scale;
                    }
                }
            });
            let mut mean = [0.0; D];
            mean.copy_from_slice(&sums[2..2 + D]);
            let equilibrium = sums[0].sqrt() / (norm(&mean) / scale);
            let compatibility = sums[1].sqrt() / (load_norm / scale);
            let error = equilibrium.max(compatibility);
            history.push(error);
            progress.step(iteration, error);
            if error < options.tolerance {
                return Ok(LoadSolution {
                    mean,
                    iterations: iteration,
                    equilibrium,
                    compatibility: Some(compatibility),
                    history,
                    energy_error: None,
                });
            }
            if !error.is_finite() || iteration == options.max_iterations {
                return Err(self.not_converged(iteration, error, options));
            }
            g.inverse_rows(|_y0, _rows, state, w| {
                state.copy_from_slice(w);
                [0.0; SUMS]
            });
        }
        unreachable!("the loop returns at max_iterations")
    }

    /// Conjugate gradient on Gamma0 * (C x) = -Gamma0 * (C E) over compatible zero-mean
    /// x, in the inner product <a, b> = sum a . C0 b. The state holds x, r, p per pixel;
    /// the store holds the stress spectrum s^ = (C (E + x))^, updated with each step, so
    /// the equilibrium error is that of the current iterate. At convergence (and at
    /// start) s is recomputed from x (a restart): the answer's residual is the true one.
    fn conjugate_gradient(
        &mut self,
        map: &PixelMap<D, S>,
        load: [f64; D],
        reference: &Iso,
        options: &SolveOptions,
    ) -> Result<LoadSolution<D>> {
        let (label_shape, label_scheme) = (self.dims(), self.scheme_name());
        let c0 = reference.law::<D, S>();
        let g = &mut self.grid;
        let (nx, lines) = (g.nx, g.lines);
        let scale = 1.0 / (nx * lines) as f64;
        let ids = &map.ids;
        let laws = &map.tensors;
        const F: usize = 3;
        let at = move |r: usize, f: usize, c: usize, x: usize| ((r * F + f) * D + c) * nx + x;
        g.state.fill(0.0);
        let mut progress = super::progress::Progress::new(
            || load_label(&label_scheme, &label_shape, &load),
            options.tolerance,
        );
        let mut history = Vec::with_capacity(options.max_iterations.min(1 << 16));
        let mut iteration = 0;
        // <r, C0 r> of one pixel, added term by term.
        let add_c0_norm = |res: &[f64; D], rr: &mut f64| {
            let c0r = mat_vec(&c0, res);
            for c in 0..D {
                *rr += res[c] * c0r[c];
            }
        };
        // Without a positive spectral floor (a zero law) the equilibrium rule stands and
        // the answer carries no energy bound.
        let mut stopping = CgStopping::new(options, laws, &c0);
        loop {
            // Restart: s = C (E + x); r = -Gamma0 s; p = r.
            iteration += 1;
            let forward = g.forward_rows(|y0, rows, state, out| {
                let mut sums = [0.0; SUMS];
                sums[0] = apply_laws(ids, laws, nx, y0, rows, state, out, |state, r, x| {
                    std::array::from_fn(|c| load[c] + state[at(r, 0, c, x)])
                });
                sums
            });
            let energy = forward[0];
            let sums = g.columns(true, |f, v, store, sums| {
                store.copy_from_slice(&v[..]);
                minus_gamma_step(&f, reference, scale, v, sums)
            });
            let (mean, error) = mean_and_error::<D>(&sums, scale);
            history.push(error);
            progress.step(iteration, error);
            let flux_energy = dot(&mean, &load) / scale;
            let answer = |stopping: &CgStopping, history| LoadSolution {
                energy_error: stopping.energy_error(),
                ..equilibrated(mean, iteration, history)
            };
            if stopping.at_restart(energy, flux_energy, error) {
                return Ok(answer(&stopping, history));
            }
            if !error.is_finite() || iteration >= options.max_iterations {
                return Err(self.not_converged(iteration, error, options));
            }
            let mut rr = cg_restart_rows(g, add_c0_norm);
            if stopping.start(energy, flux_energy, rr) {
                return Ok(answer(&stopping, history));
            }
            let mut beta = 0.0;
            loop {
                iteration += 1;
                // p = r + beta p; q-input = C p; <p, C p>.
                let pcp = cg_direction_rows(g, ids, laws, beta);
                if !(pcp.is_finite() && pcp > 0.0) {
                    return Err(Error::numerical(format!(
                        "{}: non-positive curvature <p, C p> = {pcp:e}",
                        self.scheme_name()
                    )));
                }
                let alpha = rr / pcp;
                let sums = g.columns(true, |f, v, store, sums| {
                    let w = f.weight;
                    for c in 0..D {
                        store[c] += v[c] * alpha;
                    }
                    sums[0] += w * divergence2::<D, S>(&f, store);
                    if f.mean {
                        for c in 0..D {
                            sums[1 + c] = store[c].re * scale;
                            v[c] = Complex64::new(0.0, 0.0);
                        }
                    } else {
                        let q = gamma(&f, reference, v);
                        for c in 0..D {
                            v[c] = q[c] * scale;
                        }
                    }
                });
                // The mean is taken at the restart that follows convergence.
                let (_, error) = mean_and_error::<D>(&sums, scale);
                history.push(error);
                progress.step(iteration, error);
                // x += alpha p; r -= alpha q; <r, C0 r>.
                let rr_next = cg_update_rows(g, alpha, add_c0_norm);
                if !error.is_finite() || !rr_next.is_finite() {
                    return Err(self.not_converged(iteration, f64::NAN, options));
                }
                if stopping.after_step(alpha, rr, rr_next, error) {
                    break;
                }
                if iteration >= options.max_iterations {
                    return Err(self.not_converged(iteration, error, options));
                }
                beta = rr_next / rr;
                rr = rr_next;
            }
        }
    }
}

/// The pixel fields of one solved load, each `(ny, nx, D)` row-major (y the slow index):
/// the gradient (K/m per unit load) or Mandel strain, and the flux lambda grad T
/// (W/m^2, the solver's sign: its mean is the mean of [`LoadSolution`]) or Mandel stress
/// (Pa).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadField {
    pub gradient: Vec<f64>,
    pub flux: Vec<f64>,
}

impl<const D: usize, const S: usize> Solver<D, S> {
    /// As [`Solver::solve`], with the pixel fields of the returned iterate
    /// ([`Solver::field`]).
    pub fn solve_with_field(
        &mut self,
        map: &PixelMap<D, S>,
        load: [f64; D],
        options: &SolveOptions,
    ) -> Result<(LoadSolution<D>, LoadField)> {
        let solution = self.solve(map, load, options)?;
        Ok((solution, self.field(map, load)?))
    }

    /// The pixel fields of the iterate the last [`Solver::solve`] of `load` on `map`
    /// returned, read from the scheme's state:
    /// - basic: the state is the gradient e itself (mean E to round-off);
    /// - CG: the state holds the zero-mean fluctuation x, e = E + x;
    /// - Eyre-Milton: the state is w = s + C0 e with s = C e, so e = (C + C0)^-1 w. The
    ///   iterate is only approximately compatible, and its mean is off E by
    ///   C0^-1 (v_prev - v)^(0) / 2 (v = (C - C0)(C + C0)^-1 w; a convergence error that
    ///   vanishes with the tolerance): the returned gradient is shifted by the uniform
    ///   E - mean(e), so that its mean is E exactly.
    ///
    /// The flux is C e of the iterate before that shift, so that its mean is the mean
    /// flux or stress of the solution (to the round-off of the pixel sum).
    pub fn field(&self, map: &PixelMap<D, S>, load: [f64; D]) -> Result<LoadField> {
        let g = &self.grid;
        let (nx, lines) = (g.nx, g.lines);
        let pixels = nx * lines;
        let mut gradient = vec![0.0; pixels * D];
        let mut flux = vec![0.0; pixels * D];
        // (C + C0)^-1 per law (Eyre-Milton only).
        let inverse_plus: Vec<Mat<D>> = if self.scheme == Scheme::EyreMilton {
            let c0 = to_dmatrix(&reference_medium(self.scheme, &map.phases).law::<D, S>());
            map.tensors
                .iter()
                .map(|t| {
                    (to_dmatrix(t) + &c0)
                        .try_inverse()
                        .map(|m| from_dmatrix(&m))
                        .ok_or_else(|| Error::numerical("fft: singular C + C0"))
                })
                .collect::<Result<_>>()?
        } else {
            Vec::new()
        };
        for y in 0..lines {
            for x in 0..nx {
                let id = map.ids[y * nx + x] as usize;
                let state = |c: usize| match self.scheme {
                    Scheme::Basic | Scheme::EyreMilton => g.state[(y * D + c) * nx + x],
                    Scheme::Cg => load[c] + g.state[((y * 3) * D + c) * nx + x],
                };
                let mut e: [f64; D] = std::array::from_fn(state);
                if self.scheme == Scheme::EyreMilton {
                    e = mat_vec(&inverse_plus[id], &e);
                }
                let s = mat_vec(&map.tensors[id], &e);
                let at = (y * nx + x) * D;
                gradient[at..at + D].copy_from_slice(&e);
                flux[at..at + D].copy_from_slice(&s);
            }
        }
        if self.scheme == Scheme::EyreMilton {
            let mut mean = [0.0; D];
            for (k, v) in gradient.iter().enumerate() {
                mean[k % D] += v;
            }
            for (k, v) in gradient.iter_mut().enumerate() {
                *v += load[k % D] - mean[k % D] / pixels as f64;
            }
        }
        Ok(LoadField { gradient, flux })
    }
}

/// Effective tensor columns: `mean` of the solution of each unit load `loads[j]`
/// (conductivity W/(m K); Mandel stiffness Pa), with the worst residual and the total
/// iterations.
#[derive(Debug, Clone)]
pub struct TensorSolution<const D: usize> {
    /// `tensor[i][j]`: component i of the mean flux or stress for unit load j.
    pub tensor: [[f64; D]; D],
    pub iterations: usize,
    pub residual: f64,
    pub solutions: Vec<LoadSolution<D>>,
}

/// Refuses a tolerance that is not finite and positive, zero iterations, and a
/// macroscopic load that is not finite or is all zero (the checks every solver's
/// `solve` starts with).
pub(super) fn check_solve_input<const D: usize>(
    options: &SolveOptions,
    load: &[f64; D],
) -> Result<()> {
    if !(options.tolerance.is_finite() && options.tolerance > 0.0) {
        return Err(Error::invalid(format!(
            "fft tolerance must be finite and > 0, got {}",
            options.tolerance
        )));
    }
    if options.max_iterations == 0 {
        return Err(Error::invalid("fft max_iterations must be > 0"));
    }
    if !load.iter().all(|v| v.is_finite()) || load.iter().all(|v| *v == 0.0) {
        return Err(Error::invalid(
            "fft: the macroscopic load must be finite and non-zero",
        ));
    }
    Ok(())
}

/// Solves the `D` unit loads with `solve`, which also returns the fluctuation it
/// converged to, and assembles the effective tensor from the means of the law's output
/// (column j: load j's). Returns the fluctuations too, for [`pixel_cross_energies`]: the
/// mean output of one iterate is off by the energy norm of its error (times that of the
/// load), while the energies of two iterates are off by the product of their two errors,
/// so a CG tensor is taken from those.
pub(super) fn tensor_of_unit_loads<const D: usize>(
    mut solve: impl FnMut([f64; D]) -> Result<(LoadSolution<D>, Vec<f64>)>,
) -> Result<(TensorSolution<D>, Vec<Vec<f64>>)> {
    let mut tensor = [[0.0; D]; D];
    let mut solutions = Vec::with_capacity(D);
    let mut iterates = Vec::with_capacity(D);
    for j in 0..D {
        let mut load = [0.0; D];
        load[j] = 1.0;
        let (s, x) = solve(load)?;
        for (i, row) in tensor.iter_mut().enumerate() {
            row[j] = s.mean[i];
        }
        solutions.push(s);
        iterates.push(x);
    }
    Ok((
        TensorSolution {
            tensor,
            iterations: solutions.iter().map(|s| s.iterations).sum(),
            residual: solutions.iter().map(|s| s.residual()).fold(0.0, f64::max),
            solutions,
        },
        iterates,
    ))
}

/// The CG fluctuation x (field 0 of the CG state, `[y][component][x]`) of a grid.
pub(super) fn cg_iterate<const D: usize, const S: usize>(g: &Grid<D, S>) -> Vec<f64> {
    let (nx, lines) = (g.nx, g.lines);
    let mut x = Vec::with_capacity(nx * lines * D);
    for y in 0..lines {
        for c in 0..D {
            let at = cg_at::<D>(nx, y, 0, c, 0);
            x.extend_from_slice(&g.state[at..at + nx]);
        }
    }
    x
}

/// The two-iterate effective tensor of unit-load fluctuations `iterates` (each
/// `[y][component][x]`) on pixels with laws `ids`, `laws`:
/// T_ij = mean over pixels of (e_i + x_i) . L (e_j + x_j), symmetric by construction. For
/// CG iterates x_i, x_j with errors d_i, d_j in the energy norm of the discrete problem,
/// Galerkin orthogonality leaves T_ij off the discrete tensor by a(d_i, d_j), at most
/// |d_i| |d_j|: the square of the single-iterate error of the mean output.
pub(super) fn pixel_cross_energies<const D: usize>(
    ids: &[u32],
    laws: &[Mat<D>],
    nx: usize,
    iterates: &[Vec<f64>],
) -> Mat<D> {
    assert_eq!(iterates.len(), D, "one iterate per unit load");
    let pixels = ids.len();
    let rows: Vec<Mat<D>> = (0..pixels / nx)
        .into_par_iter()
        .map(|y| {
            let mut t = [[0.0; D]; D];
            for x in 0..nx {
                let l = &laws[ids[y * nx + x] as usize];
                let fields: [[f64; D]; D] = std::array::from_fn(|j| {
                    std::array::from_fn(|c| {
                        f64::from(u8::from(c == j)) + iterates[j][(y * D + c) * nx + x]
                    })
                });
                for (j, ej) in fields.iter().enumerate() {
                    let s = mat_vec(l, ej);
                    for (i, ei) in fields.iter().enumerate().take(j + 1) {
                        t[i][j] += dot(ei, &s);
                    }
                }
            }
            t
        })
        .collect();
    symmetric_mean(&rows, pixels)
}

/// The mean over `count` points of the upper triangles summed in `parts` (in order),
/// mirrored into a symmetric matrix.
pub(super) fn symmetric_mean<const D: usize>(parts: &[Mat<D>], count: usize) -> Mat<D> {
    let mut t = [[0.0; D]; D];
    for part in parts {
        for (row, part_row) in t.iter_mut().zip(part) {
            for (v, p) in row.iter_mut().zip(part_row) {
                *v += p;
            }
        }
    }
    let upper = t;
    std::array::from_fn(|i| std::array::from_fn(|j| upper[i.min(j)][i.max(j)] / count as f64))
}

impl<const D: usize> TensorSolution<D> {
    /// The largest energy-error estimate of the loads (energy stopping rule), if any.
    pub fn energy_error(&self) -> Option<f64> {
        self.solutions
            .iter()
            .filter_map(|s| s.energy_error)
            .reduce(f64::max)
    }
}

impl<const D: usize, const S: usize> Solver<D, S> {
    /// Solves the `D` unit loads and assembles the full effective tensor (with CG the
    /// two-iterate tensor, see [`pixel_cross_energies`]; else the mean flux or stress).
    pub fn effective_tensor(
        &mut self,
        map: &PixelMap<D, S>,
        options: &SolveOptions,
    ) -> Result<TensorSolution<D>> {
        Ok(self.effective_tensor_keeping(map, options, None)?.0)
    }

    /// As [`Solver::effective_tensor`], also returning the pixel fields
    /// ([`Solver::field`]) of the unit load `keep` (component index), if given.
    pub fn effective_tensor_keeping(
        &mut self,
        map: &PixelMap<D, S>,
        options: &SolveOptions,
        keep: Option<usize>,
    ) -> Result<(TensorSolution<D>, Option<LoadField>)> {
        let mut kept = None;
        let cg = self.scheme == Scheme::Cg;
        let (mut solution, iterates) = tensor_of_unit_loads(|load| {
            let s = self.solve(map, load, options)?;
            let j = load.iter().position(|v| *v == 1.0);
            if keep.is_some() && keep == j {
                kept = Some(self.field(map, load)?);
            }
            let x = if cg {
                cg_iterate(&self.grid)
            } else {
                Vec::new()
            };
            Ok((s, x))
        })?;
        // CG's iterates are compatible and its answers minimize the energy: the
        // two-iterate tensor. Eyre-Milton's and the basic scheme's are neither.
        if cg {
            solution.tensor = pixel_cross_energies(&map.ids, &map.tensors, map.shape[0], &iterates);
        }
        Ok((solution, kept))
    }
}

/// Mandel stiffness to Voigt with engineering shear strain: C_v = D C_m D,
/// D = diag(1, 1, 1/sqrt 2).
pub fn mandel_to_voigt(c: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let d = [1.0, 1.0, INV_SQRT2];
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = d[i] * c[i][j] * d[j];
        }
    }
    out
}
