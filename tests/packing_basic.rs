//! Packing: geometry, radii statistics, determinism, isotropy, bad input.
//!
//! Fast tests use N = 400..1000. The N = 5000 isotropy test is ignored (about 10-30 s):
//! `cargo test --release --test packing_basic -- --ignored`.

use demhom::stages::packing::radii::{truncated_gaussian_radii, Rng, TRUNCATED_STD_FACTOR};
use demhom::stages::packing::stats::eigenvalues;
use demhom::stages::packing::{pack, Packing, PackingConfig};
use demhom::Error;

const SIDE: f64 = 0.035;

fn packing(n: usize, seed: u64) -> Packing {
    let config = PackingConfig {
        particles: n,
        seed,
        ..Default::default()
    };
    pack(&config, SIDE).expect("packing")
}

#[test]
fn disks_inside_the_square_without_overlap() {
    let p = packing(500, 3);
    assert_eq!(p.centres.len(), 500);
    assert_eq!(p.radii.len(), 500);
    for (c, &r) in p.centres.iter().zip(&p.radii) {
        assert!(r > 0.0 && r.is_finite());
        assert!(c[0] - r >= 0.0 && c[0] + r <= SIDE, "x {c:?} r {r}");
        assert!(c[1] - r >= 0.0 && c[1] + r <= SIDE, "y {c:?} r {r}");
    }
    // The overlap release leaves no overlap: tolerance 1e-12 relative (rounding).
    let mut worst: f64 = 0.0;
    for i in 0..p.radii.len() {
        for j in i + 1..p.radii.len() {
            let d = ((p.centres[i][0] - p.centres[j][0]).powi(2)
                + (p.centres[i][1] - p.centres[j][1]).powi(2))
            .sqrt();
            worst = worst.max((p.radii[i] + p.radii[j] - d) / p.radii[i].min(p.radii[j]));
        }
    }
    assert!(worst <= 1e-12, "largest relative overlap {worst:e}");
    assert!(p.stats.max_overlap <= 1e-12);
    assert!((p.stats.max_overlap - worst.max(0.0)).abs() <= 1e-12);
}

#[test]
fn statistics_are_consistent_and_jammed() {
    let p = packing(1000, 5);
    let s = &p.stats;
    let area: f64 = p.radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
    assert!((s.compacity - area / (SIDE * SIDE)).abs() < 1e-12);
    let mean = p.radii.iter().sum::<f64>() / 1000.0;
    assert!((s.mean_radius - mean).abs() < 1e-15);
    let tolerance = PackingConfig::default().contact_tolerance;
    assert!((s.contact_tolerance - tolerance * mean).abs() < 1e-15);
    // Fabric: symmetric, unit trace.
    assert!((s.fabric[0][0] + s.fabric[1][1] - 1.0).abs() < 1e-12);
    assert_eq!(s.fabric[0][1], s.fabric[1][0]);
    // A jammed frictionless packing with walls, N = 1000: compacity near random close
    // packing of polydisperse disks, about 0.84 (O'Hern, Silbert, Liu and Nagel, Phys.
    // Rev. E 68, 011306 (2003): phi_J = 0.84 for 2D bidisperse disks), a little lower with
    // walls (band 0.82..0.87; measured 0.837 for seed 1); an isostatic network (z = 2 d = 4
    // for frictionless disks, fewer next to the walls; band 3.5..4.6, measured 3.83) with
    // rattlers (fewer than 3 contacts) a minority (measured 131 of 1000; band 250).
    assert!(s.compacity > 0.82 && s.compacity < 0.87, "{s:?}");
    assert!(
        s.coordination_contacts > 3.5 && s.coordination_contacts < 4.6,
        "{s:?}"
    );
    assert!(s.rattlers < 250, "{s:?}");
    assert!(s.events > 0 && s.dem_steps > 0 && s.seconds > 0.0);
    let line = demhom::stages::packing::json_line(&p);
    for key in [
        "particles",
        "compacity",
        "coordination_contacts",
        "rattlers",
        "cv",
        "seconds",
    ] {
        assert!(line.get(key).is_some(), "{key}");
    }
}

#[test]
fn radii_follow_the_truncated_gaussian() {
    let n = 200_000;
    let cv = 0.3;
    let mut rng = Rng::new(11);
    let a = truncated_gaussian_radii(n, cv, &mut rng);
    let mean = a.iter().sum::<f64>() / n as f64;
    let var = a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
    let measured_cv = var.sqrt() / mean;
    // Sampling errors (4 standard errors): mean cv/sqrt(n); CV about
    // cv sqrt(1/(2n) + cv^2/n) for a near-Gaussian sample.
    assert!((mean - 1.0).abs() < 4.0 * cv / (n as f64).sqrt(), "{mean}");
    let se_cv = cv * (0.5 / n as f64 + cv * cv / n as f64).sqrt();
    assert!((measured_cv - cv).abs() < 4.0 * se_cv, "{measured_cv}");
    // Truncation at +-2 parent sigmas.
    let sigma = cv / TRUNCATED_STD_FACTOR;
    let (lo, hi) = a
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(lo >= 1.0 - 2.0 * sigma && hi <= 1.0 + 2.0 * sigma);
    assert!(lo < 1.0 - 1.9 * sigma && hi > 1.0 + 1.9 * sigma);
}

#[test]
fn packing_radii_have_the_requested_cv() {
    let n = 1000;
    for seed in [1, 2] {
        let p = packing(n, seed);
        let cv = PackingConfig::default().cv;
        // 4 standard errors of a sample CV (see radii_follow_the_truncated_gaussian).
        let se_cv = cv * (0.5 / n as f64 + cv * cv / n as f64).sqrt();
        assert!((p.stats.cv - cv).abs() < 4.0 * se_cv, "{}", p.stats.cv);
    }
}

#[test]
fn same_seed_same_packing_other_seed_other_packing() {
    let a = packing(400, 7);
    let b = packing(400, 7);
    assert_eq!(a.centres, b.centres);
    assert_eq!(a.radii, b.radii);
    let (mut sa, mut sb) = (a.stats.clone(), b.stats.clone());
    sa.seconds = 0.0;
    sb.seconds = 0.0;
    assert_eq!(sa, sb);
    let c = packing(400, 8);
    assert_ne!(a.radii, c.radii);
    assert_ne!(a.centres, c.centres);
}

#[test]
fn bad_input_is_an_error() {
    let ok = PackingConfig {
        particles: 100,
        ..Default::default()
    };
    let bad_configs = [
        PackingConfig {
            particles: 0,
            ..ok.clone()
        },
        PackingConfig {
            particles: 1,
            ..ok.clone()
        },
        PackingConfig {
            cv: -0.1,
            ..ok.clone()
        },
        PackingConfig {
            cv: 1.0,
            ..ok.clone()
        },
        PackingConfig {
            cv: f64::NAN,
            ..ok.clone()
        },
        PackingConfig {
            contact_tolerance: -1.0,
            ..ok.clone()
        },
    ];
    for config in &bad_configs {
        assert!(matches!(config.validate(), Err(Error::InvalidInput(_))));
        assert!(matches!(pack(config, SIDE), Err(Error::InvalidInput(_))));
    }
    for side in [f64::NAN, f64::INFINITY, 0.0, -1.0] {
        assert!(matches!(pack(&ok, side), Err(Error::InvalidInput(_))));
    }
}

#[test]
#[ignore = "N = 5000 packing, about 10-30 s: run with --ignored"]
fn contact_fabric_is_isotropic_at_5000() {
    // The fabric of M contact directions has eigenvalues (1 +- |z|) / 2 with z the mean
    // of exp(2 i theta), so (high - low) / high is about 2 |z|. For M independent
    // isotropic directions 2 |z| is Rayleigh distributed, P(2 |z| > a) = exp(-a^2 M / 4):
    // with the M of about 8600 contacts of N = 5000 (z = 3.94 on 4382 non-rattlers), a =
    // 0.06 is exceeded with probability 4e-4. Measured 0.0039 (seed 1), 0.0091 (seed 2).
    let p = packing(5000, 1);
    let [low, high] = eigenvalues(&p.stats.fabric);
    assert!((high - low) / high < 0.06, "fabric {:?}", p.stats.fabric);
}

#[test]
fn compaction_that_cannot_jam_in_its_step_limit_is_not_converged() {
    // Growing the disks from the LS state to the target overlap takes many steps; 10 is
    // far too few, and the packing must say so instead of returning an unjammed packing.
    let config = PackingConfig {
        particles: 200,
        dem_max_steps: 10,
        ..PackingConfig::default()
    };
    match pack(&config, SIDE) {
        Err(Error::NotConverged {
            solver, iterations, ..
        }) => {
            assert_eq!(iterations, 10);
            assert!(solver.contains("compaction"), "{solver}");
        }
        Err(e) => panic!("expected NotConverged, got {e}"),
        Ok(_) => panic!("10 steps jammed a packing"),
    }
}
