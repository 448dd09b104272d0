//! The DEM thermal artifact writer on a small stand-in network (the real packing is slow):
//! every file is written, PNGs decode, the report carries both ETCs and the transient
//! errors. Run: `cargo test --release --test dem_thermal_artifacts`.

use demhom::app::config::Config;
use demhom::core::context::RunContext;
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::studies::dem_thermal::study_on;
use demhom::studies::StudyInput;

#[test]
fn artifacts_are_written_and_report_both_etcs() {
    let config = Config::default();
    let network = tessellate(&synthetic_packing(16, config.cell.side, 0.3, 5).unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let setup = config.setup().unwrap();
    let input = StudyInput {
        setup: &setup,
        context: &RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    };
    let art = study_on(&input, &network).unwrap();
    demhom::report::render::render_all(&art.figures, dir.path()).unwrap();
    let listed = |name: &str| {
        art.files.iter().any(|f| f == name) || art.figures.iter().any(|f| f.file == name)
    };
    for name in [
        "transient_profiles.csv",
        "dem_transient_profiles.png",
        "dem_heat_flux.png",
        "dem_heat_flux_inclusion.png",
        "dem_thermal_homogeneous.vtk",
        "dem_thermal_inclusion.vtk",
    ] {
        let path = dir.path().join(name);
        assert!(listed(name), "{name} not listed");
        assert!(
            std::fs::metadata(&path).unwrap().len() > 100,
            "{name} empty"
        );
        if name.ends_with(".png") {
            image::open(&path).unwrap();
        }
    }
    let csv = std::fs::read_to_string(dir.path().join("transient_profiles.csv")).unwrap();
    // Header plus one row per particle and profile time.
    assert_eq!(csv.lines().count(), 1 + 3 * network.len());
    // The analytic column is the slab solution, here by its own Fourier series:
    // T = T_b + (T_t - T_b) y / L + sum_n b_n sin(n pi y / L) exp(-alpha n^2 pi^2 t / L^2),
    // b_n = 2 / (n pi) [(T_i - T_b)(1 - (-1)^n) + (T_t - T_b)(-1)^n].
    let h = &config.homogeneous_test;
    let (l, alpha) = (config.cell.side, config.matrix().diffusivity());
    let slab = |y: f64, t: f64| {
        let mut v = h.t_bottom + (h.t_top - h.t_bottom) * y / l;
        for n in 1..4000 {
            let (nf, sign) = (n as f64, if n % 2 == 0 { 1.0 } else { -1.0 });
            let b = 2.0 / (nf * std::f64::consts::PI)
                * ((h.t_initial - h.t_bottom) * (1.0 - sign) + (h.t_top - h.t_bottom) * sign);
            let k = nf * std::f64::consts::PI / l;
            v += b * (k * y).sin() * (-alpha * k * k * t).exp();
        }
        v
    };
    let mut compared = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (time, y, analytic) = (f[0], f[3], f[5]);
        assert!(
            (analytic - slab(y, time)).abs() < 1e-6,
            "t = {time}, y = {y}: csv {analytic}, series {}",
            slab(y, time)
        );
        compared += 1;
    }
    assert_eq!(compared, 3 * network.len());
    let vtk = std::fs::read_to_string(dir.path().join("dem_thermal_inclusion.vtk")).unwrap();
    assert!(vtk.contains("SCALARS temperature") && vtk.contains("VECTORS heat_flux_density"));
    for needle in [
        "wall faces",
        "held boundary particles",
        "ETC from eq. 12",
        "| 3 |",
        "| 150 |",
    ] {
        assert!(art.markdown().contains(needle), "report lacks '{needle}'");
    }
}
