//! Analytical models: Hashin (2D Maxwell-Garnett) conductivity, Mori-Tanaka
//! plane-stress moduli, Hashin-Shtrikman bounds, the Perrins-McKenzie-McPhedran exact
//! conductivity of the square array, the Rayleigh multipole solution of the square and
//! hexagonal arrays ([`rayleigh`]), and the 1D transient series of case A; in 3D
//! ([`spheres`], [`sphere_arrays`]) Maxwell-Garnett, Mori-Tanaka of spheres, the 3D
//! bounds and the multipole solution of the cubic sphere arrays.
//!
//! The 2D moduli are those of plane stress: bulk K = E / (2 (1 - nu)) and shear
//! G = E / (2 (1 + nu)); E = 4 K G / (K + G) and nu = (K - G) / (K + G). The 3D ones are
//! K = E / (3 (1 - 2 nu)) and the same G ([`spheres::Moduli3d`]).

pub mod rayleigh;
pub mod sphere_arrays;
pub mod spheres;
pub mod transient;

use crate::core::box_cell::BoxGeometry;
use crate::core::case::{Case, Effective, Material, Problem, Property};
use crate::core::error::{Error, Result};
use crate::core::method::Method;

/// Hashin (2D Maxwell-Garnett) normalized conductivity lambda*/lambda_m at contrast c and
/// fibre fraction f: (1 + c + f (c - 1)) / (1 + c - f (c - 1)); at c = 0 it is
/// (1 - f) / (1 + f) and at c = inf its limit (1 + f) / (1 - f).
pub fn hashin_conductivity(contrast: f64, fraction: f64) -> f64 {
    let (c, f) = (contrast, fraction);
    if c == f64::INFINITY {
        return (1.0 + f) / (1.0 - f);
    }
    (1.0 + c + f * (c - 1.0)) / (1.0 + c - f * (c - 1.0))
}

/// Perrins, McKenzie and McPhedran (1979) conductivity of the square array of cylinders,
/// normalized by the matrix: 1 - 2 f / D with
/// D = T + f - 0.305827 f^4 T / (T^2 - 1.402958 f^8) - 0.013362 f^8 and
/// T = (1 + c) / (1 - c). Written in 1/T = (1 - c) / (1 + c) so that c = 1 is exact;
/// 1/T = -1 at c = inf.
pub fn perrins_conductivity(contrast: f64, fraction: f64) -> f64 {
    let f = fraction;
    // inv_t = 1/T = (1 - c)/(1 + c); multiply the denominator by 1/T:
    // 2 f / D = 2 f inv_t / (1 + f inv_t - 0.305827 f^4 inv_t^2 / (1 - 1.402958 f^8 inv_t^2)
    //           - 0.013362 f^8 inv_t)
    let inv_t = if contrast == f64::INFINITY {
        -1.0
    } else {
        (1.0 - contrast) / (1.0 + contrast)
    };
    let f4 = f.powi(4);
    let f8 = f4 * f4;
    let d = 1.0 + f * inv_t
        - 0.305827 * f4 * inv_t * inv_t / (1.0 - 1.402958 * f8 * inv_t * inv_t)
        - 0.013362 * f8 * inv_t;
    1.0 - 2.0 * f * inv_t / d
}

/// Hashin-Shtrikman (Walpole form) bound on the 2D conductivity for phase conductivities
/// `k` and fractions `f`, with reference conductivity `k_ref` (the largest for the upper
/// bound, the smallest for the lower): [sum f_i / (k_i + k_ref)]^-1 - k_ref.
pub fn hs_conductivity(k: &[f64], f: &[f64], k_ref: f64) -> f64 {
    let s: f64 = k.iter().zip(f).map(|(ki, fi)| fi / (ki + k_ref)).sum();
    1.0 / s - k_ref
}

/// 2D bulk and shear moduli (K, G) of a two-phase fibre composite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moduli2d {
    /// Plane-stress bulk modulus K (Pa).
    pub bulk: f64,
    /// Shear modulus G (Pa).
    pub shear: f64,
}

impl Moduli2d {
    /// The moduli of an isotropic material.
    pub fn of(m: &Material) -> Moduli2d {
        Moduli2d {
            bulk: m.bulk_2d(),
            shear: m.shear(),
        }
    }
    /// E = 4 K G / (K + G) (Pa).
    pub fn young(&self) -> f64 {
        4.0 * self.bulk * self.shear / (self.bulk + self.shear)
    }
    /// nu = (K - G) / (K + G).
    pub fn poisson(&self) -> f64 {
        (self.bulk - self.shear) / (self.bulk + self.shear)
    }
}

/// Hashin-Shtrikman-Walpole bounds in 2D with reference moduli (K_ref, G_ref):
/// K = [sum f_i / (K_i + G_ref)]^-1 - G_ref,
/// G = [sum f_i / (G_i + H_ref)]^-1 - H_ref, H_ref = K_ref G_ref / (K_ref + 2 G_ref).
/// The upper bound takes the largest K and G of the phases, the lower the smallest.
pub fn hs_moduli(phases: &[Moduli2d], f: &[f64], reference: Moduli2d) -> Moduli2d {
    let g_ref = reference.shear;
    let h_ref = reference.bulk * reference.shear / (reference.bulk + 2.0 * reference.shear);
    let sk: f64 = phases
        .iter()
        .zip(f)
        .map(|(p, fi)| fi / (p.bulk + g_ref))
        .sum();
    let sg: f64 = phases
        .iter()
        .zip(f)
        .map(|(p, fi)| fi / (p.shear + h_ref))
        .sum();
    Moduli2d {
        bulk: 1.0 / sk - g_ref,
        shear: 1.0 / sg - h_ref,
    }
}

/// Mori-Tanaka estimate for a fibre fraction f in a matrix; it equals the HS
/// bound with the matrix as reference:
/// K* = K_m + f (K_i - K_m)(K_m + G_m) / (K_m + G_m + (1 - f)(K_i - K_m)),
/// G* = G_m + f (G_i - G_m)(G_m + H_m) / (G_m + H_m + (1 - f)(G_i - G_m)).
/// Pores (K_i = G_i = 0) need nothing special; rigid fibres (K_i = G_i = inf) take the
/// limit K* = K_m + f (K_m + G_m) / (1 - f), G* = G_m + f (G_m + H_m) / (1 - f).
pub fn mori_tanaka(matrix: &Material, inclusion: &Material, f: f64) -> Moduli2d {
    let (km, gm) = (matrix.bulk_2d(), matrix.shear());
    let (ki, gi) = (inclusion.bulk_2d(), inclusion.shear());
    let hm = km * gm / (km + 2.0 * gm);
    // m + f (x - m) s / (s + (1 - f)(x - m)) and its limit m + f s / (1 - f) at x = inf.
    let estimate = |x: f64, m: f64, s: f64| {
        if x == f64::INFINITY {
            m + f * s / (1.0 - f)
        } else {
            m + f * (x - m) * s / (s + (1.0 - f) * (x - m))
        }
    };
    Moduli2d {
        bulk: estimate(ki, km, km + gm),
        shear: estimate(gi, gm, gm + hm),
    }
}

/// The values of an isotropic 2D estimate for the case's elastic problem.
fn elastic_values(case: &Case, m: Moduli2d) -> Result<Effective> {
    let values = match case.problem {
        Problem::Tension { .. } => vec![
            (Property::Young, case.normalize(Property::Young, m.young())),
            (Property::Poisson, m.poisson()),
        ],
        Problem::Shear => vec![(Property::Shear, case.normalize(Property::Shear, m.shear))],
        Problem::Thermal => return Err(Error::invalid("not an elastic problem")),
    };
    Effective::new(values)
}

/// Which of the two Hashin-Shtrikman bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    Lower,
    Upper,
}

impl Bound {
    /// The reference phase's modulus of this bound from the phases' `a` and `b`: the
    /// smaller for the lower bound, the larger for the upper (the well-ordered case).
    pub fn reference(self, a: f64, b: f64) -> f64 {
        match self {
            Bound::Lower => a.min(b),
            Bound::Upper => a.max(b),
        }
    }
}

/// An analytical model as a [`Method`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Analytic {
    /// Hashin 2D conductivity (paper's HM row).
    Hashin,
    /// Perrins-McKenzie-McPhedran exact square-array conductivity.
    Perrins,
    /// Rayleigh multipole solution of the square or hexagonal array, converged to 1e-12.
    Rayleigh,
    /// Mori-Tanaka moduli (paper's MT row).
    MoriTanaka,
    /// Hashin-Shtrikman bound (conductivity and moduli).
    HashinShtrikman(Bound),
    /// Multipole solution of the simple, body-centred and face-centred cubic arrays of
    /// spheres ([`sphere_arrays`]), converged to [`sphere_arrays::TOLERANCE`].
    Multipole,
}

impl Method for Analytic {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    fn id(&self) -> &'static str {
        match self {
            Analytic::Hashin => "hashin",
            Analytic::Perrins => "perrins",
            Analytic::Rayleigh => "rayleigh",
            Analytic::MoriTanaka => "mori-tanaka",
            Analytic::HashinShtrikman(Bound::Lower) => "hs-lower",
            Analytic::HashinShtrikman(Bound::Upper) => "hs-upper",
            Analytic::Multipole => "multipole",
        }
    }
    fn row(&self) -> &'static str {
        match self {
            Analytic::Hashin => "HM",
            Analytic::Perrins => "PMM",
            Analytic::Rayleigh => "RAY",
            Analytic::MoriTanaka => "MT",
            Analytic::HashinShtrikman(Bound::Lower) => "HS-",
            Analytic::HashinShtrikman(Bound::Upper) => "HS+",
            Analytic::Multipole => "MPL",
        }
    }
    fn description(&self) -> &'static str {
        match self {
            Analytic::Hashin => {
                "Hashin (Maxwell-Garnett) conductivity of circular fibres (2D) or spheres (3D)"
            }
            Analytic::Perrins => {
                "exact conductivity of the square array (Perrins, McKenzie, McPhedran 1979)"
            }
            Analytic::Rayleigh => {
                "Rayleigh multipole conductivity of the square or hexagonal array, to 1e-12"
            }
            Analytic::MoriTanaka => {
                "Mori-Tanaka moduli of circular fibres (2D, plane stress) or spheres (3D)"
            }
            Analytic::HashinShtrikman(Bound::Lower) => "Hashin-Shtrikman lower bound",
            Analytic::HashinShtrikman(Bound::Upper) => "Hashin-Shtrikman upper bound",
            Analytic::Multipole => {
                "multipole conductivity of the SC, BCC or FCC array of spheres (3D), to 1e-11"
            }
        }
    }
    fn is_bound(&self) -> bool {
        matches!(self, Analytic::HashinShtrikman(_))
    }
    /// The multipole solution, converged to 1e-12, is the array's exact conductivity;
    /// the Perrins formula truncates the same expansion.
    fn is_exact(&self) -> bool {
        matches!(self, Analytic::Rayleigh | Analytic::Multipole)
    }
    /// The models in 2D and 3D (Hashin: Maxwell-Garnett of cylinders or of spheres;
    /// Mori-Tanaka of fibres or of spheres; the bounds of either); the square and
    /// hexagonal solutions in the plane, the sphere arrays in the box.
    fn takes_dim(&self, dim: usize) -> bool {
        match self {
            Analytic::Perrins | Analytic::Rayleigh => dim == 2,
            Analytic::Multipole => dim == 3,
            Analytic::Hashin | Analytic::MoriTanaka | Analytic::HashinShtrikman(_) => {
                dim == 2 || dim == 3
            }
        }
    }
    /// Every contrast in [0, inf], but the trivial bound (lower at 0, upper at inf).
    fn takes_contrast(&self, _problem: &Problem, contrast: f64) -> bool {
        match self {
            Analytic::HashinShtrikman(Bound::Lower) => contrast > 0.0,
            Analytic::HashinShtrikman(Bound::Upper) => contrast < f64::INFINITY,
            _ => contrast >= 0.0,
        }
    }
    /// `trivial (0)`: the lower bound at c = 0; `trivial (inf)`: the upper bound at
    /// c = inf (the bounds the solve refuses as trivial).
    fn declined(&self, _problem: &Problem, contrast: f64) -> String {
        match self {
            Analytic::HashinShtrikman(Bound::Lower) if contrast == 0.0 => "trivial (0)".into(),
            Analytic::HashinShtrikman(Bound::Upper) if contrast == f64::INFINITY => {
                "trivial (inf)".into()
            }
            _ => "not taken".into(),
        }
    }
    fn supports(&self, problem: &Problem) -> bool {
        match self {
            Analytic::Hashin | Analytic::Perrins | Analytic::Rayleigh | Analytic::Multipole => {
                !problem.is_elastic()
            }
            Analytic::MoriTanaka => problem.is_elastic(),
            Analytic::HashinShtrikman(_) => true,
        }
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        case.validate_general()?;
        if !self.supports(&case.problem) {
            return Err(Error::invalid(format!(
                "method {} does not solve the {} problem",
                self.id(),
                case.problem.name()
            )));
        }
        if !self.takes_dim(case.dim()) {
            return Err(Error::invalid(format!(
                "method {} does not model {}D cells (the case is the {} cell)",
                self.id(),
                case.dim(),
                case.domain.kind_name()
            )));
        }
        if case.dim() == 3 {
            return self.solve_box(case);
        }
        let f = case.plane()?.fraction();
        let c_thermal = case.inclusion.conductivity / case.matrix.conductivity;
        let conductivity = |v: f64| Effective::new(vec![(Property::Conductivity, v)]);
        match self {
            Analytic::Hashin => conductivity(hashin_conductivity(c_thermal, f)),
            Analytic::Perrins => {
                use crate::core::microstructure::Microstructure;
                if !matches!(
                    case.plane()?.microstructure,
                    Microstructure::Single | Microstructure::SquareArray
                ) {
                    return Err(Error::invalid(format!(
                        "method perrins models the square array only, not a {} cell",
                        case.plane()?.microstructure.name()
                    )));
                }
                conductivity(perrins_conductivity(c_thermal, f))
            }
            Analytic::Rayleigh => rayleigh_effective(case),
            Analytic::Multipole => unreachable!("the multipole method takes boxes only"),
            Analytic::MoriTanaka => {
                elastic_values(case, mori_tanaka(&case.matrix, &case.inclusion, f))
            }
            Analytic::HashinShtrikman(bound) => {
                refuse_trivial_bound(case, *bound)?;
                let pick = |a: f64, b: f64| bound.reference(a, b);
                if case.problem.is_elastic() {
                    let phases = [Moduli2d::of(&case.matrix), Moduli2d::of(&case.inclusion)];
                    let reference = Moduli2d {
                        bulk: pick(phases[0].bulk, phases[1].bulk),
                        shear: pick(phases[0].shear, phases[1].shear),
                    };
                    elastic_values(case, hs_moduli(&phases, &[1.0 - f, f], reference))
                } else {
                    let k = [case.matrix.conductivity, case.inclusion.conductivity];
                    let raw = hs_conductivity(&k, &[1.0 - f, f], pick(k[0], k[1]));
                    conductivity(case.normalize(Property::Conductivity, raw))
                }
            }
        }
    }
}

/// Maxwell-Garnett of the short fibres of `fibres` taken as prolate spheroids of their
/// aspect ratios and axes ([`spheres::maxwell_garnett_spheroids`]), each weighted by
/// its volume: the full 3 x 3 tensor.
fn spheroids_conductivity(
    case: &Case,
    fibres: &crate::core::box_cell::FibreBox,
) -> Result<Effective> {
    let families: Vec<spheres::Spheroid> = fibres
        .fibres
        .iter()
        .map(|f| spheres::Spheroid {
            share: f.volume(),
            aspect: f.aspect(),
            axis: f.axis,
        })
        .collect();
    let c = case.inclusion.conductivity / case.matrix.conductivity;
    let k = spheres::maxwell_garnett_spheroids(c, fibres.fraction(), &families)?;
    let k_m = case.matrix.conductivity;
    let mut effective =
        Effective::from_conductivity_tensor(case, k.map(|row| row.map(|v| v * k_m)))?;
    effective.info.solver = Some("maxwell-garnett-spheroids".into());
    Ok(effective)
}

impl Analytic {
    /// The answer to a box case: Maxwell-Garnett of spheres, or of the spheroids of
    /// short fibres (`hashin`, [`spheroids_conductivity`]), Mori-Tanaka of
    /// spheres, the 3D Hashin-Shtrikman bounds, or the multipole solution of a cubic
    /// array. Moduli are the 3D isotropic ones of E and nu; the elastic answers are E,
    /// nu and G of the isotropic estimate, and `bulk` K*/K_m in the diagnostics.
    fn solve_box(&self, case: &Case) -> Result<Effective> {
        if let crate::core::case::Domain::Solid(cell) = &case.domain {
            if let (Analytic::Hashin, BoxGeometry::Fibres(fibres)) = (self, &*cell.geometry) {
                return spheroids_conductivity(case, fibres);
            }
            if cell.geometry.spheres().is_none() {
                let hint = if matches!(*cell.geometry, BoxGeometry::Prism(_)) {
                    " (an extruded cell holds aligned fibres, and its transverse plane is \
                     the plane cell's: solve that without --extrude)"
                } else {
                    ""
                };
                return Err(Error::invalid(format!(
                    "method {}: the 3D models and solutions are those of spheres, and this \
                     box holds {}{hint}; solve it with fft or fem-voxel",
                    self.id(),
                    cell.geometry.what()
                )));
            }
        }
        let f = case.domain.fraction();
        let c_thermal = case.inclusion.conductivity / case.matrix.conductivity;
        let conductivity = |v: f64| Effective::new(vec![(Property::Conductivity, v)]);
        let moduli = |m: &Material| {
            if m.young == f64::INFINITY {
                Ok(spheres::Moduli3d {
                    bulk: f64::INFINITY,
                    shear: f64::INFINITY,
                })
            } else {
                spheres::Moduli3d::from_young(m.young, m.poisson)
            }
        };
        match self {
            Analytic::Hashin => conductivity(spheres::maxwell_garnett_3d(c_thermal, f)),
            Analytic::Multipole => {
                let crate::core::case::Domain::Solid(cell) = &case.domain else {
                    unreachable!("a 3D case is a box");
                };
                let lattice = cell.microstructure.lattice().ok_or_else(|| {
                    Error::invalid(format!(
                        "method multipole solves the sc, bcc and fcc arrays only, not a {} box",
                        cell.microstructure.name()
                    ))
                })?;
                let solution = sphere_arrays::sphere_array_conductivity(lattice, f, case.contrast)?;
                let mut effective = conductivity(solution.conductivity)?;
                let k = solution.conductivity * case.matrix.conductivity;
                effective.tensor = Some(
                    (0..3)
                        .map(|i| (0..3).map(|j| if i == j { k } else { 0.0 }).collect())
                        .collect(),
                );
                effective.info.solver = Some("sphere-array-multipole".into());
                let extra = &mut effective.info.extra;
                extra.insert("multipole_order".into(), solution.order as f64);
                extra.insert("last_change".into(), solution.change);
                Ok(effective)
            }
            Analytic::MoriTanaka => elastic_values_3d(
                case,
                spheres::mori_tanaka_spheres(moduli(&case.matrix)?, moduli(&case.inclusion)?, f),
            ),
            Analytic::HashinShtrikman(bound) => {
                refuse_trivial_bound(case, *bound)?;
                let pick = |a: f64, b: f64| bound.reference(a, b);
                if case.problem.is_elastic() {
                    let phases = [moduli(&case.matrix)?, moduli(&case.inclusion)?];
                    let reference = spheres::Moduli3d {
                        bulk: pick(phases[0].bulk, phases[1].bulk),
                        shear: pick(phases[0].shear, phases[1].shear),
                    };
                    elastic_values_3d(
                        case,
                        spheres::hs_moduli_3d(&phases, &[1.0 - f, f], reference),
                    )
                } else {
                    let k = [case.matrix.conductivity, case.inclusion.conductivity];
                    let raw = spheres::hs_conductivity_3d(&k, &[1.0 - f, f], pick(k[0], k[1]));
                    conductivity(case.normalize(Property::Conductivity, raw))
                }
            }
            Analytic::Perrins | Analytic::Rayleigh => Err(Error::invalid(format!(
                "method {} models 2D arrays only",
                self.id()
            ))),
        }
    }
}

/// Refuses the Hashin-Shtrikman bound that is trivial for the case's limit: zero (lower
/// bound, insulating fibres or pores, c = 0) or infinite (upper bound, perfect
/// conductors or rigid fibres, c = inf).
fn refuse_trivial_bound(case: &Case, bound: Bound) -> Result<()> {
    match (bound, case.contrast) {
        (Bound::Lower, 0.0) => Err(Error::invalid(format!(
            "the Hashin-Shtrikman lower bound is trivial (zero) for {}",
            case.limit_name()
        ))),
        (Bound::Upper, f64::INFINITY) => Err(Error::invalid(format!(
            "the Hashin-Shtrikman upper bound is trivial (infinite) for {}",
            case.limit_name()
        ))),
        _ => Ok(()),
    }
}

/// The values of an isotropic 3D estimate for the case's elastic problem, with the bulk
/// modulus K*/K_m as `bulk` in the diagnostics.
fn elastic_values_3d(case: &Case, m: spheres::Moduli3d) -> Result<Effective> {
    let mut effective = match case.problem {
        Problem::Tension { .. } => Effective::new(vec![
            (Property::Young, case.normalize(Property::Young, m.young())),
            (Property::Poisson, m.poisson()),
        ])?,
        Problem::Shear => Effective::new(vec![(
            Property::Shear,
            case.normalize(Property::Shear, m.shear),
        )])?,
        Problem::Thermal => return Err(Error::invalid("not an elastic problem")),
    };
    let matrix = spheres::Moduli3d::from_young(case.matrix.young, case.matrix.poisson)?;
    let bulk = m.bulk / matrix.bulk;
    if !bulk.is_finite() {
        return Err(Error::numerical("non-finite 3D bulk modulus"));
    }
    effective.info.extra.insert("bulk".into(), bulk);
    Ok(effective)
}

/// The `rayleigh` answer: the case's cell is the square array (`single`, `square-array`)
/// or the hexagonal array; the contrast may be 0 or inf. The tensor is in W/(m K); the
/// diagnostics carry the multipole order reached and the last relative change.
fn rayleigh_effective(case: &Case) -> Result<Effective> {
    use crate::core::microstructure::Microstructure;
    let lattice = match case.plane()?.microstructure {
        Microstructure::Single | Microstructure::SquareArray => rayleigh::Lattice::Square,
        Microstructure::Hexagonal => rayleigh::Lattice::Hexagonal,
        other => {
            return Err(Error::invalid(format!(
                "method rayleigh solves the square and hexagonal arrays only, not a {} cell",
                other.name()
            )))
        }
    };
    let solution =
        rayleigh::rayleigh_conductivity(lattice, case.plane()?.fraction(), case.contrast)?;
    let mut effective = Effective::new(vec![(Property::Conductivity, solution.conductivity())])?;
    let lm = case.matrix.conductivity;
    effective.tensor = Some(
        solution
            .tensor
            .iter()
            .map(|row| row.iter().map(|v| v * lm).collect())
            .collect(),
    );
    effective.info.solver = Some("rayleigh-multipole-lu".into());
    let extra = &mut effective.info.extra;
    extra.insert("multipole_order".into(), solution.order as f64);
    extra.insert("last_change".into(), solution.last_change);
    Ok(effective)
}

/// The analytical methods, in table row order.
pub fn methods() -> Vec<Box<dyn Method>> {
    vec![
        Box::new(Analytic::Hashin),
        Box::new(Analytic::MoriTanaka),
        Box::new(Analytic::Perrins),
        Box::new(Analytic::Rayleigh),
        Box::new(Analytic::HashinShtrikman(Bound::Lower)),
        Box::new(Analytic::HashinShtrikman(Bound::Upper)),
        Box::new(Analytic::Multipole),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perrins_at_unit_contrast_is_one() {
        assert_eq!(perrins_conductivity(1.0, 0.2), 1.0);
    }
}
