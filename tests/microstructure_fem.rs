//! The FE methods on periodic microstructures other than the paper's cell: rectangular
//! cells (the hexagonal array's period Lx x sqrt(3) Lx), several fibres (random cells),
//! phase images. Each test asserts a symmetry, an exact solution, or agreement with the
//! exact Rayleigh value; the comments give what was measured. Small meshes (n <= 400).

use demhom::app::config::Config;
use demhom::core::case::{
    plane_stress_moduli, Case, Cell, Effective, Microstructure, Problem, Property, TopEdge,
};
use demhom::core::method::Method;
use demhom::core::microstructure::{wrap_coordinate, Circle, PeriodicCell};
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::fem::assembly::{Constraint, DofMap, Physics};
use demhom::stages::fem::mesh::mesh_dimensions;
use demhom::stages::fem::problems::solve_dirichlet;
use demhom::stages::fem::{Diagonal, FemConfig, FemMethod, Mesh, MeshKind};
use demhom::stages::microstructure::{hexagonal, random, square_array, RandomFibres};

const THERMAL: Problem = Problem::Thermal;
const TENSION: Problem = Problem::Tension {
    top: TopEdge::Plane,
};
const PROBLEMS: [Problem; 4] = [
    Problem::Thermal,
    Problem::Tension {
        top: TopEdge::Plane,
    },
    Problem::Tension { top: TopEdge::Free },
    Problem::Shear,
];

fn config(n: usize, diagonal: Diagonal) -> Config {
    Config {
        fem: FemConfig {
            mesh_n: n,
            mesh: MeshKind::Structured,
            diagonal,
            ..FemConfig::default()
        },
        ..Config::default()
    }
}

fn method(config: &Config, periodic: bool) -> FemMethod {
    FemMethod::new(config.fem.clone(), periodic, &config.homogeneous_test)
}

fn case(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Case {
    config.case_on(cell, problem, contrast).unwrap()
}

/// The DEM-style (`fem`) answer.
fn dem_style(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Effective {
    method(config, false)
        .solve(&case(config, cell, problem, contrast))
        .unwrap()
}

/// The periodic (`fem-periodic`) tensor, normalized (conductivity / lambda_m, stiffness /
/// E_m).
fn tensor(config: &Config, cell: &Cell, problem: Problem, contrast: f64) -> Vec<Vec<f64>> {
    let case = case(config, cell, problem, contrast);
    let eff = method(config, true).solve(&case).unwrap();
    case.normalized_tensor(eff.tensor.as_ref().unwrap())
}

fn max_abs_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn extra(eff: &Effective, key: &str) -> f64 {
    *eff.info
        .extra
        .get(key)
        .unwrap_or_else(|| panic!("no diagnostic {key} in {:?}", eff.info.extra))
}

fn cell_of(kind: Microstructure, geometry: PeriodicCell) -> Cell {
    Cell::new(kind, geometry, 1.0)
}

/// The hexagonal array of unit spacing at f = 0.5, as generated: fibres at (Lx/4, Ly/4)
/// and (3 Lx/4, 3 Ly/4), both crossing the cell boundary.
fn hexagonal_cell() -> Cell {
    cell_of(Microstructure::Hexagonal, hexagonal(1.0, 0.5).unwrap())
}

/// The same array shifted by (Lx/4, Ly/4): fibres at the centre and the corners, so the
/// cell has the mirror symmetries x -> Lx - x and y -> Ly - y of the mirrored mesh.
fn centred_hexagonal_cell() -> Cell {
    cell_of(
        Microstructure::Hexagonal,
        hexagonal(1.0, 0.5)
            .unwrap()
            .shifted(0.25, 0.25 * 3f64.sqrt()),
    )
}

/// Eight fibres at f = 0.3 placed at random in the unit square, gaps of at least 0.2 r.
fn random_geometry(seed: u64) -> PeriodicCell {
    random(1.0, &RandomFibres::new(0.3, 8, 0.2, seed))
        .unwrap()
        .cell
}

fn transform(cell: &PeriodicCell, map: impl Fn([f64; 2]) -> [f64; 2]) -> PeriodicCell {
    let circles = cell
        .circles()
        .unwrap()
        .iter()
        .map(|c| Circle {
            centre: map(c.centre),
            radius: c.radius,
        })
        .collect();
    PeriodicCell::with_circles(cell.ly, cell.lx, circles)
}

/// The square cell turned by 90 degrees about its centre: (x, y) -> (L - y, x).
fn rotated(cell: &PeriodicCell) -> PeriodicCell {
    let l = cell.lx;
    transform(cell, |[x, y]| [wrap_coordinate(l - y, l), x])
}

/// The cell mirrored in its diagonal: (x, y) -> (y, x).
fn transposed(cell: &PeriodicCell) -> PeriodicCell {
    transform(cell, |[x, y]| [y, x])
}

/// a. The kinds `single` and `square-array` of one geometry give bit-identical answers
/// (both are the centred fibre: one solve, no transverse test). The same geometry as a
/// `file` cell (not known to be the centred fibre) gives the same values and also solves
/// the transverse tests, whose apparent values equal the paper direction's to round-off
/// by the x <-> y symmetry of cell and uniform mesh (measured 1e-15 relative; band 1e-12).
#[test]
fn single_and_square_array_cells_give_identical_results() {
    let f = 0.4;
    let single = Cell::single(1.0, Cell::radius_for_fraction(1.0, f), 1.0);
    let array = cell_of(Microstructure::SquareArray, square_array(1.0, f).unwrap());
    let file = cell_of(Microstructure::File, square_array(1.0, f).unwrap());
    assert_eq!(single.geometry, array.geometry);
    let config = config(40, Diagonal::Uniform);
    for periodic in [false, true] {
        let m = method(&config, periodic);
        for problem in PROBLEMS.into_iter().filter(|p| m.supports(p)) {
            let a = m.solve(&case(&config, &single, problem, 10.0)).unwrap();
            let b = m.solve(&case(&config, &array, problem, 10.0)).unwrap();
            assert_eq!(a, b, "{} {}", m.id(), problem.name());
            let c = m.solve(&case(&config, &file, problem, 10.0)).unwrap();
            assert_eq!(a.values, c.values, "{} {}", m.id(), problem.name());
            let transverse = ["conductivity_x", "young_y"]
                .iter()
                .any(|k| c.info.extra.contains_key(*k));
            let expects_transverse = !periodic && problem != Problem::Shear;
            assert_eq!(transverse, expects_transverse, "{:?}", c.info.extra);
            assert!(!a.info.extra.contains_key("conductivity_x"));
            assert!(!a.info.extra.contains_key("young_y"));
            if !expects_transverse {
                continue;
            }
            let (x, y) = if problem == THERMAL {
                (extra(&c, "conductivity_x"), extra(&c, "conductivity_y"))
            } else {
                (extra(&c, "young_x"), extra(&c, "young_y"))
            };
            assert!((x - y).abs() < 1e-12 * y, "{}: {x} vs {y}", problem.name());
            if problem != THERMAL {
                let (nu_xy, nu_yx) = (c.get(Property::Poisson).unwrap(), extra(&c, "poisson_yx"));
                assert!((nu_xy - nu_yx).abs() < 1e-12, "{nu_xy} vs {nu_yx}");
            }
        }
    }
}

/// b. The hexagonal array is isotropic. As generated (fibres crossing the boundary,
/// uniform diagonal, staircase interface), measured at c = 10 on 200 x 346 and 400 x 693
/// elements: |xx - yy| / lambda = 1.2e-3 and 1.5e-4, |xy| / lambda = 1.7e-3 and 8.2e-4
/// (first order: the staircase of the uniform diagonal biases xy), relative gap to the
/// Rayleigh value 5.1e-3 and 2.5e-3 at worst; the stiffness at n = 200 (normalized by
/// E_m, C11 = 2.37): C11 - C22 = -1.9e-3, C11 - C12 - 2 C66 = 1.5e-3, C16 = -1.4e-4,
/// C26 = 1.4e-3. Bands: at n = 400, xx - yy and xy within 1.5e-3 lambda, Rayleigh within
/// 4e-3, and xy at most 0.6 of its n = 200 value (measured ratio 0.49); the stiffness
/// within 2e-3 C11 at n = 200.
#[test]
fn hexagonal_array_is_isotropic_and_matches_rayleigh() {
    let cell = hexagonal_cell();
    let exact = rayleigh_conductivity(Lattice::Hexagonal, 0.5, 10.0)
        .unwrap()
        .conductivity();
    let coarse = config(200, Diagonal::Uniform);
    assert_eq!(mesh_dimensions(&cell, 200, Diagonal::Uniform), (200, 346));
    let k200 = tensor(&coarse, &cell, THERMAL, 10.0);
    let k = tensor(&config(400, Diagonal::Uniform), &cell, THERMAL, 10.0);
    println!("hexagonal: k(n=200) = {k200:?}, k(n=400) = {k:?}, Rayleigh {exact}");
    let mean = 0.5 * (k[0][0] + k[1][1]);
    assert!((k[0][0] - k[1][1]).abs() < 1.5e-3 * mean, "{k:?}");
    assert!(k[0][1].abs() < 1.5e-3 * mean, "{k:?}");
    assert!(k[0][1].abs() < 0.6 * k200[0][1].abs(), "{k200:?} -> {k:?}");
    // Symmetric to solver round-off (two load cases; measured 5e-16).
    assert!((k[0][1] - k[1][0]).abs() < 1e-12 * mean, "{k:?}");
    for v in [k[0][0], k[1][1]] {
        assert!((v / exact - 1.0).abs() < 4e-3, "{v} vs Rayleigh {exact}");
    }
    let c = tensor(&coarse, &cell, TENSION, 10.0);
    println!("hexagonal stiffness (n=200) / E_m = {c:?}");
    for (name, v) in [
        ("C11 - C22", c[0][0] - c[1][1]),
        ("C11 - C12 - 2 C66", c[0][0] - c[0][1] - 2.0 * c[2][2]),
        ("C16", c[0][2]),
        ("C26", c[1][2]),
        ("C12 - C21", c[0][1] - c[1][0]),
    ] {
        assert!(v.abs() < 2e-3 * c[0][0], "{name} = {v:e}: {c:?}");
    }
}

/// b'. The hexagonal array shifted to have a fibre at the centre has the mirror
/// symmetries of the mirrored mesh: xy = 0 and C16 = C26 = 0 to round-off (measured
/// 4e-14 and 1e-14 relative at n = 200; band 1e-11), xx = yy to discretization accuracy
/// (measured 3.9e-4 relative, 4e-3 to Rayleigh at worst; bands 1e-3 and 7e-3; the
/// stiffness: C11 - C22 = -4.8e-5, C11 - C12 - 2 C66 = 6.3e-3 (2.7e-3 C11), band
/// 4e-3 C11). And the DEM-style tests in both directions equal the periodic values to
/// round-off, as on the paper's cell (measured 4e-12 relative; band 1e-9).
#[test]
fn centred_hexagonal_array_mirror_symmetry_and_dem_style_equals_periodic() {
    let cell = centred_hexagonal_cell();
    let config = config(200, Diagonal::Mirrored);
    let exact = rayleigh_conductivity(Lattice::Hexagonal, 0.5, 10.0)
        .unwrap()
        .conductivity();
    let k = tensor(&config, &cell, THERMAL, 10.0);
    println!("centred hexagonal: k = {k:?}");
    assert!(k[0][1].abs() < 1e-11 * k[0][0] && k[1][0].abs() < 1e-11 * k[0][0]);
    assert!((k[0][0] - k[1][1]).abs() < 1e-3 * k[0][0], "{k:?}");
    for v in [k[0][0], k[1][1]] {
        assert!((v / exact - 1.0).abs() < 7e-3, "{v} vs {exact}");
    }
    let dem = dem_style(&config, &cell, THERMAL, 10.0);
    for (key, periodic) in [("conductivity_x", k[0][0]), ("conductivity_y", k[1][1])] {
        let v = extra(&dem, key);
        assert!(
            (v - periodic).abs() < 1e-9 * periodic,
            "{key}: {v} vs {periodic}"
        );
    }
    assert_eq!(
        dem.get(Property::Conductivity),
        Some(extra(&dem, "conductivity_y"))
    );

    let case = case(&config, &cell, TENSION, 10.0);
    let eff = method(&config, true).solve(&case).unwrap();
    let raw: Vec<Vec<f64>> = eff.tensor.clone().unwrap();
    let c = case.normalized_tensor(&raw);
    println!("centred hexagonal stiffness / E_m = {c:?}");
    assert!(c[0][2].abs() < 1e-11 * c[0][0] && c[1][2].abs() < 1e-11 * c[0][0]);
    assert!((c[0][0] - c[1][1]).abs() < 4e-3 * c[0][0], "{c:?}");
    assert!(
        (c[0][0] - c[0][1] - 2.0 * c[2][2]).abs() < 4e-3 * c[0][0],
        "{c:?}"
    );
    let moduli = plane_stress_moduli([0, 1, 2].map(|i| [0, 1, 2].map(|j| raw[i][j]))).unwrap();
    let dem = dem_style(&config, &cell, TENSION, 10.0);
    let e_m = case.matrix.young;
    for (key, periodic) in [
        ("young_x", moduli.young_x / e_m),
        ("young_y", moduli.young_y / e_m),
    ] {
        let v = extra(&dem, key);
        assert!(
            (v - periodic).abs() < 1e-9 * periodic,
            "{key}: {v} vs {periodic}"
        );
    }
    let nu = dem.get(Property::Poisson).unwrap();
    assert!(
        (nu - moduli.poisson_xy).abs() < 1e-9,
        "{nu} vs {}",
        moduli.poisson_xy
    );
}

/// c. Shift invariance on a random cell (n = 100): a shift by whole elements permutes the
/// periodic system, same tensor to round-off (measured 2e-15 conductivity, 2.3e-14
/// stiffness, normalized; band 1e-11); a shift by a fraction of an element moves the
/// staircase interface, same tensor to discretization accuracy (measured 3.9e-3 and
/// 3.8e-3 at worst; band 1e-2).
#[test]
fn periodic_tensors_are_shift_invariant() {
    let geometry = random_geometry(1);
    let config = config(100, Diagonal::Uniform);
    let h = 1.0 / 100.0;
    let cell = cell_of(Microstructure::Random, geometry.clone());
    let whole = cell_of(Microstructure::Random, geometry.shifted(3.0 * h, 7.0 * h));
    let part = cell_of(Microstructure::Random, geometry.shifted(0.37 * h, 0.61 * h));
    for problem in [THERMAL, TENSION] {
        let t = tensor(&config, &cell, problem, 10.0);
        let by_whole = max_abs_diff(&t, &tensor(&config, &whole, problem, 10.0));
        let by_part = max_abs_diff(&t, &tensor(&config, &part, problem, 10.0));
        println!(
            "{}: shift by whole elements {by_whole:.2e}, by a fraction {by_part:.2e}",
            problem.name()
        );
        assert!(by_whole < 1e-11, "{}: {by_whole:e}", problem.name());
        assert!(by_part < 1e-2, "{}: {by_part:e}", problem.name());
    }
}

/// d. A 90-degree rotation of a random square cell swaps lambda_xx and lambda_yy and
/// flips the sign of lambda_xy. On the mirrored mesh, which the rotation maps onto itself,
/// to round-off (measured 1e-14; band 1e-11). On the uniform mesh the rotation turns the
/// diagonals, so only to discretization accuracy: measured 6.5e-3 on the diagonal
/// entries (band 1e-2), while lambda_xy of the cell and of its rotation do not cancel but
/// add up to 2.3e-2, twice the xy bias of the uniform diagonal's staircase; the mirror
/// x <-> y maps the uniform mesh onto itself and swaps xx and yy to round-off (measured
/// 1e-14; band 1e-11), and it swaps the DEM-style apparent values of the two directions,
/// conductivity and tension, to round-off too (measured 3e-13 relative; band 1e-10).
#[test]
fn rotation_swaps_the_principal_values() {
    let geometry = random_geometry(1);
    let cell = cell_of(Microstructure::Random, geometry.clone());
    let turned = cell_of(Microstructure::Random, rotated(&geometry));
    let mirrored = config(100, Diagonal::Mirrored);
    let (k, r) = (
        tensor(&mirrored, &cell, THERMAL, 10.0),
        tensor(&mirrored, &turned, THERMAL, 10.0),
    );
    println!("mirrored mesh: k = {k:?}, rotated {r:?}");
    assert!((k[0][0] - r[1][1]).abs() < 1e-11 && (k[1][1] - r[0][0]).abs() < 1e-11);
    assert!((k[0][1] + r[0][1]).abs() < 1e-11, "{k:?} {r:?}");
    assert!(
        k[0][1].abs() > 1e-3,
        "the test needs an off-diagonal term: {k:?}"
    );

    let uniform = config(100, Diagonal::Uniform);
    let (k, r) = (
        tensor(&uniform, &cell, THERMAL, 10.0),
        tensor(&uniform, &turned, THERMAL, 10.0),
    );
    println!("uniform mesh: k = {k:?}, rotated {r:?}");
    assert!((k[0][0] - r[1][1]).abs() < 1e-2 && (k[1][1] - r[0][0]).abs() < 1e-2);
    let flipped = cell_of(Microstructure::Random, transposed(&geometry));
    let t = tensor(&uniform, &flipped, THERMAL, 10.0);
    assert!((k[0][0] - t[1][1]).abs() < 1e-11 && (k[1][1] - t[0][0]).abs() < 1e-11);
    assert!((k[0][1] - t[0][1]).abs() < 1e-11, "{k:?} {t:?}");

    for (x_key, y_key, problem) in [
        ("conductivity_x", "conductivity_y", THERMAL),
        ("young_x", "young_y", TENSION),
    ] {
        let a = dem_style(&uniform, &cell, problem, 10.0);
        let b = dem_style(&uniform, &flipped, problem, 10.0);
        for (p, q) in [(x_key, y_key), (y_key, x_key)] {
            let (u, v) = (extra(&a, p), extra(&b, q));
            assert!((u - v).abs() < 1e-10 * u, "{p} {u} vs transposed {q} {v}");
        }
        if problem == TENSION {
            let (u, v) = (a.get(Property::Poisson).unwrap(), extra(&b, "poisson_yx"));
            assert!((u - v).abs() < 1e-10, "nu_xy {u} vs transposed nu_yx {v}");
        }
    }
}

/// e. The DEM-style boundary conditions (row FEM) and the periodic problem (row 2SFEM)
/// coincide for a mirror-symmetric cell (the paper's: tests/fem_exact.rs; the centred
/// hexagonal array: above) but not for a random cell, whose fibres cut the plate's edges
/// anywhere: measured at n = 100, c = 10, normalized, lambda_y(DEM) - lambda_yy =
/// 3.6e-2 and -1.8e-2, lambda_x(DEM) - lambda_xx = -1.0e-2 and 9.3e-2 (seeds 1 and 2),
/// against a solver tolerance of 1e-11; asserted above 1e-4.
#[test]
fn dem_style_and_periodic_differ_on_a_random_cell() {
    let config = config(100, Diagonal::Uniform);
    for seed in [1, 2] {
        let cell = cell_of(Microstructure::Random, random_geometry(seed));
        let k = tensor(&config, &cell, THERMAL, 10.0);
        let dem = dem_style(&config, &cell, THERMAL, 10.0);
        let (y, x) = (
            dem.get(Property::Conductivity).unwrap(),
            extra(&dem, "conductivity_x"),
        );
        println!(
            "seed {seed}: DEM-style lambda_y {y:.6} (periodic {:.6}, difference {:.3e}), \
             lambda_x {x:.6} (periodic {:.6}, difference {:.3e})",
            k[1][1],
            y - k[1][1],
            k[0][0],
            x - k[0][0]
        );
        assert!(
            (y - k[1][1]).abs() > 1e-4,
            "seed {seed}: {y} vs {}",
            k[1][1]
        );
        assert!(
            (x - k[0][0]).abs() > 1e-4,
            "seed {seed}: {x} vs {}",
            k[0][0]
        );
    }
}

/// f. Patch tests on rectangular meshes: linear fields reproduced to round-off on both
/// diagonals (measured 4e-15; band 1e-12), and a homogeneous hexagonal cell (contrast 1)
/// gives lambda_m, E_m, nu_m, G_m in every DEM-style test and direction and the
/// plane-stress stiffness from the periodic problem, to round-off (measured 3e-15;
/// band 1e-10).
#[test]
fn rectangular_mesh_patch_tests() {
    for diagonal in [Diagonal::Uniform, Diagonal::Mirrored] {
        let mesh = Mesh::rectangular(1.0, 1.7, 10, 18, diagonal).unwrap();
        assert_eq!(mesh.nodes.len(), 11 * 19);
        let area: f64 = mesh.phase_area(0);
        assert!((area - 1.7).abs() < 1e-12, "area {area}");
        let linear = |p: [f64; 2]| 3.0 + 2.0 * p[0] - 5.0 * p[1];
        let dofs = DofMap::build(mesh.nodes.len(), 1, |k, _| {
            if mesh.on_boundary(k) {
                Constraint::Fixed(linear(mesh.nodes[k]))
            } else {
                Constraint::Free
            }
        })
        .unwrap();
        let t = solve_dirichlet(&mesh, &Physics::Conduction(vec![7.0, 7.0]), &dofs, 1.0).unwrap();
        let err = mesh
            .nodes
            .iter()
            .zip(&t)
            .map(|(p, v)| (v - linear(*p)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{diagonal:?}: {err:e}");
    }
    let config = config(24, Diagonal::Uniform);
    let cell = hexagonal_cell();
    let matrix = config.matrix();
    for periodic in [false, true] {
        let m = method(&config, periodic);
        for problem in PROBLEMS.into_iter().filter(|p| m.supports(p)) {
            let case = case(&config, &cell, problem, 1.0);
            let eff = m.solve(&case).unwrap();
            for (p, v) in &eff.values {
                let expected = if *p == Property::Poisson {
                    matrix.poisson
                } else {
                    1.0
                };
                assert!(
                    (v - expected).abs() < 1e-10,
                    "{} {problem:?} {p:?}: {v}",
                    m.id()
                );
            }
            for (key, expected) in [
                ("conductivity_x", 1.0),
                ("conductivity_y", 1.0),
                ("young_x", 1.0),
                ("young_y", 1.0),
                ("poisson_yx", matrix.poisson),
            ] {
                if let Some(v) = eff.info.extra.get(key) {
                    assert!((v - expected).abs() < 1e-10, "{problem:?} {key}: {v}");
                }
            }
            if periodic {
                let t = eff.tensor.unwrap();
                let exact: Vec<Vec<f64>> = if problem == THERMAL {
                    vec![
                        vec![matrix.conductivity, 0.0],
                        vec![0.0, matrix.conductivity],
                    ]
                } else {
                    matrix
                        .plane_stress_stiffness()
                        .iter()
                        .map(|r| r.to_vec())
                        .collect()
                };
                let scale = exact[0][0];
                assert!(
                    max_abs_diff(&t, &exact) < 1e-10 * scale,
                    "{problem:?}: {t:?} vs {exact:?}"
                );
            }
        }
    }
}

/// Images: a phase image of n pixels along x is meshed as its pixels (the pixel count
/// along y, whatever the pixel shape), each triangle taking its pixel's label, so the
/// inclusion area is the image's to round-off; at another n the mesh follows the
/// n Ly / Lx rule and samples the image at the centroids. The fitted mesh refuses an
/// image.
#[test]
fn a_phase_image_is_meshed_as_its_pixels() {
    let hex = hexagonal(1.0, 0.5).unwrap();
    // Pixels of 1/60 by sqrt(3)/80: not square.
    let image = hex.pixelate(60, 80).unwrap();
    let cell = cell_of(
        Microstructure::File,
        PeriodicCell::with_image(hex.lx, hex.ly, image.clone()),
    );
    let mesh = Mesh::for_cell(&cell, 60, MeshKind::Structured, Diagonal::Uniform).unwrap();
    assert_eq!((mesh.nx, mesh.ny), (60, 80));
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [x, y] = mesh.centroid(tri);
        let (i, j) = ((x * 60.0) as usize, (y / hex.ly * 80.0) as usize);
        assert_eq!(
            mesh.phase[t],
            image.label(i, j),
            "triangle {t} in pixel ({i}, {j})"
        );
    }
    let fraction = mesh.phase_area(1) / (hex.lx * hex.ly);
    assert!((fraction - cell.fraction()).abs() < 1e-12, "{fraction}");
    assert_eq!(mesh_dimensions(&cell, 50, Diagonal::Uniform), (50, 87));
    let err = Mesh::for_cell(&cell, 60, MeshKind::Fitted, Diagonal::Uniform)
        .unwrap_err()
        .to_string();
    assert!(err.contains("phase image"), "{err}");
    // Both FE methods answer on the image.
    let config = config(60, Diagonal::Uniform);
    let k = tensor(&config, &cell, THERMAL, 10.0);
    assert!(k[0][0] > 1.0 && k[1][1] > 1.0, "{k:?}");
    let dem = dem_style(&config, &cell, THERMAL, 10.0);
    assert!(extra(&dem, "conductivity_x") > 1.0);
}

/// The `--mesh-n` that an error names.
fn suggested_mesh_n(message: &str) -> usize {
    let rest = &message[message.find("--mesh-n ").expect(message) + "--mesh-n ".len()..];
    rest.split_whitespace().next().unwrap().parse().unwrap()
}

/// g. A mesh too coarse for the fibres or for the narrowest gap is refused with an
/// invalid-input error naming the `--mesh-n` that would do, and that size is the
/// smallest that does (on the hexagonal cell, whose ny follows n, and on a random cell
/// with narrow gaps). The fitted mesh refuses fibres crossing the cell boundary.
#[test]
fn resolution_guard_names_the_mesh_size() {
    let hex = hexagonal_cell();
    let random_cell = cell_of(Microstructure::Random, random_geometry(1));
    for (cell, n, what) in [
        (&hex, 5, "fibre diameter"),
        (&random_cell, 20, "narrowest gap"),
    ] {
        let build = |n| Mesh::for_cell(cell, n, MeshKind::Structured, Diagonal::Uniform);
        let err = build(n).unwrap_err();
        let message = err.to_string();
        assert!(
            matches!(err, demhom::core::error::Error::InvalidInput(_)),
            "{message}"
        );
        assert!(message.contains(what), "{message}");
        let enough = suggested_mesh_n(&message);
        println!("{message}");
        assert!(build(enough).is_ok(), "{message}");
        assert!(build(enough - 1).is_err(), "{message}");
        // Through the method too.
        let config = config(n, Diagonal::Uniform);
        let err = method(&config, true)
            .solve(&case(&config, cell, THERMAL, 10.0))
            .unwrap_err()
            .to_string();
        assert!(err.contains("--mesh-n"), "{err}");
    }
    let err = Mesh::for_cell(&hex, 100, MeshKind::Fitted, Diagonal::Uniform)
        .unwrap_err()
        .to_string();
    assert!(err.contains("--mesh structured"), "{err}");
}
