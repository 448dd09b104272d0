//! Analytical models of 3D isotropic composites of spheres in a matrix: the
//! Hashin-Shtrikman bounds (conductivity, bulk and shear moduli), Maxwell-Garnett, and
//! Mori-Tanaka for spheres.
//!
//! Moduli are 3D: bulk K = E / (3 (1 - 2 nu)) and shear G = E / (2 (1 + nu)) (Pa);
//! conductivities in W/(m K), or normalized by the matrix. The bounds are written in
//! Walpole's form, one formula for both bounds and any number of phases, with the
//! reference phase the stiffest (upper bound) or the softest (lower bound):
//!
//! - conductivity: k* = [sum_i f_i / (k_i + 2 k_0)]^-1 - 2 k_0;
//! - bulk: K* = [sum_i f_i / (K_i + 4 G_0 / 3)]^-1 - 4 G_0 / 3;
//! - shear: G* = [sum_i f_i / (G_i + z_0)]^-1 - z_0, z_0 = G_0 (9 K_0 + 8 G_0) / (6 (K_0 + 2 G_0))
//!
//! (Hashin and Shtrikman 1962, 1963; Walpole 1966). With the matrix as the reference the
//! same formulas are Maxwell-Garnett (conduction) and Mori-Tanaka for spheres
//! (elasticity; Benveniste 1987), which for a matrix stiffer or softer than every
//! inclusion coincide with one of the bounds.

use crate::core::error::{Error, Result};

/// Hashin-Shtrikman (Walpole form) conductivity for phase conductivities `k` and volume
/// fractions `f`, with reference conductivity `k_ref` (the largest for the upper bound,
/// the smallest for the lower): [sum f_i / (k_i + 2 k_ref)]^-1 - 2 k_ref.
pub fn hs_conductivity_3d(k: &[f64], f: &[f64], k_ref: f64) -> f64 {
    let s: f64 = k
        .iter()
        .zip(f)
        .map(|(ki, fi)| fi / (ki + 2.0 * k_ref))
        .sum();
    1.0 / s - 2.0 * k_ref
}

/// Maxwell-Garnett normalized conductivity of spheres of contrast c at fraction f:
/// 1 + 3 f beta / (1 - f beta), beta = (c - 1) / (c + 2); at c = inf the limit
/// (1 + 2 f) / (1 - f), at c = 0 (1 - f) / (1 + f / 2).
pub fn maxwell_garnett_3d(contrast: f64, fraction: f64) -> f64 {
    let f = fraction;
    let beta = if contrast == f64::INFINITY {
        1.0
    } else {
        (contrast - 1.0) / (contrast + 2.0)
    };
    1.0 + 3.0 * f * beta / (1.0 - f * beta)
}

/// Depolarization factor N_a along the axis of a prolate spheroid of aspect ratio
/// `aspect` = a >= 1 (axis over diameter): with the eccentricity e = sqrt(1 - 1/a^2),
/// N_a = (1 - e^2) / e^3 (atanh e - e) (Landau and Lifshitz, Electrodynamics of
/// Continuous Media, sec. 4), 1/3 for a sphere and -> 0 for a needle; the two transverse
/// factors are (1 - N_a) / 2. Below e = 1e-3 the series 1/3 - 2 e^2 / 15 (error O(e^4)).
pub fn prolate_depolarization(aspect: f64) -> f64 {
    let e2 = 1.0 - 1.0 / (aspect * aspect);
    let e = e2.max(0.0).sqrt();
    if e < 1e-3 {
        return 1.0 / 3.0 - 2.0 / 15.0 * e2;
    }
    (1.0 - e2) / (e2 * e) * (e.atanh() - e)
}

/// One family of spheroidal inclusions for [`maxwell_garnett_spheroids`]: its share of
/// the inclusion volume, its aspect ratio (>= 1) and its unit axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spheroid {
    pub share: f64,
    pub aspect: f64,
    pub axis: [f64; 3],
}

/// Maxwell-Garnett (the Mori-Tanaka estimate of conduction) of prolate spheroids of
/// contrast c at volume fraction f, the normalized 3 x 3 tensor K* / k_m. A spheroid of
/// depolarization factors N_a (axis) and N_t (across) in the matrix has the dilute
/// field concentration a(N) = 1 / (1 + N (c - 1)) and polarizability p(N) = (c - 1) a(N)
/// along each principal direction, so the tensors a = a_t I + (a_a - a_t) n n and
/// likewise p. With their volume averages <a>, <p> over the families (exact for these
/// second-order tensors: the orientation enters only through <n n>),
/// K* / k_m = I + f <p> [(1 - f) I + f <a>]^-1 (Benveniste 1987), symmetric since <p>
/// and <a> commute. Spheres (a = 1) give [`maxwell_garnett_3d`]; at c = inf,
/// a = 0 and p = 1 / N.
pub fn maxwell_garnett_spheroids(
    contrast: f64,
    fraction: f64,
    families: &[Spheroid],
) -> Result<[[f64; 3]; 3]> {
    let concentration = |n: f64| {
        if contrast == f64::INFINITY {
            (0.0, 1.0 / n)
        } else {
            let a = 1.0 / (1.0 + n * (contrast - 1.0));
            (a, (contrast - 1.0) * a)
        }
    };
    let total: f64 = families.iter().map(|s| s.share).sum();
    let mut mean_a = nalgebra::Matrix3::<f64>::zeros();
    let mut mean_p = nalgebra::Matrix3::<f64>::zeros();
    for s in families {
        let axial = prolate_depolarization(s.aspect);
        let (a_axis, p_axis) = concentration(axial);
        let (a_across, p_across) = concentration(0.5 * (1.0 - axial));
        let n = nalgebra::Vector3::from(s.axis);
        let nn = n * n.transpose();
        let w = s.share / total;
        mean_a += w * (a_across * nalgebra::Matrix3::identity() + (a_axis - a_across) * nn);
        mean_p += w * (p_across * nalgebra::Matrix3::identity() + (p_axis - p_across) * nn);
    }
    let f = fraction;
    let denominator = (1.0 - f) * nalgebra::Matrix3::identity() + f * mean_a;
    let inverse = denominator.try_inverse().ok_or_else(|| {
        Error::numerical(format!(
            "Maxwell-Garnett of spheroids: (1 - f) I + f <a> is singular at f = {f}"
        ))
    })?;
    let k = nalgebra::Matrix3::identity() + f * mean_p * inverse;
    // Symmetrize the round-off of the product of two commuting tensors.
    Ok(std::array::from_fn(|i| {
        std::array::from_fn(|j| 0.5 * (k[(i, j)] + k[(j, i)]))
    }))
}

/// 3D isotropic bulk and shear moduli (Pa).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moduli3d {
    pub bulk: f64,
    pub shear: f64,
}

impl Moduli3d {
    /// The moduli of Young modulus `young` (Pa) and Poisson ratio `poisson` in (-1, 1/2).
    pub fn from_young(young: f64, poisson: f64) -> Result<Moduli3d> {
        if !(young.is_finite() && young >= 0.0 && poisson > -1.0 && poisson < 0.5) {
            return Err(Error::invalid(format!(
                "3D moduli need E >= 0 and -1 < nu < 1/2, got E = {young}, nu = {poisson}"
            )));
        }
        Ok(Moduli3d {
            bulk: young / (3.0 * (1.0 - 2.0 * poisson)),
            shear: young / (2.0 * (1.0 + poisson)),
        })
    }

    /// Young modulus 9 K G / (3 K + G).
    pub fn young(&self) -> f64 {
        9.0 * self.bulk * self.shear / (3.0 * self.bulk + self.shear)
    }

    /// Poisson ratio (3 K - 2 G) / (2 (3 K + G)).
    pub fn poisson(&self) -> f64 {
        (3.0 * self.bulk - 2.0 * self.shear) / (2.0 * (3.0 * self.bulk + self.shear))
    }
}

/// Hashin-Shtrikman (Walpole form) bulk and shear moduli of phases `phases` at volume
/// fractions `f` with the reference moduli `reference` (the largest K and G for the
/// upper bound, the smallest for the lower; the matrix for Mori-Tanaka).
pub fn hs_moduli_3d(phases: &[Moduli3d], f: &[f64], reference: Moduli3d) -> Moduli3d {
    let (k0, g0) = (reference.bulk, reference.shear);
    let a = 4.0 * g0 / 3.0;
    let bulk = 1.0
        / phases
            .iter()
            .zip(f)
            .map(|(p, fi)| fi / (p.bulk + a))
            .sum::<f64>()
        - a;
    let z = if g0 > 0.0 {
        g0 * (9.0 * k0 + 8.0 * g0) / (6.0 * (k0 + 2.0 * g0))
    } else {
        0.0
    };
    let shear = 1.0
        / phases
            .iter()
            .zip(f)
            .map(|(p, fi)| fi / (p.shear + z))
            .sum::<f64>()
        - z;
    Moduli3d { bulk, shear }
}

/// Mori-Tanaka moduli of spheres `inclusion` at volume fraction `f` in `matrix`: the
/// Walpole formula with the matrix as the reference.
pub fn mori_tanaka_spheres(matrix: Moduli3d, inclusion: Moduli3d, f: f64) -> Moduli3d {
    hs_moduli_3d(&[matrix, inclusion], &[1.0 - f, f], matrix)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Maxwell-Garnett is the lower Hashin-Shtrikman bound for c > 1 (the upper for
    /// c < 1), to 1e-14, and both bounds hold the exact limits: f = 0 and 1, c = 1.
    #[test]
    fn maxwell_garnett_is_the_matrix_reference_bound() {
        for c in [0.01, 0.5, 2.0, 10.0, 100.0] {
            for f in [0.0, 0.1, 0.4, 0.7, 1.0] {
                let mg = maxwell_garnett_3d(c, f);
                let hs_matrix = hs_conductivity_3d(&[1.0, c], &[1.0 - f, f], 1.0);
                assert!((mg - hs_matrix).abs() < 1e-14 * mg.max(1.0), "c {c} f {f}");
                let hs_inclusion = hs_conductivity_3d(&[1.0, c], &[1.0 - f, f], c);
                let (lo, hi) = (mg.min(hs_inclusion), mg.max(hs_inclusion));
                let voigt = 1.0 - f + f * c;
                let reuss = 1.0 / (1.0 - f + f / c);
                assert!(reuss <= lo * (1.0 + 1e-14) && hi <= voigt * (1.0 + 1e-14));
            }
            assert!((maxwell_garnett_3d(c, 1.0) - c).abs() < 1e-13 * c);
        }
        assert!((maxwell_garnett_3d(1.0, 0.4) - 1.0).abs() < 1e-15);
        let f = 0.3;
        assert!((maxwell_garnett_3d(f64::INFINITY, f) - (1.0 + 2.0 * f) / (1.0 - f)).abs() < 1e-14);
        assert!((maxwell_garnett_3d(0.0, f) - (1.0 - f) / (1.0 + f / 2.0)).abs() < 1e-14);
    }

    /// The elastic bounds: the lower and upper bounds enclose Mori-Tanaka, which equals
    /// the lower bound for stiffer spheres; both sit between Reuss and Voigt; the dilute
    /// bulk modulus of rigid spheres is K_m + f (K_m + 4 G_m / 3) to first order.
    #[test]
    fn elastic_bounds_are_ordered_and_mori_tanaka_is_the_lower_one() {
        let matrix = Moduli3d::from_young(3.0, 0.35).unwrap();
        let sphere = Moduli3d::from_young(70.0, 0.2).unwrap();
        for f in [0.05, 0.3, 0.6] {
            let phases = [matrix, sphere];
            let fr = [1.0 - f, f];
            let lower = hs_moduli_3d(&phases, &fr, matrix);
            let upper = hs_moduli_3d(&phases, &fr, sphere);
            let mt = mori_tanaka_spheres(matrix, sphere, f);
            assert!((mt.bulk - lower.bulk).abs() < 1e-13 && (mt.shear - lower.shear).abs() < 1e-13);
            assert!(lower.bulk < upper.bulk && lower.shear < upper.shear);
            let voigt_k = (1.0 - f) * matrix.bulk + f * sphere.bulk;
            let reuss_k = 1.0 / ((1.0 - f) / matrix.bulk + f / sphere.bulk);
            assert!(reuss_k < lower.bulk && upper.bulk < voigt_k);
        }
        let rigid = Moduli3d {
            bulk: 1e12,
            shear: 1e12,
        };
        let f = 1e-6;
        let k = mori_tanaka_spheres(matrix, rigid, f).bulk;
        let dilute = matrix.bulk + f * (matrix.bulk + 4.0 * matrix.shear / 3.0);
        assert!((k - dilute).abs() < 1e-9 * matrix.bulk, "{k} vs {dilute}");
        let m = Moduli3d::from_young(5.0, 0.3).unwrap();
        assert!((m.young() - 5.0).abs() < 1e-14 && (m.poisson() - 0.3).abs() < 1e-15);
        assert!(Moduli3d::from_young(1.0, 0.5).is_err());
    }

    /// Spheroids of aspect 1 are spheres: Maxwell-Garnett of spheres to 1e-14 at every
    /// contrast, pores and perfect conductors included, whatever the axis. Needles
    /// (aspect 1e6) aligned along z give Voigt along them and the 2D Maxwell-Garnett
    /// (Hashin) of cylinders across, to 1e-9. The depolarization factor is continuous
    /// where its series takes over.
    #[test]
    fn spheroids_reach_spheres_and_needles() {
        let f = 0.3;
        for c in [0.0, 0.1, 10.0, f64::INFINITY] {
            let sphere = [Spheroid {
                share: 1.0,
                aspect: 1.0,
                axis: [0.6, 0.8, 0.0],
            }];
            let k = maxwell_garnett_spheroids(c, f, &sphere).unwrap();
            let mg = maxwell_garnett_3d(c, f);
            for (i, row) in k.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    let expected = if i == j { mg } else { 0.0 };
                    assert!((v - expected).abs() < 1e-14, "c = {c}: {k:?} vs {mg}");
                }
            }
            if c.is_finite() {
                let needle = [Spheroid {
                    share: 1.0,
                    aspect: 1e6,
                    axis: [0.0, 0.0, 1.0],
                }];
                let k = maxwell_garnett_spheroids(c, f, &needle).unwrap();
                let beta = (c - 1.0) / (c + 1.0);
                let across = 1.0 + 2.0 * f * beta / (1.0 - f * beta);
                assert!((k[2][2] - (1.0 - f + f * c)).abs() < 1e-9, "{k:?}");
                assert!((k[0][0] - across).abs() < 1e-9 && (k[1][1] - across).abs() < 1e-9);
            }
        }
        let below = prolate_depolarization(1.0 / (1.0 - 0.999e-6f64).sqrt());
        let above = prolate_depolarization(1.0 / (1.0 - 1.001e-6f64).sqrt());
        assert!((below - above).abs() < 1e-9, "{below} {above}");
        assert!((prolate_depolarization(1.0) - 1.0 / 3.0).abs() < 1e-15);
    }
}
