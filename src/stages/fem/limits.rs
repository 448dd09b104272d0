//! The contrast limits in the FE: pores or insulating fibres (c = 0), perfectly
//! conducting fibres and rigid fibres (c = inf).
//!
//! - **c = 0**: the fibre's elements carry no conductivity or stiffness, so they add
//!   nothing to the system; a node that only fibre elements touch (a pore's interior)
//!   keeps no unknown (it is dropped: its value is reported as 0). The matrix must stay
//!   in one piece: pores that cut it into islands leave a floating piece with no finite
//!   answer, which is refused.
//! - **c = inf, conduction**: each connected piece of the fibre phase is one
//!   equipotential body. Its nodes share one unknown, the body's temperature; the fibre
//!   elements then have no temperature gradient and no energy, so they are assembled
//!   with zero conductivity (the same variational problem). In the periodic problem a
//!   body that crosses the cell boundary is one fibre whose pieces are images of each
//!   other: the total temperature on the piece shifted by the lattice vector s is
//!   T_b - G.s (G the macroscopic gradient), so the fluctuation at a body node is
//!   w_i = T_b - G.(x_i + s_i). The effective tensor is then taken from the energy,
//!   lambda_jk = (1 / (Lx Ly)) sum_e A_e k_e grad T^(j) . grad T^(k) (the fibre's flux is
//!   finite but is not a field of this formulation). A fibre phase that wraps around the
//!   torus (touching fibres) has no finite answer and is refused; so is a body that meets
//!   an edge with an imposed temperature in the DEM-style test (its heat would cross
//!   the edge through the body).
//! - **c = inf, elasticity** (rigid fibres): each connected piece of the fibre phase is
//!   one rigid body with three master unknowns (U_x, U_y, Theta), small rotations: a
//!   body node at x moves by u = U + Theta (-(y - y_b), x - x_b), x_b a reference point
//!   of the body. The fibre elements carry no strain and are left out (zero stiffness).
//!   In the periodic problem the unknown field is the total u = E x + w, w periodic; a
//!   body piece shifted by the lattice vector s is the same rigid motion seen through
//!   the shift, u_i = U + Theta perp(x_i + s_i - X_b) - E s_i (the analogue of
//!   T_b - G.s), and the stiffness comes from the energy,
//!   C_jk = (1 / (Lx Ly)) sum_e u^(j) . K_e u^(k) over the matrix elements, per unit
//!   strain (the polarization of the effective energy, which is quadratic in E).
//!   A body node cannot share an unknown with the node-grid assembly's pattern (one
//!   unknown per component), so these cases are solved on the general element path
//!   ([`couple`] and [`super::unstructured`]) on the same P1 mesh. A rigid body that
//!   wraps around the torus, or meets an edge with an imposed (or, `plane`, common)
//!   displacement in a DEM-style test, is refused.
//!
//! The structured and fitted meshes take c = 0 and c = inf in conduction through
//! [`adapt`] (a DOF map with one unknown per node component); every limit on the
//! conforming mesh and P2 elements, and rigid fibres in elasticity on any mesh, go
//! through [`couple`]: an affine map from the reduced unknowns to the nodal values
//! (each component a short list of (unknown, coefficient) terms plus a known part), whose
//! system is K_red = T^T K T assembled element by element. The fibre bodies and pores are
//! found from the element connectivity ([`Topology`]) the same way on every mesh.

use std::collections::VecDeque;

use super::assembly::{element_gradients, Dof, DofMap, Geometry, Physics};
use super::mesh::Mesh;
use super::p2::LagrangeMesh;
use crate::core::case::Case;
use crate::core::error::{Error, Result};
use crate::core::graph::DisjointSets;

/// The fibre phase's label in the FE meshes (phase 0 is the matrix).
pub const FIBRE: u8 = 1;

/// How the fibre phase enters the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FibreLimit {
    /// A finite contrast: both phases assembled as they are.
    Finite,
    /// c = 0: pores or insulating fibres.
    Void,
    /// c = inf: perfectly conducting fibres (conduction) or rigid fibres (elasticity).
    Rigid,
}

impl FibreLimit {
    /// The limit of `case`.
    pub fn of(case: &Case) -> Result<FibreLimit> {
        Ok(if case.contrast == 0.0 {
            FibreLimit::Void
        } else if case.contrast == f64::INFINITY {
            FibreLimit::Rigid
        } else {
            FibreLimit::Finite
        })
    }

    /// The phase laws the assembly uses: the fibre's infinite conductivity or stiffness
    /// replaced by 0 for [`FibreLimit::Rigid`] (its elements have no gradient or strain,
    /// see the module doc).
    pub fn assembled(&self, physics: &Physics) -> Physics {
        match (self, physics) {
            (FibreLimit::Rigid, Physics::Conduction(k)) => {
                let mut k = k.clone();
                k[FIBRE as usize] = 0.0;
                Physics::Conduction(k)
            }
            (FibreLimit::Rigid, Physics::Elasticity(d)) => {
                let mut d = d.clone();
                d[FIBRE as usize] = [[0.0; 3]; 3];
                Physics::Elasticity(d)
            }
            _ => physics.clone(),
        }
    }
}

/// The element connectivity the limits need, for any mesh: node positions (m), the nodes
/// of each element (3 for P1, 6 for P2), the phase of each element and the cell periods
/// Lx, Ly (m).
pub struct Topology<'a> {
    pub nodes: &'a [[f64; 2]],
    pub elements: Vec<&'a [u32]>,
    pub phase: &'a [u8],
    pub periods: [f64; 2],
}

impl<'a> Topology<'a> {
    /// The triangles of a structured or fitted mesh.
    pub fn of_mesh(mesh: &'a Mesh) -> Topology<'a> {
        Topology {
            nodes: &mesh.nodes,
            elements: mesh.triangles.iter().map(|t| &t[..]).collect(),
            phase: &mesh.phase,
            periods: [mesh.lx, mesh.ly],
        }
    }

    /// The P1 or P2 elements of a general triangulation.
    pub fn of_lagrange(mesh: &'a LagrangeMesh) -> Topology<'a> {
        let m = mesh.nodes_per_element();
        Topology {
            nodes: &mesh.nodes,
            elements: mesh.elements.iter().map(|e| &e[..m]).collect(),
            phase: &mesh.phase,
            periods: [mesh.lx, mesh.ly],
        }
    }
}

/// The perfectly conducting bodies of a mesh, for the periodic right-hand sides: per
/// node, `None` outside the bodies, or the lattice shift s (m, multiples of Lx and Ly)
/// of the fibre copy its body's piece belongs to, and whether the body holds the
/// periodic problem's pinned node, with the pinned node's x + s (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Bodies {
    pub shift: Vec<Option<[f64; 2]>>,
    pub body: Vec<Option<usize>>,
    /// For each body, x + s of its pinned node (the body's temperature is then
    /// G.(x + s), the value that makes the pinned fluctuation 0), or `None` if free.
    pub pinned_at: Vec<Option<[f64; 2]>>,
}

/// The DOF map `dofs` of a boundary value problem adapted to `limit` (the map itself for
/// a finite contrast), and the rigid bodies for [`FibreLimit::Rigid`]. `periodic` says
/// whether shared unknowns identify periodic images (the periodic problems) rather than
/// edge conditions.
pub fn adapt(
    mesh: &Mesh,
    dofs: DofMap,
    limit: FibreLimit,
    periodic: bool,
) -> Result<(DofMap, Option<Bodies>)> {
    let topology = Topology::of_mesh(mesh);
    match limit {
        FibreLimit::Finite => Ok((dofs, None)),
        FibreLimit::Void => Ok((adapt_void(&topology, dofs, periodic)?, None)),
        FibreLimit::Rigid => {
            if dofs.ncomp != 1 {
                return Err(Error::invalid(
                    "fem: rigid fibres in elasticity are solved on the general element path \
                     (FemMethod::solve), not by this node-grid assembly",
                ));
            }
            let (body_of, found) = find_bodies(&topology, &dofs, periodic)?;
            refuse_loaded_bodies(&dofs, &body_of, periodic)?;
            // Ordinary unknowns keep their order; every body gets one unknown after
            // them. A body holding the periodic problem's pinned node is pinned with it.
            let shift = found.shifts();
            let mut pinned_at = vec![None; found.count];
            let mut in_body = vec![false; dofs.n_free];
            for (k, b) in body_of.iter().enumerate() {
                match (b, dofs.get(k, 0)) {
                    (Some(b), Dof::Fixed(_)) => {
                        let (x, s) = (mesh.nodes[k], shift[k].unwrap_or([0.0; 2]));
                        pinned_at[*b] = Some([x[0] + s[0], x[1] + s[1]]);
                    }
                    (Some(_), Dof::Free(p)) => in_body[p as usize] = true,
                    _ => {}
                }
            }
            let mut map = renumber(&dofs, |p| !in_body[p]);
            let mut body_unknown = vec![None; found.count];
            for (b, slot) in body_unknown.iter_mut().enumerate() {
                if pinned_at[b].is_none() {
                    *slot = Some(map.n_free as u32);
                    map.n_free += 1;
                }
            }
            for (k, b) in body_of.iter().enumerate() {
                if let Some(b) = b {
                    map.dofs[k] = match body_unknown[*b] {
                        Some(p) => Dof::Free(p),
                        None => Dof::Fixed(0.0),
                    };
                }
            }
            if map.n_free == 0 {
                return Err(Error::invalid("fem: no unknowns left"));
            }
            let bodies = Bodies {
                shift,
                body: body_of,
                pinned_at,
            };
            Ok((map, Some(bodies)))
        }
    }
}

/// The DOF map `dofs` with the pores (c = 0) taken out: the unknowns that only pore
/// elements touch dropped, the matrix required to be one piece, and the periodic
/// problem's pin moved into the matrix when it lies in a pore.
fn adapt_void(topology: &Topology, dofs: DofMap, periodic: bool) -> Result<DofMap> {
    let kept = active_unknowns(topology, &dofs, |phase| phase != FIBRE);
    let held = require_connected(topology, &dofs, &kept)?;
    let mut map = renumber(&dofs, |p| kept[p]);
    if !held {
        if !periodic {
            return Err(Error::invalid(
                "fem: the pores (contrast 0) cover every node with an imposed value",
            ));
        }
        // The periodic problem's pinned node is in a pore: pin the first node of
        // the matrix instead (the fluctuation is defined up to a constant).
        map = pin_first_matrix_node(topology, map);
    }
    if map.n_free == 0 {
        return Err(Error::invalid("fem: no unknowns left"));
    }
    Ok(map)
}

/// Refuses a fibre body (c = inf) that meets an edge with an imposed value, or, in a
/// DEM-style test, shares an unknown with other nodes (the `plane` edge's common
/// displacement): the edge would then load the body directly and its reaction would
/// cross the edge through the fibre, which the limit does not model.
fn refuse_loaded_bodies(dofs: &DofMap, body_of: &[Option<usize>], periodic: bool) -> Result<()> {
    let mut users = vec![0u32; if periodic { 0 } else { dofs.n_free }];
    if !periodic {
        for d in &dofs.dofs {
            if let Dof::Free(p) = d {
                users[*p as usize] += 1;
            }
        }
    }
    for (k, b) in body_of.iter().enumerate() {
        if b.is_none() {
            continue;
        }
        for c in 0..dofs.ncomp {
            let loaded = match dofs.get(k, c) {
                Dof::Fixed(_) => !periodic,
                Dof::Free(p) => !periodic && users[p as usize] > 1,
            };
            if loaded {
                return Err(Error::invalid(if dofs.ncomp == 1 {
                    "fem: a perfectly conducting fibre meets an edge with an imposed \
                     temperature, so its heat would cross that edge through the fibre: \
                     not modelled; keep the fibres clear of the heated and cooled edges"
                } else {
                    "fem: a rigid fibre (contrast inf) meets an edge with an imposed or \
                     common displacement, so the edge would load the fibre directly: not \
                     modelled; keep the fibres clear of the loaded edges (or use \
                     fem-periodic)"
                }));
            }
        }
    }
    Ok(())
}

/// For each unknown of `dofs`, whether a node of an element whose phase passes `active`
/// maps to it.
fn active_unknowns(mesh: &Topology, dofs: &DofMap, active: impl Fn(u8) -> bool) -> Vec<bool> {
    let mut kept = vec![false; dofs.n_free];
    for (tri, &phase) in mesh.elements.iter().zip(mesh.phase) {
        if !active(phase) {
            continue;
        }
        for &k in *tri {
            for c in 0..dofs.ncomp {
                if let Dof::Free(p) = dofs.get(k as usize, c) {
                    kept[p as usize] = true;
                }
            }
        }
    }
    kept
}

/// Refuses a matrix phase that the pores cut into several pieces (one would float, the
/// system would be singular): the matrix elements must form one piece through shared
/// nodes and shared unknowns (periodic images), counting every prescribed value as one
/// node. Returns whether a matrix element meets a prescribed value (else the one piece
/// is held by nothing).
fn require_connected(mesh: &Topology, dofs: &DofMap, kept: &[bool]) -> Result<bool> {
    // Disjoint sets over the unknowns joined through every matrix element; a prescribed
    // component joins everything prescribed (the edges with imposed values hold the
    // pieces in place): the virtual unknown n_free.
    let fixed = dofs.n_free;
    let mut sets = DisjointSets::new(dofs.n_free + 1);
    let mut held = false;
    for (tri, &phase) in mesh.elements.iter().zip(mesh.phase) {
        if phase == FIBRE {
            continue;
        }
        let mut first: Option<usize> = None;
        for &k in *tri {
            for c in 0..dofs.ncomp {
                let p = match dofs.get(k as usize, c) {
                    Dof::Free(p) => p as usize,
                    Dof::Fixed(_) => {
                        held = true;
                        fixed
                    }
                };
                match first {
                    None => first = Some(p),
                    Some(q) => {
                        sets.union(q, p);
                    }
                }
            }
        }
    }
    let mut pieces = std::collections::HashSet::new();
    for (p, &k) in kept.iter().enumerate() {
        if k {
            pieces.insert(sets.find(p));
        }
    }
    if held {
        pieces.insert(sets.find(fixed));
    }
    if pieces.len() > 1 {
        return Err(Error::invalid(
            "fem: the pores (contrast 0) cut the matrix into separate pieces, so the \
             effective value is not finite (the fibres touch or the pores percolate)",
        ));
    }
    Ok(held)
}

/// `dofs` with every component of the first node that a matrix element touches
/// prescribed to 0 (with the nodes sharing its unknowns), the others renumbered.
fn pin_first_matrix_node(mesh: &Topology, dofs: DofMap) -> DofMap {
    let first = mesh
        .elements
        .iter()
        .zip(mesh.phase)
        .find(|(_, &phase)| phase != FIBRE)
        .map(|(tri, _)| tri[0] as usize);
    let Some(node) = first else {
        return dofs;
    };
    let pinned: Vec<u32> = (0..dofs.ncomp)
        .filter_map(|c| match dofs.get(node, c) {
            Dof::Free(p) => Some(p),
            Dof::Fixed(_) => None,
        })
        .collect();
    renumber(&dofs, |p| !pinned.contains(&(p as u32)))
}

/// `dofs` with the unknowns for which `keep` is true renumbered in their order and the
/// others prescribed to 0.
fn renumber(dofs: &DofMap, keep: impl Fn(usize) -> bool) -> DofMap {
    let mut new = vec![None; dofs.n_free];
    let mut next = 0u32;
    for (p, slot) in new.iter_mut().enumerate() {
        if keep(p) {
            *slot = Some(next);
            next += 1;
        }
    }
    DofMap {
        ncomp: dofs.ncomp,
        dofs: dofs
            .dofs
            .iter()
            .map(|d| match *d {
                Dof::Free(p) => match new[p as usize] {
                    Some(q) => Dof::Free(q),
                    None => Dof::Fixed(0.0),
                },
                fixed => fixed,
            })
            .collect(),
        n_free: next as usize,
    }
}

/// The bodies found by [`find_bodies`]: per node its lattice shift in cell periods.
struct Found {
    shift: Vec<Option<[i64; 2]>>,
    count: usize,
    periods: [f64; 2],
}

impl Found {
    /// Per node, the shift in metres.
    fn shifts(&self) -> Vec<Option<[f64; 2]>> {
        let [lx, ly] = self.periods;
        self.shift
            .iter()
            .map(|s| s.map(|[i, j]| [i as f64 * lx, j as f64 * ly]))
            .collect()
    }
}

/// The connected pieces of the fibre phase: nodes of one fibre element are in one body,
/// and (`periodic`) so are nodes sharing an unknown, the shift between them being the
/// lattice vector between their positions. Refuses a body reached with two shifts (it
/// wraps around the torus: the fibres percolate).
fn find_bodies(
    mesh: &Topology,
    dofs: &DofMap,
    periodic: bool,
) -> Result<(Vec<Option<usize>>, Found)> {
    let n = mesh.nodes.len();
    let mut elements_of: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (e, (tri, &phase)) in mesh.elements.iter().zip(mesh.phase).enumerate() {
        if phase == FIBRE {
            for &k in *tri {
                elements_of[k as usize].push(e as u32);
            }
        }
    }
    let mut nodes_of_unknown: Vec<Vec<u32>> = vec![Vec::new(); dofs.n_free];
    if periodic {
        for k in 0..n {
            if let Dof::Free(p) = dofs.get(k, 0) {
                nodes_of_unknown[p as usize].push(k as u32);
            }
        }
    }
    let periods = mesh.periods;
    let mut body_of = vec![None; n];
    let mut shift: Vec<Option<[i64; 2]>> = vec![None; n];
    let mut count = 0;
    let mut queue = VecDeque::new();
    for start in 0..n {
        if elements_of[start].is_empty() || body_of[start].is_some() {
            continue;
        }
        body_of[start] = Some(count);
        shift[start] = Some([0, 0]);
        queue.push_back(start);
        while let Some(k) = queue.pop_front() {
            let s = shift[k].unwrap_or([0, 0]);
            let mut reach = |m: usize, sm: [i64; 2], queue: &mut VecDeque<usize>| match shift[m] {
                None => {
                    shift[m] = Some(sm);
                    body_of[m] = Some(count);
                    queue.push_back(m);
                    Ok(())
                }
                Some(old) if old == sm => Ok(()),
                Some(_) => Err(Error::invalid(
                    "fem: the perfectly conducting or rigid fibres (contrast inf) touch \
                     across the periodic cell and form a connected path, so the effective \
                     conductivity or stiffness is infinite",
                )),
            };
            for &e in &elements_of[k] {
                for &m in mesh.elements[e as usize] {
                    reach(m as usize, s, &mut queue)?;
                }
            }
            if let Dof::Free(p) = dofs.get(k, 0) {
                for &m in &nodes_of_unknown[p as usize] {
                    let m = m as usize;
                    // The same physical point: x_k + s_k = x_m + s_m.
                    let d = [0, 1].map(|a| {
                        ((mesh.nodes[k][a] - mesh.nodes[m][a]) / periods[a]).round() as i64
                    });
                    reach(m, [s[0] + d[0], s[1] + d[1]], &mut queue)?;
                }
            }
        }
        count += 1;
    }
    Ok((
        body_of,
        Found {
            shift,
            count,
            periods,
        },
    ))
}

/// The nodal values phi of the known part of the total temperature for the unit
/// macroscopic gradient `gradient` of the periodic problem with rigid `bodies`:
/// G.x_i at a node outside the bodies, T_b - G.s_i at a body node with T_b = 0 for a
/// free body (its unknown is added by the solve) and G.(x + s)_pinned for the body
/// holding the pinned node.
pub fn known_temperature(mesh: &Mesh, bodies: &Bodies, gradient: [f64; 2]) -> Vec<f64> {
    let dot = |a: [f64; 2]| gradient[0] * a[0] + gradient[1] * a[1];
    (0..mesh.nodes.len())
        .map(|k| match (bodies.shift[k], bodies.body[k]) {
            (Some(s), Some(b)) => bodies.pinned_at[b].map_or(0.0, dot) - dot(s),
            _ => dot(mesh.nodes[k]),
        })
        .collect()
}

/// b_p = - sum_e K_e(p, :) phi: the right-hand side of the reduced conduction system
/// for the known nodal temperatures `phi` (every node, free or not).
pub fn rhs_of_known(
    mesh: &Mesh,
    geometry: &[Geometry],
    physics: &Physics,
    dofs: &DofMap,
    thickness: f64,
    phi: &[f64],
) -> Vec<f64> {
    let mut rhs = vec![0.0; dofs.n_free];
    for (e, tri) in mesh.triangles.iter().enumerate() {
        for (a, &na) in tri.iter().enumerate() {
            let Dof::Free(p) = dofs.get(na as usize, 0) else {
                continue;
            };
            for (b, &nb) in tri.iter().enumerate() {
                rhs[p as usize] -= thickness
                    * physics.entry(&geometry[e], mesh.phase[e], a, 0, b, 0)
                    * phi[nb as usize];
            }
        }
    }
    rhs
}

/// The symmetric conductivity tensor (W/(m K)) from the energy of the total
/// temperature fields `temps` of the two unit gradients:
/// lambda_jk = (1 / (Lx Ly)) sum_e A_e k_e grad T^(j) . grad T^(k).
pub fn energy_tensor(
    mesh: &Mesh,
    geometry: &[Geometry],
    conductivity: &[f64],
    temps: [&[f64]; 2],
) -> [[f64; 2]; 2] {
    let grads = temps.map(|t| element_gradients(mesh, geometry, t));
    let mut k = [[0.0; 2]; 2];
    for (e, g) in geometry.iter().enumerate() {
        let ke = conductivity[mesh.phase[e] as usize];
        if ke == 0.0 {
            continue;
        }
        let grad = [grads[0][e], grads[1][e]];
        for j in 0..2 {
            for l in 0..2 {
                k[j][l] += g.area * ke * (grad[j][0] * grad[l][0] + grad[j][1] * grad[l][1]);
            }
        }
    }
    let area = mesh.lx * mesh.ly;
    k.map(|row| row.map(|v| v / area))
}

/// The nodal values of a problem at a contrast limit on a general mesh as an affine
/// function of the reduced unknowns x: for each load case l, nodal component
/// i = k ncomp + c takes v_l(i) = known[l][i] + sum a x_p over the terms (p, a) of i.
/// An ordinary component has the single term (p, 1); a component held by a prescribed
/// value, or dropped (a pore's interior), has none; a node of a fibre body (c = inf)
/// has the body's master unknowns with the coefficients of its rigid motion (see
/// [`couple`]).
#[derive(Debug, Clone)]
pub struct Coupling {
    /// Components per node (1 temperature, 2 displacement).
    pub ncomp: usize,
    /// Number of reduced unknowns.
    pub n_free: usize,
    term_ptr: Vec<usize>,
    terms: Vec<(u32, f64)>,
    /// The known part of each load case's nodal values (K or m).
    pub known: Vec<Vec<f64>>,
    /// Per node, the fibre body it belongs to (c = inf; `None` elsewhere).
    pub body_of: Vec<Option<usize>>,
}

impl Coupling {
    /// The terms (unknown, coefficient) of nodal component `i`.
    #[inline]
    pub fn terms(&self, i: usize) -> &[(u32, f64)] {
        &self.terms[self.term_ptr[i]..self.term_ptr[i + 1]]
    }

    /// The nodal values of load case `load` for the reduced solution `x`.
    pub fn expand(&self, load: usize, x: &[f64]) -> Vec<f64> {
        self.known[load]
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                v + self
                    .terms(i)
                    .iter()
                    .map(|&(p, a)| a * x[p as usize])
                    .sum::<f64>()
            })
            .collect()
    }
}

/// The macroscopic part of the periodic field at `x` (m) for the load `load`: the
/// temperature G.x for a gradient G = (load[0], load[1]) (K/m), or the displacement
/// E x of the Voigt strain E = load (engineering shear, split half each way).
fn macroscopic(ncomp: usize, load: &[f64; 3], x: [f64; 2]) -> [f64; 2] {
    if ncomp == 1 {
        [load[0] * x[0] + load[1] * x[1], 0.0]
    } else {
        [
            load[0] * x[0] + 0.5 * load[2] * x[1],
            0.5 * load[2] * x[0] + load[1] * x[1],
        ]
    }
}

/// The [`Coupling`] of the boundary value problem with DOF map `dofs` (its prescribed
/// values and identifications) at the contrast limit `limit`, on the elements of
/// `topology`. `periodic`: the problem is the periodic one, `dofs` identifies periodic
/// images and pins one node, and the loads are the macroscopic gradients or strains
/// `loads` (one load case each; the unknown field is the total one, its known part the
/// macroscopic field). Otherwise the single load case is the prescribed values.
///
/// - c = 0 ([`FibreLimit::Void`]): the pores' unknowns are dropped as in [`adapt`].
/// - c = inf ([`FibreLimit::Rigid`]): every connected piece of the fibre phase is one
///   body. In conduction it is an equipotential with one unknown T_b, in elasticity it
///   moves rigidly with three, (U_x, U_y, Theta) (small rotation): a body node at x
///   with lattice shift s (the node is the image at x of the point X = x + s of the
///   body, see [`Bodies`]) has the displacement u = U + Theta (-(Y - Y_b), X - X_b) - E s,
///   with X_b the mean of the body's X, and the temperature T = T_b - G.s. (The total
///   field is u = E x + w with w periodic; the body moves rigidly as one piece in the
///   unrolled plane, u(X) = U + Theta (...) there, and the node at x = X - s has
///   w(x) = w(X), so u(x) = u(X) - E s.) Theta is scaled by the cell size max(Lx, Ly)
///   so that all coefficients are of order 1. A body holding the periodic problem's
///   pinned node keeps its pin: X_b is that node's X_p, U = E X_p (T_b = G.X_p), and only
///   Theta is unknown. Refused: a body that wraps around the torus (no finite answer),
///   a body that meets an edge with an imposed value or a common displacement in a
///   DEM-style test.
pub fn couple(
    topology: &Topology,
    dofs: DofMap,
    limit: FibreLimit,
    periodic: bool,
    loads: &[[f64; 3]],
) -> Result<Coupling> {
    let nc = dofs.ncomp;
    let n = topology.nodes.len();
    let load_cases: Vec<Option<[f64; 3]>> = if periodic {
        loads.iter().copied().map(Some).collect()
    } else {
        vec![None]
    };
    // The part of the known values outside the bodies: the macroscopic field plus the
    // prescribed value.
    let ordinary_known = |map: &DofMap, k: usize, c: usize, load: &Option<[f64; 3]>| {
        let macro_part = load.map_or(0.0, |g| macroscopic(nc, &g, topology.nodes[k])[c]);
        macro_part
            + match map.get(k, c) {
                Dof::Fixed(v) => v,
                Dof::Free(_) => 0.0,
            }
    };
    let mut term_ptr = Vec::with_capacity(n * nc + 1);
    let mut terms = Vec::with_capacity(n * nc);
    term_ptr.push(0);
    match limit {
        FibreLimit::Finite => Err(Error::invalid(
            "fem: a finite contrast needs no coupling of the unknowns",
        )),
        FibreLimit::Void => {
            let map = adapt_void(topology, dofs, periodic)?;
            for d in &map.dofs {
                if let Dof::Free(p) = d {
                    terms.push((*p, 1.0));
                }
                term_ptr.push(terms.len());
            }
            let known = load_cases
                .iter()
                .map(|load| {
                    (0..n * nc)
                        .map(|i| ordinary_known(&map, i / nc, i % nc, load))
                        .collect()
                })
                .collect();
            Ok(Coupling {
                ncomp: nc,
                n_free: map.n_free,
                term_ptr,
                terms,
                known,
                body_of: vec![None; n],
            })
        }
        FibreLimit::Rigid => {
            let (body_of, found) = find_bodies(topology, &dofs, periodic)?;
            refuse_loaded_bodies(&dofs, &body_of, periodic)?;
            let shift = found.shifts();
            let unrolled = |k: usize| {
                let (x, s) = (topology.nodes[k], shift[k].unwrap_or([0.0; 2]));
                [x[0] + s[0], x[1] + s[1]]
            };
            // Each body's pinned point X_p (periodic problem), or the mean of its X.
            let mut pinned_at: Vec<Option<[f64; 2]>> = vec![None; found.count];
            let mut sum = vec![[0.0f64; 3]; found.count];
            let mut in_body = vec![false; dofs.n_free];
            for (k, b) in body_of.iter().enumerate() {
                let Some(b) = *b else { continue };
                let x = unrolled(k);
                sum[b] = [sum[b][0] + x[0], sum[b][1] + x[1], sum[b][2] + 1.0];
                for c in 0..nc {
                    match dofs.get(k, c) {
                        Dof::Fixed(_) => pinned_at[b] = Some(x),
                        Dof::Free(p) => in_body[p as usize] = true,
                    }
                }
            }
            let reference: Vec<[f64; 2]> = (0..found.count)
                .map(|b| pinned_at[b].unwrap_or([sum[b][0] / sum[b][2], sum[b][1] / sum[b][2]]))
                .collect();
            let map = renumber(&dofs, |p| !in_body[p]);
            // The master unknowns of each body: [T_b] or [U_x, U_y, Theta] when free,
            // [] or [Theta] when pinned.
            let mut next = map.n_free as u32;
            let masters: Vec<Vec<u32>> = (0..found.count)
                .map(|b| {
                    let count = match (nc, pinned_at[b].is_some()) {
                        (1, false) => 1,
                        (1, true) => 0,
                        (_, false) => 3,
                        (_, true) => 1,
                    };
                    let first = next;
                    next += count;
                    (first..next).collect()
                })
                .collect();
            let scale = topology.periods[0].max(topology.periods[1]);
            for (k, body) in body_of.iter().enumerate() {
                for c in 0..nc {
                    match *body {
                        None => {
                            if let Dof::Free(p) = map.get(k, c) {
                                terms.push((p, 1.0));
                            }
                        }
                        Some(b) => {
                            let (x, r) = (unrolled(k), reference[b]);
                            let m = &masters[b];
                            let lever = if c == 0 {
                                -(x[1] - r[1]) / scale
                            } else {
                                (x[0] - r[0]) / scale
                            };
                            match (nc, m.len()) {
                                (1, 1) => terms.push((m[0], 1.0)),
                                (1, _) => {}
                                (_, 3) => {
                                    terms.push((m[c], 1.0));
                                    terms.push((m[2], lever));
                                }
                                _ => terms.push((m[0], lever)),
                            }
                        }
                    }
                    term_ptr.push(terms.len());
                }
            }
            let known = load_cases
                .iter()
                .map(|load| {
                    let mut v = Vec::with_capacity(n * nc);
                    for k in 0..n {
                        for c in 0..nc {
                            v.push(match (body_of[k], load) {
                                (None, _) => ordinary_known(&map, k, c, load),
                                (Some(_), None) => 0.0,
                                (Some(b), Some(g)) => {
                                    let s = shift[k].unwrap_or([0.0; 2]);
                                    let pinned =
                                        pinned_at[b].map_or(0.0, |xp| macroscopic(nc, g, xp)[c]);
                                    pinned - macroscopic(nc, g, s)[c]
                                }
                            });
                        }
                    }
                    v
                })
                .collect();
            if next == 0 {
                return Err(Error::invalid("fem: no unknowns left"));
            }
            Ok(Coupling {
                ncomp: nc,
                n_free: next as usize,
                term_ptr,
                terms,
                known,
                body_of,
            })
        }
    }
}
