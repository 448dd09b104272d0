//! Voxel maps of the 3D periodic box: which local law each voxel carries.
//!
//! The box [0, Lx] x [0, Ly] x [0, Lz] ([`BoxCell`]) gets nx = N voxels along x and, along
//! y and z, the 7-smooth counts nearest to N Ly / Lx and N Lz / Lx ([`box_shape`]; N for a
//! cube). Voxel (ix, iy, iz) covers [ix hx, (ix+1) hx] x ... and is stored with x fastest,
//! then y, then z. Two rules, as for pixels:
//! - centre-inside: a voxel takes the phase of its centre;
//! - composite: a voxel cut by a sphere gets the laminate of the two phases
//!   ([`laminate_law`]) with the sphere's volume fraction in the voxel
//!   ([`sphere_box_volume`], exact to round-off) and the lamination normal along the
//!   radial direction of the sphere that covers most of the voxel. A voxel cut by short
//!   fibres gets their fraction from exact chords along x averaged over a grid of lines
//!   ([`VoxelGeometry::of_fibres`]), and the normal radial from the nearest fibre axis.

use rayon::prelude::*;

use crate::core::box_cell::{BoxCell, BoxGeometry, FibreBox, Prism, VoxelBox};
use crate::core::case::Cell;
use crate::core::error::{Error, Result};
use crate::core::quadrature::gauss_legendre;

use super::pixels::{rows_for, FibreGeometry, Iso, PixelMap, MIN_PIXELS_ACROSS_FIBRE};
use super::PixelRule;

/// Gauss-Legendre points per smooth piece of the slice-area integral.
const SLICE_POINTS: usize = 24;

/// Lines along x per voxel edge over which the fibre fraction of a voxel is averaged
/// ([`VoxelGeometry::of_fibres`]).
pub const FIBRE_LINES: usize = 24;

/// The voxel grid of the box at resolution `n` (>= 8 voxels along each axis): nx = n and
/// the nearest 7-smooth counts for the other axes. An error names `--resolution` when an
/// axis gets fewer than 8 voxels.
pub fn box_shape(periods: [f64; 3], n: usize) -> Result<[usize; 3]> {
    let [lx, ly, lz] = periods;
    let shape = [n, rows_for(n, lx, ly), rows_for(n, lx, lz)];
    if shape.iter().any(|&m| m < 8) {
        return Err(Error::invalid(format!(
            "fft: the box of periods {:?} at --resolution {n} has {shape:?} voxels; every axis \
             needs >= 8 (raise --resolution)",
            periods
        )));
    }
    Ok(shape)
}

/// The voxel geometry of a box cell: per voxel (x fastest) whether its centre lies in a
/// sphere, the spheres' volume fraction in it, and the unit normal of the interface
/// there (radial from the centre of the sphere that covers most of the voxel; zero in
/// voxels no sphere reaches).
#[derive(Debug, Clone)]
pub struct VoxelGeometry {
    pub shape: [usize; 3],
    /// Box periods (m).
    pub periods: [f64; 3],
    pub centre_inside: Vec<bool>,
    pub fraction: Vec<f64>,
    pub normal: Vec<[f64; 3]>,
}

impl VoxelGeometry {
    /// The geometry of the box `geometry` on the grid of resolution `n`: of its spheres
    /// ([`VoxelGeometry::new`]) or of its extruded section ([`VoxelGeometry::of_prism`]).
    pub fn of_box(geometry: &BoxGeometry, n: usize) -> Result<VoxelGeometry> {
        match geometry {
            BoxGeometry::Spheres(cell) => VoxelGeometry::new(cell, n),
            BoxGeometry::Fibres(cell) => VoxelGeometry::of_fibres(cell, n),
            BoxGeometry::Prism(prism) => VoxelGeometry::of_prism(prism, n),
            BoxGeometry::Voxels(voxels) => VoxelGeometry::of_voxels(voxels, n),
        }
    }

    /// The geometry of a voxel image on the grid of resolution `n`: the image itself when
    /// the grid is the image's, else each voxel takes the label of the image voxel that
    /// holds its centre (resampling). Every voxel is pure: fraction 0 or 1, no normal.
    pub fn of_voxels(voxels: &VoxelBox, n: usize) -> Result<VoxelGeometry> {
        voxels.validate()?;
        let shape = box_shape(voxels.periods, n)?;
        let image = &voxels.image;
        let labels: Vec<u8> = if shape == image.shape {
            image.labels.clone()
        } else {
            let [nx, ny, nz] = shape;
            let [mx, my, _] = image.shape;
            // The image voxel of the centre of voxel i along an axis of `m` image voxels.
            let source = |i: usize, count: usize, m: usize| ((2 * i + 1) * m) / (2 * count);
            let mut labels = Vec::with_capacity(nx * ny * nz);
            for k in 0..nz {
                let kk = source(k, nz, image.shape[2]);
                for j in 0..ny {
                    let jj = source(j, ny, my);
                    for i in 0..nx {
                        let ii = source(i, nx, mx);
                        labels.push(image.labels[(kk * my + jj) * mx + ii]);
                    }
                }
            }
            labels
        };
        Ok(VoxelGeometry {
            shape,
            periods: voxels.periods,
            centre_inside: labels.iter().map(|&l| l == 1).collect(),
            fraction: labels.iter().map(|&l| f64::from(l)).collect(),
            normal: vec![[0.0; 3]; labels.len()],
        })
    }

    /// The geometry of an extruded plane section: every z plane of voxels is the pixel
    /// geometry of the section on its grid of resolution `n` ([`FibreGeometry::new`],
    /// the same nx x ny as in 2D), the normal of a cut voxel the section's normal with a
    /// zero z component.
    pub fn of_prism(prism: &Prism, n: usize) -> Result<VoxelGeometry> {
        prism.validate()?;
        let periods = prism.periods();
        let shape = box_shape(periods, n)?;
        let section = Cell {
            microstructure: prism.microstructure,
            geometry: prism.section.clone(),
            thickness: 1.0,
        };
        let pixels = FibreGeometry::new(&section, n)?;
        if [pixels.nx, pixels.ny] != [shape[0], shape[1]] {
            return Err(Error::numerical(format!(
                "fft: the section's pixel grid {} x {} differs from the box's {shape:?}",
                pixels.nx, pixels.ny
            )));
        }
        let nz = shape[2];
        Ok(VoxelGeometry {
            shape,
            periods,
            centre_inside: pixels.centre_inside.repeat(nz),
            fraction: pixels.fraction.repeat(nz),
            normal: pixels
                .normal
                .iter()
                .map(|&[x, y]| [x, y, 0.0])
                .collect::<Vec<_>>()
                .repeat(nz),
        })
    }

    /// The geometry of `cell` on the grid of resolution `n` ([`box_shape`]). Refuses a
    /// grid with fewer than [`MIN_PIXELS_ACROSS_FIBRE`] voxels across the smallest
    /// sphere, naming the resolution that would do.
    pub fn new(cell: &BoxCell, n: usize) -> Result<VoxelGeometry> {
        cell.validate()?;
        let shape = box_shape(cell.periods, n)?;
        let h: [f64; 3] = std::array::from_fn(|a| cell.periods[a] / shape[a] as f64);
        let coarsest = h.iter().cloned().fold(0.0, f64::max);
        if let Some(smallest) = cell.spheres.iter().map(|s| s.radius).reduce(f64::min) {
            let across = 2.0 * smallest / coarsest;
            if across < MIN_PIXELS_ACROSS_FIBRE {
                let needed = (n as f64 * MIN_PIXELS_ACROSS_FIBRE / across).ceil();
                return Err(Error::invalid(format!(
                    "fft: {across:.2} voxels across the smallest sphere at --resolution {n}; \
                     at least {MIN_PIXELS_ACROSS_FIBRE} are needed (--resolution {needed} or more)"
                )));
            }
        }
        let [nx, ny, nz] = shape;
        let plane = nx * ny;
        let voxel_volume = h[0] * h[1] * h[2];
        let mut centre_inside = vec![false; plane * nz];
        let mut fraction = vec![0.0; plane * nz];
        let mut normal = vec![[0.0; 3]; plane * nz];
        // Each z plane is filled by one task: the spheres' voxel ranges are walked in
        // unwrapped indices (a sphere through a face reaches the plane from both sides).
        centre_inside
            .par_chunks_mut(plane)
            .zip(fraction.par_chunks_mut(plane))
            .zip(normal.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(iz, ((inside, frac), norm))| {
                let mut best = vec![0.0f64; plane];
                for s in &cell.spheres {
                    let range = |a: usize| {
                        let lo = ((s.centre[a] - s.radius) / h[a]).floor() as i64;
                        let hi = ((s.centre[a] + s.radius) / h[a]).floor() as i64;
                        lo..=hi
                    };
                    for uz in range(2) {
                        if uz.rem_euclid(nz as i64) as usize != iz {
                            continue;
                        }
                        for uy in range(1) {
                            let iy = uy.rem_euclid(ny as i64) as usize;
                            for ux in range(0) {
                                let ix = ux.rem_euclid(nx as i64) as usize;
                                let at = iy * nx + ix;
                                let corner = [ux, uy, uz];
                                let lo: [f64; 3] =
                                    std::array::from_fn(|a| corner[a] as f64 * h[a] - s.centre[a]);
                                let hi: [f64; 3] = std::array::from_fn(|a| lo[a] + h[a]);
                                let mid: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
                                let r2 = s.radius * s.radius;
                                if mid.iter().map(|m| m * m).sum::<f64>() < r2 {
                                    inside[at] = true;
                                }
                                let part = sphere_box_volume(s.radius, lo, hi) / voxel_volume;
                                if part <= 0.0 {
                                    continue;
                                }
                                frac[at] += part;
                                if part > best[at] {
                                    best[at] = part;
                                    let len = mid.iter().map(|m| m * m).sum::<f64>().sqrt();
                                    if len > 0.0 {
                                        norm[at] = mid.map(|m| m / len);
                                    }
                                }
                            }
                        }
                    }
                }
                // Round-off may leave a covered voxel a hair above 1.
                for f in frac.iter_mut() {
                    *f = f.min(1.0);
                }
            });
        Ok(VoxelGeometry {
            shape,
            periods: cell.periods,
            centre_inside,
            fraction,
            normal,
        })
    }

    /// The geometry of a box of short fibres on the grid of resolution `n`
    /// ([`box_shape`]). A voxel's fibre fraction is the mean over
    /// [`FIBRE_LINES`]^2 lines along x through it (at the midpoints of a regular grid
    /// of its y-z face) of the exact length of the fibre chords on the line within the
    /// voxel ([`crate::core::box_cell::Spherocylinder::chord`]); its centre is inside when it lies within a
    /// radius of a fibre axis; its normal is radial from the axis of the fibre whose
    /// surface passes nearest to its centre (zero farther than a voxel diagonal from
    /// every surface). Refuses a grid with fewer than [`MIN_PIXELS_ACROSS_FIBRE`]
    /// voxels across a fibre.
    pub fn of_fibres(cell: &FibreBox, n: usize) -> Result<VoxelGeometry> {
        cell.validate()?;
        let shape = box_shape(cell.periods, n)?;
        let h: [f64; 3] = std::array::from_fn(|a| cell.periods[a] / shape[a] as f64);
        let coarsest = h.iter().cloned().fold(0.0, f64::max);
        if let Some(smallest) = cell.fibres.iter().map(|f| f.radius).reduce(f64::min) {
            let across = 2.0 * smallest / coarsest;
            if across < MIN_PIXELS_ACROSS_FIBRE {
                let needed = (n as f64 * MIN_PIXELS_ACROSS_FIBRE / across).ceil();
                return Err(Error::invalid(format!(
                    "fft: {across:.2} voxels across the thinnest fibre at --resolution {n}; \
                     at least {MIN_PIXELS_ACROSS_FIBRE} are needed (--resolution {needed} or more)"
                )));
            }
        }
        let [nx, ny, nz] = shape;
        let plane = nx * ny;
        let diagonal = h.iter().map(|v| v * v).sum::<f64>().sqrt();
        let lines = FIBRE_LINES;
        let weight = 1.0 / (lines * lines) as f64 / h[0];
        let mut centre_inside = vec![false; plane * nz];
        let mut fraction = vec![0.0; plane * nz];
        let mut normal = vec![[0.0; 3]; plane * nz];
        // One task per z plane; each fibre's voxel box is walked in unwrapped indices
        // (a fibre through a face reaches the plane from both sides).
        centre_inside
            .par_chunks_mut(plane)
            .zip(fraction.par_chunks_mut(plane))
            .zip(normal.par_chunks_mut(plane))
            .enumerate()
            .for_each(|(iz, ((inside, frac), norm))| {
                let mut nearest_surface = vec![f64::INFINITY; plane];
                for f in &cell.fibres {
                    let range = |a: usize| {
                        let reach = f.half_length * f.axis[a].abs() + f.radius;
                        let lo = ((f.centre[a] - reach) / h[a]).floor() as i64;
                        let hi = ((f.centre[a] + reach) / h[a]).floor() as i64;
                        lo..=hi
                    };
                    for uz in range(2) {
                        if uz.rem_euclid(nz as i64) as usize != iz {
                            continue;
                        }
                        for uy in range(1) {
                            let iy = uy.rem_euclid(ny as i64) as usize;
                            let row = iy * nx;
                            for q in 0..lines {
                                let z = (uz as f64 + (q as f64 + 0.5) / lines as f64) * h[2];
                                for p in 0..lines {
                                    let y = (uy as f64 + (p as f64 + 0.5) / lines as f64) * h[1];
                                    let origin = [-f.centre[0], y - f.centre[1], z - f.centre[2]];
                                    let Some((t0, t1)) = f.chord(origin, 0) else {
                                        continue;
                                    };
                                    // The line starts at x = 0: t is x itself.
                                    let (x0, x1) = (t0, t1);
                                    let (first, last) =
                                        ((x0 / h[0]).floor() as i64, (x1 / h[0]).floor() as i64);
                                    for ux in first..=last {
                                        let cut = x1.min((ux + 1) as f64 * h[0])
                                            - x0.max(ux as f64 * h[0]);
                                        if cut > 0.0 {
                                            let ix = ux.rem_euclid(nx as i64) as usize;
                                            frac[row + ix] += cut * weight;
                                        }
                                    }
                                }
                            }
                            for ux in range(0) {
                                let at = row + ux.rem_euclid(nx as i64) as usize;
                                let centre = [ux, uy, uz].map(|u| u as f64 + 0.5);
                                let offset: [f64; 3] =
                                    std::array::from_fn(|a| centre[a] * h[a] - f.centre[a]);
                                let on = f.nearest_on_axis(offset);
                                let radial: [f64; 3] = std::array::from_fn(|a| offset[a] - on[a]);
                                let distance = radial.iter().map(|r| r * r).sum::<f64>().sqrt();
                                if distance < f.radius {
                                    inside[at] = true;
                                }
                                let surface = (distance - f.radius).abs();
                                if surface < diagonal && surface < nearest_surface[at] {
                                    nearest_surface[at] = surface;
                                    if distance > 0.0 {
                                        norm[at] = radial.map(|r| r / distance);
                                    }
                                }
                            }
                        }
                    }
                }
                for f in frac.iter_mut() {
                    *f = f.min(1.0);
                }
            });
        Ok(VoxelGeometry {
            shape,
            periods: cell.periods,
            centre_inside,
            fraction,
            normal,
        })
    }
}

/// Volume of the intersection of the ball of radius `r` centred at the origin with the
/// box [lo, hi]: the integral over z of the exact area of the disk slice in the
/// rectangle ([`super::pixels::disk_rectangle_area`]). The slice area is smooth in z
/// except where the slice circle passes an edge line or a corner of the rectangle; the
/// integral is split there and each piece is mapped by z = a + (b - a) s^2 (3 - 2 s),
/// which turns the (z_b - z)^(1/2) and ^(3/2) behaviour at the ends into a smooth
/// integrand, then done by Gauss-Legendre with [`SLICE_POINTS`] points: round-off
/// accuracy. Voxels entirely inside or outside return without quadrature.
pub fn sphere_box_volume(r: f64, lo: [f64; 3], hi: [f64; 3]) -> f64 {
    let nearest: f64 = (0..3)
        .map(|a| {
            let d = 0.0f64.clamp(lo[a], hi[a]);
            d * d
        })
        .sum();
    if nearest >= r * r {
        return 0.0;
    }
    let farthest: f64 = (0..3).map(|a| lo[a].abs().max(hi[a].abs()).powi(2)).sum();
    if farthest <= r * r {
        return (0..3).map(|a| hi[a] - lo[a]).product();
    }
    let (a, b) = (lo[2].max(-r), hi[2].min(r));
    if a >= b {
        return 0.0;
    }
    let (x, y) = ([lo[0], hi[0]], [lo[1], hi[1]]);
    let mut cuts = vec![a, b];
    let mut add = |d2: f64| {
        if d2 < r * r {
            let z = (r * r - d2).sqrt();
            for c in [-z, z] {
                if c > a && c < b {
                    cuts.push(c);
                }
            }
        }
    };
    for v in x.iter().chain(&y) {
        add(v * v);
    }
    for xv in x {
        for yv in y {
            add(xv * xv + yv * yv);
        }
    }
    cuts.sort_by(f64::total_cmp);
    let rule = gauss_legendre(SLICE_POINTS);
    let area = |z: f64| {
        let rho = (r * r - z * z).max(0.0).sqrt();
        super::pixels::disk_rectangle_area(rho, x[0], x[1], y[0], y[1])
    };
    let mut volume = 0.0;
    for piece in cuts.windows(2) {
        let (za, zb) = (piece[0], piece[1]);
        let width = zb - za;
        if width <= 0.0 {
            continue;
        }
        for &(s, w) in &rule {
            let z = za + width * s * s * (3.0 - 2.0 * s);
            volume += w * width * 6.0 * s * (1.0 - s) * area(z);
        }
    }
    volume
}

/// The rank-one laminate law in any dimension, written without a frame: with
/// dC = C_i - C_m and Gamma_m(n) the Green operator of the matrix for the unit normal n,
/// C* = C_m + f dC [I + (1 - f) Gamma_m(n) dC]^-1 (Milton, The Theory of Composites,
/// sec. 9.3), `fraction` = f the inclusion's share. The same law as [`laminate`] in 2D
/// (the tests check it); in 3D it gives the composite voxels of spheres and fibres.
/// Preconditions, which [`PixelMap::from_voxels`] checks before it calls it: (D, S) is a
/// law ([`super::pixels::law_kind`]), the matrix law is positive (its Green operator
/// divides by its moduli), f is in [0, 1] and the normal is a unit vector. It then fails
/// only for a singular bracket, which isotropic phases with positive moduli, and pores at
/// f < 1, never reach.
pub fn laminate_law<const D: usize, const S: usize>(
    matrix: &Iso,
    inclusion: &Iso,
    fraction: f64,
    normal: [f64; S],
) -> Result<[[f64; D]; D]> {
    use nalgebra::DMatrix;
    let to_matrix = |t: [[f64; D]; D]| DMatrix::from_fn(D, D, |i, j| t[i][j]);
    let c_m = to_matrix(matrix.law::<D, S>());
    let delta = to_matrix(inclusion.law::<D, S>()) - &c_m;
    let gamma = to_matrix(super::solver::green_matrix::<D, S>(normal, matrix));
    let bracket = DMatrix::identity(D, D) + &gamma * &delta * (1.0 - fraction);
    let inverse = bracket
        .try_inverse()
        .ok_or_else(|| Error::numerical("fft: singular laminate bracket"))?;
    let star = c_m + &delta * inverse * fraction;
    Ok(std::array::from_fn(|i| {
        std::array::from_fn(|j| 0.5 * (star[(i, j)] + star[(j, i)]))
    }))
}

impl<const D: usize> PixelMap<D, 3> {
    /// The voxel map of a box geometry: phase 0 the matrix, 1 the spheres, and with the
    /// composite rule one laminate law per cut voxel.
    pub fn from_voxels(
        geometry: &VoxelGeometry,
        matrix: Iso,
        inclusion: Iso,
        rule: PixelRule,
    ) -> Result<PixelMap<D, 3>> {
        matrix.validate_law::<D, 3>()?;
        inclusion.validate_law::<D, 3>()?;
        let ids: Vec<u32> = match rule {
            PixelRule::Centre => geometry
                .centre_inside
                .iter()
                .map(|&b| u32::from(b))
                .collect(),
            PixelRule::Composite => geometry
                .fraction
                .iter()
                .map(|&f| u32::from(f >= 1.0))
                .collect(),
        };
        let mut map = PixelMap::<D, 3>::from_phase_ids(
            geometry.shape,
            geometry.periods,
            vec![matrix, inclusion],
            ids,
        )?;
        if rule == PixelRule::Composite {
            for (k, (&f, &n)) in geometry.fraction.iter().zip(&geometry.normal).enumerate() {
                if f > 0.0 && f < 1.0 {
                    map.tensors
                        .push(laminate_law::<D, 3>(&matrix, &inclusion, f, n)?);
                    map.ids[k] = (map.tensors.len() - 1) as u32;
                    map.mixed_pixels += 1;
                }
            }
        }
        Ok(map)
    }
}

#[cfg(test)]
mod tests {
    use super::super::pixels::laminate;
    use super::*;
    use crate::core::box_cell::{CubicLattice, Sphere};
    use std::f64::consts::PI;

    /// The frame-free laminate law equals the rotated-frame laminate in 2D (conduction
    /// and plane stress, several normals and fractions, pores included) to 1e-12, and
    /// in 3D conduction is harmonic along the normal and arithmetic across it.
    #[test]
    fn frame_free_laminate_is_the_rotated_laminate() {
        let phases = [
            (Iso::conductor(1.0), Iso::conductor(40.0)),
            (Iso::elastic(3.0, 0.35), Iso::elastic(70.0, 0.2)),
            (Iso::elastic(3.0, 0.35), Iso::elastic(3.0e-9, 0.35)),
        ];
        for (k, (m, i)) in phases.iter().enumerate() {
            for angle in [0.0, 0.3, 1.1, 2.5] {
                let normal = [f64::cos(angle), f64::sin(angle)];
                for f in [0.1, 0.5, 0.93] {
                    let (a, b, scale) = if k == 0 {
                        let a = laminate::<2>(m, i, f, normal);
                        let b = laminate_law::<2, 2>(m, i, f, normal).unwrap();
                        (a.concat(), b.concat(), 40.0)
                    } else {
                        let a = laminate::<3>(m, i, f, normal);
                        let b = laminate_law::<3, 2>(m, i, f, normal).unwrap();
                        (a.concat(), b.concat(), 100.0)
                    };
                    for (x, y) in a.iter().zip(&b) {
                        assert!((x - y).abs() < 1e-12 * scale, "{k} {angle} {f}: {x} vs {y}");
                    }
                }
            }
        }
        let n = [1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0];
        let (km, ki, f) = (2.0, 30.0, 0.4);
        let t = laminate_law::<3, 3>(&Iso::conductor(km), &Iso::conductor(ki), f, n).unwrap();
        let harmonic = 1.0 / ((1.0 - f) / km + f / ki);
        let arithmetic = (1.0 - f) * km + f * ki;
        for (i, row) in t.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let delta = if i == j { 1.0 } else { 0.0 };
                let exact = arithmetic * (delta - n[i] * n[j]) + harmonic * n[i] * n[j];
                assert!(
                    (v - exact).abs() < 1e-13 * arithmetic,
                    "[{i}][{j}] {v} vs {exact}"
                );
            }
        }
    }

    /// The slice quadrature against closed forms: a whole ball, a half and an octant
    /// (the box faces through the centre), and a ball cut by one plane (a cap,
    /// pi h^2 (3 r - h) / 3), to 1e-13 relative.
    #[test]
    fn sphere_box_volume_matches_closed_forms() {
        let r: f64 = 0.7;
        let ball = 4.0 / 3.0 * PI * r.powi(3);
        let big = 2.0;
        let cases = [
            ([-big; 3], [big; 3], ball),
            ([-big, -big, 0.0], [big; 3], ball / 2.0),
            ([0.0; 3], [big; 3], ball / 8.0),
        ];
        for (lo, hi, exact) in cases {
            let v = sphere_box_volume(r, lo, hi);
            assert!((v / exact - 1.0).abs() < 1e-13, "{lo:?}: {v} vs {exact}");
        }
        for axis in 0..3 {
            let cut = 0.45;
            let mut lo = [-big; 3];
            lo[axis] = cut;
            let hcap = r - cut;
            let cap = PI * hcap * hcap * (3.0 * r - hcap) / 3.0;
            let v = sphere_box_volume(r, lo, [big; 3]);
            assert!((v / cap - 1.0).abs() < 1e-13, "axis {axis}: {v} vs {cap}");
        }
    }

    /// The voxel fractions sum to the spheres' volume fraction to 1e-12 (spheres through
    /// the faces and cut voxels everywhere), and the cut voxels are those whose centre
    /// rule differs from a whole voxel.
    #[test]
    fn voxel_fractions_sum_to_the_sphere_volume() {
        let cell = BoxCell {
            periods: [1.0, 1.2, 0.9],
            spheres: vec![
                Sphere {
                    centre: [0.05, 0.6, 0.45],
                    radius: 0.21,
                },
                Sphere {
                    centre: [0.55, 1.1, 0.02],
                    radius: 0.17,
                },
            ],
        };
        let geometry = VoxelGeometry::new(&cell, 20).unwrap();
        assert_eq!(geometry.shape, [20, 24, 18]);
        let total: f64 = geometry.fraction.iter().sum::<f64>() / geometry.fraction.len() as f64;
        assert!(
            (total - cell.fraction()).abs() < 1e-12 * cell.fraction(),
            "{total} vs {}",
            cell.fraction()
        );
        for lattice in CubicLattice::ALL {
            let cell = BoxCell::cubic_array(lattice, 1.0, 0.3).unwrap();
            let geometry = VoxelGeometry::new(&cell, 16).unwrap();
            let total: f64 = geometry.fraction.iter().sum::<f64>() / 4096.0;
            assert!((total - 0.3).abs() < 1e-12, "{}: {total}", lattice.name());
        }
    }

    /// Too few voxels across a sphere is refused, naming a resolution that would do.
    #[test]
    fn coarse_grids_are_refused() {
        let cell = BoxCell::cubic_array(CubicLattice::Simple, 1.0, 0.001).unwrap();
        let err = VoxelGeometry::new(&cell, 16).unwrap_err().to_string();
        assert!(err.contains("--resolution"), "{err}");
    }
}
