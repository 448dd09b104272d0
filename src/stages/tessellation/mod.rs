//! Delaunay densification of the contact network and clipped Voronoi cells.
//!
//! The square is [0, L]^2. Cell polygons are counter-clockwise. A bond's normal points
//! from particle i to particle j; its face is the Voronoi edge shared by the two cells.
//!
//! # Construction ([`tessellate`])
//! 1. Delaunay triangulation of the centres with `spade` (`bulk_load_stable`, so vertex
//!    index = particle index; exact predicates). Duplicate centres are an error.
//! 2. Voronoi cells clipped to the square, exactly: each cell starts as the square and is
//!    clipped by the perpendicular-bisector half-plane of every Delaunay neighbour
//!    (the Voronoi cell is the intersection of those half-planes). Every polygon side is
//!    labelled with its origin ([`Side`]): a neighbour or a wall. Vertices closer than
//!    [`MERGE_TOLERANCE`] L are merged (a bisector through an existing vertex). The
//!    cells tile the square: their areas sum to L^2 to round-off.
//!    Overlapping disks (a packing compressed past jamming) are accepted: the cells are
//!    the plain Voronoi cells of the centres, whose faces are perpendicular bisectors,
//!    not the radical axes of the power (Laguerre) diagram, so between two overlapping
//!    disks of unequal radii the face is shifted toward the smaller disk and may miss
//!    their overlap lens.
//! 3. Contacts of the packing: pairs with gap d_ij - r_i - r_j < tolerance (the rule of
//!    [`crate::stages::packing`]), the tolerance being its `stats.contact_tolerance` (or
//!    [`DEFAULT_CONTACT_TOLERANCE`] times the mean radius when that is not set, or the
//!    value of [`TessellationOptions`]).
//! 4. Bonds = contacts united with the Delaunay edges. The face length s_ij is the mean
//!    of the lengths of the sides labelled with each other in the two cells; below
//!    [`FACE_TOLERANCE`] L it is zero.
//!    - **Sliver rule**: a Delaunay edge that is not a contact and whose clipped Voronoi
//!      face has zero length is dropped. Its dual Voronoi edge lies outside the square,
//!      so the two cells do not touch: these are the edges of the flat triangles along
//!      the walls (hull edges and the edges between particles lining a wall whose dual
//!      lies beyond it; measured: every dropped edge lies within one mean spacing of a
//!      wall, 252 of 14 977 Delaunay edges for a 5000-disk packing, 15 of them on the
//!      hull), plus the zero-length diagonals of exactly cocircular quadrilaterals (a
//!      perfect grid). After the rule, every non-contact bond has a face and every face
//!      (longer than the tolerance) has a bond.
//!    - **Contacts without a face** (a contact that is not a Delaunay edge, which
//!      happens with polydisperse disks since Delaunay of the centres is not the
//!      power diagram, or a contact whose face lies outside the square) are kept as
//!      bonds with `face_length = 0`: a beam for the elastic model, no conductance for
//!      the thermal model (which only uses faces). Both are counted in
//!      [`TessellationStats`].

mod clip;
pub mod output;
mod periodic;
mod synthetic;

pub use periodic::tessellate_periodic;
pub use synthetic::synthetic_packing;

use serde::{Deserialize, Serialize};
use spade::{DelaunayTriangulation, Point2, Triangulation};

use crate::core::error::{Error, Result};
use crate::stages::packing::Packing;
use clip::LabelledPolygon;

/// A face length below `FACE_TOLERANCE * L` counts as zero (m/m).
pub const FACE_TOLERANCE: f64 = 1e-10;
/// Polygon vertices closer than `MERGE_TOLERANCE * L` are merged (m/m).
pub const MERGE_TOLERANCE: f64 = 1e-12;
/// Contact tolerance, relative to the mean radius, used when the packing does not state
/// one (`stats.contact_tolerance` zero or not finite).
pub const DEFAULT_CONTACT_TOLERANCE: f64 = 0.01;

/// A wall of the square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Wall {
    /// x = 0.
    Left,
    /// x = L.
    Right,
    /// y = 0.
    Bottom,
    /// y = L.
    Top,
}

/// What a side of a cell polygon lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The perpendicular bisector with this particle (a Voronoi face).
    Neighbour(usize),
    /// A wall of the square.
    Wall(Wall),
}

impl Wall {
    /// All four walls, in the order left, right, bottom, top.
    pub const ALL: [Wall; 4] = [Wall::Left, Wall::Right, Wall::Bottom, Wall::Top];

    /// Distance from point `p` to this wall of the square of side `side` (m).
    pub fn distance(self, p: [f64; 2], side: f64) -> f64 {
        match self {
            Wall::Left => p[0],
            Wall::Right => side - p[0],
            Wall::Bottom => p[1],
            Wall::Top => side - p[1],
        }
    }

    /// Outward unit normal of the wall.
    pub fn outward_normal(self) -> [f64; 2] {
        match self {
            Wall::Left => [-1.0, 0.0],
            Wall::Right => [1.0, 0.0],
            Wall::Bottom => [0.0, -1.0],
            Wall::Top => [0.0, 1.0],
        }
    }
}

/// The part of a boundary cell's polygon lying on a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallFace {
    pub wall: Wall,
    /// Length of the face on the wall (m).
    pub length: f64,
    /// Distance from the particle centre to the wall (m).
    pub distance: f64,
}

/// The Voronoi cell of one particle, clipped to the square.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VoronoiCell {
    /// Vertices, counter-clockwise (m).
    pub polygon: Vec<[f64; 2]>,
    /// Area V_poly (m^2).
    pub area: f64,
    /// Faces on the walls of the square (empty for an inner cell).
    pub walls: Vec<WallFace>,
    /// `sides[k]` is what the side from `polygon[k]` to `polygon[(k + 1) % n]` lies on.
    /// A side labelled with a neighbour may be shorter than [`FACE_TOLERANCE`] L and then
    /// has no bond.
    #[serde(default)]
    pub sides: Vec<Side>,
}

/// A bond i-j of the densified network.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// Particle indices, i < j.
    pub i: usize,
    pub j: usize,
    /// Centre distance d_ij (m).
    pub distance: f64,
    /// Unit vector from centre i to centre j.
    pub normal: [f64; 2],
    /// Length s_ij of the shared Voronoi face (m); S_ij = s_ij e.
    pub face_length: f64,
    /// True when the bond was a contact of the packing before Delaunay densification.
    pub contact: bool,
    /// Periodic networks: the bond joins particle i to the image of particle j shifted by
    /// `shift` periods, at `centres[j] + shift * period` (see [`Network::image_of_j`]);
    /// `distance` and `normal` are to that image. Always [0, 0] between walls.
    #[serde(default, skip_serializing_if = "is_zero_shift")]
    pub shift: [i32; 2],
}

fn is_zero_shift(shift: &[i32; 2]) -> bool {
    *shift == [0, 0]
}

/// The densified network with its Voronoi tessellation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Side L of the square (m); Lx for a periodic network.
    pub side: f64,
    /// The periods [Lx, Ly] (m) of a periodic network ([`tessellate_periodic`]): no
    /// walls, cells may reach past the rectangle, bonds carry their periodic shift.
    /// `None` for the square between walls.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<[f64; 2]>,
    pub centres: Vec<[f64; 2]>,
    pub radii: Vec<f64>,
    /// One cell per particle, same index.
    pub cells: Vec<VoronoiCell>,
    /// Sorted by (i, j).
    pub bonds: Vec<Bond>,
    /// Counts of the construction (deterministic: no timings).
    #[serde(default)]
    pub stats: TessellationStats,
}

impl Wall {
    /// The wall mirrored across the diagonal x = y: left and bottom swap, right and top.
    pub fn transposed(self) -> Wall {
        match self {
            Wall::Left => Wall::Bottom,
            Wall::Bottom => Wall::Left,
            Wall::Right => Wall::Top,
            Wall::Top => Wall::Right,
        }
    }
}

impl Network {
    /// The network mirrored across the diagonal x = y: centres (x, y) -> (y, x), cell
    /// polygons mirrored and reversed (still counter-clockwise, with their side labels),
    /// walls swapped (left <-> bottom, right <-> top), bond normals mirrored; particle
    /// and bond indices unchanged. The paper's tests on the transposed network are the
    /// tests along the other axis on this one.
    pub fn transposed(&self) -> Network {
        let swap = |p: [f64; 2]| [p[1], p[0]];
        let side = |s: Side| match s {
            Side::Wall(w) => Side::Wall(w.transposed()),
            other => other,
        };
        let cells = self
            .cells
            .iter()
            .map(|c| {
                let n = c.polygon.len();
                // Vertex m of the reversed polygon is vertex n - 1 - m; its side m runs
                // from there to vertex n - 2 - m, the original side n - 2 - m.
                let polygon = (0..n).map(|m| swap(c.polygon[n - 1 - m])).collect();
                let sides = if c.sides.len() == n {
                    (0..n).map(|m| side(c.sides[(2 * n - 2 - m) % n])).collect()
                } else {
                    c.sides.iter().map(|&s| side(s)).collect()
                };
                VoronoiCell {
                    polygon,
                    area: c.area,
                    walls: c
                        .walls
                        .iter()
                        .map(|w| WallFace {
                            wall: w.wall.transposed(),
                            ..*w
                        })
                        .collect(),
                    sides,
                }
            })
            .collect();
        Network {
            side: self.period.map_or(self.side, |p| p[1]),
            period: self.period.map(|p| [p[1], p[0]]),
            centres: self.centres.iter().map(|&p| swap(p)).collect(),
            radii: self.radii.clone(),
            cells,
            bonds: self
                .bonds
                .iter()
                .map(|b| Bond {
                    normal: swap(b.normal),
                    shift: [b.shift[1], b.shift[0]],
                    ..*b
                })
                .collect(),
            stats: self.stats.clone(),
        }
    }
}

/// Statistics of the densified network. Coordinations are means over all particles
/// (rattlers included), 2 x (pairs) / N.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TessellationStats {
    pub particles: usize,
    /// Gap below which (strictly) two disks count as in contact (m).
    pub contact_tolerance: f64,
    /// Contacts of the packing (disk pairs; wall contacts are not bonds).
    pub contacts: usize,
    /// Contacts that are not Delaunay edges of the centres (kept, face length 0).
    pub contacts_not_delaunay: usize,
    /// Contacts kept with face length 0 (the above plus Delaunay contacts whose face lies
    /// outside the square).
    pub contacts_without_face: usize,
    /// Edges of the Delaunay triangulation.
    pub delaunay_edges: usize,
    /// Of which on the convex hull.
    pub hull_edges: usize,
    /// Delaunay edges dropped by the sliver rule (no contact, zero clipped face).
    pub dropped_edges: usize,
    /// Of the dropped edges, those on the convex hull.
    pub dropped_hull_edges: usize,
    /// Bonds of the densified network.
    pub bonds: usize,
    /// Bonds that were not contacts (added by densification).
    pub new_bonds: usize,
    /// 2 contacts / N.
    pub coordination_contacts: f64,
    /// 2 Delaunay edges / N (before the sliver rule).
    pub coordination_delaunay: f64,
    /// 2 bonds / N after densification (paper: about 5.9).
    pub coordination: f64,
    /// Cells with at least one wall face.
    pub boundary_cells: usize,
    /// Sum of the cell areas (m^2); L^2 to round-off.
    pub area_sum: f64,
    /// Largest d_ij / (r_i + r_j) over the bonds.
    pub max_bond_ratio: f64,
}

/// Options of [`tessellate_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TessellationOptions {
    /// Contact tolerance (m); `None` uses the packing's (see [`tessellate`]).
    pub contact_tolerance: Option<f64>,
}

impl Network {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True for an empty network.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// The end of bond `b` at particle j's side: centre j, or for a periodic network its
    /// image `centres[j] + shift * period` (m).
    pub fn image_of_j(&self, b: &Bond) -> [f64; 2] {
        let c = self.centres[b.j];
        match self.period {
            Some(p) if b.shift != [0, 0] => [
                c[0] + f64::from(b.shift[0]) * p[0],
                c[1] + f64::from(b.shift[1]) * p[1],
            ],
            _ => c,
        }
    }

    /// The area of the tessellated domain: L^2, or Lx Ly for a periodic network (m^2).
    pub fn domain_area(&self) -> f64 {
        self.period.map_or(self.side * self.side, |p| p[0] * p[1])
    }

    /// Indices of the bonds of each particle, in bond order.
    pub fn bonds_of_particles(&self) -> Vec<Vec<usize>> {
        let mut lists = vec![Vec::new(); self.centres.len()];
        for (k, b) in self.bonds.iter().enumerate() {
            lists[b.i].push(k);
            lists[b.j].push(k);
        }
        lists
    }

    /// The endpoints of the side of cell `cell` labelled `label` (counter-clockwise in
    /// that cell), if it has one. For a bond i-j with a face, `side_segment(i,
    /// Side::Neighbour(j))` is the face; its midpoint is the face centroid (for eq. 12-like
    /// averages, by the divergence theorem over the cell's sides including wall faces).
    pub fn side_segment(&self, cell: usize, label: Side) -> Option<[[f64; 2]; 2]> {
        let c = self.cells.get(cell)?;
        let n = c.polygon.len();
        (0..n)
            .find(|&k| c.sides.get(k) == Some(&label))
            .map(|k| [c.polygon[k], c.polygon[(k + 1) % n]])
    }

    /// Phase of each particle for the fibre of `cell`: true when the centre is inside.
    pub fn in_fibre(&self, cell: &crate::core::case::Cell) -> Vec<bool> {
        self.centres
            .iter()
            .map(|p| cell.inclusion_at(p[0], p[1]))
            .collect()
    }
}

/// Checks a packing before tessellation: L finite > 0, N >= 1, one radius per centre,
/// centres finite and strictly inside the square, radii finite > 0.
pub fn validate_packing(packing: &Packing) -> Result<()> {
    let side = packing.side;
    crate::core::error::require_positive("packing side L", side)?;
    check_sizes(packing.centres.len(), packing.radii.len())?;
    for (k, (p, &r)) in packing.centres.iter().zip(&packing.radii).enumerate() {
        if !(p[0].is_finite()
            && p[1].is_finite()
            && p[0] > 0.0
            && p[0] < side
            && p[1] > 0.0
            && p[1] < side)
        {
            return Err(Error::invalid(format!(
                "particle {k}: centre ({}, {}) is not strictly inside the square [0, {side}]^2",
                p[0], p[1]
            )));
        }
        check_radius(k, r)?;
    }
    Ok(())
}

/// A packing to tessellate has at least one particle and one radius per centre.
pub(crate) fn check_sizes(centres: usize, radii: usize) -> Result<()> {
    if centres == 0 {
        return Err(Error::invalid(
            "cannot tessellate a packing with no particle",
        ));
    }
    if radii != centres {
        return Err(Error::invalid(format!(
            "packing has {centres} centres but {radii} radii"
        )));
    }
    Ok(())
}

/// Particle `k`'s radius `r` (m) must be finite and > 0.
pub(crate) fn check_radius(k: usize, r: f64) -> Result<()> {
    if r.is_finite() && r > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(format!(
            "particle {k}: radius must be finite and > 0, got {r}"
        )))
    }
}

/// The densified network and clipped Voronoi cells of `packing` (see the module doc),
/// with the packing's contact tolerance.
pub fn tessellate(packing: &Packing) -> Result<Network> {
    tessellate_with(packing, &TessellationOptions::default())
}

/// [`tessellate`] with explicit options.
pub fn tessellate_with(packing: &Packing, options: &TessellationOptions) -> Result<Network> {
    validate_packing(packing)?;
    let side = packing.side;
    let centres = &packing.centres;
    let radii = &packing.radii;
    let n = centres.len();
    let mean_radius = radii.iter().sum::<f64>() / n as f64;
    let tolerance = match options.contact_tolerance {
        Some(t) if t.is_finite() && t >= 0.0 => t,
        Some(t) => {
            return Err(Error::invalid(format!(
                "contact tolerance must be finite and >= 0, got {t}"
            )))
        }
        None => {
            let t = packing.stats.contact_tolerance;
            if t.is_finite() && t > 0.0 {
                t
            } else {
                DEFAULT_CONTACT_TOLERANCE * mean_radius
            }
        }
    };

    // 1. Delaunay triangulation, vertex index = particle index.
    let points: Vec<Point2<f64>> = centres.iter().map(|p| Point2::new(p[0], p[1])).collect();
    let triangulation =
        DelaunayTriangulation::<Point2<f64>>::bulk_load_stable(points).map_err(|e| {
            Error::invalid(format!(
                "Delaunay triangulation of the centres failed: {e:?}"
            ))
        })?;
    if triangulation.num_vertices() != n {
        return Err(Error::invalid(format!(
            "packing has duplicate centres: {} distinct of {n}",
            triangulation.num_vertices()
        )));
    }
    // (i, j, on hull), i < j, sorted.
    let mut edges: Vec<(usize, usize, bool)> = triangulation
        .undirected_edges()
        .map(|e| {
            let [a, b] = e.vertices();
            let (a, b) = (a.fix().index(), b.fix().index());
            (a.min(b), a.max(b), e.is_part_of_convex_hull())
        })
        .collect();
    edges.sort_unstable();
    let mut neighbours = vec![Vec::new(); n];
    for &(i, j, _) in &edges {
        neighbours[i].push(j);
        neighbours[j].push(i);
    }

    // 2. Clipped Voronoi cells.
    let merge = MERGE_TOLERANCE * side;
    let cells: Vec<VoronoiCell> = (0..n)
        .map(|i| {
            let pi = centres[i];
            let mut polygon = LabelledPolygon::square(side);
            for &j in &neighbours[i] {
                let pj = centres[j];
                let d = [pj[0] - pi[0], pj[1] - pi[1]];
                let half = 0.5 * (d[0] * d[0] + d[1] * d[1]);
                polygon.clip(
                    |x| (x[0] - pi[0]) * d[0] + (x[1] - pi[1]) * d[1] - half,
                    Side::Neighbour(j),
                );
            }
            polygon.merge_close_vertices(merge);
            let area = polygon.area_about(pi);
            let mut walls = Vec::new();
            for wall in Wall::ALL {
                let length: f64 = side_lengths(&polygon.vertices, &polygon.sides, Side::Wall(wall));
                if length > 0.0 {
                    walls.push(WallFace {
                        wall,
                        length,
                        distance: wall.distance(pi, side),
                    });
                }
            }
            VoronoiCell {
                polygon: polygon.vertices,
                area,
                walls,
                sides: polygon.sides,
            }
        })
        .collect();

    // 3. Contacts (neighbour grid of spacing >= 2 r_max + tolerance), sorted.
    let contacts = find_contacts(side, centres, radii, tolerance);

    // 4. Bonds: merge of the sorted Delaunay edges and contacts.
    let mut stats = TessellationStats {
        particles: n,
        contact_tolerance: tolerance,
        contacts: contacts.len(),
        delaunay_edges: edges.len(),
        hull_edges: edges.iter().filter(|e| e.2).count(),
        ..TessellationStats::default()
    };
    let edges: Vec<(BondKey, bool)> = edges
        .iter()
        .map(|&(i, j, hull)| ((i, j, [0, 0]), hull))
        .collect();
    let contacts: Vec<BondKey> = contacts.iter().map(|&(i, j)| (i, j, [0, 0])).collect();
    let bonds = densify(
        &edges,
        &contacts,
        |(i, j, _)| {
            0.5 * (side_lengths(&cells[i].polygon, &cells[i].sides, Side::Neighbour(j))
                + side_lengths(&cells[j].polygon, &cells[j].sides, Side::Neighbour(i)))
        },
        |(i, j, _)| {
            let (pi, pj) = (centres[i], centres[j]);
            [pj[0] - pi[0], pj[1] - pi[1]]
        },
        radii,
        FACE_TOLERANCE * side,
        &mut stats,
    );
    finish_stats(&mut stats, &bonds, &cells, side * side)?;
    Ok(Network {
        side,
        period: None,
        centres: centres.clone(),
        radii: radii.clone(),
        cells,
        bonds,
        stats,
    })
}

/// A bond before its geometry: particle i, particle j and the periodic shift of j's
/// image ([0, 0] between walls); i < j, or i = j with a shift after [0, 0].
pub(crate) type BondKey = (usize, usize, [i32; 2]);

/// Step 4 of the construction: the bonds from the sorted Delaunay edges (key, on the
/// hull) and the sorted contacts, merged by key. `face(key)` is the face length from the
/// two cells (zeroed below `face_tolerance`), `branch(key)` the vector from centre i to
/// (the image of) centre j. Applies the sliver rule and counts into `stats`.
pub(crate) fn densify(
    edges: &[(BondKey, bool)],
    contacts: &[BondKey],
    face: impl Fn(BondKey) -> f64,
    branch: impl Fn(BondKey) -> [f64; 2],
    radii: &[f64],
    face_tolerance: f64,
    stats: &mut TessellationStats,
) -> Vec<Bond> {
    let mut bonds = Vec::with_capacity(edges.len() + contacts.len() / 8);
    let (mut a, mut b) = (0, 0);
    while a < edges.len() || b < contacts.len() {
        let edge = edges.get(a).map(|e| e.0);
        let contact = contacts.get(b).copied();
        let (key, delaunay, hull, is_contact) = match (edge, contact) {
            (Some(e), Some(c)) if e == c => {
                a += 1;
                b += 1;
                (e, true, edges[a - 1].1, true)
            }
            (Some(e), Some(c)) if e < c => {
                a += 1;
                (e, true, edges[a - 1].1, false)
            }
            (Some(e), None) => {
                a += 1;
                (e, true, edges[a - 1].1, false)
            }
            (_, Some(c)) => {
                b += 1;
                (c, false, false, true)
            }
            (None, None) => unreachable!("loop condition"),
        };
        let face = if delaunay {
            let s = face(key);
            if s >= face_tolerance {
                s
            } else {
                0.0
            }
        } else {
            0.0
        };
        if !is_contact && face == 0.0 {
            stats.dropped_edges += 1;
            if hull {
                stats.dropped_hull_edges += 1;
            }
            continue;
        }
        if is_contact && !delaunay {
            stats.contacts_not_delaunay += 1;
        }
        if is_contact && face == 0.0 {
            stats.contacts_without_face += 1;
        }
        let (i, j, shift) = key;
        let delta = branch(key);
        let distance = length(delta[0], delta[1]);
        stats.max_bond_ratio = stats.max_bond_ratio.max(distance / (radii[i] + radii[j]));
        bonds.push(Bond {
            i,
            j,
            distance,
            normal: [delta[0] / distance, delta[1] / distance],
            face_length: face,
            contact: is_contact,
            shift,
        });
    }
    bonds
}

/// The counts of `stats` that follow from the bonds and cells, and the check that the
/// cell areas sum to the domain area `area` (an error past 1e-9 relative).
pub(crate) fn finish_stats(
    stats: &mut TessellationStats,
    bonds: &[Bond],
    cells: &[VoronoiCell],
    area: f64,
) -> Result<()> {
    let n = cells.len();
    stats.bonds = bonds.len();
    stats.new_bonds = bonds.iter().filter(|b| !b.contact).count();
    let per = 2.0 / n as f64;
    stats.coordination_contacts = per * stats.contacts as f64;
    stats.coordination_delaunay = per * stats.delaunay_edges as f64;
    stats.coordination = per * stats.bonds as f64;
    stats.boundary_cells = cells.iter().filter(|c| !c.walls.is_empty()).count();
    stats.area_sum = cells.iter().map(|c| c.area).sum();
    let relative = (stats.area_sum - area).abs() / area;
    if relative.is_nan() || relative >= 1e-9 {
        return Err(Error::numerical(format!(
            "Voronoi cells cover {} of the domain area {area} (relative error {relative:e})",
            stats.area_sum,
        )));
    }
    Ok(())
}

/// Euclidean length sqrt(x^2 + y^2) with IEEE-exact operations only, so that networks
/// are bit-identical on every machine.
pub(crate) use crate::core::geometry::length;

/// Total length of the sides labelled `label` of a closed polygon.
pub(crate) fn side_lengths(vertices: &[[f64; 2]], sides: &[Side], label: Side) -> f64 {
    let n = vertices.len();
    let mut total = 0.0;
    for k in 0..n {
        if sides[k] == label {
            let (a, b) = (vertices[k], vertices[(k + 1) % n]);
            total += length(b[0] - a[0], b[1] - a[1]);
        }
    }
    total
}

/// Disk pairs (i < j, sorted) with gap d_ij - r_i - r_j < `tolerance`, found with a
/// uniform grid of spacing at least 2 r_max + tolerance (3 x 3 neighbouring buckets).
pub fn find_contacts(
    side: f64,
    centres: &[[f64; 2]],
    radii: &[f64],
    tolerance: f64,
) -> Vec<(usize, usize)> {
    let n = centres.len();
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let reach = 2.0 * r_max + tolerance;
    // At most about 4 N buckets, at least one.
    let per_side =
        ((side / reach).floor() as usize).clamp(1, (2.0 * (n as f64).sqrt()).ceil() as usize + 1);
    let h = side / per_side as f64;
    let bucket = |x: f64| ((x / h) as usize).min(per_side - 1);
    let mut heads = vec![usize::MAX; per_side * per_side];
    let mut next = vec![usize::MAX; n];
    // Insert in reverse so each bucket lists particles in increasing index.
    for k in (0..n).rev() {
        let b = bucket(centres[k][1]) * per_side + bucket(centres[k][0]);
        next[k] = heads[b];
        heads[b] = k;
    }
    let mut pairs = Vec::new();
    for i in 0..n {
        let (bx, by) = (bucket(centres[i][0]), bucket(centres[i][1]));
        for cy in by.saturating_sub(1)..=(by + 1).min(per_side - 1) {
            for cx in bx.saturating_sub(1)..=(bx + 1).min(per_side - 1) {
                let mut j = heads[cy * per_side + cx];
                while j != usize::MAX {
                    if j > i {
                        let d =
                            length(centres[j][0] - centres[i][0], centres[j][1] - centres[i][1]);
                        if d - radii[i] - radii[j] < tolerance {
                            pairs.push((i, j));
                        }
                    }
                    j = next[j];
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// A packing and its tessellation, shared between the stages of a run.
pub type PackedNetwork = std::sync::Arc<(Packing, Network)>;

/// The packing of `config` in a square of side `side` and its tessellation, computed once
/// per run context and shared by every method and study that asks (DEM thermal and
/// elastic, figures, statistics). Deterministic: the same parameters give the same
/// network.
pub fn packed_network(
    context: &crate::core::context::RunContext,
    config: &crate::stages::packing::PackingConfig,
    side: f64,
) -> Result<PackedNetwork> {
    let key = crate::core::context::key_of(&(config, side));
    context.get_or_compute(&key, || {
        let packing = crate::stages::packing::pack(config, side)?;
        let network = tessellate(&packing)?;
        Ok((packing, network))
    })
}

/// The periodic packing of `config` in the cell of sides `lengths` (m) and its periodic
/// tessellation, computed once per run context, like [`packed_network`].
pub fn periodic_network(
    context: &crate::core::context::RunContext,
    config: &crate::stages::packing::PackingConfig,
    lengths: [f64; 2],
) -> Result<std::sync::Arc<(crate::stages::packing::PeriodicPacking, Network)>> {
    let key = crate::core::context::key_of(&("periodic", config, lengths));
    context.get_or_compute(&key, || {
        let packing = crate::stages::packing::pack_periodic(config, lengths)?;
        let network = tessellate_periodic(&packing)?;
        Ok((packing, network))
    })
}
