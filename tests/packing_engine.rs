//! The event-driven growth engine (walls or periodic), the periodic packing and the
//! jammed compaction: geometry to rounding, determinism, statistics between boundaries.

use demhom::stages::packing::events::{
    grow, grow_with, Boundary, GrowthOutcome, GrowthParams, Masses, PairSearch,
};
use demhom::stages::packing::radii::{truncated_gaussian_radii, Rng};
use demhom::stages::packing::{
    pack, pack_periodic, Compaction, PackingBoundary, PackingConfig, PeriodicPacking,
};

/// Relative rounding allowance of the geometric checks.
const ROUNDING: f64 = 1e-12;

/// Random non-overlapping disks of relative radii `a` at radius scale `scale` in the box
/// (rejection sampling, all pairs; walls keep the disks inside).
fn random_start(
    a: &[f64],
    scale: f64,
    lengths: [f64; 2],
    periodic: bool,
    rng: &mut Rng,
) -> Vec<[f64; 2]> {
    let mut placed: Vec<[f64; 2]> = Vec::new();
    for (i, &ai) in a.iter().enumerate() {
        let r = ai * scale;
        loop {
            let p = if periodic {
                [lengths[0] * rng.uniform(), lengths[1] * rng.uniform()]
            } else {
                [
                    r + (lengths[0] - 2.0 * r) * rng.uniform(),
                    r + (lengths[1] - 2.0 * r) * rng.uniform(),
                ]
            };
            let free = placed.iter().enumerate().all(|(j, q)| {
                let d = separation(p, *q, lengths, periodic);
                d > (ai + a[j]) * scale
            });
            if free {
                placed.push(p);
                break;
            }
        }
        assert_eq!(placed.len(), i + 1);
    }
    placed
}

fn separation(p: [f64; 2], q: [f64; 2], lengths: [f64; 2], periodic: bool) -> f64 {
    let mut d = [q[0] - p[0], q[1] - p[1]];
    if periodic {
        for k in 0..2 {
            d[k] -= lengths[k] * (d[k] / lengths[k]).round();
        }
    }
    (d[0] * d[0] + d[1] * d[1]).sqrt()
}

/// Largest relative overlap (r_i + r_j - d_ij) / (r_i + r_j) over all pairs (all pairs,
/// minimum image when periodic), and for walls the largest protrusion (r - wall gap) / r.
fn worst_overlap(p: &[[f64; 2]], r: &[f64], lengths: [f64; 2], periodic: bool) -> (f64, f64) {
    let mut pair: f64 = f64::NEG_INFINITY;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = separation(p[i], p[j], lengths, periodic);
            pair = pair.max((r[i] + r[j] - d) / (r[i] + r[j]));
        }
    }
    let mut wall: f64 = f64::NEG_INFINITY;
    if !periodic {
        for (q, &ri) in p.iter().zip(r) {
            let gap = q[0].min(q[1]).min(lengths[0] - q[0]).min(lengths[1] - q[1]);
            wall = wall.max((ri - gap) / ri);
        }
    }
    (pair, wall)
}

fn engine_params(lengths: [f64; 2], boundary: Boundary, reach: f64, stop: f64) -> GrowthParams {
    GrowthParams {
        lengths,
        boundary,
        masses: Masses::RadiusSquared,
        cells: [
            ((lengths[0] / reach).floor() as usize).max(1),
            ((lengths[1] / reach).floor() as usize).max(1),
        ],
        growth_rate: 0.01,
        stop_scale: stop,
        stop_pressure: 1e4,
        max_events_per_disk: 20_000,
    }
}

/// Grows 300 polydisperse disks (CV 0.3) in a 20 x 15 box in stages, checking after each
/// that no pair overlaps and (walls) no disk leaves the box, to 1e-12 relative.
fn staged_growth(boundary: Boundary) -> f64 {
    let periodic = boundary == Boundary::Periodic;
    let lengths = [20.0, 15.0];
    let mut rng = Rng::new(41);
    let a = truncated_gaussian_radii(300, 0.3, &mut rng);
    let area: f64 = a.iter().map(|x| std::f64::consts::PI * x * x).sum();
    let a_max = a.iter().cloned().fold(0.0, f64::max);
    let scale_of = |phi: f64| (phi * lengths[0] * lengths[1] / area).sqrt();
    let mut scale = scale_of(0.3);
    let mut positions = random_start(&a, scale, lengths, periodic, &mut rng);
    let reach = 2.0 * a_max * scale_of(0.9069) * 1.001;
    for phi in [0.5f64, 0.7, 0.78, 0.95] {
        let params = engine_params(lengths, boundary, reach, scale_of(phi.min(0.9)));
        let outcome = grow(&mut positions, &a, &mut scale, &params, &mut rng);
        assert!(outcome.events > 0);
        let radii: Vec<f64> = a.iter().map(|x| x * scale).collect();
        let (pair, wall) = worst_overlap(&positions, &radii, lengths, periodic);
        assert!(
            pair <= ROUNDING,
            "{boundary:?} phi {phi}: pair overlap {pair:e}"
        );
        if periodic {
            for p in &positions {
                assert!((0.0..lengths[0]).contains(&p[0]) && (0.0..lengths[1]).contains(&p[1]));
            }
        } else {
            assert!(
                wall <= ROUNDING,
                "{boundary:?} phi {phi}: wall overlap {wall:e}"
            );
        }
        if phi < 0.9 {
            assert!(outcome.reached, "{boundary:?}: stopped before phi {phi}");
        } else {
            // The last stage cannot reach 0.9: it jams first (pressure stop).
            assert!(!outcome.reached && outcome.pressure > 1e4);
        }
    }
    area * scale * scale / (lengths[0] * lengths[1])
}

#[test]
fn walls_engine_keeps_disks_apart_and_inside() {
    let phi = staged_growth(Boundary::Walls);
    // Jammed at Z = 1e4 between walls, N = 300: near random close packing, 0.80..0.87.
    assert!(phi > 0.80 && phi < 0.87, "{phi}");
}

#[test]
fn periodic_engine_keeps_disks_apart_under_the_minimum_image() {
    let phi = staged_growth(Boundary::Periodic);
    assert!(phi > 0.80 && phi < 0.87, "{phi}");
}

fn config(n: usize, seed: u64, boundary: PackingBoundary, compaction: Compaction) -> PackingConfig {
    PackingConfig {
        particles: n,
        seed,
        boundary,
        compaction,
        ..Default::default()
    }
}

fn periodic(n: usize, seed: u64, compaction: Compaction, lengths: [f64; 2]) -> PeriodicPacking {
    pack_periodic(
        &config(n, seed, PackingBoundary::Periodic, compaction),
        lengths,
    )
    .expect("periodic packing")
}

#[test]
fn periodic_packing_is_overlap_free_in_the_cell_with_its_compacity() {
    let lengths = [0.04, 0.03];
    let p = periodic(600, 3, Compaction::OverlapFree, lengths);
    assert_eq!(p.centres.len(), 600);
    for c in &p.centres {
        assert!((0.0..lengths[0]).contains(&c[0]) && (0.0..lengths[1]).contains(&c[1]));
    }
    let (pair, _) = worst_overlap(&p.centres, &p.radii, lengths, true);
    assert!(pair <= ROUNDING, "pair overlap {pair:e}");
    assert!(
        p.stats.max_overlap <= 2.0 * ROUNDING,
        "{}",
        p.stats.max_overlap
    );
    let area: f64 = p.radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    let phi = area / (lengths[0] * lengths[1]);
    assert!((p.stats.compacity - phi).abs() <= 1e-12 * phi);
    // Jammed polydisperse disks without walls: 0.83..0.87 (O'Hern et al. 2003 give 0.84
    // for bidisperse disks).
    assert!(phi > 0.83 && phi < 0.87, "{phi}");
    // No walls: every held disk has at least 3 disk contacts, so z >= 3; isostatic ~4.
    assert!(
        p.stats.coordination_contacts > 3.5 && p.stats.coordination_contacts < 4.6,
        "{:?}",
        p.stats
    );
    assert_eq!(p.stats.overlapping_pairs, 0);
}

#[test]
fn same_seed_same_packing_bit_for_bit() {
    for compaction in [Compaction::OverlapFree, Compaction::Jammed] {
        let a = periodic(300, 9, compaction, [0.03, 0.03]);
        let b = periodic(300, 9, compaction, [0.03, 0.03]);
        assert_eq!(a.centres, b.centres);
        assert_eq!(a.radii, b.radii);
        let (mut sa, mut sb) = (a.stats.clone(), b.stats.clone());
        sa.seconds = 0.0;
        sb.seconds = 0.0;
        assert_eq!(sa, sb);
        let c = periodic(300, 10, compaction, [0.03, 0.03]);
        assert_ne!(a.centres, c.centres);
    }
    let walls = config(300, 9, PackingBoundary::Walls, Compaction::Jammed);
    let (a, b) = (pack(&walls, 0.03).unwrap(), pack(&walls, 0.03).unwrap());
    assert_eq!(a.centres, b.centres);
    assert_eq!(a.radii, b.radii);
}

#[test]
fn jammed_compaction_reaches_the_target_compacity_with_small_overlaps() {
    for boundary in [PackingBoundary::Walls, PackingBoundary::Periodic] {
        let cfg = config(1000, 1, boundary, Compaction::Jammed);
        let free = config(1000, 1, boundary, Compaction::OverlapFree);
        let (s, s_free) = match boundary {
            // (the two packings share their LS and DEM stages; only the last differs)
            PackingBoundary::Walls => (
                pack(&cfg, 0.035).unwrap().stats,
                pack(&free, 0.035).unwrap().stats,
            ),
            PackingBoundary::Periodic => (
                pack_periodic(&cfg, [0.035, 0.035]).unwrap().stats,
                pack_periodic(&free, [0.035, 0.035]).unwrap().stats,
            ),
        };
        assert!((s.compacity - 0.85).abs() < 0.005, "{boundary:?} {s:?}");
        // Compressed from jamming (about 0.84) to 0.85: radii up by about 0.6 %, so the
        // overlaps are of order 1 % of a radius (mean below 2 %). The contact stiffness
        // grows with the reduced mass (a_i^2), so a small disk squeezed between large
        // ones overlaps most relative to its radius: measured 13.4 % (walls, seed 1);
        // bound 20 %.
        assert!(
            s.max_overlap > 0.0 && s.max_overlap < 0.2,
            "{boundary:?} {s:?}"
        );
        assert!(
            s.mean_overlap > 0.0 && s.mean_overlap < 0.02,
            "{boundary:?} {s:?}"
        );
        assert!(s.overlapping_pairs > 1000, "{boundary:?} {s:?}");
        // Past jamming the network gains contacts and loses rattlers (measured, seed 1:
        // walls z 3.832 -> 4.166, rattlers 131 -> 47; periodic z 4.079 -> 4.139, the
        // periodic packing jamming closer to 0.85).
        assert!(
            s.coordination_contacts > s_free.coordination_contacts + 0.03,
            "{boundary:?} {} vs {}",
            s.coordination_contacts,
            s_free.coordination_contacts
        );
        assert!(s.rattlers < s_free.rattlers, "{boundary:?}");
        // Same radii law (same seed: the same relative radii).
        assert!((s.cv - s_free.cv).abs() < 1e-12);
        println!(
            "{boundary:?}: compacity {:.4}, z {:.3} (overlap-free {:.3}), rattlers {} ({}), \
             max overlap {:.4}, mean overlap {:.5}",
            s.compacity,
            s.coordination_contacts,
            s_free.coordination_contacts,
            s.rattlers,
            s_free.rattlers,
            s.max_overlap,
            s.mean_overlap
        );
    }
}

#[test]
fn periodic_and_walls_statistics_agree() {
    // Same seed: the same radii, so the same CV to rounding; the compacity without walls
    // lies above the walled one (no wall layer) by less than 0.02; the fabric is
    // isotropic within 0.05 in both.
    let walls = pack(
        &config(1000, 2, PackingBoundary::Walls, Compaction::OverlapFree),
        0.035,
    )
    .unwrap()
    .stats;
    let per = periodic(1000, 2, Compaction::OverlapFree, [0.035, 0.035]).stats;
    assert!((walls.cv - per.cv).abs() < 1e-12);
    let gap = per.compacity - walls.compacity;
    assert!(
        gap > -0.002 && gap < 0.02,
        "{} vs {}",
        per.compacity,
        walls.compacity
    );
    for s in [&walls, &per] {
        assert!((s.fabric[0][0] - 0.5).abs() < 0.05, "{:?}", s.fabric);
        assert!(s.fabric[0][1].abs() < 0.05, "{:?}", s.fabric);
    }
}

#[test]
fn bad_periodic_input_is_an_error() {
    let cfg = config(50, 1, PackingBoundary::Periodic, Compaction::OverlapFree);
    // A cell too narrow to hold 3 contact distances across.
    assert!(pack_periodic(&cfg, [1.0, 0.01]).is_err());
    assert!(pack_periodic(&cfg, [0.0, 1.0]).is_err());
    assert!(pack_periodic(&cfg, [f64::NAN, 1.0]).is_err());
    // The plate packing has walls.
    assert!(pack(&cfg, 1.0).is_err());
}

#[test]
fn a_jammed_packing_tessellates() {
    // Overlapping disks: the plain Voronoi cells of the centres still tile the square
    // (area sum L^2 to 1e-12) and every contact (overlaps included) is a bond.
    let side = 0.035;
    let p = pack(
        &config(1000, 4, PackingBoundary::Walls, Compaction::Jammed),
        side,
    )
    .unwrap();
    assert!(p.stats.overlapping_pairs > 0);
    let net = demhom::stages::tessellation::tessellate(&p).unwrap();
    let s = &net.stats;
    assert!((s.area_sum - side * side).abs() <= 1e-12 * side * side);
    assert_eq!(net.bonds.iter().filter(|b| b.contact).count(), s.contacts);
    assert!(s.contacts >= p.stats.overlapping_pairs);
}

/// Grows `n` polydisperse disks from compacity 0.3 to jamming (or `stop_phi`) with the
/// given pair search; returns the positions, the scale and the outcome.
fn grow_once(
    n: usize,
    boundary: Boundary,
    cells: Option<[usize; 2]>,
    stop_phi: f64,
    search: PairSearch,
) -> (Vec<[f64; 2]>, f64, GrowthOutcome) {
    let periodic = boundary == Boundary::Periodic;
    let side = (n as f64).sqrt();
    let lengths = [side * 1.2, side / 1.2];
    let mut rng = Rng::new(17);
    let a = truncated_gaussian_radii(n, 0.3, &mut rng);
    let area: f64 = a.iter().map(|x| std::f64::consts::PI * x * x).sum();
    let a_max = a.iter().cloned().fold(0.0, f64::max);
    let scale_of = |phi: f64| (phi * lengths[0] * lengths[1] / area).sqrt();
    let mut scale = scale_of(0.3);
    let mut positions = random_start(&a, scale, lengths, periodic, &mut rng);
    let reach = 2.0 * a_max * scale_of(0.9069) * 1.001;
    let mut params = engine_params(lengths, boundary, reach, scale_of(stop_phi));
    if let Some(c) = cells {
        params.cells = c;
    }
    let outcome = grow_with(&mut positions, &a, &mut scale, &params, &mut rng, search);
    (positions, scale, outcome)
}

#[test]
fn batched_pair_search_gives_the_reference_growth_bit_for_bit() {
    // The batched search times the same candidates with the same arithmetic: every
    // event, every position and the final scale must be equal to the last bit, for walls,
    // periodic, and a periodic box of 2 x 1 cells (cells seen twice in the stencil, with
    // two periodic shifts), to jamming (pressure stop) and to a reached scale.
    let cases = [
        (400, Boundary::Walls, None, 0.95),
        (400, Boundary::Periodic, None, 0.95),
        (60, Boundary::Periodic, Some([2, 1]), 0.80),
        (300, Boundary::Walls, None, 0.75),
    ];
    for (n, boundary, cells, stop_phi) in cases {
        let (pa, sa, oa) = grow_once(n, boundary, cells, stop_phi, PairSearch::Batched);
        let (pb, sb, ob) = grow_once(n, boundary, cells, stop_phi, PairSearch::Reference);
        assert!(oa.events > 1000, "{boundary:?} {oa:?}");
        assert_eq!(pa, pb, "{boundary:?} {n}: positions differ");
        assert_eq!(
            sa.to_bits(),
            sb.to_bits(),
            "{boundary:?} {n}: scale differs"
        );
        assert_eq!(oa, ob, "{boundary:?} {n}: counters differ");
        assert_eq!(oa.reached, stop_phi < 0.9, "{boundary:?} {n}: {oa:?}");
    }
}

#[test]
fn batched_and_reference_packings_are_equal_bit_for_bit() {
    // The whole pipeline (growth, DEM, overlap release, statistics) of the default walled
    // packing and a periodic one, seeds 1 and 2: same centres, radii and statistics.
    for seed in [1, 2] {
        let fast = config(1000, seed, PackingBoundary::Walls, Compaction::OverlapFree);
        let reference = PackingConfig {
            lsa_batched_search: false,
            ..fast.clone()
        };
        let (a, b) = (
            pack(&fast, 0.035).unwrap(),
            pack(&reference, 0.035).unwrap(),
        );
        assert_eq!(a.centres, b.centres);
        assert_eq!(a.radii, b.radii);
        let (mut sa, mut sb) = (a.stats.clone(), b.stats.clone());
        sa.seconds = 0.0;
        sb.seconds = 0.0;
        assert_eq!(sa, sb);
        println!(
            "seed {seed}: growth {:.2} s batched, {:.2} s reference ({} events)",
            a.stats.profile.lsa_seconds, b.stats.profile.lsa_seconds, a.stats.events
        );
    }
    let fast = config(500, 3, PackingBoundary::Periodic, Compaction::Jammed);
    let reference = PackingConfig {
        lsa_batched_search: false,
        ..fast.clone()
    };
    let a = pack_periodic(&fast, [0.03, 0.025]).unwrap();
    let b = pack_periodic(&reference, [0.03, 0.025]).unwrap();
    assert_eq!(a.centres, b.centres);
    assert_eq!(a.radii, b.radii);
}
