//! The boundary value problems of [`super::problems`] on any [`LagrangeMesh`] (P1 or P2,
//! structured, fitted or conforming): the same DEM-style tests (both directions) and
//! periodic homogenization, with the same definitions of the apparent and effective
//! values, for meshes that are not a node grid.
//!
//! Cell-edge nodes are recognized by their exact coordinates (x = 0, x = Lx, y = 0,
//! y = Ly; every mesher here puts them there exactly). Periodicity identifies a node on
//! x = Lx (y = Ly) with the node of the same y (x) on x = 0 (y = 0), which must exist: a
//! missing partner is an error (a non-periodic mesh), never a silent mismatch. The
//! fluctuation is fixed to 0 at the corner node (0, 0).
//!
//! The reduced matrix is assembled as its lower triangle (compressed columns) in element
//! order (deterministic), and factorized by sparse Cholesky with faer's AMD ordering.
//! DEM-style heat flows and forces are the reactions (K u summed over an edge's nodes),
//! the free-edge mean displacement integrates the trace exactly (trapezoid for P1,
//! Simpson for P2), and periodic tensors are the quadrature volume averages of the flux
//! or stress.

use std::collections::HashMap;

use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use rayon::prelude::*;

use super::assembly::{Constraint, Dof, DofMap, Physics};
use super::limits::{self, Coupling, FibreLimit, Topology, FIBRE};
use super::p2::{element_load, element_matrix, element_mean_flux, LagrangeMesh};
use super::problems::{
    check_inputs, edge_dof_map, Bvp, Outcome, Sides, Temperatures, Timings, APPLIED_STRAIN,
};
use crate::core::case::TopEdge;
use crate::core::error::{Error, Result};
use crate::core::linalg::{Par, SpdSymbolic, SupernodalThreshold};

/// The cell edges node `k` lies on (by its exact coordinates).
fn sides(mesh: &LagrangeMesh, k: usize) -> Sides {
    let [x, y] = mesh.nodes[k];
    Sides {
        left: x == 0.0,
        right: x == mesh.lx,
        bottom: y == 0.0,
        top: y == mesh.ly,
    }
}

/// The periodic master of every node: itself, or its image on x = 0 / y = 0.
fn periodic_masters(mesh: &LagrangeMesh) -> Result<Vec<usize>> {
    let mut low: HashMap<(u64, u64), usize> = HashMap::new();
    for (k, p) in mesh.nodes.iter().enumerate() {
        if p[0] == 0.0 || p[1] == 0.0 {
            low.insert((p[0].to_bits(), p[1].to_bits()), k);
        }
    }
    mesh.nodes
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let x = if p[0] == mesh.lx { 0.0 } else { p[0] };
            let y = if p[1] == mesh.ly { 0.0 } else { p[1] };
            if x == p[0] && y == p[1] {
                Ok(k)
            } else {
                low.get(&(x.to_bits(), y.to_bits()))
                    .copied()
                    .ok_or_else(|| {
                        Error::invalid(format!(
                            "periodic FE: node {k} at ({}, {}) has no image on the opposite cell \
                         edge (the mesh is not periodic)",
                            p[0], p[1]
                        ))
                    })
            }
        })
        .collect()
}

/// The DOF map of `bvp` on `mesh` (the constraints of [`super::problems`]).
pub fn dof_map(mesh: &LagrangeMesh, bvp: Bvp, temperatures: Temperatures) -> Result<DofMap> {
    let n = mesh.nodes.len();
    if let Some(dofs) = edge_dof_map(n, bvp, temperatures, (mesh.lx, mesh.ly), |k| sides(mesh, k)) {
        return dofs;
    }
    let masters = periodic_masters(mesh)?;
    let corner = mesh
        .nodes
        .iter()
        .position(|p| p[0] == 0.0 && p[1] == 0.0)
        .ok_or_else(|| Error::invalid("periodic FE: the mesh has no node at (0, 0)"))?;
    DofMap::build(n, bvp.ncomp(), |k, c| {
        let m = masters[k];
        if m == corner {
            Constraint::Fixed(0.0)
        } else {
            Constraint::Shared((m * 2 + c) as u64)
        }
    })
}

/// A prepared problem on an unstructured mesh: DOFs, the lower-triangle pattern and its
/// symbolic factorization (independent of the materials).
pub struct UnstructuredProblem {
    pub bvp: Bvp,
    pub mesh: std::sync::Arc<LagrangeMesh>,
    pub dofs: DofMap,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SpdSymbolic,
    pub temperatures: Temperatures,
    pub thickness: f64,
    /// The contrast limit the unknowns were built for.
    pub limit: FibreLimit,
    /// The nodal values as functions of the unknowns at a contrast limit
    /// ([`limits::couple`]); `None` at a finite contrast.
    pub coupling: Option<Coupling>,
}

/// A solved problem: the outcome, the unknowns, and the nodal fields of each load case
/// (the total temperature or displacement, macroscopic part included).
#[derive(Debug, Clone)]
pub struct UnstructuredSolution {
    pub outcome: Outcome,
    pub dofs: usize,
    pub nodal: Vec<Vec<f64>>,
}

const CHUNK: usize = 2048;

/// The macroscopic loads of the periodic problems, one per load case: the unit
/// gradients e_x, e_y (K/m) or the strains [eps, 0, 0], [0, eps, 0], [0, 0, eps] (eps =
/// [`APPLIED_STRAIN`]); none for the DEM-style tests.
fn load_cases(bvp: Bvp) -> Vec<[f64; 3]> {
    match (bvp.is_periodic(), bvp.ncomp()) {
        (false, _) => Vec::new(),
        (true, 1) => vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        (true, _) => (0..3)
            .map(|c| {
                let mut e = [0.0; 3];
                e[c] = APPLIED_STRAIN;
                e
            })
            .collect(),
    }
}

impl UnstructuredProblem {
    /// DOFs, pattern and symbolic factorization of `bvp` on `mesh`.
    pub fn new(
        mesh: std::sync::Arc<LagrangeMesh>,
        bvp: Bvp,
        temperatures: Temperatures,
        thickness: f64,
    ) -> Result<UnstructuredProblem> {
        check_inputs(bvp, temperatures, thickness)?;
        let dofs = dof_map(&mesh, bvp, temperatures)?;
        let nc = dofs.ncomp;
        let m = mesh.nodes_per_element();
        let keys: Vec<u64> = mesh
            .elements
            .par_chunks(CHUNK)
            .flat_map_iter(|chunk| {
                let mut out = Vec::new();
                for el in chunk {
                    let mut free = Vec::with_capacity(m * nc);
                    for &node in &el[..m] {
                        for c in 0..nc {
                            if let Dof::Free(p) = dofs.get(node as usize, c) {
                                free.push(p as u64);
                            }
                        }
                    }
                    push_lower_pairs(&free, &mut out);
                }
                out
            })
            .collect();
        let n = dofs.n_free;
        let (col_ptr, row_idx) = lower_pattern(keys, n);
        let structure = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SpdSymbolic::analyse(structure, None, SupernodalThreshold::AUTO)?;
        Ok(UnstructuredProblem {
            bvp,
            mesh,
            dofs,
            col_ptr,
            row_idx,
            symbolic,
            temperatures,
            thickness,
            limit: FibreLimit::Finite,
            coupling: None,
        })
    }

    /// [`UnstructuredProblem::new`] at the contrast `limit`: at c = 0 or inf the unknowns
    /// are coupled ([`limits::couple`]), the fibre elements are left out of the system
    /// (no stiffness, or no strain), the unknown field is the total one and the periodic
    /// tensors come from the energy,
    /// C_jk = (1 / (Lx Ly)) sum_e u_e^(j) . K_e u_e^(k) over the matrix elements (per unit
    /// load; for the unit strains divided by the applied strain squared).
    pub fn with_limit(
        mesh: std::sync::Arc<LagrangeMesh>,
        bvp: Bvp,
        temperatures: Temperatures,
        thickness: f64,
        limit: FibreLimit,
    ) -> Result<UnstructuredProblem> {
        if limit == FibreLimit::Finite {
            return UnstructuredProblem::new(mesh, bvp, temperatures, thickness);
        }
        check_inputs(bvp, temperatures, thickness)?;
        let dofs = dof_map(&mesh, bvp, temperatures)?;
        let loads = load_cases(bvp);
        let coupling = limits::couple(
            &Topology::of_lagrange(&mesh),
            dofs.clone(),
            limit,
            bvp.is_periodic(),
            &loads,
        )?;
        let nc = coupling.ncomp;
        let m = mesh.nodes_per_element();
        let keys: Vec<u64> = (0..mesh.elements.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .filter(|&e| mesh.phase[e] != FIBRE)
            .flat_map_iter(|e| {
                let mut unknowns: Vec<u64> = Vec::new();
                for &node in &mesh.elements[e][..m] {
                    for c in 0..nc {
                        for &(p, _) in coupling.terms(node as usize * nc + c) {
                            unknowns.push(p as u64);
                        }
                    }
                }
                unknowns.sort_unstable();
                unknowns.dedup();
                let mut out = Vec::with_capacity(unknowns.len() * unknowns.len());
                push_lower_pairs(&unknowns, &mut out);
                out
            })
            .collect();
        let n = coupling.n_free;
        let (col_ptr, row_idx) = lower_pattern(keys, n);
        // Every unknown must reach a matrix element, else the system is singular.
        if let Some(q) = (0..n).find(|&q| {
            row_idx[col_ptr[q]..col_ptr[q + 1]]
                .first()
                .is_none_or(|&r| r != q)
        }) {
            return Err(Error::invalid(format!(
                "fem: unknown {q} of the contrast limit touches no matrix element (the \
                 system would be singular)"
            )));
        }
        let structure = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let symbolic = SpdSymbolic::analyse(structure, None, SupernodalThreshold::AUTO)?;
        Ok(UnstructuredProblem {
            bvp,
            mesh,
            dofs,
            col_ptr,
            row_idx,
            symbolic,
            temperatures,
            thickness,
            limit,
            coupling: Some(coupling),
        })
    }

    /// Number of unknowns of the reduced system.
    pub fn unknowns(&self) -> usize {
        self.coupling
            .as_ref()
            .map_or(self.dofs.n_free, |c| c.n_free)
    }

    /// Stored entries of the lower triangle.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Entries of the Cholesky factor.
    pub fn factor_len(&self) -> usize {
        self.symbolic.factor_len()
    }

    fn local_dofs(&self, e: usize) -> ([Dof; 12], usize) {
        let m = self.mesh.nodes_per_element();
        let nc = self.dofs.ncomp;
        let mut d = [Dof::Fixed(0.0); 12];
        for a in 0..m {
            for c in 0..nc {
                d[a * nc + c] = self.dofs.get(self.mesh.elements[e][a] as usize, c);
            }
        }
        (d, m * nc)
    }

    /// Solves for `physics`.
    pub fn solve(&self, physics: &Physics) -> Result<UnstructuredSolution> {
        self.solve_timed(physics).map(|(s, _)| s)
    }

    /// [`UnstructuredProblem::solve`] with the assembly / factorization / solve times.
    pub fn solve_timed(&self, physics: &Physics) -> Result<(UnstructuredSolution, Timings)> {
        if physics.ncomp() != self.bvp.ncomp() {
            return Err(Error::invalid("material law does not match the problem"));
        }
        let max = self.mesh.phase.iter().copied().max().unwrap_or(0) as usize;
        let phases = match physics {
            Physics::Conduction(k) => k.len(),
            Physics::Elasticity(d) => d.len(),
        };
        if max >= phases {
            return Err(Error::invalid(format!(
                "mesh phase {max} has no material ({phases} given)"
            )));
        }
        let mesh = &*self.mesh;
        let t = self.thickness;
        let nc = self.dofs.ncomp;
        let n = self.dofs.n_free;
        let periodic = self.bvp.is_periodic();
        let loads = load_cases(self.bvp);
        if let Some(coupling) = &self.coupling {
            return self.solve_coupled(&self.limit.assembled(physics), coupling, &loads);
        }
        let clock = std::time::Instant::now();
        let mut values = vec![0.0; self.nnz()];
        let mut rhs = vec![vec![0.0; n]; loads.len().max(1)];
        let size = mesh.nodes_per_element() * nc;
        for start in (0..mesh.elements.len()).step_by(CHUNK) {
            let end = (start + CHUNK).min(mesh.elements.len());
            let local: Vec<(Vec<f64>, Vec<f64>)> = (start..end)
                .into_par_iter()
                .map(|e| {
                    let mut k = Vec::new();
                    element_matrix(mesh, e, physics, &mut k);
                    let mut f = vec![0.0; size * loads.len()];
                    for (l, load) in loads.iter().enumerate() {
                        element_load(mesh, e, physics, load, &mut f[l * size..(l + 1) * size]);
                    }
                    (k, f)
                })
                .collect();
            for (e, (k, f)) in (start..end).zip(local) {
                let (d, size) = self.local_dofs(e);
                for a in 0..size {
                    let Dof::Free(p) = d[a] else { continue };
                    let p = p as usize;
                    for b in 0..size {
                        match d[b] {
                            Dof::Free(q) => {
                                let q = q as usize;
                                if p >= q {
                                    let col = &self.row_idx[self.col_ptr[q]..self.col_ptr[q + 1]];
                                    let pos = col.binary_search(&p).map_err(|_| {
                                        Error::numerical("FE pattern misses an entry")
                                    })?;
                                    values[self.col_ptr[q] + pos] += t * k[a * size + b];
                                }
                            }
                            Dof::Fixed(v) => {
                                if v != 0.0 && !periodic {
                                    rhs[0][p] -= t * k[a * size + b] * v;
                                }
                            }
                        }
                    }
                    for (l, r) in rhs.iter_mut().enumerate().take(loads.len()) {
                        r[p] -= t * f[l * size + a];
                    }
                }
            }
        }
        let assembly = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let structure =
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let factor = self
            .symbolic
            .factorize(SparseColMatRef::new(structure, &values), Par::Seq)?;
        let factorization = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        factor.solve_columns(&mut rhs, Par::Seq)?;
        let solve = clock.elapsed().as_secs_f64();
        drop(factor);
        let solution = self.post_process(physics, &rhs, &loads)?;
        Ok((
            solution,
            Timings {
                assembly,
                factorization,
                solve,
            },
        ))
    }

    /// The nodal values of load case `load` for the reduced solution `x`: the expanded
    /// DOFs, or at a contrast limit the coupled (total) field.
    fn nodal_field(&self, load: usize, x: &[f64]) -> Vec<f64> {
        match &self.coupling {
            Some(c) => c.expand(load, x),
            None => self.dofs.expand(x),
        }
    }

    /// The assembly, solve and post-processing at a contrast limit: the matrix
    /// elements' stiffness mapped through the terms of `coupling`,
    /// K_pq = sum_e sum_(a, b) c_ap c_bq K_e(a, b), and the right-hand sides
    /// b_p = - sum_e sum_a c_ap (K_e v_known)_a, in element order (deterministic).
    /// `physics` is the assembled one (fibre zeroed at c = inf).
    fn solve_coupled(
        &self,
        physics: &Physics,
        coupling: &Coupling,
        loads: &[[f64; 3]],
    ) -> Result<(UnstructuredSolution, Timings)> {
        let mesh = &*self.mesh;
        let t = self.thickness;
        let nc = coupling.ncomp;
        let n = coupling.n_free;
        let m = mesh.nodes_per_element();
        let size = m * nc;
        let clock = std::time::Instant::now();
        let mut values = vec![0.0; self.nnz()];
        let mut rhs = vec![vec![0.0; n]; coupling.known.len()];
        let active: Vec<usize> = (0..mesh.elements.len())
            .filter(|&e| mesh.phase[e] != FIBRE)
            .collect();
        for chunk in active.chunks(CHUNK) {
            let local: Vec<Vec<f64>> = chunk
                .par_iter()
                .map(|&e| {
                    let mut k = Vec::new();
                    element_matrix(mesh, e, physics, &mut k);
                    k
                })
                .collect();
            for (&e, k) in chunk.iter().zip(local) {
                let el = &mesh.elements[e];
                let comp = |a: usize| el[a / nc] as usize * nc + a % nc;
                for a in 0..size {
                    let terms_a = coupling.terms(comp(a));
                    if terms_a.is_empty() {
                        continue;
                    }
                    for b in 0..size {
                        let kab = t * k[a * size + b];
                        for &(q, cb) in coupling.terms(comp(b)) {
                            let q = q as usize;
                            let col = &self.row_idx[self.col_ptr[q]..self.col_ptr[q + 1]];
                            for &(p, ca) in terms_a {
                                let p = p as usize;
                                if p >= q {
                                    let pos = col.binary_search(&p).map_err(|_| {
                                        Error::numerical("FE pattern misses an entry")
                                    })?;
                                    values[self.col_ptr[q] + pos] += ca * cb * kab;
                                }
                            }
                        }
                    }
                    for (r, known) in rhs.iter_mut().zip(&coupling.known) {
                        let f: f64 = (0..size).map(|b| k[a * size + b] * known[comp(b)]).sum();
                        if f != 0.0 {
                            for &(p, ca) in terms_a {
                                r[p as usize] -= t * ca * f;
                            }
                        }
                    }
                }
            }
        }
        let assembly = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        let structure =
            SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let factor = self
            .symbolic
            .factorize(SparseColMatRef::new(structure, &values), Par::Seq)?;
        let factorization = clock.elapsed().as_secs_f64();
        let clock = std::time::Instant::now();
        factor.solve_columns(&mut rhs, Par::Seq)?;
        let solve = clock.elapsed().as_secs_f64();
        drop(factor);
        let solution = self.post_process(physics, &rhs, loads)?;
        Ok((
            solution,
            Timings {
                assembly,
                factorization,
                solve,
            },
        ))
    }

    /// The energy tensor of the total fields `fields` (one per load case, nodal):
    /// (1 / (Lx Ly)) sum_e u_e^(j) . K_e u_e^(k) over the elements outside the fibre
    /// phase (per unit thickness), symmetrized; W/(m K) for the unit gradients, Pa times
    /// the strain squared for the strains.
    fn energy_tensor(&self, physics: &Physics, fields: &[Vec<f64>]) -> [[f64; 3]; 3] {
        let mesh = &*self.mesh;
        let nc = self.dofs.ncomp;
        let size = mesh.nodes_per_element() * nc;
        let loads = fields.len();
        let partial: Vec<[[f64; 3]; 3]> = (0..mesh.elements.len().div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let mut acc = [[0.0; 3]; 3];
                let mut k = Vec::new();
                let end = ((chunk + 1) * CHUNK).min(mesh.elements.len());
                for e in chunk * CHUNK..end {
                    if mesh.phase[e] == FIBRE {
                        continue;
                    }
                    element_matrix(mesh, e, physics, &mut k);
                    let v: Vec<[f64; 12]> =
                        fields.iter().map(|u| self.element_values(e, u)).collect();
                    for l in 0..loads {
                        let kv: Vec<f64> = (0..size)
                            .map(|a| (0..size).map(|b| k[a * size + b] * v[l][b]).sum())
                            .collect();
                        for j in 0..loads {
                            acc[j][l] += (0..size).map(|a| v[j][a] * kv[a]).sum::<f64>();
                        }
                    }
                }
                acc
            })
            .collect();
        let mut total = [[0.0; 3]; 3];
        for s in partial {
            for j in 0..3 {
                for l in 0..3 {
                    total[j][l] += s[j][l];
                }
            }
        }
        let area = mesh.lx * mesh.ly;
        let mut c = [[0.0; 3]; 3];
        for j in 0..3 {
            for l in 0..3 {
                c[j][l] = 0.5 * (total[j][l] + total[l][j]) / area;
            }
        }
        c
    }

    /// The element's nodal values of `u` (full nodal vector).
    fn element_values(&self, e: usize, u: &[f64]) -> [f64; 12] {
        let nc = self.dofs.ncomp;
        let mut v = [0.0; 12];
        for a in 0..self.mesh.nodes_per_element() {
            for c in 0..nc {
                v[a * nc + c] = u[self.mesh.elements[e][a] as usize * nc + c];
            }
        }
        v
    }

    /// Sum over the nodes on the cell edge selected by `on` of component `c` of the nodal
    /// reactions K u (per the thickness).
    fn edge_reaction(
        &self,
        physics: &Physics,
        u: &[f64],
        c: usize,
        on: impl Fn(Sides) -> bool,
    ) -> f64 {
        let mesh = &*self.mesh;
        let m = mesh.nodes_per_element();
        let nc = self.dofs.ncomp;
        let size = m * nc;
        let mut k = Vec::new();
        let mut total = 0.0;
        for e in 0..mesh.elements.len() {
            let el = &mesh.elements[e];
            if !el[..m].iter().any(|&node| on(sides(mesh, node as usize))) {
                continue;
            }
            element_matrix(mesh, e, physics, &mut k);
            let v = self.element_values(e, u);
            for (a, &node) in el.iter().enumerate().take(m) {
                if on(sides(mesh, node as usize)) {
                    let row = a * nc + c;
                    let s: f64 = (0..size).map(|b| k[row * size + b] * v[b]).sum();
                    total += s;
                }
            }
        }
        total * self.thickness
    }

    /// Mean of component `c` of `u` over the cell edge selected by `on`, along axis
    /// `along` of length `length` (exact for the element trace).
    fn edge_mean(
        &self,
        u: &[f64],
        c: usize,
        along: usize,
        length: f64,
        on: impl Fn(Sides) -> bool,
    ) -> f64 {
        let mesh = &*self.mesh;
        let nc = self.dofs.ncomp;
        let mut s = 0.0;
        for el in &mesh.elements {
            for (i, (a, b)) in [(0usize, 1usize), (1, 2), (2, 0)].into_iter().enumerate() {
                let (na, nb) = (el[a] as usize, el[b] as usize);
                if !(on(sides(mesh, na)) && on(sides(mesh, nb))) {
                    continue;
                }
                let d = (mesh.nodes[nb][along] - mesh.nodes[na][along]).abs();
                let (ua, ub) = (u[na * nc + c], u[nb * nc + c]);
                s += match mesh.kind {
                    super::p2::ElementKind::P1 => 0.5 * d * (ua + ub),
                    super::p2::ElementKind::P2 => {
                        let um = u[el[3 + i] as usize * nc + c];
                        d * (ua + 4.0 * um + ub) / 6.0
                    }
                };
            }
        }
        s / length
    }

    fn post_process(
        &self,
        physics: &Physics,
        x: &[Vec<f64>],
        loads: &[[f64; 3]],
    ) -> Result<UnstructuredSolution> {
        let mesh = &*self.mesh;
        let (lx, ly) = (mesh.lx, mesh.ly);
        let t = self.thickness;
        let dt = self.temperatures.top - self.temperatures.bottom;
        let mut nodal = Vec::new();
        let outcome = match self.bvp {
            Bvp::Thermal => {
                let u = self.nodal_field(0, &x[0]);
                let q_top = self.edge_reaction(physics, &u, 0, |s| s.top);
                let q_bottom = self.edge_reaction(physics, &u, 0, |s| s.bottom);
                nodal.push(u);
                Outcome::conductivity(q_top, q_bottom, (lx, ly), t, dt)
            }
            Bvp::ThermalX => {
                let u = self.nodal_field(0, &x[0]);
                let q_right = self.edge_reaction(physics, &u, 0, |s| s.right);
                let q_left = self.edge_reaction(physics, &u, 0, |s| s.left);
                nodal.push(u);
                Outcome::conductivity_x(q_right, q_left, (lx, ly), t, dt)
            }
            Bvp::Tension(top_edge) => {
                let u = self.nodal_field(0, &x[0]);
                let force = self.edge_reaction(physics, &u, 0, |s| s.right);
                let top_uy = match top_edge {
                    TopEdge::Plane => {
                        let k = (0..mesh.nodes.len())
                            .find(|&k| sides(mesh, k).top)
                            .ok_or_else(|| Error::invalid("FE mesh has no top-edge node"))?;
                        u[2 * k + 1]
                    }
                    TopEdge::Free => self.edge_mean(&u, 1, 0, lx, |s| s.top),
                };
                nodal.push(u);
                Outcome::tension(force, top_uy, (lx, ly), t)
            }
            Bvp::TensionY(right_edge) => {
                let u = self.nodal_field(0, &x[0]);
                let force = self.edge_reaction(physics, &u, 1, |s| s.top);
                let right_ux = match right_edge {
                    TopEdge::Plane => {
                        let k = (0..mesh.nodes.len())
                            .find(|&k| sides(mesh, k).right)
                            .ok_or_else(|| Error::invalid("FE mesh has no right-edge node"))?;
                        u[2 * k]
                    }
                    TopEdge::Free => self.edge_mean(&u, 0, 1, ly, |s| s.right),
                };
                nodal.push(u);
                Outcome::tension_y(force, right_ux, (lx, ly), t)
            }
            Bvp::Shear => {
                let u = self.nodal_field(0, &x[0]);
                let force_top_x = self.edge_reaction(physics, &u, 0, |s| s.top);
                let force_right_y = self.edge_reaction(physics, &u, 1, |s| s.right);
                nodal.push(u);
                Outcome::shear(force_top_x, force_right_y, (lx, ly), t)
            }
            Bvp::PeriodicThermal | Bvp::PeriodicElastic if self.coupling.is_some() => {
                nodal = (0..loads.len())
                    .map(|col| self.nodal_field(col, &x[col]))
                    .collect();
                let tensor = self.energy_tensor(physics, &nodal);
                if self.dofs.ncomp == 1 {
                    Outcome::ConductivityTensor([
                        [tensor[0][0], tensor[0][1]],
                        [tensor[1][0], tensor[1][1]],
                    ])
                } else {
                    let scale = APPLIED_STRAIN * APPLIED_STRAIN;
                    Outcome::Stiffness(tensor.map(|row| row.map(|v| v / scale)))
                }
            }
            Bvp::PeriodicThermal | Bvp::PeriodicElastic => {
                let nc = self.dofs.ncomp;
                let mut tensor = [[0.0; 3]; 3];
                for (col, load) in loads.iter().enumerate() {
                    let w = self.dofs.expand(&x[col]);
                    // Partial sums over fixed element chunks, added in chunk order:
                    // the same sum whatever the thread count.
                    let partial: Vec<[f64; 3]> = (0..mesh.elements.len().div_ceil(CHUNK))
                        .into_par_iter()
                        .map(|chunk| {
                            let mut acc = [0.0; 3];
                            let end = ((chunk + 1) * CHUNK).min(mesh.elements.len());
                            for e in chunk * CHUNK..end {
                                let v = self.element_values(e, &w);
                                let s = element_mean_flux(mesh, e, physics, load, &v);
                                for r in 0..3 {
                                    acc[r] += s[r];
                                }
                            }
                            acc
                        })
                        .collect();
                    let mut mean = [0.0; 3];
                    for s in partial {
                        for r in 0..3 {
                            mean[r] += s[r];
                        }
                    }
                    let scale = if nc == 1 { 1.0 } else { APPLIED_STRAIN };
                    for r in 0..3 {
                        tensor[r][col] = mean[r] / (lx * ly * scale);
                    }
                    // Total field: macroscopic part plus the fluctuation.
                    let mut total = w;
                    for (k, p) in mesh.nodes.iter().enumerate() {
                        if nc == 1 {
                            total[k] += load[0] * p[0] + load[1] * p[1];
                        } else {
                            total[2 * k] += load[0] * p[0] + 0.5 * load[2] * p[1];
                            total[2 * k + 1] += 0.5 * load[2] * p[0] + load[1] * p[1];
                        }
                    }
                    nodal.push(total);
                }
                if nc == 1 {
                    Outcome::ConductivityTensor([
                        [tensor[0][0], tensor[0][1]],
                        [tensor[1][0], tensor[1][1]],
                    ])
                } else {
                    Outcome::Stiffness(tensor)
                }
            }
        };
        Ok(UnstructuredSolution {
            outcome,
            dofs: self.unknowns(),
            nodal,
        })
    }
}

/// Pushes the key `q << 32 | p` of every pair p >= q of `unknowns` (one element's
/// lower-triangle entries, column q, row p).
fn push_lower_pairs(unknowns: &[u64], out: &mut Vec<u64>) {
    for &p in unknowns {
        for &q in unknowns {
            if p >= q {
                out.push(q << 32 | p);
            }
        }
    }
}

/// The compressed-column pattern (column pointers, row indices) of the lower triangle
/// of an `n` x `n` matrix from its entry keys `column << 32 | row` (any order, repeats
/// allowed).
fn lower_pattern(mut keys: Vec<u64>, n: usize) -> (Vec<usize>, Vec<usize>) {
    keys.par_sort_unstable();
    keys.dedup();
    let mut col_ptr = vec![0usize; n + 1];
    let mut row_idx = Vec::with_capacity(keys.len());
    for &k in &keys {
        col_ptr[(k >> 32) as usize + 1] += 1;
        row_idx.push((k & 0xffff_ffff) as usize);
    }
    for q in 0..n {
        col_ptr[q + 1] += col_ptr[q];
    }
    (col_ptr, row_idx)
}
