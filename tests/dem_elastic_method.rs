//! The elastic `dem` method through the `Method` interface, and its artifact writer.

use demhom::app::config::Config;
use demhom::app::registry::find;
use demhom::core::case::{Problem, Property, TopEdge};
use demhom::core::context::RunContext;
use demhom::stages::dem::elastic::{calibrate, calibration_target};
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::studies::dem_elastic::study_on;
use demhom::studies::StudyInput;

/// Lubachevsky-Stillinger packing of 300 particles (a few seconds): sweep through the
/// registry, answers complete, deterministic, and consistent with the calibration.
#[test]
fn method_sweep_packs_calibrates_and_is_deterministic() {
    let mut config = Config::default();
    config.packing.particles = 300;
    let method = find(&config, "dem", &Problem::Shear).unwrap();
    assert_eq!(method.row(), "DEM");
    assert!(method.supports(&Problem::Shear));
    assert!(!method.supports(&Problem::Thermal));
    let contrasts = [0.1, 1.0, 10.0];
    let mut cases = Vec::new();
    for problem in [
        Problem::Tension {
            top: TopEdge::Plane,
        },
        Problem::Shear,
    ] {
        for &c in &contrasts {
            cases.push(config.case(problem, c).unwrap());
        }
    }
    let run = || {
        let out = std::sync::Mutex::new(vec![None; cases.len()]);
        method.solve_sweep(&cases, &|k, r| out.lock().unwrap()[k] = Some(r.unwrap()));
        out.into_inner()
            .unwrap()
            .into_iter()
            .map(|r| r.unwrap())
            .collect::<Vec<_>>()
    };
    let a = run();
    let b = run();
    assert_eq!(a, b, "same seed, same answers, bit for bit");
    // The homogeneous tension case reproduces the calibration target: the calibration scales E_mu by the exact linearity of the lattice (E_M to round-off)
    // and inverts nu_M(r_mu) by false position to |nu_M - nu| < 1e-9.
    let e1 = a[1].get(Property::Young).unwrap();
    let nu1 = a[1].get(Property::Poisson).unwrap();
    assert!(
        (e1 - 1.0).abs() < 1e-9 && (nu1 - config.matrix().poisson).abs() < 2e-9,
        "{e1} {nu1}"
    );
    // Monotone in the contrast, and the info is filled in.
    assert!(a[0].get(Property::Young).unwrap() < e1 && e1 < a[2].get(Property::Young).unwrap());
    assert!(a[3].get(Property::Shear).unwrap() < a[4].get(Property::Shear).unwrap());
    for eff in &a {
        assert_eq!(eff.info.particles, Some(300));
        assert!(eff.info.bonds.unwrap() > 600);
        assert_eq!(eff.info.solver.as_deref(), Some("static"));
    }
    // A single solve equals the sweep's answer.
    assert_eq!(method.solve(&cases[5]).unwrap(), a[5]);
    assert!(method
        .solve(&config.case(Problem::Thermal, 1.0).unwrap())
        .is_err());
}

#[test]
fn artifacts_are_written() {
    let mut config = Config::default();
    config.sweep.contrasts = vec![0.1, 1.0, 10.0];
    config.dem_elastic.calibration_r_mu = vec![0.1, 0.5, 0.9];
    config.dem_elastic.calibration_e_mu = vec![2e9, 100e9, 1000e9];
    let net = tessellate(&synthetic_packing(14, config.cell.side, 0.45, 3).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let setup = config.setup().unwrap();
    let input = StudyInput {
        setup: &setup,
        context: &RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    };
    let target = calibration_target(
        &config.dem_elastic,
        config.matrix.young,
        config.matrix.poisson,
    );
    let cal = calibrate(&net, config.cell().unwrap(), &target).unwrap();
    let art = study_on(&input, &net, &cal).unwrap();
    demhom::report::render::render_all(&art.figures, dir.path()).unwrap();
    for name in [
        "calibration.csv",
        "fig6_calibration.png",
        "fig7_single_inclusion.png",
        "dem_elastic_rules_young.png",
        "dem_elastic_rules_shear.png",
        "dem_elastic_moduli.csv",
        "dem_elastic_tension_c10.vtk",
    ] {
        let p = dir.path().join(name);
        assert!(
            art.files.iter().any(|f| f == name) || art.figures.iter().any(|f| f.file == name),
            "{name} not listed"
        );
        assert!(std::fs::metadata(&p).unwrap().len() > 100, "{name} empty");
        if name.ends_with(".png") {
            image::open(&p).unwrap();
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("calibration.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 9);
    assert!(art.markdown().contains("Calibrated r_mu"));
    assert!(art.markdown().contains("dem_elastic_rules_young.png"));
    let vtk = std::fs::read_to_string(dir.path().join("dem_elastic_tension_c10.vtk")).unwrap();
    assert!(vtk.contains("displacement") && vtk.contains("stress_xx"));
}
