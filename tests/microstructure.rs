//! The periodic microstructure (`core::microstructure`), its generators and its file
//! readers (`stages::microstructure`).
//!
//! Tolerances used below:
//! - `FRACTION_RTOL = 1e-12` for a fraction computed from circles: the generators derive
//!   the radius from the fraction by one square root, and the fraction back by a few
//!   products and one sum over at most a few hundred equal terms, each step a relative
//!   rounding of about 1e-16, so the error is below 1e-13; 1e-12 leaves a margin.
//! - `GAP_RTOL = 1e-12` on the smallest centre distance 2 r (1 + g/2): the random
//!   generator grows its hard cores 1e-9 (relative) beyond that distance, and converting
//!   the box units to metres and taking the minimum image costs a few roundings of order
//!   1e-16 of the cell side, so the bound holds with 1e-9 to spare; 1e-12 only absorbs
//!   rounding in the test's own arithmetic.

use std::path::Path;

use demhom::core::case::Microstructure;
use demhom::core::error::Error;
use demhom::core::microstructure::{Circle, PeriodicCell, PhaseImage, INCLUSION, MATRIX};
use demhom::stages::microstructure::files::{self, ImageReading, PixelScale};
use demhom::stages::microstructure::{
    hexagonal, hexagonal_touching_fraction, random, square_array, RandomFibres,
};

const FRACTION_RTOL: f64 = 1e-12;
const GAP_RTOL: f64 = 1e-12;
const PI: f64 = std::f64::consts::PI;

fn circles(cell: &PeriodicCell) -> &[Circle] {
    cell.circles().expect("a cell of circles")
}

fn assert_fraction(cell: &PeriodicCell, expected: f64) {
    let f = cell.fraction();
    assert!(
        ((f - expected) / expected).abs() <= FRACTION_RTOL,
        "fraction {f}, expected {expected}"
    );
}

/// The smallest minimum-image distance between two circle centres, and the pair.
fn closest_pair(cell: &PeriodicCell) -> (f64, usize, usize) {
    let c = circles(cell);
    let mut best = (f64::INFINITY, 0, 0);
    for i in 0..c.len() {
        for j in i + 1..c.len() {
            let d = cell.distance(c[i].centre, c[j].centre);
            if d < best.0 {
                best = (d, i, j);
            }
        }
    }
    best
}

fn message(e: Error) -> String {
    e.to_string()
}

fn expect_invalid<T: std::fmt::Debug>(result: demhom::core::error::Result<T>, words: &[&str]) {
    match result {
        Err(e @ Error::InvalidInput(_)) => {
            let m = message(e);
            for w in words {
                assert!(m.contains(w), "message '{m}' lacks '{w}'");
            }
        }
        other => panic!("expected an invalid-input error with {words:?}, got {other:?}"),
    }
}

#[test]
fn square_array_gives_the_requested_fraction_up_to_touching() {
    for f in [1e-3, 0.1, 0.3, 0.5, 0.7, 0.785] {
        let cell = square_array(2e-3, f).unwrap();
        cell.validate().unwrap();
        assert_fraction(&cell, f);
        let c = circles(&cell);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].centre, [1e-3, 1e-3]);
        assert_eq!((cell.lx, cell.ly), (2e-3, 2e-3));
    }
}

#[test]
fn square_array_refuses_fractions_at_or_beyond_touching() {
    for f in [PI / 4.0, 0.8, 1.0, 0.0, -0.1, f64::NAN, f64::INFINITY] {
        expect_invalid(square_array(1.0, f), &["fraction", "square array"]);
    }
    expect_invalid(square_array(0.0, 0.3), &["period"]);
}

#[test]
fn hexagonal_gives_the_requested_fraction_and_the_hexagonal_neighbours() {
    let spacing = 1e-3;
    for f in [0.01, 0.3, 0.6, 0.85, 0.9] {
        let cell = hexagonal(spacing, f).unwrap();
        cell.validate().unwrap();
        assert_fraction(&cell, f);
        assert_eq!(circles(&cell).len(), 2);
        assert!((cell.ly / cell.lx - 3f64.sqrt()).abs() < 1e-15);
        // Every fibre's six nearest copies are at the spacing: count the copies within
        // 1.01 spacing of the first fibre (rounding is 1e-16 of the spacing).
        let c0 = circles(&cell)[0].centre;
        let near = cell
            .circle_images_meeting(
                c0[0] - spacing,
                c0[0] + spacing,
                c0[1] - spacing,
                c0[1] + spacing,
            )
            .iter()
            .map(|copy| {
                ((copy.centre[0] - c0[0]).powi(2) + (copy.centre[1] - c0[1]).powi(2)).sqrt()
            })
            .filter(|&d| d > 0.0 && d < 1.01 * spacing)
            .inspect(|d| assert!((d - spacing).abs() < 1e-12 * spacing, "neighbour at {d}"))
            .count();
        assert_eq!(near, 6, "f = {f}");
    }
    for f in [hexagonal_touching_fraction(), 0.95, 0.0, f64::NAN] {
        expect_invalid(hexagonal(1.0, f), &["fraction", "hexagonal"]);
    }
}

#[test]
fn the_cell_section_builds_every_kind_of_cell() {
    use demhom::stages::microstructure::CellSpec;
    let spec = |microstructure: Microstructure, fraction: Option<f64>| CellSpec {
        microstructure: microstructure.into(),
        side: 1e-3,
        fibre_radius: 3e-4,
        fraction,
        thickness: 1e-4,
        ..CellSpec::default()
    };
    // single and square-array: the same centred fibre, by radius or by fraction.
    for microstructure in [Microstructure::Single, Microstructure::SquareArray] {
        let cell = spec(microstructure, None).build().unwrap();
        assert_eq!(cell.microstructure, microstructure);
        assert_eq!((cell.lx(), cell.ly(), cell.thickness), (1e-3, 1e-3, 1e-4));
        assert_eq!(
            circles(&cell.geometry),
            &[Circle {
                centre: [5e-4, 5e-4],
                radius: 3e-4
            }]
        );
        let by_fraction = spec(microstructure, Some(0.3)).build().unwrap();
        assert_fraction(&by_fraction.geometry, 0.3);
        assert_eq!(
            by_fraction.geometry,
            spec(Microstructure::SquareArray, Some(0.3))
                .build()
                .unwrap()
                .geometry
        );
    }
    // hexagonal: the rectangle L x sqrt(3) L with two fibres, at the fraction asked for
    // or at the radius given.
    let hex = spec(Microstructure::Hexagonal, Some(0.5)).build().unwrap();
    assert_fraction(&hex.geometry, 0.5);
    assert!((hex.ly() - 3f64.sqrt() * 1e-3).abs() < 1e-15);
    let hex_r = spec(Microstructure::Hexagonal, None).build().unwrap();
    assert_eq!(circles(&hex_r.geometry)[0].radius, 3e-4);
    // random: reproducible, and it needs a fraction.
    let random = |seed| {
        CellSpec {
            geometry_seed: seed,
            fibres: 12,
            min_gap: 0.1,
            ..spec(Microstructure::Random, Some(0.4))
        }
        .build()
    };
    let a = random(3).unwrap();
    assert_fraction(&a.geometry, 0.4);
    assert_eq!(a, random(3).unwrap());
    assert_ne!(a, random(4).unwrap());
    expect_invalid(spec(Microstructure::Random, None).build(), &["fraction"]);
    // file: needs the file.
    expect_invalid(spec(Microstructure::File, None).build(), &["file"]);
}

/// The requests of the random generator tested for fraction and gaps: many fibres, few
/// (grids of fewer than 3 cells a side, where a neighbour cell is seen with several
/// periodic shifts) and one.
const RANDOM_REQUESTS: [(usize, f64, f64, u64); 7] = [
    (50, 0.6, 0.02, 1),
    (20, 0.4, 0.1, 2),
    (200, 0.5, 0.05, 3),
    (1, 0.5, 0.0, 4),
    (2, 0.3, 0.05, 5),
    (3, 0.45, 0.0, 6),
    (8, 0.55, 0.2, 7),
];

#[test]
fn random_gives_the_requested_fraction_and_keeps_the_gap() {
    for (n, f, g, seed) in RANDOM_REQUESTS {
        let side = 1e-3;
        let generated = random(side, &RandomFibres::new(f, n, g, seed)).unwrap();
        let cell = &generated.cell;
        cell.validate().unwrap();
        assert_fraction(cell, f);
        let c = circles(cell);
        assert_eq!(c.len(), n);
        let r = c[0].radius;
        assert!(c.iter().all(|ci| ci.radius == r), "equal fibres");
        for ci in c {
            for x in ci.centre {
                assert!((0.0..side).contains(&x), "centre {x} outside [0, L)");
            }
        }
        if n > 1 {
            let (d, i, j) = closest_pair(cell);
            let wanted = 2.0 * r * (1.0 + 0.5 * g);
            assert!(
                d >= wanted * (1.0 - GAP_RTOL),
                "n {n}, f {f}, g {g}: fibres {i} and {j} are {d} apart, gap needs {wanted}"
            );
        }
    }
}

#[test]
fn random_reaches_0_6_with_50_fibres_and_a_gap_of_0_02() {
    let spec = RandomFibres::new(0.6, 50, 0.02, 11);
    let start = std::time::Instant::now();
    let generated = random(1.0, &spec).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    assert_fraction(&generated.cell, 0.6);
    let r = circles(&generated.cell)[0].radius;
    let (d, _, _) = closest_pair(&generated.cell);
    assert!(d >= 2.0 * r * 1.01 * (1.0 - GAP_RTOL));
    eprintln!(
        "random n = 50, f = 0.6, g = 0.02: {seconds:.4} s, {} events, {} collisions, \
         final reduced pressure {:.2}",
        generated.events, generated.collisions, generated.pressure
    );
    // Larger cells at the same fraction, for the record of the generator's cost.
    for n in [500, 2000] {
        let start = std::time::Instant::now();
        let big = random(1.0, &RandomFibres::new(0.6, n, 0.02, 11)).unwrap();
        assert_fraction(&big.cell, 0.6);
        eprintln!(
            "random n = {n}, f = 0.6, g = 0.02: {:.4} s, {} events",
            start.elapsed().as_secs_f64(),
            big.events
        );
    }
}

#[test]
fn random_is_reproducible_per_seed() {
    let bits = |cell: &PeriodicCell| -> Vec<[u64; 3]> {
        circles(cell)
            .iter()
            .map(|c| {
                [
                    c.centre[0].to_bits(),
                    c.centre[1].to_bits(),
                    c.radius.to_bits(),
                ]
            })
            .collect()
    };
    let spec = RandomFibres::new(0.5, 40, 0.05, 42);
    let a = random(1e-3, &spec).unwrap();
    let b = random(1e-3, &spec).unwrap();
    assert_eq!(
        bits(&a.cell),
        bits(&b.cell),
        "same seed, same centres bit for bit"
    );
    assert_eq!((a.events, a.collisions), (b.events, b.collisions));
    let other = random(1e-3, &RandomFibres { seed: 43, ..spec }).unwrap();
    let (ca, co) = (circles(&a.cell), circles(&other.cell));
    assert!(
        ca.iter().zip(co).all(|(p, q)| p.centre != q.centre),
        "another seed moves every centre"
    );
}

#[test]
fn random_refuses_impossible_requests() {
    // Above the hexagonal close packing reduced by the gap: 0.9069 / 1.05^2 = 0.8226.
    expect_invalid(
        random(1.0, &RandomFibres::new(0.83, 50, 0.1, 1)),
        &["impossible", "0.82"],
    );
    expect_invalid(
        random(1.0, &RandomFibres::new(0.91, 50, 0.0, 1)),
        &["impossible"],
    );
    // One fibre may not meet its own copies: pi/4 / (1 + g/2)^2.
    expect_invalid(
        random(1.0, &RandomFibres::new(0.78, 1, 0.02, 1)),
        &["impossible"],
    );
    expect_invalid(
        random(1.0, &RandomFibres::new(0.5, 0, 0.0, 1)),
        &["at least one fibre"],
    );
    expect_invalid(random(1.0, &RandomFibres::new(0.5, 10, -0.1, 1)), &["gap"]);
    expect_invalid(
        random(1.0, &RandomFibres::new(0.0, 10, 0.0, 1)),
        &["fraction"],
    );
    expect_invalid(
        random(1.0, &RandomFibres::new(f64::NAN, 10, 0.0, 1)),
        &["fraction"],
    );
    expect_invalid(random(-1.0, &RandomFibres::new(0.5, 10, 0.0, 1)), &["side"]);
}

#[test]
fn random_reports_a_jammed_growth() {
    // Below close packing, but 30 equal disks cannot be arranged that densely in a
    // square torus (a perfect hexagonal crystal does not fit it): the growth jams.
    match random(1.0, &RandomFibres::new(0.9, 30, 0.0, 1)) {
        Err(e @ Error::Numerical(_)) => {
            let m = message(e);
            assert!(m.contains("jammed"), "{m}");
        }
        other => panic!("expected a jammed growth, got {other:?}"),
    }
}

/// A unit cell with a fibre crossing the left side and one crossing the corner.
fn wrapped_cell() -> PeriodicCell {
    PeriodicCell::with_circles(
        1.0,
        0.8,
        vec![
            Circle {
                centre: [0.05, 0.4],
                radius: 0.15,
            },
            Circle {
                centre: [0.9, 0.75],
                radius: 0.12,
            },
        ],
    )
}

#[test]
fn a_fibre_crossing_the_boundary_wraps() {
    let cell = wrapped_cell();
    cell.validate().unwrap();
    // Both sides of the left edge belong to the first fibre, and so do their copies.
    for (x, y) in [
        (0.01, 0.4),
        (0.99, 0.4),
        (0.93, 0.45),
        (-0.05, 0.4),
        (1.05, 0.4),
    ] {
        assert!(cell.inclusion_at(x, y), "({x}, {y})");
    }
    // The corner fibre reaches the bottom-left corner region through the wrap.
    for (x, y) in [(0.95, 0.79), (0.95, 0.01), (0.01, 0.79), (0.01, 0.01)] {
        assert_eq!(
            cell.inclusion_at(x, y),
            (x - 0.9f64 + if x < 0.5 { 1.0 } else { 0.0 })
                .hypot(y - 0.75 + if y < 0.4 { 0.8 } else { 0.0 })
                < 0.12,
            "({x}, {y})"
        );
    }
    // Any point and its copies by whole periods agree.
    for k in 0..2500 {
        let x = (k % 50) as f64 / 50.0 + 0.003;
        let y = (k / 50) as f64 / 50.0 * 0.8 + 0.002;
        let inside = cell.inclusion_at(x, y);
        assert_eq!(inside, cell.inclusion_at(x + 1.0, y), "({x}, {y})");
        assert_eq!(inside, cell.inclusion_at(x - 3.0, y + 1.6), "({x}, {y})");
        // The copies meeting the cell cover the same points.
        let by_copies = cell
            .circle_images_meeting(0.0, 1.0, 0.0, 0.8)
            .iter()
            .any(|c| (x - c.centre[0]).hypot(y - c.centre[1]) < c.radius);
        assert_eq!(inside, by_copies, "({x}, {y})");
    }
    // The edge fibre meets the cell as two copies, the corner fibre as four.
    let copies = cell.circle_images_meeting(0.0, 1.0, 0.0, 0.8);
    let shifts = |index: usize| -> Vec<[i64; 2]> {
        copies
            .iter()
            .filter(|c| c.index == index)
            .map(|c| c.shift)
            .collect()
    };
    assert_eq!(shifts(0), vec![[0, 0], [1, 0]]);
    assert_eq!(shifts(1), vec![[-1, -1], [-1, 0], [0, -1], [0, 0]]);
}

#[test]
fn the_area_of_a_wrapped_fibre_is_unaffected_by_a_periodic_shift() {
    let cell = wrapped_cell();
    let exact = cell.fraction();
    let (nx, ny) = (1000, 800);
    // A pixel misclassified by centre sampling is cut by a circle's boundary, so it lies
    // in the band of half-width one pixel diagonal dx sqrt(2) / 2 around the circles:
    // the pixel fraction is within (perimeters) sqrt(2) dx / (Lx Ly) of the exact one.
    let dx = 1.0 / nx as f64;
    let perimeters = 2.0 * PI * (0.15 + 0.12);
    let bound = perimeters * 2f64.sqrt() * dx / cell.area();
    for (sx, sy) in [
        (0.0, 0.0),
        (0.37, 0.11),
        (0.5, 0.4),
        (-0.05, 0.05),
        (0.95, 0.79),
    ] {
        let shifted = cell.shifted(sx, sy);
        shifted.validate().unwrap();
        assert_eq!(
            shifted.fraction(),
            exact,
            "circle fraction is shift invariant"
        );
        let image = shifted.pixelate(nx, ny).unwrap();
        let measured = image.inclusion_pixels() as f64 / (nx * ny) as f64;
        assert!(
            (measured - exact).abs() <= bound,
            "shift ({sx}, {sy}): pixel fraction {measured}, exact {exact}, bound {bound}"
        );
        // Shifted centres are wrapped into the cell.
        for c in circles(&shifted) {
            assert!((0.0..1.0).contains(&c.centre[0]) && (0.0..0.8).contains(&c.centre[1]));
        }
    }
    // A random cell shifted by a third of the period keeps its fraction and validates.
    let random_cell = random(1.0, &RandomFibres::new(0.5, 30, 0.05, 9))
        .unwrap()
        .cell;
    let shifted = random_cell.shifted(1.0 / 3.0, 2.0 / 3.0);
    shifted.validate().unwrap();
    assert_fraction(&shifted, 0.5);
}

#[test]
fn an_image_cell_answers_by_pixel_and_wraps() {
    // 4 x 2 pixels, inclusion at pixels (1, 0) and (3, 1).
    let image = PhaseImage {
        nx: 4,
        ny: 2,
        labels: vec![0, 1, 0, 0, 0, 0, 0, 1],
    };
    let cell = PeriodicCell::with_image(4e-3, 2e-3, image.clone());
    cell.validate().unwrap();
    assert_eq!(cell.fraction(), 0.25);
    assert!(cell.inclusion_at(1.5e-3, 0.5e-3));
    assert!(cell.inclusion_at(3.5e-3, 1.5e-3));
    assert!(cell.inclusion_at(-0.5e-3, -0.5e-3), "wraps to pixel (3, 1)");
    assert!(!cell.inclusion_at(0.5e-3, 0.5e-3));
    assert!(cell.circle_images_meeting(0.0, 1.0, 0.0, 1.0).is_empty());
    // A roll by one pixel along x.
    let rolled = cell.shifted(1e-3, 0.0);
    assert_eq!(rolled.image().unwrap().labels, vec![0, 0, 1, 0, 1, 0, 0, 0]);
    // Pixelating circles samples the pixel centres.
    let circles_cell = wrapped_cell();
    let pixels = circles_cell.pixelate(50, 40).unwrap();
    for j in 0..40 {
        for i in 0..50 {
            let (x, y) = ((i as f64 + 0.5) / 50.0, (j as f64 + 0.5) * 0.02);
            assert_eq!(
                pixels.label(i, j) == INCLUSION,
                circles_cell.inclusion_at(x, y),
                "pixel ({i}, {j})"
            );
        }
    }
}

#[test]
fn validate_names_what_is_wrong() {
    let circle = |x: f64, y: f64, r: f64| Circle {
        centre: [x, y],
        radius: r,
    };
    let cell = |c: Vec<Circle>| PeriodicCell::with_circles(1.0, 1.0, c);
    expect_invalid(
        cell(vec![
            circle(0.2, 0.2, 0.1),
            circle(0.7, 0.7, 0.1),
            circle(0.35, 0.2, 0.1),
        ])
        .validate(),
        &["circles 0 and 2 overlap"],
    );
    // Far apart in the plane, 0.1 apart through the periodic wrap.
    expect_invalid(
        cell(vec![circle(0.05, 0.5, 0.1), circle(0.95, 0.5, 0.1)]).validate(),
        &["circles 0 and 1 overlap", "periodic"],
    );
    expect_invalid(
        cell(vec![circle(0.5, 0.02, 0.05), circle(0.5, 0.98, 0.05)]).validate(),
        &["circles 0 and 1 overlap"],
    );
    // A fibre listed again as its periodic copy.
    expect_invalid(
        cell(vec![circle(0.95, 0.5, 0.1), circle(-0.05, 0.5, 0.1)]).validate(),
        &["circles 0 and 1 overlap", "listed twice"],
    );
    // Touching is allowed.
    cell(vec![circle(0.25, 0.5, 0.25), circle(0.75, 0.5, 0.25)])
        .validate()
        .unwrap();
    expect_invalid(
        cell(vec![circle(0.5, 0.5, 0.0)]).validate(),
        &["circle 0", "radius"],
    );
    expect_invalid(cell(vec![circle(0.5, 0.5, -0.1)]).validate(), &["radius"]);
    expect_invalid(
        cell(vec![circle(0.5, 0.5, f64::NAN)]).validate(),
        &["radius"],
    );
    expect_invalid(
        cell(vec![circle(f64::NAN, 0.5, 0.1)]).validate(),
        &["centre"],
    );
    expect_invalid(
        PeriodicCell::with_circles(1.0, 0.6, vec![circle(0.5, 0.3, 0.3)]).validate(),
        &["diameter", "own periodic image"],
    );
    expect_invalid(cell(vec![]).validate(), &["no circle"]);
    expect_invalid(
        PeriodicCell::with_circles(0.0, 1.0, vec![circle(0.5, 0.5, 0.1)]).validate(),
        &["Lx"],
    );
    let image = |nx: usize, ny: usize, labels: Vec<u8>| {
        PeriodicCell::with_image(1.0, 1.0, PhaseImage { nx, ny, labels })
    };
    expect_invalid(image(0, 0, vec![]).validate(), &["empty"]);
    expect_invalid(
        image(2, 2, vec![0, 1, 0]).validate(),
        &["3 labels", "expected 4"],
    );
    expect_invalid(image(2, 1, vec![0, 2]).validate(), &["label 2"]);
    expect_invalid(
        image(2, 1, vec![MATRIX; 2]).validate(),
        &["no inclusion pixel"],
    );
    expect_invalid(
        image(2, 1, vec![INCLUSION; 2]).validate(),
        &["no matrix pixel"],
    );
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn circle_files_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let cell = random(1e-3, &RandomFibres::new(0.55, 25, 0.05, 5))
        .unwrap()
        .cell;
    for name in ["cell.csv", "cell.json"] {
        let path = dir.path().join(name);
        if name.ends_with("csv") {
            files::write_csv(&path, &cell).unwrap();
        } else {
            files::write_json(&path, &cell).unwrap();
        }
        // Bit-for-bit: both writers print numbers in a form that reads back exactly.
        assert_eq!(files::read(&path, None).unwrap(), cell, "{name}");
    }
    // A hand-written CSV with comments, blank lines and padding.
    let path = write(
        dir.path(),
        "hand.csv",
        "# two fibres in a 1 mm x 2 mm cell\nlx, ly\n1e-3, 2e-3\n\nx,y,r\n# the first\n\
         0.25e-3, 0.5e-3, 0.1e-3\n0.75e-3,1.5e-3,0.2e-3\n",
    );
    let read = files::read_csv(&path).unwrap();
    assert_eq!((read.lx, read.ly), (1e-3, 2e-3));
    assert_eq!(
        circles(&read),
        &[
            Circle {
                centre: [0.25e-3, 0.5e-3],
                radius: 0.1e-3
            },
            Circle {
                centre: [0.75e-3, 1.5e-3],
                radius: 0.2e-3
            }
        ]
    );
    // A hand-written JSON of the documented form.
    let path = write(
        dir.path(),
        "hand.json",
        r#"{"lx": 1e-3, "ly": 1e-3, "circles": [{"centre": [5e-4, 5e-4], "radius": 2e-4}]}"#,
    );
    assert_eq!(
        files::read_json(&path).unwrap(),
        PeriodicCell::square_array(1e-3, 2e-4)
    );
    // An image cell as JSON.
    let image_cell = PeriodicCell::with_image(
        2.0,
        1.0,
        PhaseImage {
            nx: 2,
            ny: 1,
            labels: vec![0, 1],
        },
    );
    let path = dir.path().join("image.json");
    files::write_json(&path, &image_cell).unwrap();
    assert_eq!(files::read(&path, None).unwrap(), image_cell);
}

#[test]
fn image_files_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    // A non-square image drawn with the image crate: grey 30 for the matrix, 220 for the
    // fibres, file rows top-down.
    let cell = wrapped_cell();
    let (nx, ny) = (64, 48);
    let phases = cell.pixelate(nx, ny).unwrap();
    let mut png = image::GrayImage::new(nx as u32, ny as u32);
    for (column, row, pixel) in png.enumerate_pixels_mut() {
        let j = ny - 1 - row as usize;
        pixel.0[0] = if phases.label(column as usize, j) == INCLUSION {
            220
        } else {
            30
        };
    }
    let path = dir.path().join("drawn.png");
    png.save(&path).unwrap();
    let reading = ImageReading {
        threshold: 0.5,
        scale: PixelScale::PixelSize(1e-5),
    };
    let read = files::read(&path, Some(&reading)).unwrap();
    assert_eq!(read.image().unwrap(), &phases);
    assert_eq!((read.lx, read.ly), (64.0 * 1e-5, 48.0 * 1e-5));
    // The threshold is inclusive: grey 220 / 255 = 0.8627 is inclusion at exactly that
    // level and matrix just above it (an image with no inclusion is refused).
    let at = ImageReading {
        threshold: 220.0 / 255.0,
        ..reading
    };
    assert_eq!(
        files::read_image(&path, &at).unwrap().image().unwrap(),
        &phases
    );
    let above = ImageReading {
        threshold: 221.0 / 255.0,
        ..reading
    };
    expect_invalid(files::read_image(&path, &above), &["no inclusion pixel"]);
    // The cell width sets square pixels.
    let by_width = ImageReading {
        threshold: 0.5,
        scale: PixelScale::CellWidth(1.0),
    };
    let read = files::read_image(&path, &by_width).unwrap();
    assert_eq!((read.lx, read.ly), (1.0, 0.75));
    // The writer and the reader agree, PNG and PGM.
    for name in ["written.png", "written.pgm"] {
        let path = dir.path().join(name);
        files::write_image(&path, &phases).unwrap();
        let read = files::read_image(&path, &reading).unwrap();
        assert_eq!(read.image().unwrap(), &phases, "{name}");
    }
    // A hand-written plain PGM of maxval 1 (rescaled to full scale by the decoder):
    // top row first.
    let path = write(dir.path(), "plain.pgm", "P2\n3 2\n1\n0 1 0\n1 1 0\n");
    let read = files::read_image(&path, &reading).unwrap();
    assert_eq!(read.image().unwrap().labels, vec![1, 1, 0, 0, 1, 0]);
}

#[test]
fn bad_files_give_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    match files::read_csv(&d.join("missing.csv")) {
        Err(Error::Io { path, .. }) => assert!(path.ends_with("missing.csv")),
        other => panic!("expected an I/O error, got {other:?}"),
    }
    expect_invalid(
        files::read_csv(&write(d, "empty.csv", "")),
        &["empty.csv", "empty file"],
    );
    expect_invalid(
        files::read_csv(&write(d, "header.csv", "lx,ly,lz\n1,1,1\n")),
        &["line 1", "`lx,ly`"],
    );
    expect_invalid(
        files::read_csv(&write(
            d,
            "columns.csv",
            "lx,ly\n1,1\nx,y,r\n0.5,0.5,0.1\n0.2,0.2\n",
        )),
        &["columns.csv", "line 5", "3 columns", "got 2"],
    );
    expect_invalid(
        files::read_csv(&write(
            d,
            "number.csv",
            "lx,ly\n1,abc\nx,y,r\n0.5,0.5,0.1\n",
        )),
        &["line 2", "ly", "'abc' is not a number"],
    );
    expect_invalid(
        files::read_csv(&write(d, "nocircle.csv", "lx,ly\n1,1\nx,y,r\n")),
        &["no circle row"],
    );
    expect_invalid(
        files::read_csv(&write(
            d,
            "overlap.csv",
            "lx,ly\n1,1\nx,y,r\n0.5,0.5,0.1\n0.2,0.2,0.1\n0.6,0.5,0.1\n",
        )),
        &["overlap.csv", "circles 0 and 2 overlap"],
    );
    expect_invalid(
        files::read_json(&write(
            d,
            "overlap.json",
            r#"{"lx": 1, "ly": 1, "circles": [{"centre": [0.02, 0.5], "radius": 0.1},
                {"centre": [0.9, 0.5], "radius": 0.1}]}"#,
        )),
        &["overlap.json", "circles 0 and 1 overlap"],
    );
    expect_invalid(
        files::read_json(&write(d, "empty.json", " \n")),
        &["empty file"],
    );
    expect_invalid(
        files::read_json(&write(d, "bad.json", "{\"lx\": ")),
        &["not JSON"],
    );
    expect_invalid(
        files::read_json(&write(d, "key.json", r#"{"lx": 1, "ly": 1, "circle": []}"#)),
        &["unknown key `circle`"],
    );
    expect_invalid(
        files::read_json(&write(
            d,
            "field.json",
            r#"{"lx": 1, "ly": 1, "circles": [{"centre": [0.5, 0.5], "r": 0.1}]}"#,
        )),
        &["bad microstructure"],
    );
    let reading = ImageReading {
        threshold: 0.5,
        scale: PixelScale::PixelSize(1e-5),
    };
    expect_invalid(
        files::read_image(&write(d, "empty.png", ""), &reading),
        &["empty file"],
    );
    expect_invalid(
        files::read_image(&write(d, "junk.png", "not an image at all"), &reading),
        &["not a readable"],
    );
    // An all-black image: no inclusion.
    let path = d.join("black.png");
    image::GrayImage::new(8, 8).save(&path).unwrap();
    expect_invalid(files::read_image(&path, &reading), &["no inclusion pixel"]);
    expect_invalid(
        files::read_image(
            &path,
            &ImageReading {
                threshold: 0.0,
                ..reading
            },
        ),
        &["threshold"],
    );
    expect_invalid(files::read(&path, None), &["threshold"]);
    expect_invalid(
        files::read(&d.join("cell.txt"), None),
        &["unknown microstructure file kind"],
    );
}
