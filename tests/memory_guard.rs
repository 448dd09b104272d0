//! The memory guard through the binary: a case too large for the available memory (the
//! machine's, or `DEMHOM_MEMORY_LIMIT` bytes) is refused before it allocates, with one
//! error line naming its size and exit code 2, never an allocation abort.
//! Run: `cargo test --release --test memory_guard`.

use std::process::Command;

fn demhom(args: &[&str], limit: Option<&str>) -> std::process::Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_demhom"));
    command.args(args).env_remove("DEMHOM_MEMORY_LIMIT");
    if let Some(limit) = limit {
        command.env("DEMHOM_MEMORY_LIMIT", limit);
    }
    command.output().expect("run demhom")
}

/// Runs `args` with the machine's own memory limit and checks that it succeeds.
fn assert_runs(args: &[&str]) {
    let out = demhom(args, None);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs `args` and checks the refusal: exit code 2, no panic or abort, and `error:`
/// lines only (the per-case line of a one-contrast command, then the final one), the last
/// containing every needle.
fn assert_refused(args: &[&str], limit: Option<&str>, needles: &[&str]) {
    let out = demhom(args, limit);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("memory allocation"),
        "{args:?}: {stderr}"
    );
    let lines: Vec<&str> = stderr.trim().lines().collect();
    assert!(
        (1..=2).contains(&lines.len()),
        "{args:?}: short error expected: {stderr}"
    );
    assert!(
        lines.iter().all(|l| l.starts_with("error: ")),
        "{args:?}: {stderr}"
    );
    let last = lines[lines.len() - 1];
    for needle in needles {
        assert!(last.contains(needle), "{args:?}: no '{needle}' in {stderr}");
    }
}

#[test]
fn a_huge_fft_grid_is_refused() {
    // 10^10 pixels: terabytes for any scheme.
    assert_refused(
        &[
            "thermal",
            "--method",
            "fft",
            "--resolution",
            "100000",
            "--contrast",
            "10",
        ],
        None,
        &["100000^2 pixels", "needs about", "TiB", "--resolution"],
    );
    assert_refused(
        &[
            "elastic",
            "--method",
            "fft",
            "--resolution",
            "100000",
            "--contrast",
            "10",
        ],
        None,
        &["100000^2 pixels", "TiB"],
    );
}

#[test]
fn a_modest_fft_grid_is_refused_under_a_small_limit() {
    // 256^2 pixels hold more than 5 MB (the solver alone holds 96 bytes per pixel).
    assert_refused(
        &[
            "thermal",
            "--method",
            "fft",
            "--resolution",
            "256",
            "--contrast",
            "10",
        ],
        Some("1000000"),
        &["256^2 pixels", "needs about", "MiB", "available"],
    );
    // The same request under the machine's memory runs.
    assert_runs(&[
        "thermal",
        "--method",
        "fft",
        "--resolution",
        "64",
        "--contrast",
        "10",
    ]);
}

#[test]
fn a_huge_fe_mesh_is_refused() {
    assert_refused(
        &[
            "thermal",
            "--method",
            "fem",
            "--mesh-n",
            "1000000",
            "--contrast",
            "10",
        ],
        None,
        &["1000000"],
    );
    // The largest mesh the element encoding allows, under 1 GiB.
    assert_refused(
        &[
            "elastic",
            "--method",
            "fem",
            "--mesh-n",
            "5792",
            "--contrast",
            "10",
        ],
        Some("1073741824"),
        &["mesh n = 5792", "needs about", "GiB", "--mesh-n"],
    );
}

#[test]
fn a_modest_fe_mesh_is_refused_under_a_small_limit() {
    assert_refused(
        &[
            "thermal",
            "--method",
            "fem",
            "--mesh-n",
            "100",
            "--contrast",
            "10",
        ],
        Some("1000000"),
        &["mesh n = 100", "needs about", "--mesh-n"],
    );
    assert_runs(&[
        "thermal",
        "--method",
        "fem",
        "--mesh-n",
        "40",
        "--contrast",
        "10",
    ]);
}

#[test]
fn a_huge_packing_is_refused() {
    assert_refused(
        &["pack", "--particles", "10000000000"],
        None,
        &["10000000000 particles", "needs about", "--particles"],
    );
    assert_refused(
        &["pack", "--particles", "2000"],
        Some("1000000"),
        &["2000 particles", "needs about"],
    );
}

#[test]
fn a_malformed_limit_is_a_clear_error() {
    assert_refused(
        &[
            "thermal",
            "--method",
            "fft",
            "--resolution",
            "64",
            "--contrast",
            "10",
        ],
        Some("lots"),
        &["DEMHOM_MEMORY_LIMIT", "bytes"],
    );
}
