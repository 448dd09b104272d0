//! The packing artifacts writer (quick profile): `packing.csv` with one row per packing.

use demhom::app::config::Config;

#[test]
fn artifacts_write_packing_csv() {
    let mut config = Config::default().quick();
    config.packing.particles = 300;
    let dir = tempfile::tempdir().unwrap();
    let setup = config.setup().unwrap();
    let art = demhom::studies::packing::run(&demhom::studies::StudyInput {
        setup: &setup,
        context: &demhom::core::context::RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    })
    .unwrap();
    assert_eq!(art.files.len(), 1);
    let text = std::fs::read_to_string(dir.path().join("packing.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    let header: Vec<&str> = lines[0].split(',').collect();
    let row: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(header.len(), row.len());
    let col = |name: &str| {
        let k = header.iter().position(|h| *h == name).unwrap();
        row[k].parse::<f64>().unwrap()
    };
    assert_eq!(col("particles"), 300.0);
    assert!(col("compacity") > 0.75 && col("compacity") < 0.9);
    // The row shows the packing the pipeline builds (same seed, same packing): its
    // compacity sum pi r^2 / L^2 and mean radius, to the printed digits.
    let packing = demhom::stages::packing::pack(&config.packing, config.cell.side).unwrap();
    assert_eq!(packing.centres.len(), 300);
    let area: f64 = packing
        .radii
        .iter()
        .map(|r| std::f64::consts::PI * r * r)
        .sum();
    let compacity = area / (config.cell.side * config.cell.side);
    assert!((col("compacity") - compacity).abs() < 1e-6, "{compacity}");
    let mean = packing.radii.iter().sum::<f64>() / 300.0;
    assert!((col("mean_radius_m") / mean - 1.0).abs() < 1e-6, "{mean}");
    assert!(art.markdown().contains("| tolerance / mean radius |"));
}
