//! Solution fields as plain data: what a method's solve holds beyond the effective
//! properties (pixel gradients and fluxes of the FFT, particle temperatures and
//! displacements of the DEM), for plots and for bindings that hand the arrays to numpy
//! without copying.
//!
//! Every array is a flat row-major `Vec<f64>` of documented shape ([`Fields::shape`]):
//! - on a pixel grid ([`FieldKind::Grid`]): `(ny, nx, components)`, y the slow index;
//!   pixel (ix, iy) covers [ix hx, (ix + 1) hx] x [iy hy, (iy + 1) hy] with hx = Lx / nx,
//!   hy = Ly / ny (m), so value `data[(iy * nx + ix) * components + c]`;
//! - on a voxel grid ([`FieldKind::Voxels`]): `(nz, ny, nx, components)`, z the slowest
//!   index, value `data[((iz * ny + iy) * nx + ix) * components + c]`;
//! - on particles ([`FieldKind::Particles`]): `(particles, components)`, particle k at
//!   `centres[k]` with radius `radii[k]`, value `data[k * components + c]`.
//!
//! Conventions are the crate's: SI units, Voigt order (xx, yy, xy) in 2D and
//! (xx, yy, zz, yz, xz, xy) in 3D with the engineering shear strain gamma_xy = 2 eps_xy,
//! heat flux phi = -lambda grad T.
//!
//! [`vtk_bytes`] writes the fields of one solve for ParaView, [`slice_figure`] draws one
//! component over a plane (the grid, or the mid z section of a box).

use crate::core::error::{Error, Result};
use crate::core::figure::{Axis, ColourBar, ColourScale, Corner, Figure, Layer, Panel};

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
    /// The nx x ny x nz voxel grid of the periodic box [0, Lx] x [0, Ly] x [0, Lz] (m).
    Voxels {
        nx: usize,
        ny: usize,
        nz: usize,
        lx: f64,
        ly: f64,
        lz: f64,
    },
    /// The particles of a packing: centres (m) and radii (m), one per particle.
    Particles {
        centres: Vec<[f64; 2]>,
        radii: Vec<f64>,
    },
}

impl FieldKind {
    /// Values per component: nx ny pixels, nx ny nz voxels or the particle count.
    pub fn points(&self) -> usize {
        match self {
            FieldKind::Grid { nx, ny, .. } => nx * ny,
            FieldKind::Voxels { nx, ny, nz, .. } => nx * ny * nz,
            FieldKind::Particles { centres, .. } => centres.len(),
        }
    }

    /// The cell counts and the lengths (m) along x, y and, for voxels, z of a grid
    /// field (two or three of each); `None` on particles.
    pub fn grid_extent(&self) -> Option<(Vec<usize>, Vec<f64>)> {
        match *self {
            FieldKind::Grid { nx, ny, lx, ly } => Some((vec![nx, ny], vec![lx, ly])),
            FieldKind::Voxels {
                nx,
                ny,
                nz,
                lx,
                ly,
                lz,
            } => Some((vec![nx, ny, nz], vec![lx, ly, lz])),
            FieldKind::Particles { .. } => None,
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

    /// The shape of `data`: `[ny, nx, components]` on a grid, `[nz, ny, nx, components]`
    /// on voxels, `[particles, components]` on particles.
    pub fn shape(&self) -> Vec<usize> {
        match &self.kind {
            FieldKind::Grid { nx, ny, .. } => vec![*ny, *nx, self.width()],
            FieldKind::Voxels { nx, ny, nz, .. } => vec![*nz, *ny, *nx, self.width()],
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

/// A VTK array name: letters, digits and `_` only (`dT/dx` becomes `dT_dx`).
fn vtk_name(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The legacy VTK file (ParaView) of the fields of one solve, which share one kind:
/// - on pixels or voxels, binary structured points (big-endian doubles) with the values
///   as cell data (a pixel is a cell one pixel thick in z);
/// - on particles, an ASCII unstructured grid of vertex cells at the centres, with the
///   radius and the values as point data.
///
/// Every component is a scalar array `<field>_<component>`; a field with one component
/// per axis (a gradient or a flux) is also a vector array `<field>` (z = 0 in 2D).
pub fn vtk_bytes(fields: &[Fields], title: &str) -> Result<Vec<u8>> {
    let first = fields
        .first()
        .ok_or_else(|| Error::invalid("no field to write"))?;
    for f in fields {
        f.validate()?;
        if f.kind != first.kind {
            return Err(Error::invalid(format!(
                "fields {} and {} live on different points: one file holds one solve",
                first.name, f.name
            )));
        }
    }
    let title = title.replace('\n', " ");
    match &first.kind {
        FieldKind::Particles { centres, radii } => {
            use crate::core::io::{cell_type, Field, UnstructuredGrid};
            let mut grid = UnstructuredGrid {
                points: centres.iter().map(|c| [c[0], c[1], 0.0]).collect(),
                ..UnstructuredGrid::default()
            };
            for k in 0..centres.len() {
                grid.push_cell(cell_type::VERTEX, vec![k]);
            }
            grid.point_data
                .push(("radius".into(), Field::Scalar(radii.clone())));
            for f in fields {
                for (c, component) in f.components.iter().enumerate() {
                    let name = format!("{}_{}", vtk_name(&f.name), vtk_name(component));
                    grid.point_data
                        .push((name, Field::Scalar(f.component(c).collect())));
                }
                if f.width() == 2 {
                    let vectors = f.data.chunks(2).map(|v| [v[0], v[1], 0.0]).collect();
                    grid.point_data
                        .push((vtk_name(&f.name), Field::Vector(vectors)));
                }
            }
            Ok(grid.to_vtk(&title)?.into_bytes())
        }
        kind => {
            let (mut cells, mut periods) = kind.grid_extent().expect("a grid field");
            let dim = cells.len();
            if dim == 2 {
                // One layer of cells, as thick as a pixel is wide.
                cells.push(1);
                periods.push(periods[0] / cells[0] as f64);
            }
            let spacing: Vec<f64> = (0..3).map(|a| periods[a] / cells[a] as f64).collect();
            let mut bytes = format!(
                "# vtk DataFile Version 3.0\n{title}\nBINARY\nDATASET STRUCTURED_POINTS\n\
                 DIMENSIONS {} {} {}\nORIGIN 0 0 0\nSPACING {:e} {:e} {:e}\nCELL_DATA {}\n",
                cells[0] + 1,
                cells[1] + 1,
                cells[2] + 1,
                spacing[0],
                spacing[1],
                spacing[2],
                first.kind.points()
            )
            .into_bytes();
            let mut push = |head: String, values: &mut dyn Iterator<Item = f64>| {
                bytes.extend_from_slice(head.as_bytes());
                for v in values {
                    bytes.extend_from_slice(&v.to_be_bytes());
                }
                bytes.push(b'\n');
            };
            for f in fields {
                for (c, component) in f.components.iter().enumerate() {
                    let name = format!("{}_{}", vtk_name(&f.name), vtk_name(component));
                    push(
                        format!("SCALARS {name} double 1\nLOOKUP_TABLE default\n"),
                        &mut f.component(c),
                    );
                }
                if f.width() == dim {
                    let mut vectors = f.data.chunks(dim).flat_map(|v| {
                        let mut xyz = [0.0; 3];
                        xyz[..dim].copy_from_slice(v);
                        xyz
                    });
                    push(
                        format!("VECTORS {} double\n", vtk_name(&f.name)),
                        &mut vectors,
                    );
                }
            }
            Ok(bytes)
        }
    }
}

/// A map of component `component` of `field` as `file` (a PNG name): every pixel of a
/// grid; the voxels of the mid z section (iz = nz / 2) of a box; the particles of a
/// packing as disks to scale. Colours run blue (minimum) to red (maximum), with a colour
/// bar; coordinates in m.
pub fn slice_figure(field: &Fields, component: usize, file: &str) -> Result<Figure> {
    field.validate()?;
    let label = field.components.get(component).ok_or_else(|| {
        Error::invalid(format!(
            "field {} has {} components, not {}",
            field.name,
            field.width(),
            component + 1
        ))
    })?;
    let width = field.width();
    let scale = ColourScale::BlueWhiteRed;
    let (values, extent, caption): (Vec<f64>, [f64; 2], String) = match &field.kind {
        FieldKind::Grid { nx, ny, lx, ly } | FieldKind::Voxels { nx, ny, lx, ly, .. } => {
            let plane = nx * ny;
            let (offset, caption) = match field.kind {
                FieldKind::Voxels { nz, lz, .. } => {
                    let iz = nz / 2;
                    (
                        iz * plane,
                        format!(
                            "{} {label} ({}), section z = {:.4e} m",
                            field.name,
                            field.units,
                            (iz as f64 + 0.5) * lz / nz as f64
                        ),
                    )
                }
                _ => (0, format!("{} {label} ({})", field.name, field.units)),
            };
            let values = (0..plane)
                .map(|p| field.data[(offset + p) * width + component])
                .collect();
            (values, [*lx, *ly], caption)
        }
        FieldKind::Particles { centres, radii } => {
            let (mut lx, mut ly) = (0.0_f64, 0.0_f64);
            for (c, r) in centres.iter().zip(radii) {
                lx = lx.max(c[0] + r);
                ly = ly.max(c[1] + r);
            }
            let caption = format!("{} {label} ({})", field.name, field.units);
            (field.component(component).collect(), [lx, ly], caption)
        }
    };
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let fills = values
        .iter()
        .map(|v| scale.colour((v - lo) / span))
        .collect();
    let layer = match &field.kind {
        FieldKind::Grid { nx, ny, lx, ly } | FieldKind::Voxels { nx, ny, lx, ly, .. } => {
            let (hx, hy) = (lx / *nx as f64, ly / *ny as f64);
            let rings = (0..nx * ny)
                .map(|p| {
                    let (ix, iy) = ((p % nx) as f64, (p / nx) as f64);
                    crate::core::figure::rectangle(
                        ix * hx,
                        iy * hy,
                        (ix + 1.0) * hx,
                        (iy + 1.0) * hy,
                    )
                })
                .collect();
            Layer::Polygons {
                rings,
                fills,
                outline: None,
            }
        }
        FieldKind::Particles { centres, radii } => Layer::Disks {
            centres: centres.clone(),
            radii: radii.clone(),
            fills,
            outline: None,
        },
    };
    let panel = Panel {
        colour_bar: Some(ColourBar {
            label: format!("{label} ({})", field.units),
            lo,
            hi: lo + span,
            scale,
        }),
        legend: None,
        ..Panel::chart(
            &caption,
            Axis::linear("x (m)", 0.0, extent[0]),
            Axis::linear("y (m)", 0.0, extent[1]),
            vec![layer],
            Corner::UpperLeft,
        )
    };
    let aspect = extent[1] / extent[0].max(f64::MIN_POSITIVE);
    let height = (140.0 + 760.0 * aspect.clamp(0.3, 3.0)).round() as u32;
    Ok(Figure::new(file, 940, height, vec![panel]))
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
