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
        for rule in [InterfaceRule::Series, InterfaceRule::Harmonic, InterfaceRule::Centre] {
            let mut worst: f64 = 0.0;
            let mut line = String::new();
            for &c in &PAPER_CONTRASTS {
                let case = cfg.case(Problem::Thermal, c).unwrap();
                let ph = bond_phases(&net, &case);
                let tn = ThermalNetwork::build(&net, &ph, &case, rule, BoundaryRule::WallFaces, 25.0, 100.0).unwrap();
                let s = solve_steady(&tn).unwrap();
                let f = flux_summary(&tn, &s.temperatures);
                let v = f.etc_eq12 / 30.0;
                let ex = perrins_conductivity(c, case.cell.fraction());
                worst = worst.max(((v - ex) / ex).abs());
                line += &format!(" {:.4}", (v - ex) / ex * 100.0);
            }
            println!("N={} {:?} worst {:.3}% :{}", m * m, rule, worst * 100.0, line);
        }
    }
}
