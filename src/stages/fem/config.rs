//! The FE solver's settings: the `[fem]` section of a configuration, its choices (mesh
//! family, diagonal split, element family, fill ordering) and their checks. Kept apart
//! from the solver (imports of the core only), so that code holding the settings
//! without solving (a study's setup) does not depend on the solver's code.

use serde::{Deserialize, Serialize};

use crate::core::error::{Error, Result};

/// Parameters of the FE solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct FemConfig {
    /// Elements along x, n; the paper's square cell has n x n squares (2 n^2 triangles).
    /// Paper: 700. A rectangular cell Lx x Ly has ny = round(n Ly / Lx) elements along y
    /// (the nearest even number with the mirrored diagonal), so the elements stay nearly
    /// square; a phase image of n pixels along x is meshed as its pixels
    /// ([`super::mesh::mesh_dimensions`]).
    pub mesh_n: usize,
    /// Structured (the paper's) or fitted to the fibre.
    pub mesh: MeshKind,
    /// Split of the squares: `uniform` (one diagonal everywhere) or `mirrored` (mirror
    /// symmetric about x = Lx/2 and y = Ly/2; needs an even n).
    pub diagonal: Diagonal,
    /// Contrasts of a sweep factorized at the same time, each on its own thread with its
    /// own Cholesky factor ([`super::memory_estimate`] gives its size); the factorization itself
    /// is sequential, so 2 keeps two cores busy when a sweep runs alone. 1 = one after the
    /// other.
    pub concurrent_solves: usize,
    /// Mesh size n of the VTK field files written with the report (ASCII VTK grows as
    /// n^2).
    pub vtk_mesh_n: usize,
    /// Fill-reducing ordering of the Cholesky factorization: `nested-dissection` (of the
    /// node grid, the default) or `amd` (faer's approximate minimum degree). Results
    /// agree to round-off; `cargo bench --bench fem` compares their factor size and time.
    /// (The conforming mesh and P2 elements always use AMD.)
    pub ordering: FillOrdering,
    /// Element family: `p1` (the default, the paper's) or `p2` (quadratic isoparametric,
    /// curved along the fibres on the conforming mesh). P2, like the conforming mesh,
    /// solves through [`super::unstructured`].
    #[serde(skip_serializing_if = "ElementKind::is_default")]
    pub element: ElementKind,
    /// Target element size relative to the cell side min(Lx, Ly) (dimensionless): the
    /// conforming mesh's h = mesh_size min(Lx, Ly); a structured or fitted mesh takes
    /// n = ceil(Lx / h). None: the conforming mesh takes its own reference size
    /// ([`CONFORMING_MESH_SIZE`], by element), the structured and fitted meshes h =
    /// Lx / mesh_n.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh_size: Option<f64>,
    /// Also solve at half the element size (h / 2, or 2 n) and report the change of the
    /// value and its Richardson error estimate ([`super::FemMethod::refine_rate`]).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub refine_check: bool,
}

impl Default for FemConfig {
    fn default() -> Self {
        FemConfig {
            mesh_n: 700,
            mesh: MeshKind::Structured,
            diagonal: Diagonal::Uniform,
            concurrent_solves: 2,
            vtk_mesh_n: 200,
            ordering: FillOrdering::default(),
            element: ElementKind::P1,
            mesh_size: None,
            refine_check: false,
        }
    }
}

/// The conforming mesh's element size relative to the cell side when `mesh_size` is not
/// given, by element: (P1, P2). Reference-quality sizes of their own (the structured
/// mesh's `mesh_n` would ask for millions of unknowns there): a few 1e4 to 1e5 unknowns
/// on the paper's cell, where `--refine-check` states the error of the answer.
pub const CONFORMING_MESH_SIZE: (f64, f64) = (0.005, 0.0125);

impl FemConfig {
    /// The element size relative to the cell side min(Lx, Ly) (dimensionless) the mesh
    /// is built with: `mesh_size`, or on the conforming mesh its default
    /// ([`CONFORMING_MESH_SIZE`]); None for a structured or fitted mesh sized by `mesh_n`.
    pub fn relative_size(&self) -> Option<f64> {
        match (self.mesh_size, self.mesh, self.element) {
            (Some(s), _, _) => Some(s),
            (None, MeshKind::Conforming, ElementKind::P1) => Some(CONFORMING_MESH_SIZE.0),
            (None, MeshKind::Conforming, ElementKind::P2) => Some(CONFORMING_MESH_SIZE.1),
            (None, _, _) => None,
        }
    }

    /// Checks n >= 2 (even for the mirrored diagonal), n small enough for the element
    /// encoding, and at least one concurrent solve.
    pub fn validate(&self) -> Result<()> {
        for (name, n) in [("mesh_n", self.mesh_n), ("vtk_mesh_n", self.vtk_mesh_n)] {
            if n < 2 {
                return Err(Error::invalid(format!("fem {name} must be >= 2, got {n}")));
            }
            if self.diagonal == Diagonal::Mirrored && n % 2 != 0 {
                return Err(Error::invalid(format!(
                    "fem {name} must be even with the mirrored diagonal, got {n}"
                )));
            }
            if 2 * n * n >= (1 << 26) {
                return Err(Error::invalid(format!(
                    "fem {name} = {n} is too large (max 5792)"
                )));
            }
        }
        if self.concurrent_solves == 0 {
            return Err(Error::invalid("fem concurrent_solves must be >= 1"));
        }
        if let Some(h) = self.mesh_size {
            if !(h.is_finite() && h > 0.0 && h <= 0.5) {
                return Err(Error::invalid(format!(
                    "fem mesh_size (element size / cell side) must be in (0, 0.5], got {h}"
                )));
            }
        }
        Ok(())
    }
}

/// How each square of the structured mesh is split into two triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Diagonal {
    /// Every square split along the same diagonal, from (i, j) to (i + 1, j + 1): the
    /// usual structured mesh. It is symmetric under x <-> y and under the half-turn, not
    /// under the mirrors x -> L - x, y -> L - y.
    Uniform,
    /// The diagonal mirrored in each quadrant (nx, ny even), pointing to the cell centre, so the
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
    /// nx x ny rectangles split in two triangles; phase by triangle centroid (the paper's).
    Structured,
    /// Structured mesh with nodes near the fibre moved onto the circle (see [`super::Mesh::fitted`]).
    Fitted,
    /// Constrained Delaunay triangulation with the fibre boundaries as edges, periodic
    /// (see [`super::conforming`]).
    Conforming,
}

impl crate::core::choice::Choice for MeshKind {
    const NAMES: &'static [(Self, &'static str)] = &[
        (MeshKind::Structured, "structured"),
        (MeshKind::Fitted, "fitted"),
        (MeshKind::Conforming, "conforming"),
    ];
}

/// The fill-reducing ordering given to the symbolic Cholesky factorization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FillOrdering {
    /// Geometric nested dissection of the node grid (the default, fastest here).
    #[default]
    NestedDissection,
    /// faer's approximate minimum degree.
    Amd,
}

impl crate::core::choice::Choice for FillOrdering {
    const NAMES: &'static [(Self, &'static str)] = &[
        (FillOrdering::NestedDissection, "nested-dissection"),
        (FillOrdering::Amd, "amd"),
    ];
}

/// Element family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ElementKind {
    /// Linear triangles (3 nodes), the paper's.
    #[default]
    P1,
    /// Quadratic isoparametric triangles (6 nodes), curved along the fibre boundaries.
    P2,
}

impl ElementKind {
    /// True for the default (P1).
    pub fn is_default(&self) -> bool {
        *self == ElementKind::P1
    }

    /// Nodes per element.
    pub fn nodes(&self) -> usize {
        match self {
            ElementKind::P1 => 3,
            ElementKind::P2 => 6,
        }
    }
}

impl crate::core::choice::Choice for ElementKind {
    const NAMES: &'static [(Self, &'static str)] =
        &[(ElementKind::P1, "p1"), (ElementKind::P2, "p2")];
}
