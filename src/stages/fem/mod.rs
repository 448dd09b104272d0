//! Finite element reference: P1 or P2 triangles on a structured, fitted or conforming
//! mesh, the DEM-style tests (FEM row) and periodic homogenization (2SFEM row), thermal
//! and plane-stress elastic.
//!
//! - [`mesh`]: the paper's structured mesh (n x n squares, 2 n^2 triangles, phase by
//!   centroid; nx x ny nearly square rectangles for a rectangular cell) and a fitted
//!   variant (nodes next to each fibre moved onto its circle).
//! - [`assembly`]: DOFs with Dirichlet values and identification, the lower-triangle
//!   pattern with ordered element contributions (parallel, deterministic gather).
//! - [`solver`]: faer supernodal Cholesky, the symbolic factorization shared by a sweep.
//! - [`problems`]: the boundary value problems and their post-processing.
//! - [`output`]: VTK fields and the report artifacts (mesh-convergence table).
//! - [`conforming`]: the conforming periodic triangulation of any circle cell (spade's
//!   constrained Delaunay refinement, fibres as mesh edges, cut fibres included).
//! - [`p2`]: P1 and quadratic isoparametric P2 elements on a general triangulation.
//! - [`unstructured`]: both boundary value problems on such meshes (`--mesh conforming`
//!   or `--element p2`; the structured P1 path above stays the default).
//! - [`limits`]: the contrast limits c = 0 and inf on every mesh and element (rigid
//!   fibres in elasticity are solved on the general element path, on the same P1 mesh
//!   for `--mesh structured|fitted`).
//!
//! `--mesh-size s` sets the element size h = s min(Lx, Ly) (conforming) or n =
//! ceil(Lx / h) (structured, fitted); `--refine-check` solves again at h / 2 and reports
//! the change and a Richardson error estimate ([`FemMethod::refine_rate`]).
//!
//! Method `fem` (row FEM) answers thermal, tension (`plane` and `free` top) and shear with
//! the DEM's boundary conditions; on a cell other than the centred fibre (`single`,
//! `square-array`) it also solves the thermal and tension tests in the other direction
//! and reports both apparent values in the diagnostics (`conductivity_x`,
//! `conductivity_y`; `young_x`, `young_y`, `poisson_yx`), the paper's direction staying
//! the value. Method `fem-periodic` (row 2SFEM) answers thermal,
//! tension with the `plane` top and shear from the periodic tensors. It does not answer
//! the `free` top: that test is not a periodic problem (the traction-free top is not the
//! image of the bottom), and answering the periodic uniaxial-stress value under that name
//! would hide the difference the `free` variant exists to show.

pub mod assembly;
pub mod config;
pub mod conforming;
pub mod limits;
pub mod mesh;
pub mod ordering;
pub mod output;
pub mod p2;
pub mod problems;
pub mod solver;
pub mod unstructured;

use std::sync::Arc;

use rayon::prelude::*;

use crate::core::case::{Case, Cell, Effective, Problem, Property, TopEdge};
use crate::core::context::RunContext;
use crate::core::error::{Error, Result};
use crate::core::method::Method;

use assembly::Physics;
pub use config::{Diagonal, ElementKind, FemConfig, FillOrdering, MeshKind, CONFORMING_MESH_SIZE};
use limits::FibreLimit;
pub use mesh::Mesh;
use problems::{Bvp, Outcome, Prepared, Solution, Temperatures};

/// The phase laws of a case: phase 0 the matrix, phase 1 the fibre.
pub fn physics_of(case: &Case) -> Physics {
    if case.problem.is_elastic() {
        Physics::Elasticity(vec![
            case.matrix.plane_stress_stiffness(),
            case.inclusion.plane_stress_stiffness(),
        ])
    } else {
        Physics::Conduction(vec![case.matrix.conductivity, case.inclusion.conductivity])
    }
}

/// The FE method: DEM-style boundary conditions (`fem`, row FEM) or periodic (`fem-periodic`,
/// row 2SFEM).
#[derive(Debug, Clone)]
pub struct FemMethod {
    pub config: FemConfig,
    pub periodic: bool,
    /// Imposed temperatures of the DEM-style thermal test (the paper's 25 and 100 deg C).
    pub temperatures: Temperatures,
    /// Where solve outcomes are shared (the tension-plane and shear rows of
    /// `fem-periodic` share one periodic stiffness per contrast).
    pub context: Arc<RunContext>,
}

impl FemMethod {
    /// The method with its settings; the DEM-style thermal test imposes the temperatures
    /// of `test`.
    pub fn new(
        config: FemConfig,
        periodic: bool,
        test: &crate::core::case::HomogeneousTestConfig,
    ) -> FemMethod {
        FemMethod {
            config,
            periodic,
            temperatures: Temperatures {
                bottom: test.t_bottom,
                top: test.t_top,
            },
            context: RunContext::shared(),
        }
    }

    /// The same method sharing the solve outcomes of `context`.
    pub fn in_context(mut self, context: &Arc<RunContext>) -> FemMethod {
        self.context = context.clone();
        self
    }

    /// The boundary value problem answering `problem`.
    pub fn bvp(&self, problem: &Problem) -> Result<Bvp> {
        Ok(match (self.periodic, problem) {
            (false, Problem::Thermal) => Bvp::Thermal,
            (false, Problem::Tension { top }) => Bvp::Tension(*top),
            (false, Problem::Shear) => Bvp::Shear,
            (true, Problem::Thermal) => Bvp::PeriodicThermal,
            (true, Problem::Tension { top: TopEdge::Plane }) | (true, Problem::Shear) => {
                Bvp::PeriodicElastic
            }
            (true, Problem::Tension { top: TopEdge::Free }) => {
                return Err(Error::invalid(
                    "fem-periodic does not answer tension with a free top edge (not a periodic problem); use --top plane or --method fem",
                ))
            }
        })
    }

    /// The DEM-style test in the other direction, solved besides `bvp` for the apparent
    /// values of an anisotropic cell: heat along x, tension along y. None for the periodic
    /// problems, the shear test, and the centred fibre (`single`, `square-array`, whose
    /// two directions agree by symmetry), so the paper's cases cost one solve.
    pub fn transverse_bvp(&self, cell: &Cell, bvp: Bvp) -> Option<Bvp> {
        if cell.is_centred_fibre() {
            return None;
        }
        match bvp {
            Bvp::Thermal => Some(Bvp::ThermalX),
            Bvp::Tension(top) => Some(Bvp::TensionY(top)),
            _ => None,
        }
    }

    /// The mesh of `cell` with this method's settings.
    pub fn mesh(&self, cell: &Cell) -> Result<Mesh> {
        self.config.validate()?;
        Mesh::for_cell(
            cell,
            self.config.mesh_n,
            self.config.mesh,
            self.config.diagonal,
        )
    }

    /// Prepares (DOFs, pattern, symbolic factorization) the problem of `case` on `mesh`.
    pub fn prepare(&self, mesh: Arc<Mesh>, case: &Case) -> Result<Prepared> {
        self.prepare_bvp(mesh, case, self.bvp(&case.problem)?)
    }

    /// Prepares the boundary value problem `bvp` of `case` on `mesh` (the case gives the
    /// thickness and the contrast limit).
    fn prepare_bvp(&self, mesh: Arc<Mesh>, case: &Case, bvp: Bvp) -> Result<Prepared> {
        Prepared::with_limit(
            mesh,
            bvp,
            self.temperatures,
            case.plane()?.thickness,
            self.config.ordering,
            FibreLimit::of(case)?,
        )
    }

    /// Solves `case` and returns the full solution (fields included; the test in the
    /// paper's direction only).
    pub fn solve_fields(&self, case: &Case) -> Result<(Arc<Mesh>, Solution)> {
        case.validate_general()?;
        FibreLimit::of(case)?;
        self.require_memory(case.plane()?, &case.problem, 1)?;
        let mesh = Arc::new(self.mesh(case.plane()?)?);
        let prepared = self.prepare(mesh.clone(), case)?;
        Ok((mesh, prepared.solve(&physics_of(case))?))
    }

    /// Refuses a mesh of `cell` whose solve of `problem`, `solves` numeric factorizations
    /// held at a time (concurrent contrasts, times two with the test in the other
    /// direction), would not fit in the available memory ([`memory_estimate`]).
    fn require_memory(&self, cell: &Cell, problem: &Problem, solves: usize) -> Result<()> {
        self.config.validate()?;
        let components = self.bvp(problem)?.ncomp();
        let n = self.config.mesh_n;
        let (nx, ny) = mesh::mesh_dimensions(cell, n, self.config.diagonal);
        let nodes = (nx + 1).saturating_mul(ny + 1);
        crate::core::memory::require_memory(
            &format!(
                "FE at mesh n = {n} ({}{} DOFs{})",
                if nx == ny {
                    String::new()
                } else {
                    format!("{nx} x {ny} elements, ")
                },
                nodes.saturating_mul(components),
                if solves > 1 {
                    format!(", {solves} Cholesky factors held at a time")
                } else {
                    String::new()
                }
            ),
            memory_estimate(nodes, components, solves),
            "lower --mesh-n",
        )
    }

    /// The solver of `case`: the general element path ([`unstructured`], AMD ordering)
    /// for the conforming mesh, P2 and rigid fibres in elasticity, else the node-grid one.
    fn solver_label(&self, case: &Case) -> String {
        if self.is_unstructured() || on_general_path(case) {
            return format!(
                "{:?} {} mesh {}, faer sparse Cholesky (amd ordering)",
                self.config.element,
                match self.config.mesh {
                    MeshKind::Structured => "structured",
                    MeshKind::Fitted => "fitted",
                    MeshKind::Conforming => "conforming",
                },
                match self.config.relative_size() {
                    Some(h) => format!("h={h}"),
                    None => format!("n={}", self.config.mesh_n),
                }
            )
            .to_lowercase();
        }
        format!(
            "P1 {} mesh n={} ({:?} diagonal), faer sparse Cholesky ({:?} ordering)",
            match self.config.mesh {
                MeshKind::Structured => "structured",
                MeshKind::Fitted => "fitted",
                MeshKind::Conforming => "conforming",
            },
            self.config.mesh_n,
            self.config.diagonal,
            self.config.ordering
        )
        .to_lowercase()
    }

    /// True when the problem is solved on a general triangulation ([`unstructured`]): the
    /// conforming mesh or P2 elements.
    pub fn is_unstructured(&self) -> bool {
        self.config.mesh == MeshKind::Conforming || self.config.element == ElementKind::P2
    }

    /// The target element size h (m) for `cell`: [`FemConfig::relative_size`] times
    /// min(Lx, Ly), or Lx / mesh_n.
    pub fn element_size(&self, cell: &Cell) -> f64 {
        match self.config.relative_size() {
            Some(s) => s * cell.lx().min(cell.ly()),
            None => cell.lx() / self.config.mesh_n as f64,
        }
    }

    /// The structured mesh size n for `cell`: ceil(Lx / h) with the mesh_size, else
    /// mesh_n (even with the mirrored diagonal).
    pub fn structured_n(&self, cell: &Cell) -> usize {
        match self.config.mesh_size {
            Some(_) => {
                let n = (cell.lx() / self.element_size(cell) - 1e-9).ceil().max(2.0) as usize;
                if self.config.diagonal == Diagonal::Mirrored {
                    n + n % 2
                } else {
                    n
                }
            }
            None => self.config.mesh_n,
        }
    }

    /// Assumed convergence rate p of the values in h, for the Richardson estimate of
    /// `--refine-check` (error ~ C h^p): 1 on the structured mesh (the staircase interface
    /// dominates), 2 with the interface as a polygon of nodes (fitted mesh, conforming P1),
    /// 4 for conforming P2 with curved edges (energy error of order h^{2k}, k = 2).
    pub fn refine_rate(&self) -> f64 {
        match (self.config.mesh, self.config.element) {
            (MeshKind::Structured, _) => 1.0,
            (MeshKind::Fitted, _) | (MeshKind::Conforming, ElementKind::P1) => 2.0,
            (MeshKind::Conforming, ElementKind::P2) => 4.0,
        }
    }

    /// The triangulation of `cell` for the unstructured solve, with its mesh figures.
    pub fn tri_mesh(&self, cell: &Cell) -> Result<(p2::TriMesh, Vec<(String, f64)>)> {
        self.config.validate()?;
        match self.config.mesh {
            MeshKind::Conforming => {
                let h = self.element_size(cell);
                let (mesh, q) = conforming::conforming_mesh(&cell.geometry, h)?;
                Ok((
                    mesh,
                    vec![
                        ("element_size_m".into(), h),
                        ("min_angle_deg".into(), q.min_angle_deg),
                        ("inclusion_area_error".into(), q.inclusion_area_error),
                        ("graded_gaps".into(), q.graded_features as f64),
                        ("smallest_local_size_m".into(), q.smallest_size),
                    ],
                ))
            }
            kind => {
                let mesh =
                    Mesh::for_cell(cell, self.structured_n(cell), kind, self.config.diagonal)?;
                let area = mesh.phase_area(1);
                let exact = cell.geometry.fraction() * cell.lx() * cell.ly();
                Ok((
                    p2::TriMesh::from_mesh(&mesh),
                    vec![("inclusion_area_error".into(), (area - exact) / exact)],
                ))
            }
        }
    }

    /// Solves `case` on the general triangulation (conforming mesh or P2 elements), the
    /// test in the other direction included when [`FemMethod::transverse_bvp`] asks.
    fn solve_unstructured(&self, case: &Case, bvp: Bvp) -> Result<Answer> {
        let limit = FibreLimit::of(case)?;
        // The mesh and each problem's pattern and symbolic factorization are kept in the
        // run context, so a contrast sweep meshes and analyses once.
        let mesh_key = format!(
            "fem-unstructured-mesh|{:?}|{:?}|{:?}|{:?}|n={}|{:?}",
            case.plane()?.geometry,
            self.config.mesh,
            self.config.element,
            self.config.mesh_size,
            self.config.mesh_n,
            self.config.diagonal
        );
        // The periodic tensor does not depend on where the cell's edges cut the
        // microstructure: a cell the conforming mesher refuses (a fibre nearly tangent
        // to an edge, or crossing it next to a corner) is meshed shifted so that its
        // edges lie as far as possible from every circle, and the shift is reported.
        let shift_allowed = bvp.is_periodic() && self.config.mesh == MeshKind::Conforming;
        let mesh_key = format!("{mesh_key}|shift={shift_allowed}");
        let meshed = self.context.get_or_compute(&mesh_key, || {
            let (tri, mut extra) = match self.tri_mesh(case.plane()?) {
                Ok(meshed) => meshed,
                Err(refused) if shift_allowed => {
                    let [dx, dy] =
                        clearest_shift(&case.plane()?.geometry).ok_or(refused.duplicate())?;
                    let shifted = Cell::new(
                        case.plane()?.microstructure,
                        case.plane()?.geometry.shifted(dx, dy),
                        case.plane()?.thickness,
                    );
                    let (tri, mut extra) = self.tri_mesh(&shifted).map_err(|_| refused)?;
                    extra.push(("cell_shift_x_m".into(), dx));
                    extra.push(("cell_shift_y_m".into(), dy));
                    (tri, extra)
                }
                Err(refused) => return Err(refused),
            };
            let mesh = Arc::new(p2::LagrangeMesh::new(&tri, self.config.element)?);
            let area: f64 = (0..mesh.elements.len())
                .filter(|&e| mesh.phase[e] == 1)
                .map(|e| mesh.area(e))
                .sum();
            let exact = case.plane()?.geometry.fraction() * case.plane()?.lx() * case.plane()?.ly();
            extra.push((
                "element_inclusion_area_error".into(),
                (area - exact) / exact,
            ));
            Ok(Meshed {
                mesh,
                triangles: tri.triangles.len(),
                extra,
            })
        })?;
        let mesh = &meshed.mesh;
        crate::core::memory::require_memory(
            &format!("FE ({} nodes)", mesh.nodes.len()),
            memory_estimate(mesh.nodes.len() * 4, bvp.ncomp(), 1),
            "raise --mesh-size or lower --mesh-n",
        )?;
        let problem_of = |bvp: Bvp| {
            self.context.get_or_compute(
                &format!(
                    "{mesh_key}|{bvp:?}|{:?}|{:?}|{limit:?}",
                    self.temperatures,
                    case.plane()?.thickness
                ),
                || {
                    unstructured::UnstructuredProblem::with_limit(
                        mesh.clone(),
                        bvp,
                        self.temperatures,
                        case.plane()?.thickness,
                        limit,
                    )
                },
            )
        };
        let physics = physics_of(case);
        let solution = problem_of(bvp)?.solve(&physics)?;
        let other_direction = match self.transverse_bvp(case.plane()?, bvp) {
            Some(other) => Some(problem_of(other)?.solve(&physics)?.outcome),
            None => None,
        };
        Ok(Answer {
            outcome: solution.outcome,
            other_direction,
            dofs: solution.dofs,
            triangles: meshed.triangles,
            snapped_nodes: 0,
            min_area_ratio: f64::NAN,
            extra: meshed.extra.clone(),
        })
    }

    /// The answer at half the element size beside the answer at the requested one:
    /// the change of each value, the Richardson estimate of the requested value's error,
    /// |v_h - v_{h/2}| 2^p / (2^p - 1), p = [`FemMethod::refine_rate`], the first value's
    /// in [`crate::core::case::SolveInfo::error_estimate`].
    fn solve_refine_check(&self, case: &Case) -> Result<Effective> {
        let mut base = self.clone();
        base.config.refine_check = false;
        let mut fine = base.clone();
        match fine.config.relative_size() {
            Some(h) => fine.config.mesh_size = Some(0.5 * h),
            None => fine.config.mesh_n *= 2,
        }
        let mut eff = base.solve(case)?;
        let finer = fine.solve(case)?;
        let p = self.refine_rate();
        let factor = 2f64.powf(p) / (2f64.powf(p) - 1.0);
        let mut first = None;
        for ((property, v), (_, w)) in eff.values.iter().zip(&finer.values) {
            let name = format!("{property:?}").to_lowercase();
            let estimate = (v - w).abs() * factor;
            eff.info.extra.insert(format!("refined_{name}"), *w);
            eff.info
                .extra
                .insert(format!("refine_change_{name}"), v - w);
            eff.info
                .extra
                .insert(format!("error_estimate_{name}"), estimate);
            first.get_or_insert(estimate);
        }
        eff.info.extra.insert("refine_rate_assumed".into(), p);
        if let Some(d) = finer.info.dofs {
            eff.info.extra.insert("refined_dofs".into(), d as f64);
        }
        eff.info.error_estimate = first;
        Ok(eff)
    }

    /// The answer to `case` from a solution.
    pub fn effective(&self, case: &Case, mesh: &Mesh, solution: &Solution) -> Result<Effective> {
        self.effective_of(case, &Answer::new(mesh, solution))
    }

    /// The answer to `case` from the outcome of its solve.
    fn effective_of(&self, case: &Case, answer: &Answer) -> Result<Effective> {
        let mut eff = match &answer.outcome {
            Outcome::Conductivity {
                value,
                q_top,
                q_bottom,
            } => {
                let mut e = Effective::new(vec![(
                    Property::Conductivity,
                    case.normalize(Property::Conductivity, *value),
                )])?;
                e.info.extra.insert("heat_flow_top_w".into(), *q_top);
                e.info.extra.insert("heat_flow_bottom_w".into(), *q_bottom);
                if let Some(Outcome::ConductivityX { value: x, .. }) = &answer.other_direction {
                    let extra = &mut e.info.extra;
                    extra.insert(
                        "conductivity_x".into(),
                        case.normalize(Property::Conductivity, *x),
                    );
                    extra.insert(
                        "conductivity_y".into(),
                        case.normalize(Property::Conductivity, *value),
                    );
                }
                e
            }
            Outcome::Tension {
                young,
                poisson,
                force,
                top_uy,
            } => {
                let mut e = Effective::new(vec![
                    (Property::Young, case.normalize(Property::Young, *young)),
                    (Property::Poisson, *poisson),
                ])?;
                e.info.extra.insert("right_edge_force_n".into(), *force);
                e.info.extra.insert("top_edge_uy_m".into(), *top_uy);
                if let Some(Outcome::TensionY {
                    young: y,
                    poisson: nu_yx,
                    ..
                }) = &answer.other_direction
                {
                    let extra = &mut e.info.extra;
                    extra.insert("young_x".into(), case.normalize(Property::Young, *young));
                    extra.insert("young_y".into(), case.normalize(Property::Young, *y));
                    extra.insert("poisson_yx".into(), *nu_yx);
                }
                e
            }
            Outcome::ConductivityX { .. } | Outcome::TensionY { .. } => {
                return Err(Error::numerical(
                    "fem: a test across the paper's direction cannot be the answer",
                ))
            }
            Outcome::Shear {
                shear,
                force_top_x,
                force_right_y,
            } => {
                let mut e = Effective::new(vec![(
                    Property::Shear,
                    case.normalize(Property::Shear, *shear),
                )])?;
                e.info
                    .extra
                    .insert("top_edge_force_x_n".into(), *force_top_x);
                e.info
                    .extra
                    .insert("right_edge_force_y_n".into(), *force_right_y);
                e
            }
            Outcome::ConductivityTensor(k) => {
                let mut e = Effective::from_conductivity_tensor(case, *k)?;
                e.info.extra.insert(
                    "conductivity_xx".into(),
                    case.normalize(Property::Conductivity, k[0][0]),
                );
                e
            }
            Outcome::Stiffness(c) => Effective::from_stiffness(case, *c)?,
        };
        eff.info.dofs = Some(answer.dofs);
        eff.info.solver = Some(self.solver_label(case));
        eff.info
            .extra
            .insert("triangles".into(), answer.triangles as f64);
        for (name, value) in &answer.extra {
            eff.info.extra.insert(name.clone(), *value);
        }
        if self.config.mesh == MeshKind::Fitted && !self.is_unstructured() && !on_general_path(case)
        {
            eff.info
                .extra
                .insert("snapped_nodes".into(), answer.snapped_nodes as f64);
            eff.info
                .extra
                .insert("min_area_ratio".into(), answer.min_area_ratio);
        }
        Ok(eff)
    }

    /// The memo key of `case`: everything that determines the outcome of its solve (the
    /// boundary value problem, the cell, both phase laws, the FE settings that change the
    /// discrete system or its round-off, the imposed temperatures). `{:?}` of an f64 is
    /// its shortest round-trip representation, so equal keys mean bit-equal inputs.
    fn memo_key(&self, case: &Case, bvp: Bvp) -> String {
        format!(
            "{bvp:?}|{:?}|{:?}|n={}|{:?}|{:?}|{:?}|{:?}",
            case.domain,
            physics_of(case),
            self.config.mesh_n,
            self.config.mesh,
            self.config.diagonal,
            self.config.ordering,
            self.temperatures
        ) + &format!("|{:?}|{:?}", self.config.element, self.config.mesh_size)
    }

    /// The outcome of `case` through the run context: computed by `compute` on the
    /// first request; a concurrent request for the same key waits for that computation
    /// instead of repeating it. Failures are not kept.
    fn memoized(
        &self,
        case: &Case,
        compute: impl FnOnce(Bvp) -> Result<Answer>,
    ) -> Result<Effective> {
        case.validate_general()?;
        FibreLimit::of(case)?;
        let bvp = self.bvp(&case.problem)?;
        let key = self.memo_key(case, bvp);
        let answer = self.context.get_or_compute(&key, || compute(bvp))?;
        self.effective_of(case, &answer)
    }
}

/// True for the cases the structured P1 path hands to the general element assembly
/// ([`unstructured`], on the same P1 mesh): rigid fibres in elasticity, whose body
/// nodes move with three master unknowns each ([`limits::couple`]), which the node-grid
/// assembly's one-unknown-per-component pattern cannot hold.
fn on_general_path(case: &Case) -> bool {
    case.contrast == f64::INFINITY && case.problem.is_elastic()
}

/// A general triangulation kept in the run context with its mesh figures.
struct Meshed {
    mesh: Arc<p2::LagrangeMesh>,
    triangles: usize,
    extra: Vec<(String, f64)>,
}

/// What a solve leaves for the answer (no fields: a few numbers per case).
#[derive(Debug, Clone)]
struct Answer {
    outcome: Outcome,
    /// The outcome of the DEM-style test in the other direction, when solved
    /// ([`FemMethod::transverse_bvp`]).
    other_direction: Option<Outcome>,
    dofs: usize,
    triangles: usize,
    snapped_nodes: usize,
    min_area_ratio: f64,
    /// Further mesh figures for the answer's diagnostics.
    extra: Vec<(String, f64)>,
}

impl Answer {
    fn new(mesh: &Mesh, solution: &Solution) -> Answer {
        Answer {
            outcome: solution.outcome.clone(),
            other_direction: None,
            dofs: solution.dofs,
            triangles: mesh.triangles.len(),
            snapped_nodes: mesh.snapped_nodes,
            min_area_ratio: mesh.min_area_ratio(),
            extra: Vec::new(),
        }
    }
}

impl Method for FemMethod {
    fn code(&self) -> Result<String> {
        crate::core::code::of(file!())
    }
    /// Every mesh and element takes pores (c = 0) and perfectly conducting or rigid
    /// fibres (c = inf) in every problem ([`limits`]), with or without the refinement
    /// check (both levels solve the limit).
    fn takes_contrast(&self, _problem: &Problem, contrast: f64) -> bool {
        contrast >= 0.0
    }
    fn id(&self) -> &'static str {
        if self.periodic {
            "fem-periodic"
        } else {
            "fem"
        }
    }
    fn row(&self) -> &'static str {
        if self.periodic {
            "2SFEM"
        } else {
            "FEM"
        }
    }
    fn description(&self) -> &'static str {
        if self.periodic {
            "P1 or P2 finite elements (structured, fitted or conforming mesh), periodic homogenization (DOF identification), full tensors"
        } else {
            "P1 or P2 finite elements (structured, fitted or conforming mesh) with the DEM tests' boundary conditions (paper Fig. 5)"
        }
    }
    fn supports(&self, problem: &Problem) -> bool {
        self.bvp(problem).is_ok()
    }
    fn settings(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.config).unwrap_or(serde_json::Value::Null);
        if let serde_json::Value::Object(map) = &mut v {
            // Neither changes an answer: how many solves run at once, and the mesh of
            // the field files.
            map.remove("concurrent_solves");
            map.remove("vtk_mesh_n");
            map.insert("periodic".into(), self.periodic.into());
            map.insert("t_bottom".into(), self.temperatures.bottom.into());
            map.insert("t_top".into(), self.temperatures.top.into());
            map.insert("applied_strain".into(), problems::APPLIED_STRAIN.into());
        }
        v
    }
    fn solve(&self, case: &Case) -> Result<Effective> {
        if self.config.refine_check {
            return self.solve_refine_check(case);
        }
        if self.is_unstructured() || on_general_path(case) {
            return self.memoized(case, |bvp| self.solve_unstructured(case, bvp));
        }
        if self.config.mesh_size.is_some() {
            let mut resolved = self.clone();
            resolved.config.mesh_n = self.structured_n(case.plane()?);
            resolved.config.mesh_size = None;
            return resolved.solve(case);
        }
        self.memoized(case, |bvp| {
            let (mesh, solution) = self.solve_fields(case)?;
            let mut answer = Answer::new(&mesh, &solution);
            if let Some(other) = self.transverse_bvp(case.plane()?, bvp) {
                let prepared = self.prepare_bvp(mesh, case, other)?;
                answer.other_direction = Some(prepared.solve(&physics_of(case))?.outcome);
            }
            Ok(answer)
        })
    }

    /// Groups the cases by cell and problem; per group one mesh, one pattern and one
    /// symbolic factorization (built only if some case of the group is not yet in the run
    /// context), then a numeric factorization and solve per contrast, `concurrent_solves`
    /// at a time on the rayon pool, each through the run context. A group that also
    /// needs the test in the other direction ([`FemMethod::transverse_bvp`]) prepares it
    /// on the same mesh and solves both per contrast.
    fn solve_sweep(&self, cases: &[Case], done: &(dyn Fn(usize, Result<Effective>) + Sync)) {
        if self.config.refine_check || self.is_unstructured() || self.config.mesh_size.is_some() {
            for (k, case) in cases.iter().enumerate() {
                done(k, self.solve(case));
            }
            return;
        }
        // Per group: its cell, its first case and the indices of its cases.
        let mut groups: Vec<(Cell, Case, Vec<usize>)> = Vec::new();
        for (k, case) in cases.iter().enumerate() {
            let cell = match case.plane() {
                Ok(cell) if !on_general_path(case) => cell,
                _ => {
                    done(k, self.solve(case));
                    continue;
                }
            };
            match groups.iter_mut().find(|(c, first, _)| {
                c == cell
                    && first.problem == case.problem
                    && FibreLimit::of(first).ok() == FibreLimit::of(case).ok()
            }) {
                Some((_, _, ks)) => ks.push(k),
                None => groups.push((cell.clone(), case.clone(), vec![k])),
            }
        }
        let mut meshes: Vec<(Cell, Arc<Mesh>)> = Vec::new();
        for (first_cell, first, members) in groups {
            let solves = self.config.concurrent_solves.min(members.len()).max(1);
            let known = |k: &usize| {
                let case = &cases[*k];
                self.bvp(&case.problem)
                    .is_ok_and(|bvp| self.context.contains::<Answer>(&self.memo_key(case, bvp)))
            };
            let transverse = self
                .bvp(&first.problem)
                .ok()
                .and_then(|bvp| self.transverse_bvp(&first_cell, bvp));
            // Prepared on this thread before any solve starts, and only when needed: the
            // system of the paper's direction and, if any, the other direction's.
            type Systems = (Prepared, Option<Prepared>);
            let prepared: Option<Result<Systems>> = (!members.iter().all(known)).then(|| {
                first_cell.validate()?;
                let factors = if transverse.is_some() { 2 } else { 1 };
                self.require_memory(&first_cell, &first.problem, solves * factors)?;
                let mesh = match meshes.iter().find(|(c, _)| *c == first_cell) {
                    Some((_, m)) => m.clone(),
                    None => {
                        let m = Arc::new(self.mesh(&first_cell)?);
                        meshes.push((first_cell.clone(), m.clone()));
                        m
                    }
                };
                let other = transverse
                    .map(|bvp| self.prepare_bvp(mesh.clone(), &first, bvp))
                    .transpose()?;
                Ok((self.prepare(mesh, &first)?, other))
            });
            let solve = |k: &usize| {
                let case = &cases[*k];
                let answer = self.memoized(case, |_| {
                    let (prepared, other) = match &prepared {
                        Some(p) => p.as_ref().map_err(Error::duplicate)?,
                        None => return Err(Error::numerical("FE: no prepared system")),
                    };
                    let physics = physics_of(case);
                    let solution = prepared.solve(&physics)?;
                    let mut answer = Answer::new(&prepared.mesh, &solution);
                    if let Some(other) = other {
                        answer.other_direction = Some(other.solve(&physics)?.outcome);
                    }
                    Ok(answer)
                });
                done(*k, answer);
            };
            for batch in members.chunks(solves) {
                if batch.len() == 1 {
                    solve(&batch[0]);
                } else {
                    batch.par_iter().for_each(solve);
                }
            }
        }
    }
}

/// Bytes an FE solve on a mesh of `nodes` nodes ((n + 1)^2 for the n x n mesh) holds with
/// `components` unknowns per node (1 thermal, 2 elastic) and `solves` numeric
/// factorizations at a time, slightly generous:
/// the mesh, DOF map, pattern and system take a fixed amount per DOF, and the Cholesky
/// factor of a nested-dissection ordering has O(d log2 d) entries for d DOFs; both
/// constants are calibrated on the peak resident size of thermal and elastic solves at
/// n = 100 to 600, rounded up; plus 64 MiB.
pub fn memory_estimate(nodes: usize, components: usize, solves: usize) -> u64 {
    let dofs = nodes as f64 * components as f64;
    let per_dof = PER_DOF_BYTES * dofs;
    let factor = FACTOR_BYTES * dofs * dofs.max(2.0).log2();
    let bytes = per_dof + factor * solves.max(1) as f64 + (64u64 << 20) as f64;
    if bytes.is_finite() && bytes < u64::MAX as f64 {
        bytes as u64
    } else {
        u64::MAX
    }
}

/// Bytes per DOF outside the Cholesky factor (see [`memory_estimate`]).
const PER_DOF_BYTES: f64 = 1200.0;
/// Bytes per d log2 d of the Cholesky factor and its workspace (see [`memory_estimate`]).
const FACTOR_BYTES: f64 = 60.0;

/// The translation (dx, dy) (m) of the circles that puts each cell edge in the middle of
/// the widest interval, along its axis, free of every circle's extreme coordinates
/// x_c +- r (y_c +- r) modulo the period: the edges then pass as far as they can from
/// being tangent to a fibre. `None` for an image or a cell without circles.
pub fn clearest_shift(geometry: &crate::core::microstructure::PeriodicCell) -> Option<[f64; 2]> {
    let circles = geometry.circles()?;
    if circles.is_empty() {
        return None;
    }
    let along = |axis: usize, period: f64| -> f64 {
        let mut points: Vec<f64> = circles
            .iter()
            .flat_map(|c| [c.centre[axis] - c.radius, c.centre[axis] + c.radius])
            .map(|x| x.rem_euclid(period))
            .collect();
        points.sort_by(f64::total_cmp);
        // The widest gap between consecutive points, the wrap-around one included.
        let mut best = (
            points[0] + period - points[points.len() - 1],
            points[points.len() - 1],
        );
        for w in points.windows(2) {
            if w[1] - w[0] > best.0 {
                best = (w[1] - w[0], w[0]);
            }
        }
        let edge = (best.1 + 0.5 * best.0).rem_euclid(period);
        // Moving the circles by -edge puts the old coordinate `edge` on the cell edge.
        -edge
    };
    Some([along(0, geometry.lx), along(1, geometry.ly)])
}
