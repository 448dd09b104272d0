//! The DEM models on the densified packing: heat conduction on Voronoi cells (issue 5)
//! and the cohesive beam lattice (issue 6).

pub mod elastic;
pub mod thermal;
