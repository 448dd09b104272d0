//! The binary: bad input gives one clear error line and a non-zero exit, never a panic;
//! json lines carry the documented keys.

use std::process::Command;

fn demhom(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_demhom"))
        .args(args)
        .output()
        .expect("run demhom")
}

/// The last stdout line of a successful run, as JSON (the run's stderr if it failed).
fn json_line(args: &[&str]) -> serde_json::Value {
    let out = demhom(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(stdout.trim().lines().last().unwrap_or_default()).unwrap()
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
    for c in ["-1", "NaN"] {
        assert_clean_error(
            &["thermal", "--method", "hashin", "--contrast", c],
            "contrast",
        );
    }
    // The limits are valid; a method (or setting) that cannot take one says which can.
    assert_clean_error(
        &["thermal", "--method", "fft", "--contrast", "0"],
        "contrast 0",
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
    let parsed = demhom::app::config::Config::from_toml(&text).expect("default config parses");
    assert_eq!(parsed, demhom::app::config::Config::default());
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
    let expected = demhom::stages::analytic::hashin_conductivity(10.0, 0.05);
    assert!((v["value"].as_f64().unwrap() - expected).abs() < 1e-12);
}

/// The `tensor` of a JSON line is normalized by the matrix: the FFT conductivity of the
/// homogeneous cell (c = 1) is the identity and the stiffness is the plane-stress
/// [[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]] / (1 - nu^2), to the solver tolerance.
#[test]
fn json_tensors_are_normalized_by_the_matrix() {
    let line = |args: &[&str]| -> serde_json::Value {
        let out = demhom(args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        serde_json::from_str(text.lines().next().unwrap()).unwrap()
    };
    let common = [
        "--method",
        "fft",
        "--contrast",
        "1",
        "--resolution",
        "32",
        "--format",
        "json",
    ];
    let thermal = line(&[&["thermal"][..], &common[..]].concat());
    let k: Vec<Vec<f64>> = serde_json::from_value(thermal["tensor"].clone()).unwrap();
    for (i, row) in k.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            let exact = if i == j { 1.0 } else { 0.0 };
            assert!((v - exact).abs() < 1e-9, "lambda[{i}][{j}] = {v}");
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("full.toml");
    std::fs::write(&config, "[fft]\nfull_tensor = true\n").unwrap();
    let config = config.display().to_string();
    let shear = line(
        &[
            &["--config", config.as_str(), "elastic", "--test", "shear"][..],
            &common[..],
        ]
        .concat(),
    );
    let c: Vec<Vec<f64>> = serde_json::from_value(shear["tensor"].clone()).unwrap();
    let nu: f64 = 0.3;
    let a = 1.0 / (1.0 - nu * nu);
    let exact = [
        [a, a * nu, 0.0],
        [a * nu, a, 0.0],
        [0.0, 0.0, 0.5 / (1.0 + nu)],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (c[i][j] - exact[i][j]).abs() < 1e-9,
                "C[{i}][{j}] = {}",
                c[i][j]
            );
        }
    }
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

#[test]
fn pack_prints_statistics_and_writes_the_packing() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p.csv");
    let out = demhom(&[
        "pack",
        "--particles",
        "300",
        "--seed",
        "4",
        "--format",
        "json",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "particles",
        "compacity",
        "coordination_contacts",
        "coordination_delaunay",
        "rattlers",
        "cv",
        "seconds",
    ] {
        assert!(line.get(key).is_some(), "missing {key} in {line}");
    }
    assert_eq!(line["particles"], 300);
    let z = line["coordination_delaunay"].as_f64().unwrap();
    assert!(
        z > line["coordination_contacts"].as_f64().unwrap() && z < 6.0,
        "Delaunay densifies: {z}"
    );
    let rows = std::fs::read_to_string(&file).unwrap().lines().count();
    assert_eq!(rows, 301, "header + one row per disk");
    assert_clean_error(&["pack", "--particles", "1"], "at least 2 particles");
    assert_clean_error(&["pack", "--cv", "-0.1"], "CV");
    assert_clean_error(
        &["pack", "--particles", "50", "--out", "/tmp/x.txt"],
        "must end in",
    );
}

#[test]
fn calibrate_hits_its_targets() {
    let dir = tempfile::tempdir().unwrap();
    let out = demhom(&[
        "calibrate",
        "--particles",
        "300",
        "--format",
        "json",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let young = line["young"].as_f64().unwrap();
    let poisson = line["poisson"].as_f64().unwrap();
    // The calibration scales E_mu by the exact linearity of the lattice (E_M to round-off)
    // and inverts nu_M(r_mu) by false position to |nu_M - nu| < 1e-9 (see
    // stages::dem::elastic::calibration).
    let m = demhom::app::config::Config::default().matrix();
    assert!((young / m.young - 1.0).abs() < 1e-9, "E_M = {young}");
    assert!((poisson - m.poisson).abs() < 2e-9, "nu_M = {poisson}");
    // A linear lattice: E_M / E_mu and nu_M do not depend on E_mu (round-off).
    assert!(line["linearity_error"].as_f64().unwrap() < 1e-10);
    assert!(line["poisson_spread_over_e_mu"].as_f64().unwrap() < 1e-10);
    assert!(dir.path().join("calibration.csv").exists());
    image::open(dir.path().join("fig6_calibration.png")).expect("Fig. 6 decodes");
}

/// `demhom microstructure`: a random cell is generated at exactly the requested fraction
/// (1e-12: the radius is computed from the fraction, so only rounding remains), written,
/// read back with the same fraction and fibre count, and drawn; impossible requests are
/// refused with exit 2.
#[test]
fn microstructure_generates_writes_reads_and_draws_a_cell() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("cell.json");
    let png = dir.path().join("cell.png");
    let line = |args: &[&str]| -> serde_json::Value {
        let out = demhom(args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let made = line(&[
        "microstructure",
        "random",
        "--fraction",
        "0.5",
        "--fibres",
        "20",
        "--min-gap",
        "0.05",
        "--geometry-seed",
        "3",
        "--out",
        json.to_str().unwrap(),
        "--figure",
        png.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let f = made["fraction"].as_f64().unwrap();
    assert!((f - 0.5).abs() < 1e-12, "fraction {f}");
    assert_eq!(made["fibres"], 20);
    let back = line(&["microstructure", json.to_str().unwrap(), "--format", "json"]);
    assert_eq!(back["fraction"], made["fraction"]);
    assert_eq!(back["fibres"], 20);
    let img = image::open(&png).unwrap();
    assert!(img.width() > 200 && img.height() > 200);
    assert_clean_error(
        &["microstructure", "square-array", "--fraction", "0.8"],
        "pi/4",
    );
    assert_clean_error(&["microstructure", "random"], "needs --fraction");
    assert_clean_error(
        &[
            "microstructure",
            dir.path().join("none.csv").to_str().unwrap(),
        ],
        "none.csv",
    );
    let code = demhom(&["microstructure", "square-array", "--fraction", "0.8"])
        .status
        .code();
    assert_eq!(code, Some(2));
}

/// A box on the command line: `--microstructure sc` gives a line with `dim: 3` and the
/// library's multipole value of the SC array (f = 0.3, c = 10) to round-off, and a
/// plane-only method exits non-zero naming the methods that take a box.
#[test]
fn the_command_line_poses_a_sphere_array() {
    let base = [
        "thermal",
        "--microstructure",
        "sc",
        "--fraction",
        "0.3",
        "--contrast",
        "10",
        "--format",
        "json",
    ];
    let line = json_line(&[&base[..], &["--method", "multipole"]].concat());
    assert_eq!(line["dim"], 3);
    let exact = demhom::stages::analytic::sphere_arrays::sphere_array_conductivity(
        demhom::core::box_cell::CubicLattice::Simple,
        0.3,
        10.0,
    )
    .unwrap()
    .conductivity;
    assert!(
        (line["value"].as_f64().unwrap() - exact).abs() < 1e-12,
        "{line}"
    );
    let out = demhom(&[&base[..], &["--method", "dem"]].concat());
    assert!(!out.status.success());
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(
        message.contains("3D") && message.contains("multipole"),
        "{message}"
    );
}

/// `--extrude` on the command line: the hexagonal cell extruded to Lz = 0.05 m is a box
/// (`dim: 3`) whose FFT conductivity is the plane cell's to
/// 1e-9 at the same in-plane resolution; the sphere models refuse it, and
/// `--extrude-length` alone is refused.
#[test]
fn the_command_line_extrudes_a_plane_cell() {
    let base = [
        "thermal",
        "--microstructure",
        "hexagonal",
        "--fraction",
        "0.5",
        "--contrast",
        "10",
        "--resolution",
        "16",
        "--pixels",
        "composite",
        "--scheme",
        "cg",
        "--format",
        "json",
    ];
    let value = |extra: &[&str]| -> serde_json::Value {
        let out = demhom(&[&base[..], extra].concat());
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap()
    };
    let plane = value(&["--method", "fft"]);
    let solid = value(&["--method", "fft", "--extrude", "--extrude-length", "0.05"]);
    assert_eq!(solid["dim"], 3);
    let (p, s) = (
        plane["value"].as_f64().unwrap(),
        solid["value"].as_f64().unwrap(),
    );
    assert!((p - s).abs() < 1e-9 * p, "plane {p} vs extruded {s}");
    let out = demhom(&[&base[..], &["--method", "hashin", "--extrude"]].concat());
    assert!(!out.status.success());
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(message.contains("aligned fibres"), "{message}");
    let out = demhom(&[&base[..], &["--method", "fft", "--extrude-length", "1"]].concat());
    assert!(!out.status.success());
}

/// `demhom microstructure bcc` writes the box as JSON (which reads back as a valid box of
/// the fraction asked for) and draws its mid-plane section; a .csv box is refused.
#[test]
fn microstructure_writes_and_draws_a_box() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("box.json");
    let png = dir.path().join("box.png");
    let out = demhom(&[
        "microstructure",
        "bcc",
        "--fraction",
        "0.4",
        "--out",
        json.to_str().unwrap(),
        "--figure",
        png.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim()).unwrap();
    assert_eq!(
        (line["dim"].clone(), line["spheres"].clone()),
        (3.into(), 2.into())
    );
    let read: demhom::core::box_cell::Cell3d =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    read.validate().unwrap();
    assert!((read.fraction() - 0.4).abs() < 1e-12);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    let csv = dir.path().join("box.csv");
    let refused = demhom(&[
        "microstructure",
        "sc",
        "--fraction",
        "0.3",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains(".json"));
}

/// `--microstructure short-fibres` poses a box of spherocylinders: `microstructure`
/// reports its fibre count and fraction, the FFT and the voxel elements solve it (their
/// transverse conductivities within 2 % of each other at 48^3, first-order voxel
/// elements against composite voxels: 1.0 % measured), the bounds of isotropic
/// composites refuse it by name, and a bad
/// orientation or aspect ratio is one clear error.
#[test]
fn the_command_line_poses_a_short_fibre_box() {
    let base = [
        "--microstructure",
        "short-fibres",
        "--fraction",
        "0.1",
        "--fibres",
        "8",
        "--aspect",
        "3",
        "--orientation",
        "planar",
    ];
    let line = json_line(&[&["microstructure"][..], &base[1..], &["--format", "json"]].concat());
    assert_eq!(line["fibres"], 8);
    assert!((line["fraction"].as_f64().unwrap() - 0.1).abs() < 1e-12);
    let mut values = Vec::new();
    for method in ["fft", "fem-voxel"] {
        let line = json_line(
            &[
                &[
                    "thermal",
                    "--method",
                    method,
                    "--resolution",
                    "48",
                    "--contrast",
                    "10",
                ][..],
                &base,
                &["--format", "json"],
            ]
            .concat(),
        );
        assert_eq!(line["dim"], 3);
        values.push(line["value"].as_f64().unwrap());
    }
    assert!(
        (values[0] - values[1]).abs() < 0.02 * values[0],
        "{values:?}"
    );
    assert_clean_error(
        &[
            &["thermal", "--method", "hs-upper", "--contrast", "10"][..],
            &base,
        ]
        .concat(),
        "short fibres",
    );
    let bad = demhom(&[
        "microstructure",
        "short-fibres",
        "--orientation",
        "diagonal",
    ]);
    let message = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && !message.contains("panicked"));
    assert!(message.contains("diagonal") && message.contains("aligned, planar, random"));
    assert_clean_error(
        &[
            "microstructure",
            "short-fibres",
            "--fraction",
            "0.1",
            "--aspect",
            "0.5",
        ],
        "aspect",
    );
}

/// `--fields DIR` writes, per contrast, the VTK file of the fields and a PNG map of each
/// field (plane cell and box alike); a method without fields says so and fails.
#[test]
fn fields_are_written_as_vtk_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (cell, resolution) in [("square-array", "32"), ("bcc", "16")] {
        let run = demhom(&[
            "elastic",
            "--test",
            "shear",
            "--method",
            "fft",
            "--microstructure",
            cell,
            "--resolution",
            resolution,
            "--fraction",
            "0.3",
            "--contrast",
            "5",
            "--fields",
            out,
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let vtk = std::fs::read(dir.path().join("fft_shear_c5.vtk")).unwrap();
        assert!(vtk.starts_with(b"# vtk DataFile Version 3.0"));
        for field in ["strain", "stress"] {
            let png = std::fs::read(dir.path().join(format!("fft_shear_c5_{field}.png"))).unwrap();
            assert!(png.starts_with(b"\x89PNG"));
        }
    }
    assert_clean_error(
        &[
            "thermal",
            "--method",
            "hashin",
            "--contrast",
            "5",
            "--fields",
            out,
        ],
        "gives no fields",
    );
}

/// A box written as a voxel image (`microstructure fcc --out box.vtk|.tif|.npy`) is the
/// box the FFT solves on centre voxels: the same tensor to 1e-12 (the VTK carries its
/// voxel size; the TIFF and npy take it from --pixel-size). A box that is not a whole
/// number of cubic voxels is refused.
#[test]
fn a_box_written_as_a_voxel_image_solves_as_the_box() {
    let dir = tempfile::tempdir().unwrap();
    let tensor = |microstructure: &[&str]| -> Vec<f64> {
        let mut args = vec!["thermal", "--method", "fft", "--resolution", "16"];
        args.extend_from_slice(&["--pixels", "centre", "--contrast", "10", "--format", "json"]);
        args.extend_from_slice(microstructure);
        let run = demhom(&args);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let line: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        line["tensor"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|row| row.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
            .collect()
    };
    let reference = tensor(&["--microstructure", "fcc", "--fraction", "0.4"]);
    let side = (0.035 / 16.0).to_string();
    for name in ["box.vtk", "box.tif", "box.npy"] {
        let path = dir.path().join(name);
        let path = path.to_str().unwrap();
        let write = demhom(&[
            "microstructure",
            "fcc",
            "--fraction",
            "0.4",
            "--out",
            path,
            "--voxels",
            "16",
        ]);
        assert!(
            write.status.success(),
            "{}",
            String::from_utf8_lossy(&write.stderr)
        );
        let got = tensor(&["--microstructure", path, "--pixel-size", &side]);
        for (a, b) in got.iter().zip(&reference) {
            assert!(
                (a - b).abs() < 1e-12,
                "{name}: {got:?} against {reference:?}"
            );
        }
    }
    let out = dir.path().join("hexagonal.npy");
    assert_clean_error(
        &[
            "microstructure",
            "hexagonal",
            "--fraction",
            "0.4",
            "--extrude",
            "--out",
            out.to_str().unwrap(),
            "--voxels",
            "16",
        ],
        "cubic voxels",
    );
}
