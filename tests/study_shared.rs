//! The studies' shared pieces: the FE reference they judge the DEM with, against the
//! exact array, and the DEM values of one packing solved as sweeps, against one solve per
//! case.

use std::path::Path;
use std::sync::Arc;

use demhom::app::config::Config;
use demhom::core::case::{Problem, Property, TopEdge};
use demhom::core::context::RunContext;
use demhom::stages::analytic::rayleigh::{rayleigh_conductivity, Lattice};
use demhom::stages::packing::PackingBoundary;
use demhom::studies::{Setup, StudyInput};

fn input<'a>(setup: &'a Setup, context: &'a Arc<RunContext>) -> StudyInput<'a> {
    StudyInput {
        setup,
        context,
        results: &[],
        quick: false,
        out: Path::new("."),
    }
}

/// The studies' FE reference of the paper's cell (a square array) meets the exact
/// Rayleigh conductivity within its stated error (times a safety factor of 10), and
/// that error is small against the DEM errors it judges (1e-4).
#[test]
fn fe_reference_meets_the_exact_conductivity_within_its_stated_error() {
    let setup = Config::default().setup().unwrap();
    let context = RunContext::shared();
    let input = input(&setup, &context);
    for c in [0.01, 100.0] {
        let case = setup.case(Problem::Thermal, c).unwrap();
        let r =
            demhom::studies::reference::fe_reference(&input, &case, Property::Conductivity, true)
                .unwrap();
        let exact = rayleigh_conductivity(Lattice::Square, setup.cell.fraction(), c)
            .unwrap()
            .tensor[1][1];
        let estimate = r
            .error_estimate
            .expect("the refinement check states an error");
        assert!(estimate < 1e-4 * exact, "c = {c}: estimate {estimate:e}");
        assert!(
            (r.value - exact).abs() <= 10.0 * estimate + 1e-12 * exact,
            "c = {c}: FE {} vs exact {exact} (stated error {estimate:e})",
            r.value
        );
    }
}

/// The DEM values solved as sweeps (shared calibration and symbolic factorization)
/// are the values of one solve per case, to round-off (1e-12 relative).
#[test]
fn dem_values_as_sweeps_match_single_solves() {
    let setup = Config::default().setup().unwrap();
    let context = RunContext::shared();
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    for boundary in [PackingBoundary::Walls, PackingBoundary::Periodic] {
        let mut packing = setup.packing.clone();
        packing.particles = 400;
        packing.boundary = boundary;
        let dem = demhom::studies::dem_pair::dem_methods(
            &setup,
            packing,
            setup.dem_elastic.clone(),
            &context,
        );
        let mut cases = Vec::new();
        let mut properties = Vec::new();
        for (problem, property) in [
            (Problem::Thermal, Property::Conductivity),
            (tension, Property::Young),
            (tension, Property::Poisson),
            (Problem::Shear, Property::Shear),
        ] {
            for c in [0.01, 10.0, 100.0] {
                cases.push(setup.case(problem, c).unwrap());
                properties.push(property);
            }
        }
        let swept = dem.values(&cases, &properties).unwrap();
        for ((case, &property), v) in cases.iter().zip(&properties).zip(swept) {
            let single = dem.value(case, property).unwrap();
            assert!(
                (v - single).abs() <= 1e-12 * single.abs(),
                "{boundary:?} {property:?} c = {}: sweep {v} vs single {single}",
                case.contrast
            );
        }
    }
}
