//! Extruded plane cells (`--extrude`): the box of aligned fibres whose every z section is
//! the plane cell. Its fields do not depend on z, so the 3D solvers must give the plane
//! answer in the plane, and along the fibres the parallel (Voigt) mean, exactly:
//! - thermal, by the `fft` and `fem-voxel` methods: the in-plane 2x2 block of the 3D
//!   tensor equals the 2D tensor of the same method at the same in-plane resolution to
//!   1e-9, and lambda_zz = (1 - f) + f c to 1e-12;
//! - elastic, with the solvers themselves: the in-plane block of the 3D stiffness equals
//!   the 2D stiffness of the plane-strain phases (2D bulk modulus lambda + mu) to 1e-9,
//!   Fourier and voxel elements alike.

use demhom::app::config::Config;
use demhom::app::solve::{solve, sweep_runner, Request};
use demhom::core::box_cell::BoxGeometry;
use demhom::core::case::{Domain, Problem};
use demhom::core::context::RunContext;
use demhom::core::microstructure::Microstructure;
use demhom::stages::fft::nodal::{NodalLaws, NodalSolver};
use demhom::stages::fft::{
    FibreGeometry, Iso, PixelMap, PixelRule, Scheme, SolveOptions, Solver, Stopping, VoxelGeometry,
};

/// The configuration of the plane cell `kind` at fraction `f`, extruded or not, with
/// the FFT settings of a tight comparison: N = 32 in 2D and 3D, composite pixels, CG to
/// 1e-11, every unit load.
fn config(kind: Microstructure, f: f64, extrude: bool) -> Config {
    let mut config = Config::default();
    config.cell.microstructure = kind.into();
    config.cell.fraction = Some(f);
    config.cell.extrude = extrude;
    config.fft.resolution = 32;
    config.fft.box_grid.resolution = 32;
    config.fft.pixels = PixelRule::Composite;
    config.fft.box_grid.voxels = PixelRule::Composite;
    config.fft.scheme = Scheme::Cg;
    config.fft.tolerance = 1e-11;
    config.fft.full_tensor = true;
    config.fft.box_grid.refine_check = false;
    config
}

/// The tensor of the thermal answer of `method` on the configured cell at `contrast`.
fn tensor(config: &Config, method: &str, contrast: f64) -> Vec<Vec<f64>> {
    let domain = config.domain().unwrap();
    let request = Request {
        config,
        domain: &domain,
        method,
        problem: Problem::Thermal,
        contrasts: &[contrast],
        seeds: &[],
        context: &RunContext::shared(),
    };
    let lines = solve(&request, &mut sweep_runner)
        .unwrap()
        .into_result()
        .unwrap();
    serde_json::from_value(lines[0]["tensor"].clone()).unwrap()
}

#[test]
fn an_extruded_cell_conducts_as_its_plane_cell_across_and_in_parallel_along() {
    for (kind, f) in [
        (Microstructure::SquareArray, 0.4),
        (Microstructure::Hexagonal, 0.5),
    ] {
        for method in ["fft", "fem-voxel"] {
            for c in [0.1, 10.0] {
                let plane = tensor(&config(kind, f, false), method, c);
                let solid = tensor(&config(kind, f, true), method, c);
                let what = format!("{} f = {f}, {method}, c = {c}", kind.name());
                for i in 0..2 {
                    for j in 0..2 {
                        let gap = (solid[i][j] - plane[i][j]).abs();
                        assert!(
                            gap <= 1e-9 * plane[1][1],
                            "{what}: 3D {} vs 2D {} at ({i}, {j})",
                            solid[i][j],
                            plane[i][j]
                        );
                    }
                    assert!(solid[i][2].abs() <= 1e-12 && solid[2][i].abs() <= 1e-12);
                }
                let parallel = (1.0 - f) + f * c;
                assert!(
                    (solid[2][2] - parallel).abs() <= 1e-12 * parallel,
                    "{what}: lambda_zz {} vs (1 - f) + f c = {parallel}",
                    solid[2][2]
                );
            }
        }
    }
}

#[test]
fn an_extruded_cell_is_stiff_as_its_plane_strain_cell_in_the_plane() {
    let config = config(Microstructure::Hexagonal, 0.5, true);
    let Domain::Solid(cell) = config.domain().unwrap() else {
        panic!("an extruded cell is a box");
    };
    let BoxGeometry::Prism(prism) = &*cell.geometry else {
        panic!("an extruded cell is a prism");
    };
    let section = config.cell.build().unwrap();
    let n = 32;
    let options = SolveOptions {
        scheme: Scheme::Cg,
        stopping: Stopping::Energy,
        tolerance: 1e-11,
        max_iterations: 10_000,
    };
    let (matrix, fibre) = ((3.0e9, 0.35), (70.0e9, 0.22));
    let solid = [matrix, fibre].map(|(e, nu)| Iso::elastic_3d(e, nu));
    // Plane strain: the 2D bulk modulus is lambda + mu = K + mu / 3.
    let plane = solid.map(|p| Iso {
        k: p.k + p.mu / 3.0,
        mu: p.mu,
    });
    let pixels = FibreGeometry::new(&section, n).unwrap();
    let voxels = VoxelGeometry::of_prism(prism, n).unwrap();
    let (nx, ny) = (pixels.nx, pixels.ny);
    // Fourier discretization, composite pixels and voxels.
    let map2 =
        PixelMap::<3>::from_geometry(&pixels, plane[0], plane[1], PixelRule::Composite).unwrap();
    let c2 = Solver::<3>::rectangular(nx, ny, Scheme::Cg)
        .unwrap()
        .effective_tensor(&map2, &options)
        .unwrap()
        .tensor;
    let map3 =
        PixelMap::<6, 3>::from_voxels(&voxels, solid[0], solid[1], PixelRule::Composite).unwrap();
    let c3 = Solver::<6, 3>::with_shape(voxels.shape, Scheme::Cg)
        .unwrap()
        .effective_tensor(&map3, &options)
        .unwrap()
        .tensor;
    assert_in_plane_block(&c2, &c3, "Fourier");
    // Voxel elements, composite laws of the quadrants and octants at 2N.
    let quadrants = FibreGeometry::new(&section, 2 * n).unwrap();
    let octants = VoxelGeometry::of_prism(prism, 2 * n).unwrap();
    let laws2 =
        NodalLaws::<3>::from_geometry(&pixels, Some(&quadrants), &plane, PixelRule::Composite)
            .unwrap();
    let e2 = NodalSolver::<3, 2>::new(nx, ny)
        .unwrap()
        .effective_tensor(&laws2, &options)
        .unwrap()
        .tensor;
    let laws3 =
        NodalLaws::<6, 3>::from_voxels(&voxels, Some(&octants), &solid, PixelRule::Composite)
            .unwrap();
    let e3 = NodalSolver::<6, 3, 3>::with_shape(voxels.shape)
        .unwrap()
        .effective_tensor(&laws3, &options)
        .unwrap()
        .tensor;
    assert_in_plane_block(&e2, &e3, "voxel elements");
}

/// The Mandel in-plane block (xx, yy, xy) of the 3D stiffness `c3` (order xx, yy, zz,
/// yz, xz, xy) equals the 2D stiffness `c2` (xx, yy, xy) to 1e-9 of C11.
fn assert_in_plane_block(c2: &[[f64; 3]; 3], c3: &[[f64; 6]; 6], what: &str) {
    let index = [0, 1, 5];
    for i in 0..3 {
        for j in 0..3 {
            let gap = (c3[index[i]][index[j]] - c2[i][j]).abs();
            assert!(
                gap <= 1e-9 * c2[0][0],
                "{what}: 3D {} vs plane strain {} at ({i}, {j})",
                c3[index[i]][index[j]],
                c2[i][j]
            );
        }
    }
}
