//! Delaunay densification of the contact network and clipped Voronoi cells (issue 4).
