//! Statistics of small samples: the mean, the sample standard deviation and the 95 %
//! Student-t confidence interval of the mean (ensembles over seeds).

use serde::{Deserialize, Serialize};

/// Mean, sample standard deviation and 95 % confidence half-width of n values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ensemble {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1 in the denominator); `None` for n = 1.
    pub sd: Option<f64>,
    /// t_{0.975, n-1} sd / sqrt(n): the interval mean +- this holds the true mean with
    /// 95 % confidence for normal scatter; `None` for n = 1.
    pub half_width: Option<f64>,
}

/// Two-sided 95 % quantiles t_{0.975, df} of Student's t for df = 1 ... 30.
const T_975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

/// The 0.975 quantile of Student's t with `df` >= 1 degrees of freedom: the table for
/// df <= 30, beyond it the Cornish-Fisher expansion z + (z^3 + z) / (4 df) +
/// (5 z^5 + 16 z^3 + 3 z) / (96 df^2) around z = 1.959964 (error below 1e-4 there).
pub fn student_t_975(df: usize) -> f64 {
    assert!(df >= 1, "Student t needs at least one degree of freedom");
    if df <= T_975.len() {
        return T_975[df - 1];
    }
    let z: f64 = 1.959_964;
    let n = df as f64;
    z + (z.powi(3) + z) / (4.0 * n)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
}

impl Ensemble {
    /// The ensemble of `values` (`None` when empty).
    pub fn of(values: &[f64]) -> Option<Ensemble> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Some(Ensemble {
                n,
                mean,
                sd: None,
                half_width: None,
            });
        }
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let sd = var.sqrt();
        Some(Ensemble {
            n,
            mean,
            sd: Some(sd),
            half_width: Some(student_t_975(n - 1) * sd / (n as f64).sqrt()),
        })
    }
}
