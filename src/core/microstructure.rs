//! The periodic two-phase microstructure: a rectangular cell [0, Lx] x [0, Ly] (m),
//! repeated periodically in x and y, holding either a list of circular inclusions or a
//! segmented phase image.
//!
//! Conventions:
//! - Lengths are in m; the cell spans [0, Lx] x [0, Ly] and tiles the plane with the
//!   periods Lx along x and Ly along y.
//! - A circle is the open disk |p - centre| < radius; a circle crossing the cell boundary
//!   continues on the opposite side (periodic wrap), so its centre is only defined modulo
//!   the periods. The generators of `stages::microstructure` put centres in
//!   [0, Lx) x [0, Ly); a file may hold any finite centre.
//! - A phase image has `nx` x `ny` pixels of size Lx / nx by Ly / ny; pixel (i, j) covers
//!   [i Lx / nx, (i + 1) Lx / nx) x [j Ly / ny, (j + 1) Ly / ny) and its label is
//!   `labels[j * nx + i]`: 0 for the matrix, 1 for the inclusion. Row j = 0
//!   is at the bottom (y = 0), unlike the top-down rows of an image file.

use serde::{Deserialize, Serialize};

use crate::core::error::{require_positive, Error, Result};
use crate::core::geometry::{segment_circle_roots, segment_fraction_in_circle};

/// What kind of cell a [`PeriodicCell`] is: its name in the tables, on the command line
/// and in suites. The geometry itself is the [`PeriodicCell`]; the kind says which exact
/// references apply (the Rayleigh multipole solution knows only the square and hexagonal
/// arrays) and how the cell was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Microstructure {
    /// The paper's cell: one centred fibre in a square of side L; periodically repeated
    /// it is the square array of period L.
    #[default]
    Single,
    /// The square array of period L: the same cell as `single`.
    SquareArray,
    /// The hexagonal array in its rectangular period L x sqrt(3) L, two fibres.
    Hexagonal,
    /// Equal fibres placed at random, non-overlapping under the periodic wrap.
    Random,
    /// Circles or a segmented image read from a file.
    File,
}

impl crate::core::choice::Choice for Microstructure {
    const NAMES: &'static [(Self, &'static str)] = &[
        (Microstructure::Single, "single"),
        (Microstructure::SquareArray, "square-array"),
        (Microstructure::Hexagonal, "hexagonal"),
        (Microstructure::Random, "random"),
        (Microstructure::File, "file"),
    ];
}

impl Microstructure {
    /// True for the default (`single`).
    pub fn is_default(&self) -> bool {
        *self == Microstructure::Single
    }

    /// Name in the JSON and on the command line.
    pub fn name(&self) -> &'static str {
        crate::core::choice::Choice::choice_name(*self)
    }

    /// The fraction at which neighbouring fibres of an array touch: pi/4 (square),
    /// pi/(2 sqrt 3) (hexagonal); None for the other kinds.
    pub fn touching_fraction(&self) -> Option<f64> {
        match self {
            Microstructure::Single | Microstructure::SquareArray => {
                Some(std::f64::consts::PI / 4.0)
            }
            Microstructure::Hexagonal => Some(std::f64::consts::PI / (2.0 * 3f64.sqrt())),
            Microstructure::Random | Microstructure::File => None,
        }
    }
}

/// Label of a matrix pixel in a [`PhaseImage`].
pub const MATRIX: u8 = 0;
/// Label of an inclusion pixel in a [`PhaseImage`].
pub const INCLUSION: u8 = 1;

/// A circular inclusion (fibre cross-section).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre (x, y) (m), taken modulo the cell periods.
    pub centre: [f64; 2],
    /// Radius (m), finite and > 0.
    pub radius: f64,
}

/// A segmented image of the cell: one phase label per pixel.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseImage {
    /// Pixels along x.
    pub nx: usize,
    /// Pixels along y.
    pub ny: usize,
    /// `nx * ny` labels, row-major from the bottom row: `labels[j * nx + i]` is pixel
    /// (i, j), [`MATRIX`] (0) or [`INCLUSION`] (1).
    pub labels: Vec<u8>,
}

impl PhaseImage {
    /// Number of inclusion pixels.
    pub fn inclusion_pixels(&self) -> usize {
        self.labels.iter().filter(|&&l| l == INCLUSION).count()
    }

    /// Label of pixel (i, j) (column i along x, row j along y from the bottom).
    pub fn label(&self, i: usize, j: usize) -> u8 {
        self.labels[j * self.nx + i]
    }
}

/// What fills the cell besides the matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phases {
    /// Circular inclusions, which may cross the cell boundary (periodic wrap) but must
    /// not overlap one another or their own periodic images.
    Circles(Vec<Circle>),
    /// A pixel image of the two phases.
    Image(PhaseImage),
}

/// The periodic rectangular cell [0, Lx] x [0, Ly] and its inclusions.
///
/// Its serde form is flat: `{"lx": .., "ly": .., "circles": [{"centre": [x, y],
/// "radius": r}, ..]}` or `{"lx": .., "ly": .., "image": {"nx": .., "ny": ..,
/// "labels": [..]}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodicCell {
    /// Period Lx along x (m).
    pub lx: f64,
    /// Period Ly along y (m).
    pub ly: f64,
    /// The inclusions.
    #[serde(flatten)]
    pub phases: Phases,
}

/// One periodic copy of a circle of a [`PeriodicCell`]: the circle `index` translated by
/// `shift[0] Lx` along x and `shift[1] Ly` along y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircleImage {
    /// Index of the circle in [`Phases::Circles`].
    pub index: usize,
    /// Whole periods of the translation along x and y.
    pub shift: [i64; 2],
    /// Centre of the copy (m): the circle's centre plus (shift[0] Lx, shift[1] Ly).
    pub centre: [f64; 2],
    /// Radius (m).
    pub radius: f64,
}

/// `x` brought into [0, period) by whole periods.
pub fn wrap_coordinate(x: f64, period: f64) -> f64 {
    let w = x - period * (x / period).floor();
    // Rounding can give `period` itself for x slightly below a multiple of the period.
    if w >= period || w < 0.0 {
        0.0
    } else {
        w
    }
}

/// `d` brought into [-period/2, period/2] by whole periods (the minimum-image separation
/// along one axis of the rectangular lattice).
pub fn minimum_image(d: f64, period: f64) -> f64 {
    d - period * (d / period).round()
}

impl PeriodicCell {
    /// A cell of circles.
    pub fn with_circles(lx: f64, ly: f64, circles: Vec<Circle>) -> PeriodicCell {
        PeriodicCell {
            lx,
            ly,
            phases: Phases::Circles(circles),
        }
    }

    /// A cell described by a phase image.
    pub fn with_image(lx: f64, ly: f64, image: PhaseImage) -> PeriodicCell {
        PeriodicCell {
            lx,
            ly,
            phases: Phases::Image(image),
        }
    }

    /// The square cell of side `side` (m) with one fibre of radius `radius` (m) at its
    /// centre (side/2, side/2): one period of the square array.
    pub fn square_array(side: f64, radius: f64) -> PeriodicCell {
        PeriodicCell::with_circles(
            side,
            side,
            vec![Circle {
                centre: [0.5 * side, 0.5 * side],
                radius,
            }],
        )
    }

    /// The rectangular period Lx = `spacing`, Ly = sqrt(3) `spacing` (m) of the hexagonal
    /// array of fibres of radius `radius` (m) at nearest-neighbour distance `spacing`:
    /// two fibres, at (Lx/4, Ly/4) and (3 Lx/4, 3 Ly/4).
    pub fn hexagonal_array(spacing: f64, radius: f64) -> PeriodicCell {
        let (lx, ly) = (spacing, 3f64.sqrt() * spacing);
        PeriodicCell::with_circles(
            lx,
            ly,
            vec![
                Circle {
                    centre: [0.25 * lx, 0.25 * ly],
                    radius,
                },
                Circle {
                    centre: [0.75 * lx, 0.75 * ly],
                    radius,
                },
            ],
        )
    }

    /// The circles, if the cell is described by circles.
    pub fn circles(&self) -> Option<&[Circle]> {
        match &self.phases {
            Phases::Circles(c) => Some(c),
            Phases::Image(_) => None,
        }
    }

    /// The phase image, if the cell is described by one.
    pub fn image(&self) -> Option<&PhaseImage> {
        match &self.phases {
            Phases::Image(image) => Some(image),
            Phases::Circles(_) => None,
        }
    }

    /// Cell area Lx Ly (m^2).
    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }

    /// Inclusion area fraction: sum of pi r^2 / (Lx Ly) over the circles (exact when they
    /// do not overlap, which [`PeriodicCell::validate`] checks), or the fraction of
    /// inclusion pixels of an image.
    pub fn fraction(&self) -> f64 {
        match &self.phases {
            Phases::Circles(circles) => {
                circles
                    .iter()
                    .map(|c| std::f64::consts::PI * c.radius * c.radius)
                    .sum::<f64>()
                    / self.area()
            }
            Phases::Image(image) => image.inclusion_pixels() as f64 / image.labels.len() as f64,
        }
    }

    /// Minimum-image vector from point a to point b (m): each component in
    /// [-Lx/2, Lx/2] x [-Ly/2, Ly/2], the shortest of the periodic separations.
    pub fn separation(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        [
            minimum_image(b[0] - a[0], self.lx),
            minimum_image(b[1] - a[1], self.ly),
        ]
    }

    /// Minimum-image distance between points a and b (m).
    pub fn distance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let [dx, dy] = self.separation(a, b);
        (dx * dx + dy * dy).sqrt()
    }

    /// Checks the cell: Lx, Ly finite and > 0; for circles, at least one, every centre
    /// finite, every radius finite and > 0, every diameter < min(Lx, Ly) (a circle may not
    /// meet its own periodic image) and no two circles overlapping under the periodic wrap
    /// (minimum-image distance of the centres < r_i + r_j; touching is allowed); for an
    /// image, at least one pixel, `nx * ny` labels, each 0 or 1, and both phases present.
    pub fn validate(&self) -> Result<()> {
        require_positive("cell period Lx", self.lx)?;
        require_positive("cell period Ly", self.ly)?;
        match &self.phases {
            Phases::Circles(circles) => self.validate_circles(circles),
            Phases::Image(image) => validate_image(image),
        }
    }

    fn validate_circles(&self, circles: &[Circle]) -> Result<()> {
        if circles.is_empty() {
            return Err(Error::invalid(
                "the cell has no circle: a microstructure needs at least one inclusion",
            ));
        }
        let shortest = self.lx.min(self.ly);
        for (k, c) in circles.iter().enumerate() {
            if !(c.centre[0].is_finite() && c.centre[1].is_finite()) {
                return Err(Error::invalid(format!(
                    "circle {k}: centre ({}, {}) is not finite",
                    c.centre[0], c.centre[1]
                )));
            }
            if !(c.radius.is_finite() && c.radius > 0.0) {
                return Err(Error::invalid(format!(
                    "circle {k}: radius must be finite and > 0, got {}",
                    c.radius
                )));
            }
            if 2.0 * c.radius >= shortest {
                return Err(Error::invalid(format!(
                    "circle {k}: diameter {} must be < min(Lx, Ly) = {shortest} \
                     (it would meet its own periodic image)",
                    2.0 * c.radius
                )));
            }
        }
        if let Some((i, j, d)) = self.first_overlap(circles) {
            let hint = if d < 1e-9 * shortest {
                " (the same circle listed twice, e.g. once more as its periodic copy?)"
            } else {
                ""
            };
            return Err(Error::invalid(format!(
                "circles {i} and {j} overlap under the periodic wrap: centres ({}, {}) and \
                 ({}, {}) are {d} apart (minimum image), less than the sum of the radii {}{hint}",
                circles[i].centre[0],
                circles[i].centre[1],
                circles[j].centre[0],
                circles[j].centre[1],
                circles[i].radius + circles[j].radius
            )));
        }
        Ok(())
    }

    /// The first pair (i < j, in index order) of overlapping circles and the
    /// minimum-image distance of their centres. The circles are sorted by the wrapped x of
    /// their centre and swept, so that only pairs closer than the largest diameter along x
    /// are measured.
    fn first_overlap(&self, circles: &[Circle]) -> Option<(usize, usize, f64)> {
        let n = circles.len();
        let x: Vec<f64> = circles
            .iter()
            .map(|c| wrap_coordinate(c.centre[0], self.lx))
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(a.cmp(&b)));
        let reach = 2.0 * circles.iter().map(|c| c.radius).fold(0.0, f64::max);
        let mut first: Option<(usize, usize, f64)> = None;
        let mut consider = |a: usize, b: usize| {
            let (i, j) = (a.min(b), a.max(b));
            let d = self.distance(circles[i].centre, circles[j].centre);
            if d < circles[i].radius + circles[j].radius
                && first.is_none_or(|(fi, fj, _)| (i, j) < (fi, fj))
            {
                first = Some((i, j, d));
            }
        };
        // Each circle against the ones after it in x order, within `reach` along x,
        // going round the period (the window never covers the whole period twice since
        // reach < min(Lx, Ly) after the radius checks).
        for (k, &a) in order.iter().enumerate() {
            for step in 1..n {
                let b = order[(k + step) % n];
                let mut gap = x[b] - x[a];
                if gap < 0.0 {
                    gap += self.lx;
                }
                if gap > reach {
                    break;
                }
                consider(a, b);
            }
        }
        first
    }

    /// True when point (x, y) (m, any position: it is wrapped into the cell) lies in the
    /// inclusion phase: inside a circle (minimum-image distance to its centre < radius),
    /// or in a pixel labelled [`INCLUSION`]. Costs one distance per circle; to classify
    /// many points, take the circles that meet their region once with
    /// [`PeriodicCell::circle_images_meeting`].
    pub fn inclusion_at(&self, x: f64, y: f64) -> bool {
        match &self.phases {
            Phases::Circles(circles) => circles.iter().any(|c| {
                let [dx, dy] = self.separation(c.centre, [x, y]);
                dx * dx + dy * dy < c.radius * c.radius
            }),
            Phases::Image(image) => {
                let pixel = |v: f64, period: f64, count: usize| {
                    ((wrap_coordinate(v, period) / period * count as f64) as usize).min(count - 1)
                };
                let i = pixel(x, self.lx, image.nx);
                let j = pixel(y, self.ly, image.ny);
                image.label(i, j) == INCLUSION
            }
        }
    }

    /// Every periodic copy of every circle that meets the box [x0, x1] x [y0, y1] (m):
    /// the closed disk of the copy intersects the closed box (distance from its centre to
    /// the box <= radius). The box may be any size and anywhere; the cell box itself is
    /// [0, Lx] x [0, Ly]. Sorted by circle index, then shift. Empty for an image.
    pub fn circle_images_meeting(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> Vec<CircleImage> {
        let mut out = Vec::new();
        let Phases::Circles(circles) = &self.phases else {
            return out;
        };
        if !(x0 <= x1 && y0 <= y1) {
            return out;
        }
        for (index, c) in circles.iter().enumerate() {
            let r = c.radius;
            let range = |centre: f64, low: f64, high: f64, period: f64| {
                (
                    ((low - r - centre) / period).ceil() as i64,
                    ((high + r - centre) / period).floor() as i64,
                )
            };
            let (kx0, kx1) = range(c.centre[0], x0, x1, self.lx);
            let (ky0, ky1) = range(c.centre[1], y0, y1, self.ly);
            for kx in kx0..=kx1 {
                for ky in ky0..=ky1 {
                    let centre = [
                        c.centre[0] + kx as f64 * self.lx,
                        c.centre[1] + ky as f64 * self.ly,
                    ];
                    let dx = centre[0] - centre[0].clamp(x0, x1);
                    let dy = centre[1] - centre[1].clamp(y0, y1);
                    if dx * dx + dy * dy <= r * r {
                        out.push(CircleImage {
                            index,
                            shift: [kx, ky],
                            centre,
                            radius: r,
                        });
                    }
                }
            }
        }
        out
    }

    /// The cell mirrored across the diagonal x = y: Lx and Ly swap, every centre (x, y)
    /// becomes (y, x), pixel (i, j) becomes (j, i). Heat along x in this cell is heat
    /// along y in the transposed one.
    pub fn transposed(&self) -> PeriodicCell {
        let phases = match &self.phases {
            Phases::Circles(circles) => Phases::Circles(
                circles
                    .iter()
                    .map(|c| Circle {
                        centre: [c.centre[1], c.centre[0]],
                        radius: c.radius,
                    })
                    .collect(),
            ),
            Phases::Image(image) => {
                let mut labels = vec![MATRIX; image.labels.len()];
                for j in 0..image.ny {
                    for i in 0..image.nx {
                        labels[i * image.ny + j] = image.label(i, j);
                    }
                }
                Phases::Image(PhaseImage {
                    nx: image.ny,
                    ny: image.nx,
                    labels,
                })
            }
        };
        PeriodicCell {
            lx: self.ly,
            ly: self.lx,
            phases,
        }
    }

    /// The same cell with every circle centre translated by (dx, dy) (m) and wrapped
    /// into [0, Lx) x [0, Ly); an image is rolled by the nearest whole number of pixels.
    pub fn shifted(&self, dx: f64, dy: f64) -> PeriodicCell {
        let phases = match &self.phases {
            Phases::Circles(circles) => Phases::Circles(
                circles
                    .iter()
                    .map(|c| Circle {
                        centre: [
                            wrap_coordinate(c.centre[0] + dx, self.lx),
                            wrap_coordinate(c.centre[1] + dy, self.ly),
                        ],
                        radius: c.radius,
                    })
                    .collect(),
            ),
            Phases::Image(image) => {
                let (nx, ny) = (image.nx as i64, image.ny as i64);
                let si = (dx / self.lx * nx as f64).round() as i64;
                let sj = (dy / self.ly * ny as f64).round() as i64;
                let mut labels = vec![MATRIX; image.labels.len()];
                for j in 0..ny {
                    for i in 0..nx {
                        let ti = (i + si).rem_euclid(nx);
                        let tj = (j + sj).rem_euclid(ny);
                        labels[(tj * nx + ti) as usize] = image.labels[(j * nx + i) as usize];
                    }
                }
                Phases::Image(PhaseImage {
                    nx: image.nx,
                    ny: image.ny,
                    labels,
                })
            }
        };
        PeriodicCell {
            lx: self.lx,
            ly: self.ly,
            phases,
        }
    }

    /// Radius of the smallest circle (m); None for an image.
    pub fn smallest_radius(&self) -> Option<f64> {
        self.circles()
            .map(|c| c.iter().map(|c| c.radius).fold(f64::INFINITY, f64::min))
    }

    /// The narrowest matrix gap between two circles (m), periodic copies included (a
    /// circle and its own image are `min(Lx, Ly) - 2 r` apart); None for an image.
    /// Quadratic in the number of circles.
    pub fn smallest_gap(&self) -> Option<f64> {
        let circles = self.circles()?;
        let mut gap = f64::INFINITY;
        for (i, a) in circles.iter().enumerate() {
            gap = gap.min(self.lx.min(self.ly) - 2.0 * a.radius);
            for b in &circles[i + 1..] {
                gap = gap.min(self.distance(a.centre, b.centre) - a.radius - b.radius);
            }
        }
        Some(gap)
    }

    /// Every periodic copy of every circle that meets the bounding box of the segment
    /// from `p` to `q` (m): the only circles the segment can cross.
    pub fn circle_images_near_segment(&self, p: [f64; 2], q: [f64; 2]) -> Vec<CircleImage> {
        self.circle_images_meeting(
            p[0].min(q[0]),
            p[0].max(q[0]),
            p[1].min(q[1]),
            p[1].max(q[1]),
        )
    }

    /// Fraction of the segment from `p` to `q` (m, a segment shorter than the periods)
    /// that lies in the inclusion phase, in [0, 1]. Exact for circles (the chords of
    /// every periodic copy meeting the segment's box, summed: the circles do not
    /// overlap); for an image, the length inside inclusion pixels, found by walking the
    /// pixels the segment crosses.
    pub fn segment_inclusion_fraction(&self, p: [f64; 2], q: [f64; 2]) -> f64 {
        match &self.phases {
            Phases::Circles(_) => {
                let copies = self.circle_images_near_segment(p, q);
                let sum: f64 = copies
                    .iter()
                    .map(|c| segment_fraction_in_circle(p, q, c.centre, c.radius))
                    .sum();
                sum.min(1.0)
            }
            Phases::Image(_) => {
                let mut inside = 0.0;
                self.walk_pixels(p, q, |t0, t1, label| {
                    if label == INCLUSION {
                        inside += t1 - t0;
                    }
                    false
                });
                inside.clamp(0.0, 1.0)
            }
        }
    }

    /// The first parameter t in (0, 1) at which the segment p + t (q - p) (m) changes
    /// phase: the nearest root of a circle copy met by the segment, or the first pixel
    /// edge where the label changes; None when the whole segment is in one phase.
    pub fn first_phase_change(&self, p: [f64; 2], q: [f64; 2]) -> Option<f64> {
        match &self.phases {
            Phases::Circles(_) => {
                let copies = self.circle_images_near_segment(p, q);
                copies
                    .iter()
                    .filter_map(|c| segment_circle_roots(p, q, c.centre, c.radius))
                    .flat_map(|roots| roots.into_iter())
                    .filter(|&t| t > 0.0 && t < 1.0)
                    .min_by(f64::total_cmp)
            }
            Phases::Image(_) => {
                let mut first_label = None;
                let mut change = None;
                self.walk_pixels(p, q, |t0, _, label| match first_label {
                    None => {
                        first_label = Some(label);
                        false
                    }
                    Some(l) if l != label => {
                        change = Some(t0);
                        true
                    }
                    Some(_) => false,
                });
                change
            }
        }
    }

    /// Walks the pixels of an image crossed by the segment p + t (q - p), t in [0, 1],
    /// calling `visit(t_enter, t_leave, label)` for each in order until it returns true.
    fn walk_pixels(&self, p: [f64; 2], q: [f64; 2], mut visit: impl FnMut(f64, f64, u8) -> bool) {
        let Phases::Image(image) = &self.phases else {
            return;
        };
        let size = [self.lx / image.nx as f64, self.ly / image.ny as f64];
        let counts = [image.nx as i64, image.ny as i64];
        let d = [q[0] - p[0], q[1] - p[1]];
        let mut cell = [0i64; 2];
        let mut step = [0i64; 2];
        let mut next = [f64::INFINITY; 2];
        let mut delta = [f64::INFINITY; 2];
        for a in 0..2 {
            let u = p[a] / size[a];
            cell[a] = u.floor() as i64;
            if d[a] > 0.0 {
                step[a] = 1;
                delta[a] = size[a] / d[a];
                next[a] = ((cell[a] + 1) as f64 * size[a] - p[a]) / d[a];
            } else if d[a] < 0.0 {
                step[a] = -1;
                delta[a] = -size[a] / d[a];
                next[a] = (cell[a] as f64 * size[a] - p[a]) / d[a];
            }
        }
        let mut t = 0.0;
        // At most the pixels along both axes plus one: the walk ends at t = 1.
        loop {
            let leave = next[0].min(next[1]).min(1.0);
            let i = cell[0].rem_euclid(counts[0]) as usize;
            let j = cell[1].rem_euclid(counts[1]) as usize;
            if visit(t, leave, image.label(i, j)) || leave >= 1.0 {
                return;
            }
            t = leave;
            let axis = if next[0] <= next[1] { 0 } else { 1 };
            cell[axis] += step[axis];
            next[axis] += delta[axis];
        }
    }

    /// The phase image of `nx` x `ny` pixels sampled at the pixel centres: a pixel is
    /// [`INCLUSION`] when its centre is inside a circle (periodic copies included). An
    /// image is returned as is when it already has this size; resampling an image to
    /// another size takes, for each new pixel, the label at its centre.
    pub fn pixelate(&self, nx: usize, ny: usize) -> Result<PhaseImage> {
        if nx == 0 || ny == 0 {
            return Err(Error::invalid(format!(
                "an image needs at least one pixel per side, got {nx} x {ny}"
            )));
        }
        let (dx, dy) = (self.lx / nx as f64, self.ly / ny as f64);
        let mut labels = vec![MATRIX; nx * ny];
        match &self.phases {
            Phases::Image(image) if image.nx == nx && image.ny == ny => return Ok(image.clone()),
            Phases::Image(_) => {
                for j in 0..ny {
                    for i in 0..nx {
                        let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dy);
                        if self.inclusion_at(x, y) {
                            labels[j * nx + i] = INCLUSION;
                        }
                    }
                }
            }
            Phases::Circles(_) => {
                // Only the pixels in the bounding box of each copy that meets the cell.
                for copy in self.circle_images_meeting(0.0, self.lx, 0.0, self.ly) {
                    let [cx, cy] = copy.centre;
                    let r = copy.radius;
                    // Pixel centres (i + 1/2) dx inside (cx - r, cx + r).
                    let first = |low: f64, size: f64| ((low / size - 0.5).ceil()).max(0.0) as usize;
                    let last = |high: f64, size: f64, count: usize| {
                        (((high / size - 0.5).floor()).max(-1.0) as i64).min(count as i64 - 1)
                    };
                    let (i0, i1) = (first(cx - r, dx), last(cx + r, dx, nx));
                    let (j0, j1) = (first(cy - r, dy), last(cy + r, dy, ny));
                    for j in j0 as i64..=j1 {
                        let y = (j as f64 + 0.5) * dy - cy;
                        for i in i0 as i64..=i1 {
                            let x = (i as f64 + 0.5) * dx - cx;
                            if x * x + y * y < r * r {
                                labels[j as usize * nx + i as usize] = INCLUSION;
                            }
                        }
                    }
                }
            }
        }
        Ok(PhaseImage { nx, ny, labels })
    }
}

fn validate_image(image: &PhaseImage) -> Result<()> {
    if image.nx == 0 || image.ny == 0 {
        return Err(Error::invalid(format!(
            "the phase image is empty ({} x {} pixels)",
            image.nx, image.ny
        )));
    }
    if image.labels.len() != image.nx * image.ny {
        return Err(Error::invalid(format!(
            "the phase image of {} x {} pixels has {} labels, expected {}",
            image.nx,
            image.ny,
            image.labels.len(),
            image.nx * image.ny
        )));
    }
    if let Some(k) = image.labels.iter().position(|&l| l > INCLUSION) {
        return Err(Error::invalid(format!(
            "pixel ({}, {}) has label {}: labels are 0 (matrix) or 1 (inclusion)",
            k % image.nx,
            k / image.nx,
            image.labels[k]
        )));
    }
    let inclusion = image.inclusion_pixels();
    if inclusion == 0 {
        return Err(Error::invalid(
            "the phase image has no inclusion pixel (all matrix): check the threshold",
        ));
    }
    if inclusion == image.labels.len() {
        return Err(Error::invalid(
            "the phase image has no matrix pixel (all inclusion): check the threshold",
        ));
    }
    Ok(())
}
