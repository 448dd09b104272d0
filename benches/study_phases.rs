//! Where the DEM studies spend their time: for one packing (particle count, seed,
//! boundary) of the run's cell, the packing, the tessellation, the lattice calibration
//! and the solves of the convergence studies' quantities (lambda, E, G at c = 0.01 and
//! 100), each timed alone on one thread. Plain table on stdout.
//!
//! Run: `cargo bench --bench study_phases -- [walls|periodic] N...` (default: both
//! boundaries, N = 1000 5000 20000). Timings on a shared machine: indicative.

use std::time::Instant;

use demhom::app::config::Config;
use demhom::core::case::{Problem, Property, TopEdge};
use demhom::core::context::RunContext;
use demhom::stages::packing::PackingBoundary;
use demhom::stages::tessellation::{packed_network, periodic_network};

fn main() {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let mut boundaries = Vec::new();
    let mut counts = Vec::new();
    for a in &args {
        match a.as_str() {
            "walls" => boundaries.push(PackingBoundary::Walls),
            "periodic" => boundaries.push(PackingBoundary::Periodic),
            n => counts.push(n.parse::<usize>().expect("a particle count")),
        }
    }
    if boundaries.is_empty() {
        boundaries = vec![PackingBoundary::Walls, PackingBoundary::Periodic];
    }
    if counts.is_empty() {
        counts = vec![1000, 5000, 20000];
    }
    let config = Config::default();
    let setup = config.setup().expect("setup");
    let tension = Problem::Tension {
        top: TopEdge::Plane,
    };
    println!(
        "{:>9} {:>7} {:>10} {:>12} {:>13} {:>13} {:>13} {:>10}",
        "boundary",
        "N",
        "packing_s",
        "tessellate_s",
        "calibration_s",
        "thermal_s",
        "elastic_s",
        "total_s"
    );
    for &boundary in &boundaries {
        for &n in &counts {
            let context = RunContext::shared();
            let mut packing = setup.packing.clone();
            packing.particles = n;
            packing.seed = 1;
            packing.boundary = boundary;
            let start = Instant::now();
            let pack_seconds = match boundary {
                PackingBoundary::Walls => {
                    let side = setup.cell.square_side("dem").expect("side");
                    packed_network(&context, &packing, side)
                        .expect("packing")
                        .0
                        .stats
                        .seconds
                }
                PackingBoundary::Periodic => {
                    periodic_network(&context, &packing, [setup.cell.lx(), setup.cell.ly()])
                        .expect("packing")
                        .0
                        .stats
                        .seconds
                }
            };
            let network_seconds = start.elapsed().as_secs_f64();
            let dem = demhom::studies::dem_pair::dem_methods(
                &setup,
                packing.clone(),
                setup.dem_elastic.clone(),
                &context,
            );
            // The calibration: the first elastic solve at c = 1 minus a second one.
            let homogeneous = setup.case(tension, 1.0).expect("case");
            let t = Instant::now();
            dem.value(&homogeneous, Property::Young)
                .expect("calibration");
            let first = t.elapsed().as_secs_f64();
            let t = Instant::now();
            dem.value(&homogeneous, Property::Young).expect("solve");
            let calibration = first - t.elapsed().as_secs_f64();
            let mut thermal = 0.0;
            let mut elastic = 0.0;
            for (problem, property) in [
                (Problem::Thermal, Property::Conductivity),
                (tension, Property::Young),
                (Problem::Shear, Property::Shear),
            ] {
                for c in [0.01, 100.0] {
                    let case = setup.case(problem, c).expect("case");
                    let t = Instant::now();
                    dem.value(&case, property).expect("solve");
                    let s = t.elapsed().as_secs_f64();
                    if problem == Problem::Thermal {
                        thermal += s;
                    } else {
                        elastic += s;
                    }
                }
            }
            println!(
                "{:>9} {:>7} {:>10.2} {:>12.2} {:>13.2} {:>13.2} {:>13.2} {:>10.2}",
                match boundary {
                    PackingBoundary::Walls => "walls",
                    PackingBoundary::Periodic => "periodic",
                },
                n,
                pack_seconds,
                network_seconds - pack_seconds,
                calibration,
                thermal,
                elastic,
                start.elapsed().as_secs_f64()
            );
        }
    }
}
