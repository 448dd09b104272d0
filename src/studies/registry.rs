//! The list of the studies the report shows, in its order. It lives apart from the
//! studies' shared types so that a study's code fingerprint (`core::code`) reaches only
//! the study itself and what it imports, not the other studies.

use super::{
    dem_elastic, dem_ligaments, dem_periodic, dem_seeds, dem_thermal, fem, fft, packing,
    tessellation, Study,
};

/// Every study, in report order.
pub const STUDIES: [Study; 10] = [
    Study {
        name: "packing",
        settings: packing::settings,
        source: packing::SOURCE,
        reads: &[],
        run: packing::run,
    },
    Study {
        name: "tessellation",
        settings: tessellation::settings,
        source: tessellation::SOURCE,
        reads: &[],
        run: tessellation::run,
    },
    Study {
        name: "fem",
        settings: fem::settings,
        source: fem::SOURCE,
        reads: &["fem", "fem-periodic"],
        run: fem::run,
    },
    Study {
        name: "fft",
        settings: fft::settings,
        source: fft::SOURCE,
        reads: &[],
        run: fft::run,
    },
    Study {
        name: "dem_thermal",
        settings: dem_thermal::settings,
        source: dem_thermal::SOURCE,
        reads: &["dem"],
        run: dem_thermal::run,
    },
    Study {
        name: "dem_elastic",
        settings: dem_elastic::settings,
        source: dem_elastic::SOURCE,
        reads: &["dem"],
        run: dem_elastic::run,
    },
    Study {
        name: "dem_periodic",
        settings: dem_periodic::settings,
        source: dem_periodic::SOURCE,
        reads: &[],
        run: dem_periodic::run,
    },
    Study {
        name: "dem_walls",
        settings: dem_periodic::settings_walls,
        source: dem_periodic::SOURCE,
        reads: &[],
        run: dem_periodic::run_walls,
    },
    Study {
        name: "dem_seeds",
        settings: dem_seeds::settings,
        source: dem_seeds::SOURCE,
        reads: &[],
        run: dem_seeds::run,
    },
    Study {
        name: "dem_ligaments",
        settings: dem_ligaments::settings,
        source: dem_ligaments::SOURCE,
        reads: &[],
        run: dem_ligaments::run,
    },
];
