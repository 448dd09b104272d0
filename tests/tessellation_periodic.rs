//! The periodic tessellation: cells tile the torus, every cell is closed, bonds are
//! listed once with consistent shifts, and translating the points gives the same network.

use demhom::stages::packing::{pack_periodic, PackingBoundary, PackingConfig, PeriodicPacking};
use demhom::stages::tessellation::{tessellate_periodic, Network, Side};

fn packing(n: usize, seed: u64, lengths: [f64; 2]) -> PeriodicPacking {
    let config = PackingConfig {
        particles: n,
        seed,
        boundary: PackingBoundary::Periodic,
        ..Default::default()
    };
    pack_periodic(&config, lengths).expect("periodic packing")
}

/// Sum over the bonds of s_b d_b n_b (x) n_b (m^2).
fn fabric(network: &Network) -> [[f64; 2]; 2] {
    let mut t = [[0.0; 2]; 2];
    for b in &network.bonds {
        for (r, row) in t.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += b.face_length * b.distance * b.normal[r] * b.normal[c];
            }
        }
    }
    t
}

#[test]
fn cells_tile_the_torus_and_are_closed() {
    for (lengths, seed) in [([0.03, 0.03], 1), ([0.04, 0.025], 2)] {
        let p = packing(700, seed, lengths);
        let net = tessellate_periodic(&p).unwrap();
        let area = lengths[0] * lengths[1];
        let sum: f64 = net.cells.iter().map(|c| c.area).sum();
        assert!(
            (sum - area).abs() <= 1e-12 * area,
            "area sum {sum} vs {area}"
        );
        assert_eq!(net.period, Some(lengths));
        assert_eq!(net.stats.boundary_cells, 0);
        let scale = lengths[0].max(lengths[1]);
        // Each cell is closed: sum over its faces of s n (outward) vanishes. The faces are
        // the bonds with the normal pointing away from the particle.
        let mut closure = vec![[0.0f64; 2]; net.len()];
        for b in &net.bonds {
            for (k, n) in b.normal.iter().enumerate() {
                closure[b.i][k] += b.face_length * n;
                closure[b.j][k] -= b.face_length * n;
            }
            // The branch vector reaches the image of j.
            let image = net.image_of_j(b);
            let c = net.centres[b.i];
            let d = ((image[0] - c[0]).powi(2) + (image[1] - c[1]).powi(2)).sqrt();
            assert!((d - b.distance).abs() <= 1e-12 * scale);
            assert!(b.face_length > 0.0 || b.contact);
            assert!(b.i < b.j || (b.i == b.j && b.shift > [0, 0]));
        }
        for (k, c) in closure.iter().enumerate() {
            assert!(
                c[0].hypot(c[1]) <= 1e-9 * scale,
                "cell {k} not closed: {c:?}"
            );
            let cell = &net.cells[k];
            assert!(cell.area > 0.0 && cell.walls.is_empty());
            assert!(cell.sides.iter().all(|s| matches!(s, Side::Neighbour(_))));
        }
        // Bonds are listed once: (i, j, shift) unique.
        let mut keys: Vec<_> = net.bonds.iter().map(|b| (b.i, b.j, b.shift)).collect();
        let total = keys.len();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), total);
        // Some bonds cross the cell boundary.
        assert!(net.bonds.iter().any(|b| b.shift != [0, 0]));
        // On a periodic Voronoi tessellation sum_b s_b d_b n n = Lx Ly I exactly (the
        // divergence theorem over each cell; the tangential parts cancel across faces).
        let t = fabric(&net);
        assert!((t[0][0] - area).abs() <= 1e-9 * area, "{t:?}");
        assert!((t[1][1] - area).abs() <= 1e-9 * area, "{t:?}");
        assert!(t[0][1].abs() <= 1e-9 * area, "{t:?}");
    }
}

#[test]
fn translating_the_points_gives_the_same_network() {
    let lengths = [0.03, 0.03];
    let p = packing(500, 4, lengths);
    let net = tessellate_periodic(&p).unwrap();
    let mut moved = p.clone();
    let shift = [0.37 * lengths[0], 0.61 * lengths[1]];
    for c in &mut moved.centres {
        for k in 0..2 {
            c[k] = (c[k] + shift[k]).rem_euclid(lengths[k]);
        }
    }
    let other = tessellate_periodic(&moved).unwrap();
    assert_eq!(net.bonds.len(), other.bonds.len());
    assert_eq!(net.stats.contacts, other.stats.contacts);
    for (a, b) in net.cells.iter().zip(&other.cells) {
        assert!((a.area - b.area).abs() <= 1e-12 * lengths[0] * lengths[1]);
    }
    // The same bonds up to relabelling of the shift: compare (i, j, face, distance).
    let list = |n: &Network| {
        let mut v: Vec<(usize, usize, f64, f64)> = n
            .bonds
            .iter()
            .map(|b| (b.i, b.j, b.face_length, b.distance))
            .collect();
        v.sort_by(|x, y| (x.0, x.1, x.2).partial_cmp(&(y.0, y.1, y.2)).unwrap());
        v
    };
    for (a, b) in list(&net).iter().zip(&list(&other)) {
        assert_eq!((a.0, a.1), (b.0, b.1));
        assert!((a.2 - b.2).abs() <= 1e-12 * lengths[0], "{a:?} {b:?}");
        assert!((a.3 - b.3).abs() <= 1e-12 * lengths[0], "{a:?} {b:?}");
    }
}

#[test]
fn deterministic_and_bad_input_is_an_error() {
    let p = packing(300, 7, [0.02, 0.02]);
    assert_eq!(
        tessellate_periodic(&p).unwrap(),
        tessellate_periodic(&p).unwrap()
    );
    let mut outside = p.clone();
    outside.centres[3] = [0.02, 0.01];
    assert!(tessellate_periodic(&outside).is_err());
    let mut empty = p.clone();
    empty.centres.clear();
    empty.radii.clear();
    assert!(tessellate_periodic(&empty).is_err());
    let mut bad = p;
    bad.radii[0] = f64::NAN;
    assert!(tessellate_periodic(&bad).is_err());
}
