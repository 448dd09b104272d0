//! The 1D transient series solution of case A (paper eq. 11): a slab 0 < y < L at the
//! uniform initial temperature T0, with T(0) = T1 and T(L) = T2 imposed from t = 0,
//! diffusivity alpha:
//!
//! T(y, t) = T1 + (T2 - T1) y / L + sum_{n >= 1} b_n sin(n pi y / L) exp(-alpha n^2 pi^2 t / L^2),
//! b_n = 2 / (n pi) [(T0 - T1) - (-1)^n (T0 - T2)]   (paper: T0 = T1, b_n = 2 (T2 - T1) (-1)^n / (n pi)).
//!
//! The series is truncated when the bound on its tail, B / (pi (N + 1)) exp(-a (N + 1)^2)
//! / (1 - exp(-a (2N + 3))) with B = 2 (|T0 - T1| + |T0 - T2|) and a = alpha pi^2 t / L^2,
//! is below the requested accuracy; this holds for every t > 0.

use crate::core::error::{require_positive, Error, Result};

/// The 1D problem of case A.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlabProblem {
    /// Thickness L of the slab (m).
    pub length: f64,
    /// Diffusivity alpha = lambda / (rho c_p) (m^2/s).
    pub diffusivity: f64,
    /// Imposed temperature at y = 0 (deg C).
    pub t_bottom: f64,
    /// Imposed temperature at y = L (deg C).
    pub t_top: f64,
    /// Uniform initial temperature (deg C).
    pub t_initial: f64,
}

/// Default accuracy of [`SlabProblem::temperature`]: 1e-10 deg C.
pub const SERIES_ACCURACY: f64 = 1e-10;

impl SlabProblem {
    /// Checks L > 0 and alpha > 0.
    pub fn validate(&self) -> Result<()> {
        require_positive("slab length", self.length)?;
        require_positive("diffusivity", self.diffusivity)?;
        if !(self.t_bottom.is_finite() && self.t_top.is_finite() && self.t_initial.is_finite()) {
            return Err(Error::invalid("slab temperatures must be finite"));
        }
        Ok(())
    }

    /// Terms needed so that the truncation error is below `accuracy` at time t > 0.
    pub fn terms_for(&self, t: f64, accuracy: f64) -> usize {
        let dt = (self.t_initial - self.t_bottom).abs() + (self.t_initial - self.t_top).abs();
        let a = self.diffusivity * std::f64::consts::PI.powi(2) * t / self.length.powi(2);
        let mut n = 1usize;
        loop {
            let m = (n + 1) as f64;
            let tail = 2.0 * dt / (std::f64::consts::PI * m) * (-a * m * m).exp()
                / (1.0 - (-a * (2.0 * m + 1.0)).exp());
            if tail < accuracy || n > 10_000_000 {
                return n;
            }
            n += 1;
        }
    }

    /// Temperature at height y (0 <= y <= L) and time t >= 0, within `accuracy` for t > 0
    /// (at t = 0: T0 inside, T1 and T2 on the boundaries).
    pub fn temperature_with(&self, y: f64, t: f64, accuracy: f64) -> f64 {
        let (t0, t1, t2, l) = (self.t_initial, self.t_bottom, self.t_top, self.length);
        if t <= 0.0 {
            return if y <= 0.0 {
                t1
            } else if y >= l {
                t2
            } else {
                t0
            };
        }
        let terms = self.terms_for(t, accuracy);
        let a = self.diffusivity * std::f64::consts::PI.powi(2) * t / (l * l);
        let mut sum = 0.0;
        for n in 1..=terms {
            let nf = n as f64;
            let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
            let b = ((t0 - t1) - sign * (t0 - t2)) / nf;
            sum += b * (nf * std::f64::consts::PI * y / l).sin() * (-a * nf * nf).exp();
        }
        t1 + (t2 - t1) * y / l + 2.0 / std::f64::consts::PI * sum
    }

    /// [`Self::temperature_with`] at [`SERIES_ACCURACY`].
    pub fn temperature(&self, y: f64, t: f64) -> f64 {
        self.temperature_with(y, t, SERIES_ACCURACY)
    }

    /// The steady (linear) profile.
    pub fn steady(&self, y: f64) -> f64 {
        self.t_bottom + (self.t_top - self.t_bottom) * y / self.length
    }
}
