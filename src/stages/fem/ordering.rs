//! Fill-reducing orderings of the reduced FE system.
//!
//! The meshes of this module are logically structured: node (i, j), i = 0..=nx,
//! j = 0..=ny, is
//! connected only to nodes (i', j') with |i - i'| <= 1 and |j - j'| <= 1, whatever the
//! diagonal split and whatever the fitted-mesh node moves. So a full grid line of nodes
//! separates the nodes on its two sides, and nested dissection needs no graph partitioner:
//! split the node rectangle across its longer side by the middle line, order both halves
//! recursively, then the separator line (George 1973). For the 5-point-like P1 graph of
//! n^2 nodes this gives O(n^2 log n) factor entries and O(n^3) flops, against the
//! noticeably larger fill of AMD on these matrices.
//!
//! A periodic grid (a torus of nx x ny nodes, image nodes identified) first loses its
//! wrap-around: one grid column (then one grid row) is ordered last, leaving a plain
//! rectangle. The node order is expanded to the unknowns through the [`DofMap`]: each
//! node's unknowns stay together, prescribed components are skipped, an identified
//! unknown takes the place of its first node in the order, and an unknown shared by more
//! than four nodal components (the common top-edge displacement of the `plane` tension
//! test, a dense row and column) is ordered after all others. Any permutation gives the
//! same (exact) factorization up to round-off; this one only makes it cheap.

use super::assembly::{Dof, DofMap};
pub use super::config::FillOrdering;
use super::mesh::Mesh;
use crate::core::error::{Error, Result};

/// Rectangles of nodes at most this large are not split further.
const LEAF_NODES: usize = 64;

/// A rectangle of grid nodes [i0, i1) x [j0, j1), possibly periodic along i or j.
#[derive(Debug, Clone, Copy)]
struct Block {
    i0: usize,
    i1: usize,
    j0: usize,
    j1: usize,
    wrap_i: bool,
    wrap_j: bool,
}

/// Appends the nested-dissection elimination order of `b` (node indices `j * stride + i`).
fn dissect(b: Block, stride: usize, out: &mut Vec<usize>) {
    let (w, h) = (b.i1.saturating_sub(b.i0), b.j1.saturating_sub(b.j0));
    if w == 0 || h == 0 {
        return;
    }
    if b.wrap_i {
        // Column i0 cuts the ring along i: order it after the rest.
        dissect(
            Block {
                i0: b.i0 + 1,
                wrap_i: false,
                ..b
            },
            stride,
            out,
        );
        out.extend((b.j0..b.j1).map(|j| j * stride + b.i0));
        return;
    }
    if b.wrap_j {
        dissect(
            Block {
                j0: b.j0 + 1,
                wrap_j: false,
                ..b
            },
            stride,
            out,
        );
        out.extend((b.i0..b.i1).map(|i| b.j0 * stride + i));
        return;
    }
    if w * h <= LEAF_NODES || (w < 3 && h < 3) {
        for j in b.j0..b.j1 {
            out.extend((b.i0..b.i1).map(|i| j * stride + i));
        }
        return;
    }
    if w >= h {
        let s = b.i0 + w / 2;
        dissect(Block { i1: s, ..b }, stride, out);
        dissect(Block { i0: s + 1, ..b }, stride, out);
        out.extend((b.j0..b.j1).map(|j| j * stride + s));
    } else {
        let s = b.j0 + h / 2;
        dissect(Block { j1: s, ..b }, stride, out);
        dissect(Block { j0: s + 1, ..b }, stride, out);
        out.extend((b.i0..b.i1).map(|i| s * stride + i));
    }
}

/// Elimination order of the mesh nodes by nested dissection: the full (nx+1) x (ny+1)
/// grid, or with `periodic` the nx x ny grid of representative nodes (i < nx, j < ny) on
/// the torus.
pub fn node_order(mesh: &Mesh, periodic: bool) -> Vec<usize> {
    let stride = mesh.nx + 1;
    let (size_x, size_y) = if periodic {
        (mesh.nx, mesh.ny)
    } else {
        (mesh.nx + 1, mesh.ny + 1)
    };
    let mut out = Vec::with_capacity(size_x * size_y);
    dissect(
        Block {
            i0: 0,
            i1: size_x,
            j0: 0,
            j1: size_y,
            wrap_i: periodic,
            wrap_j: periodic,
        },
        stride,
        &mut out,
    );
    out
}

/// The permutation of the unknowns of `dofs` from a node elimination order: returns
/// `(forward, inverse)` with `forward[new] = old` and `inverse[old] = new`.
pub fn dof_permutation(dofs: &DofMap, nodes: &[usize]) -> Result<(Vec<usize>, Vec<usize>)> {
    let n = dofs.n_free;
    let nc = dofs.ncomp;
    let mut multiplicity = vec![0u32; n];
    for d in &dofs.dofs {
        if let Dof::Free(p) = *d {
            multiplicity[p as usize] += 1;
        }
    }
    let mut inverse = vec![usize::MAX; n];
    let mut forward = Vec::with_capacity(n);
    let n_nodes = dofs.dofs.len() / nc.max(1);
    for &k in nodes {
        if k >= n_nodes {
            return Err(Error::invalid("node order does not match the dof map"));
        }
        for c in 0..nc {
            if let Dof::Free(p) = dofs.get(k, c) {
                let p = p as usize;
                if multiplicity[p] <= 4 && inverse[p] == usize::MAX {
                    inverse[p] = forward.len();
                    forward.push(p);
                }
            }
        }
    }
    // Unknowns not reached (none for the grids here) and the dense shared ones, last.
    for (p, slot) in inverse.iter_mut().enumerate() {
        if *slot == usize::MAX {
            *slot = forward.len();
            forward.push(p);
        }
    }
    Ok((forward, inverse))
}

/// The nested-dissection permutation of the unknowns of `dofs` on `mesh`.
pub fn nested_dissection(
    mesh: &Mesh,
    dofs: &DofMap,
    periodic: bool,
) -> Result<(Vec<usize>, Vec<usize>)> {
    if mesh.nodes.len() != (mesh.nx + 1) * (mesh.ny + 1) {
        return Err(Error::invalid(
            "nested dissection needs the structured node grid",
        ));
    }
    dof_permutation(dofs, &node_order(mesh, periodic))
}
