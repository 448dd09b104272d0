//! Solution fields of the FFT and DEM methods (`Method::fields`): shapes, the mean of a
//! periodic field against the applied load, exact fields of homogeneous cells and
//! lattices, the walled DEM temperatures, the answer of the field solve against `solve`,
//! and the clear refusals.

use demhom::app::config::Config;
use demhom::app::registry::find;
use demhom::core::case::{Case, Cell, Effective, Microstructure, Problem, TopEdge};
use demhom::core::fields::{FieldKind, Fields};
use demhom::core::method::Method;
use demhom::core::microstructure::{Circle, PeriodicCell};
use demhom::stages::dem::elastic::calibration::params;
use demhom::stages::dem::elastic::DemElastic;
use demhom::stages::dem::elastic::{periodic_stiffness, Lattice, SectionRule};
use demhom::stages::dem::thermal::DemThermal;
use demhom::stages::fft::{Discretization, FftConfig, FftMethod, Scheme, Stopping};
use demhom::stages::packing::{PackingBoundary, PackingStats, PeriodicPacking};
use demhom::stages::tessellation::tessellate_periodic;

const TENSION: Problem = Problem::Tension {
    top: TopEdge::Plane,
};
const PROBLEMS: [Problem; 3] = [Problem::Thermal, TENSION, Problem::Shear];

fn fft(resolution: usize, scheme: Scheme) -> FftMethod {
    FftMethod::new(FftConfig {
        resolution,
        scheme,
        ..FftConfig::default()
    })
}

/// max |a - b| over max |b|.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().map(|v| v.abs()).fold(0.0, f64::max);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

fn by_name<'a>(fields: &'a [Fields], name: &str) -> &'a Fields {
    fields
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no field {name}"))
}

fn centres(f: &Fields) -> &[[f64; 2]] {
    match &f.kind {
        FieldKind::Particles { centres, .. } => centres,
        _ => panic!("{}: not a particle field", f.name),
    }
}

/// The answer of the field solve is the answer of `solve`, bit for bit (the run time
/// of the FFT left aside).
fn assert_same_answer(a: &Effective, b: &Effective) {
    assert_eq!(a.values, b.values);
    assert_eq!(a.tensor, b.tensor);
    let strip = |e: &Effective| {
        let mut x = e.info.extra.clone();
        x.remove("seconds");
        x
    };
    assert_eq!(strip(a), strip(b));
}

/// Two fibres off centre in a rectangle: no symmetry, so every unit load is solved and
/// the answer reads the full tensor.
fn rectangle_cell(side: f64) -> Cell {
    let circle = |x: f64, y: f64, r: f64| Circle {
        centre: [x * side, y * side],
        radius: r * side,
    };
    let circles = vec![circle(0.3, 0.35, 0.18), circle(0.75, 0.6, 0.12)];
    let geometry = PeriodicCell::with_circles(side, 0.8 * side, circles);
    Cell::new(Microstructure::Random, geometry, 1.0)
}

/// The mean flux or stress the answer implies for the field's load: the tensor column
/// (W/(m K) or Voigt Pa), or for the centred fibre the diagnostics of its one load.
fn answer_column(case: &Case, eff: &Effective) -> Vec<f64> {
    let column = match case.problem {
        Problem::Thermal => 1,
        Problem::Shear => 2,
        _ => 0,
    };
    match (&eff.tensor, case.problem) {
        (Some(t), _) => t.iter().map(|row| row[column]).collect(),
        (None, Problem::Shear) => vec![eff.info.extra["c16"], 0.0, eff.info.extra["c66"]],
        (None, _) => vec![
            eff.info.extra["c11"],
            eff.info.extra["c12"],
            eff.info.extra["c16"],
        ],
    }
}

/// Every scheme, the centred fibre and an asymmetric rectangle, every problem at
/// contrast 10 (N = 32): the gradient or strain field is (ny, nx, components), its mean
/// is the applied load to 1e-10 (the fluctuation has zero mean; Eyre-Milton's recovered
/// strain is shifted by its compatibility defect, the others are exact: measured 2e-15),
/// and the flux or stress field's mean is the column of the answer's tensor to 1e-12
/// relative (heat flux q = -lambda grad T: minus the column; measured 2e-15). A CG full
/// tensor is the two-iterate one (the energies of pairs of loads' iterates), which the
/// mean flux of one iterate approaches to within the energy norm of its error: there the
/// two agree to 2 sqrt(stated energy bound) (measured 1.1e-5 at the bound 1e-6).
#[test]
fn fft_fields_have_the_grid_shape_the_mean_of_the_load_and_the_answer() {
    let config = Config::default();
    let side = config.cell().unwrap().lx();
    let (mut worst_mean, mut worst_flux) = (0.0f64, 0.0f64);
    for scheme in [Scheme::EyreMilton, Scheme::Basic, Scheme::Cg] {
        for cell in [config.cell().unwrap(), rectangle_cell(side)] {
            for problem in PROBLEMS {
                let case = config.case_on(&cell, problem, 10.0).unwrap();
                let method = fft(32, scheme);
                let (eff, fields) = method.solve_with_fields(&case).unwrap();
                assert_same_answer(&eff, &method.solve(&case).unwrap());
                assert_eq!(method.fields(&case).unwrap(), fields);
                let (gradient, flux) = match problem {
                    Problem::Thermal => (
                        by_name(&fields, "temperature_gradient"),
                        by_name(&fields, "heat_flux"),
                    ),
                    _ => (by_name(&fields, "strain"), by_name(&fields, "stress")),
                };
                let FieldKind::Grid { nx, ny, lx, ly } = gradient.kind else {
                    panic!("a grid field")
                };
                assert_eq!((lx, ly), (cell.lx(), cell.ly()));
                assert_eq!(nx, 32);
                assert_eq!(ny, if cell.is_square() { 32 } else { 25 });
                let width = if problem == Problem::Thermal { 2 } else { 3 };
                for f in [gradient, flux] {
                    assert_eq!(f.shape(), vec![ny, nx, width]);
                    assert_eq!(f.data.len(), ny * nx * width);
                    assert_eq!(f.components.len(), width);
                }
                let load = &gradient.load;
                let expected = match problem {
                    Problem::Thermal => vec![0.0, 1.0],
                    Problem::Shear => vec![0.0, 0.0, 1.0],
                    _ => vec![1.0, 0.0, 0.0],
                };
                assert_eq!(load, &expected);
                let mean_error = rel(&gradient.mean(), load);
                assert!(mean_error < 1e-10, "{scheme:?} {problem:?}: {mean_error:e}");
                let mut column = answer_column(&case, &eff);
                if problem == Problem::Thermal {
                    column.iter_mut().for_each(|v| *v = -*v);
                }
                let flux_error = rel(&flux.mean(), &column);
                let allowed = match (scheme, &eff.tensor) {
                    (Scheme::Cg, Some(_)) => 2.0 * eff.info.extra["stopping_energy_error"].sqrt(),
                    _ => 1e-12,
                };
                assert!(
                    flux_error < allowed,
                    "{scheme:?} {problem:?}: {flux_error:e} (allowed {allowed:e})"
                );
                worst_mean = worst_mean.max(mean_error);
                worst_flux = worst_flux.max(flux_error);
            }
        }
    }
    eprintln!("fft fields: mean - load {worst_mean:.1e}, mean flux - answer {worst_flux:.1e}");
}

/// The three schemes solve one problem, so at a tight tolerance (1e-10) their pixel
/// fields agree pixel by pixel: Eyre-Milton's strain, recovered from its variable
/// w = s + C0 e, against the basic scheme's and CG's strain iterate, to 1e-9 of the
/// largest value, and likewise the stress (measured 6e-12).
#[test]
fn fft_fields_of_the_three_schemes_agree() {
    let config = Config::default();
    let cell = rectangle_cell(config.cell().unwrap().lx());
    for problem in [Problem::Thermal, Problem::Shear] {
        let case = config.case_on(&cell, problem, 10.0).unwrap();
        let solve = |scheme| {
            FftMethod::new(FftConfig {
                resolution: 32,
                scheme,
                tolerance: 1e-10,
                // Fields converge with the residual (the energy rule bounds the values).
                stopping: Stopping::Equilibrium,
                ..FftConfig::default()
            })
            .fields(&case)
            .unwrap()
        };
        let em = solve(Scheme::EyreMilton);
        for other in [Scheme::Basic, Scheme::Cg] {
            let f = solve(other);
            for k in 0..2 {
                let error = rel(&em[k].data, &f[k].data);
                eprintln!(
                    "{problem:?} {} eyre-milton - {other:?}: {error:.1e}",
                    f[k].name
                );
                assert!(
                    error < 1e-9,
                    "{problem:?} {other:?} {}: {error:e}",
                    f[k].name
                );
            }
        }
    }
}

/// Contrast 1: the field is uniform and equals the load to round-off (1e-13 relative),
/// the flux -lambda_m G and the stress C E of the matrix.
#[test]
fn fft_fields_of_the_homogeneous_cell_are_the_load() {
    let config = Config::default();
    let side = config.cell().unwrap().lx();
    for scheme in [Scheme::EyreMilton, Scheme::Basic, Scheme::Cg] {
        for problem in PROBLEMS {
            let case = config.case_on(rectangle_cell(side), problem, 1.0).unwrap();
            let fields = fft(20, scheme).fields(&case).unwrap();
            let m = &case.matrix;
            let (e, nu) = (m.young, m.poisson);
            let plane = |v: [f64; 3]| {
                let f = e / (1.0 - nu * nu);
                vec![
                    f * (v[0] + nu * v[1]),
                    f * (nu * v[0] + v[1]),
                    0.5 * f * (1.0 - nu) * v[2],
                ]
            };
            let (load, flux): (Vec<f64>, Vec<f64>) = match problem {
                Problem::Thermal => (vec![0.0, 1.0], vec![0.0, -m.conductivity]),
                Problem::Shear => (vec![0.0, 0.0, 1.0], plane([0.0, 0.0, 1.0])),
                _ => (vec![1.0, 0.0, 0.0], plane([1.0, 0.0, 0.0])),
            };
            for (f, expected) in [(&fields[0], &load), (&fields[1], &flux)] {
                let uniform: Vec<f64> = expected
                    .iter()
                    .cycle()
                    .take(f.data.len())
                    .copied()
                    .collect();
                let error = rel(&f.data, &uniform);
                assert!(
                    error < 1e-13,
                    "{scheme:?} {problem:?} {}: {error:e}",
                    f.name
                );
            }
        }
    }
}

/// The finite-difference discretizations give no fields (a clear error), nor does a
/// method without fields.
#[test]
fn methods_without_fields_say_so() {
    let config = Config::default();
    let case = config.case(Problem::Thermal, 10.0).unwrap();
    let rotated = FftMethod::new(FftConfig {
        resolution: 16,
        scheme: Scheme::Cg,
        discretization: Discretization::Rotated,
        ..FftConfig::default()
    });
    let e = rotated.fields(&case).unwrap_err().to_string();
    assert!(e.contains("fourier discretization only"), "{e}");
    let hashin = find(&config, "hashin", &Problem::Thermal).unwrap();
    let e = hashin.fields(&case).unwrap_err().to_string();
    assert!(e.contains("`hashin` gives no fields"), "{e}");
}

fn dem_config(particles: usize, boundary: PackingBoundary) -> Config {
    let mut config = Config::default();
    config.packing.particles = particles;
    config.packing.boundary = boundary;
    config
}

fn dem_thermal(config: &Config) -> DemThermal {
    DemThermal::new(
        config.dem_thermal.clone(),
        config.packing.clone(),
        &config.homogeneous_test,
    )
}

/// Between walls (300 particles): the temperatures lie between the imposed ones
/// (a network of positive conductances has no inner extremum) at contrast 10; on the
/// homogeneous packing they are the linear profile t_bottom + Delta T y / L, which the
/// wall faces reproduce exactly, to 1e-9 Delta T (measured 1.5e-15).
#[test]
fn dem_wall_temperatures_lie_between_the_walls_and_are_linear_when_homogeneous() {
    let config = dem_config(300, PackingBoundary::Walls);
    let method = dem_thermal(&config);
    let test = &config.homogeneous_test;
    let (lo, hi) = (test.t_bottom, test.t_top);
    for contrast in [10.0, 1.0] {
        let case = config.case(Problem::Thermal, contrast).unwrap();
        let (eff, fields) = method.solve_with_fields(&case).unwrap();
        assert_same_answer(&eff, &method.solve(&case).unwrap());
        let t = by_name(&fields, "temperature");
        assert_eq!(t.shape(), vec![300, 1]);
        assert_eq!(t.load, vec![lo, hi]);
        assert_eq!(by_name(&fields, "heat_flux").shape(), vec![300, 2]);
        let slack = 1e-12 * (hi - lo);
        assert!(t.data.iter().all(|&v| v >= lo - slack && v <= hi + slack));
        if contrast == 1.0 {
            let side = case.plane().unwrap().lx();
            let linear: Vec<f64> = centres(t)
                .iter()
                .map(|c| lo + (hi - lo) * c[1] / side)
                .collect();
            let error = t
                .data
                .iter()
                .zip(&linear)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                / (hi - lo);
            eprintln!("walls, homogeneous: linear to {error:.1e} Delta T");
            assert!(error < 1e-9, "{error:e}");
        }
    }
}

/// Periodic (300 particles): on the homogeneous network the fluctuation vanishes and
/// T = G.x for G = (0, 1) K/m to 1e-12 G L (measured 4e-16); at contrast 10 the answer
/// is that of `solve` and the fibres perturb the field.
#[test]
fn dem_periodic_temperatures_are_the_gradient_times_the_position_when_homogeneous() {
    let config = dem_config(300, PackingBoundary::Periodic);
    let method = dem_thermal(&config);
    for contrast in [1.0, 10.0] {
        let case = config.case(Problem::Thermal, contrast).unwrap();
        let (eff, fields) = method.solve_with_fields(&case).unwrap();
        assert_same_answer(&eff, &method.solve(&case).unwrap());
        let t = by_name(&fields, "temperature");
        assert_eq!(t.shape(), vec![300, 1]);
        assert_eq!(t.load, vec![0.0, 1.0]);
        let side = case.plane().unwrap().ly();
        let error = t
            .data
            .iter()
            .zip(centres(t))
            .map(|(v, c)| (v - c[1]).abs())
            .fold(0.0, f64::max)
            / side;
        eprintln!("periodic, contrast {contrast}: |T - G.x| / (G L) = {error:.1e}");
        if contrast == 1.0 {
            assert!(error < 1e-12, "{error:e}");
        } else {
            assert!(error > 1e-6, "the fibres perturb the field: {error:e}");
        }
    }
}

/// The homogeneous periodic beam lattice of a hexagonal array of equal particles: every
/// particle is a centre of symmetry of the lattice, so u = E x with zero rotations is
/// the exact solution for every macroscopic strain, to 1e-10 |E| L (measured 1e-16).
#[test]
fn dem_periodic_displacement_of_the_homogeneous_hexagonal_lattice_is_the_strain_times_the_position()
{
    let (columns, rows) = (8usize, 8usize);
    let h = 1e-3;
    let row = h * 3f64.sqrt() / 2.0;
    let lengths = [columns as f64 * h, rows as f64 * row];
    let mut centres = Vec::new();
    for j in 0..rows {
        for i in 0..columns {
            let shift = if j % 2 == 0 { 0.25 } else { 0.75 };
            centres.push([(i as f64 + shift) * h, (j as f64 + 0.5) * row]);
        }
    }
    let n = centres.len();
    let packing = PeriodicPacking {
        lengths,
        centres,
        radii: vec![0.45 * h; n],
        stats: PackingStats::default(),
    };
    let network = tessellate_periodic(&packing).unwrap();
    assert_eq!(network.bonds.len(), 3 * n, "six neighbours each");
    let fibre = Circle {
        centre: [0.5 * lengths[0], 0.5 * lengths[1]],
        radius: 0.1 * h,
    };
    let cell = Cell::new(
        Microstructure::Random,
        PeriodicCell::with_circles(lengths[0], lengths[1], vec![fibre]),
        1.0,
    );
    let lattice = Lattice::new(&network, &cell, &params(0.5, 1e10, SectionRule::Radii)).unwrap();
    let k = periodic_stiffness(&lattice, lengths).unwrap();
    let strain = [
        |x: [f64; 2]| [x[0], 0.0],
        |x: [f64; 2]| [0.0, x[1]],
        |x: [f64; 2]| [0.5 * x[1], 0.5 * x[0]],
    ];
    for (column, e) in strain.iter().enumerate() {
        let u = &k.displacements[column];
        assert_eq!(u.len(), 3 * n);
        let mut error = 0.0f64;
        for (p, x) in lattice.centres.iter().enumerate() {
            let exact = e(*x);
            error = error
                .max((u[3 * p] - exact[0]).abs())
                .max((u[3 * p + 1] - exact[1]).abs())
                .max((u[3 * p + 2]).abs() * h);
        }
        let error = error / lengths[0];
        eprintln!("hexagonal lattice, strain column {column}: {error:.1e} |E| L");
        assert!(error < 1e-10, "column {column}: {error:e}");
    }
}

/// The elastic DEM through the method (300 particles, contrast 10): periodic and
/// between walls, the displacement field has one row per particle, the answer is that
/// of `solve`; between walls the imposed displacements hold exactly (u_x = delta on the
/// loaded edge, 0 on the opposite one) and the Love-Weber stress is given.
#[test]
fn dem_elastic_fields_through_the_method() {
    for boundary in [PackingBoundary::Periodic, PackingBoundary::Walls] {
        let config = dem_config(300, boundary);
        let method = DemElastic::new(config.packing.clone(), config.dem_elastic.clone());
        for problem in [TENSION, Problem::Shear] {
            let case = config.case(problem, 10.0).unwrap();
            let (eff, fields) = method.solve_with_fields(&case).unwrap();
            assert_same_answer(&eff, &method.solve(&case).unwrap());
            let u = by_name(&fields, "displacement");
            assert_eq!(u.shape(), vec![300, 3]);
            assert_eq!(u.components, ["ux", "uy", "rotation"]);
            if boundary == PackingBoundary::Periodic {
                let expected = if problem == TENSION {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 0.0, 1.0]
                };
                assert_eq!(u.load, expected);
            } else {
                let delta = config.dem_elastic.strain * case.plane().unwrap().lx();
                assert_eq!(u.load, vec![delta]);
                let ux: Vec<f64> = u.component(0).collect();
                assert!(ux.iter().filter(|&&v| v == delta).count() >= 3);
                assert!(ux.iter().filter(|&&v| v == 0.0).count() >= 3);
                assert_eq!(by_name(&fields, "stress").shape(), vec![300, 3]);
            }
        }
    }
}
