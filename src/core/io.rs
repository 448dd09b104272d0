//! File output shared by every stage: atomic writes and legacy VTK files for ParaView.

use std::io::Write;
use std::path::Path;

use crate::core::error::{Error, Result};

/// Creates the folder of `path` and returns a hidden temporary path beside it,
/// `.<name>.<pid>.tmp<suffix>`, to be renamed over `path` once complete.
pub fn temporary_beside(path: &Path, suffix: &str) -> Result<std::path::PathBuf> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }
    let name = path
        .file_name()
        .ok_or_else(|| Error::invalid(format!("not a file path: {}", path.display())))?;
    Ok(path.with_file_name(format!(
        ".{}.{}.tmp{suffix}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed and
/// synced, then renamed over `path`. A reader never sees a partial file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_beside(path, "")?;
    let mut file = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
    file.write_all(bytes).map_err(|e| Error::io(&tmp, e))?;
    file.sync_all().map_err(|e| Error::io(&tmp, e))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// VTK cell types used here (legacy format codes).
pub mod cell_type {
    pub const VERTEX: u8 = 1;
    pub const LINE: u8 = 3;
    pub const TRIANGLE: u8 = 5;
    pub const POLYGON: u8 = 7;
}

/// A data array attached to points or cells.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    Scalar(Vec<f64>),
    Vector(Vec<[f64; 3]>),
}

impl Field {
    fn len(&self) -> usize {
        match self {
            Field::Scalar(v) => v.len(),
            Field::Vector(v) => v.len(),
        }
    }
}

/// A legacy-VTK unstructured grid (points, cells of any type, point and cell data).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UnstructuredGrid {
    pub points: Vec<[f64; 3]>,
    /// Point indices of each cell.
    pub cells: Vec<Vec<usize>>,
    /// VTK type of each cell (see [`cell_type`]).
    pub cell_types: Vec<u8>,
    pub point_data: Vec<(String, Field)>,
    pub cell_data: Vec<(String, Field)>,
}

impl UnstructuredGrid {
    /// Adds a cell of `kind` on the given points.
    pub fn push_cell(&mut self, kind: u8, nodes: Vec<usize>) {
        self.cells.push(nodes);
        self.cell_types.push(kind);
    }

    /// The file text (legacy ASCII VTK 3.0).
    pub fn to_vtk(&self, title: &str) -> Result<String> {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# vtk DataFile Version 3.0\n{title}\nASCII\nDATASET UNSTRUCTURED_GRID"
        );
        let _ = writeln!(s, "POINTS {} double", self.points.len());
        for p in &self.points {
            let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
        }
        let size: usize = self.cells.iter().map(|c| c.len() + 1).sum();
        let _ = writeln!(s, "CELLS {} {}", self.cells.len(), size);
        for c in &self.cells {
            if let Some(&bad) = c.iter().find(|&&k| k >= self.points.len()) {
                return Err(Error::invalid(format!(
                    "VTK cell refers to missing point {bad}"
                )));
            }
            let _ = write!(s, "{}", c.len());
            for k in c {
                let _ = write!(s, " {k}");
            }
            s.push('\n');
        }
        let _ = writeln!(s, "CELL_TYPES {}", self.cell_types.len());
        for t in &self.cell_types {
            let _ = writeln!(s, "{t}");
        }
        let section = |s: &mut String, head: &str, n: usize, data: &[(String, Field)]| {
            if data.is_empty() {
                return Ok(());
            }
            let _ = writeln!(s, "{head} {n}");
            for (name, field) in data {
                if field.len() != n {
                    return Err(Error::invalid(format!(
                        "VTK field {name} has {} values for {n} entries",
                        field.len()
                    )));
                }
                let name = name.replace(' ', "_");
                match field {
                    Field::Scalar(v) => {
                        let _ = writeln!(s, "SCALARS {name} double 1\nLOOKUP_TABLE default");
                        for x in v {
                            let _ = writeln!(s, "{x:e}");
                        }
                    }
                    Field::Vector(v) => {
                        let _ = writeln!(s, "VECTORS {name} double");
                        for x in v {
                            let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
                        }
                    }
                }
            }
            Ok(())
        };
        section(&mut s, "POINT_DATA", self.points.len(), &self.point_data)?;
        section(&mut s, "CELL_DATA", self.cells.len(), &self.cell_data)?;
        Ok(s)
    }

    /// Writes the grid to `path` atomically.
    pub fn write(&self, path: &Path, title: &str) -> Result<()> {
        write_atomic(path, self.to_vtk(title)?.as_bytes())
    }
}
