//! Short-fibre boxes (`--microstructure short-fibres`): the composite voxels of
//! spherocylinders checked against the exact voxels of spheres, the FFT answers against
//! the sphere box, a rotation of the box and the Wiener bounds, and the box through the
//! configuration and its JSON. Grids are CI sizes (<= 48^3).

use std::sync::Arc;

use demhom::app::config::Config;
use demhom::core::box_cell::{
    BoxCell, BoxGeometry, BoxMicrostructure, Cell3d, FibreBox, Sphere, Spherocylinder,
};
use demhom::core::case::{Domain, Problem};
use demhom::core::method::Method;
use demhom::stages::analytic::Analytic;
use demhom::stages::fft::voxels::VoxelGeometry;
use demhom::stages::fft::FftMethod;
use demhom::stages::microstructure::fibres::FibreOrientation;

/// The FFT's thermal tensor of `geometry` (kind `kind`) at contrast `c` on an n^3 grid,
/// over the matrix conductivity k_m.
fn tensor(kind: BoxMicrostructure, geometry: BoxGeometry, n: usize, c: f64) -> Vec<Vec<f64>> {
    let mut config = Config::default();
    config.fft.box_grid.resolution = n;
    config.fft.box_grid.refine_check = false;
    tensor_by(&FftMethod::new(config.fft.clone()), kind, geometry, c)
}

/// The thermal tensor of `method` on `geometry` at contrast `c`, over k_m.
fn tensor_by(
    method: &dyn Method,
    kind: BoxMicrostructure,
    geometry: BoxGeometry,
    c: f64,
) -> Vec<Vec<f64>> {
    let cell = Cell3d {
        microstructure: kind,
        geometry: Arc::new(geometry),
    };
    cell.validate().unwrap();
    let case = Config::default()
        .case_on(Domain::Solid(cell), Problem::Thermal, c)
        .unwrap();
    let k_m = case.matrix.conductivity;
    let tensor = method.solve(&case).unwrap().tensor.unwrap();
    tensor
        .iter()
        .map(|row| row.iter().map(|v| v / k_m).collect())
        .collect()
}

fn spheres() -> Vec<Sphere> {
    vec![
        Sphere {
            centre: [0.31, 0.52, 0.47],
            radius: 0.19,
        },
        Sphere {
            centre: [0.93, 0.08, 0.88],
            radius: 0.12,
        },
    ]
}

/// A fibre of aspect 1 is a sphere. Its composite voxels (exact chords along x averaged
/// over 24 x 24 lines per voxel) match the exact sphere-box volumes to 1e-2 in the worst
/// voxel (4.3e-3 measured) and 1e-6 in the mean (1e-7), with the same centre-inside map;
/// its FFT tensor at c = 10 on 32^3 matches the sphere box's to 1e-4 of k_m (4e-5
/// measured, against a discretization error of about 1e-3 at this grid).
#[test]
fn fibres_of_aspect_one_voxelize_and_solve_as_their_spheres() {
    let sphere_box = BoxCell {
        periods: [1.0; 3],
        spheres: spheres(),
    };
    let fibre_box = FibreBox {
        periods: [1.0; 3],
        fibres: spheres()
            .iter()
            .map(|s| Spherocylinder {
                centre: s.centre,
                axis: [0.6, 0.0, 0.8],
                half_length: 0.0,
                radius: s.radius,
            })
            .collect(),
    };
    for n in [32, 48] {
        let exact = VoxelGeometry::new(&sphere_box, n).unwrap();
        let lines = VoxelGeometry::of_fibres(&fibre_box, n).unwrap();
        let worst = exact
            .fraction
            .iter()
            .zip(&lines.fraction)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let mean = |g: &VoxelGeometry| g.fraction.iter().sum::<f64>() / g.fraction.len() as f64;
        assert!(worst < 1e-2, "worst voxel {worst:e} at {n}");
        assert!((mean(&lines) - mean(&exact)).abs() < 1e-6, "mean at {n}");
        assert_eq!(exact.centre_inside, lines.centre_inside);
    }
    let n = 32;
    let a = tensor(
        BoxMicrostructure::Spheres,
        BoxGeometry::Spheres(sphere_box),
        n,
        10.0,
    );
    let b = tensor(
        BoxMicrostructure::ShortFibres,
        BoxGeometry::Fibres(fibre_box),
        n,
        10.0,
    );
    for i in 0..3 {
        for j in 0..3 {
            assert!((a[i][j] - b[i][j]).abs() < 1e-4, "{a:?} vs {b:?}");
        }
    }
}

/// The configured RSA box of `orientation` (40 fibres of aspect 5 at f = 0.15, gap 0.2
/// radii, seed 2).
fn rsa_box(orientation: FibreOrientation) -> Cell3d {
    let mut config = Config::default();
    config.cell.microstructure = BoxMicrostructure::ShortFibres.into();
    config.cell.fraction = Some(0.15);
    config.cell.fibres = 40;
    config.cell.aspect = 5.0;
    config.cell.orientation = orientation;
    config.cell.min_gap = 0.2;
    config.cell.geometry_seed = 2;
    let Domain::Solid(cell) = config.domain().unwrap() else {
        panic!("short fibres make a box");
    };
    cell
}

/// Rotating a box of aligned fibres (along z) by the cyclic change of axes
/// (x, y, z) -> (z, x, y) turns its fibres along x, parallel to the voxelization's
/// lines instead of across them: the FFT tensor is the rotated tensor to 2e-4 of k_m
/// (7e-5 measured) at c = 10 on 48^3. The box's JSON reads back as the same box.
#[test]
fn a_rotated_fibre_box_gives_the_rotated_tensor_and_json_round_trips() {
    let cell = rsa_box(FibreOrientation::Aligned);
    let text = serde_json::to_string(&cell).unwrap();
    let back: Cell3d = serde_json::from_str(&text).unwrap();
    assert_eq!(back, cell);
    let BoxGeometry::Fibres(fibres) = &*cell.geometry else {
        panic!("a short-fibre box holds fibres");
    };
    let rotate = |p: [f64; 3]| [p[2], p[0], p[1]];
    let rotated = FibreBox {
        periods: rotate(fibres.periods),
        fibres: fibres
            .fibres
            .iter()
            .map(|f| Spherocylinder {
                centre: rotate(f.centre),
                axis: rotate(f.axis),
                ..*f
            })
            .collect(),
    };
    let n = 48;
    let k = tensor(
        BoxMicrostructure::ShortFibres,
        (*cell.geometry).clone(),
        n,
        10.0,
    );
    let r = tensor(
        BoxMicrostructure::ShortFibres,
        BoxGeometry::Fibres(rotated),
        n,
        10.0,
    );
    // New axis a is old axis old[a].
    let old = [2, 0, 1];
    for a in 0..3 {
        for b in 0..3 {
            assert!(
                (r[a][b] - k[old[a]][old[b]]).abs() < 2e-4,
                "rotated {r:?} vs {k:?}"
            );
        }
    }
}

/// Physics of the RSA boxes at c = 10 on 40^3: along every axis the conductivity lies
/// within the Wiener bounds (harmonic and arithmetic means); aligned fibres conduct
/// best along z, by more than 10 %; planar fibres conduct better in the x-y plane than
/// across it; the random box is nearly isotropic (each diagonal within 10 % of the
/// mean, the scatter of 40 fibres); the three orientations hold the same fraction.
/// Maxwell-Garnett of spheroids of the fibres' aspect and axes (`hashin`) is within 5 %
/// of the FFT along every axis (at most 2.6 % measured: a model, and spherocylinders
/// are not spheroids).
#[test]
fn fibre_orientation_sets_the_anisotropy_within_the_wiener_bounds() {
    let c = 10.0;
    let f = 0.15;
    let (harmonic, arithmetic) = (1.0 / (1.0 - f + f / c), 1.0 - f + f * c);
    for orientation in [
        FibreOrientation::Aligned,
        FibreOrientation::Planar,
        FibreOrientation::Random,
    ] {
        let cell = rsa_box(orientation);
        assert!((cell.fraction() - f).abs() < 1e-12);
        let k = tensor(
            BoxMicrostructure::ShortFibres,
            (*cell.geometry).clone(),
            40,
            c,
        );
        let d = [k[0][0], k[1][1], k[2][2]];
        let mg = tensor_by(
            &Analytic::Hashin,
            BoxMicrostructure::ShortFibres,
            (*cell.geometry).clone(),
            c,
        );
        for a in 0..3 {
            assert!((mg[a][a] - d[a]).abs() < 0.05 * d[a], "{mg:?} vs {d:?}");
        }
        assert!(d.iter().all(|&v| v > harmonic && v < arithmetic), "{d:?}");
        let mean = d.iter().sum::<f64>() / 3.0;
        match orientation {
            FibreOrientation::Aligned => assert!(d[2] > 1.1 * d[0].max(d[1]), "{d:?}"),
            FibreOrientation::Planar => assert!(d[0].min(d[1]) > d[2], "{d:?}"),
            FibreOrientation::Random => {
                assert!(d.iter().all(|v| (v - mean).abs() < 0.1 * mean), "{d:?}")
            }
        }
    }
}
