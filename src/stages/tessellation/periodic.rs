//! The tessellation of a periodic packing: Delaunay triangulation and Voronoi cells of
//! the point set repeated over the plane with periods [Lx, Ly].
//!
//! # Construction ([`tessellate_periodic`])
//! 1. **Ghosts**: the centres, then their images shifted by s = (sx, sy) periods,
//!    s in {-1, 0, 1}^2 \ {0}, that fall within a margin m of the rectangle. The
//!    Delaunay triangulation of this extended set (spade, `bulk_load_stable`: vertex
//!    index = point index) gives each real particle its neighbours, real or ghost.
//! 2. **Cells**: the Voronoi cell of real particle i is clipped from a box larger than
//!    the extended region by the bisector of each Delaunay neighbour (labelled with it),
//!    exactly as between walls. A cell is accepted when none of the box's sides is left
//!    and the circle about every cell vertex through the centre lies in the extended
//!    region: no point of the infinite periodic set is then closer to the vertex, so the
//!    vertex is one of the true periodic cell's, and by convexity the cell is the true
//!    one. Otherwise the margin doubles (up to min(Lx, Ly)) and the construction starts
//!    over; a packing too sparse for that is an error. Cell polygons are in absolute
//!    coordinates about their centre (they may reach past the rectangle); the cells tile
//!    the torus, so their areas sum to Lx Ly to round-off (checked).
//! 3. **Bonds** (i, j, s): particle i and the image of j at x_j + s L, listed once, with
//!    i < j, or i = j and s after (0, 0) (a particle facing its own image, in very small
//!    cells). The Delaunay edges of the real particles and the contacts of the packing
//!    under the periodic images (gap below the tolerance, found among the ghosts) are
//!    merged and densified by the rules of the walled tessellation (the sliver rule,
//!    contacts without a face kept with face length 0). The face length is the mean of
//!    the two cells' sides labelled with each other's image.
//!
//! Side labels of the stored cells name the neighbouring particle (not its shift); a
//! particle that faces two images of one neighbour has two sides with the same label.

use std::collections::HashMap;

use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::clip::LabelledPolygon;
use super::{check_radius, check_sizes};
use super::{
    densify, find_contacts, finish_stats, length, BondKey, Network, Side, TessellationStats,
    VoronoiCell, DEFAULT_CONTACT_TOLERANCE, FACE_TOLERANCE, MERGE_TOLERANCE,
};
use crate::core::error::{Error, Result};
use crate::stages::packing::PeriodicPacking;

/// Checks a periodic packing: positive finite periods, N >= 1, one radius per centre,
/// finite centres in [0, Lx) x [0, Ly), radii finite > 0.
pub fn validate_periodic_packing(packing: &PeriodicPacking) -> Result<()> {
    let [lx, ly] = packing.lengths;
    crate::core::error::require_positive("period Lx", lx)?;
    crate::core::error::require_positive("period Ly", ly)?;
    check_sizes(packing.centres.len(), packing.radii.len())?;
    for (k, (p, &r)) in packing.centres.iter().zip(&packing.radii).enumerate() {
        let inside = (0.0..lx).contains(&p[0]) && (0.0..ly).contains(&p[1]);
        if !inside {
            return Err(Error::invalid(format!(
                "particle {k}: centre ({}, {}) is not in the periodic cell [0, {lx}) x [0, {ly})",
                p[0], p[1]
            )));
        }
        check_radius(k, r)?;
    }
    Ok(())
}

/// The periodic network of `packing` (see the module doc): `period` = [Lx, Ly], no wall
/// faces, bonds with their shifts. Contact tolerance as for [`super::tessellate`].
pub fn tessellate_periodic(packing: &PeriodicPacking) -> Result<Network> {
    validate_periodic_packing(packing)?;
    let [lx, ly] = packing.lengths;
    let n = packing.centres.len();
    let mean_radius = packing.radii.iter().sum::<f64>() / n as f64;
    let r_max = packing.radii.iter().cloned().fold(0.0, f64::max);
    let tolerance = match packing.stats.contact_tolerance {
        t if t.is_finite() && t > 0.0 => t,
        _ => DEFAULT_CONTACT_TOLERANCE * mean_radius,
    };
    let spacing = (lx * ly / n as f64).sqrt();
    let widest = lx.min(ly);
    // The contacts among the ghosts need a margin of one contact distance.
    let contact_reach = 2.0 * r_max + tolerance;
    if contact_reach > widest {
        return Err(Error::invalid(format!(
            "the periodic cell {lx} x {ly} is narrower than one contact distance \
             {contact_reach}: widen it or use smaller particles"
        )));
    }
    let mut margin = (3.0 * spacing).max(contact_reach).min(widest);
    loop {
        if let Some(network) = attempt(packing, margin, tolerance)? {
            return Ok(network);
        }
        if margin >= widest {
            return Err(Error::invalid(format!(
                "the periodic tessellation of {n} particles in {lx} x {ly} needs images \
                 beyond the nearest periods: use more particles"
            )));
        }
        margin = (2.0 * margin).min(widest);
    }
}

/// One point of the extended set: a particle and the shift of its image.
#[derive(Debug, Clone, Copy)]
struct Image {
    particle: usize,
    shift: [i32; 2],
}

/// The construction with ghosts within `margin` of the cell; `None` when a cell is not
/// certified (see the module doc).
fn attempt(packing: &PeriodicPacking, margin: f64, tolerance: f64) -> Result<Option<Network>> {
    let [lx, ly] = packing.lengths;
    let centres = &packing.centres;
    let radii = &packing.radii;
    let n = centres.len();

    // 1. The extended set: the particles first (index = particle), then the ghosts.
    let mut images: Vec<Image> = (0..n)
        .map(|particle| Image {
            particle,
            shift: [0, 0],
        })
        .collect();
    let mut points: Vec<[f64; 2]> = centres.clone();
    for sy in -1..=1i32 {
        for sx in -1..=1i32 {
            if (sx, sy) == (0, 0) {
                continue;
            }
            for (particle, c) in centres.iter().enumerate() {
                let p = [c[0] + f64::from(sx) * lx, c[1] + f64::from(sy) * ly];
                if p[0] >= -margin && p[0] <= lx + margin && p[1] >= -margin && p[1] <= ly + margin
                {
                    images.push(Image {
                        particle,
                        shift: [sx, sy],
                    });
                    points.push(p);
                }
            }
        }
    }
    let triangulation = DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(
        points.iter().map(|p| Point2::new(p[0], p[1])).collect(),
    )
    .map_err(|e| {
        Error::invalid(format!(
            "Delaunay triangulation of the centres failed: {e:?}"
        ))
    })?;
    if triangulation.num_vertices() != points.len() {
        return Err(Error::invalid(format!(
            "packing has duplicate centres (or centres one period apart): {} distinct of {}",
            triangulation.num_vertices(),
            points.len()
        )));
    }
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); n];
    for e in triangulation.undirected_edges() {
        let [a, b] = e.vertices();
        let (a, b) = (a.fix().index(), b.fix().index());
        if a < n {
            neighbours[a].push(b);
        }
        if b < n {
            neighbours[b].push(a);
        }
    }

    // 2. Cells, clipped from a box wider than the extended region.
    let lo = [-margin - lx, -margin - ly];
    let hi = [2.0 * lx + margin, 2.0 * ly + margin];
    let merge = MERGE_TOLERANCE * lx.max(ly);
    let mut cells = Vec::with_capacity(n);
    // The side lengths of each cell by neighbour image (particle, shift).
    let mut faces: Vec<HashMap<(usize, [i32; 2]), f64>> = Vec::with_capacity(n);
    for i in 0..n {
        let pi = centres[i];
        neighbours[i].sort_unstable();
        let mut polygon = LabelledPolygon::rectangle(lo, hi);
        for &g in &neighbours[i] {
            let pg = points[g];
            let d = [pg[0] - pi[0], pg[1] - pi[1]];
            let half = 0.5 * (d[0] * d[0] + d[1] * d[1]);
            polygon.clip(
                |x| (x[0] - pi[0]) * d[0] + (x[1] - pi[1]) * d[1] - half,
                Side::Neighbour(g),
            );
        }
        polygon.merge_close_vertices(merge);
        let certified = polygon
            .sides
            .iter()
            .all(|s| matches!(s, Side::Neighbour(_)))
            && polygon.vertices.iter().all(|v| {
                let r = length(v[0] - pi[0], v[1] - pi[1]);
                v[0] - r >= -margin
                    && v[0] + r <= lx + margin
                    && v[1] - r >= -margin
                    && v[1] + r <= ly + margin
            });
        if !certified {
            return Ok(None);
        }
        let m = polygon.vertices.len();
        let mut by_image = HashMap::new();
        let mut sides = Vec::with_capacity(m);
        for k in 0..m {
            let Side::Neighbour(g) = polygon.sides[k] else {
                unreachable!("certified cells have neighbour sides only")
            };
            let (a, b) = (polygon.vertices[k], polygon.vertices[(k + 1) % m]);
            let im = images[g];
            *by_image.entry((im.particle, im.shift)).or_insert(0.0) +=
                length(b[0] - a[0], b[1] - a[1]);
            sides.push(Side::Neighbour(im.particle));
        }
        let area = polygon.area_about(pi);
        faces.push(by_image);
        cells.push(VoronoiCell {
            polygon: polygon.vertices,
            area,
            walls: Vec::new(),
            sides,
        });
    }

    // 3. Delaunay edges and contacts as canonical bond keys.
    let canonical = |i: usize, g: usize| -> BondKey {
        let im = images[g];
        let (j, s) = (im.particle, im.shift);
        if i < j || (i == j && s > [0, 0]) {
            (i, j, s)
        } else {
            (j, i, [-s[0], -s[1]])
        }
    };
    let mut edges: Vec<(BondKey, bool)> = (0..n)
        .flat_map(|i| neighbours[i].iter().map(move |&g| (i, g)))
        .filter(|&(i, g)| images[g].particle != i || images[g].shift != [0, 0])
        .map(|(i, g)| (canonical(i, g), false))
        .collect();
    edges.sort_unstable_by_key(|e| e.0);
    edges.dedup_by(|a, b| a.0 == b.0);
    let span = lx.max(ly) + 2.0 * margin;
    let shifted: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [p[0] + margin, p[1] + margin])
        .collect();
    let ext_radii: Vec<f64> = images.iter().map(|im| radii[im.particle]).collect();
    let mut contacts: Vec<BondKey> = find_contacts(span, &shifted, &ext_radii, tolerance)
        .into_iter()
        .filter(|&(a, _)| a < n)
        .map(|(a, b)| canonical(a, b))
        .collect();
    contacts.sort_unstable();
    contacts.dedup();

    let mut stats = TessellationStats {
        particles: n,
        contact_tolerance: tolerance,
        contacts: contacts.len(),
        delaunay_edges: edges.len(),
        ..TessellationStats::default()
    };
    let side_of = |cell: usize, other: usize, s: [i32; 2]| {
        faces[cell].get(&(other, s)).copied().unwrap_or(0.0)
    };
    let bonds = densify(
        &edges,
        &contacts,
        |(i, j, s)| 0.5 * (side_of(i, j, s) + side_of(j, i, [-s[0], -s[1]])),
        |(i, j, s)| {
            let (pi, pj) = (centres[i], centres[j]);
            [
                pj[0] + f64::from(s[0]) * lx - pi[0],
                pj[1] + f64::from(s[1]) * ly - pi[1],
            ]
        },
        radii,
        FACE_TOLERANCE * lx.max(ly),
        &mut stats,
    );
    finish_stats(&mut stats, &bonds, &cells, lx * ly)?;
    Ok(Some(Network {
        side: lx,
        period: Some([lx, ly]),
        centres: centres.clone(),
        radii: radii.clone(),
        cells,
        bonds,
        stats,
    }))
}
