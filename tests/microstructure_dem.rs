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
    config.cell.microstructure = Microstructure::Random;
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
    config.cell.microstructure = Microstructure::Hexagonal;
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
