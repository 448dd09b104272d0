//! The binary: bad input gives one clear error line and a non-zero exit, never a panic;
//! json lines carry the documented keys.

use std::process::Command;

fn demhom(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_demhom"))
        .args(args)
        .output()
        .expect("run demhom")
}

fn assert_clean_error(args: &[&str], needle: &str) {
    let out = demhom(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert!(
        stderr.contains(needle),
        "{args:?}: expected '{needle}' in: {stderr}"
    );
    assert!(
        stderr.trim().lines().count() <= 3,
        "{args:?}: error should be short: {stderr}"
    );
}

#[test]
fn bad_contrasts_are_rejected() {
    for c in ["0", "-1", "NaN", "inf"] {
        assert_clean_error(
            &["thermal", "--method", "hashin", "--contrast", c],
            "contrast",
        );
    }
    assert_clean_error(
        &["elastic", "--method", "mori-tanaka", "--contrast", "0"],
        "contrast",
    );
}

#[test]
fn bad_fibre_is_rejected() {
    for r in ["0.0175", "0.02", "0", "-0.001"] {
        assert_clean_error(
            &["thermal", "--method", "hashin", "--radius", r],
            "fibre radius",
        );
    }
    assert_clean_error(
        &["thermal", "--method", "hashin", "--fraction", "0.9"],
        "fraction",
    );
}

#[test]
fn unknown_method_is_rejected() {
    assert_clean_error(&["thermal", "--method", "nope"], "unknown method 'nope'");
    assert_clean_error(&["thermal", "--method", "mori-tanaka"], "does not solve");
}

#[test]
fn malformed_config_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, needle) in [
        ("syntax.toml", "[cell\nside = 1", "malformed config"),
        ("typo.toml", "[cell]\nsyde = 1.0\n", "unknown field"),
        (
            "negative.toml",
            "[matrix]\nconductivity = -3.0\n",
            "conductivity",
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        assert_clean_error(
            &[
                "thermal",
                "--method",
                "hashin",
                "--config",
                path.to_str().unwrap(),
            ],
            needle,
        );
    }
    assert_clean_error(
        &[
            "thermal",
            "--method",
            "hashin",
            "--config",
            "/nonexistent.toml",
        ],
        "nonexistent",
    );
}

#[test]
fn default_config_round_trips() {
    let out = demhom(&["config", "--print-default"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let parsed = demhom::config::Config::from_toml(&text).expect("default config parses");
    assert_eq!(parsed, demhom::config::Config::default());
    assert!(text.contains("fibre_radius") && text.contains("contrasts"));
}

#[test]
fn json_lines_have_the_documented_keys() {
    let out = demhom(&[
        "elastic",
        "--method",
        "mori-tanaka",
        "--contrast",
        "10",
        "--format",
        "json",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "young and poisson");
    for l in &lines {
        for key in ["method", "property", "contrast", "value", "seconds"] {
            assert!(l.get(key).is_some(), "missing {key} in {l}");
        }
    }
    assert_eq!(lines[0]["property"], "young");
    assert_eq!(lines[1]["property"], "poisson");
    // Fraction option: a smaller fibre gives a smaller contrast effect.
    let small = demhom(&[
        "thermal",
        "--method",
        "hashin",
        "--contrast",
        "10",
        "--fraction",
        "0.05",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&small.stdout).unwrap();
    let expected = demhom::analytic::hashin_conductivity(10.0, 0.05);
    assert!((v["value"].as_f64().unwrap() - expected).abs() < 1e-12);
}

#[test]
fn every_subcommand_has_help() {
    for sub in [
        "thermal",
        "elastic",
        "methods",
        "config",
        "reproduce",
        "merge",
        "check",
    ] {
        let out = demhom(&[sub, "--help"]);
        assert!(out.status.success(), "{sub} --help");
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}
