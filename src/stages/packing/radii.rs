//! Seeded, machine-independent random numbers and the truncated-Gaussian radii.
//!
//! Every number on the random path is produced with IEEE-754 `+ - * /` and `sqrt` only
//! (all correctly rounded), so that the same seed gives bit-identical radii and
//! positions on every platform: the logarithm needed by the Gaussian sampler is
//! computed here ([`ln_portable`]) instead of calling the platform's `libm`.

use rand_chacha::ChaCha20Rng;
use rand_core::{RngCore, SeedableRng};

pub use super::config::{MAX_CV, TRUNCATION_SIGMAS};

/// Standard deviation of the standard normal truncated to [-2, 2]:
/// sqrt(1 - 2 a phi(a) / (2 Phi(a) - 1)) at a = 2, with phi(2) = 0.053990966513188063
/// and 2 Phi(2) - 1 = 0.954499736103641583 (tabulated values, not computed at run time
/// so that no transcendental function enters the radii).
pub const TRUNCATED_STD_FACTOR: f64 = 0.879_625_661_034_239_8;

/// The crate's random generator: ChaCha20 seeded by `seed_from_u64` (a documented,
/// portable expansion of the 64-bit seed).
pub struct Rng(ChaCha20Rng);

impl Rng {
    /// A generator for `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(ChaCha20Rng::seed_from_u64(seed))
    }

    /// Uniform on [0, 1) with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// Uniform on (-1, 1).
    fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }

    /// A pair of independent standard normal samples by Marsaglia's polar method,
    /// with the portable logarithm.
    pub fn normal_pair(&mut self) -> (f64, f64) {
        loop {
            let u = self.symmetric();
            let v = self.symmetric();
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let factor = (-2.0 * ln_portable(s) / s).sqrt();
                return (u * factor, v * factor);
            }
        }
    }
}

/// Natural logarithm of a finite `x > 0` from `+ - * /` only (bit-identical on every
/// machine), accurate to a few ulp: x = m 2^e with m in [sqrt(1/2), sqrt(2)), then
/// ln x = e ln 2 + 2 atanh(t), t = (m - 1)/(m + 1), |t| < 0.1716, by its series.
pub fn ln_portable(x: f64) -> f64 {
    debug_assert!(x > 0.0 && x.is_finite());
    let mut bits = x.to_bits();
    let mut exponent: i64 = 0;
    if (bits >> 52) & 0x7ff == 0 {
        // Subnormal: scale by 2^54 first.
        bits = (x * 18_014_398_509_481_984.0).to_bits();
        exponent -= 54;
    }
    exponent += ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut mantissa = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if mantissa > std::f64::consts::SQRT_2 {
        mantissa *= 0.5;
        exponent += 1;
    }
    let t = (mantissa - 1.0) / (mantissa + 1.0);
    let t2 = t * t;
    // atanh(t) = t (1 + t^2/3 + t^4/5 + ...), t^2 < 0.0295: 14 terms reach 1e-22.
    let mut sum = 0.0;
    let mut k = 29.0;
    while k >= 1.0 {
        sum = 1.0 / k + t2 * sum;
        k -= 2.0;
    }
    exponent as f64 * std::f64::consts::LN_2 + 2.0 * t * sum
}

/// `n` relative radii from the Gaussian of mean 1 and parent standard deviation
/// `cv / TRUNCATED_STD_FACTOR`, truncated to mean +- 2 parent sigmas by rejection, so
/// that the truncated distribution has mean 1 and coefficient of variation `cv`.
/// Requires 0 <= cv <= [`MAX_CV`].
pub fn truncated_gaussian_radii(n: usize, cv: f64, rng: &mut Rng) -> Vec<f64> {
    let sigma = cv / TRUNCATED_STD_FACTOR;
    let mut radii = Vec::with_capacity(n);
    while radii.len() < n {
        let (z1, z2) = rng.normal_pair();
        for z in [z1, z2] {
            if radii.len() < n && z.abs() <= TRUNCATION_SIGMAS {
                radii.push(1.0 + sigma * z);
            }
        }
    }
    radii
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_log_matches_libm() {
        for &x in &[1e-300, 1e-10, 0.1, 0.5, 0.7, 1.0, 1.5, 2.0, 3.7, 1e5, 1e300] {
            let a = ln_portable(x);
            let b = f64::ln(x);
            assert!(
                (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0),
                "{x}: {a} {b}"
            );
        }
    }
}
