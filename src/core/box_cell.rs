//! The 3D periodic cell: a box Lx x Ly x Lz of inclusions in a matrix: spheres
//! ([`BoxCell`]), short fibres ([`FibreBox`] of [`Spherocylinder`]s), the aligned fibres
//! of a plane section extruded along z ([`Prism`]), or a voxel image ([`VoxelBox`]).
//!
//! A box cell is its own type, not a plane cell with a flag: nothing here has a
//! thickness, and nothing of the plane cell has a z period. Lengths are in m (or any
//! unit, consistently); a sphere's centre lies in [0, L_a) along each axis and the box is
//! periodic, so a sphere near a face continues through the opposite one.

use serde::{Deserialize, Serialize};

use crate::core::error::{Error, Result};
use crate::core::microstructure::{Microstructure, PeriodicCell};

/// A spherical inclusion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// Centre (m), each coordinate in [0, L_a).
    pub centre: [f64; 3],
    /// Radius (m), > 0.
    pub radius: f64,
}

/// The cubic Bravais lattices of sphere arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CubicLattice {
    /// Simple cubic: one sphere per cubic cell, touching at f = pi / 6.
    Simple,
    /// Body-centred cubic: two spheres per cubic cell, touching at f = pi sqrt(3) / 8.
    BodyCentred,
    /// Face-centred cubic: four spheres per cubic cell, touching at f = pi sqrt(2) / 6.
    FaceCentred,
}

impl CubicLattice {
    /// Every lattice, in the order SC, BCC, FCC.
    pub const ALL: [CubicLattice; 3] = [
        CubicLattice::Simple,
        CubicLattice::BodyCentred,
        CubicLattice::FaceCentred,
    ];

    /// The short name the command line uses: `sc`, `bcc`, `fcc`.
    pub fn name(&self) -> &'static str {
        match self {
            CubicLattice::Simple => "sc",
            CubicLattice::BodyCentred => "bcc",
            CubicLattice::FaceCentred => "fcc",
        }
    }

    /// Sphere centres in the unit cubic cell (fractions of the side).
    pub fn basis(&self) -> &'static [[f64; 3]] {
        match self {
            CubicLattice::Simple => &[[0.5, 0.5, 0.5]],
            CubicLattice::BodyCentred => &[[0.25, 0.25, 0.25], [0.75, 0.75, 0.75]],
            CubicLattice::FaceCentred => &[
                [0.25, 0.25, 0.25],
                [0.75, 0.75, 0.25],
                [0.75, 0.25, 0.75],
                [0.25, 0.75, 0.75],
            ],
        }
    }

    /// Nearest-neighbour distance in units of the cubic side: 1, sqrt(3)/2, 1/sqrt(2).
    pub fn nearest_distance(&self) -> f64 {
        match self {
            CubicLattice::Simple => 1.0,
            CubicLattice::BodyCentred => 0.75f64.sqrt(),
            CubicLattice::FaceCentred => 0.5f64.sqrt(),
        }
    }

    /// The volume fraction at which neighbouring spheres touch.
    pub fn touching_fraction(&self) -> f64 {
        let r = 0.5 * self.nearest_distance();
        self.basis().len() as f64 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
    }

    /// The sphere radius for volume fraction `fraction`, in units of the cubic side.
    pub fn radius(&self, fraction: f64) -> f64 {
        (3.0 * fraction / (4.0 * std::f64::consts::PI * self.basis().len() as f64)).cbrt()
    }
}

/// What kind of box a [`Cell3d`] is: its name on the command line, in the JSON and in
/// suites. The kind says which exact reference applies (the multipole solution knows the
/// cubic arrays) and how the box was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoxMicrostructure {
    /// One cubic cell of the simple cubic array.
    Sc,
    /// One cubic cell of the body-centred cubic array (two spheres).
    Bcc,
    /// One cubic cell of the face-centred cubic array (four spheres).
    Fcc,
    /// A plane cell extruded along z: aligned fibres ([`Prism`]).
    Extruded,
    /// Equal spheres placed at random in a periodic cube.
    Spheres,
    /// Equal short fibres (spherocylinders) placed at random in a periodic cube
    /// ([`FibreBox`]).
    ShortFibres,
    /// A segmented voxel image ([`VoxelBox`]).
    Voxels,
}

impl crate::core::choice::Choice for BoxMicrostructure {
    const NAMES: &'static [(Self, &'static str)] = &[
        (BoxMicrostructure::Sc, "sc"),
        (BoxMicrostructure::Bcc, "bcc"),
        (BoxMicrostructure::Fcc, "fcc"),
        (BoxMicrostructure::Extruded, "extruded"),
        (BoxMicrostructure::Spheres, "spheres"),
        (BoxMicrostructure::ShortFibres, "short-fibres"),
        (BoxMicrostructure::Voxels, "voxels"),
    ];
}

impl BoxMicrostructure {
    /// Name in the JSON and on the command line.
    pub fn name(&self) -> &'static str {
        crate::core::choice::Choice::choice_name(*self)
    }

    /// The cubic lattice of an array kind.
    pub fn lattice(&self) -> Option<CubicLattice> {
        Some(match self {
            BoxMicrostructure::Sc => CubicLattice::Simple,
            BoxMicrostructure::Bcc => CubicLattice::BodyCentred,
            BoxMicrostructure::Fcc => CubicLattice::FaceCentred,
            BoxMicrostructure::Extruded
            | BoxMicrostructure::Spheres
            | BoxMicrostructure::ShortFibres
            | BoxMicrostructure::Voxels => return None,
        })
    }

    /// The array kind of `lattice`.
    pub fn of_lattice(lattice: CubicLattice) -> BoxMicrostructure {
        match lattice {
            CubicLattice::Simple => BoxMicrostructure::Sc,
            CubicLattice::BodyCentred => BoxMicrostructure::Bcc,
            CubicLattice::FaceCentred => BoxMicrostructure::Fcc,
        }
    }
}

/// The 3D cell of a case: what kind of box it is and its geometry. The geometry is
/// shared (`Arc`), as the cases of a sweep differ only by contrast and problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell3d {
    /// The kind of box.
    pub microstructure: BoxMicrostructure,
    /// The periodic box and its inclusions.
    pub geometry: std::sync::Arc<BoxGeometry>,
}

impl Cell3d {
    /// The cubic array `lattice` at volume fraction `fraction` in a cube of side `side`
    /// (m), one cubic cell of the lattice ([`BoxCell::cubic_array`]).
    pub fn cubic_array(lattice: CubicLattice, side: f64, fraction: f64) -> Result<Cell3d> {
        Ok(Cell3d {
            microstructure: BoxMicrostructure::of_lattice(lattice),
            geometry: std::sync::Arc::new(BoxGeometry::Spheres(BoxCell::cubic_array(
                lattice, side, fraction,
            )?)),
        })
    }

    /// The plane cell `section` of kind `kind` extruded along z over the length `length`
    /// (m): its fibres become aligned cylinders, its image pixels columns.
    pub fn extruded(kind: Microstructure, section: &PeriodicCell, length: f64) -> Result<Cell3d> {
        let prism = Prism {
            microstructure: kind,
            section: std::sync::Arc::new(section.clone()),
            length,
        };
        prism.validate()?;
        Ok(Cell3d {
            microstructure: BoxMicrostructure::Extruded,
            geometry: std::sync::Arc::new(BoxGeometry::Prism(prism)),
        })
    }

    /// Checks the geometry ([`BoxGeometry::validate`]), that the kind matches it and, for
    /// an array kind, that the box is a cube holding that lattice's basis (so that the
    /// exact array solution is the cell's).
    pub fn validate(&self) -> Result<()> {
        self.geometry.validate()?;
        let spheres = match (&*self.geometry, self.microstructure) {
            (BoxGeometry::Prism(_), BoxMicrostructure::Extruded)
            | (BoxGeometry::Fibres(_), BoxMicrostructure::ShortFibres)
            | (BoxGeometry::Voxels(_), BoxMicrostructure::Voxels) => return Ok(()),
            (BoxGeometry::Spheres(spheres), kind)
                if !matches!(
                    kind,
                    BoxMicrostructure::Extruded
                        | BoxMicrostructure::ShortFibres
                        | BoxMicrostructure::Voxels
                ) =>
            {
                spheres
            }
            (geometry, kind) => {
                return Err(Error::invalid(format!(
                    "a {} box does not hold {}",
                    kind.name(),
                    geometry.what()
                )))
            }
        };
        if let Some(lattice) = self.microstructure.lattice() {
            if !is_translated_array(spheres, lattice) {
                return Err(Error::invalid(format!(
                    "a {} cell is one cubic cell of its array ({} equal spheres on the lattice's \
                     basis in a cube); this box of periods {:?} with {} spheres is not",
                    self.microstructure.name(),
                    lattice.basis().len(),
                    spheres.periods,
                    spheres.spheres.len()
                )));
            }
        }
        Ok(())
    }

    /// Inclusion volume fraction f.
    pub fn fraction(&self) -> f64 {
        self.geometry.fraction()
    }
}

/// True when the box is a cube whose spheres are equal and sit on `lattice`'s basis up
/// to one common periodic translation (to 1e-9 of the side).
fn is_translated_array(g: &BoxCell, lattice: CubicLattice) -> bool {
    let side = g.periods[0];
    let tol = 1e-9 * side;
    let cube = g.periods.iter().all(|p| (p - side).abs() <= tol);
    let basis = lattice.basis();
    if !cube || g.spheres.len() != basis.len() {
        return false;
    }
    let first = g.spheres[0];
    let shift: [f64; 3] = std::array::from_fn(|k| first.centre[k] - basis[0][k] * side);
    g.spheres.iter().all(|s| {
        (s.radius - first.radius).abs() <= tol
            && basis.iter().any(|b| {
                let site: [f64; 3] = std::array::from_fn(|k| b[k] * side + shift[k]);
                g.distance(site, s.centre) <= tol
            })
    })
}

/// The geometry of a box: spheres, short fibres, an extruded plane section or a voxel
/// image. In the JSON, the fields of one of them (`periods` and `spheres`, `periods` and
/// `fibres`, `section` and `length`, or `periods` and `image`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum BoxGeometry {
    Spheres(BoxCell),
    Fibres(FibreBox),
    Prism(Prism),
    Voxels(VoxelBox),
}

impl BoxGeometry {
    /// What the geometry is, in words.
    pub fn what(&self) -> &'static str {
        match self {
            BoxGeometry::Spheres(_) => "spheres",
            BoxGeometry::Fibres(_) => "short fibres",
            BoxGeometry::Prism(_) => "an extruded plane section",
            BoxGeometry::Voxels(_) => "a voxel image",
        }
    }

    /// Periods (Lx, Ly, Lz) (m).
    pub fn periods(&self) -> [f64; 3] {
        match self {
            BoxGeometry::Spheres(b) => b.periods,
            BoxGeometry::Fibres(b) => b.periods,
            BoxGeometry::Prism(p) => p.periods(),
            BoxGeometry::Voxels(v) => v.periods,
        }
    }

    /// Inclusion volume fraction f.
    pub fn fraction(&self) -> f64 {
        match self {
            BoxGeometry::Spheres(b) => b.fraction(),
            BoxGeometry::Fibres(b) => b.fraction(),
            BoxGeometry::Prism(p) => p.section.fraction(),
            BoxGeometry::Voxels(v) => v.image.fraction(),
        }
    }

    /// Checks the geometry ([`BoxCell::validate`], [`FibreBox::validate`],
    /// [`Prism::validate`], [`VoxelBox::validate`]).
    pub fn validate(&self) -> Result<()> {
        match self {
            BoxGeometry::Spheres(b) => b.validate(),
            BoxGeometry::Fibres(b) => b.validate(),
            BoxGeometry::Prism(p) => p.validate(),
            BoxGeometry::Voxels(v) => v.validate(),
        }
    }

    /// The number of inclusions: spheres, short fibres, or the fibres of an extruded
    /// section of circles (none for an image section).
    pub fn inclusions(&self) -> Option<usize> {
        match self {
            BoxGeometry::Spheres(b) => Some(b.spheres.len()),
            BoxGeometry::Fibres(b) => Some(b.fibres.len()),
            BoxGeometry::Prism(p) => p.section.circles().map(|c| c.len()),
            BoxGeometry::Voxels(_) => None,
        }
    }

    /// The mid-plane section normal to axis `normal` (0, 1, 2 for x, y, z) as a plane
    /// cell over the two other axes in order ((y, z), (x, z) or (x, y)): the circles of
    /// the spheres (and of their images through the two faces normal to the axis) cut by
    /// the plane, an extruded cell's own section along z and its stripes across (the
    /// section sampled at 512 points along the in-plane axis, one pixel along z), short
    /// fibres sampled at the centres of [`SLICE_SAMPLES`] pixels along the longer
    /// in-plane axis, or a voxel image's middle plane of voxels.
    pub fn slice(&self, normal: usize) -> PeriodicCell {
        use crate::core::microstructure::{Circle, PhaseImage};
        let axes: [usize; 2] = match normal {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let periods = self.periods();
        let [la, lb] = axes.map(|a| periods[a]);
        match self {
            BoxGeometry::Spheres(cell) => {
                let mid = 0.5 * periods[normal];
                let circles = cell
                    .spheres
                    .iter()
                    .filter_map(|s| {
                        let mut at = s.centre;
                        at[normal] = mid;
                        let d = cell.offset(s.centre, at)[normal];
                        let r2 = s.radius * s.radius - d * d;
                        (r2 > 0.0).then(|| Circle {
                            centre: axes.map(|a| s.centre[a]),
                            radius: r2.sqrt(),
                        })
                    })
                    .collect();
                PeriodicCell::with_circles(la, lb, circles)
            }
            BoxGeometry::Fibres(fibres) => {
                let h = la.max(lb) / SLICE_SAMPLES as f64;
                let [na, nb] = [la, lb].map(|l| ((l / h).round() as usize).max(1));
                let mut labels = Vec::with_capacity(na * nb);
                for b in 0..nb {
                    for a in 0..na {
                        let mut at = [0.5 * periods[normal]; 3];
                        at[axes[0]] = (a as f64 + 0.5) * la / na as f64;
                        at[axes[1]] = (b as f64 + 0.5) * lb / nb as f64;
                        labels.push(u8::from(fibres.inclusion_at(at)));
                    }
                }
                PeriodicCell::with_image(
                    la,
                    lb,
                    PhaseImage {
                        nx: na,
                        ny: nb,
                        labels,
                    },
                )
            }
            BoxGeometry::Prism(prism) if normal == 2 => (*prism.section).clone(),
            BoxGeometry::Prism(prism) => {
                let samples = 512;
                let along = if normal == 0 {
                    prism.section.ly
                } else {
                    prism.section.lx
                };
                let labels = (0..samples)
                    .map(|i| {
                        let t = (i as f64 + 0.5) / samples as f64 * along;
                        let (x, y) = if normal == 0 {
                            (0.5 * prism.section.lx, t)
                        } else {
                            (t, 0.5 * prism.section.ly)
                        };
                        u8::from(prism.section.inclusion_at(x, y))
                    })
                    .collect();
                PeriodicCell::with_image(
                    la,
                    lb,
                    PhaseImage {
                        nx: samples,
                        ny: 1,
                        labels,
                    },
                )
            }
            BoxGeometry::Voxels(voxels) => {
                let shape = voxels.image.shape;
                let [na, nb] = axes.map(|a| shape[a]);
                let mid = shape[normal] / 2;
                let mut labels = Vec::with_capacity(na * nb);
                for b in 0..nb {
                    for a in 0..na {
                        let mut index = [0; 3];
                        index[axes[0]] = a;
                        index[axes[1]] = b;
                        index[normal] = mid;
                        let [i, j, k] = index;
                        labels.push(voxels.image.labels[(k * shape[1] + j) * shape[0] + i]);
                    }
                }
                PeriodicCell::with_image(
                    la,
                    lb,
                    PhaseImage {
                        nx: na,
                        ny: nb,
                        labels,
                    },
                )
            }
        }
    }

    /// The box of spheres, if it is one.
    pub fn spheres(&self) -> Option<&BoxCell> {
        match self {
            BoxGeometry::Spheres(b) => Some(b),
            _ => None,
        }
    }
}

/// Pixels along the longer axis of a sampled section of short fibres
/// ([`BoxGeometry::slice`]).
pub const SLICE_SAMPLES: usize = 400;

/// A plane cell extruded along z: the box Lx x Ly x `length` whose every section z =
/// const is `section` (its fibres aligned cylinders, its image pixels columns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prism {
    /// The kind of the plane section (`single`, `random`, `file`, ..).
    #[serde(default, skip_serializing_if = "Microstructure::is_default")]
    pub microstructure: Microstructure,
    /// The plane section (m).
    pub section: std::sync::Arc<PeriodicCell>,
    /// The period Lz along the fibres (m), finite and > 0.
    pub length: f64,
}

impl Prism {
    /// Periods (Lx, Ly, Lz) (m).
    pub fn periods(&self) -> [f64; 3] {
        [self.section.lx, self.section.ly, self.length]
    }

    /// Checks the section and the length.
    pub fn validate(&self) -> Result<()> {
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(Error::invalid(format!(
                "extruded cell: the length along z must be finite and > 0 (m), got {}",
                self.length
            )));
        }
        self.section.validate()
    }
}

/// A segmented voxel image: one phase label per voxel, `labels[(k ny + j) nx + i]` for
/// voxel (i, j, k) (x fastest), 0 matrix and 1 inclusion.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoxelImage {
    /// Voxels along x, y and z.
    pub shape: [usize; 3],
    pub labels: Vec<u8>,
}

impl VoxelImage {
    /// Inclusion voxel fraction.
    pub fn fraction(&self) -> f64 {
        let inclusion = self.labels.iter().filter(|&&l| l == 1).count();
        inclusion as f64 / self.labels.len().max(1) as f64
    }
}

/// A periodic box filled by a voxel image: voxel (i, j, k) is the cube
/// [i h, (i+1) h] x [j h, (j+1) h] x [k h, (k+1) h], h = Lx / nx.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VoxelBox {
    /// Periods (Lx, Ly, Lz) (m): the image's voxel counts times the voxel side.
    pub periods: [f64; 3],
    pub image: VoxelImage,
}

impl VoxelBox {
    /// Checks the periods, one label (0 or 1) per voxel and cubic voxels.
    pub fn validate(&self) -> Result<()> {
        let shape = self.image.shape;
        if !self.periods.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(Error::invalid(format!(
                "voxel box: periods must be finite and > 0, got {:?}",
                self.periods
            )));
        }
        let count = shape.iter().try_fold(1usize, |n, &m| n.checked_mul(m));
        if shape.contains(&0) || count != Some(self.image.labels.len()) {
            return Err(Error::invalid(format!(
                "voxel box: {} labels for a {shape:?} image",
                self.image.labels.len()
            )));
        }
        if self.image.labels.iter().any(|&l| l > 1) {
            return Err(Error::invalid(
                "voxel box: labels are 0 (matrix) or 1 (inclusion)",
            ));
        }
        let h = self.periods[0] / shape[0] as f64;
        if (0..3).any(|a| (self.periods[a] / shape[a] as f64 - h).abs() > 1e-9 * h) {
            return Err(Error::invalid(format!(
                "voxel box: periods {:?} over {shape:?} voxels are not cubic voxels",
                self.periods
            )));
        }
        Ok(())
    }
}

/// The periodic box and its spheres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxCell {
    /// Periods (Lx, Ly, Lz) (m), finite and > 0.
    pub periods: [f64; 3],
    /// The inclusions; they may not overlap, also through the periodic faces.
    pub spheres: Vec<Sphere>,
}

impl BoxCell {
    /// The cubic array `lattice` of spheres of volume fraction `fraction` in (0, touching)
    /// in a cube of side `side` (one cubic cell of the lattice).
    pub fn cubic_array(lattice: CubicLattice, side: f64, fraction: f64) -> Result<BoxCell> {
        let touching = lattice.touching_fraction();
        if !(fraction > 0.0 && fraction < touching) {
            return Err(Error::invalid(format!(
                "{} sphere array: the fraction must be in (0, {touching:.6}) (touching), got {fraction}",
                lattice.name()
            )));
        }
        let radius = lattice.radius(fraction) * side;
        let cell = BoxCell {
            periods: [side; 3],
            spheres: lattice
                .basis()
                .iter()
                .map(|b| Sphere {
                    centre: b.map(|u| u * side),
                    radius,
                })
                .collect(),
        };
        cell.validate()?;
        Ok(cell)
    }

    /// Checks the periods, the spheres (centres in the box, radii > 0 and below half
    /// the smallest period) and that no two spheres overlap, through the faces too.
    pub fn validate(&self) -> Result<()> {
        if !self.periods.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(Error::invalid(format!(
                "box cell: periods must be finite and > 0, got {:?}",
                self.periods
            )));
        }
        let smallest = self.periods.iter().cloned().fold(f64::INFINITY, f64::min);
        for (i, s) in self.spheres.iter().enumerate() {
            let inside = s
                .centre
                .iter()
                .zip(&self.periods)
                .all(|(c, p)| c.is_finite() && *c >= 0.0 && c < p);
            if !inside {
                return Err(Error::invalid(format!(
                    "box cell: sphere {i} centre {:?} is not in the box [0, L)",
                    s.centre
                )));
            }
            if !(s.radius.is_finite() && s.radius > 0.0 && 2.0 * s.radius < smallest) {
                return Err(Error::invalid(format!(
                    "box cell: sphere {i} radius {} must be > 0 and below half the smallest period",
                    s.radius
                )));
            }
        }
        for (i, a) in self.spheres.iter().enumerate() {
            for (j, b) in self.spheres.iter().enumerate().skip(i + 1) {
                let d = self.distance(a.centre, b.centre);
                if d < a.radius + b.radius {
                    return Err(Error::invalid(format!(
                        "box cell: spheres {i} and {j} overlap (centre distance {d:e} < {:e})",
                        a.radius + b.radius
                    )));
                }
            }
        }
        Ok(())
    }

    /// Box volume Lx Ly Lz (m^3).
    pub fn volume(&self) -> f64 {
        self.periods.iter().product()
    }

    /// Inclusion volume fraction f.
    pub fn fraction(&self) -> f64 {
        let spheres: f64 = self
            .spheres
            .iter()
            .map(|s| 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3))
            .sum();
        spheres / self.volume()
    }

    /// The shortest periodic offset from `a` to `b` (each component in [-L/2, L/2]).
    pub fn offset(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| {
            let p = self.periods[k];
            let d = b[k] - a[k];
            d - p * (d / p).round()
        })
    }

    /// The periodic distance between `a` and `b`.
    pub fn distance(&self, a: [f64; 3], b: [f64; 3]) -> f64 {
        self.offset(a, b).iter().map(|d| d * d).sum::<f64>().sqrt()
    }

    /// True when the point `p` lies inside a sphere (periodic images included).
    pub fn inclusion_at(&self, p: [f64; 3]) -> bool {
        self.spheres
            .iter()
            .any(|s| self.distance(s.centre, p) < s.radius)
    }
}

/// A short fibre: the spherocylinder (capsule) of the points within `radius` of its axis
/// segment, from `centre - half_length axis` to `centre + half_length axis`. A cylinder
/// of length 2 `half_length` with a hemispherical cap at each end; tip to tip it is
/// 2 (`half_length` + `radius`) long, and `half_length` = 0 is a sphere.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spherocylinder {
    /// Centre (m), each coordinate in [0, L_a).
    pub centre: [f64; 3],
    /// Unit direction of the axis (its sign is irrelevant).
    pub axis: [f64; 3],
    /// Half the length of the cylindrical part (m), >= 0.
    pub half_length: f64,
    /// Radius (m), > 0.
    pub radius: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The open interval of t where a t^2 + 2 b t + c < 0 (a > 0), if not empty.
fn below_zero(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    let discriminant = b * b - a * c;
    if discriminant <= 0.0 {
        return None;
    }
    let root = discriminant.sqrt();
    // Stable roots: q = -(b + sign(b) root), t = q / a and c / q.
    let q = -(b + if b >= 0.0 { root } else { -root });
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (t1, t2) = (q / a, c / q);
    Some((t1.min(t2), t1.max(t2)))
}

impl Spherocylinder {
    /// Volume pi r^2 (2 h) + 4/3 pi r^3 (m^3).
    pub fn volume(&self) -> f64 {
        let r = self.radius;
        std::f64::consts::PI * r * r * (2.0 * self.half_length + 4.0 / 3.0 * r)
    }

    /// Tip-to-tip length over diameter, (h + r) / r.
    pub fn aspect(&self) -> f64 {
        (self.half_length + self.radius) / self.radius
    }

    /// The point of the axis segment nearest to the point at offset `offset` from the
    /// centre, as its offset from the centre.
    pub fn nearest_on_axis(&self, offset: [f64; 3]) -> [f64; 3] {
        let s = dot(offset, self.axis).clamp(-self.half_length, self.half_length);
        self.axis.map(|a| s * a)
    }

    /// Distance from the point at offset `offset` from the centre to the axis segment.
    pub fn axis_distance(&self, offset: [f64; 3]) -> f64 {
        let on = self.nearest_on_axis(offset);
        let d: [f64; 3] = std::array::from_fn(|k| offset[k] - on[k]);
        dot(d, d).sqrt()
    }

    /// The chord of the line through the point at offset `origin` from the centre along
    /// the coordinate axis `direction` (0, 1, 2): the open interval (t0, t1) of the points
    /// origin + t e_direction inside the fibre, or `None` when the line misses it or only
    /// touches it. The fibre is convex, so the chord is the hull of the chords of its
    /// cylinder and its two end balls.
    pub fn chord(&self, origin: [f64; 3], direction: usize) -> Option<(f64, f64)> {
        let r2 = self.radius * self.radius;
        let a = self.axis;
        let along = a[direction];
        let mut hull: Option<(f64, f64)> = None;
        let mut join = |piece: Option<(f64, f64)>| {
            if let Some((lo, hi)) = piece.filter(|(lo, hi)| hi > lo) {
                hull = Some(hull.map_or((lo, hi), |(l, h)| (l.min(lo), h.max(hi))));
            }
        };
        // The cylinder: radial distance below r and the axial coordinate within +-h.
        let axial0 = dot(origin, a);
        let radial0: [f64; 3] = std::array::from_fn(|k| origin[k] - axial0 * a[k]);
        let mut radial_dir = a.map(|ak| -along * ak);
        radial_dir[direction] += 1.0;
        let quad = dot(radial_dir, radial_dir);
        let radial = if quad <= 1e-24 {
            (dot(radial0, radial0) < r2).then_some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            below_zero(quad, dot(radial0, radial_dir), dot(radial0, radial0) - r2)
        };
        let axial = if along.abs() <= 1e-12 {
            (axial0.abs() <= self.half_length).then_some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            let t1 = (-self.half_length - axial0) / along;
            let t2 = (self.half_length - axial0) / along;
            Some((t1.min(t2), t1.max(t2)))
        };
        if let (Some(r), Some(x)) = (radial, axial) {
            join(Some((r.0.max(x.0), r.1.min(x.1))));
        }
        // The end balls.
        for sign in [-1.0, 1.0] {
            let o: [f64; 3] = std::array::from_fn(|k| origin[k] - sign * self.half_length * a[k]);
            join(below_zero(1.0, o[direction], dot(o, o) - r2));
        }
        hull
    }
}

/// Distance between the axis segments of two fibres whose centres are `offset` apart
/// (from the first to the second): the minimum of |w + s a - t b| over s in [-h_a, h_a],
/// t in [-h_b, h_b], with w = -offset, by clamping the unconstrained minimizer onto the
/// rectangle one parameter after the other (exact for two segments).
pub fn axis_distance(first: &Spherocylinder, second: &Spherocylinder, offset: [f64; 3]) -> f64 {
    let (a, b) = (first.axis, second.axis);
    let (ha, hb) = (first.half_length, second.half_length);
    let w = offset.map(|o| -o);
    let cosine = dot(a, b);
    let (d, e) = (dot(a, w), dot(b, w));
    let denominator = 1.0 - cosine * cosine;
    let mut s = if denominator > 1e-12 {
        ((cosine * e - d) / denominator).clamp(-ha, ha)
    } else {
        0.0
    };
    let mut t = cosine * s + e;
    if t.abs() > hb {
        t = t.clamp(-hb, hb);
        s = (cosine * t - d).clamp(-ha, ha);
    }
    let gap: [f64; 3] = std::array::from_fn(|k| w[k] + s * a[k] - t * b[k]);
    dot(gap, gap).sqrt()
}

/// The periodic box and its short fibres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FibreBox {
    /// Periods (Lx, Ly, Lz) (m), finite and > 0.
    pub periods: [f64; 3],
    /// The fibres; they may not overlap, also through the periodic faces.
    pub fibres: Vec<Spherocylinder>,
}

impl FibreBox {
    /// Checks the periods, the fibres (centres in the box, unit axes, radii > 0, half
    /// lengths >= 0, tip-to-tip lengths below the smallest period, so that a fibre never
    /// meets its own copies) and that no two fibres overlap, through the faces too.
    pub fn validate(&self) -> Result<()> {
        if !self.periods.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(Error::invalid(format!(
                "fibre box: periods must be finite and > 0, got {:?}",
                self.periods
            )));
        }
        let smallest = self.periods.iter().cloned().fold(f64::INFINITY, f64::min);
        for (i, f) in self.fibres.iter().enumerate() {
            let inside = f
                .centre
                .iter()
                .zip(&self.periods)
                .all(|(c, p)| c.is_finite() && *c >= 0.0 && c < p);
            if !inside {
                return Err(Error::invalid(format!(
                    "fibre box: fibre {i} centre {:?} is not in the box [0, L)",
                    f.centre
                )));
            }
            let unit = (dot(f.axis, f.axis) - 1.0).abs() <= 1e-9;
            if !unit {
                return Err(Error::invalid(format!(
                    "fibre box: fibre {i} axis {:?} is not a unit vector",
                    f.axis
                )));
            }
            let length = 2.0 * (f.half_length + f.radius);
            let sized =
                f.radius.is_finite() && f.radius > 0.0 && f.half_length >= 0.0 && length < smallest;
            if !sized {
                return Err(Error::invalid(format!(
                    "fibre box: fibre {i} (radius {}, half length {}) must have a radius > 0, a \
                     half length >= 0 and a tip-to-tip length below the smallest period {smallest}",
                    f.radius, f.half_length
                )));
            }
        }
        for (i, a) in self.fibres.iter().enumerate() {
            for (j, b) in self.fibres.iter().enumerate().skip(i + 1) {
                let d = self.distance(a, b);
                if d < a.radius + b.radius {
                    return Err(Error::invalid(format!(
                        "fibre box: fibres {i} and {j} overlap (axis distance {d:e} < {:e})",
                        a.radius + b.radius
                    )));
                }
            }
        }
        Ok(())
    }

    /// Box volume Lx Ly Lz (m^3).
    pub fn volume(&self) -> f64 {
        self.periods.iter().product()
    }

    /// Inclusion volume fraction f.
    pub fn fraction(&self) -> f64 {
        self.fibres.iter().map(Spherocylinder::volume).sum::<f64>() / self.volume()
    }

    /// The shortest periodic offset from `a` to `b` (each component in [-L/2, L/2]).
    pub fn offset(&self, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| {
            let p = self.periods[k];
            let d = b[k] - a[k];
            d - p * (d / p).round()
        })
    }

    /// The periodic distance between the axis segments of `a` and `b`: the smallest over
    /// the nearest image of b's centre and its 26 neighbours (enough for fibres shorter
    /// than the smallest period). Fibres overlap when it is below the sum of the radii.
    pub fn distance(&self, a: &Spherocylinder, b: &Spherocylinder) -> f64 {
        let nearest = self.offset(a.centre, b.centre);
        let reach = a.half_length + b.half_length;
        let mut smallest = f64::INFINITY;
        for shift in 0..27 {
            let image = [shift % 3, (shift / 3) % 3, shift / 9];
            let offset: [f64; 3] =
                std::array::from_fn(|k| nearest[k] + (image[k] as f64 - 1.0) * self.periods[k]);
            // Each axis point lies within its half length of its centre.
            if dot(offset, offset).sqrt() - reach >= smallest {
                continue;
            }
            smallest = smallest.min(axis_distance(a, b, offset));
        }
        smallest
    }

    /// True when the point `p` lies inside a fibre (periodic images included).
    pub fn inclusion_at(&self, p: [f64; 3]) -> bool {
        self.fibres
            .iter()
            .any(|f| f.axis_distance(self.offset(f.centre, p)) < f.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cubic arrays have their fraction, and touch exactly at the touching fraction:
    /// the nearest periodic centre distance is twice the radius there.
    #[test]
    fn cubic_arrays_have_their_fraction_and_touch_at_the_limit() {
        for lattice in CubicLattice::ALL {
            let cell = BoxCell::cubic_array(lattice, 2.0, 0.2).unwrap();
            assert!((cell.fraction() - 0.2).abs() < 1e-14, "{}", lattice.name());
            let t = lattice.touching_fraction();
            let r = lattice.radius(t);
            assert!((2.0 * r - lattice.nearest_distance()).abs() < 1e-14);
            let mut nearest = f64::INFINITY;
            let cell = BoxCell::cubic_array(lattice, 1.0, 0.1).unwrap();
            for (i, a) in cell.spheres.iter().enumerate() {
                for b in cell.spheres.iter().skip(i + 1) {
                    nearest = nearest.min(cell.distance(a.centre, b.centre));
                }
            }
            // SC has one sphere: its nearest neighbour is its own image, at distance 1.
            if lattice != CubicLattice::Simple {
                assert!((nearest - lattice.nearest_distance()).abs() < 1e-14);
            }
            assert!(BoxCell::cubic_array(lattice, 1.0, t).is_err());
            assert!(BoxCell::cubic_array(lattice, 1.0, 0.0).is_err());
        }
    }

    /// Overlaps through a face, centres outside the box and bad periods are refused.
    #[test]
    fn invalid_boxes_are_refused() {
        let sphere = |x: f64, r: f64| Sphere {
            centre: [x, 0.5, 0.5],
            radius: r,
        };
        let through_face = BoxCell {
            periods: [1.0; 3],
            spheres: vec![sphere(0.05, 0.1), sphere(0.9, 0.1)],
        };
        assert!(through_face.validate().is_err());
        let apart = BoxCell {
            periods: [1.0; 3],
            spheres: vec![sphere(0.15, 0.1), sphere(0.9, 0.1)],
        };
        assert!(apart.validate().is_ok());
        assert!(BoxCell {
            periods: [1.0; 3],
            spheres: vec![sphere(1.0, 0.1)],
        }
        .validate()
        .is_err());
        assert!(BoxCell {
            periods: [1.0, f64::NAN, 1.0],
            spheres: vec![],
        }
        .validate()
        .is_err());
    }

    fn fibre(centre: [f64; 3], axis: [f64; 3], half_length: f64, radius: f64) -> Spherocylinder {
        let norm = dot(axis, axis).sqrt();
        Spherocylinder {
            centre,
            axis: axis.map(|a| a / norm),
            half_length,
            radius,
        }
    }

    /// The segment distance is the minimum over 2001 x 2001 sampled pairs of axis points
    /// (to the sampling's half spacing), for crossing, skew, parallel and collinear pairs.
    #[test]
    fn axis_distance_is_the_sampled_minimum() {
        let pairs = [
            (
                fibre([0.0; 3], [1.0, 0.0, 0.0], 1.0, 0.1),
                fibre([0.0, 0.0, 0.5], [0.0, 1.0, 0.0], 1.0, 0.1),
            ),
            (
                fibre([0.0; 3], [1.0, 2.0, 0.5], 0.7, 0.1),
                fibre([1.5, 0.2, 0.3], [0.3, -1.0, 0.2], 0.4, 0.1),
            ),
            (
                fibre([0.0; 3], [0.0, 0.0, 1.0], 0.5, 0.1),
                fibre([0.3, 0.0, 0.2], [0.0, 0.0, 1.0], 0.5, 0.1),
            ),
            (
                fibre([0.0; 3], [0.0, 0.0, 1.0], 0.5, 0.1),
                fibre([0.0, 0.0, 1.7], [0.0, 0.0, -1.0], 0.5, 0.1),
            ),
        ];
        for (a, b) in pairs {
            let offset: [f64; 3] = std::array::from_fn(|k| b.centre[k] - a.centre[k]);
            let point = |f: &Spherocylinder, i: usize| -> [f64; 3] {
                let s = f.half_length * (i as f64 / 1000.0 - 1.0);
                std::array::from_fn(|k| f.centre[k] + s * f.axis[k])
            };
            let mut brute = f64::INFINITY;
            for i in 0..=2000 {
                let p = point(&a, i);
                for j in 0..=2000 {
                    let q = point(&b, j);
                    let d: [f64; 3] = std::array::from_fn(|k| q[k] - p[k]);
                    brute = brute.min(dot(d, d).sqrt());
                }
            }
            let exact = axis_distance(&a, &b, offset);
            let spacing = a.half_length.max(b.half_length) / 1000.0;
            assert!(
                exact <= brute + 1e-12 && brute <= exact + spacing,
                "{exact} {brute}"
            );
        }
    }

    /// A chord's ends lie on the fibre's surface and its midpoint inside; lines that
    /// miss the fibre have no chord.
    #[test]
    fn chords_end_on_the_surface() {
        let f = fibre([0.0; 3], [0.3, 0.5, 0.8], 0.6, 0.2);
        for direction in 0..3 {
            let mut hits = 0;
            for i in 0..41 {
                for j in 0..41 {
                    let mut origin = [-2.0; 3];
                    let others: Vec<usize> = (0..3).filter(|&k| k != direction).collect();
                    origin[others[0]] = -1.0 + i as f64 * 0.05;
                    origin[others[1]] = -1.0 + j as f64 * 0.05;
                    let at = |t: f64| {
                        let mut p = origin;
                        p[direction] += t;
                        p
                    };
                    match f.chord(origin, direction) {
                        Some((t0, t1)) => {
                            hits += 1;
                            for t in [t0, t1] {
                                assert!((f.axis_distance(at(t)) - f.radius).abs() < 1e-12);
                            }
                            assert!(f.axis_distance(at(0.5 * (t0 + t1))) < f.radius);
                        }
                        None => {
                            let nearest = (0..=4000)
                                .map(|k| f.axis_distance(at(k as f64 * 0.001)))
                                .fold(f64::INFINITY, f64::min);
                            assert!(nearest >= f.radius - 1e-6, "{nearest}");
                        }
                    }
                }
            }
            assert!(hits > 50, "{hits}");
        }
    }

    /// Fibre boxes refuse overlaps through a face, fibres as long as the box and axes
    /// that are not unit vectors; the fraction counts the cylinder and both caps.
    #[test]
    fn invalid_fibre_boxes_are_refused() {
        let along_x = |x: f64| fibre([x, 0.5, 0.5], [1.0, 0.0, 0.0], 0.1, 0.05);
        let through_face = FibreBox {
            periods: [1.0; 3],
            fibres: vec![along_x(0.05), along_x(0.8)],
        };
        assert!(through_face.validate().is_err());
        let apart = FibreBox {
            periods: [1.0; 3],
            fibres: vec![along_x(0.05), along_x(0.6)],
        };
        apart.validate().unwrap();
        let expected = 2.0 * std::f64::consts::PI * 0.05f64.powi(2) * (0.2 + 4.0 / 3.0 * 0.05);
        assert!((apart.fraction() - expected).abs() < 1e-15);
        let long = FibreBox {
            periods: [1.0; 3],
            fibres: vec![fibre([0.5; 3], [0.0, 0.0, 1.0], 0.46, 0.05)],
        };
        assert!(long.validate().is_err());
        let mut skewed = apart.clone();
        skewed.fibres[0].axis = [1.0, 1.0, 0.0];
        assert!(skewed.validate().is_err());
    }
}
