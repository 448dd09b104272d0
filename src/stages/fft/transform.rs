//! The 2D real-to-complex transform engine of the FFT solvers.
//!
//! Fields with `D` components live on an nx x ny pixel grid (nx along x, ny rows along y),
//! stored contiguously row by row as `[y][field][component][x]` (`f64`). One Green-operator application is three
//! parallel passes with every buffer allocated once, in [`Grid::new`]:
//!
//! 1. [`Grid::forward_rows`]: for each block of rows, a caller closure turns the state into
//!    the field to transform (e.g. the stress `C e`), and realfft's r2c transforms each row
//!    (along x) into the half spectrum `A`, stored `[y][component][kx]`, kx = 0..=nx/2.
//! 2. [`Grid::columns`]: for each chunk of `W` consecutive kx, the columns are gathered into
//!    a chunk-contiguous buffer `[component][kx][ky]`, transformed along y by rustfft, handed
//!    frequency by frequency to a caller closure (the Green operator, the error sums), and,
//!    on request, transformed back along y. Each chunk also owns a spectral store of the
//!    same layout that a scheme may keep between iterations (Eyre-Milton, CG).
//! 3. [`Grid::inverse_rows`]: for each block of rows, the chunks are gathered back into rows
//!    and realfft's c2r returns them to real space, where a caller closure updates the state.
//!
//! Transforms are unnormalized: forward then inverse multiplies by nx ny; the caller divides
//! in its frequency closure. Partial sums are collected per row block and per chunk in fixed
//! slots and added in index order, so results do not depend on the thread schedule.
//!
//! Frequencies: for the cell Lx x Ly, with the length unit L = sqrt(Lx Ly) (the side of
//! the square of the same area; the cell side of a square cell),
//! xi = (2 pi m_x L / Lx, 2 pi m_y L / Ly) for the signed indices m_x in (-nx/2, nx/2] and
//! m_y in (-ny/2, ny/2] ([`Grid::set_periods`]; a new grid is the unit square).
//! For an even count the Nyquist index m = n/2 has no sign. On the axes,
//! (nx/2, 0) and (0, ny/2), the sign does not matter (the Green operator is even in xi) and
//! xi keeps its full magnitude, so that laminates stay exact. Off the axes, (nx/2, k)
//! and its stored partner (nx/2, ny - k) would need xi = (xi_x, xi_k) and (xi_x, -xi_k),
//! which are not opposite: the transformed field would lose its Hermitian symmetry, the
//! inverse transform would average two different operators and the equilibrium error
//! would stall. There the Nyquist component of xi is set to zero (the derivative across a
//! Nyquist index is not represented), which keeps the Green operator a projector
//! consistent with the divergence used in the error; at (nx/2, ny/2), xi = 0.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};

use crate::core::error::{Error, Result};

/// Rows per block of the row passes.
const ROWS_PER_BLOCK: usize = 8;
/// Spectrum columns (kx) per chunk of the column pass.
const COLUMNS_PER_CHUNK: usize = 8;
/// Rows gathered together in the column pass (a cache-friendly blocked transpose).
const GATHER_ROWS: usize = 8;
/// Padding of each column in the chunk buffers (complex values), so that the column
/// stride is not a power of two (which would map all columns to one cache set).
const COLUMN_PAD: usize = 4;
/// Number of partial sums a pass closure may return.
pub const SUMS: usize = 8;

/// A frequency of the half spectrum as the column pass hands it to its closure.
#[derive(Debug, Clone, Copy)]
pub struct Freq {
    /// Column index kx in 0..M and row index ky in 0..ny.
    pub kx: usize,
    pub ky: usize,
    /// The frequency vector (length unit sqrt(Lx Ly), Nyquist components zeroed).
    pub xi: [f64; 2],
    /// Weight in sums over the full spectrum ([`Grid::column_weight`]).
    pub weight: f64,
    /// True when kx or ky is a Nyquist index (even nx or ny).
    pub nyquist: bool,
    /// True at the mean (kx = ky = 0).
    pub mean: bool,
}

/// Per-block scratch of the row passes.
struct RowBlock {
    /// `[row][component][x]` real rows of the block.
    real: Vec<f64>,
    /// `[row][component][kx]` half-spectrum rows (inverse pass only).
    spec: Vec<Complex64>,
    /// realfft scratch.
    scratch: Vec<Complex64>,
}

/// One chunk of spectrum columns with its own buffers.
pub struct ColumnChunk {
    /// First kx of the chunk.
    pub kx0: usize,
    /// Number of kx in the chunk.
    pub width: usize,
    /// `[component][kx - kx0][ky]` working spectrum, each column padded to the stride
    /// ny + COLUMN_PAD.
    data: Vec<Complex64>,
    /// `[component][kx - kx0][ky]` store kept between iterations (empty unless requested),
    /// with the same padded stride.
    store: Vec<Complex64>,
    /// rustfft scratch.
    scratch: Vec<Complex64>,
    /// Partial sums of the last column pass.
    sums: [f64; SUMS],
}

/// The transform engine for `D`-component fields on an nx x ny grid with `fields` state
/// fields per pixel (see the module documentation).
pub struct Grid<const D: usize> {
    /// Pixels along x.
    pub nx: usize,
    /// Pixels along y (rows).
    pub ny: usize,
    /// Half-spectrum width M = nx/2 + 1.
    pub m: usize,
    /// State fields per pixel (each with `D` components).
    pub fields: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    blocks: Vec<RowBlock>,
    block_sums: Vec<[f64; SUMS]>,
    /// Half spectrum `[y][component][kx]` after the row r2c.
    spec_rows: Vec<Complex64>,
    chunks: Vec<ColumnChunk>,
    /// Cell periods (Lx, Ly) the frequencies are made for (any length unit).
    periods: [f64; 2],
    /// xi_x for kx = 0..M (length unit sqrt(Lx Ly)).
    pub xi_x: Vec<f64>,
    /// xi_y for ky = 0..ny (length unit sqrt(Lx Ly)).
    pub xi_y: Vec<f64>,
    /// The state: `[y][field][component][x]`.
    pub state: Vec<f64>,
}

/// Signed frequency of index `k` on an `n`-pixel axis (period 1): 2 pi k for k <= n/2,
/// 2 pi (k - n) for k > n/2 (so pi n at the Nyquist index of an even n).
pub fn frequency(k: usize, n: usize) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    if 2 * k <= n {
        two_pi * k as f64
    } else {
        two_pi * (k as f64 - n as f64)
    }
}

/// Scale factors (L / Lx, L / Ly), L = sqrt(Lx Ly), of the frequencies of a cell with
/// periods `periods`: exactly (1, 1) for a square.
fn frequency_scales(periods: [f64; 2]) -> [f64; 2] {
    let [lx, ly] = periods;
    if lx == ly {
        [1.0, 1.0]
    } else {
        let unit = (lx * ly).sqrt();
        [unit / lx, unit / ly]
    }
}

impl<const D: usize> Grid<D> {
    /// Plans the transforms and allocates every buffer for an `n` x `n` grid with `fields`
    /// state fields per pixel; `with_store` allocates the spectral store of the chunks.
    pub fn new(n: usize, fields: usize, with_store: bool) -> Result<Grid<D>> {
        if n < 8 {
            return Err(Error::invalid(format!(
                "fft resolution must be >= 8, got {n}"
            )));
        }
        Self::rectangular(n, n, fields, with_store)
    }

    /// As [`Grid::new`] for an `nx` x `ny` grid (both >= 8); the frequencies are those
    /// of a square cell until [`Grid::set_periods`] gives the cell's periods.
    pub fn rectangular(nx: usize, ny: usize, fields: usize, with_store: bool) -> Result<Grid<D>> {
        if nx < 8 || ny < 8 {
            return Err(Error::invalid(format!(
                "fft grid must have >= 8 pixels along each axis, got {nx} x {ny}"
            )));
        }
        let m = nx / 2 + 1;
        let mut real_planner = RealFftPlanner::<f64>::new();
        let r2c = real_planner.plan_fft_forward(nx);
        let c2r = real_planner.plan_fft_inverse(nx);
        let mut planner = FftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(ny);
        let inv = planner.plan_fft_inverse(ny);
        let zero = Complex64::new(0.0, 0.0);
        let row_scratch = r2c.get_scratch_len().max(c2r.get_scratch_len());
        let nblocks = ny.div_ceil(ROWS_PER_BLOCK);
        let blocks = (0..nblocks)
            .map(|_| RowBlock {
                real: vec![0.0; ROWS_PER_BLOCK * D * nx],
                spec: vec![zero; ROWS_PER_BLOCK * D * m],
                scratch: vec![zero; row_scratch],
            })
            .collect();
        let col_scratch = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len());
        let chunks = (0..m)
            .step_by(COLUMNS_PER_CHUNK)
            .map(|kx0| {
                let width = COLUMNS_PER_CHUNK.min(m - kx0);
                let len = D * width * (ny + COLUMN_PAD);
                ColumnChunk {
                    kx0,
                    width,
                    data: vec![zero; len],
                    store: if with_store {
                        vec![zero; len]
                    } else {
                        Vec::new()
                    },
                    scratch: vec![zero; col_scratch],
                    sums: [0.0; SUMS],
                }
            })
            .collect();
        let periods = [1.0, 1.0];
        Ok(Grid {
            nx,
            ny,
            m,
            fields,
            r2c,
            c2r,
            fwd,
            inv,
            blocks,
            block_sums: vec![[0.0; SUMS]; nblocks],
            spec_rows: vec![zero; ny * D * m],
            chunks,
            periods,
            xi_x: (0..m).map(|k| frequency(k, nx)).collect(),
            xi_y: (0..ny).map(|k| frequency(k, ny)).collect(),
            state: vec![0.0; ny * fields * D * nx],
        })
    }

    /// Sets the frequencies for the cell periods (Lx, Ly) (any length unit, both finite
    /// and > 0): xi = (2 pi m_x L / Lx, 2 pi m_y L / Ly) with L = sqrt(Lx Ly), so that a
    /// square cell has xi = 2 pi m whatever its side.
    pub fn set_periods(&mut self, periods: [f64; 2]) {
        if periods == self.periods {
            return;
        }
        let [sx, sy] = frequency_scales(periods);
        self.xi_x = (0..self.m).map(|k| frequency(k, self.nx) * sx).collect();
        self.xi_y = (0..self.ny).map(|k| frequency(k, self.ny) * sy).collect();
        self.periods = periods;
    }

    /// Weight of column kx in sums over the full spectrum from the half spectrum: 1 for
    /// kx = 0 and (even nx) kx = nx/2, whose conjugates are not stored; 2 otherwise.
    pub fn column_weight(&self, kx: usize) -> f64 {
        if kx == 0 || 2 * kx == self.nx {
            1.0
        } else {
            2.0
        }
    }

    /// Pass 1. `fill(y0, rows, state_rows, out)` receives the state rows `y0..y0+rows`
    /// (`[row][field][component][x]`) and writes the field to transform into `out`
    /// (`[row][component][x]`); it returns partial sums, added over the blocks in order.
    pub fn forward_rows<F>(&mut self, fill: F) -> [f64; SUMS]
    where
        F: Fn(usize, usize, &mut [f64], &mut [f64]) -> [f64; SUMS] + Sync,
    {
        let (nx, m) = (self.nx, self.m);
        let r2c = &self.r2c;
        let state_block = ROWS_PER_BLOCK * self.fields * D * nx;
        self.state
            .par_chunks_mut(state_block)
            .zip(self.spec_rows.par_chunks_mut(ROWS_PER_BLOCK * D * m))
            .zip(self.blocks.par_iter_mut())
            .zip(self.block_sums.par_iter_mut())
            .enumerate()
            .for_each(|(b, (((state, spec), block), sums))| {
                let y0 = b * ROWS_PER_BLOCK;
                let rows = spec.len() / (D * m);
                let real = &mut block.real[..rows * D * nx];
                *sums = fill(y0, rows, state, real);
                for (line, out) in real.chunks_exact_mut(nx).zip(spec.chunks_exact_mut(m)) {
                    // The lengths match the plan, so the transform cannot fail.
                    let _ = r2c.process_with_scratch(line, out, &mut block.scratch);
                }
            });
        sum_in_order(&self.block_sums)
    }

    /// Pass 2. Gathers the columns, transforms them along y and calls
    /// `op(kx, ky, values, store, sums)` for every frequency of the half spectrum, where
    /// `values` (the `D` components at that frequency) is what is transformed back when
    /// `inverse` is set, and `store` the chunk store at that frequency (empty without a
    /// store). Returns the sums added over the chunks in order.
    pub fn columns<F>(&mut self, inverse: bool, op: F) -> [f64; SUMS]
    where
        F: Fn(Freq, &mut [Complex64; D], &mut [Complex64], &mut [f64; SUMS]) + Sync,
    {
        let (nx, ny, m) = (self.nx, self.ny, self.m);
        let (xi_x, xi_y) = (&self.xi_x, &self.xi_y);
        let (fwd, inv) = (&self.fwd, &self.inv);
        let spec_rows = &self.spec_rows;
        self.chunks.par_iter_mut().for_each(|chunk| {
            let (kx0, width) = (chunk.kx0, chunk.width);
            let ls = ny + COLUMN_PAD;
            // Gather [y][c][kx] -> [c][kx][y] by blocks of rows.
            for yb in (0..ny).step_by(GATHER_ROWS) {
                let rows = GATHER_ROWS.min(ny - yb);
                for c in 0..D {
                    for j in 0..width {
                        let dst = &mut chunk.data[(c * width + j) * ls + yb..][..rows];
                        for (r, d) in dst.iter_mut().enumerate() {
                            *d = spec_rows[((yb + r) * D + c) * m + kx0 + j];
                        }
                    }
                }
            }
            for line in chunk.data.chunks_exact_mut(ls) {
                fwd.process_with_scratch(&mut line[..ny], &mut chunk.scratch);
            }
            let mut sums = [0.0; SUMS];
            let has_store = !chunk.store.is_empty();
            let mut stored = [Complex64::new(0.0, 0.0); D];
            for j in 0..width {
                let kx = kx0 + j;
                let weight = if kx == 0 || 2 * kx == nx { 1.0 } else { 2.0 };
                for (ky, &xi_ky) in xi_y.iter().enumerate() {
                    let (nyq_x, nyq_y) = (2 * kx == nx, 2 * ky == ny);
                    let mut xi = [xi_x[kx], xi_ky];
                    if nyq_x && ky != 0 {
                        xi[0] = 0.0;
                    }
                    if nyq_y && kx != 0 {
                        xi[1] = 0.0;
                    }
                    let freq = Freq {
                        kx,
                        ky,
                        xi,
                        weight,
                        nyquist: nyq_x || nyq_y,
                        mean: kx == 0 && ky == 0,
                    };
                    let mut values = [Complex64::new(0.0, 0.0); D];
                    for (c, v) in values.iter_mut().enumerate() {
                        *v = chunk.data[(c * width + j) * ls + ky];
                    }
                    if has_store {
                        for (c, s) in stored.iter_mut().enumerate() {
                            *s = chunk.store[(c * width + j) * ls + ky];
                        }
                        op(freq, &mut values, &mut stored, &mut sums);
                        for (c, s) in stored.iter().enumerate() {
                            chunk.store[(c * width + j) * ls + ky] = *s;
                        }
                    } else {
                        op(freq, &mut values, &mut [], &mut sums);
                    }
                    for (c, v) in values.iter().enumerate() {
                        chunk.data[(c * width + j) * ls + ky] = *v;
                    }
                }
            }
            chunk.sums = sums;
            if inverse {
                for line in chunk.data.chunks_exact_mut(ls) {
                    inv.process_with_scratch(&mut line[..ny], &mut chunk.scratch);
                }
            }
        });
        let mut total = [0.0; SUMS];
        for chunk in &self.chunks {
            for (t, s) in total.iter_mut().zip(chunk.sums.iter()) {
                *t += s;
            }
        }
        total
    }

    /// Pass 3. Gathers the chunks back into rows, transforms them to real space and calls
    /// `sink(y0, rows, state_rows, field)` with the real field `[row][component][x]`
    /// (nx ny times what `op` left in `values`, unless `op` divided). Returns the partial
    /// sums.
    pub fn inverse_rows<F>(&mut self, sink: F) -> [f64; SUMS]
    where
        F: Fn(usize, usize, &mut [f64], &[f64]) -> [f64; SUMS] + Sync,
    {
        let (nx, ny, m) = (self.nx, self.ny, self.m);
        let c2r = &self.c2r;
        let chunks = &self.chunks;
        let even = nx % 2 == 0;
        let fields = self.fields;
        let state_block = ROWS_PER_BLOCK * fields * D * nx;
        self.state
            .par_chunks_mut(state_block)
            .zip(self.blocks.par_iter_mut())
            .zip(self.block_sums.par_iter_mut())
            .enumerate()
            .for_each(|(b, ((state, block), sums))| {
                let y0 = b * ROWS_PER_BLOCK;
                let rows = state.len() / (fields * D * nx);
                let spec = &mut block.spec[..rows * D * m];
                let ls = ny + COLUMN_PAD;
                for chunk in chunks {
                    let w = chunk.width;
                    for c in 0..D {
                        for j in 0..w {
                            let col = &chunk.data[(c * w + j) * ls + y0..][..rows];
                            for (r, v) in col.iter().enumerate() {
                                spec[(r * D + c) * m + chunk.kx0 + j] = *v;
                            }
                        }
                    }
                }
                let real = &mut block.real[..rows * D * nx];
                for (line, input) in real.chunks_exact_mut(nx).zip(spec.chunks_exact_mut(m)) {
                    // A real field has real DC and Nyquist bins; drop the round-off.
                    input[0].im = 0.0;
                    if even {
                        input[m - 1].im = 0.0;
                    }
                    let _ = c2r.process_with_scratch(input, line, &mut block.scratch);
                }
                *sums = sink(y0, rows, state, real);
            });
        sum_in_order(&self.block_sums)
    }

    /// Sets every chunk store to zero.
    pub fn clear_store(&mut self) {
        for chunk in &mut self.chunks {
            chunk.store.fill(Complex64::new(0.0, 0.0));
        }
    }
}

fn sum_in_order(parts: &[[f64; SUMS]]) -> [f64; SUMS] {
    let mut total = [0.0; SUMS];
    for p in parts {
        for (t, s) in total.iter_mut().zip(p.iter()) {
            *t += s;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forward then inverse with a 1/(nx ny) operator returns the field (even and odd
    /// counts, square and rectangular grids).
    #[test]
    fn round_trip_is_identity() {
        for (nx, ny) in [(8usize, 8usize), (12, 12), (15, 15), (8, 13), (15, 10)] {
            let mut g = Grid::<2>::rectangular(nx, ny, 1, false).unwrap();
            let f = |y: usize, c: usize, x: usize| ((x * 7 + y * 3 + c) % 11) as f64 - 4.5;
            g.forward_rows(|y0, rows, _s, out| {
                for r in 0..rows {
                    for c in 0..2 {
                        for x in 0..nx {
                            out[(r * 2 + c) * nx + x] = f(y0 + r, c, x);
                        }
                    }
                }
                [0.0; SUMS]
            });
            let scale = 1.0 / (nx * ny) as f64;
            g.columns(true, |_, v, _, _| {
                for z in v.iter_mut() {
                    *z *= scale;
                }
            });
            let max_err = g.inverse_rows(|y0, rows, _s, field| {
                let mut e = 0.0f64;
                for r in 0..rows {
                    for c in 0..2 {
                        for x in 0..nx {
                            e = e.max((field[(r * 2 + c) * nx + x] - f(y0 + r, c, x)).abs());
                        }
                    }
                }
                let mut s = [0.0; SUMS];
                s[0] = e;
                s
            });
            let size = nx.max(ny) as f64;
            assert!(max_err[0] < 1e-12 * size, "{nx} x {ny}: {}", max_err[0]);
        }
    }

    /// The frequencies of a rectangular cell: xi = 2 pi m sqrt(Lx Ly) / L per axis.
    #[test]
    fn rectangular_frequencies_scale_with_the_periods() {
        let mut g = Grid::<2>::rectangular(8, 14, 1, false).unwrap();
        assert_eq!(g.xi_x[1], 2.0 * std::f64::consts::PI);
        g.set_periods([1.0, 3.0]);
        let two_pi = 2.0 * std::f64::consts::PI;
        assert!((g.xi_x[1] - two_pi * 3f64.sqrt()).abs() < 1e-12);
        assert!((g.xi_y[1] - two_pi / 3f64.sqrt()).abs() < 1e-12);
        assert!((g.xi_y[13] + two_pi / 3f64.sqrt()).abs() < 1e-12);
    }

    /// The mean of the field is the (0, 0) coefficient divided by N^2.
    #[test]
    fn dc_coefficient_is_the_sum() {
        let n = 10;
        let mut g = Grid::<3>::new(n, 1, false).unwrap();
        g.forward_rows(|y0, rows, _s, out| {
            for r in 0..rows {
                for c in 0..3 {
                    for x in 0..n {
                        out[(r * 3 + c) * n + x] = (c + 1) as f64 + ((x + y0 + r) % 2) as f64;
                    }
                }
            }
            [0.0; SUMS]
        });
        let s = g.columns(false, |f, v, _, s| {
            if f.mean {
                s[0] = v[0].re;
                s[1] = v[2].re;
            }
        });
        assert!((s[0] - 1.5 * 100.0).abs() < 1e-12);
        assert!((s[1] - 3.5 * 100.0).abs() < 1e-12);
    }
}
