//! The content of the quick run's artifacts: every file shows the numbers it must show,
//! not only that it exists. One `demhom reproduce --quick` run serves every test of this
//! binary (a `OnceLock` over a folder under `CARGO_TARGET_TMPDIR`, emptied first so that
//! no record of an older build is reused). Each test reads one artifact and checks it
//! against an independent value: the run's own `results.csv` record of the same case, a
//! closed form, or a recomputation here from the stage functions.
//!
//! Printed precision sets the tolerance of a copy: a value printed with d decimals is
//! within 0.5e-d of the number it shows (`print_tol`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use demhom::app::config::Config;
use demhom::core::choice::Choice;
use demhom::stages::analytic::{mori_tanaka, perrins_conductivity};

/// The quick run's output folder, or the reason it could not be made.
fn run() -> &'static Path {
    static RUN: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let result = RUN.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("artifact_content_quick");
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        // One packing seed for the DEM rows, so that the studies, which solve the run's
        // single packing, show the case records themselves.
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let config = dir.join("one_seed.toml");
        std::fs::write(&config, "[packing]\nseeds = [1]\n")
            .map_err(|e| format!("{}: {e}", config.display()))?;
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_demhom"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .arg("--config")
            .arg(&config)
            .args(["reproduce", "--quick", "--out"])
            .arg(&dir)
            .output()
            .map_err(|e| format!("run demhom: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "demhom reproduce --quick failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        Ok(dir)
    });
    match result {
        Ok(dir) => dir,
        Err(e) => panic!("{e}"),
    }
}

/// The configuration of the quick run (the default one with the quick overrides).
fn config() -> Config {
    Config::default().quick()
}

/// Half a unit of the last printed decimal of `text` (a plain or `e`-notation number).
fn print_tol(text: &str) -> f64 {
    let (mantissa, exponent) = match text.split_once(['e', 'E']) {
        Some((m, e)) => (m, e.parse::<i32>().expect("exponent")),
        None => (text, 0),
    };
    let decimals = mantissa.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
    0.5 * 10f64.powi(exponent - decimals)
}

/// A CSV file: its header and rows (no quoted fields in these artifacts).
struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    fn read(name: &str) -> Csv {
        let path = run().join(name);
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{name} is empty"))
            .split(',')
            .map(str::to_string)
            .collect::<Vec<_>>();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len(), "{name} row {k}: {r:?}");
        }
        Csv { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// The text of column `name` in `row`.
    fn text<'a>(&self, row: &'a [String], name: &str) -> &'a str {
        &row[self.col(name)]
    }

    /// The number of column `name` in `row`.
    fn num(&self, row: &[String], name: &str) -> f64 {
        let t = self.text(row, name);
        t.parse()
            .unwrap_or_else(|e| panic!("column {name}: '{t}' is not a number: {e}"))
    }
}

/// `results.csv` of the run: (method, problem, property, contrast bits) -> value.
fn results() -> HashMap<(String, String, String, u64), f64> {
    let csv = Csv::read("results.csv");
    assert_eq!(
        csv.header,
        ["method", "row", "problem", "property", "contrast", "value"]
    );
    csv.rows
        .iter()
        .map(|r| {
            let c: f64 = csv.num(r, "contrast");
            (
                (r[0].clone(), r[2].clone(), r[3].clone(), c.to_bits()),
                csv.num(r, "value"),
            )
        })
        .collect()
}

fn record(
    results: &HashMap<(String, String, String, u64), f64>,
    method: &str,
    problem: &str,
    property: &str,
    contrast: f64,
) -> f64 {
    *results
        .get(&(
            method.to_string(),
            problem.to_string(),
            property.to_string(),
            contrast.to_bits(),
        ))
        .unwrap_or_else(|| panic!("no {method} {problem} {property} c={contrast} in results.csv"))
}

/// The number after `label` in `text` (up to the next space or comma).
fn number_after(text: &str, label: &str) -> f64 {
    let start = text
        .find(label)
        .unwrap_or_else(|| panic!("'{label}' not in REPORT.md"))
        + label.len();
    let rest = &text[start..];
    let end = rest.find([' ', ',']).unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|e| panic!("after '{label}': '{}': {e}", &rest[..end]))
}

/// `calibration.csv` is the (r_mu, E_mu) grid of the configuration measured on the
/// run's packing: two of its rows are measured again here on the tessellation of
/// `case_packing.json` and agree to the printed digits; the lattice is linear (E_M / E_mu
/// and nu_M the same at every E_mu of a row of r_mu, to the printed digits); and the
/// calibrated point that `REPORT.md` states reproduces the matrix E and nu, within the
/// rounding of the printed parameters (bounded from the grid's own slopes) plus the
/// inversion's tolerance (|nu_M - nu| < 1e-9; E_M is exact by linearity).
#[test]
fn calibration_grid_and_calibrated_point_reproduce_the_matrix() {
    use demhom::stages::dem::elastic::calibration::HomogeneousTest;
    let config = config();
    let cfg = &config.dem_elastic;
    let csv = Csv::read("calibration.csv");
    assert_eq!(
        csv.header,
        [
            "r_mu",
            "e_mu_gpa",
            "young_gpa",
            "poisson",
            "young_over_e_mu"
        ]
    );
    assert_eq!(
        csv.rows.len(),
        cfg.calibration_r_mu.len() * cfg.calibration_e_mu.len()
    );
    for (k, row) in csv.rows.iter().enumerate() {
        let (r, e) = (csv.num(row, "r_mu"), csv.num(row, "e_mu_gpa"));
        let expected = (
            cfg.calibration_r_mu[k / cfg.calibration_e_mu.len()],
            cfg.calibration_e_mu[k % cfg.calibration_e_mu.len()] * 1e-9,
        );
        assert_eq!((r, e), expected, "grid row {k}");
        let ratio = csv.num(row, "young_over_e_mu");
        let young = csv.num(row, "young_gpa");
        assert!(
            (young / e - ratio).abs()
                <= print_tol(csv.text(row, "young_over_e_mu"))
                    + print_tol(csv.text(row, "young_gpa")) / e,
            "row {k}: {young} / {e} != {ratio}"
        );
        // Linearity: the first E_mu of the same r_mu shows the same ratio and nu_M.
        let first = &csv.rows[k - k % cfg.calibration_e_mu.len()];
        assert_eq!(
            csv.text(row, "poisson"),
            csv.text(first, "poisson"),
            "row {k}"
        );
        assert_eq!(
            csv.text(row, "young_over_e_mu"),
            csv.text(first, "young_over_e_mu"),
            "row {k}"
        );
    }

    // The same homogeneous test on the network of the run's packing.
    let packing =
        demhom::stages::tessellation::output::read_packing_json(&run().join("case_packing.json"))
            .unwrap();
    let network = demhom::stages::tessellation::tessellate(&packing).unwrap();
    let test =
        HomogeneousTest::new(&network, config.cell().unwrap(), cfg.strain, cfg.section).unwrap();
    for row in [&csv.rows[0], csv.rows.last().unwrap()] {
        let p = test
            .measure(csv.num(row, "r_mu"), csv.num(row, "e_mu_gpa") * 1e9)
            .unwrap();
        let young = csv.num(row, "young_gpa");
        assert!(
            (p.young * 1e-9 - young).abs() <= print_tol(csv.text(row, "young_gpa")) * 1.01,
            "{row:?}: measured again E_M = {} GPa",
            p.young * 1e-9
        );
        assert!(
            (p.poisson - csv.num(row, "poisson")).abs()
                <= print_tol(csv.text(row, "poisson")) * 1.01,
            "{row:?}: measured again nu_M = {}",
            p.poisson
        );
    }

    // The calibrated point of REPORT.md.
    let report = std::fs::read_to_string(run().join("REPORT.md")).unwrap();
    let r_mu = number_after(&report, "Calibrated r_mu = ");
    let e_mu_gpa = number_after(&report, ", E_mu = ");
    // Largest slopes of nu_M and of ln(E_M / E_mu) in r_mu between neighbouring grid rows
    // (first E_mu), times 2 for the curvature between grid points.
    let column: Vec<(f64, f64, f64)> = csv
        .rows
        .iter()
        .step_by(cfg.calibration_e_mu.len())
        .map(|r| {
            (
                csv.num(r, "r_mu"),
                csv.num(r, "poisson"),
                csv.num(r, "young_over_e_mu").ln(),
            )
        })
        .collect();
    let slope = |pick: fn(&(f64, f64, f64)) -> f64| {
        2.0 * column
            .windows(2)
            .map(|w| ((pick(&w[1]) - pick(&w[0])) / (w[1].0 - w[0].0)).abs())
            .fold(0.0, f64::max)
    };
    let (dr, de) = (5e-7, 5e-5 / e_mu_gpa);
    let nu_tol = slope(|p| p.1) * dr + 1e-9;
    let e_tol = slope(|p| p.2) * dr + de;
    let m = config.matrix();
    let reached = test.measure(r_mu, e_mu_gpa * 1e9).unwrap();
    assert!(
        (reached.poisson - m.poisson).abs() <= nu_tol,
        "calibrated r_mu = {r_mu}, E_mu = {e_mu_gpa} GPa: nu_M = {} (target {}, tolerance {nu_tol:.1e})",
        reached.poisson,
        m.poisson
    );
    assert!(
        (reached.young / m.young - 1.0).abs() <= e_tol,
        "calibrated r_mu = {r_mu}, E_mu = {e_mu_gpa} GPa: E_M = {} (target {}, tolerance {e_tol:.1e})",
        reached.young,
        m.young
    );
    // The DEM rows of the tables use that calibration: the homogeneous plane-top tension
    // gives E* / E_m = 1 and nu* = nu_m (inversion tolerance 1e-9 on nu, E exact).
    let res = results();
    let young = record(&res, "dem", "tension-plane", "young", 1.0);
    let nu = record(&res, "dem", "tension-plane", "poisson", 1.0);
    assert!((young - 1.0).abs() < 1e-9, "DEM E*/E_m at c = 1: {young}");
    assert!((nu - m.poisson).abs() < 2e-9, "DEM nu* at c = 1: {nu}");
}

/// `dem_elastic_moduli.csv`: the configured interface rule's columns are the DEM records
/// of `results.csv` (same packing, calibration and rule), the Mori-Tanaka columns the
/// closed form; at c >= 1 `matrix-bound` is the `series` rule by its definition, and at
/// c = 1 every rule gives the homogeneous lattice.
#[test]
fn dem_elastic_moduli_show_the_result_records() {
    let config = config();
    let csv = Csv::read("dem_elastic_moduli.csv");
    let rule = config.dem_elastic.interface.choice_name().replace('-', "_");
    let mut expected = vec!["contrast".to_string()];
    for what in ["young", "shear"] {
        for r in ["series", "harmonic", "matrix_bound", "mori_tanaka"] {
            expected.push(format!("{what}_{r}"));
        }
    }
    expected.push(format!("poisson_{rule}"));
    assert_eq!(csv.header, expected);
    assert_eq!(csv.rows.len(), config.sweep.contrasts.len());
    let res = results();
    let top = config.dem_elastic.top;
    let tension = demhom::core::case::Problem::Tension { top }.name();
    let m = config.matrix();
    let f = config.cell().unwrap().fraction();
    for (row, &c) in csv.rows.iter().zip(&config.sweep.contrasts) {
        assert_eq!(csv.num(row, "contrast"), c);
        for (column, problem, property) in [
            (format!("young_{rule}"), tension, "young"),
            (format!("shear_{rule}"), "shear", "shear"),
            (format!("poisson_{rule}"), tension, "poisson"),
        ] {
            let shown = csv.num(row, &column);
            let value = record(&res, "dem", problem, property, c);
            assert!(
                (shown - value).abs() <= print_tol(csv.text(row, &column)),
                "c = {c} {column}: {shown} but results.csv has {value}"
            );
        }
        let case = config.case(demhom::core::case::Problem::Shear, c).unwrap();
        let mt = mori_tanaka(&case.matrix, &case.inclusion, f);
        for (column, value) in [
            ("young_mori_tanaka", mt.young() / m.young),
            ("shear_mori_tanaka", mt.shear / m.shear()),
        ] {
            let shown = csv.num(row, column);
            assert!(
                (shown - value).abs() <= print_tol(csv.text(row, column)),
                "c = {c} {column}: {shown}, closed form {value}"
            );
        }
        if c >= 1.0 {
            for what in ["young", "shear"] {
                assert_eq!(
                    csv.text(row, &format!("{what}_matrix_bound")),
                    csv.text(row, &format!("{what}_series")),
                    "c = {c}"
                );
            }
        }
        if c == 1.0 {
            for what in ["young", "shear"] {
                let v = csv.text(row, &format!("{what}_series"));
                assert_eq!(csv.text(row, &format!("{what}_harmonic")), v);
            }
            assert!((csv.num(row, "young_series") - 1.0).abs() <= 1e-6);
        }
    }
}

/// `fem_convergence.csv`: the rows of the run's own mesh (n and kind of the FE
/// configuration) are the FE records of `results.csv`; the fitted mesh converges to the
/// exact square-array conductivity at second order: the error at the finest n is at most
/// the error at the previous n times (n_prev / n)^2, with a factor 2 of slack for the
/// pre-asymptotic range (measured in the quick run: 1.75e-3 at n = 40 and 2.75e-4 at
/// n = 100 for c = 0.01, a ratio of 6.4 against (100 / 40)^2 = 6.25).
#[test]
fn fem_convergence_rows_are_the_fe_records_and_the_fitted_mesh_converges() {
    let config = config();
    let csv = Csv::read("fem_convergence.csv");
    assert_eq!(
        csv.header,
        ["n", "mesh", "method", "problem", "contrast", "value", "dofs"]
    );
    let res = results();
    let n = config.fem.mesh_n;
    let kind = format!("{:?}", config.fem.mesh).to_lowercase();
    let mut matched = 0;
    for row in &csv.rows {
        if csv.num(row, "n") as usize != n || csv.text(row, "mesh") != kind {
            continue;
        }
        let method = match csv.text(row, "method") {
            "fem" => "fem",
            "2sfem" => "fem-periodic",
            other => panic!("unknown FE method {other}"),
        };
        let problem = csv.text(row, "problem");
        let property = match problem {
            "thermal" => "conductivity",
            "tension-plane" => "young",
            other => panic!("unexpected problem {other}"),
        };
        let c = csv.num(row, "contrast");
        let shown = csv.num(row, "value");
        let value = record(&res, method, problem, property, c);
        assert!(
            (shown - value).abs() <= print_tol(csv.text(row, "value")),
            "n = {n} {kind} {method} {problem} c = {c}: {shown} but results.csv has {value}"
        );
        matched += 1;
    }
    // Two methods x two problems x two contrasts.
    assert_eq!(matched, 8, "rows of the run's mesh n = {n}, {kind}");

    let f = config.cell().unwrap().fraction();
    let mut ns: Vec<usize> = csv.rows.iter().map(|r| csv.num(r, "n") as usize).collect();
    ns.sort_unstable();
    ns.dedup();
    let (coarse, fine) = (ns[ns.len() - 2], ns[ns.len() - 1]);
    for method in ["fem", "2sfem"] {
        for c in [0.01, 100.0] {
            let value = |at: usize| {
                let row = csv
                    .rows
                    .iter()
                    .find(|r| {
                        csv.num(r, "n") as usize == at
                            && csv.text(r, "mesh") == "fitted"
                            && csv.text(r, "method") == method
                            && csv.text(r, "problem") == "thermal"
                            && csv.num(r, "contrast") == c
                    })
                    .unwrap_or_else(|| panic!("no fitted {method} thermal c = {c} at n = {at}"));
                csv.num(row, "value")
            };
            let exact = perrins_conductivity(c, f);
            let (e_coarse, e_fine) = (
                (value(coarse) / exact - 1.0).abs(),
                (value(fine) / exact - 1.0).abs(),
            );
            // Plus the printing of the two values (7 decimals).
            let bound = 2.0 * e_coarse * (coarse as f64 / fine as f64).powi(2) + 1e-7 / exact;
            assert!(
                e_fine <= bound,
                "fitted {method} c = {c}: error {e_fine:.2e} at n = {fine}, {e_coarse:.2e} at n = {coarse}"
            );
        }
    }
}

/// The Fig. 1 case packing (`case_packing.csv`, `case_packing.json`) is the configured
/// packing: its particle count, its disks bit for bit a fresh packing of the
/// configuration, and the statistics `packing.csv` shows for the configured seed
/// (compacity sum pi r^2 / L^2, mean radius, CV, contact tolerance, fabric trace).
#[test]
fn case_packing_is_the_configured_packing_and_packing_csv_describes_it() {
    let config = config();
    let side = config.cell.side;
    let n = config.packing.particles;
    let csv = Csv::read("case_packing.csv");
    assert_eq!(csv.header, ["x", "y", "r"]);
    assert_eq!(csv.rows.len(), n);
    let disks: Vec<[f64; 3]> = csv
        .rows
        .iter()
        .map(|r| [csv.num(r, "x"), csv.num(r, "y"), csv.num(r, "r")])
        .collect();
    let json =
        demhom::stages::tessellation::output::read_packing_json(&run().join("case_packing.json"))
            .unwrap();
    assert_eq!(json.centres.len(), n);
    assert_eq!(json.side, side);
    let fresh = demhom::stages::packing::pack(&config.packing, side).unwrap();
    for (k, d) in disks.iter().enumerate() {
        // Shortest round-trip decimals in the CSV: equal to the bit.
        assert_eq!([d[0], d[1]], fresh.centres[k], "disk {k} centre");
        assert_eq!(d[2], fresh.radii[k], "disk {k} radius");
        assert_eq!(json.centres[k], fresh.centres[k], "disk {k} in the JSON");
        assert_eq!(json.radii[k], fresh.radii[k], "disk {k} in the JSON");
        assert!(
            d[0] - d[2] >= 0.0 && d[0] + d[2] <= side && d[1] - d[2] >= 0.0 && d[1] + d[2] <= side
        );
    }

    let stats = Csv::read("packing.csv");
    assert_eq!(stats.rows.len(), 1, "the quick profile packs one seed");
    let row = &stats.rows[0];
    assert_eq!(stats.num(row, "seed") as u64, config.packing.seed);
    assert_eq!(stats.num(row, "particles") as usize, n);
    let area: f64 = disks
        .iter()
        .map(|d| std::f64::consts::PI * d[2] * d[2])
        .sum();
    let mean = disks.iter().map(|d| d[2]).sum::<f64>() / n as f64;
    let var = disks.iter().map(|d| (d[2] - mean).powi(2)).sum::<f64>() / n as f64;
    for (column, value) in [
        ("compacity", area / (side * side)),
        ("mean_radius_m", mean),
        ("cv", var.sqrt() / mean),
        (
            "contact_tolerance_m",
            config.packing.contact_tolerance * mean,
        ),
        ("fabric_xx", 1.0 - stats.num(row, "fabric_yy")),
    ] {
        let shown = stats.num(row, column);
        let tol = print_tol(stats.text(row, column))
            + if column == "fabric_xx" {
                print_tol(stats.text(row, "fabric_yy"))
            } else {
                0.0
            };
        assert!(
            (shown - value).abs() <= tol * (1.0 + 1e-9),
            "packing.csv {column}: {shown}, from case_packing.csv {value}"
        );
    }
}

/// `transient_profiles.csv`: one row per particle of the run's packing and profile time,
/// at the particle's centre; the analytic column is the slab's Fourier series (summed
/// here independently); at the last time (150 s, 15 time constants L^2 / (pi^2 alpha) =
/// 9.7 s) both fields are the linear steady profile (exact for the DEM network with wall
/// faces): the slowest mode's amplitude 2 (T_t - T_b) / pi = 48 C has decayed by
/// exp(-15.5) to 1e-5 C, so the two columns agree within 1e-4 C.
#[test]
fn transient_profiles_are_the_slab_solution_and_the_dem_field() {
    let config = config();
    let h = &config.homogeneous_test;
    let csv = Csv::read("transient_profiles.csv");
    assert_eq!(
        csv.header,
        [
            "time_s",
            "particle",
            "x_m",
            "y_m",
            "t_dem_c",
            "t_analytic_c"
        ]
    );
    let n = config.packing.particles;
    assert_eq!(csv.rows.len(), n * h.profile_times.len());
    let packing =
        demhom::stages::tessellation::output::read_packing_json(&run().join("case_packing.json"))
            .unwrap();
    let (l, alpha) = (config.cell.side, config.matrix().diffusivity());
    let slab = |y: f64, t: f64| {
        let mut v = h.t_bottom + (h.t_top - h.t_bottom) * y / l;
        for k in 1..2000 {
            let (kf, sign) = (k as f64, if k % 2 == 0 { 1.0 } else { -1.0 });
            let b = 2.0 / (kf * std::f64::consts::PI)
                * ((h.t_initial - h.t_bottom) * (1.0 - sign) + (h.t_top - h.t_bottom) * sign);
            let q = kf * std::f64::consts::PI / l;
            v += b * (q * y).sin() * (-alpha * q * q * t).exp();
        }
        v
    };
    let last = *h.profile_times.last().unwrap();
    let tau = l * l / (std::f64::consts::PI.powi(2) * alpha);
    assert!(last / tau > 15.0, "the last profile time is not stationary");
    for (block, &time) in csv.rows.chunks(n).zip(&h.profile_times) {
        for (k, row) in block.iter().enumerate() {
            assert_eq!(csv.num(row, "time_s"), time);
            assert_eq!(csv.num(row, "particle") as usize, k);
            let (x, y) = (csv.num(row, "x_m"), csv.num(row, "y_m"));
            let c = packing.centres[k];
            assert!(
                (x - c[0]).abs() <= print_tol(csv.text(row, "x_m")) * 1.01
                    && (y - c[1]).abs() <= print_tol(csv.text(row, "y_m")) * 1.01,
                "particle {k} at ({x}, {y}), packing centre {c:?}"
            );
            let analytic = csv.num(row, "t_analytic_c");
            let series = slab(c[1], time);
            assert!(
                (analytic - series).abs() <= print_tol(csv.text(row, "t_analytic_c")) + 1e-9,
                "t = {time}, particle {k}: {analytic} vs series {series}"
            );
            if time == last {
                let dem = csv.num(row, "t_dem_c");
                assert!(
                    (dem - analytic).abs() < 1e-4,
                    "t = {time}, particle {k}: DEM {dem} C, steady slab {analytic} C"
                );
            }
        }
    }
}

/// Every `table_*.csv` (and its `_reldiff` companion) shows the records of `results.csv`:
/// the cell of row label R and contrast column c is the value recorded for the method of
/// row R, the table's problem and property, at contrast c (6 decimals), every planned
/// contrast is a column in sweep order, and a relative-difference cell is 100 (x - r) / r
/// of the same records with r the FEM row (4 decimals).
#[test]
fn contrast_tables_show_the_result_records_in_their_columns() {
    let config = config();
    let csv = Csv::read("results.csv");
    // (row label, problem, property, contrast bits) -> value
    let by_row: HashMap<(String, String, String, u64), f64> = csv
        .rows
        .iter()
        .map(|r| {
            let c: f64 = csv.num(r, "contrast");
            (
                (r[1].clone(), r[2].clone(), r[3].clone(), c.to_bits()),
                csv.num(r, "value"),
            )
        })
        .collect();
    let mut cells = 0;
    for spec in demhom::report::tables::TABLES {
        let (problem, property) = (spec.problem.name(), spec.property.name());
        let table = Csv::read(&format!("{}.csv", spec.stem));
        assert_eq!(table.header[0], "method");
        let contrasts: Vec<f64> = table.header[1..]
            .iter()
            .map(|h| h.parse().unwrap())
            .collect();
        assert_eq!(contrasts, config.sweep.contrasts, "{} columns", spec.stem);
        let value = |label: &str, c: f64| {
            by_row
                .get(&(
                    label.to_string(),
                    problem.to_string(),
                    property.to_string(),
                    c.to_bits(),
                ))
                .copied()
        };
        for row in &table.rows {
            for (k, &c) in contrasts.iter().enumerate() {
                let text = &row[k + 1];
                match value(&row[0], c) {
                    Some(v) => {
                        let shown: f64 = text.parse().unwrap_or_else(|_| {
                            panic!("{} {} c = {c}: '{text}'", spec.stem, row[0])
                        });
                        assert!(
                            (shown - v).abs() <= print_tol(text),
                            "{} row {} column {c}: {shown}, results.csv {v}",
                            spec.stem,
                            row[0]
                        );
                        cells += 1;
                    }
                    None => assert!(text.is_empty(), "{} {} c = {c}", spec.stem, row[0]),
                }
            }
        }
        let path = run().join(format!("{}_reldiff.csv", spec.stem));
        if !path.exists() {
            continue;
        }
        let rel = Csv::read(&format!("{}_reldiff.csv", spec.stem));
        assert_eq!(rel.header, table.header);
        for row in &rel.rows {
            for (k, &c) in contrasts.iter().enumerate() {
                if let (Some(x), Some(r)) = (value(&row[0], c), value("FEM", c)) {
                    let shown: f64 = row[k + 1].parse().unwrap();
                    let expected = 100.0 * (x - r) / r;
                    assert!(
                        (shown - expected).abs() <= print_tol(&row[k + 1]) + 1e-12,
                        "{}_reldiff row {} column {c}: {shown}, from results.csv {expected}",
                        spec.stem,
                        row[0]
                    );
                }
            }
        }
    }
    assert!(cells > 100, "{cells} table cells checked");
}

/// `dem_walls.csv` (the convergence in N of the DEM between walls): one value per particle
/// count, seed and quantity, and its row at the run's own particle count and seed is the
/// run's DEM record bit for bit (the study builds the same packing, calibration and
/// solves as the registry's method).
#[test]
fn dem_walls_convergence_rows_reproduce_the_dem_records_of_the_run() {
    let config = config();
    let csv = Csv::read("dem_walls.csv");
    assert_eq!(
        csv.header,
        ["particles", "seed", "quantity", "contrast", "value"]
    );
    // 2 particle counts x 2 seeds x 6 quantities.
    assert_eq!(csv.rows.len(), 24);
    let res = results();
    let tension = demhom::core::case::Problem::Tension {
        top: demhom::core::case::TopEdge::Plane,
    }
    .name();
    let mut matched = 0;
    for row in &csv.rows {
        let value = csv.num(row, "value");
        assert!(value.is_finite() && value > 0.0, "{row:?}");
        if csv.num(row, "particles") as usize != config.packing.particles
            || csv.num(row, "seed") as u64 != 1
        {
            continue;
        }
        let c = csv.num(row, "contrast");
        let quantity = csv.text(row, "quantity");
        let (problem, property) = match quantity.split(' ').next() {
            Some("lambda") => ("thermal", "conductivity"),
            Some("E") => (tension, "young"),
            Some("G") => ("shear", "shear"),
            _ => panic!("unknown quantity {quantity}"),
        };
        let recorded = record(&res, "dem", problem, property, c);
        assert!(
            (value - recorded).abs() <= 1e-10 * recorded.abs(),
            "{quantity} at {} particles: {value} against the record {recorded}",
            config.packing.particles
        );
        matched += 1;
    }
    assert_eq!(matched, 6);
}
