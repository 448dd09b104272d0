//! The speed-ups of the FE solver change no answer: the nested-dissection ordering is a
//! valid permutation that gives the AMD results to round-off, and the process-wide memo
//! of `fem-periodic` gives bit-identical answers to a fresh solve, sequential or
//! concurrent. CI sizes (n <= 40), about a second in all.

use std::sync::{Arc, Mutex};

use demhom::app::config::Config;
use demhom::core::case::{Case, Cell, Problem, TopEdge};
use demhom::core::method::Method;
use demhom::stages::fem::assembly::Dof;
use demhom::stages::fem::ordering::nested_dissection;
use demhom::stages::fem::problems::{Bvp, Outcome, Prepared, Temperatures};
use demhom::stages::fem::{
    physics_of, Diagonal, FemConfig, FemMethod, FillOrdering, Mesh, MeshKind,
};

const TEMPS: Temperatures = Temperatures {
    bottom: 25.0,
    top: 100.0,
};

fn cell() -> Cell {
    Cell::single(1.0, 0.3, 1.0)
}

/// The hexagonal array's rectangular cell (meshed n x 1.73 n).
fn hexagonal_cell() -> Cell {
    Cell::new(
        demhom::core::case::Microstructure::Hexagonal,
        demhom::stages::microstructure::hexagonal(1.0, 0.4).unwrap(),
        1.0,
    )
}

fn all_bvps() -> [Bvp; 9] {
    [
        Bvp::Thermal,
        Bvp::ThermalX,
        Bvp::Tension(TopEdge::Plane),
        Bvp::Tension(TopEdge::Free),
        Bvp::TensionY(TopEdge::Plane),
        Bvp::TensionY(TopEdge::Free),
        Bvp::Shear,
        Bvp::PeriodicThermal,
        Bvp::PeriodicElastic,
    ]
}

fn outcome_numbers(o: &Outcome) -> Vec<f64> {
    match o {
        Outcome::Conductivity { value, .. } | Outcome::ConductivityX { value, .. } => {
            vec![*value]
        }
        Outcome::Tension { young, poisson, .. } | Outcome::TensionY { young, poisson, .. } => {
            vec![*young, *poisson]
        }
        Outcome::Shear { shear, .. } => vec![*shear],
        Outcome::ConductivityTensor(k) => k.iter().flatten().copied().collect(),
        Outcome::Stiffness(c) => c.iter().flatten().copied().collect(),
    }
}

/// Forward and inverse are inverse permutations of the unknowns; each node's unknowns are
/// adjacent; the edge unknown shared by all top nodes (plane tension; all right-edge
/// nodes for the tension along y) comes last. Square and rectangular meshes.
#[test]
fn nested_dissection_is_a_node_blocked_permutation() {
    let meshes = [
        Mesh::for_cell(&cell(), 30, MeshKind::Structured, Diagonal::Uniform),
        Mesh::for_cell(&cell(), 30, MeshKind::Fitted, Diagonal::Uniform),
        Mesh::for_cell(
            &hexagonal_cell(),
            30,
            MeshKind::Structured,
            Diagonal::Uniform,
        ),
    ];
    for mesh in meshes {
        let mesh = Arc::new(mesh.unwrap());
        for bvp in all_bvps() {
            let p = Prepared::new(mesh.clone(), bvp, TEMPS, 1.0).unwrap();
            let (fwd, inv) = nested_dissection(&mesh, &p.dofs, bvp.is_periodic()).unwrap();
            let n = p.dofs.n_free;
            assert_eq!(fwd.len(), n);
            let mut seen = vec![false; n];
            for (new, &old) in fwd.iter().enumerate() {
                assert!(!seen[old], "{bvp:?}: unknown {old} twice");
                seen[old] = true;
                assert_eq!(inv[old], new);
            }
            if bvp.ncomp() == 2 {
                for k in 0..mesh.nodes.len() {
                    if let (Dof::Free(a), Dof::Free(b)) = (p.dofs.get(k, 0), p.dofs.get(k, 1)) {
                        let (i, j) = mesh.grid_of(k);
                        let shared = (bvp == Bvp::Tension(TopEdge::Plane) && j == mesh.ny)
                            || (bvp == Bvp::TensionY(TopEdge::Plane) && i == mesh.nx);
                        if !shared {
                            assert_eq!(
                                inv[a as usize].abs_diff(inv[b as usize]),
                                1,
                                "{bvp:?}: node {k} split"
                            );
                        }
                    }
                }
            }
            let shared_component = match bvp {
                Bvp::Tension(TopEdge::Plane) => Some(1),
                Bvp::TensionY(TopEdge::Plane) => Some(0),
                _ => None,
            };
            if let Some(c) = shared_component {
                let corner = mesh.nodes.len() - 1;
                let Dof::Free(shared) = p.dofs.get(corner, c) else {
                    panic!("the shared edge displacement is an unknown")
                };
                assert_eq!(inv[shared as usize], n - 1);
            }
        }
    }
}

/// Both orderings factorize the same SPD matrix exactly: the outcomes agree to
/// round-off (1e-11 relative; the values are O(1) after scaling by their size).
#[test]
fn nested_dissection_matches_amd() {
    let config = Config::default();
    let meshes = [
        Mesh::for_cell(&cell(), 40, MeshKind::Structured, Diagonal::Uniform),
        Mesh::for_cell(&cell(), 40, MeshKind::Fitted, Diagonal::Uniform),
        Mesh::for_cell(
            &hexagonal_cell(),
            40,
            MeshKind::Structured,
            Diagonal::Uniform,
        ),
    ];
    for mesh in meshes {
        let mesh = Arc::new(mesh.unwrap());
        let kind = (mesh.nx, mesh.ny, mesh.snapped_nodes);
        for bvp in all_bvps() {
            let problem = match bvp {
                Bvp::Thermal | Bvp::ThermalX | Bvp::PeriodicThermal => Problem::Thermal,
                Bvp::Shear => Problem::Shear,
                _ => Problem::Tension {
                    top: TopEdge::Plane,
                },
            };
            let case = config.case(problem, 20.0).unwrap();
            let physics = physics_of(&case);
            let solve = |ordering| {
                let p = Prepared::with_ordering(mesh.clone(), bvp, TEMPS, 1.0, ordering).unwrap();
                outcome_numbers(&p.solve(&physics).unwrap().outcome)
            };
            let (nd, amd) = (
                solve(FillOrdering::NestedDissection),
                solve(FillOrdering::Amd),
            );
            let scale = amd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (a, b) in nd.iter().zip(&amd) {
                assert!(
                    (a - b).abs() <= 1e-11 * scale,
                    "{kind:?} {bvp:?}: nd {a} amd {b}"
                );
            }
        }
    }
}

fn periodic_method(n: usize) -> FemMethod {
    let config = Config {
        fem: FemConfig {
            mesh_n: n,
            // An n no other test uses, so that the memo starts empty for these cases.
            ..FemConfig::default()
        },
        ..Config::default()
    };
    FemMethod::new(config.fem.clone(), true, &config.homogeneous_test)
}

fn fresh(method: &FemMethod, case: &Case) -> Vec<f64> {
    let (mesh, solution) = method.solve_fields(case).unwrap();
    let e = method.effective(case, &mesh, &solution).unwrap();
    e.values.iter().map(|(_, v)| *v).collect()
}

fn values(e: &demhom::core::case::Effective) -> Vec<f64> {
    e.values.iter().map(|(_, v)| *v).collect()
}

/// Tension (plane) and shear of `fem-periodic` share one stiffness per contrast through
/// the memo; the answers are bit-identical to fresh solves, also when both sweeps run at
/// the same time.
#[test]
fn memo_is_bit_identical_sequential_and_concurrent() {
    let config = Config::default();
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    // sequential: shear first fills the memo, tension then reads it.
    let method = periodic_method(26);
    for c in [0.1, 7.0] {
        for problem in [Problem::Shear, tension] {
            let case = config.case(problem, c).unwrap();
            let memo = method.solve(&case).unwrap();
            let again = method.solve(&case).unwrap();
            assert_eq!(values(&memo), fresh(&method, &case), "{problem:?} c={c}");
            assert_eq!(values(&again), values(&memo));
        }
    }
    // concurrent sweeps of the two problems over the same contrasts.
    let method = periodic_method(28);
    let contrasts = [0.05, 2.0, 30.0];
    let results: Mutex<Vec<(usize, usize, Vec<f64>)>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for (p, problem) in [tension, Problem::Shear].into_iter().enumerate() {
            let (method, results) = (&method, &results);
            let cases: Vec<Case> = contrasts
                .iter()
                .map(|&c| config.case(problem, c).unwrap())
                .collect();
            s.spawn(move || {
                method.solve_sweep(&cases, &|k, answer| {
                    let v = values(&answer.unwrap());
                    results.lock().unwrap().push((p, k, v));
                });
            });
        }
    });
    let results = results.into_inner().unwrap();
    assert_eq!(results.len(), 6);
    for (p, k, v) in results {
        let problem = [tension, Problem::Shear][p];
        let case = config.case(problem, contrasts[k]).unwrap();
        assert_eq!(v, fresh(&method, &case), "{problem:?} c={}", contrasts[k]);
    }
}
