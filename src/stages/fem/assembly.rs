//! P1 assembly: degrees of freedom with Dirichlet values and identification (periodicity,
//! a shared top-edge displacement), the sparsity pattern of the reduced system, and the
//! element matrices of conduction and plane-stress elasticity.
//!
//! The reduced matrix is stored as its lower triangle in compressed columns. Each stored
//! entry keeps the ordered list of element contributions that add up to it, so the values
//! are gathered in parallel and each sum is taken in the same order on every run
//! (bit-identical results whatever the thread count). The pattern depends on the mesh and
//! the constraints only, not on the materials, so one pattern (and one symbolic
//! factorization) serves a whole contrast sweep.

use std::collections::HashMap;

use rayon::prelude::*;

use super::mesh::{signed_area, Mesh};
use crate::core::error::{Error, Result};

/// What constrains one nodal component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// An unknown of its own.
    Free,
    /// A prescribed value (K or m).
    Fixed(f64),
    /// An unknown shared by every component with the same key (DOF identification:
    /// periodic images, a common top-edge displacement).
    Shared(u64),
}

/// Value of a nodal component in the reduced system. Not the lattice's
/// [`crate::stages::dem::elastic::loading::Dof`]: `Fixed` holds the prescribed value
/// itself (K or m), the lattice's `Prescribed` a factor of the test's imposed displacement,
/// and the index is a `u32` (half the memory on large meshes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dof {
    /// Index of the unknown.
    Free(u32),
    /// Prescribed value.
    Fixed(f64),
}

/// The map from nodal components (node k, component c at `k * ncomp + c`) to unknowns.
#[derive(Debug, Clone)]
pub struct DofMap {
    /// Components per node: 1 (temperature) or 2 (u_x, u_y).
    pub ncomp: usize,
    pub dofs: Vec<Dof>,
    /// Number of unknowns.
    pub n_free: usize,
}

impl DofMap {
    /// Builds the map from a constraint per (node, component). Unknowns are numbered in
    /// order of first appearance (node-major), so the numbering is deterministic.
    pub fn build(
        n_nodes: usize,
        ncomp: usize,
        constraint: impl Fn(usize, usize) -> Constraint,
    ) -> Result<DofMap> {
        let mut dofs = Vec::with_capacity(n_nodes * ncomp);
        let mut shared: HashMap<u64, u32> = HashMap::new();
        let mut next: u64 = 0;
        for k in 0..n_nodes {
            for c in 0..ncomp {
                let dof = match constraint(k, c) {
                    Constraint::Free => {
                        next += 1;
                        Dof::Free((next - 1) as u32)
                    }
                    Constraint::Fixed(v) => {
                        if !v.is_finite() {
                            return Err(Error::invalid(format!("non-finite prescribed value {v}")));
                        }
                        Dof::Fixed(v)
                    }
                    Constraint::Shared(key) => Dof::Free(*shared.entry(key).or_insert_with(|| {
                        next += 1;
                        (next - 1) as u32
                    })),
                };
                dofs.push(dof);
            }
        }
        if next >= u32::MAX as u64 {
            return Err(Error::invalid("too many unknowns"));
        }
        if next == 0 {
            return Err(Error::invalid("no unknowns: every component is prescribed"));
        }
        Ok(DofMap {
            ncomp,
            dofs,
            n_free: next as usize,
        })
    }

    /// The DOF of component `c` of node `k`.
    #[inline]
    pub fn get(&self, k: usize, c: usize) -> Dof {
        self.dofs[k * self.ncomp + c]
    }

    /// Nodal values from the solution `x` of the reduced system.
    pub fn expand(&self, x: &[f64]) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|d| match *d {
                Dof::Free(p) => x[p as usize],
                Dof::Fixed(v) => v,
            })
            .collect()
    }
}

/// Gradients of the three barycentric shape functions (1/m) and the area (m^2) of a triangle.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    pub grad: [[f64; 2]; 3],
    pub area: f64,
}

/// Geometry of every triangle; fails on an inverted or degenerate triangle.
pub fn geometries(mesh: &Mesh) -> Result<Vec<Geometry>> {
    mesh.triangles
        .par_iter()
        .map(|t| {
            let [p0, p1, p2] = t.map(|k| mesh.nodes[k as usize]);
            let area = signed_area(p0, p1, p2);
            if area.is_nan() || area <= 0.0 {
                return Err(Error::numerical(format!(
                    "inverted or degenerate triangle {t:?} (area {area:e})"
                )));
            }
            let s = 0.5 / area;
            Ok(Geometry {
                grad: [
                    [(p1[1] - p2[1]) * s, (p2[0] - p1[0]) * s],
                    [(p2[1] - p0[1]) * s, (p0[0] - p2[0]) * s],
                    [(p0[1] - p1[1]) * s, (p1[0] - p0[0]) * s],
                ],
                area,
            })
        })
        .collect()
}

/// The constitutive law of each phase (index = the mesh's phase label).
#[derive(Debug, Clone)]
pub enum Physics {
    /// Steady conduction: isotropic conductivity per phase (W/(m K)); unknown T (K).
    Conduction(Vec<f64>),
    /// Plane-stress elasticity: Voigt stiffness per phase (Pa), engineering shear
    /// (`[sxx, syy, sxy] = D [exx, eyy, gxy]`); unknowns u_x, u_y (m).
    Elasticity(Vec<[[f64; 3]; 3]>),
}

impl Physics {
    /// Components per node.
    pub fn ncomp(&self) -> usize {
        match self {
            Physics::Conduction(_) => 1,
            Physics::Elasticity(_) => 2,
        }
    }

    fn phases(&self) -> usize {
        match self {
            Physics::Conduction(k) => k.len(),
            Physics::Elasticity(d) => d.len(),
        }
    }

    /// Checks that every phase label of the mesh has a material.
    pub fn check(&self, mesh: &Mesh) -> Result<()> {
        let max = mesh.phase.iter().copied().max().unwrap_or(0) as usize;
        if max >= self.phases() {
            return Err(Error::invalid(format!(
                "mesh phase {max} has no material ({} given)",
                self.phases()
            )));
        }
        Ok(())
    }

    /// Entry of the element matrix per unit thickness, row (node a, component i),
    /// column (node b, component j): conduction A k grad(phi_a).grad(phi_b);
    /// elasticity A (B_a^T D B_b)_{ij}, with B_a = [[gx, 0], [0, gy], [gy, gx]].
    #[inline]
    pub fn entry(&self, g: &Geometry, phase: u8, a: usize, i: usize, b: usize, j: usize) -> f64 {
        let (ga, gb) = (g.grad[a], g.grad[b]);
        match self {
            Physics::Conduction(k) => g.area * k[phase as usize] * (ga[0] * gb[0] + ga[1] * gb[1]),
            Physics::Elasticity(d) => {
                let d = &d[phase as usize];
                // Column i of B_a and column j of B_b as Voigt vectors.
                let ba = if i == 0 {
                    [ga[0], 0.0, ga[1]]
                } else {
                    [0.0, ga[1], ga[0]]
                };
                let bb = if j == 0 {
                    [gb[0], 0.0, gb[1]]
                } else {
                    [0.0, gb[1], gb[0]]
                };
                let mut s = 0.0;
                for k in 0..3 {
                    if ba[k] != 0.0 {
                        s += ba[k] * (d[k][0] * bb[0] + d[k][1] * bb[1] + d[k][2] * bb[2]);
                    }
                }
                g.area * s
            }
        }
    }
}

/// Lower-triangle CSC pattern of the reduced matrix with, for each stored entry, its
/// ordered element contributions `element << 6 | (row_local * 6 + col_local)`, where a
/// local index is `node_in_triangle * ncomp + component`.
#[derive(Debug, Clone)]
pub struct Pattern {
    pub n: usize,
    pub ncomp: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// Start of each stored entry's contributions in `contrib` (length nnz + 1).
    pub slot_ptr: Vec<usize>,
    pub contrib: Vec<u32>,
}

/// Columns handled per parallel task when building the pattern.
const COLUMN_CHUNK: usize = 2048;

impl Pattern {
    /// Builds the pattern of the reduced matrix for `mesh` under `dofs` (parallel over
    /// column blocks, concatenated in column order).
    pub fn build(mesh: &Mesh, dofs: &DofMap) -> Result<Pattern> {
        let ncomp = dofs.ncomp;
        let n_nodes = mesh.nodes.len();
        if dofs.dofs.len() != n_nodes * ncomp {
            return Err(Error::invalid("dof map does not match the mesh"));
        }
        if mesh.triangles.len() >= (1 << 26) {
            return Err(Error::invalid(
                "too many triangles for the contribution encoding",
            ));
        }
        // node -> triangles (CSR)
        let mut node_ptr = vec![0usize; n_nodes + 1];
        for t in &mesh.triangles {
            for &k in t {
                node_ptr[k as usize + 1] += 1;
            }
        }
        for k in 0..n_nodes {
            node_ptr[k + 1] += node_ptr[k];
        }
        let mut fill = node_ptr.clone();
        let mut node_tri = vec![0u32; node_ptr[n_nodes]];
        for (e, t) in mesh.triangles.iter().enumerate() {
            for &k in t {
                node_tri[fill[k as usize]] = e as u32;
                fill[k as usize] += 1;
            }
        }
        // unknown -> nodal components (CSR)
        let n = dofs.n_free;
        let mut dof_ptr = vec![0usize; n + 1];
        for d in &dofs.dofs {
            if let Dof::Free(p) = d {
                dof_ptr[*p as usize + 1] += 1;
            }
        }
        for p in 0..n {
            dof_ptr[p + 1] += dof_ptr[p];
        }
        let mut fill = dof_ptr.clone();
        let mut dof_comp = vec![0usize; dof_ptr[n]];
        for (kc, d) in dofs.dofs.iter().enumerate() {
            if let Dof::Free(p) = d {
                dof_comp[fill[*p as usize]] = kc;
                fill[*p as usize] += 1;
            }
        }
        struct Block {
            col_len: Vec<usize>,
            rows: Vec<usize>,
            slot_len: Vec<usize>,
            contrib: Vec<u32>,
        }
        let blocks: Vec<Block> = (0..n.div_ceil(COLUMN_CHUNK))
            .into_par_iter()
            .map(|blk| {
                let mut out = Block {
                    col_len: Vec::new(),
                    rows: Vec::new(),
                    slot_len: Vec::new(),
                    contrib: Vec::new(),
                };
                let mut items: Vec<(u32, u32)> = Vec::new();
                for q in blk * COLUMN_CHUNK..((blk + 1) * COLUMN_CHUNK).min(n) {
                    items.clear();
                    for &kc in &dof_comp[dof_ptr[q]..dof_ptr[q + 1]] {
                        let (node, i) = (kc / ncomp, kc % ncomp);
                        for &e in &node_tri[node_ptr[node]..node_ptr[node + 1]] {
                            let tri = &mesh.triangles[e as usize];
                            let a = tri.iter().position(|&v| v as usize == node).unwrap_or(0);
                            let col_local = a * ncomp + i;
                            for (b, &nb) in tri.iter().enumerate() {
                                for j in 0..ncomp {
                                    if let Dof::Free(p) = dofs.get(nb as usize, j) {
                                        if p as usize >= q {
                                            let row_local = b * ncomp + j;
                                            let code = (row_local * 6 + col_local) as u32;
                                            items.push((p, e << 6 | code));
                                        }
                                    }
                                }
                            }
                        }
                    }
                    items.sort_unstable();
                    let mut len = 0;
                    let mut last = u32::MAX;
                    for &(p, c) in &items {
                        if p != last {
                            out.rows.push(p as usize);
                            out.slot_len.push(0);
                            last = p;
                            len += 1;
                        }
                        *out.slot_len.last_mut().unwrap_or(&mut 0) += 1;
                        out.contrib.push(c);
                    }
                    out.col_len.push(len);
                }
                out
            })
            .collect();
        let nnz: usize = blocks.iter().map(|b| b.rows.len()).sum();
        let n_contrib: usize = blocks.iter().map(|b| b.contrib.len()).sum();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(nnz);
        let mut slot_ptr = Vec::with_capacity(nnz + 1);
        let mut contrib = Vec::with_capacity(n_contrib);
        col_ptr.push(0);
        slot_ptr.push(0);
        for b in blocks {
            for len in b.col_len {
                col_ptr.push(col_ptr.last().copied().unwrap_or(0) + len);
            }
            row_idx.extend(b.rows);
            for len in b.slot_len {
                slot_ptr.push(slot_ptr.last().copied().unwrap_or(0) + len);
            }
            contrib.extend(b.contrib);
        }
        Ok(Pattern {
            n,
            ncomp,
            col_ptr,
            row_idx,
            slot_ptr,
            contrib,
        })
    }

    /// Stored entries (lower triangle).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Values of the stored entries for `physics` (W/K or N/m, times the thickness),
    /// gathered in parallel, each entry summed in its fixed contribution order.
    pub fn values(
        &self,
        mesh: &Mesh,
        geometry: &[Geometry],
        physics: &Physics,
        thickness: f64,
    ) -> Vec<f64> {
        let nc = self.ncomp;
        let mut values = vec![0.0; self.nnz()];
        values
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(chunk, out)| {
                let base = chunk * 4096;
                for (k, v) in out.iter_mut().enumerate() {
                    let s = base + k;
                    let mut sum = 0.0;
                    for &c in &self.contrib[self.slot_ptr[s]..self.slot_ptr[s + 1]] {
                        let e = (c >> 6) as usize;
                        let code = (c & 63) as usize;
                        let (row_local, col_local) = (code / 6, code % 6);
                        sum += physics.entry(
                            &geometry[e],
                            mesh.phase[e],
                            row_local / nc,
                            row_local % nc,
                            col_local / nc,
                            col_local % nc,
                        );
                    }
                    *v = sum * thickness;
                }
            });
        values
    }
}

/// Right-hand side of the reduced system from the prescribed values:
/// b_p = - sum over elements of K_e(p, fixed) u_fixed (serial, element order).
pub fn dirichlet_rhs(
    mesh: &Mesh,
    geometry: &[Geometry],
    physics: &Physics,
    dofs: &DofMap,
    thickness: f64,
) -> Vec<f64> {
    let nc = dofs.ncomp;
    let mut rhs = vec![0.0; dofs.n_free];
    for (e, tri) in mesh.triangles.iter().enumerate() {
        let has_value = tri.iter().any(|&k| {
            (0..nc).any(|c| matches!(dofs.get(k as usize, c), Dof::Fixed(v) if v != 0.0))
        });
        if !has_value {
            continue;
        }
        for (a, &na) in tri.iter().enumerate() {
            for i in 0..nc {
                let Dof::Free(p) = dofs.get(na as usize, i) else {
                    continue;
                };
                for (b, &nb) in tri.iter().enumerate() {
                    for j in 0..nc {
                        if let Dof::Fixed(v) = dofs.get(nb as usize, j) {
                            if v != 0.0 {
                                rhs[p as usize] -= thickness
                                    * physics.entry(&geometry[e], mesh.phase[e], a, i, b, j)
                                    * v;
                            }
                        }
                    }
                }
            }
        }
    }
    rhs
}

/// Nodal internal forces (heat flows, W, or forces, N) f = K u of the full, unreduced
/// system for nodal values `u` (length nodes * ncomp). At a prescribed component it is
/// the reaction; summed over an edge, the edge's total heat inflow or force. Only the
/// triangles for which `include` is true contribute (e.g. those touching the boundary,
/// which gives the exact values at boundary nodes at a fraction of the cost).
#[allow(clippy::too_many_arguments)]
pub fn nodal_forces(
    mesh: &Mesh,
    geometry: &[Geometry],
    physics: &Physics,
    ncomp: usize,
    u: &[f64],
    thickness: f64,
    include: impl Fn(&[u32; 3]) -> bool,
) -> Vec<f64> {
    let mut f = vec![0.0; u.len()];
    for (e, tri) in mesh.triangles.iter().enumerate() {
        if !include(tri) {
            continue;
        }
        for (a, &na) in tri.iter().enumerate() {
            for i in 0..ncomp {
                let mut s = 0.0;
                for (b, &nb) in tri.iter().enumerate() {
                    for j in 0..ncomp {
                        s += physics.entry(&geometry[e], mesh.phase[e], a, i, b, j)
                            * u[nb as usize * ncomp + j];
                    }
                }
                f[na as usize * ncomp + i] += thickness * s;
            }
        }
    }
    f
}

/// Gradient of a P1 scalar field in each triangle (K/m).
pub fn element_gradients(mesh: &Mesh, geometry: &[Geometry], t: &[f64]) -> Vec<[f64; 2]> {
    mesh.triangles
        .par_iter()
        .zip(geometry)
        .map(|(tri, g)| {
            let mut grad = [0.0; 2];
            for (a, &k) in tri.iter().enumerate() {
                grad[0] += g.grad[a][0] * t[k as usize];
                grad[1] += g.grad[a][1] * t[k as usize];
            }
            grad
        })
        .collect()
}

/// Voigt strain `[exx, eyy, gxy]` of a P1 displacement field in each triangle.
pub fn element_strains(mesh: &Mesh, geometry: &[Geometry], u: &[f64]) -> Vec<[f64; 3]> {
    mesh.triangles
        .par_iter()
        .zip(geometry)
        .map(|(tri, g)| {
            let mut eps = [0.0; 3];
            for (a, &k) in tri.iter().enumerate() {
                let (ux, uy) = (u[2 * k as usize], u[2 * k as usize + 1]);
                let [gx, gy] = g.grad[a];
                eps[0] += gx * ux;
                eps[1] += gy * uy;
                eps[2] += gy * ux + gx * uy;
            }
            eps
        })
        .collect()
}
