//! A stand-in packing for tests and benchmarks: a jittered grid whose radii are grown
//! greedily until they touch. It is NOT the Lubachevsky-Stillinger packing of
//! [`crate::stages::packing`]; it has exact contacts (gap 0 to round-off), no overlap, every disk
//! inside the square, and polydisperse radii.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use crate::core::error::{require_positive, Error, Result};
use crate::stages::packing::{Packing, PackingStats};

/// Uniform in [0, 1) with 53 random bits.
fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `per_side^2` disks in [0, L]^2: centres on the grid of spacing h = L / per_side,
/// jittered uniformly by up to `jitter * h` in each direction (jitter in [0, 0.5));
/// radii assigned in index order as r_i = min(u_i d_ij over unassigned neighbours j,
/// d_ij - r_j over assigned ones, the distances to the walls), u_i uniform in
/// [0.3, 0.7]. So many pairs touch exactly and none overlap. Deterministic in `seed`.
pub fn synthetic_packing(per_side: usize, side: f64, jitter: f64, seed: u64) -> Result<Packing> {
    require_positive("side L", side)?;
    if per_side == 0 {
        return Err(Error::invalid("synthetic packing needs per_side >= 1"));
    }
    if !(jitter.is_finite() && (0.0..0.5).contains(&jitter)) {
        return Err(Error::invalid(format!(
            "jitter must lie in [0, 0.5), got {jitter}"
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let m = per_side;
    let h = side / m as f64;
    let mut centres = Vec::with_capacity(m * m);
    for b in 0..m {
        for a in 0..m {
            let x = (a as f64 + 0.5 + jitter * (2.0 * uniform(&mut rng) - 1.0)) * h;
            let y = (b as f64 + 0.5 + jitter * (2.0 * uniform(&mut rng) - 1.0)) * h;
            centres.push([x, y]);
        }
    }
    let fractions: Vec<f64> = (0..m * m).map(|_| 0.3 + 0.4 * uniform(&mut rng)).collect();
    let mut radii = vec![0.0; m * m];
    // The nearest neighbour is closer than 2 h, so r <= 2 h and a disk j can bind r_i
    // only when d_ij < r_i + r_j < 4 h: four rings of grid neighbours suffice.
    let reach = 4usize;
    for b in 0..m {
        for a in 0..m {
            let i = b * m + a;
            let p = centres[i];
            let mut r = p[0].min(side - p[0]).min(p[1]).min(side - p[1]);
            for bb in b.saturating_sub(reach)..=(b + reach).min(m - 1) {
                for aa in a.saturating_sub(reach)..=(a + reach).min(m - 1) {
                    let j = bb * m + aa;
                    if j == i {
                        continue;
                    }
                    let q = centres[j];
                    let d = super::length(q[0] - p[0], q[1] - p[1]);
                    let bound = if j < i {
                        d - radii[j]
                    } else {
                        fractions[i] * d
                    };
                    r = r.min(bound);
                }
            }
            radii[i] = r;
        }
    }
    let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let mean = radii.iter().sum::<f64>() / radii.len() as f64;
    let var = radii.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / radii.len() as f64;
    Ok(Packing {
        side,
        centres,
        radii,
        stats: PackingStats {
            particles: m * m,
            compacity: area / (side * side),
            contact_tolerance: 1e-9 * mean,
            cv: var.sqrt() / mean,
            mean_radius: mean,
            ..PackingStats::default()
        },
    })
}
