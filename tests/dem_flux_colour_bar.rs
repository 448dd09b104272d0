//! The colour bar of the DEM heat-flux figures shows the colour scale: the panel right of
//! the map holds many distinct saturated colours reaching both ends of the blue-white-red
//! scale. Run: `cargo test --release --test dem_flux_colour_bar`.

use std::collections::BTreeSet;

use demhom::app::config::Config;
use demhom::core::context::RunContext;
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::studies::dem_thermal::study_on;
use demhom::studies::StudyInput;

/// Width of the map panel of the figure; the colour bar panel lies right of it.
const MAP_PANEL: u32 = 760;
/// The ends of the colour scale (blue at the minimum, red at the maximum).
const LOW: [f64; 3] = [40.0, 70.0, 190.0];
const HIGH: [f64; 3] = [200.0, 40.0, 40.0];

fn distance(p: [u8; 3], q: [f64; 3]) -> f64 {
    (0..3)
        .map(|i| (f64::from(p[i]) - q[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn the_heat_flux_colour_bars_show_the_scale() {
    let config = Config::default();
    let network = tessellate(&synthetic_packing(16, config.cell.side, 0.3, 5).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let setup = config.setup().unwrap();
    let input = StudyInput {
        setup: &setup,
        context: &RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    };
    let output = study_on(&input, &network).unwrap();
    demhom::report::render::render_all(&output.figures, dir.path()).unwrap();
    for name in ["dem_heat_flux.png", "dem_heat_flux_inclusion.png"] {
        let img = image::open(dir.path().join(name)).unwrap().to_rgb8();
        assert!(img.width() > MAP_PANEL + 50, "{name}: no bar panel");
        let mut colours = BTreeSet::new();
        let (mut to_low, mut to_high) = (f64::INFINITY, f64::INFINITY);
        for (x, _, p) in img.enumerate_pixels() {
            if x < MAP_PANEL {
                continue;
            }
            let p = p.0;
            let spread = p.iter().max().unwrap() - p.iter().min().unwrap();
            // Text and axes are grey (anti-aliased black); the scale is coloured.
            if spread >= 20 {
                colours.insert(p);
            }
            to_low = to_low.min(distance(p, LOW));
            to_high = to_high.min(distance(p, HIGH));
        }
        assert!(
            colours.len() >= 20,
            "{name}: {} distinct colours in the bar",
            colours.len()
        );
        // Both end colours appear (within an RGB distance of 6 of 255).
        assert!(
            to_low <= 6.0,
            "{name}: bluest pixel {to_low:.1} from the scale's low end"
        );
        assert!(
            to_high <= 6.0,
            "{name}: reddest pixel {to_high:.1} from its high end"
        );
    }
}
