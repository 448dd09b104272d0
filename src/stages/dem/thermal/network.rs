//! The conductance network of the Voronoi cells (paper eqs. 1, 3-4) and its boundary
//! conditions.
//!
//! Bond i-j carries the heat flow W_ij = H_ij (T_j - T_i) (W, eq. 1, positive into i) with
//! H_ij = S_ij lambda / d_ij, S_ij = s_ij e the transmission surface (face length times
//! thickness) and d_ij the centre distance. Particle i stores C_i = c_p rho_c V_poly (J/K):
//! eq. 3 with the density adjusted by eq. 4 so that the discrete mass equals the polygon's.
//!
//! Phase of a particle: the phase at its centre. A bond between phases follows an
//! [`InterfaceRule`]. Imposed temperatures act on the bottom (y = 0) and top (y = L) walls;
//! the lateral walls are adiabatic.

use crate::core::case::Case;
use crate::core::error::{Error, Result};
use crate::core::graph::DisjointSets;
use crate::stages::dem::thermal::{BoundaryRule, InterfaceRule};
use crate::stages::tessellation::{Network, Wall};

/// Geometry of one bond relative to the fibre, independent of the conductivities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondPhases {
    /// Fraction of the segment i-j inside the fibre circle, in [0, 1].
    pub inside_fraction: f64,
    /// Centre of particle i inside the fibre.
    pub i_in_fibre: bool,
    /// Centre of particle j inside the fibre.
    pub j_in_fibre: bool,
    /// Mid-point of the segment (on the shared Voronoi face) inside the fibre.
    pub mid_in_fibre: bool,
}

/// Fraction of a segment inside a circle (the stable-root crossing of the core geometry).
pub use crate::core::geometry::segment_fraction_in_circle;

/// The phase geometry of every bond of `network` in the phases of `cell`.
pub fn bond_phases(network: &Network, cell: &crate::core::case::Cell) -> Vec<BondPhases> {
    network
        .bonds
        .iter()
        .map(|b| {
            let a = network.centres[b.i];
            let c = network.image_of_j(b);
            let mid = [0.5 * (a[0] + c[0]), 0.5 * (a[1] + c[1])];
            BondPhases {
                inside_fraction: cell.geometry.segment_inclusion_fraction(a, c),
                i_in_fibre: cell.inclusion_at(a[0], a[1]),
                j_in_fibre: cell.inclusion_at(c[0], c[1]),
                mid_in_fibre: cell.inclusion_at(mid[0], mid[1]),
            }
        })
        .collect()
}

/// The effective conductivity (W/(m K)) of a bond: H_ij = s_ij e lambda_bond / d_ij.
///
/// - `Series`: the segment is split where it crosses the fibre circle; the parts in the
///   fibre (fraction f) and in the matrix conduct in series, 1/lambda_bond = f/lambda_i +
///   (1 - f)/lambda_m. A bond with both centres in one phase and no crossing uses that
///   phase; a matrix-matrix chord clipping the circle is split too.
/// - `Harmonic`: each half-bond (centre to the shared face, which bisects the segment)
///   conducts with its particle's phase: the harmonic mean 2 l_a l_b / (l_a + l_b) when
///   the phases differ. On a Voronoi tessellation this is also the rule "each cell
///   conducts with the phase of its centre".
/// - `Centre`: the whole bond conducts with the phase at its mid-point (the point where
///   it crosses the shared face), a one-phase rule like a pixel's centre rule.
/// - `MatrixBound`: the segment's fibre fraction f (as for `Series`) mixed by the Wiener
///   bound nearer the matrix: series (harmonic, 1/lambda = f/lambda_i + (1-f)/lambda_m)
///   when the fibre conducts better than the matrix, parallel (arithmetic, f lambda_i +
///   (1-f) lambda_m) when it conducts worse. The cut bonds then lean to the matrix on both
///   sides of c = 1, which offsets the enlargement of the inclusion by the staircase of
///   whole cells (series alone does so only for c > 1; measured in the report).
pub fn bond_conductivity(
    rule: InterfaceRule,
    phases: &BondPhases,
    lambda_m: f64,
    lambda_f: f64,
) -> f64 {
    let of = |inside: bool| if inside { lambda_f } else { lambda_m };
    match rule {
        InterfaceRule::Series => {
            let f = phases.inside_fraction;
            if f <= 0.0 {
                lambda_m
            } else if f >= 1.0 {
                lambda_f
            } else {
                1.0 / (f / lambda_f + (1.0 - f) / lambda_m)
            }
        }
        InterfaceRule::Harmonic => {
            let (a, b) = (of(phases.i_in_fibre), of(phases.j_in_fibre));
            if a == b {
                a
            } else if a.is_infinite() || b.is_infinite() {
                // The limit of 2 a b / (a + b): the finite half-bond conducts alone.
                2.0 * a.min(b)
            } else {
                2.0 * a * b / (a + b)
            }
        }
        InterfaceRule::Centre => of(phases.mid_in_fibre),
        InterfaceRule::MatrixBound => {
            let f = phases.inside_fraction;
            if f <= 0.0 {
                lambda_m
            } else if f >= 1.0 {
                lambda_f
            } else if lambda_f >= lambda_m {
                1.0 / (f / lambda_f + (1.0 - f) / lambda_m)
            } else {
                f * lambda_f + (1.0 - f) * lambda_m
            }
        }
    }
}

/// A wall face of a boundary cell through which an imposed temperature acts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLink {
    /// Particle index.
    pub particle: usize,
    /// Bottom (y = 0) or top (y = L).
    pub wall: Wall,
    /// Conductance s_wall e lambda_i / (centre-to-wall distance) (W/K).
    pub conductance: f64,
    /// Imposed wall temperature (deg C).
    pub temperature: f64,
    /// y-component of the lever arm from the centre to the foot of the perpendicular on
    /// the wall (m): -distance on the bottom, +distance on the top.
    pub lever_y: f64,
}

/// The assembled conductance network of one case with its boundary conditions.
///
/// Unknowns are the free particles; with [`BoundaryRule::Particles`] the particles whose
/// cells touch the bottom or top wall are fixed at the wall temperature.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalNetwork {
    /// Side L (m).
    pub side: f64,
    /// Thickness e (m).
    pub thickness: f64,
    /// Particle centres (m).
    pub centres: Vec<[f64; 2]>,
    /// Cell areas V_poly / e (m^2).
    pub areas: Vec<f64>,
    /// Bonds (i, j), i < j, as in the tessellation.
    pub bonds: Vec<(usize, usize)>,
    /// Centre distances d_ij (m).
    pub distances: Vec<f64>,
    /// Unit vectors from centre i to centre j.
    pub normals: Vec<[f64; 2]>,
    /// Conductances H_ij (W/K).
    pub conductance: Vec<f64>,
    /// Heat capacities C_i = c_p rho_c V_poly (J/K).
    pub capacity: Vec<f64>,
    /// Conductivity of each particle's phase (W/(m K)).
    pub particle_conductivity: Vec<f64>,
    /// Imposed-temperature wall faces ([`BoundaryRule::WallFaces`] only).
    pub wall_links: Vec<WallLink>,
    /// Fixed temperature of each particle ([`BoundaryRule::Particles`] only).
    pub fixed: Vec<Option<f64>>,
    /// Imposed temperatures at y = 0 and y = L (deg C).
    pub t_bottom: f64,
    pub t_top: f64,
    pub boundary: BoundaryRule,
    /// The perfectly conducting body of each particle (contrast inf: particles joined by
    /// bonds of infinite conductance share one temperature), `None` elsewhere.
    pub body: Vec<Option<usize>>,
    /// Particles left out of the network (contrast 0: particles that no conducting bond
    /// joins to an imposed temperature, i.e. inside an insulating fibre); they are held at
    /// the mean wall temperature and exchange no heat.
    pub dropped: usize,
}

impl ThermalNetwork {
    /// Builds the network of `case` on `network` with the given rules and wall
    /// temperatures. `phases` comes from [`bond_phases`] (computed once per packing).
    pub fn build(
        network: &Network,
        phases: &[BondPhases],
        case: &Case,
        interface: InterfaceRule,
        boundary: BoundaryRule,
        t_bottom: f64,
        t_top: f64,
    ) -> Result<ThermalNetwork> {
        case.validate_general()?;
        if !(t_bottom.is_finite() && t_top.is_finite()) {
            return Err(Error::invalid("wall temperatures must be finite"));
        }
        if t_top == t_bottom {
            return Err(Error::invalid(
                "Delta T = t_top - t_bottom must not be 0 (the ETC is phi L / Delta T)",
            ));
        }
        let n = network.centres.len();
        if n == 0 || network.cells.len() != n || network.radii.len() != n {
            return Err(Error::invalid(format!(
                "network with {} centres, {} cells, {} radii",
                n,
                network.cells.len(),
                network.radii.len()
            )));
        }
        if phases.len() != network.bonds.len() {
            return Err(Error::invalid(
                "bond phases do not match the network's bonds",
            ));
        }
        let side = case.plane()?.square_side("dem")?;
        if (network.side - side).abs() > 1e-12 * side {
            return Err(Error::invalid(format!(
                "network side {} differs from the cell side {side}",
                network.side
            )));
        }
        crate::stages::dem::check_resolution(case.plane()?, &network.radii)?;
        let e = case.plane()?.thickness;
        let (lm, lf) = (case.matrix.conductivity, case.inclusion.conductivity);
        let mut particle_conductivity = Vec::with_capacity(n);
        let mut capacity = Vec::with_capacity(n);
        let mut areas = Vec::with_capacity(n);
        for (k, (c, cell)) in network.centres.iter().zip(&network.cells).enumerate() {
            if !(cell.area > 0.0 && cell.area.is_finite()) {
                return Err(Error::invalid(format!(
                    "cell {k} has a non-positive area {}",
                    cell.area
                )));
            }
            let m = case.material_at(c[0], c[1])?;
            particle_conductivity.push(m.conductivity);
            capacity.push(m.specific_heat * m.density * cell.area * e);
            areas.push(cell.area);
        }
        let mut bonds = Vec::with_capacity(network.bonds.len());
        let mut conductance = Vec::with_capacity(network.bonds.len());
        let mut distances = Vec::with_capacity(network.bonds.len());
        let mut normals = Vec::with_capacity(network.bonds.len());
        for (b, ph) in network.bonds.iter().zip(phases) {
            if b.i >= n || b.j >= n || b.i == b.j {
                return Err(Error::invalid(format!("bond {}-{} is not valid", b.i, b.j)));
            }
            if !(b.distance > 0.0 && b.face_length >= 0.0) {
                return Err(Error::invalid(format!(
                    "bond {}-{} has distance {} and face {}",
                    b.i, b.j, b.distance, b.face_length
                )));
            }
            let lambda = bond_conductivity(interface, ph, lm, lf);
            bonds.push((b.i, b.j));
            conductance.push(if lambda == f64::INFINITY && b.face_length > 0.0 {
                f64::INFINITY
            } else if lambda == f64::INFINITY {
                0.0
            } else {
                b.face_length * e * lambda / b.distance
            });
            distances.push(b.distance);
            normals.push(b.normal);
        }
        let mut wall_links = Vec::new();
        let mut fixed = vec![None; n];
        for (k, cell) in network.cells.iter().enumerate() {
            for w in &cell.walls {
                let (temperature, lever_y) = match w.wall {
                    Wall::Bottom => (t_bottom, -w.distance),
                    Wall::Top => (t_top, w.distance),
                    Wall::Left | Wall::Right => continue,
                };
                match boundary {
                    BoundaryRule::WallFaces => {
                        if w.distance.is_nan() || w.distance <= 0.0 {
                            return Err(Error::invalid(format!(
                                "particle {k} lies on a wall (distance {})",
                                w.distance
                            )));
                        }
                        wall_links.push(WallLink {
                            particle: k,
                            wall: w.wall,
                            conductance: w.length * e * particle_conductivity[k] / w.distance,
                            temperature,
                            lever_y,
                        });
                    }
                    BoundaryRule::Particles => {
                        if let Some(t) = fixed[k] {
                            if t != temperature {
                                return Err(Error::invalid(format!(
                                    "particle {k} touches both the bottom and the top wall"
                                )));
                            }
                        }
                        fixed[k] = Some(temperature);
                    }
                }
            }
        }
        if wall_links.is_empty() && fixed.iter().all(Option::is_none) {
            return Err(Error::invalid("no cell touches the bottom or top wall"));
        }
        let body = conducting_bodies(n, &bonds, &conductance);
        if wall_links
            .iter()
            .map(|w| w.particle)
            .chain((0..n).filter(|&k| fixed[k].is_some()))
            .any(|k| body[k].is_some() || particle_conductivity[k] == f64::INFINITY)
        {
            return Err(Error::invalid(
                "dem: a perfectly conducting fibre (contrast inf) meets a wall with an \
                 imposed temperature, so its heat would cross that wall through the fibre: \
                 not modelled; keep the fibres clear of the heated and cooled walls",
            ));
        }
        let mut dropped = 0;
        if case.contrast == 0.0 {
            let held = held_particles(n, &bonds, &conductance, &wall_links, &fixed);
            let mean = 0.5 * (t_bottom + t_top);
            for (k, h) in held.iter().enumerate() {
                if !h {
                    fixed[k] = Some(mean);
                    dropped += 1;
                }
            }
        }
        Ok(ThermalNetwork {
            side: network.side,
            thickness: e,
            centres: network.centres.clone(),
            areas,
            bonds,
            distances,
            normals,
            conductance,
            capacity,
            particle_conductivity,
            wall_links,
            fixed,
            t_bottom,
            t_top,
            boundary,
            body,
            dropped,
        })
    }

    /// True if some particles form a perfectly conducting body.
    pub fn has_bodies(&self) -> bool {
        self.body.iter().any(Option::is_some)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True for an empty network.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// Delta T = T_top - T_bottom (K).
    pub fn delta_t(&self) -> f64 {
        self.t_top - self.t_bottom
    }

    /// The conductance (Laplacian) matrix of the bonds alone, dense row-major, before
    /// boundary terms: K_ii = sum_j H_ij, K_ij = -H_ij. For tests and small networks.
    pub fn laplacian_dense(&self) -> Vec<Vec<f64>> {
        let n = self.len();
        let mut k = vec![vec![0.0; n]; n];
        for (&(i, j), &h) in self.bonds.iter().zip(&self.conductance) {
            k[i][i] += h;
            k[j][j] += h;
            k[i][j] -= h;
            k[j][i] -= h;
        }
        k
    }

    /// Net heat flow into each particle (W) at temperatures `t`: bonds (eq. 1) plus the
    /// wall faces (the Q_i of eq. 2). Fixed particles get their flow too (the reaction).
    /// A bond of infinite conductance (inside a perfectly conducting body) carries a flow
    /// this formulation does not determine: it is left out, so a body's particles share
    /// the body's net flow.
    pub fn heat_rates(&self, t: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for (&(i, j), &h) in self.bonds.iter().zip(&self.conductance) {
            if h == f64::INFINITY {
                continue;
            }
            let w = h * (t[j] - t[i]);
            out[i] += w;
            out[j] -= w;
        }
        for w in &self.wall_links {
            out[w.particle] += w.conductance * (w.temperature - t[w.particle]);
        }
    }
}

/// Groups of particles joined by bonds of conductance passing `joins`.
fn groups(
    n: usize,
    bonds: &[(usize, usize)],
    conductance: &[f64],
    joins: impl Fn(f64) -> bool,
) -> DisjointSets {
    let mut sets = DisjointSets::new(n);
    for (&(i, j), &h) in bonds.iter().zip(conductance) {
        if joins(h) {
            sets.union(i, j);
        }
    }
    sets
}

/// The perfectly conducting bodies: particles joined by bonds of infinite conductance,
/// numbered in order of their first particle (`None` for a particle in no such bond).
fn conducting_bodies(
    n: usize,
    bonds: &[(usize, usize)],
    conductance: &[f64],
) -> Vec<Option<usize>> {
    let mut in_body = vec![false; n];
    for (&(i, j), &h) in bonds.iter().zip(conductance) {
        if h == f64::INFINITY {
            in_body[i] = true;
            in_body[j] = true;
        }
    }
    groups(n, bonds, conductance, |h| h == f64::INFINITY).numbered(|k| in_body[k])
}

/// Whether each particle is joined through conducting bonds (conductance > 0) to a wall
/// face or a held particle.
fn held_particles(
    n: usize,
    bonds: &[(usize, usize)],
    conductance: &[f64],
    wall_links: &[WallLink],
    fixed: &[Option<f64>],
) -> Vec<bool> {
    let roots = groups(n, bonds, conductance, |h| h > 0.0).roots();
    let mut held_root = vec![false; n];
    for w in wall_links.iter().filter(|w| w.conductance > 0.0) {
        held_root[roots[w.particle]] = true;
    }
    for (k, f) in fixed.iter().enumerate() {
        if f.is_some() {
            held_root[roots[k]] = true;
        }
    }
    (0..n).map(|k| held_root[roots[k]]).collect()
}

/// A structured network for verification: an n x n grid of equal particles at the centres
/// of the squares of side h = L/n, whose Voronoi cells are those squares (face h, distance
/// h, wall faces h at distance h/2). No diagonal bonds (their Voronoi faces have length 0).
pub fn square_lattice_network(side: f64, n: usize) -> Result<Network> {
    use crate::stages::tessellation::{Bond, Side, TessellationStats, VoronoiCell, WallFace};
    if n < 2 || !(side > 0.0 && side.is_finite()) {
        return Err(Error::invalid(format!(
            "square lattice needs n >= 2 and L > 0, got n = {n}, L = {side}"
        )));
    }
    let h = side / n as f64;
    let index = |ix: usize, iy: usize| iy * n + ix;
    let mut centres = Vec::with_capacity(n * n);
    let mut cells = Vec::with_capacity(n * n);
    for iy in 0..n {
        for ix in 0..n {
            let (x0, y0) = (ix as f64 * h, iy as f64 * h);
            centres.push([x0 + 0.5 * h, y0 + 0.5 * h]);
            let mut walls = Vec::new();
            let face = |wall| WallFace {
                wall,
                length: h,
                distance: 0.5 * h,
            };
            if iy == 0 {
                walls.push(face(Wall::Bottom));
            }
            if iy == n - 1 {
                walls.push(face(Wall::Top));
            }
            if ix == 0 {
                walls.push(face(Wall::Left));
            }
            if ix == n - 1 {
                walls.push(face(Wall::Right));
            }
            // Sides counter-clockwise from (x0, y0): bottom, right, top, left.
            let side_of = |on_wall: bool, wall, neighbour: usize| {
                if on_wall {
                    Side::Wall(wall)
                } else {
                    Side::Neighbour(neighbour)
                }
            };
            let k = iy * n + ix;
            let sides = vec![
                side_of(iy == 0, Wall::Bottom, k.wrapping_sub(n)),
                side_of(ix == n - 1, Wall::Right, k + 1),
                side_of(iy == n - 1, Wall::Top, k + n),
                side_of(ix == 0, Wall::Left, k.wrapping_sub(1)),
            ];
            cells.push(VoronoiCell {
                polygon: vec![[x0, y0], [x0 + h, y0], [x0 + h, y0 + h], [x0, y0 + h]],
                area: h * h,
                walls,
                sides,
            });
        }
    }
    let mut bonds = Vec::new();
    for iy in 0..n {
        for ix in 0..n {
            let bond = |j, normal| Bond {
                i: index(ix, iy),
                j,
                distance: h,
                normal,
                face_length: h,
                contact: true,
                shift: [0, 0],
            };
            if ix + 1 < n {
                bonds.push(bond(index(ix + 1, iy), [1.0, 0.0]));
            }
            if iy + 1 < n {
                bonds.push(bond(index(ix, iy + 1), [0.0, 1.0]));
            }
        }
    }
    Ok(Network {
        side,
        period: None,
        radii: vec![0.5 * h; n * n],
        centres,
        cells,
        bonds,
        stats: TessellationStats {
            particles: n * n,
            area_sum: side * side,
            ..TessellationStats::default()
        },
    })
}
