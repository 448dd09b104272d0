//! Random sphere boxes: n equal spheres at volume fraction f in the periodic cube, at
//! least a gap g (in radii) apart, by hard-sphere Monte Carlo growth.
//!
//! Method (box units: the cube of side n^(1/3), one sphere per unit volume). Centres are
//! drawn uniformly (seeded ChaCha20, [`Rng`]); the hard-core diameter d starts at the
//! smallest periodic distance between two centres. Each sweep tries one move per sphere,
//! in index order: a displacement uniform in [-delta, delta]^3, kept when the sphere
//! stays at least d from every other (minimum image). After the sweep d grows to the
//! smallest pair distance, capped at the target 2 r (1 + g/2) (1 + [`HARD_CORE_MARGIN`]);
//! the step delta adapts so that about 40 % of the moves are kept. Moves keep every pair
//! at least d apart and d only grows, so the spheres never overlap. The run ends when d
//! reaches the target, or fails when d has grown by less than 1e-6 (relative) over
//! [`STALL_SWEEPS`] sweeps or [`MAX_SWEEPS`] are spent: the fraction is then beyond what
//! the growth reaches (about 0.5 without gap; random close packing is 0.64).
//!
//! This is the Monte Carlo counterpart of the Lubachevsky-Stillinger growth of the plane
//! cells (which is event-driven): both grow the hard cores of a fluid of spheres in
//! motion until the target fraction. Same seed and inputs, same centres bit for bit on a
//! platform (the arithmetic is sequential; the box side and radius take a cube root).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::core::box_cell::{BoxCell, Sphere};
use crate::core::error::{require_positive, Error, Result};
use crate::stages::packing::radii::Rng;

use super::HARD_CORE_MARGIN;

/// Sweeps without growth (relative 1e-6) after which the growth gives up as jammed.
pub const STALL_SWEEPS: usize = 2_000;

/// Sweep budget of the growth.
pub const MAX_SWEEPS: usize = 200_000;

/// What [`random_spheres`] is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpheres {
    /// Sphere volume fraction f, in (0, [`RandomSpheres::fraction_limit`]).
    pub fraction: f64,
    /// Number n of spheres, >= 1.
    pub spheres: usize,
    /// Smallest gap g between two spheres, in sphere radii: every pair of centres is at
    /// least 2 r + g r apart (minimum image). 0 allows touching spheres.
    pub min_gap: f64,
    /// Seed of the geometry.
    pub seed: u64,
}

impl RandomSpheres {
    /// Largest fraction the gap allows: the hard cores of diameter 2 r (1 + g/2) fill
    /// f (1 + g/2)^3 of the box, which must stay below random close packing, 0.64 (below
    /// the simple cubic touching fraction pi/6 for one sphere, which may not meet its
    /// own copies). The growth reaches less: about 0.5 without gap.
    pub fn fraction_limit(&self) -> f64 {
        let close = if self.spheres == 1 {
            std::f64::consts::PI / 6.0
        } else {
            0.64
        };
        close / (1.0 + 0.5 * self.min_gap).powi(3)
    }

    /// Checks n >= 1, g >= 0 and 0 < f < [`Self::fraction_limit`].
    pub fn validate(&self) -> Result<()> {
        if self.spheres == 0 {
            return Err(Error::invalid(
                "a random sphere box needs at least one sphere, got 0",
            ));
        }
        if !(self.min_gap.is_finite() && self.min_gap >= 0.0) {
            return Err(Error::invalid(format!(
                "the smallest gap between spheres must be finite and >= 0 (in radii), got {}",
                self.min_gap
            )));
        }
        let limit = self.fraction_limit();
        if !(self.fraction.is_finite() && self.fraction > 0.0 && self.fraction < limit) {
            return Err(Error::invalid(format!(
                "sphere fraction {} impossible with a gap of {} radii: it must lie in \
                 (0, {limit:.4}), below {} reduced by (1 + g/2)^3",
                self.fraction,
                self.min_gap,
                if self.spheres == 1 {
                    "the touching fraction of one sphere, pi/6"
                } else {
                    "random close packing, 0.64"
                }
            )));
        }
        Ok(())
    }
}

/// A random sphere box and how it was grown.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomBox {
    /// The cube with its n spheres.
    pub cell: BoxCell,
    /// Monte Carlo sweeps of the growth.
    pub sweeps: usize,
    /// Fraction of the tried moves that were kept.
    pub acceptance: f64,
    /// Wall-clock time of the generation (s); the only field that varies between runs.
    pub seconds: f64,
}

/// `spec.spheres` equal spheres at fraction `spec.fraction` in the periodic cube of side
/// `side` (m), pairwise at least 2 r (1 + g/2) apart, r = side (3 f / (4 pi n))^(1/3)
/// (module documentation). Errors: an impossible request, or a growth that stalls.
pub fn random_spheres(side: f64, spec: &RandomSpheres) -> Result<RandomBox> {
    require_positive("side of the random sphere box", side)?;
    spec.validate()?;
    let start = Instant::now();
    let n = spec.spheres;
    let length = (n as f64).cbrt();
    let mut rng = Rng::new(spec.seed);
    let mut centres: Vec<[f64; 3]> = (0..n)
        .map(|_| [0; 3].map(|_| length * rng.uniform()))
        .collect();
    // The radius in units of the box side, shared by the box units and the metres.
    let unit_radius = (3.0 * spec.fraction / (4.0 * std::f64::consts::PI * n as f64)).cbrt();
    let radius_box = length * unit_radius;
    let target = 2.0 * radius_box * (1.0 + 0.5 * spec.min_gap) * (1.0 + HARD_CORE_MARGIN);
    let offset = |a: [f64; 3], b: [f64; 3]| -> f64 {
        let mut sum = 0.0;
        for k in 0..3 {
            let d = b[k] - a[k];
            let d = d - length * (d / length).round();
            sum += d * d;
        }
        sum.sqrt()
    };
    let smallest_distance = |centres: &[[f64; 3]]| -> f64 {
        let mut smallest = f64::INFINITY;
        for (i, a) in centres.iter().enumerate() {
            for b in &centres[i + 1..] {
                smallest = smallest.min(offset(*a, *b));
            }
        }
        smallest
    };
    // One sphere meets only its own copies, a period away.
    let mut core = if n == 1 {
        target
    } else {
        smallest_distance(&centres).min(target)
    };
    let mut step = 0.5;
    let (mut tried, mut kept) = (0u64, 0u64);
    let mut sweeps = 0;
    let mut last_growth = (0, core);
    while core < target {
        if sweeps >= MAX_SWEEPS || sweeps - last_growth.0 >= STALL_SWEEPS {
            let reached = spec.fraction * (core / target).powi(3);
            return Err(Error::numerical(format!(
                "the random growth of {n} spheres stalled at fraction {reached:.4} before \
                 reaching {} (gap {} radii, {sweeps} sweeps): lower the fraction or the gap, \
                 or try another seed",
                spec.fraction, spec.min_gap
            )));
        }
        let mut kept_now = 0u64;
        for i in 0..n {
            let trial: [f64; 3] = std::array::from_fn(|k| {
                let x = centres[i][k] + step * (2.0 * rng.uniform() - 1.0);
                x - length * (x / length).floor()
            });
            let clear = centres
                .iter()
                .enumerate()
                .all(|(j, c)| j == i || offset(trial, *c) >= core);
            if clear {
                centres[i] = trial;
                kept_now += 1;
            }
        }
        tried += n as u64;
        kept += kept_now;
        sweeps += 1;
        let rate = kept_now as f64 / n as f64;
        if rate < 0.3 {
            step *= 0.8;
        } else if rate > 0.5 {
            step = (step * 1.25).min(0.5 * length);
        }
        let grown = smallest_distance(&centres).min(target);
        if grown > core {
            if grown > last_growth.1 * (1.0 + 1e-6) {
                last_growth = (sweeps, grown);
            }
            core = grown;
        }
    }
    let to_metres = side / length;
    let radius = side * unit_radius;
    let spheres = centres
        .iter()
        .map(|c| Sphere {
            centre: c.map(|x| {
                let x = x * to_metres;
                let wrapped = x - side * (x / side).floor();
                if wrapped >= side {
                    0.0
                } else {
                    wrapped
                }
            }),
            radius,
        })
        .collect();
    let cell = BoxCell {
        periods: [side; 3],
        spheres,
    };
    cell.validate()?;
    Ok(RandomBox {
        cell,
        sweeps,
        acceptance: if tried > 0 {
            kept as f64 / tried as f64
        } else {
            1.0
        },
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The box has its fraction, keeps the gap between every pair (minimum image), and
    /// is the same for the same seed and different for another.
    #[test]
    fn random_spheres_have_their_fraction_and_gap_and_follow_their_seed() {
        let spec = RandomSpheres {
            fraction: 0.3,
            spheres: 20,
            min_gap: 0.1,
            seed: 3,
        };
        let a = random_spheres(2.0, &spec).unwrap();
        assert!((a.cell.fraction() - 0.3).abs() < 1e-12);
        let r = a.cell.spheres[0].radius;
        for (i, p) in a.cell.spheres.iter().enumerate() {
            for q in &a.cell.spheres[i + 1..] {
                assert!(a.cell.distance(p.centre, q.centre) >= 2.0 * r * (1.0 + 0.05));
            }
        }
        assert_eq!(a.cell, random_spheres(2.0, &spec).unwrap().cell);
        let other = RandomSpheres { seed: 4, ..spec };
        assert_ne!(a.cell, random_spheres(2.0, &other).unwrap().cell);
    }

    /// Impossible requests are refused before any growth.
    #[test]
    fn impossible_sphere_boxes_are_refused() {
        let spec = |fraction, spheres, min_gap| RandomSpheres {
            fraction,
            spheres,
            min_gap,
            seed: 1,
        };
        assert!(random_spheres(1.0, &spec(0.7, 10, 0.0)).is_err());
        assert!(random_spheres(1.0, &spec(0.3, 0, 0.0)).is_err());
        assert!(random_spheres(1.0, &spec(0.5, 10, 1.0)).is_err());
        assert!(random_spheres(1.0, &spec(0.3, 10, -1.0)).is_err());
        assert!(random_spheres(0.0, &spec(0.3, 10, 0.0)).is_err());
    }
}
