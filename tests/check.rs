//! The band check on small hand-made reference and results folders: one test per kind of
//! band centre, and the completeness verdicts (missing, not finite, unreferenced). Each
//! test asserts the exact verdict lines.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use demhom::harness::check::{check, PlannedCases, RunInfo};

/// The paper's square-array fraction.
const F: f64 = PI / 16.0;

const HEADER: &str = "profile,method,property,contrast,center,abs_tol,rel_tol,source\n";

/// A references folder with `bands` (band lines without the header) and a results folder
/// whose run planned `plan` (method, problem, contrasts) and holds `results`
/// (method, row, problem, property, contrast, value as written).
struct Fixture {
    _root: tempfile::TempDir,
    refs: PathBuf,
    run: PathBuf,
    band_file: PathBuf,
}

fn fixture(
    bands: &str,
    plan: &[(&str, &str, &[f64])],
    results: &[(&str, &str, &str, &str, f64, &str)],
) -> Fixture {
    let root = tempfile::tempdir().unwrap();
    let refs = root.path().join("refs");
    let run = root.path().join("run");
    std::fs::create_dir_all(refs.join("bands")).unwrap();
    std::fs::create_dir_all(&run).unwrap();
    // Two of the paper's Table 2 FFT values (printed to 3 decimals).
    std::fs::write(
        refs.join("paper_table2.csv"),
        "# test excerpt\nrow,contrast,value\nFFT,10,1.383\nFFT,100,1.472\n",
    )
    .unwrap();
    let band_file = refs.join("bands").join("b.csv");
    std::fs::write(&band_file, format!("# comment\n{HEADER}{bands}")).unwrap();
    let info = RunInfo {
        profile: "quick".into(),
        fraction: F,
        contrasts: vec![1.0, 10.0, 100.0],
        poisson: Some((0.3, 0.3)),
        plan: Some(
            plan.iter()
                .map(|(m, p, c)| PlannedCases {
                    method: m.to_string(),
                    problem: p.to_string(),
                    contrasts: c.to_vec(),
                })
                .collect(),
        ),
        partial: false,
    };
    std::fs::write(
        run.join("run.json"),
        serde_json::to_string_pretty(&info).unwrap(),
    )
    .unwrap();
    let mut csv = String::from("method,row,problem,property,contrast,value\n");
    for (m, r, p, q, c, v) in results {
        csv.push_str(&format!("{m},{r},{p},{q},{c},{v}\n"));
    }
    std::fs::write(run.join("results.csv"), csv).unwrap();
    Fixture {
        _root: root,
        refs,
        run,
        band_file,
    }
}

impl Fixture {
    /// The verdict lines of the check.
    fn verdicts(&self) -> Vec<String> {
        check(&self.refs, &self.run)
            .unwrap()
            .violations
            .iter()
            .map(|v| v.to_string())
            .collect()
    }
    /// The `(file: source)` part of a band's verdict.
    fn src(&self, source: &str) -> String {
        format!("{}: {source}", self.band_file.display())
    }
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

/// One planned thermal FFT case at c = 10 with value `v`, checked by `band`.
fn fft_thermal(band: &str, v: &str) -> Fixture {
    fixture(
        band,
        &[("fft", "thermal", &[10.0])],
        &[("fft", "FFT", "thermal", "conductivity", 10.0, v)],
    )
}

#[test]
fn absolute_band_is_centre_plus_minus_abs_tol() {
    let band = "quick,fft,conductivity,10,1.2,0.01,0,abs\n";
    assert!(fft_thermal(band, "1.2099").verdicts().is_empty());
    let fx = fft_thermal(band, "1.2101");
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: 1.210100 not in [1.190000, 1.210000] ({})",
            fx.src("abs")
        )]
    );
}

#[test]
fn relative_band_is_centre_times_one_plus_minus_rel_tol_and_the_wider_half_wins() {
    let band = "quick,fft,conductivity,10,2,0,0.1,rel\n";
    assert!(fft_thermal(band, "2.19").verdicts().is_empty());
    let fx = fft_thermal(band, "2.3");
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: 2.300000 not in [1.800000, 2.200000] ({})",
            fx.src("rel")
        )]
    );
    // max(abs_tol, rel_tol |centre|): 0.5 beats 0.1 * 2.
    let fx = fft_thermal("quick,fft,conductivity,10,2,0.5,0.1,both\n", "2.6");
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: 2.600000 not in [1.500000, 2.500000] ({})",
            fx.src("both")
        )]
    );
}

#[test]
fn paper_band_uses_the_printed_value_of_the_rows_label() {
    let band = "quick,fft,conductivity,*,paper,0.002,0,paper\n";
    assert!(fft_thermal(band, "1.3849").verdicts().is_empty());
    let fx = fft_thermal(band, "1.39");
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: 1.390000 not in [1.381000, 1.385000] ({})",
            fx.src("paper")
        )]
    );
    // The paper prints no value at c = 1: the centre is unavailable.
    let fx = fixture(
        band,
        &[("fft", "thermal", &[1.0])],
        &[("fft", "FFT", "thermal", "conductivity", 1.0, "1")],
    );
    assert_eq!(
        fx.verdicts(),
        [format!(
            "NOREF  fft conductivity c=1: 1.000000, the band's centre is unavailable ({})",
            fx.src("paper")
        )]
    );
}

/// Hashin's coated-cylinder conductivity (2D Maxwell-Garnett):
/// (1 + c + f (c - 1)) / (1 + c - f (c - 1)).
fn hashin_2d(c: f64, f: f64) -> f64 {
    (1.0 + c + f * (c - 1.0)) / (1.0 + c - f * (c - 1.0))
}

#[test]
fn hashin_band_is_centred_on_the_coated_cylinder_formula() {
    let h = hashin_2d(10.0, F);
    let band = "quick,fft,conductivity,*,hashin,0,0.001,hashin\n";
    assert!(fft_thermal(band, &format!("{}", h * 1.0009))
        .verdicts()
        .is_empty());
    let fx = fft_thermal(band, &format!("{}", h * 1.0011));
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: {:.6} not in [{:.6}, {:.6}] ({})",
            h * 1.0011,
            h * 0.999,
            h * 1.001,
            fx.src("hashin")
        )]
    );
}

#[test]
fn perrins_band_is_centred_on_the_square_array_value() {
    // The square-array value lies within 3e-4 of Hashin's at f = pi/16 (their difference
    // is of order f^5: 1.75e-4 relative at c = 100, see tests/analytic.rs); a value 1 %
    // above Hashin is outside a 0.1 % band whichever of the two is the centre, a value at
    // Hashin is inside.
    let h = hashin_2d(10.0, F);
    let pmm = demhom::stages::analytic::perrins_conductivity(10.0, F);
    assert!((pmm / h - 1.0).abs() < 3e-4, "PMM {pmm} vs Hashin {h}");
    let band = "quick,fft,conductivity,*,perrins,0,0.001,pmm\n";
    assert!(fft_thermal(band, &format!("{h}")).verdicts().is_empty());
    let fx = fft_thermal(band, &format!("{}", h * 1.01));
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=10: {:.6} not in [{:.6}, {:.6}] ({})",
            h * 1.01,
            pmm * 0.999,
            pmm * 1.001,
            fx.src("pmm")
        )]
    );
}

#[test]
fn row_band_is_centred_on_another_methods_value_of_the_same_case() {
    let band = "quick,fft,young,*,row:fem,0,0.01,against FE\n";
    let plan: &[(&str, &str, &[f64])] = &[
        ("fft", "tension-plane", &[10.0]),
        ("fem", "tension-plane", &[10.0]),
    ];
    let results = |fft: &'static str| {
        vec![
            ("fft", "FFT", "tension-plane", "young", 10.0, fft),
            ("fft", "FFT", "tension-plane", "poisson", 10.0, "0.3"),
            ("fem", "FEM", "tension-plane", "young", 10.0, "1.25"),
            ("fem", "FEM", "tension-plane", "poisson", 10.0, "0.3"),
        ]
    };
    // Bands for the other planned values, so that only the row band is at stake.
    let others = "quick,fem,young,*,1.25,1e-9,0,fem\nquick,fft,poisson,*,0.3,1e-9,0,nu\nquick,fem,poisson,*,0.3,1e-9,0,nu\n";
    let all = format!("{band}{others}");
    assert!(fixture(&all, plan, &results("1.26")).verdicts().is_empty());
    let fx = fixture(&all, plan, &results("1.3"));
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft young c=10: 1.300000 not in [1.237500, 1.262500] ({})",
            fx.src("against FE")
        )]
    );
    // The FE row not planned (`--methods fft`): the centre is unavailable.
    let fx = fixture(
        &all,
        &plan[..1],
        &[
            ("fft", "FFT", "tension-plane", "young", 10.0, "1.26"),
            ("fft", "FFT", "tension-plane", "poisson", 10.0, "0.3"),
        ],
    );
    assert_eq!(
        fx.verdicts(),
        [format!(
            "NOREF  fft young c=10: 1.260000, the band's centre is unavailable ({})",
            fx.src("against FE")
        )]
    );
}

#[test]
fn star_band_checks_every_planned_contrast() {
    let fx = fixture(
        "quick,fft,conductivity,*,1,0.01,0,star\n",
        &[("fft", "thermal", &[1.0, 10.0])],
        &[
            ("fft", "FFT", "thermal", "conductivity", 1.0, "1.5"),
            ("fft", "FFT", "thermal", "conductivity", 10.0, "0.5"),
        ],
    );
    assert_eq!(
        fx.verdicts(),
        [
            format!(
                "OUT  fft conductivity c=1: 1.500000 not in [0.990000, 1.010000] ({})",
                fx.src("star")
            ),
            format!(
                "OUT  fft conductivity c=10: 0.500000 not in [0.990000, 1.010000] ({})",
                fx.src("star")
            ),
        ]
    );
}

#[test]
fn single_contrast_band_checks_only_that_contrast() {
    let fx = fixture(
        "quick,fft,conductivity,1,1,0.01,0,one\n",
        &[("fft", "thermal", &[1.0, 10.0])],
        &[
            ("fft", "FFT", "thermal", "conductivity", 1.0, "1.5"),
            ("fft", "FFT", "thermal", "conductivity", 10.0, "0.5"),
        ],
    );
    let none = format!("no quick band in {}", path_str(&fx.refs.join("bands")));
    assert_eq!(
        fx.verdicts(),
        [
            format!(
                "OUT  fft conductivity c=1: 1.500000 not in [0.990000, 1.010000] ({})",
                fx.src("one")
            ),
            format!("UNREFERENCED  fft conductivity c=10: 0.500000, no band checks it ({none})"),
        ]
    );
}

#[test]
fn a_planned_value_absent_from_results_is_missing() {
    let fx = fixture(
        "quick,fft,conductivity,*,1,10,0,wide\n",
        &[("fft", "thermal", &[1.0, 10.0])],
        &[("fft", "FFT", "thermal", "conductivity", 1.0, "1")],
    );
    assert_eq!(
        fx.verdicts(),
        ["MISSING  fft conductivity c=10: planned, no value in results.csv"]
    );
    let report = check(&fx.refs, &fx.run).unwrap();
    assert_eq!(report.checked, 1);
}

#[test]
fn nan_and_infinite_values_are_named_and_never_pass_a_band() {
    let fx = fixture(
        "quick,fft,conductivity,*,1,1e9,0,any\n",
        &[("fft", "thermal", &[1.0, 10.0])],
        &[
            ("fft", "FFT", "thermal", "conductivity", 1.0, "NaN"),
            ("fft", "FFT", "thermal", "conductivity", 10.0, "inf"),
        ],
    );
    assert_eq!(
        fx.verdicts(),
        [
            "NONFINITE  fft conductivity c=1: NaN is not a finite number",
            "NONFINITE  fft conductivity c=10: inf is not a finite number",
        ]
    );
}

#[test]
fn a_value_no_band_refers_to_is_unreferenced_and_unplanned_bands_are_not_required() {
    // The fem band is not required (fem not planned); the planned mori-tanaka value has
    // no band.
    let fx = fixture(
        "quick,fft,conductivity,*,1,10,0,wide\nquick,fem,conductivity,*,1,10,0,unplanned\n",
        &[("fft", "thermal", &[10.0]), ("hashin", "thermal", &[10.0])],
        &[
            ("fft", "FFT", "thermal", "conductivity", 10.0, "1.4"),
            ("hashin", "HM", "thermal", "conductivity", 10.0, "1.4"),
        ],
    );
    let none = format!("no quick band in {}", path_str(&fx.refs.join("bands")));
    assert_eq!(
        fx.verdicts(),
        [format!(
            "UNREFERENCED  hashin conductivity c=10: 1.400000, no band checks it ({none})"
        )]
    );
}

/// 2D Hashin-Shtrikman conductivity bounds, from the variational form with the reference
/// phase r: k_r + f_o / (1 / (k_o - k_r) + f_r / (2 k_r)).
fn hs_conductivity(c: f64, f: f64) -> (f64, f64) {
    let with_ref =
        |kr: f64, fr: f64, ko: f64, fo: f64| kr + fo / (1.0 / (ko - kr) + fr / (2.0 * kr));
    let matrix_ref = with_ref(1.0, 1.0 - f, c, f);
    let fibre_ref = with_ref(c, f, 1.0, 1.0 - f);
    (matrix_ref.min(fibre_ref), matrix_ref.max(fibre_ref))
}

#[test]
fn bracket_band_requires_a_value_between_the_hashin_shtrikman_bounds() {
    let (lo, hi) = hs_conductivity(100.0, F);
    // The lower bound (matrix as reference) equals Hashin's coated cylinder.
    assert!((lo / hashin_2d(100.0, F) - 1.0).abs() < 1e-12);
    let band = "quick,fft,conductivity,*,hs-bracket,0,0,bracket\n";
    let one = |v: f64| {
        let v = v.to_string();
        fixture(
            band,
            &[("fft", "thermal", &[100.0])],
            &[("fft", "FFT", "thermal", "conductivity", 100.0, &v)],
        )
    };
    assert!(one(0.5 * (lo + hi)).verdicts().is_empty());
    let fx = one(lo * 0.999);
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fft conductivity c=100: {:.6} not in [{lo:.6}, {hi:.6}] ({})",
            lo * 0.999,
            fx.src("bracket")
        )]
    );
}

#[test]
fn closed_form_centres_agree_with_the_library_bounds_and_mori_tanaka() {
    // The checker's explicit two-phase closed forms against the library's Mori-Tanaka and
    // general (any number of phases, Walpole reference) Hashin-Shtrikman: independent
    // implementations of the same formulas, so they agree to round-off; a 0.1 % offset
    // of one value is caught.
    use demhom::stages::analytic::{hs_moduli, mori_tanaka, Moduli2d};
    let c = 100.0;
    let m = demhom::core::case::Material {
        conductivity: 1.0,
        density: 1.0,
        specific_heat: 1.0,
        young: 1.0,
        poisson: 0.3,
    };
    let inc = demhom::core::case::Material {
        young: c,
        conductivity: c,
        ..m
    };
    let mt = mori_tanaka(&m, &inc, F);
    let phases = [Moduli2d::of(&m), Moduli2d::of(&inc)];
    let fr = [1.0 - F, F];
    let lower = hs_moduli(&phases, &fr, phases[0]);
    let upper = hs_moduli(&phases, &fr, phases[1]);
    let (lo, hi) = hs_conductivity(c, F);
    let values = |mt_young: f64| {
        vec![
            (
                "mori-tanaka",
                "X",
                "tension-plane",
                "young",
                c,
                mt_young.to_string(),
            ),
            (
                "mori-tanaka",
                "X",
                "tension-plane",
                "poisson",
                c,
                mt.poisson().to_string(),
            ),
            (
                "mori-tanaka",
                "X",
                "shear",
                "shear",
                c,
                (mt.shear / m.shear()).to_string(),
            ),
            (
                "hs-lower",
                "X",
                "shear",
                "shear",
                c,
                (lower.shear / m.shear()).to_string(),
            ),
            (
                "hs-upper",
                "X",
                "shear",
                "shear",
                c,
                (upper.shear / m.shear()).to_string(),
            ),
            (
                "hs-lower",
                "X",
                "thermal",
                "conductivity",
                c,
                lo.to_string(),
            ),
            (
                "hs-upper",
                "X",
                "thermal",
                "conductivity",
                c,
                hi.to_string(),
            ),
        ]
    };
    let mut bands = String::new();
    for (method, property) in [
        ("mori-tanaka", "young"),
        ("mori-tanaka", "poisson"),
        ("mori-tanaka", "shear"),
        ("hs-lower", "shear"),
        ("hs-upper", "shear"),
        ("hs-lower", "conductivity"),
        ("hs-upper", "conductivity"),
    ] {
        bands.push_str(&format!("quick,{method},{property},*,{method},0,1e-9,cf\n"));
    }
    let plan: &[(&str, &str, &[f64])] = &[
        ("mori-tanaka", "tension-plane", &[100.0]),
        ("mori-tanaka", "shear", &[100.0]),
        ("hs-lower", "shear", &[100.0]),
        ("hs-upper", "shear", &[100.0]),
        ("hs-lower", "thermal", &[100.0]),
        ("hs-upper", "thermal", &[100.0]),
    ];
    let run = |mt_young: f64| {
        let owned = values(mt_young);
        let rows: Vec<(&str, &str, &str, &str, f64, &str)> = owned
            .iter()
            .map(|(a, b, p, q, c, v)| (*a, *b, *p, *q, *c, v.as_str()))
            .collect();
        fixture(&bands, plan, &rows)
    };
    assert_eq!(run(mt.young()).verdicts(), Vec::<String>::new());
    let fx = run(mt.young() * 1.001);
    let v = fx.verdicts();
    assert_eq!(v.len(), 1, "{v:?}");
    assert!(
        v[0].starts_with(&format!(
            "OUT  mori-tanaka young c=100: {:.6} not in",
            mt.young() * 1.001
        )),
        "{v:?}"
    );
}

#[test]
fn a_property_of_another_problem_is_named_with_at() {
    let fx = fixture(
        "quick,fem,young@tension-free,*,1,0.01,0,free\nquick,fem,poisson@tension-free,*,0.3,0.01,0,nu\n",
        &[("fem", "tension-free", &[1.0])],
        &[
            ("fem", "FEM", "tension-free", "young", 1.0, "1.1"),
            ("fem", "FEM", "tension-free", "poisson", 1.0, "0.3"),
        ],
    );
    assert_eq!(
        fx.verdicts(),
        [format!(
            "OUT  fem young@tension-free c=1: 1.100000 not in [0.990000, 1.010000] ({})",
            fx.src("free")
        )]
    );
}

#[test]
fn bad_band_files_and_runs_without_a_plan_are_errors_not_passes() {
    let fx = fft_thermal("quick,fft,poisson,*,hs-bracket,0,0,no bound\n", "1");
    let e = check(&fx.refs, &fx.run).unwrap_err().to_string();
    assert!(
        e.contains("Poisson ratio has no Hashin-Shtrikman bound"),
        "{e}"
    );
    let fx = fft_thermal("quick,fft,young@thermal,*,1,0,0,wrong problem\n", "1");
    let e = check(&fx.refs, &fx.run).unwrap_err().to_string();
    assert!(e.contains("does not yield young"), "{e}");
    let fx = fft_thermal("quick,fft,conductivity,*,1,1,0,ok\n", "1");
    std::fs::write(
        fx.run.join("run.json"),
        r#"{"profile":"quick","fraction":0.19,"contrasts":[10]}"#,
    )
    .unwrap();
    let e = check(&fx.refs, &fx.run).unwrap_err().to_string();
    assert!(e.contains("no plan recorded"), "{e}");
}
