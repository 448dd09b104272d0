//! Geometry of the clipped Voronoi tessellation and the densified network.
//!
//! Run: `cargo test --release --test tessellation_geometry`.

use demhom::stages::packing::{Packing, PackingStats};
use demhom::stages::tessellation::{
    synthetic_packing, tessellate, tessellate_with, Network, Side, TessellationOptions, Wall,
    FACE_TOLERANCE,
};

const L: f64 = 0.035;

fn plain_packing(centres: Vec<[f64; 2]>, radius: f64) -> Packing {
    let n = centres.len();
    Packing {
        side: L,
        centres,
        radii: vec![radius; n],
        stats: PackingStats::default(),
    }
}

/// Uniform random centres (a simple LCG, enough for a test), small equal radii.
fn random_packing(n: usize, seed: u64) -> Packing {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64) / (1u64 << 53) as f64
    };
    let centres = (0..n)
        .map(|_| [L * (0.001 + 0.998 * next()), L * (0.001 + 0.998 * next())])
        .collect();
    plain_packing(centres, 1e-6)
}

/// The packings every geometric test runs on: polydisperse touching disks on a jittered
/// grid (two sizes), a perfect grid (cocircular: degenerate Delaunay), uniform random.
fn packings() -> Vec<(&'static str, Packing)> {
    vec![
        ("jittered 20x20", synthetic_packing(20, L, 0.35, 7).unwrap()),
        (
            "jittered 50x50",
            synthetic_packing(50, L, 0.45, 11).unwrap(),
        ),
        (
            "perfect grid 15x15",
            synthetic_packing(15, L, 0.0, 1).unwrap(),
        ),
        ("random 700", random_packing(700, 3)),
    ]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

#[test]
fn cell_areas_sum_to_the_square() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        let sum: f64 = net.cells.iter().map(|c| c.area).sum();
        let rel = (sum - L * L).abs() / (L * L);
        assert!(rel < 1e-12, "{name}: area sum relative error {rel:e}");
        assert_eq!(net.cells.len(), packing.centres.len());
        for c in &net.cells {
            assert!(c.area > 0.0, "{name}: non-positive cell area");
        }
    }
}

#[test]
fn cells_are_convex_ccw_and_contain_their_centre() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        for (i, c) in net.cells.iter().enumerate() {
            let n = c.polygon.len();
            assert!(n >= 3, "{name}: cell {i} has {n} vertices");
            assert_eq!(c.sides.len(), n, "{name}: cell {i} side labels");
            let p = net.centres[i];
            for k in 0..n {
                let a = c.polygon[k];
                let b = c.polygon[(k + 1) % n];
                let e = c.polygon[(k + 2) % n];
                let (u, v) = (sub(b, a), sub(e, b));
                // Left turn (or straight within round-off) at every vertex.
                assert!(
                    cross(u, v) >= -1e-12 * norm(u) * norm(v),
                    "{name}: cell {i} not convex at vertex {k}"
                );
                // The centre lies strictly left of every side.
                let dist = cross(u, sub(p, a)) / norm(u);
                assert!(
                    dist > 0.0,
                    "{name}: centre {i} not inside its cell (side {k})"
                );
            }
            // Every vertex inside the square.
            for v in &c.polygon {
                assert!(v[0] >= -1e-15 && v[0] <= L + 1e-15 && v[1] >= -1e-15 && v[1] <= L + 1e-15);
            }
        }
    }
}

/// The clipped cells are the Voronoi cells: sample points belong to the cell of their
/// nearest centre (checked against a brute-force nearest search).
#[test]
fn sample_points_lie_in_the_cell_of_their_nearest_centre() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        let m = 37;
        for a in 0..m {
            for b in 0..m {
                let x = [
                    L * (a as f64 + 0.37) / m as f64,
                    L * (b as f64 + 0.61) / m as f64,
                ];
                let (mut best, mut best_d) = (0, f64::INFINITY);
                for (k, p) in net.centres.iter().enumerate() {
                    let d = norm(sub(x, *p));
                    if d < best_d {
                        best_d = d;
                        best = k;
                    }
                }
                let poly = &net.cells[best].polygon;
                let n = poly.len();
                for k in 0..n {
                    let u = sub(poly[(k + 1) % n], poly[k]);
                    assert!(
                        cross(u, sub(x, poly[k])) >= -1e-12 * L * norm(u),
                        "{name}: sample ({}, {}) outside the cell of its nearest centre {best}",
                        x[0],
                        x[1]
                    );
                }
            }
        }
    }
}

/// The side of `cell` labelled with neighbour `j`: (start, end), if any (asserts at most one).
fn face_in_cell(net: &Network, cell: usize, j: usize) -> Option<([f64; 2], [f64; 2])> {
    let c = &net.cells[cell];
    let n = c.polygon.len();
    let found: Vec<usize> = (0..n)
        .filter(|&k| c.sides[k] == Side::Neighbour(j))
        .collect();
    assert!(
        found.len() <= 1,
        "cell {cell} has {} sides with {j}",
        found.len()
    );
    found
        .first()
        .map(|&k| (c.polygon[k], c.polygon[(k + 1) % n]))
}

#[test]
fn faces_are_perpendicular_bisectors_shared_by_the_two_cells_of_their_bond() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        for b in &net.bonds {
            assert!(b.i < b.j);
            let (pi, pj) = (net.centres[b.i], net.centres[b.j]);
            assert!((b.distance - norm(sub(pj, pi))).abs() <= 1e-15 * L);
            assert!((norm(b.normal) - 1.0).abs() < 1e-14);
            assert!(cross(b.normal, sub(pj, pi)).abs() <= 1e-14 * b.distance);
            if b.face_length == 0.0 {
                assert!(
                    b.contact,
                    "{name}: non-contact bond {}-{} without a face",
                    b.i, b.j
                );
                continue;
            }
            assert_eq!(
                net.side_segment(b.i, Side::Neighbour(b.j)),
                face_in_cell(&net, b.i, b.j).map(|(a, c)| [a, c])
            );
            let (a0, a1) = face_in_cell(&net, b.i, b.j)
                .unwrap_or_else(|| panic!("{name}: cell {} lacks face with {}", b.i, b.j));
            let (c0, c1) = face_in_cell(&net, b.j, b.i)
                .unwrap_or_else(|| panic!("{name}: cell {} lacks face with {}", b.j, b.i));
            // Same segment, traversed in opposite directions (both cells counter-clockwise).
            assert!(norm(sub(a0, c1)) < 1e-9 * L && norm(sub(a1, c0)) < 1e-9 * L);
            let s = norm(sub(a1, a0));
            assert!((s - b.face_length).abs() <= 1e-9 * L, "{name}: face length");
            // Perpendicular to the bond, on the bisector.
            let t = sub(a1, a0);
            assert!((t[0] * b.normal[0] + t[1] * b.normal[1]).abs() <= 1e-9 * s);
            let mid = [0.5 * (pi[0] + pj[0]), 0.5 * (pi[1] + pj[1])];
            let off = sub(a0, mid);
            assert!((off[0] * b.normal[0] + off[1] * b.normal[1]).abs() <= 1e-12 * L);
        }
        // Conversely: every neighbour side longer than the face tolerance has its bond.
        let bonds: std::collections::HashMap<(usize, usize), f64> = net
            .bonds
            .iter()
            .map(|b| ((b.i, b.j), b.face_length))
            .collect();
        for (i, c) in net.cells.iter().enumerate() {
            let n = c.polygon.len();
            for k in 0..n {
                if let Side::Neighbour(j) = c.sides[k] {
                    let s = norm(sub(c.polygon[(k + 1) % n], c.polygon[k]));
                    if s > 2.0 * FACE_TOLERANCE * L {
                        let face = bonds.get(&(i.min(j), i.max(j)));
                        assert!(
                            matches!(face, Some(&f) if f > 0.0),
                            "{name}: side {i}-{j} of length {s:e} has no bond face"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn wall_faces_cover_each_wall_once() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        for wall in Wall::ALL {
            let mut total = 0.0;
            for (i, c) in net.cells.iter().enumerate() {
                for f in c.walls.iter().filter(|f| f.wall == wall) {
                    total += f.length;
                    assert_eq!(f.distance, wall.distance(net.centres[i], L));
                    assert!(f.length > 0.0);
                }
                // Wall sides lie on the wall.
                let n = c.polygon.len();
                for k in 0..n {
                    if c.sides[k] == Side::Wall(wall) {
                        for v in [c.polygon[k], c.polygon[(k + 1) % n]] {
                            assert!(
                                wall.distance(v, L).abs() < 1e-15,
                                "{name}: wall side off its wall"
                            );
                        }
                    }
                }
            }
            let rel = (total - L).abs() / L;
            assert!(
                rel < 1e-12,
                "{name}: {wall:?} faces sum to {total} (rel {rel:e})"
            );
        }
        assert_eq!(
            net.stats.boundary_cells,
            net.cells.iter().filter(|c| !c.walls.is_empty()).count()
        );
    }
}

/// Contacts against a brute-force search, the bond list sorted and unique, the sliver
/// rule and the statistics consistent with the lists.
#[test]
fn bonds_are_the_contacts_densified_by_the_delaunay_faces() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        let tol = net.stats.contact_tolerance;
        assert!(tol > 0.0);
        let n = packing.centres.len();
        let mut contacts = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let d = norm(sub(packing.centres[j], packing.centres[i]));
                if d - packing.radii[i] - packing.radii[j] < tol {
                    contacts.push((i, j));
                }
            }
        }
        let flagged: Vec<(usize, usize)> = net
            .bonds
            .iter()
            .filter(|b| b.contact)
            .map(|b| (b.i, b.j))
            .collect();
        assert_eq!(flagged, contacts, "{name}: contact flags");
        assert!(net
            .bonds
            .windows(2)
            .all(|w| (w[0].i, w[0].j) < (w[1].i, w[1].j)));
        let s = &net.stats;
        assert_eq!(s.contacts, contacts.len());
        assert_eq!(s.bonds, net.bonds.len());
        assert_eq!(s.new_bonds, net.bonds.iter().filter(|b| !b.contact).count());
        assert_eq!(
            s.contacts_without_face,
            net.bonds
                .iter()
                .filter(|b| b.contact && b.face_length == 0.0)
                .count()
        );
        assert!(s.contacts_not_delaunay <= s.contacts_without_face);
        // Every bond is a Delaunay edge or a non-Delaunay contact; dropped edges are the rest.
        assert_eq!(
            s.bonds + s.dropped_edges,
            s.delaunay_edges + s.contacts_not_delaunay
        );
        assert!(s.dropped_hull_edges <= s.dropped_edges.min(s.hull_edges));
        assert!((s.coordination - 2.0 * s.bonds as f64 / n as f64).abs() < 1e-12);
        println!(
            "{name}: N {n}, contacts {} (z {:.3}), Delaunay edges {} (z {:.3}), bonds {} (z {:.3}), \
             not Delaunay {}, without face {}, dropped {} (hull {}), max d/(ri+rj) {:.3}",
            s.contacts,
            s.coordination_contacts,
            s.delaunay_edges,
            s.coordination_delaunay,
            s.bonds,
            s.coordination,
            s.contacts_not_delaunay,
            s.contacts_without_face,
            s.dropped_edges,
            s.dropped_hull_edges,
            s.max_bond_ratio
        );
    }
}

/// A planar triangulation of N points with h on the hull has 3N - 3 - h edges (Euler).
#[test]
fn delaunay_edge_count_obeys_euler() {
    let packing = random_packing(500, 9);
    let net = tessellate(&packing).unwrap();
    let s = &net.stats;
    assert_eq!(s.delaunay_edges, 3 * 500 - 3 - s.hull_edges);
}

#[test]
fn tiny_configurations() {
    // One particle: the cell is the square, four wall faces, no bond.
    let one = plain_packing(vec![[0.3 * L, 0.6 * L]], 1e-4);
    let net = tessellate(&one).unwrap();
    assert!(net.bonds.is_empty());
    assert!((net.cells[0].area - L * L).abs() < 1e-15 * L * L);
    assert_eq!(net.cells[0].walls.len(), 4);
    // Two particles: split by the bisector x = L/2.
    let two = plain_packing(vec![[0.25 * L, 0.5 * L], [0.75 * L, 0.5 * L]], 0.25 * L);
    let net = tessellate(&two).unwrap();
    assert_eq!(net.bonds.len(), 1);
    let b = net.bonds[0];
    assert!(b.contact);
    assert!((b.face_length - L).abs() < 1e-15 * L);
    assert_eq!(b.normal, [1.0, 0.0]);
    for c in &net.cells {
        assert!((c.area - 0.5 * L * L).abs() < 1e-15 * L * L);
    }
    // Three collinear particles: two bonds, slab cells.
    let three = plain_packing(
        vec![[0.2 * L, 0.5 * L], [0.5 * L, 0.5 * L], [0.9 * L, 0.5 * L]],
        1e-4,
    );
    let net = tessellate(&three).unwrap();
    assert_eq!(net.bonds.len(), 2);
    assert!((net.cells[1].area - 0.35 * L * L).abs() < 1e-14 * L * L);
}

#[test]
fn explicit_contact_tolerance_changes_only_the_flags_and_zero_face_contacts() {
    let packing = synthetic_packing(20, L, 0.35, 5).unwrap();
    let base = tessellate(&packing).unwrap();
    let wide = tessellate_with(
        &packing,
        &TessellationOptions {
            contact_tolerance: Some(0.2 * packing.stats.mean_radius),
        },
    )
    .unwrap();
    assert!(wide.stats.contacts > base.stats.contacts);
    assert_eq!(wide.cells, base.cells);
    let faced = |net: &Network| -> Vec<(usize, usize, f64)> {
        net.bonds
            .iter()
            .filter(|b| b.face_length > 0.0)
            .map(|b| (b.i, b.j, b.face_length))
            .collect()
    };
    assert_eq!(faced(&wide), faced(&base));
    assert!(tessellate_with(
        &packing,
        &TessellationOptions {
            contact_tolerance: Some(f64::NAN)
        }
    )
    .is_err());
}

/// Divergence theorem on every cell, with the labelled sides: the outward normal of a
/// neighbour side is the unit vector from the centre to the neighbour, of a wall side
/// the wall's outward normal; then sum s_k n_k = 0 and sum s_k (m_k - x_i) n_k^T = V I
/// (m_k the side midpoint). This is what makes a linear field exact in the DEM models.
#[test]
fn cell_sides_satisfy_the_divergence_theorem() {
    for (name, packing) in packings() {
        let net = tessellate(&packing).unwrap();
        for (i, c) in net.cells.iter().enumerate() {
            let x = net.centres[i];
            let n = c.polygon.len();
            let mut sum_n = [0.0; 2];
            let mut sum_t = [[0.0; 2]; 2];
            for k in 0..n {
                let (a, b) = (c.polygon[k], c.polygon[(k + 1) % n]);
                let s = norm(sub(b, a));
                let normal = match c.sides[k] {
                    Side::Neighbour(j) => {
                        let d = sub(net.centres[j], x);
                        [d[0] / norm(d), d[1] / norm(d)]
                    }
                    Side::Wall(w) => w.outward_normal(),
                };
                let m = [0.5 * (a[0] + b[0]) - x[0], 0.5 * (a[1] + b[1]) - x[1]];
                for (p, row) in sum_t.iter_mut().enumerate() {
                    sum_n[p] += s * normal[p];
                    for (q, entry) in row.iter_mut().enumerate() {
                        *entry += s * m[p] * normal[q];
                    }
                }
            }
            let scale = c.area.sqrt();
            assert!(
                norm(sum_n) < 1e-9 * scale,
                "{name}: cell {i} sum s n = {sum_n:?}"
            );
            for (p, row) in sum_t.iter().enumerate() {
                for (q, &value) in row.iter().enumerate() {
                    let expected = if p == q { c.area } else { 0.0 };
                    assert!(
                        (value - expected).abs() < 1e-9 * c.area,
                        "{name}: cell {i} moment {p}{q}: {value} vs {expected}"
                    );
                }
            }
        }
    }
}

/// Two large touching disks A, B with two small disks C, D beside their contact point:
/// D lies in the circumcircle of A, B, C, so the Delaunay edge is C-D, not A-B. The
/// contact A-B is kept as a bond with zero face length and counted.
#[test]
fn a_contact_that_is_not_a_delaunay_edge_is_kept_without_face() {
    let (cx, cy, u) = (0.5 * L, 0.5 * L, 0.1 * L);
    let packing = Packing {
        side: L,
        centres: vec![
            [cx - u, cy],
            [cx + u, cy],
            [cx, cy + 0.5 * u],
            [cx, cy - 0.5 * u],
        ],
        radii: vec![u, u, 0.1 * u, 0.1 * u],
        stats: PackingStats {
            contact_tolerance: 1e-9 * u,
            ..PackingStats::default()
        },
    };
    let net = tessellate(&packing).unwrap();
    let s = &net.stats;
    assert_eq!(s.contacts, 1);
    assert_eq!(s.contacts_not_delaunay, 1);
    assert_eq!(s.contacts_without_face, 1);
    let ab = net.bonds.iter().find(|b| (b.i, b.j) == (0, 1)).unwrap();
    assert!(ab.contact);
    assert_eq!(ab.face_length, 0.0);
    let cd = net.bonds.iter().find(|b| (b.i, b.j) == (2, 3)).unwrap();
    assert!(!cd.contact);
    // The C-D face lies on the bisector y = cy between the bisectors of A-C and B-C.
    assert!(cd.face_length > 0.0);
    assert!(net.side_segment(0, Side::Neighbour(1)).is_none());
}
