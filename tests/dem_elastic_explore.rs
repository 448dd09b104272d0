use demhom::config::Config;
use demhom::dem::elastic::*;
#[test]
#[ignore]
fn explore() {
    let mut config = Config::default();
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    config.packing.particles = n;
    let t = std::time::Instant::now();
    let net = build_network(&config.packing, 0.035).unwrap();
    println!(
        "network {} particles {} bonds in {:?}",
        net.centres.len(),
        net.bonds.len(),
        t.elapsed()
    );
    demhom::tessellation::output::write_network_json(
        &net,
        std::path::Path::new(&format!("/tmp/dem_elastic_net_{n}.json")),
    )
    .unwrap();
}
#[test]
#[ignore]
fn art() {
    let config = Config::default();
    let path = std::env::var("NET").unwrap();
    let net = demhom::tessellation::output::read_network_json(std::path::Path::new(&path)).unwrap();
    let a = artifacts_for_network(&config, &net, std::path::Path::new("/tmp/de_art"), false).unwrap();
    println!("{}", a.report);
}
