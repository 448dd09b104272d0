//! Triangle meshes of the square cell [0, L]^2: the paper's structured mesh and a fitted
//! variant whose nodes next to the fibre boundary are moved onto the circle.
//!
//! Node (i, j), 0 <= i, j <= n, sits at (i h, j h) with h = L / n and has index
//! `j (n + 1) + i`. Each of the n^2 squares is split into two counter-clockwise triangles.

use serde::{Deserialize, Serialize};

use crate::core::case::Cell;
use crate::core::error::{Error, Result};

/// How each square of the structured mesh is split into two triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Diagonal {
    /// Every square split along the same diagonal, from (i, j) to (i + 1, j + 1): the
    /// usual structured mesh. It is symmetric under x <-> y and under the half-turn, not
    /// under the mirrors x -> L - x, y -> L - y.
    Uniform,
    /// The diagonal mirrored in each quadrant (n even), pointing to the cell centre, so the
    /// mesh has both mirror symmetries of the cell (and x <-> y): the DEM-style and the
    /// periodic problems then coincide to round-off.
    Mirrored,
}

impl crate::core::choice::Choice for Diagonal {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Diagonal::Uniform, "uniform"),
        (Diagonal::Mirrored, "mirrored"),
    ];
}

/// Mesh family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshKind {
    /// n x n squares split in two triangles; phase by triangle centroid (the paper's).
    Structured,
    /// Structured mesh with nodes near the fibre moved onto the circle (see [`Mesh::fitted`]).
    Fitted,
}

impl crate::core::choice::Choice for MeshKind {
    const NAMES: &'static [(Self, &'static str)] = &[
        (MeshKind::Structured, "structured"),
        (MeshKind::Fitted, "fitted"),
    ];
}

/// A P1 triangle mesh of the square with one phase label per triangle.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Squares per side.
    pub n: usize,
    /// Side L (m).
    pub side: f64,
    /// Node coordinates (m).
    pub nodes: Vec<[f64; 2]>,
    /// Counter-clockwise node triples.
    pub triangles: Vec<[u32; 3]>,
    /// Phase of each triangle: 0 matrix, 1 fibre (or any label used by a material list).
    pub phase: Vec<u8>,
    /// Nodes moved onto the fibre boundary (fitted mesh only).
    pub snapped_nodes: usize,
    /// Edge-triangle incidences (interior edges counted twice) still crossing the circle
    /// after fitting, where the conflict rule of [`Mesh::fit_to_circle`] left both ends
    /// in place (fitted mesh only; typically a handful).
    pub unfitted_edges: usize,
}

/// Signed area of triangle (a, b, c), positive when counter-clockwise.
pub fn signed_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
}

/// Fewest elements across the smallest fibre diameter for which the FE answers.
pub const MIN_ELEMENTS_ACROSS_FIBRE: f64 = 4.0;

/// Fewest elements across the narrowest matrix gap between fibres (structured mesh).
pub const MIN_ELEMENTS_ACROSS_GAP: f64 = 1.0;

/// Gap between fibres, in elements, below which the fitted mesh refuses: the nodes moved
/// onto one circle would meet those moved onto its neighbour.
pub const MIN_FITTED_GAP: f64 = 4.0;

/// Refuses a mesh of element size `h` (m) too coarse for the circles of `cell`.
fn check_elements_across(cell: &Cell, n: usize, h: f64) -> Result<()> {
    let (Some(radius), Some(gap)) = (
        cell.geometry.smallest_radius(),
        cell.geometry.smallest_gap(),
    ) else {
        return Ok(());
    };
    let side = n as f64 * h;
    if 2.0 * radius / h < MIN_ELEMENTS_ACROSS_FIBRE {
        return Err(Error::invalid(format!(
            "fem: {:.2} elements across the smallest fibre diameter at n = {n}, fewer than \
             {MIN_ELEMENTS_ACROSS_FIBRE}; use --mesh-n {} or more",
            2.0 * radius / h,
            (MIN_ELEMENTS_ACROSS_FIBRE * side / (2.0 * radius)).ceil() as usize
        )));
    }
    if gap / h < MIN_ELEMENTS_ACROSS_GAP {
        return Err(Error::invalid(format!(
            "fem: {:.2} elements across the narrowest gap between fibres ({gap:.3e} m) at \
             n = {n}, fewer than {MIN_ELEMENTS_ACROSS_GAP}; use --mesh-n {} or more",
            gap / h,
            (MIN_ELEMENTS_ACROSS_GAP * side / gap).ceil() as usize
        )));
    }
    Ok(())
}

impl Mesh {
    /// Index of node (i, j).
    pub fn node(&self, i: usize, j: usize) -> usize {
        j * (self.n + 1) + i
    }

    /// Grid coordinates (i, j) of node `k`.
    pub fn grid_of(&self, k: usize) -> (usize, usize) {
        (k % (self.n + 1), k / (self.n + 1))
    }

    /// Structured mesh of [0, L]^2 with n x n squares (2 n^2 triangles); every triangle
    /// gets phase 0. Fails for n < 2, or for an odd n with the mirrored diagonal.
    pub fn structured(side: f64, n: usize, diagonal: Diagonal) -> Result<Mesh> {
        if n < 2 {
            return Err(Error::invalid(format!("fem mesh n must be >= 2, got {n}")));
        }
        if diagonal == Diagonal::Mirrored && n % 2 != 0 {
            return Err(Error::invalid(format!(
                "fem mesh n must be even for the mirrored diagonal, got {n}"
            )));
        }
        if !(side.is_finite() && side > 0.0) {
            return Err(Error::invalid(format!("mesh side must be > 0, got {side}")));
        }
        let elements = 2 * n * n;
        if elements >= (1 << 26) {
            return Err(Error::invalid(format!(
                "fem mesh n = {n} too large (2 n^2 must stay below 2^26 triangles)"
            )));
        }
        let h = side / n as f64;
        let m = n + 1;
        let mut nodes = Vec::with_capacity(m * m);
        for j in 0..m {
            for i in 0..m {
                // Exact edge coordinates on the boundary.
                let x = if i == n { side } else { i as f64 * h };
                let y = if j == n { side } else { j as f64 * h };
                nodes.push([x, y]);
            }
        }
        let mut triangles = Vec::with_capacity(elements);
        let half = n / 2;
        for j in 0..n {
            for i in 0..n {
                let n00 = (j * m + i) as u32;
                let n10 = n00 + 1;
                let n01 = n00 + m as u32;
                let n11 = n01 + 1;
                let slash = match diagonal {
                    Diagonal::Uniform => true,
                    Diagonal::Mirrored => (i < half) == (j < half),
                };
                if slash {
                    triangles.push([n00, n10, n11]);
                    triangles.push([n00, n11, n01]);
                } else {
                    triangles.push([n00, n10, n01]);
                    triangles.push([n10, n11, n01]);
                }
            }
        }
        Ok(Mesh {
            n,
            side,
            nodes,
            phase: vec![0; triangles.len()],
            triangles,
            snapped_nodes: 0,
            unfitted_edges: 0,
        })
    }

    /// The structured or fitted mesh of the (square) cell, with phases by centroid (1 in
    /// the inclusion). The fitted mesh fits every circle in turn ([`Mesh::fit_to_circle`]),
    /// so the circles must stay 2 h clear of the cell boundary and [`MIN_FITTED_GAP`] h
    /// clear of one another; a phase image has nothing to fit.
    pub fn for_cell(cell: &Cell, n: usize, kind: MeshKind, diagonal: Diagonal) -> Result<Mesh> {
        let side = cell.square_side("fem")?;
        let mut mesh = Mesh::structured(side, n, diagonal)?;
        let h = side / n as f64;
        check_elements_across(cell, n, h)?;
        if kind == MeshKind::Fitted {
            let circles = cell.geometry.circles().ok_or_else(|| {
                Error::invalid(
                    "fitted mesh: a phase image has no circle to fit; use --mesh structured",
                )
            })?;
            if let Some(gap) = cell
                .geometry
                .smallest_gap()
                .filter(|&g| g < MIN_FITTED_GAP * h)
            {
                return Err(Error::invalid(format!(
                    "fitted mesh: the narrowest gap between fibres is {:.2} h at n = {n}, \
                     and fitting needs {MIN_FITTED_GAP} h; use --mesh structured or \
                     --mesh-n {} or more",
                    gap / h,
                    (MIN_FITTED_GAP * side / gap).ceil() as usize
                )));
            }
            for c in circles {
                mesh.fit_to_circle(c.centre, c.radius)?;
            }
        }
        mesh.set_phases(|x, y| u8::from(cell.inclusion_at(x, y)));
        Ok(mesh)
    }

    /// Sets each triangle's phase from its centroid.
    pub fn set_phases(&mut self, phase_at: impl Fn(f64, f64) -> u8) {
        for (t, tri) in self.triangles.iter().enumerate() {
            let [x, y] = self.centroid(tri);
            self.phase[t] = phase_at(x, y);
        }
    }

    /// Centroid of a triangle.
    pub fn centroid(&self, tri: &[u32; 3]) -> [f64; 2] {
        let p = tri.map(|k| self.nodes[k as usize]);
        [
            (p[0][0] + p[1][0] + p[2][0]) / 3.0,
            (p[0][1] + p[1][1] + p[2][1]) / 3.0,
        ]
    }

    /// Moves nodes onto the circle of centre `centre` and radius `radius` so that the
    /// phase interface follows it. The rule, applied to the original positions (so the
    /// result does not depend on any processing order):
    ///
    /// for every mesh edge whose two end nodes lie strictly on opposite sides of the circle,
    /// the end node nearer to the circle (by |r - R|; ties to the lower node index) is
    /// moved radially onto the circle. All such nodes move at once.
    ///
    /// Exception (conflict rule): when both ends of a crossing edge are selected (each
    /// being the nearer end of some crossing edge) and their radial projections would lie
    /// closer than h / 10, the farther one stays in place, so no two neighbours collapse
    /// onto nearly one point of the circle.
    ///
    /// Then (but for the few edges the conflict rule leaves crossing, counted in
    /// [`Mesh::unfitted_edges`]) no edge joins a node strictly inside to a node strictly
    /// outside, so every triangle lies wholly in the closed disc or wholly outside the open
    /// disc, and the interface is the inscribed polygon of the moved nodes. A moved node travels at most
    /// half the longest crossing edge (h / sqrt 2). The circle must stay clear of the
    /// boundary (R + 2 h less than the distance from the centre to the edges). Afterwards
    /// every triangle is checked: an inverted or degenerate one (area at most 1e-3 of the
    /// structured h^2 / 2, see [`Mesh::min_area_ratio`]) is an error, never a silent bad mesh.
    pub fn fit_to_circle(&mut self, centre: [f64; 2], radius: f64) -> Result<()> {
        let h = self.side / self.n as f64;
        let margin = centre[0]
            .min(centre[1])
            .min(self.side - centre[0])
            .min(self.side - centre[1]);
        if !(radius > 0.0 && radius + 2.0 * h < margin) {
            return Err(Error::invalid(format!(
                "fitted mesh: the circle (R = {radius}) must stay 2 h = {} clear of the boundary",
                2.0 * h
            )));
        }
        let offset: Vec<f64> = self
            .nodes
            .iter()
            .map(|p| ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt() - radius)
            .collect();
        let mut snap = vec![false; self.nodes.len()];
        for tri in &self.triangles {
            for e in 0..3 {
                let (a, b) = (tri[e] as usize, tri[(e + 1) % 3] as usize);
                if offset[a] * offset[b] < 0.0 {
                    let (da, db) = (offset[a].abs(), offset[b].abs());
                    let nearer = if da < db || (da == db && a < b) { a } else { b };
                    snap[nearer] = true;
                }
            }
        }
        // Conflicts: a crossing edge with both ends selected (two nodes about one radial
        // step apart, both within h / sqrt 2 of the circle) would collapse onto nearly one
        // point. The farther end of every such edge is left in place (decided on the
        // selection above, so again order-independent).
        let projected_distance = |p: [f64; 2], q: [f64; 2]| {
            let on_circle = |p: [f64; 2]| {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let r = (dx * dx + dy * dy).sqrt();
                [radius * dx / r, radius * dy / r]
            };
            let (p, q) = (on_circle(p), on_circle(q));
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
        };
        let mut keep = vec![false; self.nodes.len()];
        for tri in &self.triangles {
            for e in 0..3 {
                let (a, b) = (tri[e] as usize, tri[(e + 1) % 3] as usize);
                if offset[a] * offset[b] < 0.0
                    && snap[a]
                    && snap[b]
                    && projected_distance(self.nodes[a], self.nodes[b]) < 0.1 * h
                {
                    let (da, db) = (offset[a].abs(), offset[b].abs());
                    let farther = if da > db || (da == db && a > b) { a } else { b };
                    keep[farther] = true;
                }
            }
        }
        for (s, k) in snap.iter_mut().zip(&keep) {
            *s &= !*k;
        }
        let mut unfitted = 0;
        for tri in &self.triangles {
            for e in 0..3 {
                let (a, b) = (tri[e] as usize, tri[(e + 1) % 3] as usize);
                if offset[a] * offset[b] < 0.0 && !snap[a] && !snap[b] && a < b {
                    unfitted += 1;
                }
            }
        }
        self.unfitted_edges += unfitted;
        let mut moved = 0;
        for (k, p) in self.nodes.iter_mut().enumerate() {
            if snap[k] {
                let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                let r = (dx * dx + dy * dy).sqrt();
                *p = [centre[0] + radius * dx / r, centre[1] + radius * dy / r];
                moved += 1;
            }
        }
        self.snapped_nodes += moved;
        let ratio = self.min_area_ratio();
        if ratio <= 1e-3 {
            return Err(Error::numerical(format!(
                "fitted mesh: a triangle inverted or degenerated (min area / (h^2/2) = {ratio:.3e})"
            )));
        }
        Ok(())
    }

    /// Smallest triangle area divided by the structured area h^2 / 2 (negative if a
    /// triangle is inverted; 1 for the structured mesh).
    pub fn min_area_ratio(&self) -> f64 {
        let h = self.side / self.n as f64;
        self.triangles
            .iter()
            .map(|t| {
                let p = t.map(|k| self.nodes[k as usize]);
                signed_area(p[0], p[1], p[2])
            })
            .fold(f64::INFINITY, f64::min)
            / (0.5 * h * h)
    }

    /// Total area of the triangles of phase `phase` (m^2).
    pub fn phase_area(&self, phase: u8) -> f64 {
        self.triangles
            .iter()
            .zip(&self.phase)
            .filter(|(_, &p)| p == phase)
            .map(|(t, _)| {
                let p = t.map(|k| self.nodes[k as usize]);
                signed_area(p[0], p[1], p[2])
            })
            .sum()
    }

    /// Node lists of the four edges: (bottom y = 0, top y = L, left x = 0, right x = L),
    /// each ordered by increasing coordinate along the edge, corners included.
    pub fn edge_nodes(&self) -> [Vec<usize>; 4] {
        let n = self.n;
        [
            (0..=n).map(|i| self.node(i, 0)).collect(),
            (0..=n).map(|i| self.node(i, n)).collect(),
            (0..=n).map(|j| self.node(0, j)).collect(),
            (0..=n).map(|j| self.node(n, j)).collect(),
        ]
    }
}
