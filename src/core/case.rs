//! Core types shared by every method: the cell, the phases, the case, the effective result.
//!
//! Units are SI throughout: lengths in m, conductivity in W/(m K), density in kg/m^3,
//! specific heat in J/(kg K), moduli in Pa. Strains in Voigt form use the engineering
//! shear strain gamma_xy = 2 eps_xy, so the plane-stress stiffness is
//! `[sxx, syy, sxy] = C [exx, eyy, gxy]`.

use serde::{Deserialize, Serialize};

use crate::core::error::{require_positive, Error, Result};

use crate::core::box_cell::Cell3d;
pub use crate::core::microstructure::Microstructure;
use crate::core::microstructure::{Circle, PeriodicCell};

/// The periodic cell of a case: its geometry (the rectangle [0, Lx] x [0, Ly] and its
/// inclusions), what kind of cell it is, and the out-of-plane thickness.
///
/// The geometry is shared (`Arc`): the cases of a sweep differ only by contrast and
/// problem, and an image cell may hold millions of pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cell {
    /// The kind of cell (default `single`, left out of the JSON when default).
    #[serde(default, skip_serializing_if = "Microstructure::is_default")]
    pub microstructure: Microstructure,
    /// The periodic geometry.
    pub geometry: std::sync::Arc<PeriodicCell>,
    /// Out-of-plane thickness e (m); results are per this thickness.
    pub thickness: f64,
}

impl Cell {
    /// A cell of kind `microstructure` with geometry `geometry`.
    pub fn new(microstructure: Microstructure, geometry: PeriodicCell, thickness: f64) -> Cell {
        Cell {
            microstructure,
            geometry: std::sync::Arc::new(geometry),
            thickness,
        }
    }

    /// The paper's cell: the square of side `side` (m) with one fibre of radius
    /// `fibre_radius` (m) at its centre.
    pub fn single(side: f64, fibre_radius: f64, thickness: f64) -> Cell {
        Cell::new(
            Microstructure::Single,
            PeriodicCell::square_array(side, fibre_radius),
            thickness,
        )
    }

    /// Checks the geometry ([`PeriodicCell::validate`]) and e > 0.
    pub fn validate(&self) -> Result<()> {
        require_positive("thickness e", self.thickness)?;
        self.geometry.validate()
    }

    /// Inclusion area fraction f.
    pub fn fraction(&self) -> f64 {
        self.geometry.fraction()
    }

    /// Period Lx along x (m).
    pub fn lx(&self) -> f64 {
        self.geometry.lx
    }

    /// Period Ly along y (m).
    pub fn ly(&self) -> f64 {
        self.geometry.ly
    }

    /// True for a square cell of kind `single` or `square-array`: one period of the
    /// square array, whose exact (Rayleigh) solution is known.
    pub fn is_square_array(&self) -> bool {
        matches!(
            self.microstructure,
            Microstructure::Single | Microstructure::SquareArray
        ) && self.is_square()
    }

    /// True for a square cell (Lx = Ly to 1e-12 relative).
    pub fn is_square(&self) -> bool {
        (self.lx() - self.ly()).abs() <= 1e-12 * self.lx().max(self.ly())
    }

    /// The side L of a square cell (m); an error naming `method` for a rectangle.
    pub fn square_side(&self, method: &str) -> Result<f64> {
        if self.is_square() {
            Ok(self.lx())
        } else {
            Err(Error::invalid(format!(
                "method `{method}` models a square plate, and this {} cell is {} x {} m \
                 (use a periodic method, e.g. `fft`, for a rectangular cell)",
                self.microstructure.name(),
                self.lx(),
                self.ly()
            )))
        }
    }

    /// The one circle of a cell that holds exactly one; None otherwise.
    pub fn single_fibre(&self) -> Option<Circle> {
        match self.geometry.circles() {
            Some([c]) => Some(*c),
            _ => None,
        }
    }

    /// True when point (x, y) (m) lies in the inclusion phase (periodic wrap).
    pub fn inclusion_at(&self, x: f64, y: f64) -> bool {
        self.geometry.inclusion_at(x, y)
    }

    /// The cell mirrored across the diagonal x = y ([`PeriodicCell::transposed`]), of the
    /// same kind.
    pub fn transposed(&self) -> Cell {
        Cell::new(
            self.microstructure,
            self.geometry.transposed(),
            self.thickness,
        )
    }

    /// True for the paper's centred fibre: a cell of kind `single` or `square-array` that
    /// is square and holds one circle centred at (L/2, L/2) (to 1e-12 L). Its mirrors
    /// (x -> L - x, y -> L - y, x <-> y) make the test along x the test along y, and map
    /// every pixel grid and structured mesh of it onto itself.
    pub fn is_centred_fibre(&self) -> bool {
        if !self.is_square_array() {
            return false;
        }
        let side = self.lx();
        self.single_fibre().is_some_and(|c| {
            c.centre
                .iter()
                .all(|&x| (x - 0.5 * side).abs() <= 1e-12 * side)
        })
    }

    /// Radius giving area fraction `f` for one fibre in a square of side `side`.
    pub fn radius_for_fraction(side: f64, f: f64) -> f64 {
        side * (f / std::f64::consts::PI).sqrt()
    }
}

/// An isotropic phase: thermal and elastic properties (plane stress).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Thermal conductivity lambda (W/(m K)).
    pub conductivity: f64,
    /// Density rho_c (kg/m^3).
    pub density: f64,
    /// Specific heat c_p (J/(kg K)).
    pub specific_heat: f64,
    /// Young modulus E (Pa).
    pub young: f64,
    /// Poisson ratio nu, in (-1, 0.5].
    pub poisson: f64,
}

impl Material {
    /// Checks positivity of every property and -1 < nu < 0.5.
    pub fn validate(&self, name: &str) -> Result<()> {
        require_positive(&format!("{name} conductivity"), self.conductivity)?;
        require_positive(&format!("{name} density"), self.density)?;
        require_positive(&format!("{name} specific heat"), self.specific_heat)?;
        require_positive(&format!("{name} Young modulus"), self.young)?;
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(Error::invalid(format!(
                "{name} Poisson ratio must lie in (-1, 0.5), got {}",
                self.poisson
            )));
        }
        Ok(())
    }

    /// Thermal diffusivity lambda / (rho c_p) (m^2/s).
    pub fn diffusivity(&self) -> f64 {
        self.conductivity / (self.density * self.specific_heat)
    }

    /// 2D plane-stress bulk modulus K = E / (2 (1 - nu)) (Pa).
    pub fn bulk_2d(&self) -> f64 {
        self.young / (2.0 * (1.0 - self.poisson))
    }

    /// Shear modulus G = E / (2 (1 + nu)) (Pa).
    pub fn shear(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }

    /// Plane-stress stiffness in Voigt form (engineering shear strain), row-major.
    pub fn plane_stress_stiffness(&self) -> [[f64; 3]; 3] {
        let (e, nu) = (self.young, self.poisson);
        let a = e / (1.0 - nu * nu);
        [
            [a, a * nu, 0.0],
            [a * nu, a, 0.0],
            [0.0, 0.0, e / (2.0 * (1.0 + nu))],
        ]
    }
}

/// Top-edge condition of the tensile test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TopEdge {
    /// The top stays straight: one common u_y with zero resultant (periodic uniaxial stress).
    Plane,
    /// Traction-free top edge.
    Free,
}

impl crate::core::choice::Choice for TopEdge {
    const NAMES: &'static [(Self, &'static str)] =
        &[(TopEdge::Plane, "plane"), (TopEdge::Free, "free")];
}

/// The boundary value problem a method is asked to solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum Problem {
    /// Steady conduction, Delta T between y = 0 and y = L: the effective conductivity.
    Thermal,
    /// Tensile test along x (paper Fig. 5a): apparent Young modulus and Poisson ratio.
    Tension { top: TopEdge },
    /// Anti-symmetric shear test (paper Fig. 5b): shear modulus.
    Shear,
}

impl Problem {
    /// The properties this problem yields, in table order.
    pub fn properties(&self) -> &'static [Property] {
        match self {
            Problem::Thermal => &[Property::Conductivity],
            Problem::Tension { .. } => &[Property::Young, Property::Poisson],
            Problem::Shear => &[Property::Shear],
        }
    }

    /// Short name used in file names and json: `thermal`, `tension-plane`, `tension-free`, `shear`.
    pub fn name(&self) -> &'static str {
        match self {
            Problem::Thermal => "thermal",
            Problem::Tension {
                top: TopEdge::Plane,
            } => "tension-plane",
            Problem::Tension { top: TopEdge::Free } => "tension-free",
            Problem::Shear => "shear",
        }
    }

    /// Parses [`Problem::name`].
    pub fn from_name(name: &str) -> Result<Problem> {
        Ok(match name {
            "thermal" => Problem::Thermal,
            "tension-plane" | "tension" => Problem::Tension {
                top: TopEdge::Plane,
            },
            "tension-free" => Problem::Tension { top: TopEdge::Free },
            "shear" => Problem::Shear,
            other => return Err(Error::invalid(format!("unknown problem '{other}'"))),
        })
    }

    /// True for the elastic problems.
    pub fn is_elastic(&self) -> bool {
        !matches!(self, Problem::Thermal)
    }
}

/// An effective property, normalized by the matrix value (the Poisson ratio as is).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Property {
    /// lambda* / lambda_m.
    Conductivity,
    /// E* / E_m.
    Young,
    /// G* / G_m.
    Shear,
    /// nu* (not normalized).
    Poisson,
}

impl Property {
    /// All properties, in table order.
    pub const ALL: [Property; 4] = [
        Property::Conductivity,
        Property::Young,
        Property::Shear,
        Property::Poisson,
    ];

    /// The json / file name: `conductivity`, `young`, `shear`, `poisson`.
    pub fn name(&self) -> &'static str {
        match self {
            Property::Conductivity => "conductivity",
            Property::Young => "young",
            Property::Shear => "shear",
            Property::Poisson => "poisson",
        }
    }

    /// Parses [`Property::name`].
    pub fn from_name(name: &str) -> Result<Property> {
        Property::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| Error::invalid(format!("unknown property '{name}'")))
    }

    /// Axis label for plots.
    pub fn label(&self) -> &'static str {
        match self {
            Property::Conductivity => "normalized conductivity lambda*/lambda_m",
            Property::Young => "normalized Young modulus E*/E_m",
            Property::Shear => "normalized shear modulus G*/G_m",
            Property::Poisson => "Poisson ratio nu*",
        }
    }
}

/// Where a case lives: a plane cell (2D, the cross-section of aligned fibres, per unit
/// thickness) or a box (3D). Its JSON is the `cell` or the `box` key of the case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Domain {
    /// A periodic rectangle [0, Lx] x [0, Ly].
    #[serde(rename = "cell")]
    Plane(Cell),
    /// A periodic box [0, Lx] x [0, Ly] x [0, Lz].
    #[serde(rename = "box")]
    Solid(Cell3d),
}

impl From<Cell> for Domain {
    fn from(cell: Cell) -> Domain {
        Domain::Plane(cell)
    }
}

impl From<Cell3d> for Domain {
    fn from(cell: Cell3d) -> Domain {
        Domain::Solid(cell)
    }
}

impl From<&Cell> for Domain {
    fn from(cell: &Cell) -> Domain {
        Domain::Plane(cell.clone())
    }
}

impl From<&Domain> for Domain {
    fn from(domain: &Domain) -> Domain {
        domain.clone()
    }
}

impl Domain {
    /// The space dimension: 2 or 3.
    pub fn dim(&self) -> usize {
        match self {
            Domain::Plane(_) => 2,
            Domain::Solid(_) => 3,
        }
    }

    /// The kind of cell, as named on the command line (`single`, `sc`, ..).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Domain::Plane(c) => c.microstructure.name(),
            Domain::Solid(c) => c.microstructure.name(),
        }
    }

    /// Inclusion area (2D) or volume (3D) fraction f.
    pub fn fraction(&self) -> f64 {
        match self {
            Domain::Plane(c) => c.fraction(),
            Domain::Solid(c) => c.fraction(),
        }
    }

    /// Checks the geometry.
    pub fn validate(&self) -> Result<()> {
        match self {
            Domain::Plane(c) => c.validate(),
            Domain::Solid(c) => c.validate(),
        }
    }

    /// The plane cell; an error for a box, for the methods that model the plane only.
    pub fn plane(&self) -> Result<&Cell> {
        match self {
            Domain::Plane(c) => Ok(c),
            Domain::Solid(c) => Err(Error::invalid(format!(
                "this method models 2D cells only, and the case is the 3D {} box \
                 (methods that take a box: {})",
                c.microstructure.name(),
                SOLID_METHODS
            ))),
        }
    }
}

/// The methods that answer a 3D case, for the messages that refuse one.
pub const SOLID_METHODS: &str =
    "fft, fem-voxel, multipole, hashin, mori-tanaka, hs-lower, hs-upper";

/// One question asked of a method: a cell, two phases, a contrast and a problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// The cell (2D) or the box (3D).
    #[serde(flatten)]
    pub domain: Domain,
    pub matrix: Material,
    /// The fibre's material: the matrix's with the contrasted property scaled.
    pub inclusion: Material,
    /// c = lambda_i / lambda_m (thermal) or E_i / E_m (elastic), in [0, inf].
    #[serde(with = "crate::core::results::contrast_serde")]
    pub contrast: f64,
    pub problem: Problem,
}

impl Case {
    /// The same case on the transposed cell ([`Cell::transposed`]): its tests along y
    /// are this case's tests along x.
    pub fn transposed(&self) -> Result<Case> {
        Ok(Case {
            domain: Domain::Plane(self.plane()?.transposed()),
            ..self.clone()
        })
    }

    /// The plane cell of a 2D case ([`Domain::plane`]): an error for a box.
    pub fn plane(&self) -> Result<&Cell> {
        self.domain.plane()
    }

    /// The space dimension of the case: 2 or 3.
    pub fn dim(&self) -> usize {
        self.domain.dim()
    }

    /// The single-inclusion case: the inclusion has the matrix's properties with the
    /// conductivity (thermal) or the Young modulus (elastic) multiplied by `contrast`;
    /// the inclusion's Poisson ratio is `inclusion_poisson`.
    pub fn single_inclusion(
        domain: impl Into<Domain>,
        matrix: Material,
        inclusion_poisson: f64,
        contrast: f64,
        problem: Problem,
    ) -> Result<Case> {
        let mut inclusion = matrix;
        inclusion.poisson = inclusion_poisson;
        match problem {
            Problem::Thermal => inclusion.conductivity *= contrast,
            _ => inclusion.young *= contrast,
        }
        let case = Case {
            domain: domain.into(),
            matrix,
            inclusion,
            contrast,
            problem,
        };
        case.validate_general()?;
        Ok(case)
    }

    /// Validates the case for a method that takes only a finite positive contrast:
    /// [`Case::validate_general`], and 0 < c < inf. The limits are refused with a message
    /// that names what does take them: [`Case::validate_finite`] with a generic remedy.
    pub fn validate(&self) -> Result<()> {
        self.validate_finite(
            "contrast 0 and inf are taken by the analytical models, `rayleigh`, `fem`, `dem` \
             and `fft --discretization rotated|staggered --scheme cg`",
        )
    }

    /// [`Case::validate`] with the remedy `remedy` (which method or setting takes the
    /// limit) in the message that refuses contrast 0 or inf.
    pub fn validate_finite(&self, remedy: &str) -> Result<()> {
        self.validate_general()?;
        if self.is_limit() {
            return Err(Error::invalid(format!(
                "contrast {} ({}): this method needs a finite contrast > 0; {remedy}",
                self.contrast,
                self.limit_name()
            )));
        }
        require_positive("contrast", self.contrast)
    }

    /// True for contrast 0 or inf.
    pub fn is_limit(&self) -> bool {
        self.contrast == 0.0 || self.contrast == f64::INFINITY
    }

    /// What the contrast's limit models: pores or insulating fibres at c = 0, rigid or
    /// perfectly conducting fibres at c = inf (an empty string for a finite contrast).
    pub fn limit_name(&self) -> &'static str {
        match (
            self.contrast == 0.0,
            self.contrast == f64::INFINITY,
            self.problem,
        ) {
            (true, _, Problem::Thermal) => "insulating fibres",
            (true, _, _) => "pores",
            (_, true, Problem::Thermal) => "perfectly conducting fibres",
            (_, true, _) => "rigid fibres",
            _ => "",
        }
    }

    /// Validates the cell (any microstructure), both phases and a contrast in [0, inf]
    /// (NaN and negative contrasts are refused): what every method checks first; the
    /// methods that take only finite contrasts then call [`Case::validate`].
    pub fn validate_general(&self) -> Result<()> {
        self.domain.validate()?;
        self.matrix.validate("matrix")?;
        if self.contrast.is_nan() || self.contrast < 0.0 {
            return Err(Error::invalid(format!(
                "contrast must be >= 0 (0 for pores or insulating fibres, inf for rigid or perfectly conducting fibres), got {}",
                self.contrast
            )));
        }
        let mut inclusion = self.inclusion;
        if self.is_limit() {
            // The contrasted property is 0 or inf by construction; check the others.
            match self.problem {
                Problem::Thermal => inclusion.conductivity = self.matrix.conductivity,
                _ => inclusion.young = self.matrix.young,
            }
        }
        inclusion.validate("inclusion")
    }

    /// The material at point (x, y) (m): the inclusion's in the inclusion phase, the
    /// matrix's elsewhere.
    pub fn material_at(&self, x: f64, y: f64) -> Result<&Material> {
        Ok(if self.plane()?.inclusion_at(x, y) {
            &self.inclusion
        } else {
            &self.matrix
        })
    }

    /// An effective tensor in SI units (2x2 conductivity, W/(m K), or 3x3 plane-stress
    /// Voigt stiffness, Pa) divided by the matrix's conductivity or Young modulus: the
    /// `tensor` of the result lines (the identity for a homogeneous conductor; for the
    /// stiffness, [[1, nu], [nu, 1], (1 - nu)/2] / (1 - nu^2) for a homogeneous plate).
    pub fn normalized_tensor(&self, tensor: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let scale = if self.problem.is_elastic() {
            self.matrix.young
        } else {
            self.matrix.conductivity
        };
        tensor
            .iter()
            .map(|row| row.iter().map(|v| v / scale).collect())
            .collect()
    }

    /// Normalizes a raw property value by the matrix value (Poisson ratio returned as is).
    pub fn normalize(&self, property: Property, raw: f64) -> f64 {
        match property {
            Property::Conductivity => raw / self.matrix.conductivity,
            Property::Young => raw / self.matrix.young,
            Property::Shear => raw / self.matrix.shear(),
            Property::Poisson => raw,
        }
    }
}

/// Diagnostics a method may attach to its answer.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveInfo {
    /// Iterations of an iterative solver.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    /// Final residual of an iterative solver.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual: Option<f64>,
    /// Unknowns of a discretized system.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dofs: Option<usize>,
    /// Particles of a DEM packing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub particles: Option<usize>,
    /// Bonds of a DEM network.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bonds: Option<usize>,
    /// Solver variant used.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub solver: Option<String>,
    /// Estimated discretization error of the first value (same units as the value),
    /// when the method estimates it (e.g. the FE's two-level refinement check).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<f64>,
    /// The packing seeds of an answer that is a mean over packings
    /// ([`crate::core::method::OverSeeds`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Further named scalar diagnostics (e.g. `boundary_flux`, `eq12_flux`).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub extra: std::collections::BTreeMap<String, f64>,
}

/// A method's answer to a case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Effective {
    /// Normalized values for the properties of the case's problem.
    pub values: Vec<(Property, f64)>,
    /// Full effective tensor in SI units, row-major, when the method has one:
    /// 2x2 conductivity (W/(m K)) or 3x3 plane-stress Voigt stiffness (Pa).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensor: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    pub info: SolveInfo,
}

impl Effective {
    /// An answer without tensor or diagnostics; fails on a non-finite value.
    pub fn new(values: Vec<(Property, f64)>) -> Result<Effective> {
        for (p, v) in &values {
            if !v.is_finite() {
                return Err(Error::numerical(format!(
                    "non-finite {} value {v}",
                    p.name()
                )));
            }
        }
        Ok(Effective {
            values,
            tensor: None,
            info: SolveInfo::default(),
        })
    }

    /// The value of `property`, if present.
    pub fn get(&self, property: Property) -> Option<f64> {
        self.values
            .iter()
            .find(|(p, _)| *p == property)
            .map(|(_, v)| *v)
    }

    /// Builds the answer to `case` from a full 2x2 (plane) or 3x3 (box) conductivity
    /// tensor (W/(m K)): the normalized value is lambda_yy / lambda_m, the direction of
    /// the DEM and FE test.
    pub fn from_conductivity_tensor<const N: usize>(
        case: &Case,
        k: [[f64; N]; N],
    ) -> Result<Effective> {
        let mut eff = Effective::new(vec![(
            Property::Conductivity,
            case.normalize(Property::Conductivity, k[1][1]),
        )])?;
        eff.tensor = Some(k.iter().map(|r| r.to_vec()).collect());
        Ok(eff)
    }

    /// Builds the answer to `case` from a plane-stress Voigt stiffness (Pa), S = C^-1 in
    /// full (no symmetry assumed): for tension, E = 1/S11 and nu = -S12/S11 (uniaxial
    /// stress along x); for shear, G = 1/S66 (pure shear stress), which is C66 when C has
    /// no normal-shear coupling (square or hexagonal symmetry).
    pub fn from_stiffness(case: &Case, c: [[f64; 3]; 3]) -> Result<Effective> {
        let moduli = plane_stress_moduli(c)?;
        let values = match case.problem {
            Problem::Thermal => {
                return Err(Error::invalid("a stiffness answers an elastic problem"))
            }
            Problem::Tension { .. } => vec![
                (
                    Property::Young,
                    case.normalize(Property::Young, moduli.young_x),
                ),
                (Property::Poisson, moduli.poisson_xy),
            ],
            Problem::Shear => vec![(
                Property::Shear,
                case.normalize(Property::Shear, moduli.shear),
            )],
        };
        let mut eff = Effective::new(values)?;
        eff.tensor = Some(c.iter().map(|r| r.to_vec()).collect());
        Ok(eff)
    }
}

impl Effective {
    /// Builds the answer to a box `case` from its 6x6 Voigt stiffness (Pa; order xx, yy,
    /// zz, yz, xz, xy, engineering shear strains), S = C^-1 in full: for tension,
    /// E_x = 1/S11 and nu_xy = -S12/S11 (uniaxial stress along x); for shear,
    /// G_xy = 1/S66. The diagnostics add E_y, E_z, G_yz, G_xz and the bulk modulus
    /// K = 1 / sum_{i,j<=3} S_ij (hydrostatic stress), each normalized by the matrix's
    /// (`young_y`, `young_z`, `shear_yz`, `shear_xz`, `bulk`; K_m = E / (3 (1 - 2 nu))).
    pub fn from_stiffness_3d(case: &Case, c: [[f64; 6]; 6]) -> Result<Effective> {
        let s = nalgebra::Matrix6::from_fn(|i, j| c[i][j])
            .try_inverse()
            .ok_or_else(|| Error::numerical("singular 3D stiffness tensor"))?;
        let young = |i: usize| case.normalize(Property::Young, 1.0 / s[(i, i)]);
        let shear = |i: usize| case.normalize(Property::Shear, 1.0 / s[(i, i)]);
        let values = match case.problem {
            Problem::Thermal => {
                return Err(Error::invalid("a stiffness answers an elastic problem"))
            }
            Problem::Tension { .. } => vec![
                (Property::Young, young(0)),
                (Property::Poisson, -s[(0, 1)] / s[(0, 0)]),
            ],
            Problem::Shear => vec![(Property::Shear, shear(5))],
        };
        let mut eff = Effective::new(values)?;
        let compliance_sum: f64 = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| s[(i, j)])
            .sum();
        let (e, nu) = (case.matrix.young, case.matrix.poisson);
        let matrix_bulk = e / (3.0 * (1.0 - 2.0 * nu));
        let extra = [
            ("young_y", young(1)),
            ("young_z", young(2)),
            ("shear_yz", shear(3)),
            ("shear_xz", shear(4)),
            ("bulk", 1.0 / compliance_sum / matrix_bulk),
        ];
        for (name, value) in extra {
            if !value.is_finite() {
                return Err(Error::numerical(format!(
                    "non-finite {name} from the 3D stiffness"
                )));
            }
            eff.info.extra.insert(name.into(), value);
        }
        eff.tensor = Some(c.iter().map(|r| r.to_vec()).collect());
        Ok(eff)
    }
}

/// Apparent moduli of a plane-stress stiffness (Voigt, engineering shear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneStressModuli {
    /// E_x = 1 / S11 (Pa).
    pub young_x: f64,
    /// E_y = 1 / S22 (Pa).
    pub young_y: f64,
    /// nu_xy = -S12 / S11.
    pub poisson_xy: f64,
    /// G = 1 / S66 (Pa).
    pub shear: f64,
}

/// Inverts the 3x3 stiffness to the compliance S and reads E_x, E_y, nu_xy, G from it.
pub fn plane_stress_moduli(c: [[f64; 3]; 3]) -> Result<PlaneStressModuli> {
    let m = nalgebra::Matrix3::from_fn(|i, j| c[i][j]);
    let s = m
        .try_inverse()
        .ok_or_else(|| Error::numerical("singular stiffness tensor"))?;
    let out = PlaneStressModuli {
        young_x: 1.0 / s[(0, 0)],
        young_y: 1.0 / s[(1, 1)],
        poisson_xy: -s[(0, 1)] / s[(0, 0)],
        shear: 1.0 / s[(2, 2)],
    };
    if [out.young_x, out.young_y, out.poisson_xy, out.shear]
        .iter()
        .all(|v| v.is_finite())
    {
        Ok(out)
    } else {
        Err(Error::numerical("non-finite moduli from stiffness tensor"))
    }
}

/// The imposed temperatures of the DEM-style thermal test and the profile times of case A,
/// the homogeneous transient test (paper eq. 11).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct HomogeneousTestConfig {
    /// Imposed temperature at y = 0 (deg C).
    pub t_bottom: f64,
    /// Imposed temperature at y = L (deg C).
    pub t_top: f64,
    /// Initial temperature inside the plate (deg C).
    pub t_initial: f64,
    /// Times at which profiles are recorded (s).
    pub profile_times: Vec<f64>,
}

impl Default for HomogeneousTestConfig {
    fn default() -> Self {
        HomogeneousTestConfig {
            t_bottom: 25.0,
            t_top: 100.0,
            t_initial: 25.0,
            profile_times: vec![3.0, 30.0, 150.0],
        }
    }
}
