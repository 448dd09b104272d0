//! The periodic DEM: conduction on the periodic Voronoi network and the periodic beam
//! lattice under a macroscopic gradient or strain. Exactness on the homogeneous network,
//! invariance under translation and transposition of the whole cell, symmetric positive
//! definite tensors, the limits, and agreement with the exact square array and the
//! periodic FE; the comments give what was measured.

use std::sync::Mutex;

use demhom::app::config::Config;
use demhom::app::registry::find;
use demhom::core::case::{Case, Cell, Domain, Effective, Problem, Property, TopEdge};
use demhom::core::statistics::Ensemble;
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice as Array};
use demhom::stages::dem::elastic::calibration::params;
use demhom::stages::dem::elastic::{periodic_stiffness, Lattice};
use demhom::stages::dem::thermal::{bond_phases, periodic_conductivity};
use demhom::stages::dem::InterfaceRule;
use demhom::stages::packing::{pack_periodic, PackingBoundary, PeriodicPacking};
use demhom::stages::tessellation::{tessellate_periodic, Network};

fn config(particles: usize, seed: u64) -> Config {
    let mut config = Config::default();
    config.packing.particles = particles;
    config.packing.seed = seed;
    config.packing.boundary = PackingBoundary::Periodic;
    config
}

fn packing(config: &Config) -> PeriodicPacking {
    let cell = config.cell().unwrap();
    pack_periodic(&config.packing, [cell.lx(), cell.ly()]).unwrap()
}

fn conductivity(network: &Network, case: &Case) -> [[f64; 2]; 2] {
    let phases = bond_phases(network, case.plane().unwrap());
    periodic_conductivity(network, &phases, case, InterfaceRule::MatrixBound)
        .unwrap()
        .tensor
}

fn stiffness(network: &Network, case: &Case, contrast: f64) -> [[f64; 3]; 3] {
    let mut p = params(0.5, 1e10, demhom::stages::dem::elastic::SectionRule::Radii);
    p.e_mu_inclusion = 1e10 * contrast;
    p.interface = InterfaceRule::MatrixBound;
    let lattice = Lattice::new(network, case.plane().unwrap(), &p).unwrap();
    let period = network.period.unwrap();
    periodic_stiffness(&lattice, period).unwrap().tensor
}

fn max_relative<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> f64 {
    let scale = (0..N).map(|k| a[k][k].abs()).fold(0.0, f64::max);
    (0..N * N)
        .map(|k| (a[k / N][k % N] - b[k / N][k % N]).abs())
        .fold(0.0, f64::max)
        / scale
}

/// Symmetric to round-off and positive definite (Cholesky-like leading minors).
fn assert_spd<const N: usize>(t: &[[f64; N]; N], what: &str) {
    for r in 0..N {
        for c in 0..N {
            let s = (t[r][c] - t[c][r]).abs() / t[r][r].abs().max(t[c][c].abs());
            assert!(s < 1e-12, "{what}: not symmetric {t:?}");
        }
    }
    let m = nalgebra::DMatrix::from_fn(N, N, |r, c| t[r][c]);
    assert!(
        m.cholesky().is_some(),
        "{what}: not positive definite {t:?}"
    );
}

/// On the homogeneous periodic network the fluctuations vanish and the conductivity is
/// lambda_m I to round-off (measured 3e-15): a periodic Voronoi tessellation has
/// sum_b s_b d_b n_b n_b = Lx Ly I.
#[test]
fn homogeneous_network_conducts_exactly_lambda_m() {
    let config = config(800, 3);
    let network = tessellate_periodic(&packing(&config)).unwrap();
    let case = config.case(Problem::Thermal, 1.0).unwrap();
    let k = conductivity(&network, &case);
    let lm = case.matrix.conductivity;
    let identity = [[lm, 0.0], [0.0, lm]];
    eprintln!("homogeneous: {:.1e}", max_relative(&k, &identity));
    assert!(max_relative(&k, &identity) < 1e-12, "{k:?}");
}

/// Translating the packing and the fibre together by a fraction of the period relabels
/// the bonds and changes their shifts but not the network: both tensors stay the same to
/// round-off (measured 1e-15 and 7e-11). Transposing the network and the cell swaps
/// xx and yy. All tensors are symmetric positive definite.
#[test]
fn translation_and_transposition_of_the_whole_cell() {
    let config = config(1000, 5);
    let p = packing(&config);
    let network = tessellate_periodic(&p).unwrap();
    let case = config.case(Problem::Thermal, 10.0).unwrap();
    let elastic = config.case(Problem::Shear, 10.0).unwrap();
    let [lx, ly] = p.lengths;
    let d = [0.31 * lx, 0.57 * ly];
    let mut moved = p.clone();
    for c in &mut moved.centres {
        c[0] = (c[0] + d[0]).rem_euclid(lx);
        c[1] = (c[1] + d[1]).rem_euclid(ly);
    }
    let moved_network = tessellate_periodic(&moved).unwrap();
    let shifted_cell = |case: &Case| {
        let mut c = case.clone();
        c.domain = Domain::Plane(Cell::new(
            case.plane().unwrap().microstructure,
            case.plane().unwrap().geometry.shifted(d[0], d[1]),
            case.plane().unwrap().thickness,
        ));
        c
    };
    let k = conductivity(&network, &case);
    let k_moved = conductivity(&moved_network, &shifted_cell(&case));
    assert!(max_relative(&k, &k_moved) < 1e-10, "{k:?} vs {k_moved:?}");
    let c = stiffness(&network, &elastic, 10.0);
    let c_moved = stiffness(&moved_network, &shifted_cell(&elastic), 10.0);
    eprintln!(
        "translation: conductivity {:.1e}, stiffness {:.1e}",
        max_relative(&k, &k_moved),
        max_relative(&c, &c_moved)
    );
    assert!(max_relative(&c, &c_moved) < 1e-9, "{c:?} vs {c_moved:?}");
    assert_spd(&k, "conductivity");
    assert_spd(&c, "stiffness");

    let transposed = network.transposed();
    let kt = conductivity(&transposed, &case.transposed().unwrap());
    assert!(((kt[0][0] - k[1][1]) / k[1][1]).abs() < 1e-12);
    assert!(((kt[1][1] - k[0][0]) / k[0][0]).abs() < 1e-12);
    let ct = stiffness(&transposed, &elastic.transposed().unwrap(), 10.0);
    assert!(((ct[0][0] - c[1][1]) / c[1][1]).abs() < 1e-10);
    assert!(((ct[2][2] - c[2][2]) / c[2][2]).abs() < 1e-10);
}

/// The answers of the registered `dem` method with a periodic packing.
fn sweep(config: &Config, problem: Problem, contrasts: &[f64]) -> Vec<Effective> {
    let cases: Vec<_> = contrasts
        .iter()
        .map(|&c| config.case(problem, c).unwrap())
        .collect();
    let out = Mutex::new(vec![None; cases.len()]);
    find(config, "dem", &problem)
        .unwrap()
        .solve_sweep(&cases, &|k, r| {
            out.lock().unwrap()[k] = Some(r.map_err(|e| e.to_string()));
        });
    out.into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.unwrap().unwrap())
        .collect()
}

/// The paper's cell as a square array, 2000 particles, one packing: the conductivity
/// within 0.5 % of the exact array value at c = 0, 0.01, 100 and inf (measured at most
/// 0.17 %), and the limits continuous: within 1e-5 of c = 1e-6 and 1e6.
#[test]
fn conductivity_against_the_exact_square_array_and_the_limits() {
    let config = config(2000, 1);
    let f = config.cell().unwrap().fraction();
    let contrasts = [0.0, 1e-6, 0.01, 100.0, 1e6, f64::INFINITY];
    let answers = sweep(&config, Problem::Thermal, &contrasts);
    let value = |k: usize| answers[k].get(Property::Conductivity).unwrap();
    for (k, &c) in contrasts.iter().enumerate() {
        let exact = rayleigh_conductivity(Array::Square, f, c).unwrap().tensor[0][0];
        let error = value(k) / exact - 1.0;
        eprintln!(
            "conductivity c = {c}: {:.6} vs exact {exact:.6} ({error:+.2e})",
            value(k)
        );
        assert!(
            error.abs() < 5e-3,
            "c = {c}: {} vs {exact} ({error:+.2e})",
            value(k)
        );
        let t = answers[k].tensor.as_ref().unwrap();
        assert!(
            t[0][1].abs() < 5e-3 * t[1][1],
            "c = {c}: off-diagonal {t:?}"
        );
    }
    assert!((value(0) - value(1)).abs() < 1e-5, "c = 0 vs 1e-6");
    assert!((value(5) - value(4)).abs() < 1e-5, "c = inf vs 1e6");
    assert!(answers[0].info.extra.contains_key("dropped_particles"));
    assert_eq!(answers[5].info.extra["conducting_bodies"], 1.0);
}

/// The periodic lattice, 2000 particles, against the periodic FE (fitted mesh n = 200)
/// at c = 0.01 and 100: E and G within 3 % (measured here at most 1.4 %;
/// on 5000 particles within 0.6 %). Pores and rigid fibres: continuous with
/// c = 1e-6 and 1e6 (within 1e-4).
#[test]
fn lattice_moduli_against_the_periodic_fe_and_the_limits() {
    let config = config(2000, 2);
    let mut fe = Config::default();
    fe.fem.mesh = demhom::stages::fem::mesh::MeshKind::Fitted;
    fe.fem.mesh_n = 200;
    let contrasts = [0.0, 1e-6, 0.01, 100.0, 1e6, f64::INFINITY];
    for (problem, property) in [
        (
            Problem::Tension {
                top: TopEdge::Plane,
            },
            Property::Young,
        ),
        (Problem::Shear, Property::Shear),
    ] {
        let answers = sweep(&config, problem, &contrasts);
        let value = |k: usize| answers[k].get(property).unwrap();
        for k in [2, 3] {
            let case = fe.case(problem, contrasts[k]).unwrap();
            let reference = find(&fe, "fem-periodic", &problem)
                .unwrap()
                .solve(&case)
                .unwrap()
                .get(property)
                .unwrap();
            let error = value(k) / reference - 1.0;
            eprintln!(
                "{property:?} c = {}: {:.5} vs FE {reference:.5} ({error:+.2e})",
                contrasts[k],
                value(k)
            );
            assert!(
                error.abs() < 3e-2,
                "{property:?} at c = {}: {} vs FE {reference} ({error:+.2e})",
                contrasts[k],
                value(k)
            );
        }
        assert!(
            (value(0) / value(1) - 1.0).abs() < 1e-4,
            "{property:?}: c = 0"
        );
        assert!(
            (value(5) / value(4) - 1.0).abs() < 1e-4,
            "{property:?}: c = inf"
        );
    }
}

/// A rigid or perfectly conducting phase that wraps around the torus (a laminate of
/// stripes along x, as a phase image) has no finite answer: a clear error.
#[test]
fn a_percolating_perfect_phase_is_refused() {
    let mut config = config(1000, 1);
    let cell = config.cell().unwrap();
    let n = 64;
    let labels: Vec<u8> = (0..n * n).map(|k| u8::from((k / n) % 32 < 12)).collect();
    let image = demhom::core::microstructure::PhaseImage {
        nx: n,
        ny: n,
        labels,
    };
    let geometry =
        demhom::core::microstructure::PeriodicCell::with_image(cell.lx(), cell.ly(), image);
    config.packing.particles = 1000;
    let p = packing(&config);
    let network = tessellate_periodic(&p).unwrap();
    let mut case = config.case(Problem::Thermal, f64::INFINITY).unwrap();
    case.domain = Domain::Plane(Cell::new(
        case.plane().unwrap().microstructure,
        geometry,
        case.plane().unwrap().thickness,
    ));
    let phases = bond_phases(&network, case.plane().unwrap());
    let err = periodic_conductivity(&network, &phases, &case, InterfaceRule::MatrixBound)
        .unwrap_err()
        .to_string();
    assert!(err.contains("wraps around"), "{err}");
}

/// The normalized tensor of the `dem` answer at one contrast.
fn dem_tensor(config: &Config, problem: Problem, contrast: f64) -> Vec<Vec<f64>> {
    let case = config.case(problem, contrast).unwrap();
    let answer = find(config, "dem", &problem).unwrap().solve(&case).unwrap();
    case.normalized_tensor(answer.tensor.as_ref().unwrap())
}

/// The ensemble over four packing seeds of `quantity` (of one seed's configuration).
fn over_seeds(quantity: impl Fn(u64) -> f64) -> Ensemble {
    let values: Vec<f64> = (1..=4).map(quantity).collect();
    Ensemble::of(&values).unwrap()
}

/// The paper's cell is mirror-symmetric, so conduction between walls (flux faces, the
/// DEM-style conditions) and in the periodic cell answer the same question: over four
/// packing seeds of 2000 particles the two means differ by less than the combined 95 %
/// half-width sqrt(h_walls^2 + h_periodic^2) (measured at c = 0.01: 0.67659 +- 0.00179
/// against 0.67572 +- 0.00376; at c = 100: 1.47619 +- 0.00014 against 1.47616 +-
/// 0.00011). The beam lattice does not share this: between walls its moduli carry the
/// wall boundary layer (G 6 % lower at c = 0.01), which the periodic cell removes.
#[test]
fn walls_and_periodic_conduction_agree_on_the_mirror_symmetric_cell() {
    for c in [0.01, 100.0] {
        let run = |boundary: PackingBoundary| {
            over_seeds(|seed| {
                let mut config = config(2000, seed);
                config.packing.boundary = boundary;
                let case = config.case(Problem::Thermal, c).unwrap();
                find(&config, "dem", &Problem::Thermal)
                    .unwrap()
                    .solve(&case)
                    .unwrap()
                    .get(Property::Conductivity)
                    .unwrap()
            })
        };
        let walls = run(PackingBoundary::Walls);
        let periodic = run(PackingBoundary::Periodic);
        let (hw, hp) = (walls.half_width.unwrap(), periodic.half_width.unwrap());
        eprintln!(
            "c = {c}: walls {:.5} +- {hw:.5}, periodic {:.5} +- {hp:.5}",
            walls.mean, periodic.mean
        );
        assert!(
            (walls.mean - periodic.mean).abs() < hw.hypot(hp),
            "c = {c}: walls {walls:?} periodic {periodic:?}"
        );
    }
}

/// The hexagonal array is isotropic in the plane: over four packing seeds of 1500
/// particles in its L x sqrt(3) L period (f = 0.3, c = 0.01 and 100), the mean of each
/// anisotropy measure lies within twice its 95 % half-width of zero. Conduction:
/// (k_xx - k_yy) / tr and k_xy / tr. Lattice (Voigt notation, engineering shear):
/// (C11 - C22) / C11, C16 / C11, C26 / C11 and (C66 - (C11 - C12) / 2) / C66. Measured:
/// every conduction measure below 2e-3 (c = 0.01) and 2e-4 (c = 100); the largest
/// lattice measure (C11 - C22) / C11 = 1.9e-2 +- 1.8e-2 at c = 0.01.
#[test]
fn the_periodic_dem_tensor_of_the_hexagonal_array_is_isotropic() {
    let hex = |seed: u64| {
        let mut config = config(1500, seed);
        config.cell.microstructure = demhom::core::microstructure::Microstructure::Hexagonal.into();
        config.cell.fraction = Some(0.3);
        config
    };
    for c in [0.01, 100.0] {
        let thermal: Vec<Vec<Vec<f64>>> = (1..=4)
            .map(|s| dem_tensor(&hex(s), Problem::Thermal, c))
            .collect();
        let elastic: Vec<Vec<Vec<f64>>> = (1..=4)
            .map(|s| dem_tensor(&hex(s), Problem::Shear, c))
            .collect();
        type Measure<'a> = Box<dyn Fn(usize) -> f64 + 'a>;
        let measures: [(&str, Measure); 6] = [
            (
                "(k_xx - k_yy) / tr",
                Box::new(|s| {
                    let k = &thermal[s];
                    (k[0][0] - k[1][1]) / (k[0][0] + k[1][1])
                }),
            ),
            (
                "k_xy / tr",
                Box::new(|s| {
                    let k = &thermal[s];
                    k[0][1] / (k[0][0] + k[1][1])
                }),
            ),
            (
                "(C11 - C22) / C11",
                Box::new(|s| (elastic[s][0][0] - elastic[s][1][1]) / elastic[s][0][0]),
            ),
            (
                "C16 / C11",
                Box::new(|s| elastic[s][0][2] / elastic[s][0][0]),
            ),
            (
                "C26 / C11",
                Box::new(|s| elastic[s][1][2] / elastic[s][0][0]),
            ),
            (
                "(C66 - (C11 - C12) / 2) / C66",
                Box::new(|s| {
                    let m = &elastic[s];
                    (m[2][2] - 0.5 * (m[0][0] - m[0][1])) / m[2][2]
                }),
            ),
        ];
        for (name, measure) in &measures {
            let e = over_seeds(|seed| measure(seed as usize - 1));
            let h = e.half_width.unwrap();
            eprintln!("c = {c}: {name} = {:+.2e} +- {h:.2e}", e.mean);
            assert!(e.mean.abs() < 2.0 * h, "c = {c}: {name} {e:?}");
        }
    }
}

/// The homogeneous periodic lattice, calibrated on itself, has the matrix's E and nu in
/// the isotropic reading of its compliance S = C^-1 (E = 2 / (S11 + S22), nu = -2 S12 /
/// (S11 + S22)), for the beam sections from the radii and from the Voronoi faces
/// (measured: E to 1e-15, nu to 7e-10; the band 1e-6 covers the calibration's inversion
/// tolerance).
#[test]
fn the_calibrated_periodic_lattice_has_the_matrix_moduli() {
    use demhom::stages::dem::elastic::SectionRule;
    for section in [SectionRule::Radii, SectionRule::Face] {
        let mut config = config(1500, 4);
        config.dem_elastic.section = section;
        let c = dem_tensor(&config, Problem::Shear, 1.0);
        let s = nalgebra::Matrix3::from_fn(|i, j| c[i][j])
            .try_inverse()
            .unwrap();
        let young = 2.0 / (s[(0, 0)] + s[(1, 1)]);
        let poisson = -2.0 * s[(0, 1)] / (s[(0, 0)] + s[(1, 1)]);
        let nu_m = config.matrix.poisson;
        eprintln!(
            "{section:?}: E / E_m - 1 = {:.1e}, nu - nu_m = {:.1e}",
            young - 1.0,
            poisson - nu_m
        );
        assert!((young - 1.0).abs() < 1e-6, "{section:?}: E {young}");
        assert!((poisson - nu_m).abs() < 1e-6, "{section:?}: nu {poisson}");
    }
}
