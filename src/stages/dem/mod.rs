//! The DEM models on the densified packing: heat conduction on Voronoi cells and the
//! cohesive beam lattice, with the interface rule they share.

pub mod elastic;
pub mod interface;
pub mod thermal;

pub use interface::InterfaceRule;
