//! Delaunay densification of the contact network and clipped Voronoi cells (issue 4).
//!
//! The square is [0, L]^2. Cell polygons are counter-clockwise. A bond's normal points
//! from particle i to particle j; its face is the Voronoi edge shared by the two cells.

use serde::{Deserialize, Serialize};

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
}

/// The densified network with its Voronoi tessellation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Side L of the square (m).
    pub side: f64,
    pub centres: Vec<[f64; 2]>,
    pub radii: Vec<f64>,
    /// One cell per particle, same index.
    pub cells: Vec<VoronoiCell>,
    pub bonds: Vec<Bond>,
}
