//! Generators of periodic fibre microstructures ([`PeriodicCell`]) and the readers of
//! microstructure files ([`files`]).
//!
//! - [`square_array`]: one fibre centred in a square cell, any fraction f < pi/4.
//! - [`hexagonal`]: the rectangular period L x sqrt(3) L of the hexagonal array, two
//!   fibres, any f < pi/(2 sqrt 3).
//! - [`random`]: n equal fibres placed at random in a square periodic cell with a smallest
//!   gap between any two of them, by Lubachevsky-Stillinger growth with periodic
//!   boundaries (the packing's event engine, [`events`]): seeded and reproducible bit for bit.
//!
//! Lengths are in m. Every generator returns a cell that passes
//! [`PeriodicCell::validate`], with centres in [0, Lx) x [0, Ly).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::core::box_cell::{BoxGeometry, BoxMicrostructure, Cell3d};
use crate::core::case::{Cell, Domain};
use crate::core::error::{require_positive, Error, Result};
use crate::core::microstructure::{Circle, Microstructure, PeriodicCell};
use crate::stages::packing::events;
use crate::stages::packing::radii::Rng;

pub mod fibres;
pub mod files;
pub mod spheres;
pub mod volumes;

/// Fibre fraction at which neighbouring fibres of the square array touch: pi/4.
pub const SQUARE_TOUCHING_FRACTION: f64 = std::f64::consts::FRAC_PI_4;

/// Fibre fraction at which neighbouring fibres of the hexagonal array touch (the densest
/// packing of equal disks): pi / (2 sqrt 3) = 0.9069.
pub fn hexagonal_touching_fraction() -> f64 {
    std::f64::consts::PI / (2.0 * 3f64.sqrt())
}

/// Relative excess of the hard-core diameter grown by [`random`] over the diameter the
/// gap asks for, 2 r (1 + g/2): it keeps the requested gap clear of the rounding of the
/// event-driven dynamics (relative errors of order 1e-15), so that no pair ends closer
/// than 2 r (1 + g/2) and no two fibres overlap even at g = 0.
pub const HARD_CORE_MARGIN: f64 = 1e-9;

/// Reduced pressure Z at which the growth of [`random`] gives up as jammed. Z diverges
/// at jamming as about 2 / (1 - phi / phi_J): 1e4 is within 0.02 % of the jamming
/// fraction, far above the pressures of a fluid or a crystal that can still grow.
pub const JAMMED_PRESSURE: f64 = 1e4;

/// Event budget per fibre of the growth of [`random`] (a run that needs more is jamming).
pub const MAX_EVENTS_PER_FIBRE: u64 = 200_000;

fn check_fraction(fraction: f64, limit: f64, what: &str) -> Result<()> {
    if !(fraction.is_finite() && fraction > 0.0 && fraction < limit) {
        return Err(Error::invalid(format!(
            "fibre fraction {fraction} out of range for {what}: it must lie in (0, {limit})"
        )));
    }
    Ok(())
}

/// The square array of period `side` (m) at fibre fraction `fraction`: one fibre of
/// radius side sqrt(f / pi) centred in the square cell. Requires 0 < f < pi/4 (beyond,
/// neighbouring fibres would overlap).
pub fn square_array(side: f64, fraction: f64) -> Result<PeriodicCell> {
    require_positive("square array period", side)?;
    check_fraction(
        fraction,
        SQUARE_TOUCHING_FRACTION,
        "a square array (fibres touch at pi/4)",
    )?;
    let radius = side * (fraction / std::f64::consts::PI).sqrt();
    let cell = PeriodicCell::square_array(side, radius);
    cell.validate()?;
    Ok(cell)
}

/// The hexagonal array of nearest-neighbour distance `spacing` (m) at fibre fraction
/// `fraction`, as its rectangular period Lx = spacing, Ly = sqrt(3) spacing with two
/// fibres of radius spacing sqrt(sqrt(3) f / (2 pi)) (see
/// [`PeriodicCell::hexagonal_array`]). Requires 0 < f < pi/(2 sqrt 3).
pub fn hexagonal(spacing: f64, fraction: f64) -> Result<PeriodicCell> {
    require_positive("hexagonal array spacing", spacing)?;
    check_fraction(
        fraction,
        hexagonal_touching_fraction(),
        "a hexagonal array (fibres touch at pi/(2 sqrt 3))",
    )?;
    let radius = spacing * (3f64.sqrt() * fraction / (2.0 * std::f64::consts::PI)).sqrt();
    let cell = PeriodicCell::hexagonal_array(spacing, radius);
    cell.validate()?;
    Ok(cell)
}

/// What [`random`] is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomFibres {
    /// Fibre area fraction f, in (0, pi/(2 sqrt 3) / (1 + g/2)^2).
    pub fraction: f64,
    /// Number n of fibres, >= 1.
    pub fibres: usize,
    /// Smallest gap g between two fibres, in fibre radii: every pair of centres is at
    /// least 2 r + g r apart (minimum image). 0 allows touching fibres.
    pub min_gap: f64,
    /// Seed of the geometry (initial positions and velocities).
    pub seed: u64,
    /// Growth rate of the hard-core diameter during the random placement, in mean centre
    /// spacings sqrt(L^2 / n) per unit time, with unit masses and a kinetic energy of 1
    /// per fibre (default
    /// [`RandomFibres::DEFAULT_GROWTH_RATE`]): slower growth is closer to equilibrium and
    /// jams later, faster growth costs fewer events.
    #[serde(default = "RandomFibres::default_growth_rate")]
    pub growth_rate: f64,
}

impl RandomFibres {
    /// Default growth rate of the hard-core diameter.
    pub const DEFAULT_GROWTH_RATE: f64 = 0.01;

    fn default_growth_rate() -> f64 {
        Self::DEFAULT_GROWTH_RATE
    }

    /// `fibres` fibres at fraction `fraction` with gap `min_gap` radii, seed `seed`, the
    /// default growth rate.
    pub fn new(fraction: f64, fibres: usize, min_gap: f64, seed: u64) -> RandomFibres {
        RandomFibres {
            fraction,
            fibres,
            min_gap,
            seed,
            growth_rate: Self::DEFAULT_GROWTH_RATE,
        }
    }

    /// Largest fraction the gap allows: the hard cores of diameter 2 r (1 + g/2) cover
    /// f (1 + g/2)^2 of the cell, which must stay below the hexagonal close packing
    /// pi/(2 sqrt 3) (below pi/4 for one fibre, which may not meet its own copies).
    /// Reaching it is not guaranteed: a random packing of few fibres jams earlier.
    pub fn fraction_limit(&self) -> f64 {
        let close = if self.fibres == 1 {
            SQUARE_TOUCHING_FRACTION
        } else {
            hexagonal_touching_fraction()
        };
        close / (1.0 + 0.5 * self.min_gap).powi(2)
    }

    /// Checks n >= 1, g >= 0, a positive growth rate and 0 < f < [`Self::fraction_limit`].
    pub fn validate(&self) -> Result<()> {
        if self.fibres == 0 {
            return Err(Error::invalid(
                "a random microstructure needs at least one fibre, got 0",
            ));
        }
        if !(self.min_gap.is_finite() && self.min_gap >= 0.0) {
            return Err(Error::invalid(format!(
                "the smallest gap between fibres must be finite and >= 0 (in radii), got {}",
                self.min_gap
            )));
        }
        require_positive("growth rate of the random microstructure", self.growth_rate)?;
        let limit = self.fraction_limit();
        if !(self.fraction.is_finite() && self.fraction > 0.0 && self.fraction < limit) {
            let packing = if self.fibres == 1 {
                "a lone fibre meets its copies at pi/4"
            } else {
                "hexagonal close packing pi/(2 sqrt 3) = 0.9069"
            };
            return Err(Error::invalid(format!(
                "fibre fraction {} impossible with a gap of {} radii: the fraction must lie \
                 in (0, {limit}), i.e. below {packing} reduced by the factor (1 + g/2)^2 = {}",
                self.fraction,
                self.min_gap,
                (1.0 + 0.5 * self.min_gap).powi(2)
            )));
        }
        Ok(())
    }
}

/// A random microstructure and how it was grown.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomCell {
    /// The square cell with its n fibres.
    pub cell: PeriodicCell,
    /// Events of the growth (collisions, cell and box crossings, re-predictions).
    pub events: u64,
    /// Fibre-fibre collisions of the growth.
    pub collisions: u64,
    /// Last reduced pressure Z measured during the growth.
    pub pressure: f64,
    /// Wall-clock time of the generation (s); the only field that varies between runs.
    pub seconds: f64,
}

/// `spec.fibres` equal fibres at fraction `spec.fraction` in the periodic square of side
/// `side` (m), pairwise at least 2 r (1 + g/2) apart under the periodic wrap, with
/// r = side sqrt(f / (n pi)) so that the fraction is the requested one to rounding.
///
/// Method: uniform random points in the square (seeded ChaCha20, see
/// [`crate::stages::packing::radii::Rng`]), then Lubachevsky-Stillinger growth with
/// periodic boundaries ([`events::grow`]) of the hard-core diameter from 0 to
/// 2 r (1 + g/2) (1 + [`HARD_CORE_MARGIN`]). Fibres may cross the cell boundary; their
/// centres are returned in [0, side)^2. Same seed and inputs, same centres bit for bit.
///
/// Errors: an impossible request ([`RandomFibres::validate`]), or a growth that jams
/// (reduced pressure above [`JAMMED_PRESSURE`] or more than [`MAX_EVENTS_PER_FIBRE`]
/// events per fibre) before the fraction is reached.
pub fn random(side: f64, spec: &RandomFibres) -> Result<RandomCell> {
    require_positive("side of the random microstructure", side)?;
    spec.validate()?;
    let start = Instant::now();
    let n = spec.fibres;
    let mut rng = Rng::new(spec.seed);
    // Box units: side sqrt(n), a mean centre spacing of 1.
    let box_side = (n as f64).sqrt();
    let mut positions: Vec<[f64; 2]> = (0..n)
        .map(|_| [box_side * rng.uniform(), box_side * rng.uniform()])
        .collect();
    let radius_box = box_side * (spec.fraction / (n as f64 * std::f64::consts::PI)).sqrt();
    let core = 2.0 * radius_box * (1.0 + 0.5 * spec.min_gap) * (1.0 + HARD_CORE_MARGIN);
    if core >= box_side {
        return Err(Error::invalid(format!(
            "fibre fraction {} with a gap of {} radii: the hard core of a fibre, of diameter \
             2 r (1 + g/2) = {}, would meet its own periodic copies in the cell of side {side}",
            spec.fraction,
            spec.min_gap,
            core * side / box_side
        )));
    }
    // Equal disks of relative radius 1/2: the scale sigma is the hard-core diameter,
    // grown from 0; cells at least one final diameter wide.
    let cells = ((box_side / core).floor() as usize).clamp(1, 4096);
    let params = events::GrowthParams {
        lengths: [box_side, box_side],
        boundary: events::Boundary::Periodic,
        masses: events::Masses::Unit,
        cells: [cells, cells],
        growth_rate: spec.growth_rate,
        stop_scale: core,
        stop_pressure: JAMMED_PRESSURE,
        max_events_per_disk: MAX_EVENTS_PER_FIBRE,
    };
    let mut diameter = 0.0;
    let outcome = events::grow(
        &mut positions,
        &vec![0.5; n],
        &mut diameter,
        &params,
        &mut rng,
    );
    if !outcome.reached {
        let grown = outcome.scale / (1.0 + HARD_CORE_MARGIN) / (1.0 + 0.5 * spec.min_gap);
        // Box units: one fibre per unit area.
        let reached = std::f64::consts::FRAC_PI_4 * grown * grown;
        return Err(Error::numerical(format!(
            "the random packing of {n} fibres jammed at fibre fraction {reached:.4} before \
             reaching {} (gap {} radii; reduced pressure {:.3e} after {} events): lower the \
             fraction, the gap or the growth rate, or try another seed",
            spec.fraction, spec.min_gap, outcome.pressure, outcome.events
        )));
    }
    let to_metres = side / box_side;
    let radius = side * (spec.fraction / (n as f64 * std::f64::consts::PI)).sqrt();
    let circles = positions
        .iter()
        .map(|p| Circle {
            centre: [
                crate::core::microstructure::wrap_coordinate(p[0] * to_metres, side),
                crate::core::microstructure::wrap_coordinate(p[1] * to_metres, side),
            ],
            radius,
        })
        .collect();
    let cell = PeriodicCell::with_circles(side, side, circles);
    cell.validate()?;
    Ok(RandomCell {
        cell,
        events: outcome.events,
        collisions: outcome.collisions,
        pressure: outcome.pressure,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The kind of cell a [`CellSpec`] makes: a plane kind ([`Microstructure`]) or a box
/// kind ([`BoxMicrostructure`]). Its name is the one of either (`single`, `sc`, ..).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CellKind {
    Plane(Microstructure),
    Solid(BoxMicrostructure),
}

impl Default for CellKind {
    fn default() -> Self {
        CellKind::Plane(Microstructure::Single)
    }
}

impl From<Microstructure> for CellKind {
    fn from(kind: Microstructure) -> CellKind {
        CellKind::Plane(kind)
    }
}

impl From<BoxMicrostructure> for CellKind {
    fn from(kind: BoxMicrostructure) -> CellKind {
        CellKind::Solid(kind)
    }
}

impl crate::core::choice::Choice for CellKind {
    const NAMES: &'static [(Self, &'static str)] = &[
        (CellKind::Plane(Microstructure::Single), "single"),
        (CellKind::Plane(Microstructure::SquareArray), "square-array"),
        (CellKind::Plane(Microstructure::Hexagonal), "hexagonal"),
        (CellKind::Plane(Microstructure::Random), "random"),
        (CellKind::Plane(Microstructure::File), "file"),
        (CellKind::Solid(BoxMicrostructure::Sc), "sc"),
        (CellKind::Solid(BoxMicrostructure::Bcc), "bcc"),
        (CellKind::Solid(BoxMicrostructure::Fcc), "fcc"),
        (CellKind::Solid(BoxMicrostructure::Spheres), "spheres"),
        (
            CellKind::Solid(BoxMicrostructure::ShortFibres),
            "short-fibres",
        ),
    ];
}

impl CellKind {
    /// True for the default (`single`).
    pub fn is_default(&self) -> bool {
        *self == CellKind::default()
    }

    /// Name in the JSON and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            CellKind::Plane(k) => k.name(),
            CellKind::Solid(k) => k.name(),
        }
    }
}

/// How the cell of a run or of a suite entry is made: the `[cell]` section of the
/// configuration. Lengths in m.
///
/// - `single` and `square-array`: the square of side `side` with one centred fibre, of
///   radius `fibre_radius`, or of the radius that gives `fraction` when it is set.
/// - `hexagonal`: the period `side` x sqrt(3) `side` of the hexagonal array of spacing
///   `side`, two fibres at `fraction` (or of radius `fibre_radius`).
/// - `random`: `fibres` equal fibres at `fraction` in the square of side `side`, gaps of
///   at least `min_gap` radii, seed `geometry_seed` ([`random`]).
/// - `file`: the circles or the segmented image of `file` ([`files::read`]); an image
///   needs `pixel_size` or `cell_side`, and is thresholded at `threshold`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CellSpec {
    /// The kind of cell: a plane kind or a box kind (`sc`, `bcc`, `fcc`: one cubic cell
    /// of the array, of side `side`, at volume fraction `fraction`).
    #[serde(skip_serializing_if = "CellKind::is_default")]
    pub microstructure: CellKind,
    /// Side L of the square cell, or spacing of the hexagonal array (m). Paper: 3.5 cm.
    pub side: f64,
    /// Fibre radius R_f (m) of `single`, `square-array` and `hexagonal` when `fraction`
    /// is not set. Paper: 0.25 L.
    pub fibre_radius: f64,
    /// Fibre area fraction; replaces `fibre_radius` when set, required by `random`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// Out-of-plane thickness e (m).
    pub thickness: f64,
    /// Number of fibres of a `random` cell or of a `short-fibres` box.
    pub fibres: usize,
    /// Number of spheres of a `spheres` box.
    pub spheres: usize,
    /// Aspect ratio of the fibres of a `short-fibres` box: tip-to-tip length over
    /// diameter, >= 1.
    #[serde(skip_serializing_if = "is_default_aspect")]
    pub aspect: f64,
    /// Axis distribution of the fibres of a `short-fibres` box.
    #[serde(skip_serializing_if = "fibres::FibreOrientation::is_default")]
    pub orientation: fibres::FibreOrientation,
    /// Smallest gap between two fibres of a `random` cell, in fibre radii.
    pub min_gap: f64,
    /// Seed of a `random` geometry.
    pub geometry_seed: u64,
    /// The file of a `file` cell (.csv, .json, or a segmented image).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<std::path::PathBuf>,
    /// Grey level in (0, 1] from which an image pixel is inclusion.
    pub threshold: f64,
    /// Pixel side (m) of an image.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pixel_size: Option<f64>,
    /// Width (m) of the cell of an image (instead of `pixel_size`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cell_side: Option<f64>,
    /// Extrude the plane cell along z into the 3D box of aligned fibres (`--extrude`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub extrude: bool,
    /// Period Lz (m) of an extruded cell along the fibres (default: the cell's Lx).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub extrude_length: Option<f64>,
}

/// Default aspect ratio of short fibres.
pub const DEFAULT_ASPECT: f64 = 5.0;

fn is_default_aspect(aspect: &f64) -> bool {
    *aspect == DEFAULT_ASPECT
}

impl Default for CellSpec {
    fn default() -> Self {
        CellSpec {
            microstructure: CellKind::default(),
            side: 0.035,
            fibre_radius: 0.25 * 0.035,
            fraction: None,
            thickness: 1.0,
            fibres: 30,
            spheres: 30,
            aspect: DEFAULT_ASPECT,
            orientation: fibres::FibreOrientation::default(),
            min_gap: 0.0,
            geometry_seed: 1,
            file: None,
            threshold: 0.5,
            pixel_size: None,
            cell_side: None,
            extrude: false,
            extrude_length: None,
        }
    }
}

impl CellSpec {
    /// True when the spec makes a 3D box: a box kind, an extruded plane cell, or a
    /// voxel image file.
    pub fn is_solid(&self) -> bool {
        self.extrude || matches!(self.microstructure, CellKind::Solid(_)) || self.is_volume()
    }

    /// True for a file cell whose file is a voxel image ([`volumes::is_volume`]).
    fn is_volume(&self) -> bool {
        self.microstructure == CellKind::Plane(Microstructure::File)
            && self.file.as_deref().is_some_and(volumes::is_volume)
    }

    /// Builds the cell or the box and validates it.
    pub fn build_domain(&self) -> Result<Domain> {
        if self.extrude_length.is_some() && !self.extrude {
            return Err(Error::invalid(
                "cell.extrude_length (--extrude-length) sets the length of an extruded cell; \
                 add cell.extrude = true (--extrude)",
            ));
        }
        if self.is_volume() {
            if self.extrude {
                return Err(Error::invalid(
                    "--extrude turns a plane cell into a box; a voxel image is already one",
                ));
            }
            let path = self.file.as_deref().expect("a volume has a file");
            let reading = volumes::VolumeReading {
                threshold: self.threshold,
                scale: match (self.pixel_size, self.cell_side) {
                    (Some(s), _) => Some(files::PixelScale::PixelSize(s)),
                    (None, Some(l)) => Some(files::PixelScale::CellWidth(l)),
                    (None, None) => None,
                },
            };
            let cell = Cell3d {
                microstructure: BoxMicrostructure::Voxels,
                geometry: std::sync::Arc::new(BoxGeometry::Voxels(volumes::read_volume(
                    path, &reading,
                )?)),
            };
            cell.validate()?;
            return Ok(Domain::Solid(cell));
        }
        match self.microstructure {
            CellKind::Plane(kind) if self.extrude => {
                let plane = self.build()?;
                let length = self.extrude_length.unwrap_or(plane.lx());
                require_positive("length of the extruded cell (--extrude-length)", length)?;
                let cell = Cell3d::extruded(kind, &plane.geometry, length)?;
                cell.validate()?;
                Ok(Domain::Solid(cell))
            }
            CellKind::Solid(kind) if self.extrude => Err(Error::invalid(format!(
                "--extrude turns a plane cell into a box; the {} cell is already one",
                kind.name()
            ))),
            CellKind::Plane(_) => Ok(Domain::Plane(self.build()?)),
            CellKind::Solid(BoxMicrostructure::Spheres) => {
                let fraction = self.fraction.ok_or_else(|| {
                    Error::invalid(
                        "a random sphere box needs its volume fraction (cell.fraction, --fraction)",
                    )
                })?;
                let spec = spheres::RandomSpheres {
                    fraction,
                    spheres: self.spheres,
                    min_gap: self.min_gap,
                    seed: self.geometry_seed,
                };
                let grown = spheres::random_spheres(self.side, &spec)?;
                let cell = Cell3d {
                    microstructure: BoxMicrostructure::Spheres,
                    geometry: std::sync::Arc::new(BoxGeometry::Spheres(grown.cell)),
                };
                cell.validate()?;
                Ok(Domain::Solid(cell))
            }
            CellKind::Solid(BoxMicrostructure::ShortFibres) => {
                let fraction = self.fraction.ok_or_else(|| {
                    Error::invalid(
                        "a short-fibre box needs its volume fraction (cell.fraction, --fraction)",
                    )
                })?;
                let spec = fibres::RandomShortFibres {
                    fraction,
                    fibres: self.fibres,
                    aspect: self.aspect,
                    orientation: self.orientation,
                    min_gap: self.min_gap,
                    seed: self.geometry_seed,
                };
                let made = fibres::random_short_fibres(self.side, &spec)?;
                let cell = Cell3d {
                    microstructure: BoxMicrostructure::ShortFibres,
                    geometry: std::sync::Arc::new(BoxGeometry::Fibres(made.cell)),
                };
                cell.validate()?;
                Ok(Domain::Solid(cell))
            }
            CellKind::Solid(kind) => {
                require_positive("cell side", self.side)?;
                let lattice = kind.lattice().ok_or_else(|| {
                    Error::invalid(format!(
                        "an {} box is made from a plane cell: give its plane kind with \
                         cell.extrude = true (--microstructure single|square-array|hexagonal|\
                         random|FILE --extrude)",
                        kind.name()
                    ))
                })?;
                let fraction = self.fraction.ok_or_else(|| {
                    Error::invalid(format!(
                        "a {} sphere array needs its volume fraction (cell.fraction, --fraction)",
                        kind.name()
                    ))
                })?;
                let cell = Cell3d::cubic_array(lattice, self.side, fraction)?;
                cell.validate()?;
                Ok(Domain::Solid(cell))
            }
        }
    }

    /// Builds the plane cell (generating or reading its geometry) and validates it; a
    /// box kind is refused (see [`CellSpec::build_domain`]).
    pub fn build(&self) -> Result<Cell> {
        require_positive("cell side", self.side)?;
        if self.is_volume() {
            return Err(Error::invalid(format!(
                "the voxel image {} is a 3D box, and this command or method takes a plane \
                 cell (3D: `thermal` and `elastic` with {})",
                self.file
                    .as_deref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
                crate::core::case::SOLID_METHODS
            )));
        }
        let kind = match self.microstructure {
            CellKind::Plane(kind) => kind,
            CellKind::Solid(kind) => {
                return Err(Error::invalid(format!(
                    "the {} cell is a 3D box, and this command or method takes a plane cell \
                     (3D: `thermal` and `elastic` with {})",
                    kind.name(),
                    crate::core::case::SOLID_METHODS
                )))
            }
        };
        let geometry = match kind {
            Microstructure::Single | Microstructure::SquareArray => match self.fraction {
                Some(f) => square_array(self.side, f)?,
                None => {
                    require_positive("fibre radius", self.fibre_radius)?;
                    if self.fibre_radius >= 0.5 * self.side {
                        return Err(Error::invalid(format!(
                            "fibre radius {} must be < L/2 = {} (a fibre inside the cell)",
                            self.fibre_radius,
                            0.5 * self.side
                        )));
                    }
                    PeriodicCell::square_array(self.side, self.fibre_radius)
                }
            },
            Microstructure::Hexagonal => {
                require_positive("fibre radius", self.fibre_radius)?;
                // Two fibres of radius R in the period L x sqrt(3) L.
                let (l, r) = (self.side, self.fibre_radius);
                let from_radius = 2.0 * std::f64::consts::PI * r * r / (3f64.sqrt() * l * l);
                hexagonal(l, self.fraction.unwrap_or(from_radius))?
            }
            Microstructure::Random => {
                let fraction = self.fraction.ok_or_else(|| {
                    Error::invalid(
                        "a random cell needs its fibre fraction (cell.fraction, --fraction)",
                    )
                })?;
                random(
                    self.side,
                    &RandomFibres::new(fraction, self.fibres, self.min_gap, self.geometry_seed),
                )?
                .cell
            }
            Microstructure::File => {
                let path = self.file.as_ref().ok_or_else(|| {
                    Error::invalid("a file cell needs its file (cell.file, --microstructure FILE)")
                })?;
                let scale = match (self.pixel_size, self.cell_side) {
                    (Some(s), _) => Some(files::PixelScale::PixelSize(s)),
                    (None, Some(l)) => Some(files::PixelScale::CellWidth(l)),
                    (None, None) => None,
                };
                let reading = scale.map(|scale| files::ImageReading {
                    threshold: self.threshold,
                    scale,
                });
                files::read(path, reading.as_ref())?
            }
        };
        let cell = Cell::new(kind, geometry, self.thickness);
        cell.validate()?;
        Ok(cell)
    }
}
