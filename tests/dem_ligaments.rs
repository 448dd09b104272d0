//! The periodic DEM across a thin matrix ligament (the fact the `dem_ligaments` study
//! rests on): in the square array at f = 0.75 (ligament w = 0.023 L between the fibres)
//! with conducting fibres (c = 100), the conductivity error against the exact Rayleigh
//! value falls when the ligament holds more particle diameters, and the ligament of the
//! coarse packing is bridged by bonds from fibre to fibre that the finer one has fewer of.

use demhom::app::config::Config;
use demhom::core::case::{Case, Problem};
use demhom::core::method::Method;
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::dem::thermal::DemThermal;
use demhom::stages::packing::PackingBoundary;
use demhom::stages::tessellation::periodic_network;
use demhom::studies::dem_ligaments::{cell_of, neck, Geometry};

#[test]
fn the_conductivity_error_falls_as_the_ligament_holds_more_particles() {
    let config = Config::default();
    let cell = cell_of(Geometry::Square, 0.75, 1.0).unwrap();
    let exact = rayleigh_conductivity(Lattice::Square, 0.75, 100.0)
        .unwrap()
        .tensor[1][1];
    let context = demhom::core::context::RunContext::shared();
    let mut measured = Vec::new();
    for particles in [1000, 4000] {
        let mut packing = config.packing.clone();
        packing.particles = particles;
        packing.boundary = PackingBoundary::Periodic;
        let network = periodic_network(&context, &packing, [cell.lx(), cell.ly()]).unwrap();
        let neck = neck(Geometry::Square, &cell, &network.1).unwrap();
        let dem = DemThermal::new(
            config.dem_thermal.clone(),
            packing,
            &config.homogeneous_test,
        )
        .in_context(&context);
        let case = Case::single_inclusion(
            cell.clone(),
            config.matrix(),
            config.inclusion.poisson,
            100.0,
            Problem::Thermal,
        )
        .unwrap();
        let value = dem.solve(&case).unwrap().values[0].1;
        measured.push((neck, value / exact - 1.0));
    }
    let [(coarse, e_coarse), (fine, e_fine)] = [measured[0], measured[1]];
    // Measured (packing seed 1): w / d = 0.73 with 0.5 bridging bonds per ligament and an
    // error of -5.9e-3 at 1000 particles; w / d = 1.45, no bridging bond and -2.3e-3 at
    // 4000. w / d doubles with 4 times the particles (d ~ N^-1/2).
    let ratio = fine.width_in_diameters / coarse.width_in_diameters;
    assert!((ratio - 2.0).abs() < 0.1, "w / d ratio {ratio}");
    assert!(
        coarse.bridging > fine.bridging,
        "{coarse:?} against {fine:?}"
    );
    assert!(
        e_fine.abs() < 0.5 * e_coarse.abs(),
        "error {e_coarse:+.3e} at w / d = {:.2}, {e_fine:+.3e} at w / d = {:.2}",
        coarse.width_in_diameters,
        fine.width_in_diameters
    );
}
