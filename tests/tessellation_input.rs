//! Determinism and bad input of the tessellation.
//!
//! Run: `cargo test --release --test tessellation_input`.

use demhom::stages::packing::{Packing, PackingStats};
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::Error;

const L: f64 = 0.035;

#[test]
fn same_input_gives_identical_networks_and_different_seeds_differ() {
    let a = tessellate(&synthetic_packing(30, L, 0.4, 21).unwrap()).unwrap();
    let b = tessellate(&synthetic_packing(30, L, 0.4, 21).unwrap()).unwrap();
    // Bit-identical (f64 equality of every field); no Debug dump of a large network.
    assert!(a == b, "two tessellations of the same packing differ");
    let c = tessellate(&synthetic_packing(30, L, 0.4, 22).unwrap()).unwrap();
    assert!(a.centres != c.centres && a.bonds != c.bonds);
}

fn packing(centres: Vec<[f64; 2]>, radii: Vec<f64>, side: f64) -> Packing {
    Packing {
        side,
        centres,
        radii,
        stats: PackingStats::default(),
    }
}

fn assert_invalid(p: &Packing, what: &str) {
    match tessellate(p) {
        Err(Error::InvalidInput(msg)) => {
            assert!(!msg.contains('\n'), "{what}: multi-line message");
            println!("{what}: {msg}");
        }
        other => panic!("{what}: expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let ok = [[0.01, 0.01], [0.02, 0.02]];
    assert_invalid(&packing(vec![], vec![], L), "no particle");
    assert_invalid(&packing(ok.to_vec(), vec![1e-4], L), "radii count");
    assert_invalid(&packing(ok.to_vec(), vec![1e-4; 2], f64::NAN), "NaN side");
    assert_invalid(
        &packing(ok.to_vec(), vec![1e-4; 2], f64::INFINITY),
        "infinite side",
    );
    assert_invalid(&packing(ok.to_vec(), vec![1e-4; 2], -1.0), "negative side");
    assert_invalid(
        &packing(vec![[0.01, f64::NAN], [0.02, 0.02]], vec![1e-4; 2], L),
        "NaN centre",
    );
    assert_invalid(
        &packing(vec![[0.01, 0.01], [0.04, 0.02]], vec![1e-4; 2], L),
        "centre outside",
    );
    assert_invalid(
        &packing(vec![[0.0, 0.01], [0.02, 0.02]], vec![1e-4; 2], L),
        "centre on a wall",
    );
    assert_invalid(&packing(ok.to_vec(), vec![1e-4, 0.0], L), "zero radius");
    assert_invalid(&packing(ok.to_vec(), vec![1e-4, f64::NAN], L), "NaN radius");
    assert_invalid(
        &packing(
            vec![[0.01, 0.01], [0.02, 0.02], [0.01, 0.01]],
            vec![1e-4; 3],
            L,
        ),
        "duplicate centres",
    );
    assert!(synthetic_packing(0, L, 0.3, 1).is_err());
    assert!(synthetic_packing(5, L, 0.5, 1).is_err());
    assert!(synthetic_packing(5, f64::NAN, 0.3, 1).is_err());
}

#[test]
fn synthetic_packing_has_no_overlap_and_disks_inside() {
    let p = synthetic_packing(25, L, 0.45, 3).unwrap();
    let n = p.centres.len();
    for i in 0..n {
        let (c, r) = (p.centres[i], p.radii[i]);
        assert!(r > 0.0);
        assert!(c[0] - r >= -1e-18 && c[0] + r <= L + 1e-18);
        assert!(c[1] - r >= -1e-18 && c[1] + r <= L + 1e-18);
        for j in i + 1..n {
            let d = (p.centres[j][0] - c[0]).hypot(p.centres[j][1] - c[1]);
            assert!(d - r - p.radii[j] >= -1e-15 * L, "overlap {i}-{j}");
        }
    }
    assert!(
        p.stats.cv > 0.05,
        "radii are polydisperse: cv {}",
        p.stats.cv
    );
}
