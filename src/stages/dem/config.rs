//! The settings both DEMs share: the rule giving a bond between the two phases its
//! property, in the thermal network (a conductivity) and the beam lattice (a Young's
//! modulus). Like each DEM's own settings (`thermal::config`, `elastic::config`), it
//! imports nothing but the core, so that code holding the settings without solving (a
//! study's setup) does not depend on the solvers' code.

use serde::{Deserialize, Serialize};

/// How a bond whose end particles lie in different phases gets its property: the
/// conductivity of a thermal bond (see `thermal::network::bond_conductivity`) or the
/// modulus of a lattice beam (see `elastic::lattice::Lattice::new`). The thermal network
/// applies the segment rules (`series`, `centre`, `matrix-bound`) to every bond whose
/// segment meets the fibre; the lattice only to bonds whose end particles differ in phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum InterfaceRule {
    /// Two parts in series, split where the segment i-j crosses the fibre circle: the
    /// thermal bond sums the resistances of the fibre and matrix parts; the lattice
    /// joins two half-beams (the part on i's side has i's modulus, the rest j's) and
    /// condenses the inner node out exactly.
    Series,
    /// The harmonic mean 2 p_i p_j / (p_i + p_j) of the two particles' properties (a
    /// series split at mid-bond, on the shared Voronoi face): each cell has the phase of
    /// its centre, independent of where the boundary crosses the bond.
    Harmonic,
    /// The whole bond has the phase at its mid-point, where it crosses the shared face
    /// (one phase per bond, like a pixel's centre rule).
    Centre,
    /// The segment's fibre fraction f (as for `Series`) mixed by the Wiener bound nearer
    /// the matrix: series when the fibre conducts better or is stiffer than the matrix,
    /// parallel (arithmetic, the Voigt modulus f p_f + (1 - f) p_m) when it is worse or
    /// softer. The cut bonds then lean to the matrix on both sides of c = 1, which offsets
    /// the enlargement of the inclusion by the staircase of whole cells. The lattice's
    /// default.
    #[default]
    MatrixBound,
}

impl crate::core::choice::Choice for InterfaceRule {
    const NAMES: &'static [(Self, &'static str)] = &[
        (InterfaceRule::Series, "series"),
        (InterfaceRule::Harmonic, "harmonic"),
        (InterfaceRule::Centre, "centre"),
        (InterfaceRule::MatrixBound, "matrix-bound"),
    ];
}
