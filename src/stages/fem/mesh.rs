//! Triangle meshes of the cell [0, Lx] x [0, Ly]: the paper's structured mesh and a
//! fitted variant whose nodes next to the fibre boundaries are moved onto the circles.
//!
//! Node (i, j), 0 <= i <= nx, 0 <= j <= ny, sits at (i hx, j hy) with hx = Lx / nx,
//! hy = Ly / ny and has index `j (nx + 1) + i`. Each of the nx ny rectangles is split
//! into two counter-clockwise triangles. A square cell (the paper's) has nx = ny = n.

use crate::core::case::Cell;
use crate::core::error::{Error, Result};

pub use super::config::{Diagonal, MeshKind};

/// A P1 triangle mesh of the rectangle [0, Lx] x [0, Ly] with one phase label per triangle.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// Elements (rectangles of two triangles) along x.
    pub nx: usize,
    /// Elements along y.
    pub ny: usize,
    /// Length Lx along x (m).
    pub lx: f64,
    /// Length Ly along y (m).
    pub ly: f64,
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

/// Elements (nx, ny) of the structured mesh of `cell` for the configured size `n`:
/// nx = n along x and ny = round(n Ly / Lx) along y (at least 2), so the elements stay
/// nearly square; with the mirrored diagonal ny is the nearest even number,
/// 2 round(n Ly / (2 Lx)). A phase image of exactly n pixels along x is meshed as its
/// pixels: ny is its pixel count along y. A square cell has nx = ny = n.
pub fn mesh_dimensions(cell: &Cell, n: usize, diagonal: Diagonal) -> (usize, usize) {
    if let Some(image) = cell.geometry.image().filter(|image| image.nx == n) {
        return (n, image.ny);
    }
    let ratio = cell.ly() / cell.lx();
    let ny = match diagonal {
        Diagonal::Uniform => (n as f64 * ratio).round(),
        Diagonal::Mirrored => 2.0 * (0.5 * n as f64 * ratio).round(),
    };
    let ny = if ny.is_finite() {
        ny.max(2.0) as usize
    } else {
        2
    };
    (n, ny)
}

/// The larger element size max(Lx / nx, Ly / ny) (m) of the structured mesh of `cell` at
/// size `n`.
fn element_size(cell: &Cell, n: usize, diagonal: Diagonal) -> f64 {
    let (nx, ny) = mesh_dimensions(cell, n, diagonal);
    (cell.lx() / nx as f64).max(cell.ly() / ny as f64)
}

/// The smallest mesh size n >= `from` whose element size is at most `h_max` (m): the
/// `--mesh-n` an error suggests (n grows along x, ny follows by the rule of
/// [`mesh_dimensions`]).
fn mesh_n_for(cell: &Cell, diagonal: Diagonal, h_max: f64, from: usize) -> usize {
    let step = if diagonal == Diagonal::Mirrored { 2 } else { 1 };
    let mut n = from.max(2);
    if step == 2 && n % 2 != 0 {
        n += 1;
    }
    while element_size(cell, n, diagonal) > h_max && n < 1 << 20 {
        n += step;
    }
    n
}

/// Refuses a structured mesh of `cell` at size `n` too coarse for its circles: fewer than
/// [`MIN_ELEMENTS_ACROSS_FIBRE`] elements across the smallest diameter or
/// [`MIN_ELEMENTS_ACROSS_GAP`] across the narrowest gap, counted with the larger element
/// size. The error names the `--mesh-n` that would do.
fn check_elements_across(cell: &Cell, n: usize, diagonal: Diagonal) -> Result<()> {
    let (Some(radius), Some(gap)) = (
        cell.geometry.smallest_radius(),
        cell.geometry.smallest_gap(),
    ) else {
        return Ok(());
    };
    let h = element_size(cell, n, diagonal);
    let guess = |h_max: f64| (cell.lx() / h_max).ceil().min(1e9) as usize;
    if 2.0 * radius / h < MIN_ELEMENTS_ACROSS_FIBRE {
        let h_max = 2.0 * radius / MIN_ELEMENTS_ACROSS_FIBRE;
        return Err(Error::invalid(format!(
            "fem: {:.2} elements across the smallest fibre diameter at n = {n}, fewer than \
             {MIN_ELEMENTS_ACROSS_FIBRE}; use --mesh-n {} or more",
            2.0 * radius / h,
            mesh_n_for(cell, diagonal, h_max, guess(h_max))
        )));
    }
    if gap / h < MIN_ELEMENTS_ACROSS_GAP {
        let h_max = gap / MIN_ELEMENTS_ACROSS_GAP;
        return Err(Error::invalid(format!(
            "fem: {:.2} elements across the narrowest gap between fibres ({gap:.3e} m) at \
             n = {n}, fewer than {MIN_ELEMENTS_ACROSS_GAP}; use --mesh-n {} or more",
            gap / h,
            mesh_n_for(cell, diagonal, h_max, guess(h_max))
        )));
    }
    Ok(())
}

impl Mesh {
    /// Index of node (i, j).
    pub fn node(&self, i: usize, j: usize) -> usize {
        j * (self.nx + 1) + i
    }

    /// Grid coordinates (i, j) of node `k`.
    pub fn grid_of(&self, k: usize) -> (usize, usize) {
        (k % (self.nx + 1), k / (self.nx + 1))
    }

    /// True when node `k` lies on the boundary of the rectangle.
    pub fn on_boundary(&self, k: usize) -> bool {
        let (i, j) = self.grid_of(k);
        i == 0 || j == 0 || i == self.nx || j == self.ny
    }

    /// Element sizes (hx, hy) = (Lx / nx, Ly / ny) of the structured mesh (m).
    pub fn element_sizes(&self) -> (f64, f64) {
        (self.lx / self.nx as f64, self.ly / self.ny as f64)
    }

    /// Structured mesh of the square [0, L]^2 with n x n squares:
    /// [`Mesh::rectangular`]`(side, side, n, n, diagonal)`.
    pub fn structured(side: f64, n: usize, diagonal: Diagonal) -> Result<Mesh> {
        Mesh::rectangular(side, side, n, n, diagonal)
    }

    /// Structured mesh of [0, Lx] x [0, Ly] with nx x ny rectangles (2 nx ny triangles);
    /// every triangle gets phase 0. Fails for nx or ny < 2, or for an odd one with the
    /// mirrored diagonal.
    pub fn rectangular(lx: f64, ly: f64, nx: usize, ny: usize, diagonal: Diagonal) -> Result<Mesh> {
        if nx < 2 || ny < 2 {
            return Err(Error::invalid(format!(
                "fem mesh must have >= 2 elements along x and y, got {nx} x {ny}"
            )));
        }
        if diagonal == Diagonal::Mirrored && (nx % 2 != 0 || ny % 2 != 0) {
            return Err(Error::invalid(format!(
                "fem mesh must have an even number of elements along x and y for the \
                 mirrored diagonal, got {nx} x {ny}"
            )));
        }
        for (name, length) in [("Lx", lx), ("Ly", ly)] {
            if !(length.is_finite() && length > 0.0) {
                return Err(Error::invalid(format!(
                    "mesh length {name} must be > 0, got {length}"
                )));
            }
        }
        let elements = nx.checked_mul(ny).and_then(|e| e.checked_mul(2));
        let Some(elements) = elements.filter(|&e| e < (1 << 26)) else {
            return Err(Error::invalid(format!(
                "fem mesh {nx} x {ny} too large (2 nx ny must stay below 2^26 triangles); \
                 lower --mesh-n"
            )));
        };
        let (hx, hy) = (lx / nx as f64, ly / ny as f64);
        let (mx, my) = (nx + 1, ny + 1);
        let mut nodes = Vec::with_capacity(mx * my);
        for j in 0..my {
            for i in 0..mx {
                // Exact edge coordinates on the boundary.
                let x = if i == nx { lx } else { i as f64 * hx };
                let y = if j == ny { ly } else { j as f64 * hy };
                nodes.push([x, y]);
            }
        }
        let mut triangles = Vec::with_capacity(elements);
        let (half_x, half_y) = (nx / 2, ny / 2);
        for j in 0..ny {
            for i in 0..nx {
                let n00 = (j * mx + i) as u32;
                let n10 = n00 + 1;
                let n01 = n00 + mx as u32;
                let n11 = n01 + 1;
                let slash = match diagonal {
                    Diagonal::Uniform => true,
                    Diagonal::Mirrored => (i < half_x) == (j < half_y),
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
            nx,
            ny,
            lx,
            ly,
            nodes,
            phase: vec![0; triangles.len()],
            triangles,
            snapped_nodes: 0,
            unfitted_edges: 0,
        })
    }

    /// The structured or fitted mesh of the cell with nx x ny elements by the rule of
    /// [`mesh_dimensions`], with phases by centroid (1 in the inclusion; a phase image
    /// meshed as its pixels gets each pixel's label). Refuses a mesh too coarse for the
    /// circles ([`MIN_ELEMENTS_ACROSS_FIBRE`], [`MIN_ELEMENTS_ACROSS_GAP`]). The fitted
    /// mesh fits every circle in turn ([`Mesh::fit_to_circle`]), so the circles must stay
    /// 2 h clear of the cell boundary and [`MIN_FITTED_GAP`] h clear of one another (h the
    /// larger element size); a phase image has nothing to fit.
    pub fn for_cell(cell: &Cell, n: usize, kind: MeshKind, diagonal: Diagonal) -> Result<Mesh> {
        cell.geometry.validate()?;
        if kind == MeshKind::Conforming {
            return Err(Error::invalid(
                "the conforming mesh is not a node grid: it is built by \
                 fem::conforming::conforming_mesh",
            ));
        }
        let (nx, ny) = mesh_dimensions(cell, n, diagonal);
        let mut mesh = Mesh::rectangular(cell.lx(), cell.ly(), nx, ny, diagonal)?;
        check_elements_across(cell, n, diagonal)?;
        if kind == MeshKind::Fitted {
            let circles = cell.geometry.circles().ok_or_else(|| {
                Error::invalid(
                    "fitted mesh: a phase image has no circle to fit; use --mesh structured",
                )
            })?;
            let h = mesh.element_size();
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
                    mesh_n_for(
                        cell,
                        diagonal,
                        gap / MIN_FITTED_GAP,
                        (MIN_FITTED_GAP * cell.lx() / gap).ceil().min(1e9) as usize
                    )
                )));
            }
            for c in circles {
                mesh.fit_to_circle(c.centre, c.radius)?;
            }
        }
        mesh.set_phases(|x, y| u8::from(cell.inclusion_at(x, y)));
        Ok(mesh)
    }

    /// The larger element size max(hx, hy) (m).
    pub fn element_size(&self) -> f64 {
        let (hx, hy) = self.element_sizes();
        hx.max(hy)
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
    /// disc, and the interface is the inscribed polygon of the moved nodes. With h the
    /// larger element size ([`Mesh::element_size`]), a moved node travels at most half the
    /// longest crossing edge (h / sqrt 2). The circle must stay clear of the
    /// boundary (R + 2 h less than the distance from the centre to the edges). Afterwards
    /// every triangle is checked: an inverted or degenerate one (area at most 1e-3 of the
    /// structured hx hy / 2, see [`Mesh::min_area_ratio`]) is an error, never a silent bad
    /// mesh.
    pub fn fit_to_circle(&mut self, centre: [f64; 2], radius: f64) -> Result<()> {
        let h = self.element_size();
        let margin = centre[0]
            .min(centre[1])
            .min(self.lx - centre[0])
            .min(self.ly - centre[1]);
        if !(radius > 0.0 && radius + 2.0 * h < margin) {
            return Err(Error::invalid(format!(
                "fitted mesh: the circle at ({}, {}) (R = {radius}) must stay 2 h = {} clear \
                 of the cell boundary (a fibre crossing the boundary is not fitted); use \
                 --mesh structured",
                centre[0],
                centre[1],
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

    /// Smallest triangle area divided by the structured area hx hy / 2 (negative if a
    /// triangle is inverted; 1 for the structured mesh).
    pub fn min_area_ratio(&self) -> f64 {
        let (hx, hy) = self.element_sizes();
        self.triangles
            .iter()
            .map(|t| {
                let p = t.map(|k| self.nodes[k as usize]);
                signed_area(p[0], p[1], p[2])
            })
            .fold(f64::INFINITY, f64::min)
            / (0.5 * hx * hy)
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

    /// Node lists of the four edges: (bottom y = 0, top y = Ly, left x = 0, right x = Lx),
    /// each ordered by increasing coordinate along the edge, corners included.
    pub fn edge_nodes(&self) -> [Vec<usize>; 4] {
        let (nx, ny) = (self.nx, self.ny);
        [
            (0..=nx).map(|i| self.node(i, 0)).collect(),
            (0..=nx).map(|i| self.node(i, ny)).collect(),
            (0..=ny).map(|j| self.node(0, j)).collect(),
            (0..=ny).map(|j| self.node(nx, j)).collect(),
        ]
    }
}
