//! Random short-fibre boxes: n equal spherocylinders of aspect ratio a at volume fraction
//! f in the periodic cube, at least a gap g (in radii) apart, by random sequential
//! addition (RSA).
//!
//! Size: a fibre of radius r and aspect a (tip-to-tip length over diameter) has the
//! cylinder half length h = r (a - 1) and the volume pi r^3 (2 (a - 1) + 4/3), so the
//! cube of side L holds n of them at f when r = L (f / (n pi (2 a - 2/3)))^(1/3). The
//! tip-to-tip length 2 a r must stay below L, or a fibre would meet its own copies.
//!
//! Method: fibres are placed one after the other. A trial fibre takes a centre uniform
//! in the cube and an axis from the orientation distribution ([`FibreOrientation`]); it
//! is kept when its axis segment is at least 2 r + g r (times 1 + [`HARD_CORE_MARGIN`])
//! from every placed fibre's, through the periodic faces too
//! ([`FibreBox::distance`]), else it is drawn again. The run fails when
//! [`MAX_TRIALS_PER_FIBRE`] trials in a row are rejected: RSA then jams, at a fraction
//! that falls with the aspect ratio (about 0.38 for spheres, well below for long random
//! fibres; aligned fibres reach more). The draws use only +, -, *, / and sqrt (the axes
//! by rejection from the cube or the square), so the same seed gives the same box bit
//! for bit on every platform.

use serde::{Deserialize, Serialize};

use crate::core::box_cell::{FibreBox, Spherocylinder};
use crate::core::error::{require_positive, Error, Result};
use crate::stages::packing::radii::Rng;

use super::HARD_CORE_MARGIN;

/// Rejected trials in a row after which the addition gives up as jammed.
pub const MAX_TRIALS_PER_FIBRE: usize = 200_000;

/// How the fibre axes are distributed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FibreOrientation {
    /// Every axis along z.
    Aligned,
    /// Axes uniform on the circle of the x-y plane (planar random).
    Planar,
    /// Axes uniform on the unit sphere (3D random, isotropic).
    #[default]
    Random,
}

impl crate::core::choice::Choice for FibreOrientation {
    const NAMES: &'static [(Self, &'static str)] = &[
        (FibreOrientation::Aligned, "aligned"),
        (FibreOrientation::Planar, "planar"),
        (FibreOrientation::Random, "random"),
    ];
}

impl FibreOrientation {
    /// True for the default (`random`).
    pub fn is_default(&self) -> bool {
        *self == FibreOrientation::default()
    }

    /// A unit axis drawn from the distribution.
    fn draw(&self, rng: &mut Rng) -> [f64; 3] {
        let dims = match self {
            FibreOrientation::Aligned => return [0.0, 0.0, 1.0],
            FibreOrientation::Planar => 2,
            FibreOrientation::Random => 3,
        };
        loop {
            let mut v = [0.0; 3];
            for c in v.iter_mut().take(dims) {
                *c = 2.0 * rng.uniform() - 1.0;
            }
            let norm2: f64 = v.iter().map(|c| c * c).sum();
            if norm2 > 1e-6 && norm2 <= 1.0 {
                let norm = norm2.sqrt();
                return v.map(|c| c / norm);
            }
        }
    }
}

/// What [`random_short_fibres`] is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomShortFibres {
    /// Fibre volume fraction f, in (0, 1).
    pub fraction: f64,
    /// Number n of fibres, >= 1.
    pub fibres: usize,
    /// Aspect ratio a, tip-to-tip length over diameter, >= 1 (1: spheres).
    pub aspect: f64,
    /// How the axes are distributed.
    pub orientation: FibreOrientation,
    /// Smallest gap g between two fibres, in radii: every pair of axis segments is at
    /// least 2 r + g r apart. 0 allows touching fibres.
    pub min_gap: f64,
    /// Seed of the geometry.
    pub seed: u64,
}

impl RandomShortFibres {
    /// The fibre radius in units of the cube side.
    pub fn unit_radius(&self) -> f64 {
        let shape = 2.0 * self.aspect - 2.0 / 3.0;
        (self.fraction / (self.fibres as f64 * std::f64::consts::PI * shape)).cbrt()
    }

    /// Checks n >= 1, a >= 1, g >= 0, 0 < f < 1 and fibres shorter than the cube.
    pub fn validate(&self) -> Result<()> {
        if self.fibres == 0 {
            return Err(Error::invalid(
                "a short-fibre box needs at least one fibre, got 0",
            ));
        }
        if !(self.aspect.is_finite() && self.aspect >= 1.0) {
            return Err(Error::invalid(format!(
                "the fibre aspect ratio (tip-to-tip length over diameter, --aspect) must be \
                 finite and >= 1, got {}",
                self.aspect
            )));
        }
        if !(self.min_gap.is_finite() && self.min_gap >= 0.0) {
            return Err(Error::invalid(format!(
                "the smallest gap between fibres must be finite and >= 0 (in radii), got {}",
                self.min_gap
            )));
        }
        if !(self.fraction.is_finite() && self.fraction > 0.0 && self.fraction < 1.0) {
            return Err(Error::invalid(format!(
                "fibre volume fraction must lie in (0, 1), got {}",
                self.fraction
            )));
        }
        let length = 2.0 * self.aspect * self.unit_radius();
        if length >= 1.0 {
            return Err(Error::invalid(format!(
                "{} fibres of aspect {} at fraction {} are {length:.3} times the box side \
                 long; a fibre must be shorter than the box (raise --fibres)",
                self.fibres, self.aspect, self.fraction
            )));
        }
        Ok(())
    }
}

/// A random short-fibre box and how it was made.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomFibreBox {
    /// The cube with its n fibres.
    pub cell: FibreBox,
    /// Trial fibres drawn in all (kept and rejected).
    pub trials: usize,
}

/// `spec.fibres` equal spherocylinders at fraction `spec.fraction` in the periodic cube
/// of side `side` (m) by random sequential addition (module documentation). Errors: an
/// impossible request, or an addition that jams.
pub fn random_short_fibres(side: f64, spec: &RandomShortFibres) -> Result<RandomFibreBox> {
    require_positive("side of the short-fibre box", side)?;
    spec.validate()?;
    let radius = side * spec.unit_radius();
    let half_length = radius * (spec.aspect - 1.0);
    let core = radius * (2.0 + spec.min_gap) * (1.0 + HARD_CORE_MARGIN);
    let mut rng = Rng::new(spec.seed);
    let mut cell = FibreBox {
        periods: [side; 3],
        fibres: Vec::with_capacity(spec.fibres),
    };
    let mut trials = 0;
    while cell.fibres.len() < spec.fibres {
        let mut rejected = 0;
        let fibre = loop {
            trials += 1;
            let centre = [0; 3].map(|_| (side * rng.uniform()).min(side * (1.0 - f64::EPSILON)));
            let trial = Spherocylinder {
                centre,
                axis: spec.orientation.draw(&mut rng),
                half_length,
                radius,
            };
            // The nearest centre image farther than both half lengths plus the core
            // clears every image without the segment distances.
            let clear = |f: &Spherocylinder| {
                let d = cell.offset(f.centre, trial.centre);
                let reach = f.half_length + trial.half_length + core;
                d.iter().map(|x| x * x).sum::<f64>() >= reach * reach
                    || cell.distance(f, &trial) >= core
            };
            if cell.fibres.iter().all(clear) {
                break trial;
            }
            rejected += 1;
            if rejected >= MAX_TRIALS_PER_FIBRE {
                let placed = cell.fibres.len();
                return Err(Error::invalid(format!(
                    "random sequential addition jammed: {MAX_TRIALS_PER_FIBRE} trials in a row \
                     found no room for fibre {} of {} (aspect {}, {} axes) at volume fraction \
                     {:.4} of the {}; lower --fraction or --aspect, or align the fibres",
                    placed + 1,
                    spec.fibres,
                    spec.aspect,
                    spec.orientation.name(),
                    cell.fraction(),
                    spec.fraction
                )));
            }
        };
        cell.fibres.push(fibre);
    }
    cell.validate()?;
    Ok(RandomFibreBox { cell, trials })
}

impl FibreOrientation {
    /// Name in the JSON and on the command line.
    pub fn name(&self) -> &'static str {
        crate::core::choice::Choice::choice_name(*self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(fraction: f64, orientation: FibreOrientation) -> RandomShortFibres {
        RandomShortFibres {
            fraction,
            fibres: 40,
            aspect: 5.0,
            orientation,
            min_gap: 0.2,
            seed: 3,
        }
    }

    /// The box has the requested fraction to round-off, the same seed gives the same
    /// box bit for bit, and every pair is at least the gap apart: checked by brute force
    /// over 201 points of each axis and all 27 images, independent of the segment
    /// distance kernel.
    #[test]
    fn boxes_have_their_fraction_their_gap_and_are_reproducible() {
        for orientation in [
            FibreOrientation::Aligned,
            FibreOrientation::Planar,
            FibreOrientation::Random,
        ] {
            let s = spec(0.15, orientation);
            let made = random_short_fibres(2.0, &s).unwrap();
            assert!((made.cell.fraction() - 0.15).abs() < 1e-12);
            assert_eq!(made.cell, random_short_fibres(2.0, &s).unwrap().cell);
            let r = made.cell.fibres[0].radius;
            let points = |f: &Spherocylinder| -> Vec<[f64; 3]> {
                (0..=200)
                    .map(|i| {
                        let s = f.half_length * (i as f64 / 100.0 - 1.0);
                        std::array::from_fn(|k| f.centre[k] + s * f.axis[k])
                    })
                    .collect()
            };
            let mut closest = f64::INFINITY;
            for (i, a) in made.cell.fibres.iter().enumerate() {
                for b in &made.cell.fibres[i + 1..] {
                    let brute = points(a)
                        .iter()
                        .flat_map(|p| points(b).into_iter().map(move |q| (*p, q)))
                        .map(|(p, q)| {
                            let d = made.cell.offset(p, q);
                            d.iter().map(|x| x * x).sum::<f64>().sqrt()
                        })
                        .fold(f64::INFINITY, f64::min);
                    let kernel = made.cell.distance(a, b);
                    // The sampled axes are at most half a sample spacing from the
                    // true nearest points.
                    let spacing = a.half_length / 100.0;
                    assert!(kernel <= brute + 1e-12 && brute <= kernel + spacing);
                    closest = closest.min(kernel);
                }
            }
            assert!(closest >= 2.2 * r, "{closest} < {}", 2.2 * r);
            let along_z = |f: &Spherocylinder| f.axis[2] * f.axis[2];
            match orientation {
                FibreOrientation::Aligned => {
                    assert!(made.cell.fibres.iter().all(|f| along_z(f) == 1.0))
                }
                FibreOrientation::Planar => {
                    assert!(made.cell.fibres.iter().all(|f| along_z(f) == 0.0))
                }
                FibreOrientation::Random => {}
            }
        }
    }

    /// Isotropic axes: the mean of a_z^2 over 20000 draws is 1/3 within 4 standard
    /// deviations (the variance of a_z^2 is 4/45); planar axes have a mean a_x^2 of 1/2
    /// (variance 1/8).
    #[test]
    fn orientation_draws_follow_their_distribution() {
        let mut rng = Rng::new(7);
        let n = 20_000;
        let mean = |o: FibreOrientation, k: usize, rng: &mut Rng| {
            (0..n).map(|_| o.draw(rng)[k].powi(2)).sum::<f64>() / n as f64
        };
        let sd = (4.0f64 / 45.0 / n as f64).sqrt();
        assert!((mean(FibreOrientation::Random, 2, &mut rng) - 1.0 / 3.0).abs() < 4.0 * sd);
        let sd = (1.0f64 / 8.0 / n as f64).sqrt();
        assert!((mean(FibreOrientation::Planar, 0, &mut rng) - 0.5).abs() < 4.0 * sd);
    }

    /// Fibres longer than the box, a jammed addition and bad input are refused.
    #[test]
    fn impossible_requests_are_refused() {
        let mut s = spec(0.1, FibreOrientation::Random);
        s.fibres = 1;
        s.aspect = 20.0;
        assert!(random_short_fibres(1.0, &s)
            .unwrap_err()
            .to_string()
            .contains("shorter"));
        let mut s = spec(0.45, FibreOrientation::Random);
        s.fibres = 100;
        let err = random_short_fibres(1.0, &s).unwrap_err().to_string();
        assert!(err.contains("jammed"), "{err}");
        for bad in [
            RandomShortFibres {
                aspect: 0.5,
                ..spec(0.1, FibreOrientation::Aligned)
            },
            RandomShortFibres {
                fibres: 0,
                ..spec(0.1, FibreOrientation::Aligned)
            },
            RandomShortFibres {
                fraction: f64::NAN,
                ..spec(0.1, FibreOrientation::Aligned)
            },
            RandomShortFibres {
                min_gap: -1.0,
                ..spec(0.1, FibreOrientation::Aligned)
            },
        ] {
            assert!(random_short_fibres(1.0, &bad).is_err());
        }
    }
}
