//! The reproduction harness: outputs, resume, shards, band check, bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn demhom(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_demhom"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run demhom")
}

fn ok(args: &[&str]) -> String {
    let out = demhom(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn log(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&read(&dir.join("run_log.json"))).unwrap()
}

const FAST: &str = "hashin,perrins,mori-tanaka";

#[test]
fn quick_profile_writes_tables_figures_report_and_passes_its_bands() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--out", out]);
    for stem in ["table_conductivity", "table_young", "table_shear"] {
        let csv = read(&dir.path().join(format!("{stem}.csv")));
        let header = csv.lines().next().unwrap();
        assert_eq!(
            header.split(',').count(),
            14,
            "{stem}: method + 13 contrasts"
        );
        assert!(csv.lines().count() >= 2, "{stem} has rows");
        assert!(!csv.contains("NaN") && !csv.contains("inf"));
        let png = dir.path().join(format!("{stem}.png"));
        let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert!(img.width() > 100 && img.height() > 100);
    }
    image::open(dir.path().join("fig8_young.png")).expect("Fig. 8 decodes");
    let report = read(&dir.path().join("REPORT.md"));
    assert!(report.contains("table_conductivity.png") && report.contains("HM"));
    // Every value in its quick band.
    ok(&["check", "--against", "references", out]);
}

#[test]
fn a_value_outside_its_band_fails_the_check_and_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--methods", FAST, "--out", out]);
    let results = dir.path().join("results.csv");
    let text = read(&results);
    let pushed: String = text
        .lines()
        .map(|l| {
            if l.starts_with("hashin,HM,thermal,conductivity,10,") {
                "hashin,HM,thermal,conductivity,10,1.5".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(pushed, text);
    std::fs::write(&results, pushed + "\n").unwrap();
    let outcome = demhom(&["check", "--against", "references", out]);
    assert!(!outcome.status.success());
    let stdout = String::from_utf8_lossy(&outcome.stdout);
    assert!(
        stdout.contains("OUT  hashin conductivity c=10: 1.500000"),
        "check output: {stdout}"
    );
}

#[test]
fn resume_recomputes_only_missing_cases() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--methods", FAST, "--out", out]);
    let first = log(dir.path());
    let total = first["computed"].as_array().unwrap().len();
    assert_eq!(
        total,
        13 * 5,
        "hashin, perrins: 13 each; MT: 13 for each of 3 elastic problems"
    );
    let table = read(&dir.path().join("table_conductivity.csv"));
    let victim = "hashin__thermal__c10.json";
    std::fs::remove_file(dir.path().join("cases").join(victim)).unwrap();
    ok(&["reproduce", "--quick", "--methods", FAST, "--out", out]);
    let second = log(dir.path());
    assert_eq!(second["computed"], serde_json::json!([victim]));
    assert_eq!(second["reused"].as_array().unwrap().len(), total - 1);
    assert_eq!(read(&dir.path().join("table_conductivity.csv")), table);
    // A changed parameter changes the key: those cases are recomputed.
    let cfg = dir.path().join("c.toml");
    std::fs::write(&cfg, "[cell]\nfibre_radius = 0.008\n").unwrap();
    ok(&[
        "reproduce",
        "--quick",
        "--methods",
        "hashin",
        "--out",
        out,
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert_eq!(log(dir.path())["computed"].as_array().unwrap().len(), 13);
}

fn tables(dir: &Path) -> Vec<String> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            n.starts_with("table_") && n.ends_with(".csv") || n == "results.csv"
        })
        .collect();
    names.sort();
    names.iter().map(|p| read(p)).collect()
}

#[test]
fn shards_merge_to_the_unsharded_tables() {
    let root = tempfile::tempdir().unwrap();
    let whole = root.path().join("whole");
    ok(&[
        "reproduce",
        "--quick",
        "--methods",
        FAST,
        "--out",
        whole.to_str().unwrap(),
    ]);
    let mut parts = Vec::new();
    for k in 1..=3 {
        let d = root.path().join(format!("shard{k}"));
        ok(&[
            "reproduce",
            "--quick",
            "--methods",
            FAST,
            "--shard",
            &format!("{k}/3"),
            "--out",
            d.to_str().unwrap(),
        ]);
        parts.push(d.to_str().unwrap().to_string());
    }
    let merged = root.path().join("merged");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap()];
    args.extend(parts.iter().map(|s| s.as_str()));
    ok(&args);
    let (a, b) = (tables(&whole), tables(&merged));
    assert!(!a.is_empty());
    assert_eq!(a, b);
}

#[test]
fn runs_are_deterministic() {
    let root = tempfile::tempdir().unwrap();
    let (a, b) = (root.path().join("a"), root.path().join("b"));
    for d in [&a, &b] {
        ok(&[
            "reproduce",
            "--quick",
            "--methods",
            FAST,
            "--out",
            d.to_str().unwrap(),
        ]);
    }
    assert_eq!(tables(&a), tables(&b));
}

#[test]
fn bad_harness_input_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, needle) in [
        (
            vec!["reproduce", "--quick", "--methods", "nope", "--out", out],
            "unknown method 'nope'",
        ),
        (
            vec!["reproduce", "--quick", "--shard", "0/2", "--out", out],
            "1 <= K <= N",
        ),
        (
            vec!["reproduce", "--quick", "--shard", "3/2", "--out", out],
            "1 <= K <= N",
        ),
        (
            vec!["reproduce", "--quick", "--shard", "x", "--out", out],
            "K/N",
        ),
        (
            vec!["check", "--against", "/nonexistent-refs", out],
            "nonexistent",
        ),
    ] {
        let o = demhom(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} should fail");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

#[test]
fn a_killed_run_leaves_only_complete_records_and_the_next_run_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let args = [
        "reproduce",
        "--quick",
        "--methods",
        "fem,fem-periodic",
        "--out",
        out,
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_demhom"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let cases = dir.path().join("cases");
    let count = |cases: &Path| -> usize {
        std::fs::read_dir(cases)
            .map(|d| {
                d.flatten()
                    .filter(|e| {
                        let n = e.file_name().to_string_lossy().to_string();
                        n.ends_with(".json") && !n.starts_with('.')
                    })
                    .count()
            })
            .unwrap_or(0)
    };
    let start = std::time::Instant::now();
    while count(&cases) < 3 && start.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let finished = count(&cases);
    assert!(finished >= 3, "the run produced no records in time");
    for entry in std::fs::read_dir(&cases).unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if name.ends_with(".json") && !name.starts_with('.') {
            let text = read(&entry.path());
            serde_json::from_str::<demhom::harness::store::CaseRecord>(&text)
                .unwrap_or_else(|e| panic!("{name} is corrupt: {e}"));
        }
    }
    ok(&args);
    let log = log(dir.path());
    let computed = log["computed"].as_array().unwrap().len();
    let reused = log["reused"].as_array().unwrap().len();
    assert_eq!(reused, finished, "every record of the killed run is reused");
    assert!(
        computed > 0,
        "the killed run was interrupted before the end"
    );
    assert_eq!(count(&cases), computed + reused);
}
