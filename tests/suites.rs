//! Benchmark suites: the quick profiles of the bundled suites against their references,
//! resume, ensembles, external methods (a correct one and every failure mode), the
//! paper suite as the plain reproduction, and bad suite files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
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

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn manifest(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// One line of `suite_values.csv`, by column name.
type Row = BTreeMap<String, String>;

fn values(dir: &Path) -> Vec<Row> {
    let text = read(&dir.join("suite_values.csv"));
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

/// The base-settings rows of `method` on `micro` for `problem`.
fn base_rows<'a>(rows: &'a [Row], micro: &str, method: &str, problem: &str) -> Vec<&'a Row> {
    rows.iter()
        .filter(|r| {
            r["microstructure"] == micro
                && r["method"] == method
                && r["problem"] == problem
                && r["rung"] == "base"
        })
        .collect()
}

/// The 3D arrays suite in its quick profile: the FFT at 32 and 48 voxels within 3e-3
/// and 2e-3 of the exact multipole conductivity of the SC, BCC and FCC arrays at
/// f = 0.3 (composite voxels, O(h): measured at most 2.2e-3 at 32^3), the FFT shear
/// modulus within 1 % of the finer FFT's, every FFT value with its error estimate, the
/// 2D methods not planned on a box, and the run's bands pass.
#[test]
fn arrays3d_quick_profile_agrees_with_the_multipole_solution() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = demhom(&["reproduce", "--suite", "arrays3d", "--quick", "--out", out]);
    assert!(run.status.success(), "{}", text(&run));
    let rows = values(dir.path());
    for micro in ["sc-0.3", "bcc-0.3", "fcc-0.3"] {
        for (method, band) in [("fft", 3e-3), ("fft-fine", 2e-3)] {
            let thermal = base_rows(&rows, micro, method, "thermal");
            assert_eq!(thermal.len(), 1, "{micro} {method}");
            for r in thermal {
                assert_eq!(r["reference"], "multipole");
                let err = num(r, "rel_error");
                assert!(err.abs() < band, "{micro} {method}: {err}");
                let estimate = num(r, "error_estimate");
                assert!(estimate > 0.0 && estimate < band * num(r, "mean"), "{r:?}");
            }
        }
        // The voxel elements at 32 voxels: above the exact value (a conforming element),
        // within 3.2e-2 of it (measured at most 2.5e-2, FCC).
        let voxel = base_rows(&rows, micro, "fem-voxel", "thermal");
        assert_eq!(voxel.len(), 1, "{micro} fem-voxel");
        let err = num(voxel[0], "rel_error");
        assert!(err > 0.0 && err < 3.2e-2, "{micro} fem-voxel: {err}");
        let shear = base_rows(&rows, micro, "fft", "shear");
        assert_eq!(shear.len(), 1, "{micro} shear");
        assert_eq!(shear[0]["reference"], "fft-fine");
        assert!(num(shear[0], "rel_error").abs() < 1e-2, "{:?}", shear[0]);
        assert!(
            base_rows(&rows, micro, "hashin", "thermal").len() == 1
                && rows.iter().all(|r| !r["method"].starts_with("dem")
                    && !r["method"].starts_with("fem-p")
                    && r["method"] != "fem"),
            "the models are planned, the 2D methods are not"
        );
    }
    let report = read(&dir.path().join("REPORT.md"));
    assert!(report.contains("multipole"), "{report}");
}

/// The `spheres` suite's quick profile (two random boxes of 20 spheres at f = 0.2,
/// c = 10): the FFT at 32 voxels and the voxel elements at 32 within their quick bands of
/// the FFT at 48 (the reference, with its estimate), the conductivity between the
/// Hashin-Shtrikman bounds, and the box of each seed drawn.
#[test]
fn spheres_quick_profile_agrees_with_the_finer_fft_within_the_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = demhom(&["reproduce", "--suite", "spheres", "--quick", "--out", out]);
    assert!(run.status.success(), "{}", text(&run));
    let rows = values(dir.path());
    for (method, band) in [("fft", 6e-3), ("fem-voxel", 5e-2)] {
        let thermal = base_rows(&rows, "spheres-0.2", method, "thermal");
        assert_eq!(thermal.len(), 1, "{method}: one ensemble row");
        let r = thermal[0];
        assert_eq!(r["reference"], "fft-fine");
        assert_eq!(num(r, "n"), 2.0, "{r:?}");
        assert!(num(r, "rel_error").abs() < band, "{method}: {r:?}");
    }
    let mean = |method: &str| {
        num(
            base_rows(&rows, "spheres-0.2", method, "thermal")[0],
            "mean",
        )
    };
    assert!(mean("hs-lower") <= mean("fft") && mean("fft") <= mean("hs-upper"));
    assert!(dir.path().join("microstructure_spheres-0.2.png").exists());
}

#[test]
fn arrays_quick_profile_agrees_with_the_exact_array_conductivity() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = demhom(&["reproduce", "--suite", "arrays", "--quick", "--out", out]);
    let rows = values(dir.path());
    // Square arrays: FFT (N = 128, composite pixels) and the fitted periodic FE (n = 100)
    // within 2e-3 of the Rayleigh multipole conductivity (the quick bands of the suite),
    // and the FFT within 5e-3 of the FE moduli; Rayleigh is its own reference. The
    // Fourier FFT leaves out the limits c = 0 and inf, the FE takes them (measured at
    // most 8.8e-4 from Rayleigh, f = 0.7, c = 0), and so does the rotated FFT
    // (N = 128: within 1 %, measured at most 3.0e-3).
    for micro in ["square-0.3", "square-0.7"] {
        for (method, contrasts) in [("fft", 2), ("fem-periodic", 4), ("fft-rotated", 4)] {
            let thermal = base_rows(&rows, micro, method, "thermal");
            assert_eq!(thermal.len(), contrasts, "{micro} {method}: its contrasts");
            let band = if method == "fft-rotated" { 1e-2 } else { 2e-3 };
            for r in thermal {
                assert_eq!(r["reference"], "rayleigh");
                let err = num(r, "rel_error");
                assert!(
                    err.abs() < band,
                    "{micro} {method} c={}: {err}",
                    r["contrast"]
                );
            }
        }
        for problem in ["tension-plane", "shear"] {
            for r in base_rows(&rows, micro, "fft", problem) {
                assert_eq!(r["reference"], "fem-periodic");
                let err = num(r, "rel_error");
                assert!(err.abs() < 5e-3, "{micro} fft {problem}: {err}");
            }
        }
        // Perrins' formula against the exact solution: close at f = 0.3.
        if micro == "square-0.3" {
            for r in base_rows(&rows, micro, "perrins", "thermal") {
                assert!(num(r, "rel_error").abs() < 1e-4, "{r:?}");
            }
        }
    }
    // The hexagonal array (rectangular period, fibres crossing its boundary): perrins and
    // the fitted mesh are excluded; the FFT and the stepped-mesh FE within 2e-3 and 1e-2
    // of the Rayleigh conductivity (measured 3.2e-4 and 5.1e-3), the FFT moduli within
    // 2e-3 of the conforming P2 FE reference (h = 0.06 L with its refinement check;
    // measured 7.5e-4), which also answers the limits.
    let hex = "hex-0.5";
    assert!(base_rows(&rows, hex, "perrins", "thermal").is_empty());
    assert!(base_rows(&rows, hex, "fem-periodic", "thermal").is_empty());
    assert_eq!(base_rows(&rows, hex, "rayleigh", "thermal").len(), 4);
    // The stepped mesh at the limits: measured 6.0e-4 (c = 0) and 1.02e-2 (c = inf).
    for (method, band, contrasts) in [("fft", 2e-3, 2), ("fem-stepped", 1.5e-2, 4)] {
        let thermal = base_rows(&rows, hex, method, "thermal");
        assert_eq!(thermal.len(), contrasts, "{method}: its contrasts");
        for r in thermal {
            assert_eq!(r["reference"], "rayleigh");
            assert!(num(r, "rel_error").abs() < band, "{hex} {method}: {r:?}");
        }
    }
    for problem in ["tension-plane", "shear"] {
        assert_eq!(
            base_rows(&rows, hex, "fem-p2", problem).len(),
            // 4 contrasts, two properties (E, nu) in tension
            if problem == "shear" { 4 } else { 8 },
            "fem-p2 {problem}: every contrast, the limits included"
        );
        for r in base_rows(&rows, hex, "fft", problem) {
            assert_eq!(r["reference"], "fem-p2");
            assert!(
                num(r, "rel_error").abs() < 2e-3,
                "{hex} fft {problem}: {r:?}"
            );
        }
    }
    let check = read(&dir.path().join("suite_check.txt"));
    assert!(
        !check.contains("OUT ") && !check.contains("NOREF") && !check.contains("MISSING"),
        "{check}"
    );
    assert!(run.status.success(), "{}", text(&run));
    // Report: per-microstructure tables, the figures it links exist.
    let report = read(&dir.path().join("REPORT.md"));
    for link in [
        "microstructure_square-0.3.png",
        "microstructure_hex-0.5.png",
        "accuracy_cost.png",
    ] {
        assert!(report.contains(link), "REPORT.md links {link}");
        let img = image::open(dir.path().join(link)).expect("the figure decodes");
        assert!(img.width() > 200 && img.height() > 200);
    }
    assert!(report.contains("## Microstructure `square-0.7`"));
    // A contrast a method does not take carries its reason instead of `missing`: the
    // Hashin-Shtrikman bounds that are trivial (lower at c = 0, upper at c = inf; the
    // quick contrasts are 0, 0.1, 10, inf), the Fourier FFT at the limits.
    let row = |prefix: &str| {
        report
            .lines()
            .find(|l| l.starts_with(prefix))
            .unwrap_or_else(|| panic!("no row {prefix}"))
            .to_string()
    };
    let upper = row("| hs-upper (HS+) |");
    assert!(upper.trim_end().ends_with("trivial (inf) |"), "{upper}");
    let lower = row("| hs-lower (HS-) |");
    assert!(
        lower.starts_with("| hs-lower (HS-) | trivial (0) |"),
        "{lower}"
    );
    let fourier = row("| fft (FFT) |");
    assert!(
        fourier.starts_with("| fft (FFT) | not taken |"),
        "{fourier}"
    );
    assert!(
        !report.contains(" missing |"),
        "no planned value is missing"
    );
    // The ladder: FFT at N = 32, 64 on square-0.3, each rung its own run folder.
    for rung in [
        "square-0.3--fft-r1",
        "square-0.3--fft-r2",
        "square-0.3--fem-periodic-r1",
    ] {
        assert!(
            dir.path().join(rung).join("results.csv").is_file(),
            "{rung}"
        );
    }
    let cost = read(&dir.path().join("accuracy_cost.csv"));
    let fft_thermal: Vec<(f64, f64)> = cost
        .lines()
        .filter(|l| l.starts_with("fft,thermal,"))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[4].parse().unwrap(), f[5].parse().unwrap())
        })
        .collect();
    assert_eq!(fft_thermal.len(), 3, "base + 2 rungs: {cost}");
    // The error falls with the resolution: N = 32 > N = 64 > N = 128 (the base).
    assert!(
        fft_thermal[1].1 > fft_thermal[2].1 && fft_thermal[2].1 > fft_thermal[0].1,
        "{cost}"
    );
}

#[test]
fn random_quick_profile_gives_ensembles_within_its_bands_and_a_rerun_computes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = demhom(&["reproduce", "--suite", "random", "--quick", "--out", out]);
    assert!(run.status.success(), "{}", text(&run));
    let rows = values(dir.path());
    // DEM: 2 geometry seeds x 2 packing seeds; FFT: one value per geometry seed.
    let dem = base_rows(&rows, "random-0.3", "dem", "thermal");
    assert_eq!(dem.len(), 2);
    assert!(dem.iter().all(|r| r["n"] == "4"), "{dem:?}");
    assert!(base_rows(&rows, "random-0.3", "fft", "thermal")
        .iter()
        .all(|r| r["n"] == "2"));
    // The ensemble of DEM at c = 10 from the four instance folders' results.csv.
    let mut samples = Vec::new();
    for g in [1, 2] {
        for p in [1, 2] {
            let results = read(&dir.path().join(format!("random-0.3-g{g}-p{p}/results.csv")));
            let v: f64 = results
                .lines()
                .find(|l| l.starts_with("dem,DEM,thermal,conductivity,10,"))
                .and_then(|l| l.rsplit(',').next()?.parse().ok())
                .expect("the DEM conductivity at c = 10");
            samples.push(v);
        }
    }
    let n = samples.len() as f64;
    let mean = samples.iter().sum::<f64>() / n;
    let sd = (samples.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let row = dem.iter().find(|r| r["contrast"] == "10").unwrap();
    assert!((num(row, "mean") - mean).abs() < 1e-12 * mean);
    assert!((num(row, "sd") - sd).abs() < 1e-9 * sd.max(1e-12));
    // 95 % interval: t_{0.975, 3} = 3.182.
    let half = 3.182 * sd / n.sqrt();
    assert!((num(row, "ci95_high") - (mean + half)).abs() < 1e-9);
    assert!((num(row, "ci95_low") - (mean - half)).abs() < 1e-9);
    // The scatter over geometry seeds is physical: the two cells differ.
    assert!(sd > 0.0);
    let report = read(&dir.path().join("REPORT.md"));
    assert!(report.contains("(n=4)") && report.contains("microstructure_random-0.3.png"));

    // The reference, the P2 FE with its refinement check, states its error on every
    // value: finite, positive and below 2e-3 of the value at h = 0.02 (measured at most
    // 9.6e-4, shear at c = 0.1); every row compared with it carries the same number,
    // the FFT (no estimate of its own) an empty column.
    let reference = base_rows(&rows, "random-0.3", "fem-p2", "shear");
    assert_eq!(reference.len(), 2, "{rows:?}");
    for problem in ["thermal", "shear"] {
        for r in base_rows(&rows, "random-0.3", "fem-p2", problem) {
            let estimate = num(r, "error_estimate");
            assert!(
                estimate.is_finite() && estimate > 0.0 && estimate < 2e-3 * num(r, "mean"),
                "{r:?}"
            );
            assert_eq!(r["reference_error_estimate"], r["error_estimate"]);
            assert_eq!(r["reference_accuracy"], "estimated");
        }
        for r in base_rows(&rows, "random-0.3", "fft", problem) {
            assert_eq!(r["error_estimate"], "", "{r:?}");
            assert_eq!(r["reference"], "fem-p2");
            assert!(num(r, "reference_error_estimate") > 0.0, "{r:?}");
        }
    }
    assert!(report.contains("## Reference values and their estimated error"));
    assert!(
        report.contains("ref ± ") && report.contains(" est."),
        "{report}"
    );

    let again = demhom(&["reproduce", "--suite", "random", "--quick", "--out", out]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(
        String::from_utf8_lossy(&again.stdout).contains(" 0 cases computed"),
        "{}",
        text(&again)
    );
}

/// A suite file in `dir` with a square array and a random cell, hashin as reference and
/// `methods` (TOML) appended.
fn external_suite(dir: &Path, methods: &str, bands: &str) -> PathBuf {
    let path = dir.join("suite.toml");
    let body = format!(
        r#"
name = "external"
description = "external methods"
contrasts = [0.1, 10, 100]
problems = ["thermal"]
reference = "hashin"

[[microstructures]]
id = "square"
cell = {{ microstructure = "square-array", fraction = 0.4 }}

[[microstructures]]
id = "random"
cell = {{ microstructure = "random", fraction = 0.35, fibres = 6, min_gap = 0.1 }}
geometry_seeds = [3, 4]

[[methods]]
id = "hashin"
{methods}
{bands}
"#
    );
    std::fs::write(&path, body).unwrap();
    path
}

#[test]
fn an_external_maxwell_garnett_solver_matches_hashin() {
    let dir = tempfile::tempdir().unwrap();
    let script = manifest("examples/maxwell_garnett.py");
    let suite = external_suite(
        dir.path(),
        &format!(
            "[[methods]]\nid = \"maxwell-garnett\"\nrow = \"MG\"\ncommand = [\"python3\", {:?}]\nproblems = [\"thermal\"]\ntimeout = 30\n",
            script.to_str().unwrap()
        ),
        "[[bands]]\nmethod = \"maxwell-garnett\"\nrel_tol = 1e-12\nsource = \"the same formula\"\n",
    );
    let out = dir.path().join("out");
    let run = demhom(&[
        "reproduce",
        "--suite",
        suite.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run));
    let rows = values(&out);
    let mg: Vec<&Row> = rows
        .iter()
        .filter(|r| r["method"] == "maxwell-garnett")
        .collect();
    assert_eq!(mg.len(), 6, "2 microstructures x 3 contrasts");
    for r in mg {
        assert_eq!(r["reference"], "hashin");
        let (v, h) = (num(r, "mean"), num(r, "reference_mean"));
        assert!((v - h).abs() <= 1e-12 * h, "{r:?}");
    }
    // Every geometry seed's value too, from the instance folders.
    for g in [3, 4] {
        let results = read(&out.join(format!("random-g{g}/results.csv")));
        let value = |m: &str| -> f64 {
            results
                .lines()
                .find(|l| l.starts_with(m) && l.contains(",thermal,conductivity,100,"))
                .and_then(|l| l.rsplit(',').next()?.parse().ok())
                .unwrap_or_else(|| panic!("{m} at c = 100 in {results}"))
        };
        let (v, h) = (value("maxwell-garnett,MG,"), value("hashin,HM,"));
        assert!((v - h).abs() <= 1e-12 * h, "seed {g}: {v} against {h}");
    }
    let report = read(&out.join("REPORT.md"));
    assert!(report.contains("| maxwell-garnett (MG) |"), "{report}");
}

#[test]
fn a_faulty_external_solver_fails_exactly_its_cases_and_the_report_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let script = manifest("tests/fixtures/faulty_solver.py");
    let mut methods = String::new();
    for mode in ["exit", "sleep", "garbage", "empty", "negative"] {
        // Only the sleeping solver is meant to time out; the others get time to start
        // Python on a loaded machine.
        let timeout = if mode == "sleep" { 1 } else { 30 };
        methods.push_str(&format!(
            "[[methods]]\nid = \"faulty-{mode}\"\ncommand = [\"python3\", {:?}]\nproblems = [\"thermal\"]\ntimeout = {timeout}\nsettings = {{ mode = \"{mode}\" }}\n\n",
            script.to_str().unwrap()
        ));
    }
    let suite = external_suite(dir.path(), &methods, "");
    let out = dir.path().join("out");
    let run = demhom(&[
        "reproduce",
        "--suite",
        suite.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1), "{}", text(&run));
    let report = read(&out.join("REPORT.md"));
    let failed: Vec<&str> = report
        .lines()
        .skip_while(|l| !l.starts_with("## Failed cases"))
        .filter(|l| l.starts_with("- `"))
        .collect();
    // 5 methods x 3 contrasts x 3 instances (square, two random seeds).
    assert_eq!(failed.len(), 45, "{}", failed.join("\n"));
    let expect = [
        ("faulty-exit", "exited with"),
        ("faulty-sleep", "timed out after 1 s"),
        ("faulty-garbage", "is not one JSON object"),
        ("faulty-empty", "has no `value`"),
        ("faulty-negative", "is not a finite number >= 0"),
    ];
    for (id, message) in expect {
        let mine: Vec<&&str> = failed
            .iter()
            .filter(|l| l.contains(&format!("/{id}__")))
            .collect();
        assert_eq!(mine.len(), 9, "{id}");
        for l in mine {
            assert!(
                l.contains(&format!("external method `{id}`")) && l.contains(message),
                "{id}: {l}"
            );
        }
    }
    // The reference's cases ran.
    let rows = values(&out);
    assert_eq!(rows.iter().filter(|r| r["method"] == "hashin").count(), 6);
    assert!(rows.iter().all(|r| r["method"] == "hashin"));
}

#[test]
fn the_paper_suite_is_the_plain_reproduction() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let args = |out: &Path, suite: bool| {
        let mut v = vec![
            "reproduce",
            "--quick",
            "--methods",
            "hashin,perrins,rayleigh",
        ];
        if suite {
            v.extend(["--suite", "paper"]);
        }
        let out = out.to_str().unwrap().to_string();
        (v, out)
    };
    for (out, suite) in [(&a, false), (&b, true)] {
        let (mut v, o) = args(out, suite);
        v.extend(["--out", &o]);
        let run = demhom(&v);
        assert!(run.status.success(), "{}", text(&run));
    }
    for file in ["results.csv", "table_conductivity.csv", "run.json"] {
        assert_eq!(read(&a.join(file)), read(&b.join(file)), "{file}");
    }
    let listed = demhom(&["suites"]);
    let listed = String::from_utf8_lossy(&listed.stdout).to_string();
    for name in ["paper", "arrays", "random", "arrays3d", "spheres"] {
        assert!(listed.lines().any(|l| l.starts_with(name)), "{listed}");
    }
    let listed = demhom(&["reproduce", "--list-suites"]);
    assert!(String::from_utf8_lossy(&listed.stdout).contains("arrays"));
}

#[test]
fn bad_suite_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let base = r#"
name = "bad"
contrasts = [10]
[[microstructures]]
id = "square"
cell = { microstructure = "square-array", fraction = 0.3 }
"#;
    let cases = [
        (
            format!("{base}reference = \"hashin\"\ncolour = 3\n[[methods]]\nid = \"hashin\"\n"),
            "unknown field `colour`",
        ),
        (
            format!("{base}reference = \"hashin\"\n[[methods]]\nid = \"hashin\"\n[[methods]]\nid = \"fourier\"\n"),
            "unknown method id `fourier`",
        ),
        (
            format!("{base}[[methods]]\nid = \"hashin\"\n"),
            "microstructure `square` has no reference",
        ),
        (
            format!("{base}reference = \"hashin\"\n[[methods]]\nid = \"hashin\"\n[[methods]]\nid = \"mori-tanaka\"\n"),
            "the reference `hashin` of microstructure `square` does not answer the tension-plane problem",
        ),
        (
            format!("{base}reference = \"perrins\"\n[[methods]]\nid = \"hashin\"\nproblems = [\"thermal\"]\n"),
            "the reference `perrins` of microstructure `square` is not among its methods",
        ),
        (
            format!("{base}reference = \"fft\"\n[[methods]]\nid = \"fft\"\nsettings = {{ fft = {{ resolushun = 64 }} }}\n"),
            "unknown field `resolushun`",
        ),
        (
            format!("{base}reference = \"fft\"\n[[methods]]\nid = \"fft\"\nsettings = {{ cell = {{ side = 1.0 }} }}\n"),
            "settings key `cell` is not a method's configuration section",
        ),
        (
            format!("{base}reference = \"hashin\"\n[[methods]]\nid = \"hashin\"\n[[bands]]\nmethod = \"perrins\"\nrel_tol = 0.1\n"),
            "a band names method `perrins`, which the suite does not list",
        ),
    ];
    for (k, (body, message)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{k}.toml"));
        std::fs::write(&path, body).unwrap();
        let out = dir.path().join(format!("out{k}"));
        let run = demhom(&[
            "reproduce",
            "--suite",
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(2), "{body}: {}", text(&run));
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            err.starts_with("error: ") && err.contains(message),
            "{message}: {err}"
        );
    }
    let run = demhom(&["reproduce", "--suite", "no-such-suite", "--out", "/tmp/x"]);
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("neither a bundled suite"));
}

#[test]
fn suite_shards_split_the_whole_case_list_and_then_compute_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (sharded, whole) = (dir.path().join("sharded"), dir.path().join("whole"));
    let mut computed = 0;
    for shard in ["1/2", "2/2"] {
        let run = demhom(&[
            "reproduce",
            "--suite",
            "arrays",
            "--quick",
            "--shard",
            shard,
            "--out",
            sharded.to_str().unwrap(),
        ]);
        let out = String::from_utf8_lossy(&run.stdout).to_string();
        let n: usize = out
            .split(" cases computed")
            .next()
            .and_then(|s| s.rsplit(' ').next()?.parse().ok())
            .unwrap_or_else(|| panic!("{}", text(&run)));
        assert!(n > 0, "each shard computes part of the suite: {out}");
        computed += n;
        assert!(
            !sharded.join("REPORT.md").exists(),
            "a shard writes no report"
        );
    }
    let after = demhom(&[
        "reproduce",
        "--suite",
        "arrays",
        "--quick",
        "--out",
        sharded.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&after.stdout).contains(" 0 cases computed"),
        "{}",
        text(&after)
    );
    let direct = demhom(&[
        "reproduce",
        "--suite",
        "arrays",
        "--quick",
        "--out",
        whole.to_str().unwrap(),
    ]);
    let out = String::from_utf8_lossy(&direct.stdout).to_string();
    assert!(
        out.contains(&format!(" {computed} cases computed")),
        "the shards together ran the whole list: {out}"
    );
    for instance in ["square-0.3", "square-0.7", "square-0.3--fft-r1"] {
        let file = format!("{instance}/results.csv");
        assert_eq!(
            read(&sharded.join(&file)),
            read(&whole.join(&file)),
            "{file}"
        );
    }
}
