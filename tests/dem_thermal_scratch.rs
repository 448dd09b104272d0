use demhom::analytic::perrins_conductivity;
use demhom::case::Problem;
use demhom::config::{Config, PAPER_CONTRASTS};
use demhom::dem::thermal::*;
use demhom::tessellation::{synthetic_packing, tessellate};

#[test]
#[ignore]
fn scratch() {
    let cfg = Config::default();
    for m in [32usize, 71] {
        let p = synthetic_packing(m, 0.035, 0.3, 1).unwrap();
        let net = tessellate(&p).unwrap();
        for rule in [
            InterfaceRule::Series,
            InterfaceRule::Harmonic,
            InterfaceRule::Centre,
            InterfaceRule::MatrixBound,
        ] {
            let mut worst: f64 = 0.0;
            let mut line = String::new();
            for &c in &PAPER_CONTRASTS {
                let case = cfg.case(Problem::Thermal, c).unwrap();
                let ph = bond_phases(&net, &case);
                let tn = ThermalNetwork::build(
                    &net,
                    &ph,
                    &case,
                    rule,
                    BoundaryRule::WallFaces,
                    25.0,
                    100.0,
                )
                .unwrap();
                let s = solve_steady(&tn).unwrap();
                let f = flux_summary(&tn, &s.temperatures);
                let v = f.etc_eq12 / 30.0;
                let ex = perrins_conductivity(c, case.cell.fraction());
                worst = worst.max(((v - ex) / ex).abs());
                line += &format!(" {:.4}", (v - ex) / ex * 100.0);
            }
            println!(
                "N={} {:?} worst {:.3}% :{}",
                m * m,
                rule,
                worst * 100.0,
                line
            );
        }
    }
}

#[test]
#[ignore]
fn scratch_packing() {
    let mut cfg = Config::default();
    for n in [1000usize, 5000] {
        for seed in [1u64, 2, 3] {
            cfg.packing.particles = n;
            cfg.packing.seed = seed;
            let t0 = std::time::Instant::now();
            let net = build_network(&cfg.packing, 0.035).unwrap();
            let tp = t0.elapsed().as_secs_f64();
            for rule in [
                InterfaceRule::Series,
                InterfaceRule::Harmonic,
                InterfaceRule::Centre,
                InterfaceRule::MatrixBound,
            ] {
                let mut worst: f64 = 0.0;
                let mut line = String::new();
                for &c in &PAPER_CONTRASTS {
                    let case = cfg.case(Problem::Thermal, c).unwrap();
                    let ph = bond_phases(&net, &case);
                    let tn = ThermalNetwork::build(
                        &net,
                        &ph,
                        &case,
                        rule,
                        BoundaryRule::WallFaces,
                        25.0,
                        100.0,
                    )
                    .unwrap();
                    let s = solve_steady(&tn).unwrap();
                    let f = flux_summary(&tn, &s.temperatures);
                    let v = f.etc_eq12 / 30.0;
                    let ex = perrins_conductivity(c, case.cell.fraction());
                    worst = worst.max(((v - ex) / ex).abs());
                    line += &format!(" {:.3}", (v - ex) / ex * 100.0);
                }
                println!(
                    "N={n} seed={seed} pack {tp:.1}s {:?} worst {:.3}% :{}",
                    rule,
                    worst * 100.0,
                    line
                );
            }
        }
    }
}

/// Builds (or loads) the packing network cached in /tmp/dt.
pub fn cached(n: usize, seed: u64) -> demhom::tessellation::Network {
    let path = format!("/tmp/dt/net_{n}_{seed}.json");
    if let Ok(text) = std::fs::read_to_string(&path) {
        return serde_json::from_str(&text).unwrap();
    }
    let mut cfg = Config::default();
    cfg.packing.particles = n;
    cfg.packing.seed = seed;
    let net = build_network(&cfg.packing, 0.035).unwrap();
    std::fs::write(&path, serde_json::to_string(&net).unwrap()).unwrap();
    net
}

#[test]
#[ignore]
fn scratch_cache() {
    for (n, seed) in [
        (1000, 1),
        (1000, 2),
        (1000, 3),
        (5000, 1),
        (5000, 2),
        (5000, 3),
    ] {
        let t = std::time::Instant::now();
        let net = cached(n, seed);
        println!(
            "cached N={n} seed={seed} particles {} bonds {} in {:.1}s",
            net.len(),
            net.bonds.len(),
            t.elapsed().as_secs_f64()
        );
    }
}

#[test]
#[ignore]
fn scratch_measure() {
    let cfg = Config::default();
    let n: usize = std::env::var("DT_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let rules = [
        InterfaceRule::Series,
        InterfaceRule::Harmonic,
        InterfaceRule::Centre,
        InterfaceRule::MatrixBound,
    ];
    let mut worst_by_rule = vec![Vec::new(); rules.len()];
    for seed in [1u64, 2, 3] {
        if !std::path::Path::new(&format!("/tmp/dt/net_{n}_{seed}.json")).exists() {
            continue;
        }
        let net = cached(n, seed);
        for (r, rule) in rules.iter().enumerate() {
            let mut worst: f64 = 0.0;
            let mut line = String::new();
            for &c in &PAPER_CONTRASTS {
                let case = cfg.case(Problem::Thermal, c).unwrap();
                let ph = bond_phases(&net, &case);
                let tn = ThermalNetwork::build(
                    &net,
                    &ph,
                    &case,
                    *rule,
                    BoundaryRule::WallFaces,
                    25.0,
                    100.0,
                )
                .unwrap();
                let s = solve_steady(&tn).unwrap();
                let v = flux_summary(&tn, &s.temperatures).etc_eq12 / 30.0;
                let ex = perrins_conductivity(c, case.cell.fraction());
                worst = worst.max(((v - ex) / ex).abs());
                line += &format!(" {v:.4}");
            }
            worst_by_rule[r].push(worst);
            println!(
                "N={n} seed={seed} {rule:?} worst {:.3}% :{line}",
                worst * 100.0
            );
        }
        let case = cfg.homogeneous_case(Problem::Thermal).unwrap();
        for b in [BoundaryRule::WallFaces, BoundaryRule::Particles] {
            let tn = ThermalNetwork::build(
                &net,
                &bond_phases(&net, &case),
                &case,
                InterfaceRule::Series,
                b,
                25.0,
                100.0,
            )
            .unwrap();
            let s = solve_steady(&tn).unwrap();
            let f = flux_summary(&tn, &s.temperatures);
            println!("N={n} seed={seed} homogeneous {b:?}: boundary {:.5} eq12 {:.5} phi_y {:.1} diff {:.2e}", f.etc_boundary, f.etc_eq12, f.mean_flux[1], f.relative_difference());
        }
    }
    for (r, rule) in rules.iter().enumerate() {
        println!(
            "N={n} {rule:?} worst per seed (%): {:?}",
            worst_by_rule[r]
                .iter()
                .map(|w| (w * 1e5).round() / 1e3)
                .collect::<Vec<_>>()
        );
    }
}
