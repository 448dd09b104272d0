//! 3D cases through the harness's one interface: the cubic sphere arrays posed by the
//! configuration (`--microstructure sc|bcc|fcc`), answered by the FFT, the exact
//! multipole solution and the 3D models, with the result lines of the command line;
//! the 2D methods refuse a box, and plans leave them out. Grids are CI sizes (<= 32^3).

use demhom::app::config::Config;
use demhom::app::solve::{solve, sweep_runner, Request};
use demhom::core::box_cell::{BoxGeometry, BoxMicrostructure, Cell3d, CubicLattice, Sphere};
use demhom::core::case::{Case, Domain, Problem, TopEdge};
use demhom::core::context::RunContext;
use demhom::core::method::Method;

/// The configuration of the `kind` array at fraction `f`, the FFT box grid at `n`.
fn config(kind: BoxMicrostructure, f: f64, n: usize) -> Config {
    let mut config = Config::default();
    config.cell.microstructure = kind.into();
    config.cell.fraction = Some(f);
    config.fft.box_grid.resolution = n;
    config
}

/// The result lines of `method` on the configured cell at `contrasts`.
fn lines(
    config: &Config,
    method: &str,
    problem: Problem,
    contrasts: &[f64],
) -> Vec<serde_json::Value> {
    let domain = config.domain().unwrap();
    let request = Request {
        config,
        domain: &domain,
        method,
        problem,
        contrasts,
        seeds: &[],
        context: &RunContext::shared(),
    };
    solve(&request, &mut sweep_runner)
        .unwrap()
        .into_result()
        .unwrap()
}

fn number(line: &serde_json::Value, key: &str) -> f64 {
    line[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{key}` in {line}"))
}

/// On each cubic array, the FFT at 32^3 composite voxels is within 3e-3 of the exact
/// multipole value (the O(h) error of the composite voxels at h = L/32: 1.0e-3, 1.7e-3
/// and 2.2e-3 measured for SC, BCC and FCC), its tensor is isotropic to the solver tolerance, its
/// Richardson estimate is within a factor 4 of its true error, and the line says
/// `dim: 3` and carries the 3x3 tensor.
#[test]
fn the_fft_on_each_cubic_array_approaches_the_multipole_value_with_an_honest_estimate() {
    for (kind, f) in [
        (BoxMicrostructure::Sc, 0.3),
        (BoxMicrostructure::Bcc, 0.4),
        (BoxMicrostructure::Fcc, 0.4),
    ] {
        let config = config(kind, f, 32);
        let exact = &lines(&config, "multipole", Problem::Thermal, &[10.0])[0];
        let fft = &lines(&config, "fft", Problem::Thermal, &[10.0])[0];
        let (v, e) = (number(fft, "value"), number(exact, "value"));
        let error = (v - e).abs();
        assert!(error < 3e-3 * e, "{}: fft {v} vs exact {e}", kind.name());
        let estimate = number(fft, "error_estimate");
        assert!(
            estimate > error / 4.0 && estimate < 4.0 * error,
            "{}: estimate {estimate:e} vs error {error:e}",
            kind.name()
        );
        assert_eq!(fft["dim"], 3);
        let tensor = fft["tensor"].as_array().unwrap();
        assert_eq!(tensor.len(), 3);
        for (i, row) in tensor.iter().enumerate() {
            for (j, t) in row.as_array().unwrap().iter().enumerate() {
                let expected = if i == j { v } else { 0.0 };
                assert!((t.as_f64().unwrap() - expected).abs() < 1e-5 * v, "{fft}");
            }
        }
        // The exact value lies between the 3D Hashin-Shtrikman bounds, and the lower
        // bound (matrix reference, c > 1) is Maxwell-Garnett, the `hashin` row.
        let lower = number(
            &lines(&config, "hs-lower", Problem::Thermal, &[10.0])[0],
            "value",
        );
        let upper = number(
            &lines(&config, "hs-upper", Problem::Thermal, &[10.0])[0],
            "value",
        );
        let hashin = number(
            &lines(&config, "hashin", Problem::Thermal, &[10.0])[0],
            "value",
        );
        assert!(lower < e && e < upper, "{lower} < {e} < {upper}");
        assert!((hashin - lower).abs() < 1e-14 * lower);
    }
}

/// The elastic answers of a cubic array: the 6x6 stiffness of the FFT has cubic
/// symmetry, tension and shear read one solve (the same tensor), E, nu, G and K lie
/// within the 3D Hashin-Shtrikman bounds, and the FFT's values converge under refinement
/// (estimate below 1 %).
#[test]
fn the_elastic_fft_on_a_bcc_array_is_cubic_and_within_the_bounds() {
    let config = config(BoxMicrostructure::Bcc, 0.3, 32);
    let tension = &lines(
        &config,
        "fft",
        Problem::Tension {
            top: TopEdge::Plane,
        },
        &[10.0],
    );
    let shear = &lines(&config, "fft", Problem::Shear, &[10.0])[0];
    assert_eq!(tension.len(), 2, "E and nu");
    assert_eq!(tension[0]["tensor"], shear["tensor"]);
    let c: Vec<Vec<f64>> = shear["tensor"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect();
    let scale = c[0][0];
    for i in 0..6 {
        for j in 0..6 {
            let expected = match (i < 3, j < 3, i == j) {
                (true, true, true) => c[0][0],
                (true, true, false) => c[0][1],
                (false, false, true) => c[3][3],
                _ => 0.0,
            };
            assert!(
                (c[i][j] - expected).abs() < 1e-6 * scale,
                "C[{i}][{j}] = {}",
                c[i][j]
            );
        }
    }
    let bound = |method: &str, problem: Problem, key: &str| {
        number(&lines(&config, method, problem, &[10.0])[0], key)
    };
    let shear_g = number(shear, "value");
    let bulk = number(shear, "bulk");
    let (g_lo, g_hi) = (
        bound("hs-lower", Problem::Shear, "value"),
        bound("hs-upper", Problem::Shear, "value"),
    );
    let (k_lo, k_hi) = (
        bound("hs-lower", Problem::Shear, "bulk"),
        bound("hs-upper", Problem::Shear, "bulk"),
    );
    assert!(
        g_lo < shear_g && shear_g < g_hi,
        "G {g_lo} < {shear_g} < {g_hi}"
    );
    assert!(k_lo < bulk && bulk < k_hi, "K {k_lo} < {bulk} < {k_hi}");
    // Mori-Tanaka of spheres is the lower bound for stiff spheres.
    let mt = bound("mori-tanaka", Problem::Shear, "value");
    assert!((mt - g_lo).abs() < 1e-12 * g_lo);
    assert!(number(shear, "error_estimate") < 1e-2 * shear_g);
    // E_x = 1/S11 and nu_xy of the tension line, from the same cubic tensor:
    // E = (C11 - C12)(C11 + 2 C12)/(C11 + C12), nu = C12/(C11 + C12).
    let (c11, c12) = (c[0][0], c[0][1]);
    let young = (c11 - c12) * (c11 + 2.0 * c12) / (c11 + c12);
    assert!((number(&tension[0], "value") - young).abs() < 1e-9 * young);
    assert!((number(&tension[1], "value") - c12 / (c11 + c12)).abs() < 1e-9);
}

/// The 2D-only methods refuse a box with a message naming the methods that take one;
/// the multipole method refuses a plane cell; a plan leaves out what a method does not
/// model.
#[test]
fn methods_refuse_the_dimension_they_do_not_model() {
    let config = config(BoxMicrostructure::Sc, 0.2, 16);
    let domain = config.domain().unwrap();
    for method in ["dem", "fem", "rayleigh", "perrins"] {
        let request = Request {
            config: &config,
            domain: &domain,
            method,
            problem: Problem::Thermal,
            contrasts: &[10.0],
            seeds: &[],
            context: &RunContext::shared(),
        };
        let message = match solve(&request, &mut sweep_runner) {
            Err(e) => e.to_string(),
            Ok(outcome) => panic!("{method} answered a box: {:?}", outcome.lines),
        };
        assert!(
            message.contains("3D") && message.contains("multipole") && message.contains("fft"),
            "{method}: {message}"
        );
    }
    let plane = Config::default();
    let case = plane.case(Problem::Thermal, 10.0).unwrap();
    let multipole = demhom::stages::analytic::Analytic::Multipole;
    assert!(multipole.solve(&case).is_err());
    // A plan over the registry on a box keeps only the methods that model it.
    let methods = demhom::app::registry::registry(&config, &RunContext::shared());
    let specs = demhom::harness::plan(&methods, &[], &[10.0], |p, c| config.case_on(&domain, p, c))
        .unwrap();
    let mut planned: Vec<&str> = specs.iter().map(|s| s.method).collect();
    planned.dedup();
    // The methods the refusals name are the registry's that take a box.
    let mut named: Vec<&str> = demhom::core::case::SOLID_METHODS.split(", ").collect();
    let mut taking: Vec<&str> = methods
        .iter()
        .filter(|m| m.takes_dim(3))
        .map(|m| m.id())
        .collect();
    named.sort_unstable();
    taking.sort_unstable();
    assert_eq!(named, taking, "SOLID_METHODS against the registry");
    assert_eq!(
        planned,
        [
            "fft",
            "fem-voxel",
            "hashin",
            "mori-tanaka",
            "hs-lower",
            "hs-upper",
            "multipole"
        ],
        "planned methods on a box"
    );
}

/// The case JSON: a plane case keeps its `cell` key (so stored 2D records keep their
/// keys), a box case has `box`, and both read back to the same case.
#[test]
fn case_json_names_the_cell_or_the_box_and_round_trips() {
    let plane = Config::default().case(Problem::Thermal, 10.0).unwrap();
    let json = serde_json::to_value(&plane).unwrap();
    assert!(
        json.get("cell").is_some() && json.get("box").is_none(),
        "{json}"
    );
    let back: Case = serde_json::from_value(json).unwrap();
    assert_eq!(back, plane);
    let config = config(BoxMicrostructure::Fcc, 0.5, 16);
    let solid = config.case(Problem::Shear, 10.0).unwrap();
    let json = serde_json::to_value(&solid).unwrap();
    assert!(
        json.get("box").is_some() && json.get("cell").is_none(),
        "{json}"
    );
    let back: Case = serde_json::from_value(json).unwrap();
    assert_eq!(back, solid);
    assert_eq!(back.dim(), 3);
}

/// Bad boxes get clear errors: an array kind whose spheres are not on the lattice, a
/// fraction at or past touching, a missing fraction, and a grid that cannot fit in
/// memory (the message names a resolution that fits).
#[test]
fn bad_boxes_and_oversized_grids_are_refused() {
    let mut cell = Cell3d::cubic_array(CubicLattice::BodyCentred, 1.0, 0.3).unwrap();
    let mut geometry = cell.geometry.spheres().unwrap().clone();
    geometry.spheres[1] = Sphere {
        centre: [0.7, 0.75, 0.75],
        ..geometry.spheres[1]
    };
    cell.geometry = std::sync::Arc::new(BoxGeometry::Spheres(geometry));
    let message = cell.validate().unwrap_err().to_string();
    assert!(message.contains("bcc"), "{message}");
    // An extruded kind holds a plane section, and a plane section is no array.
    let mut mislabelled = cell.clone();
    mislabelled.microstructure = BoxMicrostructure::Extruded;
    let message = mislabelled.validate().unwrap_err().to_string();
    assert!(message.contains("extruded"), "{message}");
    let mut extruded = config(BoxMicrostructure::Sc, 0.3, 16);
    extruded.cell.extrude = true;
    let message = extruded.domain().unwrap_err().to_string();
    assert!(message.contains("already"), "{message}");
    let mut length_only = Config::default();
    length_only.cell.extrude_length = Some(1.0);
    let message = length_only.domain().unwrap_err().to_string();
    assert!(message.contains("--extrude"), "{message}");
    let touching = CubicLattice::FaceCentred.touching_fraction();
    let at_touching = config(BoxMicrostructure::Fcc, touching, 16);
    assert!(at_touching
        .domain()
        .unwrap_err()
        .to_string()
        .contains("touching"));
    let mut no_fraction = config(BoxMicrostructure::Sc, 0.3, 16);
    no_fraction.cell.fraction = None;
    assert!(no_fraction
        .domain()
        .unwrap_err()
        .to_string()
        .contains("--fraction"));
    // 4096^3 elastic voxels need terabytes.
    let huge = config(BoxMicrostructure::Sc, 0.3, 4096);
    let domain = huge.domain().unwrap();
    let request = Request {
        config: &huge,
        domain: &domain,
        method: "fft",
        problem: Problem::Shear,
        contrasts: &[10.0],
        seeds: &[],
        context: &RunContext::shared(),
    };
    let outcome = solve(&request, &mut sweep_runner).unwrap();
    let message = outcome.into_result().unwrap_err().to_string();
    assert!(
        message.contains("needs about") && message.contains("--resolution"),
        "{message}"
    );
    // A plane case is not a box: asking the plane cell of a box case is an error.
    let solid = Domain::Solid(Cell3d::cubic_array(CubicLattice::Simple, 1.0, 0.2).unwrap());
    assert!(solid.plane().is_err());
}

/// Random sphere boxes (`--microstructure spheres`, 16 spheres at f = 0.25, FFT at 24^3
/// composite voxels, c = 10): over four geometry seeds the conductivity tensor is
/// isotropic within its seed scatter (the mean of each difference of two diagonal terms
/// within three standard errors of zero), and a shift of the spheres by whole voxels
/// (3, 5 and 7 along x, y, z) leaves the tensor unchanged to 1e-9.
#[test]
fn random_sphere_boxes_are_isotropic_within_their_scatter_and_shift_by_voxels() {
    use demhom::stages::fft::FftMethod;
    let n = 24;
    let mut config = config(BoxMicrostructure::Spheres, 0.25, n);
    config.cell.spheres = 16;
    config.fft.box_grid.refine_check = false;
    let fft = FftMethod::new(config.fft.clone());
    let phases = config.clone();
    let tensor_of = |domain: Domain| -> Vec<Vec<f64>> {
        let case = phases.case_on(domain, Problem::Thermal, 10.0).unwrap();
        fft.solve(&case).unwrap().tensor.unwrap()
    };
    let mut differences = vec![Vec::new(); 3];
    for seed in 1..=4 {
        config.cell.geometry_seed = seed;
        let t = tensor_of(config.domain().unwrap());
        for (k, (a, b)) in [(0, 1), (1, 2), (0, 2)].into_iter().enumerate() {
            differences[k].push(t[a][a] - t[b][b]);
        }
    }
    for d in &differences {
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (d.len() - 1) as f64;
        let standard_error = (var / d.len() as f64).sqrt();
        assert!(
            mean.abs() <= 3.0 * standard_error,
            "anisotropy {d:?}: mean {mean:e}, standard error {standard_error:e}"
        );
    }
    config.cell.geometry_seed = 1;
    let Domain::Solid(cell) = config.domain().unwrap() else {
        panic!("a spheres box is a box");
    };
    let reference = tensor_of(Domain::Solid(cell.clone()));
    let mut shifted = cell.geometry.spheres().unwrap().clone();
    let side = shifted.periods[0];
    let h = side / n as f64;
    for s in &mut shifted.spheres {
        for (k, steps) in [3.0, 5.0, 7.0].into_iter().enumerate() {
            let x = s.centre[k] + steps * h;
            s.centre[k] = if x >= side { x - side } else { x };
        }
    }
    let moved = Cell3d {
        geometry: std::sync::Arc::new(BoxGeometry::Spheres(shifted)),
        ..cell
    };
    let t = tensor_of(Domain::Solid(moved));
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (t[i][j] - reference[i][j]).abs() <= 1e-9 * reference[0][0],
                "shifted {t:?} vs {reference:?}"
            );
        }
    }
}

/// A voxel image file (`--microstructure scan.npy`) is a box: the centre voxels of the
/// SC array at 24^3 written as a `.npy` of labels give, through the configuration, the
/// FFT tensor of the SC array solved on centre voxels at 24^3 to 1e-12; its three
/// mid-plane sections are the image's planes; a plane method refuses it.
#[test]
fn a_voxel_image_file_is_the_box_of_its_voxels() {
    use demhom::core::box_cell::{BoxCell, VoxelImage};
    use demhom::stages::fft::{FftMethod, PixelRule, VoxelGeometry};
    let n = 24;
    let voxels = VoxelGeometry::new(
        &BoxCell::cubic_array(CubicLattice::Simple, 1.0, 0.3).unwrap(),
        n,
    )
    .unwrap();
    let image = VoxelImage {
        shape: [n; 3],
        labels: voxels.centre_inside.iter().map(|&b| u8::from(b)).collect(),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sc.npy");
    demhom::stages::microstructure::volumes::write_npy(&path, &image).unwrap();
    let mut from_file = config(BoxMicrostructure::Sc, 0.3, n);
    from_file.cell.microstructure = demhom::core::microstructure::Microstructure::File.into();
    from_file.cell.file = Some(path);
    from_file.cell.cell_side = Some(1.0);
    from_file.fft.box_grid.voxels = PixelRule::Centre;
    from_file.fft.box_grid.refine_check = false;
    let mut array = config(BoxMicrostructure::Sc, 0.3, n);
    array.cell.side = 1.0;
    array.fft = from_file.fft.clone();
    let tensor = |config: &Config| {
        let case = config.case(Problem::Thermal, 10.0).unwrap();
        FftMethod::new(config.fft.clone())
            .solve(&case)
            .unwrap()
            .tensor
            .unwrap()
    };
    let (a, b) = (tensor(&from_file), tensor(&array));
    for i in 0..3 {
        for j in 0..3 {
            assert!(
                (a[i][j] - b[i][j]).abs() <= 1e-12 * b[0][0],
                "{a:?} vs {b:?}"
            );
        }
    }
    let Domain::Solid(cell) = from_file.domain().unwrap() else {
        panic!("a voxel image is a box");
    };
    assert_eq!(cell.microstructure, BoxMicrostructure::Voxels);
    let slice = cell.geometry.slice(0);
    let plane = slice.image().unwrap();
    assert_eq!((plane.nx, plane.ny), (n, n));
    for k in 0..n {
        for j in 0..n {
            assert_eq!(plane.label(j, k), image.labels[(k * n + j) * n + n / 2]);
        }
    }
    let message = from_file.cell.build().unwrap_err().to_string();
    assert!(message.contains("3D box"), "{message}");
}

/// The voxel fields of a box (`Method::fields`, FFT on the SC array at 16^3, c = 10):
/// shape (nz, ny, nx, components); the mean gradient or strain is the unit load to
/// 1e-10; the mean flux is -Lambda G and the mean stress C E, Lambda and C the answer's
/// tensor (to the solver tolerance, relative 1e-6); the fields obey the cubic symmetry
/// of the array (the heat flux along y is even in x and z about the sphere's centre, to
/// 1e-9 relative). The VTK file holds the same values: binary structured points of
/// 17^3 points, each component as a big-endian double array.
#[test]
fn box_fields_have_the_voxel_shape_the_load_as_mean_and_the_answer_as_mean_flux() {
    use demhom::core::fields::{vtk_bytes, FieldKind};
    use demhom::stages::fft::FftMethod;
    let n = 16;
    let mut config = config(BoxMicrostructure::Sc, 0.3, n);
    config.fft.box_grid.refine_check = false;
    config.fft.tolerance = 1e-10;
    let fft = FftMethod::new(config.fft.clone());
    let domain = config.domain().unwrap();
    let mean = |data: &[f64], width: usize, c: usize| {
        data.iter().skip(c).step_by(width).sum::<f64>() / (data.len() / width) as f64
    };
    for (problem, load, column) in [
        (Problem::Thermal, vec![0.0, 1.0, 0.0], 1),
        (Problem::Shear, vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0], 5),
    ] {
        let case = config.case_on(domain.clone(), problem, 10.0).unwrap();
        let answer = fft.solve(&case).unwrap();
        let fields = fft.fields(&case).unwrap();
        let (gradient, flux) = (&fields[0], &fields[1]);
        let width = load.len();
        assert_eq!(gradient.shape(), vec![n, n, n, width]);
        assert!(matches!(gradient.kind, FieldKind::Voxels { nz: 16, .. }));
        for (c, applied) in load.iter().enumerate() {
            assert!((mean(&gradient.data, width, c) - applied).abs() < 1e-10);
        }
        // The answer's tensor column of the load, in the field's sign and units.
        let tensor = answer.tensor.clone().unwrap();
        let sign = if problem == Problem::Thermal {
            -1.0
        } else {
            1.0
        };
        let scale = tensor[column][column].abs();
        for (c, row) in tensor.iter().enumerate() {
            let expected = sign * row[column];
            let got = mean(&flux.data, width, c);
            assert!(
                (got - expected).abs() < 1e-6 * scale,
                "{problem:?} component {c}: mean {got} against {expected}"
            );
        }
        if problem == Problem::Thermal {
            // The sphere sits at the box centre (voxel faces at k h, centre at n/2 h):
            // voxel i and n-1-i are mirror images in x and in z.
            let at = |x: usize, y: usize, z: usize| flux.data[((z * n + y) * n + x) * 3 + 1];
            let scale = at(n / 2, n / 2, n / 2).abs();
            for (x, y, z) in [(0, 3, 5), (2, 7, 1), (6, 11, 4)] {
                assert!((at(x, y, z) - at(n - 1 - x, y, z)).abs() < 1e-9 * scale);
                assert!((at(x, y, z) - at(x, y, n - 1 - z)).abs() < 1e-9 * scale);
            }
            let bytes = vtk_bytes(&fields, "sc").unwrap();
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.contains("DIMENSIONS 17 17 17") && text.contains("CELL_DATA 4096"));
            let head = b"SCALARS heat_flux_qy double 1\nLOOKUP_TABLE default\n";
            let at_data = bytes
                .windows(head.len())
                .position(|w| w == head)
                .expect("the qy array")
                + head.len();
            let read: Vec<f64> = bytes[at_data..at_data + 8 * n * n * n]
                .chunks_exact(8)
                .map(|b| f64::from_be_bytes(b.try_into().unwrap()))
                .collect();
            let written: Vec<f64> = flux.data.iter().skip(1).step_by(3).copied().collect();
            assert_eq!(read, written);
            assert!(text.contains("VECTORS heat_flux double"));
        }
    }
    // The voxel elements keep no fields: a clear refusal.
    let mut nodal = config.fft.clone();
    nodal.discretization = demhom::stages::fft::Discretization::Nodal;
    nodal.box_grid.scheme = demhom::stages::fft::Scheme::Cg;
    let case = config.case_on(domain, Problem::Thermal, 10.0).unwrap();
    let message = FftMethod::new(nodal).fields(&case).unwrap_err().to_string();
    assert!(message.contains("fourier"), "{message}");
}
