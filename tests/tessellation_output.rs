//! Output files of packings and networks: JSON, CSV, VTK, the Fig. 1 PNG.
//!
//! Run: `cargo test --release --test tessellation_output`.

use demhom::core::case::Cell;
use demhom::report::render::render;
use demhom::stages::tessellation::output::{
    bonds_csv, packing_csv, read_network_json, read_packing_json, write_network_json,
    write_network_vtk, write_packing_csv, write_packing_json,
};
use demhom::stages::tessellation::{synthetic_packing, tessellate};
use demhom::studies::tessellation::figure1;

const L: f64 = 0.035;

fn fibre() -> Cell {
    Cell::single(L, 0.25 * L, 1.0)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 5e-16 * a.abs().max(b.abs())
}

#[test]
fn json_round_trips_packings_and_networks() {
    let dir = tempfile::tempdir().unwrap();
    let packing = synthetic_packing(12, L, 0.3, 4).unwrap();
    let network = tessellate(&packing).unwrap();
    let p = dir.path().join("packing.json");
    write_packing_json(&packing, &p).unwrap();
    let back = read_packing_json(&p).unwrap();
    assert_eq!(back.centres.len(), packing.centres.len());
    // serde_json parses f64 to within one ulp (exact with its float_roundtrip feature).
    for (a, b) in back.centres.iter().zip(&packing.centres) {
        assert!(close(a[0], b[0]) && close(a[1], b[1]));
    }
    for (a, b) in back.radii.iter().zip(&packing.radii) {
        assert!(close(*a, *b), "radius {a:e} read back as {b:e}");
    }
    let q = dir.path().join("network.json");
    write_network_json(&network, &q).unwrap();
    let net = read_network_json(&q).unwrap();
    assert_eq!(net.bonds.len(), network.bonds.len());
    assert_eq!(net.stats.bonds, network.stats.bonds);
    for (a, b) in net.bonds.iter().zip(&network.bonds) {
        assert_eq!((a.i, a.j, a.contact), (b.i, b.j, b.contact));
        assert!(close(a.face_length, b.face_length));
    }
    for (a, b) in net.cells.iter().zip(&network.cells) {
        assert_eq!(a.sides, b.sides);
        assert_eq!(a.walls.len(), b.walls.len());
        assert!(close(a.area, b.area));
    }
    // A file that is not a packing is a clear error.
    std::fs::write(&p, "{\"side\": 1}").unwrap();
    assert!(matches!(
        read_packing_json(&p),
        Err(demhom::Error::InvalidInput(_))
    ));
    assert!(read_packing_json(&dir.path().join("missing.json")).is_err());
}

#[test]
fn csv_holds_x_y_r_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let packing = synthetic_packing(9, L, 0.3, 2).unwrap();
    let path = dir.path().join("packing.csv");
    write_packing_csv(&packing, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text, packing_csv(&packing.centres, &packing.radii));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,r"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 81);
    for (k, row) in rows.iter().enumerate() {
        // Shortest round-trip decimals: bit-identical after parsing.
        assert_eq!(
            row,
            &vec![
                packing.centres[k][0],
                packing.centres[k][1],
                packing.radii[k]
            ]
        );
    }
    let network = tessellate(&packing).unwrap();
    let bonds = bonds_csv(&network);
    assert_eq!(bonds.lines().count(), network.bonds.len() + 1);
}

#[test]
fn vtk_files_describe_particles_cells_and_bonds() {
    let dir = tempfile::tempdir().unwrap();
    let packing = synthetic_packing(16, L, 0.3, 8).unwrap();
    let network = tessellate(&packing).unwrap();
    let cell = fibre();
    let files = write_network_vtk(&network, Some(&cell), dir.path(), "case").unwrap();
    assert_eq!(files.len(), 3);
    let n = network.len();
    let particles = std::fs::read_to_string(&files[0]).unwrap();
    assert!(particles.contains(&format!("POINTS {n} double")));
    assert!(particles.contains(&format!("CELLS {n} {}", 2 * n)));
    assert!(particles.contains("SCALARS radius double 1"));
    assert!(particles.contains("SCALARS phase double 1"));
    // Phase values: as many 1s as centres in the fibre.
    let in_fibre = network.in_fibre(&cell).iter().filter(|&&b| b).count();
    assert!(in_fibre > 0 && in_fibre < n);
    let phase_block: Vec<&str> = particles
        .split("SCALARS phase double 1\nLOOKUP_TABLE default\n")
        .nth(1)
        .unwrap()
        .lines()
        .take(n)
        .collect();
    assert_eq!(
        phase_block.iter().filter(|l| l.starts_with('1')).count(),
        in_fibre
    );
    let cells = std::fs::read_to_string(&files[1]).unwrap();
    let vertices: usize = network.cells.iter().map(|c| c.polygon.len()).sum();
    assert!(cells.contains(&format!("POINTS {vertices} double")));
    assert!(cells.contains(&format!("CELLS {n} {}", vertices + n)));
    assert!(cells.contains(&format!("CELL_DATA {n}")));
    assert!(cells.contains("SCALARS area double 1"));
    let bonds = std::fs::read_to_string(&files[2]).unwrap();
    let m = network.bonds.len();
    assert!(bonds.contains(&format!("CELLS {m} {}", 3 * m)));
    assert!(bonds.contains("SCALARS face_length double 1"));
}

#[test]
fn figure1_shows_disks_and_cells_coloured_by_phase() {
    let dir = tempfile::tempdir().unwrap();
    let packing = synthetic_packing(14, L, 0.25, 5).unwrap();
    let network = tessellate(&packing).unwrap();
    let cell = fibre();
    let path = render(
        &figure1(&network, Some(&cell), "fig1.png", "test packing"),
        dir.path(),
    )
    .unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1800, 960));
    // Map a point of the square to pixels of each panel. Plot area: 830 x 830 pixels,
    // left edge at 35 px in each 900 px panel, top at 60 + 40 + 10 px.
    let to_px = |panel: u32, x: f64, y: f64| -> (u32, u32) {
        let px = panel * 900 + 35 + (x / L * 829.0).round() as u32;
        let py = 110 + ((1.0 - y / L) * 829.0).round() as u32;
        (px, py)
    };
    let mut fibre_disks = 0;
    let mut matrix_disks = 0;
    for (k, c) in network.centres.iter().enumerate() {
        if network.radii[k] < 0.2 * L / 14.0 {
            continue; // too small to hit reliably
        }
        let (px, py) = to_px(0, c[0], c[1]);
        let p = img.get_pixel(px, py).0;
        if cell.inclusion_at(c[0], c[1]) {
            // Orange disk (red channel dominant), unless the fibre outline crosses it.
            if p[0] > 180 && p[2] < 100 {
                fibre_disks += 1;
            }
        } else if p[2] > 150 && p[0] < 130 {
            matrix_disks += 1;
        }
        // The same point in the Voronoi panel lies in its cell: light phase colour.
        let near_fibre_line = {
            let [fx, fy] = cell.single_fibre().unwrap().centre;
            ((c[0] - fx).hypot(c[1] - fy) - cell.single_fibre().unwrap().radius).abs()
                < 4.0 * L / 829.0
        };
        if near_fibre_line {
            continue;
        }
        let (qx, qy) = to_px(1, c[0], c[1]);
        let q = img.get_pixel(qx, qy).0;
        assert!(
            q[0] > 150 && q[1] > 150 && q[2] > 120,
            "cell colour at particle {k}: {q:?}"
        );
    }
    assert!(fibre_disks > 5, "fibre disks seen: {fibre_disks}");
    assert!(matrix_disks > 20, "matrix disks seen: {matrix_disks}");
    // Without a fibre the figure still renders.
    render(&figure1(&network, None, "plain.png", "plain"), dir.path()).unwrap();
}

#[test]
fn packing_file_format_follows_the_extension_and_json_line_has_the_delaunay_coordination() {
    use demhom::stages::tessellation::output::{pack_json_line, write_packing_file};
    let dir = tempfile::tempdir().unwrap();
    let packing = synthetic_packing(8, L, 0.3, 6).unwrap();
    for ext in ["json", "csv", "vtk"] {
        let path = dir.path().join(format!("p.{ext}"));
        write_packing_file(&packing, &path, Some(&fibre())).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 100);
    }
    assert!(matches!(
        write_packing_file(&packing, &dir.path().join("p.txt"), None),
        Err(demhom::Error::InvalidInput(_))
    ));
    let network = tessellate(&packing).unwrap();
    let line = pack_json_line(&packing, &network);
    assert_eq!(
        line["coordination_delaunay"].as_f64(),
        Some(network.stats.coordination)
    );
    assert_eq!(line["particles"].as_u64(), Some(64));
}
