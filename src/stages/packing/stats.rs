//! Measured statistics of a packing: compacity, contact network, rattlers, fabric.

use super::grid::Grid;
use super::PackingStats;

/// Contact network of a packing with the contact rule gap < `tolerance` (m).
#[derive(Debug, Clone, Default)]
pub struct ContactNetwork {
    /// Disk-disk contacts (i < j).
    pub pairs: Vec<(usize, usize)>,
    /// Wall contacts per disk (0..=4 walls within the tolerance).
    pub wall_contacts: Vec<u8>,
    /// Rattler flags: disks left with fewer than 3 contacts (walls included) after the
    /// iterative removal of rattlers.
    pub rattler: Vec<bool>,
}

/// Finds the contacts (gap = d_ij - r_i - r_j < tolerance; a wall contact when the gap
/// to the wall is below the tolerance) and the rattlers: a frictionless disk needs at
/// least 3 contacts (d + 1 in 2D) to be held, so disks with fewer than 3 contacts with
/// walls or non-rattlers are removed repeatedly until none is left.
pub fn contact_network(
    side: f64,
    centres: &[[f64; 2]],
    radii: &[f64],
    tolerance: f64,
) -> ContactNetwork {
    let n = centres.len();
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let mut grid = Grid::new(side, 2.0 * r_max + tolerance);
    grid.rebuild(centres);
    let mut pairs = Vec::new();
    grid.for_each_pair(|i, j| {
        let dx = centres[j][0] - centres[i][0];
        let dy = centres[j][1] - centres[i][1];
        let d = (dx * dx + dy * dy).sqrt();
        if d - radii[i] - radii[j] < tolerance {
            pairs.push((i.min(j), i.max(j)));
        }
    });
    pairs.sort_unstable();
    let wall_contacts: Vec<u8> = centres
        .iter()
        .zip(radii)
        .map(|(p, &r)| {
            [p[0], p[1], side - p[0], side - p[1]]
                .iter()
                .filter(|&&w| w - r < tolerance)
                .count() as u8
        })
        .collect();
    let mut rattler = vec![false; n];
    loop {
        let mut count: Vec<usize> = wall_contacts.iter().map(|&w| w as usize).collect();
        for &(i, j) in &pairs {
            if !rattler[i] && !rattler[j] {
                count[i] += 1;
                count[j] += 1;
            }
        }
        let mut changed = false;
        for i in 0..n {
            if !rattler[i] && count[i] < 3 {
                rattler[i] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    ContactNetwork {
        pairs,
        wall_contacts,
        rattler,
    }
}

/// Mean coordination (disk-disk contacts between non-rattlers per non-rattler), number
/// of rattlers and fabric tensor of the unit normals of those contacts.
pub fn coordination(centres: &[[f64; 2]], network: &ContactNetwork) -> (f64, usize, [[f64; 2]; 2]) {
    let rattlers = network.rattler.iter().filter(|&&r| r).count();
    let mut fabric = [[0.0; 2]; 2];
    let mut count = 0usize;
    for &(i, j) in &network.pairs {
        if network.rattler[i] || network.rattler[j] {
            continue;
        }
        let dx = centres[j][0] - centres[i][0];
        let dy = centres[j][1] - centres[i][1];
        let d = (dx * dx + dy * dy).sqrt();
        let (nx, ny) = (dx / d, dy / d);
        fabric[0][0] += nx * nx;
        fabric[0][1] += nx * ny;
        fabric[1][1] += ny * ny;
        count += 1;
    }
    if count > 0 {
        for row in fabric.iter_mut() {
            for v in row.iter_mut() {
                *v /= count as f64;
            }
        }
    }
    fabric[1][0] = fabric[0][1];
    let held = centres.len() - rattlers;
    let z = if held > 0 {
        2.0 * count as f64 / held as f64
    } else {
        0.0
    };
    (z, rattlers, fabric)
}

/// Largest relative overlap: max over disk pairs of (r_i + r_j - d_ij) / min(r_i, r_j)
/// and over walls of (r_i - wall distance) / r_i; 0 when nothing overlaps.
pub fn max_overlap(side: f64, centres: &[[f64; 2]], radii: &[f64]) -> f64 {
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let mut grid = Grid::new(side, 2.0 * r_max);
    grid.rebuild(centres);
    let mut worst: f64 = 0.0;
    grid.for_each_pair(|i, j| {
        let dx = centres[j][0] - centres[i][0];
        let dy = centres[j][1] - centres[i][1];
        let d = (dx * dx + dy * dy).sqrt();
        worst = worst.max((radii[i] + radii[j] - d) / radii[i].min(radii[j]));
    });
    for (p, &r) in centres.iter().zip(radii) {
        let wall = p[0].min(p[1]).min(side - p[0]).min(side - p[1]);
        worst = worst.max((r - wall) / r);
    }
    worst
}

/// Eigenvalues (ascending) of a symmetric 2x2 tensor.
pub use crate::core::geometry::symmetric_eigenvalues as eigenvalues;

/// Fills the geometric fields of [`PackingStats`] (compacity, coordination, rattlers,
/// CV, mean radius, fabric, max overlap) for contact tolerance `tolerance` (m).
pub fn measure(side: f64, centres: &[[f64; 2]], radii: &[f64], tolerance: f64) -> PackingStats {
    let n = radii.len();
    let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let mean = radii.iter().sum::<f64>() / n as f64;
    let var = radii.iter().map(|r| (r - mean) * (r - mean)).sum::<f64>() / n as f64;
    let network = contact_network(side, centres, radii, tolerance);
    let (z, rattlers, fabric) = coordination(centres, &network);
    PackingStats {
        particles: n,
        compacity: area / (side * side),
        coordination_contacts: z,
        rattlers,
        contact_tolerance: tolerance,
        cv: var.sqrt() / mean,
        mean_radius: mean,
        fabric,
        max_overlap: max_overlap(side, centres, radii),
        ..Default::default()
    }
}
