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
    // A table cell shows the record of results.csv (printed to 6 decimals).
    let results = read(&dir.path().join("results.csv"));
    let record: f64 = results
        .lines()
        .find(|l| l.starts_with("fem,FEM,thermal,conductivity,10,"))
        .and_then(|l| l.rsplit(',').next()?.parse().ok())
        .expect("the FEM conductivity at c = 10");
    let table = read(&dir.path().join("table_conductivity.csv"));
    let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "10").unwrap();
    let cell = table
        .lines()
        .find(|l| l.starts_with("FEM,"))
        .map(|l| l.split(',').nth(column).unwrap().to_string())
        .unwrap();
    assert_eq!(cell, format!("{record:.6}"));
    let report = read(&dir.path().join("REPORT.md"));
    assert!(report.contains("table_conductivity.png") && report.contains("HM"));
    // Every value in its quick band.
    ok(&["check", "--against", "references", out]);
    compare_with_snapshot(dir.path());
    // Today's code recomputes every stored record, case and study, to the last digit.
    let verified = ok(&["reproduce", "--quick", "--out", out, "--verify"]);
    assert!(
        verified.contains("verified 403 cases and 10 studies")
            && verified.contains(": 0 values differ"),
        "{verified}"
    );
}

/// The committed quick-profile snapshot: `results.csv` and every `table_*.csv`.
const SNAPSHOT: &str = "tests/snapshots/quick";

/// The snapshot's files (results.csv and table_*.csv) of `dir`, sorted by name.
fn snapshot_files(dir: &Path) -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let n = p.file_name()?.to_string_lossy().to_string();
            (n == "results.csv" || n.starts_with("table_") && n.ends_with(".csv"))
                .then(|| (n, read(&p)))
        })
        .collect();
    files.sort();
    files
}

/// A fresh quick run must reproduce the committed snapshot byte for byte. To accept a
/// deliberate change of the numbers, run `make snapshot` (this test with
/// DEMHOM_UPDATE_SNAPSHOT=1, which rewrites tests/snapshots/quick/) and commit the diff.
fn compare_with_snapshot(run: &Path) {
    let snapshot = Path::new(env!("CARGO_MANIFEST_DIR")).join(SNAPSHOT);
    let fresh = snapshot_files(run);
    if std::env::var_os("DEMHOM_UPDATE_SNAPSHOT").is_some() {
        let _ = std::fs::remove_dir_all(&snapshot);
        std::fs::create_dir_all(&snapshot).unwrap();
        for (name, text) in &fresh {
            std::fs::write(snapshot.join(name), text).unwrap();
        }
        return;
    }
    let committed = snapshot_files(&snapshot);
    let names = |v: &[(String, String)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&fresh),
        names(&committed),
        "the quick run writes other files than {SNAPSHOT}; if on purpose, run `make snapshot`"
    );
    for ((name, a), (_, b)) in fresh.iter().zip(&committed) {
        if a != b {
            let diff: Vec<String> = a
                .lines()
                .zip(b.lines())
                .filter(|(x, y)| x != y)
                .take(5)
                .map(|(x, y)| format!("  now:      {x}\n  snapshot: {y}"))
                .collect();
            panic!(
                "{name} differs from {SNAPSHOT}/{name}:\n{}\nIf the change is on purpose, run `make snapshot` (DEMHOM_UPDATE_SNAPSHOT=1 cargo test --release --test harness quick_profile) and commit tests/snapshots/quick/.",
                diff.join("\n")
            );
        }
    }
}

/// The verdict lines of a `demhom check` output (every line but the summary).
fn verdicts(stdout: &str) -> Vec<String> {
    stdout
        .lines()
        .filter(|l| !l.contains(" values checked against the "))
        .map(str::to_string)
        .collect()
}

#[test]
fn a_value_outside_its_band_fails_the_check_and_is_named() {
    // With `--methods` the plan holds only these methods: bands of the others are not
    // required, so the untouched run passes and the pushed value is the only verdict.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--methods", FAST, "--out", out]);
    ok(&["check", "--against", "references", out]);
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
    assert_eq!(outcome.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&outcome.stdout);
    // The HM band: the paper's printed value +- 0.0005 (references/bands/analytic.csv).
    let paper = demhom::harness::check::PaperTable::load(Path::new("references"))
        .unwrap()
        .value("HM", 10.0)
        .expect("the paper prints HM at c = 10");
    assert_eq!(
        verdicts(&stdout),
        [format!(
            "OUT  hashin conductivity c=10: 1.500000 not in [{:.6}, {:.6}] (references/bands/analytic.csv: paper Table 2 HM row, printed to 3 decimals)",
            paper - 0.0005,
            paper + 0.0005
        )],
        "check output: {stdout}"
    );
}

#[test]
fn a_failing_case_is_logged_the_run_goes_on_and_check_names_the_missing_values() {
    // One FFT iteration cannot meet the tolerance at c = 10 (the homogeneous c = 1 cell
    // is solved by the first iterate); the solver returns NotConverged, never a value.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[fft]\nmax_iterations = 1\n[sweep]\ncontrasts = [1.0, 10.0]\n",
    )
    .unwrap();
    let run = demhom(&[
        "reproduce",
        "--quick",
        "--methods",
        "fft,hashin",
        "--out",
        out,
        "--config",
        cfg.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let log = log(dir.path());
    let failed: Vec<String> = log["failed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f[0].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        failed,
        [
            "fft__shear__c10.json",
            "fft__tension-plane__c10.json",
            "fft__thermal__c10.json"
        ]
    );
    for f in log["failed"].as_array().unwrap() {
        assert!(f[1].as_str().unwrap().contains("did not converge"), "{f}");
    }
    // The other cases finished.
    let computed = log["computed"].as_array().unwrap();
    assert_eq!(
        computed.len(),
        2 + 3,
        "hashin at 2 contrasts, fft at c = 1 for 3 problems"
    );
    let check = demhom(&["check", "--against", "references", out]);
    assert_eq!(check.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&check.stdout);
    let v = verdicts(&stdout);
    for property in ["conductivity", "young", "poisson", "shear"] {
        let line = format!("MISSING  fft {property} c=10: planned, no value in results.csv");
        assert!(v.contains(&line), "{line} not in {stdout}");
    }
    assert!(
        v.iter()
            .all(|l| l.starts_with("MISSING  fft ") || l.starts_with("NOREF  fft ")),
        "only the failed values (and FFT bands whose FE centre was not planned): {stdout}"
    );
    let report = read(&dir.path().join("REPORT.md"));
    assert!(
        report.contains("fft__thermal__c10.json"),
        "REPORT lists the failed case"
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

/// Work is done once: a rerun with nothing changed computes no case and no study, and a
/// setting that only one study reads recomputes that study alone.
#[test]
fn a_rerun_computes_nothing_and_a_study_setting_recomputes_only_its_study() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--out", out]);
    let first = log(dir.path());
    assert!(!first["computed"].as_array().unwrap().is_empty());
    assert_eq!(first["studies_computed"].as_array().unwrap().len(), 10);
    let report = read(&dir.path().join("REPORT.md"));
    ok(&["reproduce", "--quick", "--out", out]);
    let second = log(dir.path());
    assert_eq!(second["computed"], serde_json::json!([]));
    assert_eq!(second["studies_computed"], serde_json::json!([]));
    assert_eq!(second["studies_reused"].as_array().unwrap().len(), 10);
    // Everything is re-rendered from the stored records: the same report, except the
    // column that says whether a study was computed or reused and the times of this
    // run's phases (cases, studies, figures).
    let this_run = |text: &str| -> String {
        text.lines()
            .filter(|l| {
                !["| cases |", "| studies |", "| figures |"]
                    .iter()
                    .any(|p| l.starts_with(p))
            })
            .map(|l| format!("{}\n", l.replace("| reused |", "| computed |")))
            .collect()
    };
    let rerun = read(&dir.path().join("REPORT.md"));
    assert_eq!(this_run(&rerun), this_run(&report));
    // Each configuration keeps the earlier changes and adds one.
    let mut text = String::new();
    for (section, study) in [
        (
            "[homogeneous_test]\nprofile_times = [3.0, 60.0]\n",
            "dem_thermal",
        ),
        ("[fem]\nvtk_mesh_n = 40\n", "fem"),
    ] {
        text.push_str(section);
        let cfg = dir.path().join("c.toml");
        std::fs::write(&cfg, &text).unwrap();
        ok(&[
            "reproduce",
            "--quick",
            "--out",
            out,
            "--config",
            cfg.to_str().unwrap(),
        ]);
        let changed = log(dir.path());
        assert_eq!(changed["computed"], serde_json::json!([]), "{section}");
        assert_eq!(
            changed["studies_computed"],
            serde_json::json!([study]),
            "{section}"
        );
    }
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
    ok(&["check", "--against", "references", merged.to_str().unwrap()]);

    // Two of the three shards are not the whole plan: refused, naming what is missing.
    let partial = root.path().join("partial");
    let args = [
        "merge",
        "--out",
        partial.to_str().unwrap(),
        parts[0].as_str(),
        parts[1].as_str(),
    ];
    let refused = demhom(&args);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Shard 3 holds the plan's cases 3, 6, 9, ...: the third is hashin at the third contrast.
    assert!(
        stderr.contains("planned case(s)") && stderr.contains("hashin__thermal__c0.05"),
        "{stderr}"
    );
    let mut allowed = args.to_vec();
    allowed.insert(1, "--allow-partial");
    ok(&allowed);
    let report = read(&partial.join("REPORT.md"));
    let top: Vec<&str> = report.lines().take(8).collect();
    assert!(
        top.iter()
            .any(|l| l.starts_with("**Partial run**") && l.contains("hashin__thermal__c0.05")),
        "{top:?}"
    );
    let check = demhom(&[
        "check",
        "--against",
        "references",
        partial.to_str().unwrap(),
    ]);
    assert_eq!(check.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&check.stdout)
        .contains("MISSING  hashin conductivity c=0.05: planned, no value in results.csv"));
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

/// Sets the `code` field of a stored JSON record to a fingerprint no code has.
fn stamp_stale(record: &Path) {
    let mut json: serde_json::Value = serde_json::from_str(&read(record)).unwrap();
    json["code"] = serde_json::json!("0000000000000000");
    std::fs::write(record, serde_json::to_string_pretty(&json).unwrap()).unwrap();
}

/// A stored record holds the fingerprint of the code that computed it. Records whose
/// fingerprint is not today's (here: the FFT's cases and the packing study, as after a
/// change to their code) are recomputed, and only those, with the reason "code changed".
/// `--verify` recomputes stored records: it passes on records the code computed and
/// names, with exit 1, a value edited by hand in a case record and in a study's data.
#[test]
fn records_are_tied_to_their_code_and_verify_names_every_changed_value() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    ok(&["reproduce", "--quick", "--out", out]);
    let cases = dir.path().join("cases");
    let mut fft_cases = Vec::new();
    for entry in std::fs::read_dir(&cases).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.starts_with("fft__") {
            stamp_stale(&cases.join(&name));
            fft_cases.push(name);
        }
    }
    fft_cases.sort();
    assert_eq!(fft_cases.len(), 39, "3 problems x 13 contrasts");
    stamp_stale(&dir.path().join("studies").join("packing.json"));

    ok(&["reproduce", "--quick", "--out", out]);
    let rerun = log(dir.path());
    let computed: Vec<String> = rerun["computed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(computed, fft_cases);
    for name in &fft_cases {
        assert_eq!(rerun["reasons"][name], "code changed", "{name}");
    }
    assert_eq!(rerun["studies_computed"], serde_json::json!(["packing"]));
    assert_eq!(rerun["study_reasons"]["packing"], "code changed");

    let verify = |extra: &[&str]| {
        let mut args = vec!["reproduce", "--quick", "--out", out, "--verify"];
        args.extend_from_slice(extra);
        demhom(&args)
    };
    let subset = ["--methods", "fft,hashin", "--studies", "packing"];
    let clean = verify(&subset);
    let stdout = String::from_utf8_lossy(&clean.stdout);
    assert!(clean.status.success(), "{stdout}");
    assert!(
        stdout.contains("verified 52 cases and 1 studies") && stdout.contains(": 0 values differ"),
        "{stdout}"
    );

    // One case value and one cell of a study's data file, edited by hand.
    let case = cases.join("fft__thermal__c10.json");
    let mut json: serde_json::Value = serde_json::from_str(&read(&case)).unwrap();
    let value = json["values"][0][1].as_f64().unwrap();
    json["values"][0][1] = serde_json::json!(value * 1.001);
    std::fs::write(&case, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    let packing = dir.path().join("packing.csv");
    let text = read(&packing);
    let header = text.lines().next().unwrap();
    let row = text.lines().nth(1).unwrap();
    let cells: Vec<&str> = row.split(',').collect();
    let column = header
        .split(',')
        .position(|h| h != "seconds" && !h.ends_with("_seconds"))
        .unwrap();
    let mut edited: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
    edited[column] = format!("{}9", cells[column]);
    std::fs::write(&packing, text.replacen(row, &edited.join(","), 1)).unwrap();

    let dirty = verify(&subset);
    let stdout = String::from_utf8_lossy(&dirty.stdout);
    assert_eq!(dirty.status.code(), Some(1), "{stdout}");
    let differs: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("differs:"))
        .collect();
    assert_eq!(differs.len(), 2, "{stdout}");
    assert!(
        differs[0].contains("fft__thermal__c10.json") && differs[0].contains("conductivity"),
        "{stdout}"
    );
    assert!(
        differs[1].contains("study packing") && differs[1].contains("packing.csv"),
        "{stdout}"
    );
    // A tolerance wider than the edit lets the case value pass.
    let tolerant = verify(&["--methods", "fft", "--tolerance", "0.01"]);
    assert!(
        tolerant.status.success(),
        "{}",
        String::from_utf8_lossy(&tolerant.stdout)
    );

    // An empty folder has nothing to verify: an error, not a pass.
    let empty = tempfile::tempdir().unwrap();
    let none = demhom(&[
        "reproduce",
        "--quick",
        "--out",
        empty.path().to_str().unwrap(),
        "--verify",
    ]);
    assert_eq!(
        none.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&none.stderr)
    );
}

/// The committed study records (`reports/studies/`) were computed by this commit's code:
/// each carries the fingerprint of its study's code today, so a fresh clone's main job
/// reuses no study that its own code would not compute (it recomputes the others).
#[test]
fn committed_study_records_carry_the_fingerprint_of_this_commits_code() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/studies");
    for study in demhom::studies::registry::STUDIES {
        let path = folder.join(format!("{}.json", study.name));
        let json: serde_json::Value = serde_json::from_str(&read(&path)).unwrap();
        let code = demhom::core::code::of(study.source).unwrap();
        assert_eq!(
            json["code"].as_str(),
            Some(code.as_str()),
            "{}: computed by other code; `make reproduce-tables` recomputes it",
            path.display()
        );
    }
}
