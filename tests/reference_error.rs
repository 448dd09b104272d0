//! The estimated discretization error a method states for its values, carried by a suite
//! into `suite_values.csv` and `REPORT.md`: the periodic conforming P2 FE with the
//! refinement check against the exact square-array conductivity (the Richardson estimate
//! is close to the true error), the exact reference and a reference without an estimate
//! (empty columns, "exact" and "not estimated"), and an external method that states an
//! estimate through its diagnostics.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

fn demhom(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_demhom"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run demhom")
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

type Row = BTreeMap<String, String>;

/// The lines of `suite_values.csv` by column name.
fn values(dir: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(dir.join("suite_values.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &Row, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = '{}' in {row:?}", row[key]))
}

/// An external method answering the Maxwell-Garnett conductivity and stating a fixed
/// error estimate of 1e-3 in its diagnostics.
const STATING_SCRIPT: &str = r#"
import json, math, sys
r = json.load(sys.stdin)
g = r["cell"]["geometry"]
f = sum(math.pi * c["radius"] ** 2 for c in g["circles"]) / (g["lx"] * g["ly"])
c = float(r["contrast"])
v = (c + 1 + f * (c - 1)) / (c + 1 - f * (c - 1))
json.dump({"value": v, "diagnostics": {"error_estimate_conductivity": 1e-3}}, sys.stdout)
"#;

/// The square array at f = 0.5 twice: against the exact Rayleigh conductivity, and
/// against a structured P1 FE that states no error; the coarse conforming P2 FE (h = 0.1
/// of the side, 4 elements across the fibre radius, 671 unknowns) with the refinement
/// check on both.
fn suite(dir: &Path) -> std::path::PathBuf {
    let script = dir.join("stating.py");
    std::fs::write(&script, STATING_SCRIPT).unwrap();
    let body = format!(
        r#"
name = "reference-error"
contrasts = [0.1, 10, 100]
problems = ["thermal"]
reference = "rayleigh"

[[microstructures]]
id = "square-exact"
cell = {{ microstructure = "square-array", fraction = 0.5 }}

[[microstructures]]
id = "square-fe"
cell = {{ microstructure = "square-array", fraction = 0.5 }}
reference = "fem-p1"
methods = ["fem-p1", "fem-p2"]

[[methods]]
id = "rayleigh"

[[methods]]
id = "hashin"

[[methods]]
id = "stating"
command = ["python3", {script:?}]
problems = ["thermal"]

[[methods]]
id = "fem-p2"
method = "fem-periodic"
settings = {{ fem = {{ mesh = "conforming", element = "p2", mesh_size = 0.1, refine_check = true }} }}

[[methods]]
id = "fem-p1"
method = "fem-periodic"
settings = {{ fem = {{ mesh_n = 40 }} }}
"#
    );
    let path = dir.join("suite.toml");
    std::fs::write(&path, body).unwrap();
    path
}

/// On the square array the P2 FE's Richardson estimate (rate 4) is an honest measure of
/// its error: |FE(h) - exact| / estimate lies in [0.5, 2] at c = 0.1, 10 and 100 (measured
/// 1.01 ... 1.02: true errors 2.2e-5, 9.7e-5, 2.2e-4). The exact reference has an empty
/// estimate column and is reported `exact`; the structured P1 FE without the check is
/// `not estimated`; hashin states nothing; the external method's stated 1e-3 arrives as is.
#[test]
fn the_p2_estimate_tracks_the_exact_error_and_the_report_states_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = suite(dir.path());
    let out = dir.path().join("out");
    let run = demhom(&[
        "reproduce",
        "--suite",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run));
    let rows = values(&out);
    let on = |micro: &str, method: &str| -> Vec<&Row> {
        rows.iter()
            .filter(|r| r["microstructure"] == micro && r["method"] == method)
            .collect()
    };

    let fe = on("square-exact", "fem-p2");
    assert_eq!(fe.len(), 3, "{rows:?}");
    for r in &fe {
        assert_eq!(r["reference"], "rayleigh");
        assert_eq!(r["reference_accuracy"], "exact");
        assert_eq!(r["reference_error_estimate"], "", "{r:?}");
        let estimate = num(r, "error_estimate");
        assert!(estimate.is_finite() && estimate > 0.0, "{r:?}");
        let error = (num(r, "mean") - num(r, "reference_mean")).abs();
        let ratio = error / estimate;
        assert!(
            (0.5..=2.0).contains(&ratio),
            "c = {}: |FE - exact| = {error:.3e}, estimate {estimate:.3e}, ratio {ratio:.3}",
            r["contrast"]
        );
        // And the coarse mesh is already converged to 1e-4 relative.
        assert!(estimate < 1e-4 * num(r, "mean"), "{r:?}");
    }
    for r in on("square-exact", "rayleigh") {
        assert_eq!(
            r["error_estimate"], "",
            "the exact reference states no estimate"
        );
        assert_eq!(r["reference_accuracy"], "exact");
    }
    for r in on("square-exact", "hashin") {
        assert_eq!(r["error_estimate"], "", "{r:?}");
    }
    for r in on("square-exact", "stating") {
        assert_eq!(num(r, "error_estimate"), 1e-3, "{r:?}");
    }

    // A reference without an estimate: empty column, `not estimated`; the P2 FE keeps its
    // own estimate beside it.
    for r in on("square-fe", "fem-p1") {
        assert_eq!(r["error_estimate"], "");
        assert_eq!(r["reference_error_estimate"], "");
        assert_eq!(r["reference_accuracy"], "not estimated");
    }
    for r in on("square-fe", "fem-p2") {
        assert_eq!(r["reference_accuracy"], "not estimated");
        assert!(num(r, "error_estimate") > 0.0);
    }

    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        report.contains("## Reference values and their estimated error"),
        "{report}"
    );
    let section = report
        .split("## Reference values and their estimated error")
        .nth(1)
        .unwrap();
    let line = |micro: &str| {
        section
            .lines()
            .find(|l| l.starts_with(&format!("| {micro} |")))
            .unwrap_or_else(|| panic!("no line of {micro} in {section}"))
            .to_string()
    };
    assert!(line("square-exact").contains("exact"));
    assert!(line("square-fe").contains("not estimated"));
    assert!(report.contains("ref exact"));
    assert!(report.contains("ref not estimated"));
}
