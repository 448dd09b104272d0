//! The DEM thermal artifact writer on a small stand-in network (the real packing is slow):
//! every file is written, PNGs decode, the report carries both ETCs and the transient
//! errors. Run: `cargo test --release --test dem_thermal_artifacts`.

use demhom::app::config::Config;
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::studies::dem_thermal::artifacts_on;

#[test]
fn artifacts_are_written_and_report_both_etcs() {
    let config = Config::default();
    let network = tessellate(&synthetic_packing(16, config.cell.side, 0.3, 5).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let art = artifacts_on(&config.setup(), &network, dir.path(), true).unwrap();
    for name in [
        "transient_profiles.csv",
        "dem_transient_profiles.png",
        "dem_heat_flux.png",
        "dem_heat_flux_inclusion.png",
        "dem_thermal_homogeneous.vtk",
        "dem_thermal_inclusion.vtk",
    ] {
        let path = dir.path().join(name);
        assert!(art.files.contains(&path), "{name} not listed");
        assert!(
            std::fs::metadata(&path).unwrap().len() > 100,
            "{name} empty"
        );
        if name.ends_with(".png") {
            image::open(&path).unwrap();
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("transient_profiles.csv")).unwrap();
    // Header plus one row per particle and profile time.
    assert_eq!(csv.lines().count(), 1 + 3 * network.len());
    let vtk = std::fs::read_to_string(dir.path().join("dem_thermal_inclusion.vtk")).unwrap();
    assert!(vtk.contains("SCALARS temperature") && vtk.contains("VECTORS heat_flux_density"));
    for needle in [
        "wall faces",
        "held boundary particles",
        "ETC from eq. 12",
        "| 3 |",
        "| 150 |",
    ] {
        assert!(art.report.contains(needle), "report lacks '{needle}'");
    }
}
