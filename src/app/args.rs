//! Command-line overrides of each stage's config section (the `--resolution`,
//! `--particles`, `--interface` ... options), written into the aggregate [`Config`].

use crate::app::config::Config;
use crate::core::choice::Choice;
use crate::stages::dem::elastic::{ElasticSolver, MicroParameter};
use crate::stages::dem::thermal::{BoundaryRule, InterfaceRule, StabilityEstimate, ThermalSolver};
use crate::stages::fem::mesh::{Diagonal, MeshKind};
use crate::stages::fem::ordering::FillOrdering;
use crate::stages::fem::ElementKind;
use crate::stages::fft::{Discretization, PixelRule, Scheme, Stopping};
use crate::stages::microstructure::fibres::FibreOrientation;
use crate::stages::packing::PackingBoundary;
use clap::builder::TypedValueParser as _;

/// The argument parser of a [`Choice`] setting: its names are the possible values.
pub fn choice<T: Choice + Clone>() -> impl clap::builder::TypedValueParser<Value = T> {
    clap::builder::PossibleValuesParser::new(T::NAMES.iter().map(|(_, name)| *name)).map(
        |name: String| {
            // The parser above admits only the listed names.
            T::from_choice_name(&name).unwrap_or(T::NAMES[0].0)
        },
    )
}

/// Command-line overrides of [`crate::stages::packing::PackingConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PackingArgs {
    /// Particles of the DEM packing.
    #[arg(long)]
    pub particles: Option<usize>,
    /// Packing seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Packing seeds: run every case once per seed and report the mean, the standard
    /// deviation and the 95 % interval (`1-4`, `1,3,5` or both: `1-3,7`).
    #[arg(long, value_parser = parse_seeds, default_value = "")]
    pub seeds: Seeds,
    /// Coefficient of variation of the packing's particle radii.
    #[arg(long, allow_negative_numbers = true)]
    pub cv: Option<f64>,
}

/// A list of packing seeds.
pub type Seeds = Vec<u64>;

/// Parses `1-4`, `1,3,5` or `1-3,7` into seeds (in the given order, no repeats); the
/// empty string is no seeds.
fn parse_seeds(text: &str) -> std::result::Result<Seeds, String> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let number = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("seed '{t}' is not a non-negative integer"))
        };
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (number(a)?, number(b)?),
            None => (number(part)?, number(part)?),
        };
        if a > b {
            return Err(format!("seed range {part} runs backwards"));
        }
        if b - a >= 10_000 {
            return Err(format!("seed range {part} has more than 10000 seeds"));
        }
        for s in a..=b {
            if seeds.contains(&s) {
                return Err(format!("seed {s} is given twice"));
            }
            seeds.push(s);
        }
    }
    Ok(seeds)
}

impl PackingArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.particles {
            config.packing.particles = v;
        }
        if let Some(v) = self.seed {
            config.packing.seed = v;
        }
        if let Some(v) = self.cv {
            config.packing.cv = v;
        }
    }
}

/// Command-line overrides of [`crate::stages::fft::FftConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FftArgs {
    /// FFT grid N (N pixels or voxels along x, the other axes following the periods);
    /// sets the plane grid and the box grid.
    #[arg(long)]
    pub resolution: Option<usize>,
    /// FFT pixel (voxel) rule: `centre` (a pixel takes the phase of its centre, the
    /// paper's) or `composite` (pixels cut by a fibre mix both phases); plane and box.
    #[arg(long, value_parser = choice::<PixelRule>())]
    pub pixels: Option<PixelRule>,
    /// FFT iterative scheme (plane and box).
    #[arg(long, value_parser = choice::<Scheme>())]
    pub scheme: Option<Scheme>,
    /// FFT gradient operator (rotated and staggered: with --scheme cg; they take
    /// contrast 0 and inf).
    #[arg(long, value_parser = choice::<Discretization>())]
    pub discretization: Option<Discretization>,
    /// FFT relative tolerance on the equilibrium error.
    #[arg(long)]
    pub tol: Option<f64>,
    /// FFT stopping rule: what --tol bounds (energy: the effective value, CG only).
    #[arg(long, value_parser = choice::<Stopping>())]
    pub stopping: Option<Stopping>,
}

impl FftArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        let c = &mut config.fft;
        if let Some(v) = self.resolution {
            c.resolution = v;
            c.box_grid.resolution = v;
        }
        if let Some(v) = self.pixels {
            c.pixels = v;
            c.box_grid.voxels = v;
        }
        if let Some(v) = self.scheme {
            c.scheme = v;
            c.box_grid.scheme = v;
        }
        if let Some(v) = self.discretization {
            c.discretization = v;
        }
        if let Some(v) = self.tol {
            c.tolerance = v;
        }
        if let Some(v) = self.stopping {
            c.stopping = v;
        }
    }
}

/// Command-line overrides of [`crate::stages::fem::FemConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FemArgs {
    /// FE structured or fitted mesh: n elements along x (2 n^2 triangles on a square
    /// cell). The conforming mesh is sized by --mesh-size.
    #[arg(long)]
    pub mesh_n: Option<usize>,
    /// FE mesh: `structured` (the paper's squares), `fitted` (nodes next to a fibre moved
    /// onto it) or `conforming` (every fibre a chain of mesh edges).
    #[arg(long, value_parser = choice::<MeshKind>())]
    pub mesh: Option<MeshKind>,
    /// FE mesh diagonal split.
    #[arg(long, value_parser = choice::<Diagonal>())]
    pub mesh_diagonal: Option<Diagonal>,
    /// FE contrasts factorized at the same time in a sweep.
    #[arg(long)]
    pub fem_concurrent: Option<usize>,
    /// FE fill-reducing ordering of the Cholesky factorization.
    #[arg(long, value_parser = choice::<FillOrdering>())]
    pub fem_ordering: Option<FillOrdering>,
    /// FE element: `p1` (linear, the paper's) or `p2` (quadratic, curved along the fibres
    /// on the conforming mesh).
    #[arg(long, value_parser = choice::<ElementKind>())]
    pub element: Option<ElementKind>,
    /// FE target element size relative to the cell side min(Lx, Ly); a structured or fitted
    /// mesh then takes n = ceil(Lx / h). Default: the conforming mesh's own reference size
    /// (0.005 with P1, 0.0125 with P2), --mesh-n on the others.
    #[arg(long)]
    pub mesh_size: Option<f64>,
    /// FE: also solve at half the element size and report the change and the Richardson
    /// estimate of the error (`error_estimate` in the JSON line). FFT: also solve at N/2
    /// and N/4 and report the observed order, the Richardson estimate and whether the
    /// answer is converged (`error_estimate`, `observed_order`, `converged`).
    #[arg(long)]
    pub refine_check: bool,
}

impl FemArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        if let Some(v) = self.mesh_n {
            config.fem.mesh_n = v;
        }
        if let Some(v) = self.mesh {
            config.fem.mesh = v;
        }
        if let Some(v) = self.mesh_diagonal {
            config.fem.diagonal = v;
        }
        if let Some(v) = self.fem_concurrent {
            config.fem.concurrent_solves = v;
        }
        if let Some(v) = self.fem_ordering {
            config.fem.ordering = v;
        }
        if let Some(v) = self.element {
            config.fem.element = v;
        }
        if let Some(v) = self.mesh_size {
            config.fem.mesh_size = Some(v);
        }
        if self.refine_check {
            config.fem.refine_check = true;
            config.fft.refine_check = true;
        }
    }
}

/// Command-line overrides of [`crate::stages::dem::thermal::DemThermalConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DemThermalArgs {
    /// DEM thermal solver.
    #[arg(long, value_parser = choice::<ThermalSolver>())]
    pub solver: Option<ThermalSolver>,
    /// DEM rule for bonds across the fibre boundary.
    #[arg(long, value_parser = choice::<InterfaceRule>())]
    pub interface: Option<InterfaceRule>,
    /// DEM thermal boundary: the plate between walls with the imposed temperatures
    /// through the wall faces or on the boundary particles, or `periodic` (a periodic
    /// packing of the cell and the full conductivity tensor).
    #[arg(long, value_parser = choice::<ThermalBoundary>())]
    pub boundary: Option<ThermalBoundary>,
    /// DEM explicit scheme: stability estimate.
    #[arg(long, value_parser = choice::<StabilityEstimate>())]
    pub stability: Option<StabilityEstimate>,
    /// DEM explicit scheme: dt = factor * 2 / lambda_max, factor in (0, 1].
    #[arg(long)]
    pub dt_safety: Option<f64>,
    /// DEM explicit scheme: forced time step (s), rejected above the stability limit.
    #[arg(long)]
    pub time_step: Option<f64>,
    /// DEM explicit scheme: stationary tolerance (relative to Delta T).
    #[arg(long)]
    pub stationary_tol: Option<f64>,
}

impl DemThermalArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        let c = &mut config.dem_thermal;
        if let Some(v) = self.solver {
            c.solver = v;
        }
        if let Some(v) = self.interface {
            c.interface = v;
        }
        match self.boundary {
            Some(ThermalBoundary::Walls(rule)) => {
                c.boundary = rule;
                config.packing.boundary = PackingBoundary::Walls;
            }
            Some(ThermalBoundary::Periodic) => config.packing.boundary = PackingBoundary::Periodic,
            None => {}
        }
        let c = &mut config.dem_thermal;
        if let Some(v) = self.stability {
            c.stability = v;
        }
        if let Some(v) = self.dt_safety {
            c.safety_factor = v;
        }
        if let Some(v) = self.time_step {
            c.time_step = Some(v);
        }
        if let Some(v) = self.stationary_tol {
            c.stationary_tolerance = v;
        }
    }
}

/// The DEM thermal `--boundary`: a wall rule of the plate, or the periodic cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThermalBoundary {
    Walls(BoundaryRule),
    Periodic,
}

impl Choice for ThermalBoundary {
    const NAMES: &'static [(Self, &'static str)] = &[
        (
            ThermalBoundary::Walls(BoundaryRule::WallFaces),
            "wall-faces",
        ),
        (ThermalBoundary::Walls(BoundaryRule::Particles), "particles"),
        (ThermalBoundary::Periodic, "periodic"),
    ];
}

/// Command-line overrides of [`crate::stages::dem::elastic::DemElasticConfig`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct DemElasticArgs {
    /// DEM elastic solver.
    #[arg(long, value_parser = choice::<ElasticSolver>())]
    pub solver: Option<ElasticSolver>,
    /// Beam radius r_mu in (0, 1], or `calibrate`.
    #[arg(long, value_parser = MicroParameter::parse)]
    pub r_mu: Option<MicroParameter>,
    /// Matrix beam modulus E_mu in Pa, or `calibrate`.
    #[arg(long, value_parser = MicroParameter::parse)]
    pub e_mu: Option<MicroParameter>,
    /// Rule for bonds between phases.
    #[arg(long, value_parser = choice::<InterfaceRule>())]
    pub interface: Option<InterfaceRule>,
    /// Height of the beam sections: `radii` (h = r_mu (R_i + R_j) / 2, the paper's) or
    /// `face` (h = r_mu times the shared Voronoi face length).
    #[arg(long, value_parser = choice::<crate::stages::dem::elastic::SectionRule>())]
    pub section: Option<crate::stages::dem::elastic::SectionRule>,
    /// Imposed strain delta / L.
    #[arg(long)]
    pub strain: Option<f64>,
    /// Damping ratio of the explicit solver.
    #[arg(long)]
    pub damping: Option<f64>,
    /// Equilibrium tolerance of the explicit solver (residual / reaction force).
    #[arg(long)]
    pub explicit_tolerance: Option<f64>,
    /// Write a VTK file per solved case into this folder.
    #[arg(long)]
    pub vtk_dir: Option<String>,
    /// DEM boundary: the plate between `walls`, or the `periodic` cell (a periodic
    /// packing and the full stiffness tensor).
    #[arg(long, value_parser = choice::<PackingBoundary>())]
    pub boundary: Option<PackingBoundary>,
}

impl DemElasticArgs {
    /// Writes the given options into `config`.
    pub fn apply(&self, config: &mut Config) {
        let c = &mut config.dem_elastic;
        if let Some(v) = self.solver {
            c.solver = v;
        }
        if let Some(v) = self.r_mu {
            c.r_mu = v;
        }
        if let Some(v) = self.e_mu {
            c.e_mu = v;
        }
        if let Some(v) = self.interface {
            c.interface = v;
        }
        if let Some(v) = self.section {
            c.section = v;
        }
        if let Some(v) = self.strain {
            c.strain = v;
        }
        if let Some(v) = self.damping {
            c.damping_ratio = v;
        }
        if let Some(v) = self.explicit_tolerance {
            c.explicit_tolerance = v;
        }
        if let Some(v) = &self.vtk_dir {
            c.vtk_dir = Some(v.clone());
        }
        if let Some(v) = self.boundary {
            config.packing.boundary = v;
        }
    }
}

/// Command-line overrides of the cell ([`crate::stages::microstructure::CellSpec`]).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CellArgs {
    /// The cell: `single` (the paper's), `square-array`, `hexagonal`, `random`, or a
    /// file: .csv or .json (the cell size and circles), or a segmented image (.png,
    /// .pgm and other grey-level formats); or the 3D box of a sphere array, `sc`, `bcc`
    /// or `fcc` (one cubic cell of side --side, at volume fraction --fraction), or
    /// `spheres` (--spheres equal spheres at random in the cube of side --side), or
    /// `short-fibres` (--fibres spherocylinders of --aspect by random sequential
    /// addition, --orientation aligned|planar|random).
    #[arg(long, value_name = "NAME|FILE")]
    pub microstructure: Option<String>,
    /// Fibre area fraction f (sets the radius of the arrays; required by `random`), or
    /// the sphere volume fraction of a box.
    #[arg(long, conflicts_with = "radius", allow_negative_numbers = true)]
    pub fraction: Option<f64>,
    /// Fibre radius (m) of `single`, `square-array` and `hexagonal`.
    #[arg(long, allow_negative_numbers = true)]
    pub radius: Option<f64>,
    /// Side L (m) of the square cell (`single`, `square-array`, `random`), or the spacing of
    /// the hexagonal array.
    #[arg(long, allow_negative_numbers = true)]
    pub side: Option<f64>,
    /// Number of fibres of a `random` cell or of a `short-fibres` box.
    #[arg(long)]
    pub fibres: Option<usize>,
    /// Aspect ratio of short fibres: tip-to-tip length over diameter, >= 1 (default 5).
    #[arg(long, allow_negative_numbers = true)]
    pub aspect: Option<f64>,
    /// Axes of short fibres: along z (`aligned`), uniform in the x-y plane (`planar`)
    /// or uniform on the sphere (`random`, the default).
    #[arg(long, value_parser = choice::<FibreOrientation>())]
    pub orientation: Option<FibreOrientation>,
    /// Number of spheres of a `spheres` box.
    #[arg(long)]
    pub spheres: Option<usize>,
    /// Smallest gap between two fibres of a `random` cell (or two spheres of a
    /// `spheres` box), in radii.
    #[arg(long, allow_negative_numbers = true)]
    pub min_gap: Option<f64>,
    /// Seed of a `random`, `spheres` or `short-fibres` geometry.
    #[arg(long)]
    pub geometry_seed: Option<u64>,
    /// Grey level in (0, 1] from which an image pixel is inclusion.
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Pixel side (m) of an image.
    #[arg(long, conflicts_with = "cell_side")]
    pub pixel_size: Option<f64>,
    /// Width of the cell (m) of an image (instead of --pixel-size).
    #[arg(long)]
    pub cell_side: Option<f64>,
    /// Extrude the plane cell (any 2D kind or file) along z into the 3D box of aligned
    /// fibres; solved by the 3D methods.
    #[arg(long)]
    pub extrude: bool,
    /// Period Lz (m) of the extruded box along the fibres (default: the cell's Lx).
    #[arg(long, requires = "extrude", allow_negative_numbers = true)]
    pub extrude_length: Option<f64>,
}

impl CellArgs {
    /// Writes the given options into `config`: a name sets the kind of cell, anything
    /// else is read as a file; `--fraction` replaces the radius, `--radius` the fraction.
    pub fn apply(&self, config: &mut Config) {
        use crate::core::choice::Choice;
        use crate::core::microstructure::Microstructure;
        use crate::stages::microstructure::CellKind;
        let cell = &mut config.cell;
        if let Some(source) = &self.microstructure {
            match CellKind::from_choice_name(source) {
                Some(CellKind::Plane(Microstructure::File)) | None => {
                    cell.microstructure = Microstructure::File.into();
                    cell.file = Some(source.into());
                }
                Some(kind) => cell.microstructure = kind,
            }
        }
        if let Some(f) = self.fraction {
            cell.fraction = Some(f);
        }
        if let Some(r) = self.radius {
            cell.fibre_radius = r;
            cell.fraction = None;
        }
        let set = |target: &mut f64, value: Option<f64>| {
            if let Some(v) = value {
                *target = v;
            }
        };
        set(&mut cell.side, self.side);
        set(&mut cell.min_gap, self.min_gap);
        set(&mut cell.aspect, self.aspect);
        if let Some(o) = self.orientation {
            cell.orientation = o;
        }
        set(&mut cell.threshold, self.threshold);
        if let Some(n) = self.fibres {
            cell.fibres = n;
        }
        if let Some(n) = self.spheres {
            cell.spheres = n;
        }
        if let Some(s) = self.geometry_seed {
            cell.geometry_seed = s;
        }
        if self.pixel_size.is_some() {
            cell.pixel_size = self.pixel_size;
            cell.cell_side = None;
        }
        if self.cell_side.is_some() {
            cell.cell_side = self.cell_side;
            cell.pixel_size = None;
        }
        if self.extrude {
            cell.extrude = true;
        }
        if self.extrude_length.is_some() {
            cell.extrude_length = self.extrude_length;
        }
    }
}
