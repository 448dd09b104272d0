//! The DEM on cells other than the paper's: particle phases and cut bonds from the
//! geometry of every fibre, checked against the FE with the same (DEM-style) boundary
//! conditions on a random cell; the resolution guard; the square-plate restriction.

use demhom::app::config::Config;
use demhom::app::registry::find;
use demhom::core::case::{Problem, Property, TopEdge};
use demhom::core::microstructure::Microstructure;

/// The paper's configuration on a random cell of 10 fibres at f = 0.3 (gaps of at least
/// 0.2 radii), with 1000 particles and an FE mesh of n = 200.
fn random_config() -> Config {
    let mut config = Config::default();
    config.cell.microstructure = Microstructure::Random.into();
    config.cell.fraction = Some(0.3);
    config.cell.fibres = 10;
    config.cell.min_gap = 0.2;
    config.cell.geometry_seed = 1;
    config.packing.particles = 1000;
    config.fem.mesh_n = 200;
    config
}

fn value(config: &Config, method: &str, problem: Problem, property: Property) -> f64 {
    let case = config.case(problem, 10.0).unwrap();
    find(config, method, &problem)
        .unwrap()
        .solve(&case)
        .unwrap()
        .get(property)
        .unwrap()
}

/// DEM and FE agree on the random cell at c = 10 (measured: conductivity 1.3 %, Young
/// modulus 1.9 %, shear modulus 0.2 % apart, the DEM's 1000 particles being the coarser
/// model); the bands below leave a margin of about two.
#[test]
fn dem_agrees_with_fe_on_a_random_cell() {
    let config = random_config();
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    for (problem, property, band) in [
        (Problem::Thermal, Property::Conductivity, 0.04),
        (tension, Property::Young, 0.05),
        (Problem::Shear, Property::Shear, 0.04),
    ] {
        let dem = value(&config, "dem", problem, property);
        let fem = value(&config, "fem", problem, property);
        let rel = (dem - fem).abs() / fem;
        assert!(
            rel < band,
            "{}: dem {dem} fem {fem} differ by {rel:.4}",
            property.name()
        );
        // The fibres stiffen and conduct: well above the matrix at f = 0.3, c = 10.
        assert!(fem > 1.3, "{}: {fem}", property.name());
    }
}

/// On a cell without the paper's mirror symmetry the DEM also answers the other
/// direction (heat along x, tension along y) on the transposed network.
/// - Heat along x agrees with the FE's (measured 1.6 % at c = 10) and is exact for c = 1
///   (the linear field of the homogeneous plate, to round-off), which checks the
///   transposed walls and faces.
/// - The lattice is calibrated by tension along x only: with 1000 particles the
///   homogeneous lattice is 5.1 % stiffer along y (bound 8 %). Divided by that
///   homogeneous E_y, the DEM's E_y agrees with the FE's (measured 0.5 %, bound 3 %).
#[test]
fn dem_answers_both_directions_on_a_random_cell() {
    let config = random_config();
    let extra = |method: &str, problem: Problem, contrast: f64, key: &str| -> f64 {
        let case = config.case(problem, contrast).unwrap();
        find(&config, method, &problem)
            .unwrap()
            .solve(&case)
            .unwrap()
            .info
            .extra[key]
    };
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    let dem = extra("dem", Problem::Thermal, 10.0, "conductivity_x");
    let fem = extra("fem", Problem::Thermal, 10.0, "conductivity_x");
    assert!(
        (dem - fem).abs() < 0.04 * fem,
        "conductivity_x: dem {dem} fem {fem}"
    );
    let homogeneous = extra("dem", Problem::Thermal, 1.0, "conductivity_x");
    assert!((homogeneous - 1.0).abs() < 1e-10, "{homogeneous}");

    let lattice_y = extra("dem", tension, 1.0, "young_y");
    assert!(
        (lattice_y - 1.0).abs() < 0.08,
        "homogeneous E_y {lattice_y}"
    );
    let dem = extra("dem", tension, 10.0, "young_y") / lattice_y;
    let fem = extra("fem", tension, 10.0, "young_y");
    eprintln!("young_y: dem {dem} (homogeneous lattice {lattice_y}) fem {fem}");
    assert!(
        (dem - fem).abs() < 0.03 * fem,
        "young_y: dem {dem} fem {fem}"
    );
}

/// Too few particles across a fibre is refused with the remedy (3 particles in the paper
/// cell once returned a conductivity of 14.1 at c = 100).
#[test]
fn a_packing_too_coarse_for_the_fibres_is_refused() {
    let mut config = Config::default();
    config.packing.particles = 3;
    for (method, problem) in [("dem", Problem::Thermal), ("dem", Problem::Shear)] {
        let case = config.case(problem, 100.0).unwrap();
        let e = find(&config, method, &problem)
            .unwrap()
            .solve(&case)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("too coarse") && e.contains("--particles"),
            "{method}: {e}"
        );
    }
}

/// The DEM models a square plate between walls: a rectangular cell (the hexagonal
/// array's period) is refused with a message naming the periodic alternative.
#[test]
fn the_dem_refuses_a_rectangular_cell() {
    let mut config = Config::default();
    config.cell.microstructure = Microstructure::Hexagonal.into();
    config.cell.fraction = Some(0.4);
    config.packing.particles = 300;
    for problem in [Problem::Thermal, Problem::Shear] {
        let case = config.case(problem, 10.0).unwrap();
        let e = find(&config, "dem", &problem)
            .unwrap()
            .solve(&case)
            .unwrap_err()
            .to_string();
        assert!(e.contains("square plate") && e.contains("fft"), "{e}");
    }
}

/// Mirroring across x = y twice gives back the network and the cell exactly; once, it
/// swaps the walls and keeps every cell counter-clockwise with its area.
#[test]
fn transposing_twice_is_the_identity() {
    use demhom::stages::tessellation::{packed_network, Side, Wall};
    let mut packing = Config::default().packing;
    packing.particles = 300;
    let shared = packed_network(&Default::default(), &packing, 0.035).unwrap();
    let network = &shared.1;
    let once = network.transposed();
    assert_eq!(&once.transposed(), network);
    for (a, b) in network.cells.iter().zip(&once.cells) {
        let signed: f64 = (0..b.polygon.len())
            .map(|k| {
                let (p, q) = (b.polygon[k], b.polygon[(k + 1) % b.polygon.len()]);
                0.5 * (p[0] * q[1] - q[0] * p[1])
            })
            .sum();
        assert!(
            (signed - a.area).abs() < 1e-12 * a.area.max(1e-12),
            "{signed} {}",
            a.area
        );
        for (k, side) in b.sides.iter().enumerate() {
            // A side on a wall lies on the mirrored wall.
            if let Side::Wall(w) = side {
                let (p, q) = (b.polygon[k], b.polygon[(k + 1) % b.polygon.len()]);
                let on = |v: [f64; 2]| match w {
                    Wall::Left => v[0].abs() < 1e-12,
                    Wall::Bottom => v[1].abs() < 1e-12,
                    Wall::Right => (v[0] - 0.035).abs() < 1e-12,
                    Wall::Top => (v[1] - 0.035).abs() < 1e-12,
                };
                assert!(on(p) && on(q), "{w:?}: {p:?} {q:?}");
            }
        }
    }
    let cell = Config {
        cell: random_config().cell,
        ..Config::default()
    }
    .cell()
    .unwrap();
    assert_eq!(cell.transposed().transposed(), cell);
    let image = cell.geometry.pixelate(12, 7).unwrap();
    let pixels = demhom::core::microstructure::PeriodicCell::with_image(0.035, 0.02, image);
    assert_eq!(pixels.transposed().transposed(), pixels);
    assert_eq!(
        pixels.transposed().image().unwrap().label(3, 5),
        pixels.image().unwrap().label(5, 3)
    );
}
