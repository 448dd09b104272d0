//! Cost of the contrast limits in FE elasticity against a finite contrast (c = 10):
//! periodic elasticity (3 load cases) on the paper's cell, the fitted P1 mesh (c = 10
//! and c = 0 on the node-grid path with nested dissection, c = inf on the general
//! element path with AMD and coupled unknowns, as `fem-periodic` solves them) and
//! conforming P2 (c = 10 on the general path, the limits coupled).
//! Times of the preparation (DOFs, pattern, symbolic factorization), assembly, numeric
//! factorization and solve, and the ratio of the totals to c = 10.
//!
//! `cargo bench --bench fem_rigid -- [max_n]` (default 400: fitted n = 100, 200, 400 and
//! P2 h = 0.04, 0.02, 0.01 L).

use std::sync::Arc;
use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::Problem;
use demhom::stages::fem::limits::FibreLimit;
use demhom::stages::fem::p2::{ElementKind, LagrangeMesh, TriMesh};
use demhom::stages::fem::problems::{Bvp, Outcome, Prepared, Temperatures};
use demhom::stages::fem::unstructured::UnstructuredProblem;
use demhom::stages::fem::{
    conforming::conforming_mesh, physics_of, Diagonal, FillOrdering, Mesh, MeshKind,
};

fn main() {
    let max_n: usize = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .find_map(|s| s.parse().ok())
        .unwrap_or(400);
    let config = Config::default();
    let cell = config.cell().unwrap();
    let temps = Temperatures {
        bottom: config.homogeneous_test.t_bottom,
        top: config.homogeneous_test.t_top,
    };
    let bvp = Bvp::PeriodicElastic;
    println!(
        "| mesh | contrast | unknowns | prepare s | assembly s | factor s | solve s | total s | \
         total / c = 10 | C11 / E_m |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut meshes: Vec<(String, Option<Arc<Mesh>>, Arc<LagrangeMesh>)> = Vec::new();
    for n in [100, 200, 400].into_iter().filter(|&n| n <= max_n) {
        let mesh = Arc::new(Mesh::for_cell(&cell, n, MeshKind::Fitted, Diagonal::Uniform).unwrap());
        let p1 = Arc::new(LagrangeMesh::new(&TriMesh::from_mesh(&mesh), ElementKind::P1).unwrap());
        meshes.push((format!("fitted P1 n = {n}"), Some(mesh), p1));
    }
    for (h, n) in [(0.04, 100), (0.02, 200), (0.01, 400)] {
        if n > max_n {
            continue;
        }
        let (tri, _) = conforming_mesh(&cell.geometry, h * cell.lx()).unwrap();
        let p2 = Arc::new(LagrangeMesh::new(&tri, ElementKind::P2).unwrap());
        meshes.push((format!("conforming P2 h = {h} L"), None, p2));
    }
    for (name, grid, general) in meshes {
        let mut base = f64::NAN;
        for contrast in [10.0, 0.0, f64::INFINITY] {
            let case = config.case_on(&cell, Problem::Shear, contrast).unwrap();
            let physics = physics_of(&case);
            let limit = FibreLimit::of(&case).unwrap();
            let clock = Instant::now();
            let (outcome, dofs, t, t_prepare) = match (&grid, limit) {
                (Some(mesh), FibreLimit::Finite | FibreLimit::Void) => {
                    let p = Prepared::with_limit(
                        mesh.clone(),
                        bvp,
                        temps,
                        cell.thickness,
                        FillOrdering::default(),
                        limit,
                    )
                    .unwrap();
                    let t_prepare = clock.elapsed().as_secs_f64();
                    let (s, t) = p.solve_timed(&physics).unwrap();
                    (s.outcome, s.dofs, t, t_prepare)
                }
                _ => {
                    let p = UnstructuredProblem::with_limit(
                        general.clone(),
                        bvp,
                        temps,
                        cell.thickness,
                        limit,
                    )
                    .unwrap();
                    let t_prepare = clock.elapsed().as_secs_f64();
                    let (s, t) = p.solve_timed(&physics).unwrap();
                    (s.outcome, s.dofs, t, t_prepare)
                }
            };
            let total = t_prepare + t.assembly + t.factorization + t.solve;
            if contrast == 10.0 {
                base = total;
            }
            let c11 = match outcome {
                Outcome::Stiffness(c) => c[0][0] / case.matrix.young,
                _ => f64::NAN,
            };
            println!(
                "| {name} | {contrast} | {dofs} | {t_prepare:.3} | {:.3} | {:.3} | {:.3} | \
                 {total:.3} | {:.2} | {c11:.8} |",
                t.assembly,
                t.factorization,
                t.solve,
                total / base
            );
        }
    }
}
