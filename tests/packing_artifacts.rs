//! The packing artifacts writer (quick profile): `packing.csv` with one row per packing.

use demhom::app::config::Config;

#[test]
fn artifacts_write_packing_csv() {
    let mut config = Config::default().quick();
    config.packing.particles = 300;
    let dir = tempfile::tempdir().unwrap();
    let art = demhom::studies::packing::artifacts(&config.setup(), dir.path(), true).unwrap();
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
    assert!(art.report.contains("| tolerance / mean radius |"));
}
