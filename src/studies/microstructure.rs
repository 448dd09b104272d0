//! The figure of a microstructure: the periodic cell to scale, its fibres (with the
//! periodic copies of those that cross the boundary, clipped to the cell) or its
//! inclusion pixels, for the report of a benchmark and for `demhom microstructure`.

use crate::core::box_cell::BoxGeometry;
use crate::core::figure::{rectangle, Figure, Layer, Panel, Rgb, BLACK};
use crate::core::microstructure::{PeriodicCell, Phases, INCLUSION};

const MATRIX: Rgb = [205, 222, 240];
const FIBRE: Rgb = [224, 128, 40];

/// The cell `cell` as `file`, headed `title`: the matrix light blue, the inclusions
/// orange, the cell outlined in black. Square pixels of the output for a square cell;
/// the longer side of the cell spans 800 pixels.
pub fn figure(cell: &PeriodicCell, file: &str, title: &str) -> Figure {
    let (lx, ly) = (cell.lx, cell.ly);
    let long = lx.max(ly);
    let (width, height) = (
        (800.0 * lx / long).round().max(200.0) as u32 + 70,
        (800.0 * ly / long).round().max(200.0) as u32 + 120,
    );
    Figure {
        title: Some(title.to_string()),
        ..Figure::new(
            file,
            width,
            height,
            vec![panel(cell, "", [cell.lx, cell.ly])],
        )
    }
}

/// The three orthogonal mid-plane sections of a box ([`BoxGeometry::slice`]) side by
/// side as `file`, headed `title`: normal to z (x right, y up), to y (x, z) and to x
/// (y, z), all to one scale (each panel spans the longest period along both axes).
pub fn slices_figure(geometry: &BoxGeometry, file: &str, title: &str) -> Figure {
    let [lx, ly, lz] = geometry.periods();
    let long = lx.max(ly).max(lz);
    let panels = vec![
        panel(
            &geometry.slice(2),
            &format!("z = {:.4} (x, y)", 0.5 * lz),
            [long; 2],
        ),
        panel(
            &geometry.slice(1),
            &format!("y = {:.4} (x, z)", 0.5 * ly),
            [long; 2],
        ),
        panel(
            &geometry.slice(0),
            &format!("x = {:.4} (y, z)", 0.5 * lx),
            [long; 2],
        ),
    ];
    Figure {
        title: Some(title.to_string()),
        ..Figure::new(file, 1500, 550, panels)
    }
}

/// The panel of the plane cell `cell`, named `name`, over [0, extent[0]] x [0, extent[1]].
fn panel(cell: &PeriodicCell, name: &str, extent: [f64; 2]) -> Panel {
    let (lx, ly) = (cell.lx, cell.ly);
    let mut layers = vec![Layer::Polygons {
        rings: vec![rectangle(0.0, 0.0, lx, ly)],
        fills: vec![MATRIX],
        outline: None,
    }];
    match &cell.phases {
        Phases::Circles(_) => {
            let copies = cell.circle_images_meeting(0.0, lx, 0.0, ly);
            layers.push(Layer::Disks {
                centres: copies.iter().map(|c| c.centre).collect(),
                radii: copies.iter().map(|c| c.radius).collect(),
                fills: vec![FIBRE; copies.len()],
                outline: Some(BLACK),
            });
        }
        Phases::Image(image) => {
            let (dx, dy) = (lx / image.nx as f64, ly / image.ny as f64);
            let mut rings = Vec::new();
            for j in 0..image.ny {
                for i in 0..image.nx {
                    if image.label(i, j) == INCLUSION {
                        let (x, y) = (i as f64 * dx, j as f64 * dy);
                        rings.push(rectangle(x, y, x + dx, y + dy));
                    }
                }
            }
            layers.push(Layer::Polygons {
                fills: vec![FIBRE; rings.len()],
                rings,
                outline: None,
            });
        }
    }
    // Blank what lies beyond the cell in a larger panel (periodic copies of fibres).
    let [ex, ey] = extent;
    let beyond: Vec<_> = [
        (ex > lx).then(|| rectangle(lx, 0.0, ex, ey)),
        (ey > ly).then(|| rectangle(0.0, ly, lx, ey)),
    ]
    .into_iter()
    .flatten()
    .collect();
    if !beyond.is_empty() {
        layers.push(Layer::Polygons {
            fills: vec![[255, 255, 255]; beyond.len()],
            rings: beyond,
            outline: None,
        });
    }
    layers.push(Layer::line(rectangle(0.0, 0.0, lx, ly), BLACK, 2));
    Panel::map(name, [0.0, ex], [0.0, ey], layers)
}

/// Outline layers (one closed line per periodic copy meeting the cell, 360 segments) of
/// the circles of `cell`, in colour `colour` and width `width`; none for an image.
pub fn fibre_outlines(cell: &PeriodicCell, colour: Rgb, width: u32) -> Vec<Layer> {
    cell.circle_images_meeting(0.0, cell.lx, 0.0, cell.ly)
        .iter()
        .map(|c| {
            Layer::line(
                crate::core::figure::circle(c.centre, c.radius, 360),
                colour,
                width,
            )
        })
        .collect()
}
