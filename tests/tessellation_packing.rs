//! The tessellation on real packings of [`demhom::stages::packing::pack`] and the artifacts
//! writer.
//!
//! Run: `cargo test --release --test tessellation_packing` (the N = 5000 table:
//! `-- --ignored --nocapture`).

use demhom::stages::packing::{pack, PackingConfig};
use demhom::stages::tessellation::tessellate;

const L: f64 = 0.035;

fn describe(n: usize, seed: u64) -> demhom::stages::tessellation::Network {
    let config = PackingConfig {
        particles: n,
        seed,
        ..PackingConfig::default()
    };
    let packing = pack(&config, L).unwrap();
    let start = std::time::Instant::now();
    let net = tessellate(&packing).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    let s = &net.stats;
    println!(
        "N {n}: compacity {:.4}, packing z {:.3} (rattlers {}), contacts {} (2C/N {:.3}), \
         Delaunay z {:.3}, bonds z {:.3}, not Delaunay {}, without face {}, dropped {} (hull {}), \
         new bonds {:.1} %, packing {:.2} s, tessellation {:.4} s",
        packing.stats.compacity,
        packing.stats.coordination_contacts,
        packing.stats.rattlers,
        s.contacts,
        s.coordination_contacts,
        s.coordination_delaunay,
        s.coordination,
        s.contacts_not_delaunay,
        s.contacts_without_face,
        s.dropped_edges,
        s.dropped_hull_edges,
        100.0 * s.new_bonds as f64 / s.bonds as f64,
        packing.stats.seconds,
        seconds
    );
    assert_eq!(s.contact_tolerance, packing.stats.contact_tolerance);
    let rel = (s.area_sum - L * L).abs() / (L * L);
    assert!(rel < 1e-12, "area sum relative error {rel:e}");
    net
}

/// On a real packing the densified coordination lies between the contact and the full
/// Delaunay coordinations and near the paper's 5.9 (5.3..6.0 for N = 300, where the
/// boundary lowers it), and every contact of the packing is a bond.
#[test]
fn real_packing_network() {
    let net = describe(300, 3);
    let s = &net.stats;
    assert!(s.coordination > s.coordination_contacts);
    assert!(
        s.coordination <= s.coordination_delaunay + 2.0 * s.contacts_not_delaunay as f64 / 300.0
    );
    assert!(
        (5.3..6.0).contains(&s.coordination),
        "z = {}",
        s.coordination
    );
    assert_eq!(net.bonds.iter().filter(|b| b.contact).count(), s.contacts);
}

/// N = 5000 (the paper's size): the densified coordination 2 B / N near the paper's 5.9.
/// A planar triangulation of N points with h on the hull has 3 N - 3 - h edges (Euler),
/// so the Delaunay coordination is 6 - (6 + 2 h) / N; the sliver rule drops a few hull
/// edges, the contacts that are not Delaunay edges add a few: band 5.85..6 (measured
/// 5.896, Delaunay 5.990).
#[test]
#[ignore = "N = 5000, prints the statistics"]
fn paper_size_packing_network() {
    let net = describe(5000, 1);
    let s = &net.stats;
    let euler = 6.0 - (6.0 + 2.0 * s.hull_edges as f64) / 5000.0;
    assert!((s.coordination_delaunay - euler).abs() < 1e-12, "{s:?}");
    assert!(
        (5.85..6.0).contains(&s.coordination),
        "z = {}",
        s.coordination
    );
}

#[test]
fn artifacts_write_the_figures_and_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = demhom::app::config::Config::default();
    config.packing.particles = 300;
    let setup = config.setup().unwrap();
    let a = demhom::studies::tessellation::run(&demhom::studies::StudyInput {
        setup: &setup,
        context: &demhom::core::context::RunContext::shared(),
        results: &[],
        quick: true,
        out: dir.path(),
    })
    .unwrap();
    demhom::report::render::render_all(&a.figures, dir.path()).unwrap();
    for f in &a.files {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    for name in [
        "fig1_packing_200.png",
        "fig1_packing_case.png",
        "case_packing.json",
        "case_cells.vtk",
    ] {
        assert!(
            a.files.iter().any(|f| f == name) || a.figures.iter().any(|f| f.file == name),
            "{name} not listed"
        );
        assert!(a.markdown().contains(name) || !name.ends_with(".png"));
    }
    assert!(a.markdown().contains("paper 5.9"));
    let back = demhom::stages::tessellation::output::read_packing_json(
        &dir.path().join("case_packing.json"),
    )
    .unwrap();
    assert_eq!(back.centres.len(), 300);
    println!("{}", a.markdown());
}
