//! Determinism of the real pipeline: the DEM, FFT and FE methods of the quick profile,
//! run in two separate processes, one with one rayon thread and one with two, write
//! byte-identical results.csv and tables. (Two processes with different thread counts
//! cover both claims at the cost of two runs; if this fails, rerun with equal counts to
//! tell a thread-count dependence from run-to-run noise.)

use std::path::Path;
use std::process::Command;

fn run(out: &Path, threads: &str) {
    let o = Command::new(env!("CARGO_BIN_EXE_demhom"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RAYON_NUM_THREADS", threads)
        .args(["reproduce", "--quick", "--methods", "dem,fft,fem", "--out"])
        .arg(out)
        .output()
        .expect("run demhom");
    assert!(
        o.status.success(),
        "RAYON_NUM_THREADS={threads}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// results.csv and every table CSV of a run folder, sorted by name.
fn outputs(dir: &Path) -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let n = p.file_name()?.to_string_lossy().to_string();
            (n == "results.csv" || n.starts_with("table_") && n.ends_with(".csv"))
                .then(|| (n, std::fs::read_to_string(&p).unwrap()))
        })
        .collect();
    files.sort();
    files
}

#[test]
fn dem_fft_fem_quick_runs_are_byte_identical_across_processes_and_thread_counts() {
    let root = tempfile::tempdir().unwrap();
    let (one, two) = (root.path().join("t1"), root.path().join("t2"));
    run(&one, "1");
    run(&two, "2");
    let (a, b) = (outputs(&one), outputs(&two));
    let names: Vec<&str> = a.iter().map(|f| f.0.as_str()).collect();
    assert!(
        names.contains(&"results.csv") && names.contains(&"table_conductivity.csv"),
        "{names:?}"
    );
    // 3 + 3 + 3 + 2 elastic/thermal problems and 13 contrasts: DEM and FE answer all four
    // problems (6 values each per contrast), FFT three (4 values).
    let lines = a[names.iter().position(|n| *n == "results.csv").unwrap()]
        .1
        .lines()
        .count();
    assert_eq!(lines, 1 + 13 * (6 + 6 + 4), "header + every value");
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(
            x == y,
            "{name} differs between RAYON_NUM_THREADS=1 and =2:\n{}",
            x.lines()
                .zip(y.lines())
                .filter(|(p, q)| p != q)
                .take(5)
                .map(|(p, q)| format!("  1: {p}\n  2: {q}"))
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
    assert_eq!(a.len(), b.len());
}
