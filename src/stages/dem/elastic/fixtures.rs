//! Hand-made networks for tests and examples, independent of the packing stage.

use crate::stages::tessellation::{Bond, Network, VoronoiCell, Wall, WallFace};

/// An n x n square grid of touching disks (radius h / 2, h = side / n) in [0, side]^2,
/// bonded along rows, columns and one diagonal per square (a triangulation); the Voronoi
/// cells are the h x h squares, with their wall faces.
pub fn grid_network(n: usize, side: f64) -> Network {
    let h = side / n as f64;
    let id = |i: usize, j: usize| j * n + i;
    let mut centres = Vec::with_capacity(n * n);
    let mut cells = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h);
            centres.push([x, y]);
            let mut walls = Vec::new();
            let face = |wall| WallFace {
                wall,
                length: h,
                distance: 0.5 * h,
            };
            if i == 0 {
                walls.push(face(Wall::Left));
            }
            if i == n - 1 {
                walls.push(face(Wall::Right));
            }
            if j == 0 {
                walls.push(face(Wall::Bottom));
            }
            if j == n - 1 {
                walls.push(face(Wall::Top));
            }
            cells.push(VoronoiCell {
                polygon: vec![
                    [x - 0.5 * h, y - 0.5 * h],
                    [x + 0.5 * h, y - 0.5 * h],
                    [x + 0.5 * h, y + 0.5 * h],
                    [x - 0.5 * h, y + 0.5 * h],
                ],
                area: h * h,
                walls,
                sides: Vec::new(),
            });
        }
    }
    let mut bonds = Vec::new();
    let mut bond = |a: usize, b: usize, face: f64, contact: bool| {
        let (p, q) = (centres[a], centres[b]);
        let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        bonds.push(Bond {
            i: a,
            j: b,
            distance: d,
            normal: [(q[0] - p[0]) / d, (q[1] - p[1]) / d],
            face_length: face,
            contact,
            shift: [0, 0],
        });
    };
    for j in 0..n {
        for i in 0..n {
            if i + 1 < n {
                bond(id(i, j), id(i + 1, j), h, true);
            }
            if j + 1 < n {
                bond(id(i, j), id(i, j + 1), h, true);
            }
            if i + 1 < n && j + 1 < n {
                bond(id(i, j), id(i + 1, j + 1), 0.0, false);
            }
        }
    }
    Network {
        side,
        period: None,
        centres,
        radii: vec![0.5 * h; n * n],
        cells,
        bonds,
        stats: Default::default(),
    }
}
