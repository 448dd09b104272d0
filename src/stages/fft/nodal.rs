//! The nodal discretization: multilinear finite elements on the pixel or voxel grid
//! (bilinear quadrilaterals in 2D, trilinear hexahedra in 3D), solved by conjugate
//! gradient preconditioned with the FFT inverse of the same elements' operator for a
//! homogeneous reference law (the Fourier-accelerated nodal solver of Leute, Ladecky,
//! Falsafi, Junge, Pastewka and Zeman 2022, J. Comput. Phys. 453; Ladecky et al. 2023,
//! Appl. Math. Comput. 446). One code serves both dimensions: `S` is the number of axes.
//!
//! Grid. Element (i, j[, k]) of the grid is the pixel or voxel
//! [i hx, (i+1) hx] x [j hy, (j+1) hy] (x [k hz, (k+1) hz]); the unknowns are the periodic
//! fluctuation of the temperature (1 per node) or of the displacement (S per node) at
//! the element corners, node (i, j[, k]) at (i hx, j hy[, k hz]), stored
//! `[line][component][x]` like every grid of the FFT stage. Corner a (0 <= a < 2^S) of an
//! element sits at offset bit s of a along axis s. Each element is integrated by the
//! 2^S-point Gauss rule, the points at 1/2 -+ 1/(2 sqrt 3) of the element side along
//! each axis, each of weight 1/2^S; point q sits at Gauss index bit s of q along axis s
//! and carries its own law (the laws of the sub-element it stands for, see
//! [`NodalLaws`]). The gradient at a point is sum_a u_a grad N_a, with the multilinear
//! shape functions N_a = prod_s (x_s or 1 - x_s) ([`ElementTable`]); the law vector is
//! that gradient, or the Mandel strain of the displacement gradient, plus the prescribed
//! mean E.
//!
//! The cell problem: minimize W(u) = sum_e sum_q 2^-S (E + B_q u) . L_q (E + B_q u) over
//! periodic u, i.e. K u = -B^T L E with K = sum_e sum_q 2^-S B_q^T L_q B_q. W is the
//! element sum of the energy density (the effective value times the element count at
//! the minimum), and the answer is the mean of the law's output, mean_e,q L_q (E + B_q u).
//!
//! Preconditioner: K_R, the same operator with the reference law R everywhere, is
//! diagonal in Fourier space: for the node mode u e^{i theta . n},
//! K_R(theta) = sum_q 2^-S B_q(theta)^H R B_q(theta), with B_q(theta) the point's gradient
//! of the corner values e^{i theta . a}. Full integration leaves no zero mode but the
//! constant: K_R(theta) is positive definite for theta != 0, and the mean (theta = 0) of
//! the preconditioned residual is set to zero. Since each point's energy is bounded by
//! the extreme eigenvalues of R^-1/2 L_q R^-1/2 times its reference energy, the spectrum
//! of K_R^-1 K lies in the range of those eigenvalues over the laws, and the spectral
//! floor of the energy stopping rule is the same as on the other grids.
//!
//! CG is the preconditioned CG on K u = b in the K_R^-1 inner product of residuals
//! (one matrix-free element pass and one forward and inverse transform per iteration).
//! Stopping rules: the energy bound of the shared CG stopping rule (the default with
//! CG), or without a spectral floor or with `stopping = "equilibrium"`, the preconditioned
//! residual sqrt(<r, K_R^-1 r> / W(0)) below the tolerance (dimensionless; the relative
//! energy norm of the error in the reference metric).

use realfft::num_complex::Complex64;

use rayon::prelude::*;

use crate::core::error::{Error, Result};

use super::discrete::Discretization;
use super::pixels::{law_kind, mandel_pair, reference_law, FibreGeometry, Iso, LawKind, PixelMap};
use super::solver::{check_solve_input, equilibrated, CgStopping, LoadSolution, TensorSolution};
use super::transform::{Grid, SUMS};
use super::voxels::VoxelGeometry;
use super::{PixelRule, SolveOptions};

type Mat<const D: usize> = [[f64; D]; D];

/// Gauss points of the element (fraction of the element side).
const GAUSS: [f64; 2] = [
    0.5 - 0.5 / 1.732_050_807_568_877_2,
    0.5 + 0.5 / 1.732_050_807_568_877_2,
];
const INV_SQRT2: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Node slabs (rows in 2D, z planes in 3D) per block of the element pass.
const ROWS_PER_BLOCK: usize = 8;
/// Corners (and Gauss points) of an element in the largest dimension.
const MAX_CORNERS: usize = 8;

/// The laws at the Gauss points of a grid of `S` axes: `ids[element 2^S + q]` indexes
/// `tensors` (elements x fastest, then y, then z; conductivity or Mandel stiffness).
#[derive(Debug, Clone)]
pub struct NodalLaws<const D: usize, const S: usize = 2> {
    /// Elements along each axis.
    pub shape: [usize; S],
    /// Cell periods.
    pub periods: [f64; S],
    pub ids: Vec<u32>,
    pub tensors: Vec<Mat<D>>,
    /// The isotropic reference law of the preconditioner.
    pub reference: Iso,
}

impl<const D: usize, const S: usize> NodalLaws<D, S> {
    /// Pure-phase elements: element k (x fastest; all its points) takes phase `ids[k]` of
    /// `phases`, whose values must be finite and >= 0 with one positive (a zero law is a
    /// pore or a void).
    pub fn from_phase_ids(
        shape: [usize; S],
        periods: [f64; S],
        phases: &[Iso],
        ids: &[u32],
    ) -> Result<NodalLaws<D, S>> {
        if !periods.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(Error::invalid(format!(
                "fft: cell periods must be finite and > 0, got {periods:?}"
            )));
        }
        let elements: usize = shape.iter().product();
        if ids.len() != elements || ids.iter().any(|&id| id as usize >= phases.len()) {
            return Err(Error::invalid(format!(
                "fft: nodal laws need one phase index below {} per element of the {shape:?} grid",
                phases.len()
            )));
        }
        let kind = law_kind::<D, S>()?;
        for p in phases {
            let values = match kind {
                LawKind::Conduction => vec![p.k],
                LawKind::Elasticity => vec![p.k, p.mu],
            };
            if values.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::invalid(format!(
                    "fft: nodal laws need finite, non-negative phase moduli, got {p:?}"
                )));
            }
        }
        let points = 1 << S;
        Ok(NodalLaws {
            shape,
            periods,
            ids: ids
                .iter()
                .flat_map(|&id| std::iter::repeat_n(id, points))
                .collect(),
            tensors: phases.iter().map(|p| p.law::<D, S>()).collect(),
            reference: reference_law::<D, S>(phases)?,
        })
    }
}

/// The phase (0 matrix, 1 inclusion) of each pixel or voxel from its centre.
fn centre_phase_ids(centre_inside: &[bool]) -> Vec<u32> {
    centre_inside.iter().map(|&b| u32::from(b)).collect()
}

impl<const D: usize> NodalLaws<D, 2> {
    /// Pure-phase pixels of an `nx` x `ny` grid ([`NodalLaws::from_phase_ids`]).
    pub fn from_pixels(
        nx: usize,
        ny: usize,
        periods: [f64; 2],
        phases: &[Iso],
        ids: &[u32],
    ) -> Result<NodalLaws<D>> {
        Self::from_phase_ids([nx, ny], periods, phases, ids)
    }

    /// The laws of the cell's geometry on its grid of resolution N: with centre pixels
    /// every point of pixel (i, j) takes the phase of the pixel centre; with composite
    /// pixels every point takes the law of its own quadrant, the sub-pixel
    /// (2 i + a, 2 j + b) of the cell's grid at 2N (`quadrants`, the laminate of its exact
    /// fraction and interface normal where it is cut).
    pub fn from_geometry(
        geometry: &FibreGeometry,
        quadrants: Option<&FibreGeometry>,
        phases: &[Iso; 2],
        rule: PixelRule,
    ) -> Result<NodalLaws<D>> {
        let (nx, ny) = (geometry.nx, geometry.ny);
        let reference = reference_law::<D, 2>(phases)?;
        match rule {
            PixelRule::Centre => Self::from_pixels(
                nx,
                ny,
                geometry.periods,
                phases,
                &centre_phase_ids(&geometry.centre_inside),
            ),
            PixelRule::Composite => {
                let fine = quadrants.ok_or_else(|| {
                    Error::invalid("fft: nodal composite laws need the grid at 2N")
                })?;
                if (fine.nx, fine.ny) != (2 * nx, 2 * ny) {
                    return Err(Error::invalid(format!(
                        "fft: the nodal discretization with composite pixels needs the cell's \
                         grid at 2N to be {} x {}, got {} x {}; use --pixels centre or \
                         another --resolution",
                        2 * nx,
                        2 * ny,
                        fine.nx,
                        fine.ny
                    )));
                }
                let map = PixelMap::<D>::from_geometry(fine, phases[0], phases[1], rule)?;
                Self::from_quadrants(map, reference)
            }
        }
    }
}

impl<const D: usize> NodalLaws<D, 3> {
    /// The laws of a box's voxel geometry, as [`NodalLaws::from_geometry`] in 2D: with
    /// centre voxels every point of a voxel takes the phase of its centre; with composite
    /// voxels every point takes the law of its own octant, the sub-voxel of the box's
    /// grid at 2N (`octants`, the laminate of its exact fraction and interface normal
    /// where it is cut).
    pub fn from_voxels(
        geometry: &VoxelGeometry,
        octants: Option<&VoxelGeometry>,
        phases: &[Iso; 2],
        rule: PixelRule,
    ) -> Result<NodalLaws<D, 3>> {
        let reference = reference_law::<D, 3>(phases)?;
        match rule {
            PixelRule::Centre => Self::from_phase_ids(
                geometry.shape,
                geometry.periods,
                phases,
                &centre_phase_ids(&geometry.centre_inside),
            ),
            PixelRule::Composite => {
                let fine = octants.ok_or_else(|| {
                    Error::invalid("fft: nodal composite laws need the grid at 2N")
                })?;
                if fine.shape != geometry.shape.map(|m| 2 * m) {
                    return Err(Error::invalid(format!(
                        "fft: the voxel elements with composite voxels need the box's grid at \
                         2N to be {:?}, got {:?}; use --pixels centre or another --resolution",
                        geometry.shape.map(|m| 2 * m),
                        fine.shape
                    )));
                }
                let map = PixelMap::<D, 3>::from_voxels(fine, phases[0], phases[1], rule)?;
                Self::from_quadrants(map, reference)
            }
        }
    }
}

impl<const D: usize, const S: usize> NodalLaws<D, S> {
    /// The laws of the grid whose elements are the 2 x 2 (x 2) blocks of `fine`, the map
    /// of the grid at 2N: Gauss point q of element e takes the law of the sub-element
    /// (2 i_s + bit s of q) along each axis s, the one it stands in.
    fn from_quadrants(fine: PixelMap<D, S>, reference: Iso) -> Result<NodalLaws<D, S>> {
        if fine.shape.iter().any(|m| m % 2 != 0) {
            return Err(Error::invalid(format!(
                "fft: the grid at 2N must have even counts, got {:?}",
                fine.shape
            )));
        }
        let shape = fine.shape.map(|m| m / 2);
        let elements: usize = shape.iter().product();
        let corners = 1 << S;
        let mut ids = Vec::with_capacity(elements * corners);
        for e in 0..elements {
            let mut rest = e;
            let index: [usize; S] = std::array::from_fn(|s| {
                let i = rest % shape[s];
                rest /= shape[s];
                i
            });
            for q in 0..corners {
                let (mut at, mut stride) = (0, 1);
                for (s, (&i, &m)) in index.iter().zip(&fine.shape).enumerate() {
                    at += (2 * i + ((q >> s) & 1)) * stride;
                    stride *= m;
                }
                ids.push(fine.ids[at]);
            }
        }
        Ok(NodalLaws {
            shape,
            periods: fine.periods,
            ids,
            tensors: fine.tensors,
            reference,
        })
    }
}

/// The shape-function gradients of the element: `grad[q][a][s]` = d N_a / d x_s at Gauss
/// point q (length unit of the solver), for the `2^S` corners and points.
#[derive(Debug, Clone)]
struct ElementTable<const S: usize> {
    grad: [[[f64; S]; MAX_CORNERS]; MAX_CORNERS],
}

impl<const S: usize> ElementTable<S> {
    /// The table of an element of sides `h`.
    fn new(h: [f64; S]) -> ElementTable<S> {
        let mut grad = [[[0.0; S]; MAX_CORNERS]; MAX_CORNERS];
        for (q, point) in grad.iter_mut().enumerate().take(1 << S) {
            let x: [f64; S] = std::array::from_fn(|s| GAUSS[(q >> s) & 1]);
            for (a, corner) in point.iter_mut().enumerate().take(1 << S) {
                for (s, g) in corner.iter_mut().enumerate() {
                    let mut v = if (a >> s) & 1 == 1 { 1.0 } else { -1.0 } / h[s];
                    for (t, xt) in x.iter().enumerate() {
                        if t != s {
                            v *= if (a >> t) & 1 == 1 { *xt } else { 1.0 - xt };
                        }
                    }
                    *g = v;
                }
            }
        }
        ElementTable { grad }
    }

    /// Derivatives d/dx_s at point q of the interpolant of corner values `c`; generic so
    /// that the same table gives the real-space gradient and its Fourier symbol.
    #[inline(always)]
    fn derivatives<T>(&self, c: &[T; MAX_CORNERS], q: usize) -> [T; S]
    where
        T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
    {
        let g = &self.grad[q];
        std::array::from_fn(|s| (0..1 << S).fold(T::default(), |acc, a| acc + c[a] * g[a][s]))
    }
}

/// The law-space vector (gradient, or Mandel strain) of the per-component derivatives
/// `d[component][axis]` (`U = 1` temperature, `U = S` displacement).
#[inline(always)]
fn law_vector<T, const D: usize, const U: usize, const S: usize>(d: &[[T; S]; U]) -> [T; D]
where
    T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    std::array::from_fn(|m| {
        if U == 1 {
            d[0][m]
        } else {
            let (i, j) = mandel_pair::<S>(m);
            if i == j {
                d[i][i]
            } else {
                (d[i][j] + d[j][i]) * INV_SQRT2
            }
        }
    })
}

/// The conjugate of [`law_vector`]: the coefficients (of d/dx_s per component) whose
/// pairing with the derivatives gives s . e.
#[inline(always)]
fn conjugate<T, const D: usize, const U: usize, const S: usize>(flux: &[T; D]) -> [[T; S]; U]
where
    T: Copy + Default + std::ops::Mul<f64, Output = T>,
{
    let mut f = [[T::default(); S]; U];
    for (m, &v) in flux.iter().enumerate() {
        if U == 1 {
            f[0][m] = v;
        } else {
            let (i, j) = mandel_pair::<S>(m);
            if i == j {
                f[i][i] = v;
            } else {
                f[i][j] = v * INV_SQRT2;
                f[j][i] = v * INV_SQRT2;
            }
        }
    }
    f
}

/// The multilinear-element cell solver of one grid size: `D` the law size, `U` the
/// unknowns per node, `S` the axes; (D, U, S) = (2, 1, 2) and (3, 1, 3) conduction,
/// (3, 2, 2) plane and (6, 3, 3) 3D elasticity.
pub struct NodalSolver<const D: usize, const U: usize, const S: usize = 2> {
    grid: Grid<U, S>,
    /// Element sides in the length unit (L_1 ... L_S)^(1/S).
    h: [f64; S],
    table: ElementTable<S>,
    periods: [f64; S],
}

/// The sums of one element pass: the energy sum_e,q 2^-S e . L e and the element sum of
/// the law's output, sum_e,q 2^-S L e.
struct PassSums<const D: usize> {
    energy: f64,
    output: [f64; D],
}

impl<const D: usize, const U: usize> NodalSolver<D, U, 2> {
    /// Plans the transforms of an `nx` x `ny` grid.
    pub fn new(nx: usize, ny: usize) -> Result<NodalSolver<D, U>> {
        Self::with_shape([nx, ny])
    }

    /// Grid size (nx, ny).
    pub fn shape(&self) -> (usize, usize) {
        (self.grid.nx, self.grid.ny)
    }
}

impl<const D: usize, const U: usize, const S: usize> NodalSolver<D, U, S> {
    /// Plans the transforms of a grid of `shape` elements (each >= 8).
    pub fn with_shape(shape: [usize; S]) -> Result<NodalSolver<D, U, S>> {
        let kind = law_kind::<D, S>()?;
        let unknowns = match kind {
            LawKind::Conduction => 1,
            LawKind::Elasticity => S,
        };
        if U != unknowns {
            return Err(Error::invalid(format!(
                "fft: the nodal solver of {D}-component laws on {S} axes has {unknowns} unknowns \
                 per node, not {U}"
            )));
        }
        let grid = Grid::with_shape(shape, 1, false)?;
        let mut s = NodalSolver {
            grid,
            h: [0.0; S],
            table: ElementTable::new([1.0; S]),
            periods: [0.0; S],
        };
        s.set_periods([1.0; S]);
        Ok(s)
    }

    /// Elements along each axis.
    pub fn dims(&self) -> [usize; S] {
        self.grid.shape
    }

    /// The discretization the solver is (for the callers that also hold the others).
    pub fn discretization(&self) -> Discretization {
        Discretization::Nodal
    }

    fn set_periods(&mut self, periods: [f64; S]) {
        if periods == self.periods {
            return;
        }
        let volume: f64 = periods.iter().product();
        let unit = if S == 2 { volume.sqrt() } else { volume.cbrt() };
        self.h = std::array::from_fn(|s| periods[s] / unit / self.grid.shape[s] as f64);
        self.table = ElementTable::new(self.h);
        self.periods = periods;
    }

    /// Lines per slab (1 in 2D, ny in 3D) and slabs (ny in 2D, nz in 3D): the element
    /// pass runs over blocks of slabs.
    fn slabs(&self) -> (usize, usize) {
        let slabs = self.grid.shape[S - 1];
        (self.grid.lines / slabs, slabs)
    }

    /// The lines of the 2^(S-1) corner rows of the element whose first corner is on line
    /// `line`: bit t of the index is the offset along axis t + 1.
    #[inline(always)]
    fn corner_lines(&self, line: usize) -> [usize; MAX_CORNERS / 2] {
        let ny = self.grid.ny;
        let mut out = [0; MAX_CORNERS / 2];
        if S == 2 {
            out[0] = line;
            out[1] = (line + 1) % ny;
        } else {
            let nz = self.grid.lines / ny;
            let (j, k) = (line % ny, line / ny);
            for (b, o) in out.iter_mut().enumerate() {
                *o = (j + (b & 1)) % ny + ny * ((k + (b >> 1)) % nz);
            }
        }
        out
    }

    /// The corner values of component `c` of `u` for the element at (`i`, corner rows
    /// `lines`).
    #[inline(always)]
    fn corner_values(
        &self,
        u: &[f64],
        lines: &[usize; MAX_CORNERS / 2],
        i: usize,
        c: usize,
    ) -> [f64; MAX_CORNERS] {
        let nx = self.grid.nx;
        let i1 = (i + 1) % nx;
        let mut values = [0.0; MAX_CORNERS];
        for (a, v) in values.iter_mut().enumerate().take(1 << S) {
            let x = if a & 1 == 1 { i1 } else { i };
            *v = u[(lines[a >> 1] * U + c) * nx + x];
        }
        values
    }

    /// One element pass: `out` = B^T L (E + B u) (the nodal force of the fluctuation `u`
    /// under the mean `load`), with the pass's energy and output sums. Parallel over
    /// blocks of node slabs (rows in 2D, z planes in 3D); each block also computes the
    /// element slab below it (whose top nodes are its first slab) and sums only its own
    /// element slabs, so the result does not depend on the thread schedule.
    fn element_pass(
        &self,
        laws: &NodalLaws<D, S>,
        u: &[f64],
        load: &[f64; D],
        out: &mut [f64],
    ) -> PassSums<D> {
        let nx = self.grid.nx;
        let (slab_lines, slabs) = self.slabs();
        let slab_len = U * nx * slab_lines;
        let corners = 1 << S;
        let weight = 1.0 / corners as f64;
        let top_bit = S - 1;
        let (ids, tensors) = (&laws.ids, &laws.tensors);
        let table = &self.table;
        let block_sums: Vec<(f64, [f64; D])> = out
            .par_chunks_mut(ROWS_PER_BLOCK * slab_len)
            .enumerate()
            .map(|(b, out_slabs)| {
                let j0 = b * ROWS_PER_BLOCK;
                let j1 = j0 + out_slabs.len() / slab_len;
                out_slabs.fill(0.0);
                let mut energy = 0.0;
                let mut output = [0.0; D];
                // Element slabs j0 - 1 (its top nodes only) to j1 - 1.
                for ej in (j0 + slabs - 1)..(j1 + slabs) {
                    let e = ej % slabs;
                    let owned = ej >= j0 + slabs;
                    // Its bottom nodes (slab e) are the block's when it owns the slab; its
                    // top nodes (slab e + 1) when e + 1 < j1, or for the slab below the block.
                    let bottom_in = owned;
                    let top_in = !owned || e + 1 < j1;
                    for w in 0..slab_lines {
                        let line = e * slab_lines + w;
                        let lines = self.corner_lines(line);
                        for i in 0..nx {
                            let values: [[f64; MAX_CORNERS]; U] =
                                std::array::from_fn(|c| self.corner_values(u, &lines, i, c));
                            let mut force = [[0.0; MAX_CORNERS]; U];
                            let element = (line * nx + i) * corners;
                            for q in 0..corners {
                                let d: [[f64; S]; U] =
                                    std::array::from_fn(|c| table.derivatives(&values[c], q));
                                let mut e_total = law_vector::<f64, D, U, S>(&d);
                                for (v, l) in e_total.iter_mut().zip(load) {
                                    *v += l;
                                }
                                let l = &tensors[ids[element + q] as usize];
                                let flux: [f64; D] = std::array::from_fn(|r| {
                                    (0..D).map(|k| l[r][k] * e_total[k]).sum::<f64>() * weight
                                });
                                if owned {
                                    for r in 0..D {
                                        energy += flux[r] * e_total[r];
                                        output[r] += flux[r];
                                    }
                                }
                                // Pairing of the flux with the corner derivatives.
                                let f = conjugate::<f64, D, U, S>(&flux);
                                let g = &table.grad[q];
                                for (fc, force_c) in f.iter().zip(force.iter_mut()) {
                                    for (a, fa) in force_c.iter_mut().enumerate().take(corners) {
                                        *fa += (0..S).map(|s| fc[s] * g[a][s]).sum::<f64>();
                                    }
                                }
                            }
                            let i1 = (i + 1) % nx;
                            for (c, fc) in force.iter().enumerate() {
                                for (a, fa) in fc.iter().enumerate().take(corners) {
                                    let top = (a >> top_bit) & 1 == 1;
                                    if (top && top_in) || (!top && bottom_in) {
                                        let x = if a & 1 == 1 { i1 } else { i };
                                        let local = lines[a >> 1] - j0 * slab_lines;
                                        out_slabs[(local * U + c) * nx + x] += fa;
                                    }
                                }
                            }
                        }
                    }
                }
                (energy, output)
            })
            .collect();
        let mut sums = PassSums {
            energy: 0.0,
            output: [0.0; D],
        };
        for (e, o) in block_sums {
            sums.energy += e;
            for (total, part) in sums.output.iter_mut().zip(o) {
                *total += part;
            }
        }
        sums
    }

    /// z = K_R^-1 r (the mean of z set to zero); returns <r, z>.
    fn precondition(&mut self, laws: &NodalLaws<D, S>, r: &[f64], z: &mut [f64]) -> f64 {
        let shape = self.grid.shape;
        let row = U * self.grid.nx;
        self.grid.forward_rows(|y0, rows, _state, real| {
            real.copy_from_slice(&r[y0 * row..(y0 + rows) * row]);
            [0.0; SUMS]
        });
        let reference = laws.reference.law::<D, S>();
        let scale = 1.0 / self.grid.points() as f64;
        let two_pi = 2.0 * std::f64::consts::PI;
        let table = &self.table;
        self.grid.columns(true, |f, v, _store, _sums| {
            if f.mean {
                *v = [Complex64::new(0.0, 0.0); U];
                return;
            }
            let phase: [Complex64; S] = std::array::from_fn(|s| {
                Complex64::from_polar(1.0, two_pi * f.k[s] as f64 / shape[s] as f64)
            });
            let mut corners = [Complex64::new(0.0, 0.0); MAX_CORNERS];
            for (a, c) in corners.iter_mut().enumerate().take(1 << S) {
                *c = (0..S).fold(Complex64::new(1.0, 0.0), |acc, s| {
                    if (a >> s) & 1 == 1 {
                        acc * phase[s]
                    } else {
                        acc
                    }
                });
            }
            let k = reference_symbol::<D, U, S>(&reference, &corners, table);
            *v = solve_hermitian::<U>(&k, v, scale);
        });
        let rz = self.grid.inverse_rows(|y0, rows, state, real| {
            state.copy_from_slice(real);
            let mut sums = [0.0; SUMS];
            let rr = &r[y0 * row..(y0 + rows) * row];
            sums[0] = rr.iter().zip(real.iter()).map(|(a, b)| a * b).sum();
            sums
        })[0];
        z.copy_from_slice(&self.grid.state);
        rz
    }

    /// Solves for the prescribed mean gradient (Mandel strain) `load`; the solution's
    /// `mean` is the mean flux (Mandel stress), `equilibrium` the preconditioned residual
    /// of the returned iterate (module documentation).
    pub fn solve(
        &mut self,
        laws: &NodalLaws<D, S>,
        load: [f64; D],
        options: &SolveOptions,
    ) -> Result<LoadSolution<D>> {
        self.solve_keeping(laws, load, options, &mut Vec::new())
    }

    /// As [`NodalSolver::solve`], leaving the converged fluctuation in `kept`.
    fn solve_keeping(
        &mut self,
        laws: &NodalLaws<D, S>,
        load: [f64; D],
        options: &SolveOptions,
        kept: &mut Vec<f64>,
    ) -> Result<LoadSolution<D>> {
        let points = self.grid.points();
        if laws.shape != self.grid.shape
            || laws.ids.len() != points << S
            || laws.ids.iter().any(|&id| id as usize >= laws.tensors.len())
            || !laws.periods.iter().all(|p| p.is_finite() && *p > 0.0)
        {
            return Err(Error::invalid(format!(
                "fft: nodal laws of a {:?} grid (periods {:?}) do not fit a {:?} solver, or \
                 index a law they do not hold",
                laws.shape, laws.periods, self.grid.shape
            )));
        }
        check_solve_input(options, &load)?;
        self.set_periods(laws.periods);
        let reference = laws.reference.law::<D, S>();
        let mut stopping = CgStopping::new(options, &laws.tensors, &reference);
        let pixels = points as f64;
        let len = U * points;
        let (mut u, mut r, mut z, mut p, mut q) = (
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
        );
        let zero = [0.0; D];
        let mut iterations = 0;
        let mut history = Vec::new();
        let label_shape = self.grid.shape;
        let mut progress = super::progress::Progress::new(
            || {
                super::solver::load_label(
                    "fft conjugate gradient (voxel elements)",
                    &label_shape,
                    &load,
                )
            },
            options.tolerance,
        );
        let mut start_energy = None;
        let not_converged = |iterations: usize, residual: f64| {
            if !residual.is_finite() {
                return Error::numerical(format!(
                    "fft conjugate gradient (nodal) diverged (non-finite residual after \
                     {iterations} iterations)"
                ));
            }
            Error::NotConverged {
                solver: "fft conjugate gradient (nodal)".into(),
                iterations,
                residual,
                tolerance: options.tolerance,
            }
        };
        loop {
            // Restart: r = -B^T L (E + B u), z = K_R^-1 r, p = z.
            iterations += 1;
            let sums = self.element_pass(laws, &u, &load, &mut q);
            for (ri, qi) in r.iter_mut().zip(&q) {
                *ri = -qi;
            }
            let energy = sums.energy;
            let w0 = *start_energy.get_or_insert(energy);
            let flux_energy: f64 = (0..D).map(|k| load[k] * sums.output[k]).sum();
            let mean: [f64; D] = std::array::from_fn(|k| sums.output[k] / pixels);
            let mut rz = self.precondition(laws, &r, &mut z);
            if !(rz.is_finite() && w0.is_finite() && mean.iter().all(|v| v.is_finite())) {
                return Err(not_converged(iterations, f64::NAN));
            }
            let error = (rz.max(0.0) / w0.abs().max(f64::MIN_POSITIVE)).sqrt();
            history.push(error);
            progress.step(iterations, error);
            let answer = |stopping: &CgStopping, history| LoadSolution {
                energy_error: stopping.energy_error(),
                ..equilibrated(mean, iterations, history)
            };
            if stopping.at_restart(energy, flux_energy, error) {
                *kept = u;
                return Ok(answer(&stopping, history));
            }
            if iterations >= options.max_iterations {
                return Err(not_converged(iterations, error));
            }
            if stopping.start(energy, flux_energy, rz) {
                *kept = u;
                return Ok(answer(&stopping, history));
            }
            p.copy_from_slice(&z);
            loop {
                iterations += 1;
                // q = K p; <p, K p> is the pass's energy.
                let pkp = self.element_pass(laws, &p, &zero, &mut q).energy;
                if !(pkp.is_finite() && pkp > 0.0) {
                    return Err(Error::numerical(format!(
                        "fft conjugate gradient (nodal): non-positive curvature <p, K p> = \
                         {pkp:e}"
                    )));
                }
                let alpha = rz / pkp;
                u.par_iter_mut()
                    .zip(&p)
                    .for_each(|(ui, pi)| *ui += alpha * pi);
                r.par_iter_mut()
                    .zip(&q)
                    .for_each(|(ri, qi)| *ri -= alpha * qi);
                let rz_next = self.precondition(laws, &r, &mut z);
                let error = (rz_next.max(0.0) / w0.abs().max(f64::MIN_POSITIVE)).sqrt();
                history.push(error);
                progress.step(iterations, error);
                if !rz_next.is_finite() {
                    return Err(not_converged(iterations, f64::NAN));
                }
                if stopping.after_step(alpha, rz, rz_next, error) {
                    break;
                }
                if iterations >= options.max_iterations {
                    return Err(not_converged(iterations, error));
                }
                let beta = rz_next / rz;
                p.par_iter_mut()
                    .zip(&z)
                    .for_each(|(pi, zi)| *pi = zi + beta * *pi);
                rz = rz_next;
            }
        }
    }

    /// Solves the `D` unit loads and assembles the effective conductivity (Mandel
    /// stiffness).
    pub fn effective_tensor(
        &mut self,
        laws: &NodalLaws<D, S>,
        options: &SolveOptions,
    ) -> Result<TensorSolution<D>> {
        let mut last = Vec::new();
        let (mut t, iterates) = super::solver::tensor_of_unit_loads(|load| {
            let s = self.solve_keeping(laws, load, options, &mut last)?;
            Ok((s, std::mem::take(&mut last)))
        })?;
        t.tensor = self.cross_energies(laws, &iterates);
        Ok(t)
    }

    /// The two-iterate tensor of the unit-load fluctuations `iterates`:
    /// T_ij = mean over elements of sum_q 2^-S (e_i + B_q u_i) . L_q (e_j + B_q u_j)
    /// (see [`super::solver::pixel_cross_energies`]).
    fn cross_energies(&self, laws: &NodalLaws<D, S>, iterates: &[Vec<f64>]) -> Mat<D> {
        assert_eq!(iterates.len(), D, "one iterate per unit load");
        let nx = self.grid.nx;
        let corners = 1 << S;
        let weight = 1.0 / corners as f64;
        let table = &self.table;
        let rows: Vec<Mat<D>> = (0..self.grid.lines)
            .into_par_iter()
            .map(|line| {
                let lines = self.corner_lines(line);
                let mut t = [[0.0; D]; D];
                for i in 0..nx {
                    let element = (line * nx + i) * corners;
                    let values: [[[f64; MAX_CORNERS]; U]; D] = std::array::from_fn(|j| {
                        std::array::from_fn(|c| self.corner_values(&iterates[j], &lines, i, c))
                    });
                    for q in 0..corners {
                        let fields: [[f64; D]; D] = std::array::from_fn(|j| {
                            let d: [[f64; S]; U] =
                                std::array::from_fn(|c| table.derivatives(&values[j][c], q));
                            let mut v = law_vector::<f64, D, U, S>(&d);
                            v[j] += 1.0;
                            v
                        });
                        let l = &laws.tensors[laws.ids[element + q] as usize];
                        for (j, ej) in fields.iter().enumerate() {
                            let sj: [f64; D] =
                                std::array::from_fn(|r| (0..D).map(|k| l[r][k] * ej[k]).sum());
                            for (ti, ei) in t.iter_mut().zip(&fields).take(j + 1) {
                                ti[j] += weight * (0..D).map(|k| ei[k] * sj[k]).sum::<f64>();
                            }
                        }
                    }
                }
                t
            })
            .collect();
        super::solver::symmetric_mean(&rows, self.grid.points())
    }
}

/// K_R(theta) = sum_q 2^-S B_q^H R B_q for the corner phases `corners`
/// (e^{i theta . a} for corner a).
fn reference_symbol<const D: usize, const U: usize, const S: usize>(
    reference: &Mat<D>,
    corners: &[Complex64; MAX_CORNERS],
    table: &ElementTable<S>,
) -> [[Complex64; U]; U] {
    let z = Complex64::new(0.0, 0.0);
    let weight = 1.0 / (1 << S) as f64;
    let mut k = [[z; U]; U];
    for q in 0..1 << S {
        let d = table.derivatives(corners, q);
        // Column c of B_q: the law vector of the unit mode of component c.
        let cols: [[Complex64; D]; U] = std::array::from_fn(|c| {
            let mut dd = [[z; S]; U];
            dd[c] = d;
            law_vector::<Complex64, D, U, S>(&dd)
        });
        for a in 0..U {
            let ra: [Complex64; D] = std::array::from_fn(|r| {
                (0..D).fold(z, |acc, m| acc + cols[a][m] * reference[r][m])
            });
            for b in 0..U {
                let v = (0..D).fold(z, |acc, r| acc + ra[r].conj() * cols[b][r]);
                k[a][b] += v * weight;
            }
        }
    }
    k
}

/// x = scale A^-1 v for a Hermitian positive definite U x U `a` (U <= 3), by Gaussian
/// elimination without pivoting (a positive definite matrix needs none).
fn solve_hermitian<const U: usize>(
    a: &[[Complex64; U]; U],
    v: &[Complex64; U],
    scale: f64,
) -> [Complex64; U] {
    if U == 1 {
        let mut x = [Complex64::new(0.0, 0.0); U];
        x[0] = v[0] * (scale / a[0][0].re);
        return x;
    }
    let mut m = *a;
    let mut x = *v;
    for p in 0..U {
        let inv = 1.0 / m[p][p];
        let pivot_row = m[p];
        for r in p + 1..U {
            let factor = m[r][p] * inv;
            for (v, pv) in m[r].iter_mut().zip(&pivot_row).skip(p) {
                *v -= factor * pv;
            }
            let sub = factor * x[p];
            x[r] -= sub;
        }
    }
    for p in (0..U).rev() {
        let mut acc = x[p];
        for c in p + 1..U {
            acc -= m[p][c] * x[c];
        }
        x[p] = acc / m[p][p];
    }
    x.map(|xi| xi * scale)
}
