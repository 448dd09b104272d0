//! Convex polygons with labelled sides, clipped by half-planes (Sutherland-Hodgman on a
//! convex polygon, which stays convex).

use super::{Side, Wall};

/// A convex polygon, counter-clockwise; `sides[k]` labels the side from `vertices[k]` to
/// `vertices[(k + 1) % n]`.
#[derive(Debug, Clone)]
pub(crate) struct LabelledPolygon {
    pub vertices: Vec<[f64; 2]>,
    pub sides: Vec<Side>,
}

impl LabelledPolygon {
    /// The square [0, L]^2, counter-clockwise from the origin.
    pub fn square(side: f64) -> Self {
        Self::rectangle([0.0, 0.0], [side, side])
    }

    /// The rectangle [lo, hi], counter-clockwise from `lo`, its sides labelled with the
    /// walls they lie on.
    pub fn rectangle(lo: [f64; 2], hi: [f64; 2]) -> Self {
        LabelledPolygon {
            vertices: vec![lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]],
            sides: vec![
                Side::Wall(Wall::Bottom),
                Side::Wall(Wall::Right),
                Side::Wall(Wall::Top),
                Side::Wall(Wall::Left),
            ],
        }
    }

    /// Keeps the part where `signed(x) <= 0`, with `signed` affine in x; the new side
    /// (on the line `signed = 0`) gets the label `label`.
    pub fn clip(&mut self, signed: impl Fn([f64; 2]) -> f64, label: Side) {
        let n = self.vertices.len();
        if n == 0 {
            return;
        }
        let values: Vec<f64> = self.vertices.iter().map(|&v| signed(v)).collect();
        if values.iter().all(|&s| s <= 0.0) {
            return;
        }
        let mut vertices = Vec::with_capacity(n + 1);
        let mut sides = Vec::with_capacity(n + 1);
        for k in 0..n {
            let a = self.vertices[k];
            let b = self.vertices[(k + 1) % n];
            let (sa, sb) = (values[k], values[(k + 1) % n]);
            let crossing = |sa: f64, sb: f64| {
                let t = sa / (sa - sb);
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            };
            if sa <= 0.0 {
                vertices.push(a);
                sides.push(self.sides[k]);
                if sb > 0.0 {
                    vertices.push(crossing(sa, sb));
                    sides.push(label);
                }
            } else if sb <= 0.0 {
                vertices.push(crossing(sa, sb));
                sides.push(self.sides[k]);
            }
        }
        self.vertices = vertices;
        self.sides = sides;
    }

    /// Removes vertices closer than `tolerance` to the previous kept vertex (sides of
    /// length below `tolerance`, produced when a clipping line passes through a vertex).
    pub fn merge_close_vertices(&mut self, tolerance: f64) {
        let n = self.vertices.len();
        if n < 2 {
            return;
        }
        let close = |a: [f64; 2], b: [f64; 2]| super::length(a[0] - b[0], a[1] - b[1]) < tolerance;
        let mut vertices: Vec<[f64; 2]> = Vec::with_capacity(n);
        let mut sides: Vec<Side> = Vec::with_capacity(n);
        for k in 0..n {
            let v = self.vertices[k];
            match vertices.last() {
                // The side from the last kept vertex to v is negligible: drop v, the last
                // kept vertex takes v's outgoing side.
                Some(&last) if close(last, v) => {
                    if let Some(s) = sides.last_mut() {
                        *s = self.sides[k];
                    }
                }
                _ => {
                    vertices.push(v);
                    sides.push(self.sides[k]);
                }
            }
        }
        // Closing side: from the last kept vertex back to the first.
        while vertices.len() > 1 {
            let last = vertices.len() - 1;
            if close(vertices[last], vertices[0]) {
                vertices.pop();
                sides.pop();
            } else {
                break;
            }
        }
        self.vertices = vertices;
        self.sides = sides;
    }

    /// Signed area (positive for counter-clockwise), computed about `origin` to limit
    /// round-off.
    pub fn area_about(&self, origin: [f64; 2]) -> f64 {
        polygon_area_about(&self.vertices, origin)
    }
}

/// Shoelace area of a closed polygon about `origin` (positive when counter-clockwise).
pub fn polygon_area_about(vertices: &[[f64; 2]], origin: [f64; 2]) -> f64 {
    let n = vertices.len();
    let mut twice = 0.0;
    for k in 0..n {
        let a = vertices[k];
        let b = vertices[(k + 1) % n];
        twice += (a[0] - origin[0]) * (b[1] - origin[1]) - (b[0] - origin[0]) * (a[1] - origin[1]);
    }
    0.5 * twice
}
