//! Solution fields as plain data: what a method's solve holds beyond the effective
//! properties (pixel gradients and fluxes of the FFT, particle temperatures and
//! displacements of the DEM), for plots and for bindings that hand the arrays to numpy
//! without copying.
//!
//! Every array is a flat row-major `Vec<f64>` of documented shape ([`Fields::shape`]):
//! - on a pixel grid ([`FieldKind::Grid`]): `(ny, nx, components)`, y the slow index;
//!   pixel (ix, iy) covers [ix hx, (ix + 1) hx] x [iy hy, (iy + 1) hy] with hx = Lx / nx,
//!   hy = Ly / ny (m), so value `data[(iy * nx + ix) * components + c]`;
//! - on particles ([`FieldKind::Particles`]): `(particles, components)`, particle k at
//!   `centres[k]` with radius `radii[k]`, value `data[k * components + c]`.
//!
//! Conventions are the crate's: SI units, Voigt order (xx, yy, xy) with the engineering
//! shear strain gamma_xy = 2 eps_xy, heat flux phi = -lambda grad T.

use crate::core::error::{Error, Result};

/// Where the values of a field live.
#[derive(Debug, Clone, PartialEq)]
pub enum FieldKind {
    /// The nx x ny pixel grid of the periodic cell [0, Lx] x [0, Ly] (m).
    Grid {
        nx: usize,
        ny: usize,
        lx: f64,
        ly: f64,
    },
    /// The particles of a packing: centres (m) and radii (m), one per particle.
    Particles {
        centres: Vec<[f64; 2]>,
        radii: Vec<f64>,
    },
}

impl FieldKind {
    /// Values per component: nx ny pixels or the particle count.
    pub fn points(&self) -> usize {
        match self {
            FieldKind::Grid { nx, ny, .. } => nx * ny,
            FieldKind::Particles { centres, .. } => centres.len(),
        }
    }
}

/// One solution field of one solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Fields {
    /// Where the values live (and the geometry to place them).
    pub kind: FieldKind,
    /// What the field is: `temperature_gradient`, `heat_flux`, `strain`, `stress`,
    /// `temperature`, `displacement`.
    pub name: String,
    /// Component names, in storage order: e.g. `["dT/dx", "dT/dy"]`,
    /// `["exx", "eyy", "gxy"]` (engineering shear), `["T"]`, `["ux", "uy", "rotation"]`.
    pub components: Vec<String>,
    /// Units of the values, e.g. `K/m`, `W/m^2`, `1`, `Pa`, `K`, `m, m, rad`.
    pub units: String,
    /// The values, row-major of shape [`Fields::shape`].
    pub data: Vec<f64>,
    /// The load of the solve that produced the field, as [`Fields::load_meaning`] says:
    /// e.g. the macroscopic gradient (K/m) or Voigt strain, or the imposed temperatures
    /// or displacement of a test between walls.
    pub load: Vec<f64>,
    /// What `load` is and how the field is normalized, in one sentence.
    pub load_meaning: String,
}

impl Fields {
    /// Components per point.
    pub fn width(&self) -> usize {
        self.components.len()
    }

    /// The shape of `data`: `[ny, nx, components]` on a grid, `[particles, components]`
    /// on particles.
    pub fn shape(&self) -> Vec<usize> {
        match &self.kind {
            FieldKind::Grid { nx, ny, .. } => vec![*ny, *nx, self.width()],
            FieldKind::Particles { centres, .. } => vec![centres.len(), self.width()],
        }
    }

    /// The values of component `c` at every point, in storage order.
    pub fn component(&self, c: usize) -> impl Iterator<Item = f64> + '_ {
        self.data
            .iter()
            .skip(c)
            .step_by(self.width().max(1))
            .copied()
    }

    /// The arithmetic mean of every component over the points (on a grid: the cell
    /// average, pixels having equal areas).
    pub fn mean(&self) -> Vec<f64> {
        let n = self.kind.points().max(1) as f64;
        (0..self.width())
            .map(|c| self.component(c).sum::<f64>() / n)
            .collect()
    }

    /// Checks that the data has the shape of the kind and components and that every
    /// value is finite.
    pub fn validate(&self) -> Result<()> {
        if let FieldKind::Particles { centres, radii } = &self.kind {
            if centres.len() != radii.len() {
                return Err(Error::numerical(format!(
                    "field {}: {} centres and {} radii",
                    self.name,
                    centres.len(),
                    radii.len()
                )));
            }
        }
        let expected = self.kind.points() * self.width();
        if self.data.len() != expected {
            return Err(Error::numerical(format!(
                "field {}: {} values for shape {:?}",
                self.name,
                self.data.len(),
                self.shape()
            )));
        }
        if let Some(k) = self.data.iter().position(|v| !v.is_finite()) {
            return Err(Error::numerical(format!(
                "field {}: non-finite value {} at index {k}",
                self.name, self.data[k]
            )));
        }
        Ok(())
    }
}

/// The names of a list of components.
pub fn names(components: &[&str]) -> Vec<String> {
    components.iter().map(|c| c.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_mean_and_validation_of_a_grid_field() {
        let f = Fields {
            kind: FieldKind::Grid {
                nx: 3,
                ny: 2,
                lx: 1.0,
                ly: 0.5,
            },
            name: "strain".into(),
            components: names(&["a", "b"]),
            units: "1".into(),
            data: vec![1.0, 0.0, 2.0, 0.0, 3.0, 0.0, 4.0, 1.0, 5.0, 1.0, 6.0, 1.0],
            load: vec![3.5, 0.5],
            load_meaning: String::new(),
        };
        assert_eq!(f.shape(), vec![2, 3, 2]);
        assert_eq!(f.mean(), vec![3.5, 0.5]);
        assert!(f.validate().is_ok());
        let mut short = f.clone();
        short.data.pop();
        assert!(short.validate().is_err());
        let mut nan = f;
        nan.data[4] = f64::NAN;
        assert!(nan
            .validate()
            .unwrap_err()
            .to_string()
            .contains("non-finite"));
    }
}
