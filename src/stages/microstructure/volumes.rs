//! Readers of segmented 3D voxel images ([`VoxelBox`]): numpy `.npy`, raw `.raw` with a
//! JSON sidecar, legacy VTK structured points `.vtk`, and multi-page TIFF stacks
//! `.tif`/`.tiff`.
//!
//! Axes: voxel (i, j, k) sits at ((i + 1/2) h, (j + 1/2) h, (k + 1/2) h) with x fastest
//! in the files' flat order; a numpy array is indexed `[z][y][x]` (shape `(nz, ny, nx)`,
//! C order, or the same axes in Fortran order). A TIFF stack holds one z slice per page,
//! page k at z index k, and row j of a page at y index j: the array `tifffile.imread`
//! gives, so a stack and its `.npy` read as the same box. (A single 2D image is drawn top
//! row first, y up; the rows of a stack are not flipped.)
//!
//! Values. An image whose values are all 0 or 1 (any type) is a label image: 1 is
//! inclusion. Otherwise the values are grey levels: 8- and 16-bit integers over their
//! full scale (255, 65535; signed: 127, 32767), floats as they are (in [0, 1]); a voxel is
//! inclusion when its grey level is at or above the threshold, as for 2D images. Wider
//! integers must be labels.
//!
//! Voxel size: `--pixel-size` (the voxel side, m) or `--cell-side` (Lx, m); else the
//! file's own (a VTK `SPACING` or the sidecar's `voxel_size`). Voxels are cubes: a VTK
//! spacing that is not the same along the three axes is refused.
//!
//! Raw sidecar: `<file>.json` (e.g. `scan.raw.json`) or `<stem>.json`, an object with
//! `shape` [nx, ny, nz], `type` (`uint8`, `int8`, `uint16`, `int16`, `uint32`, `int32`,
//! `float32`, `float64`), optionally `byte_order` (`little`, the default, or `big`) and
//! `voxel_size` (m).

use std::path::{Path, PathBuf};

use crate::core::box_cell::{VoxelBox, VoxelImage};
use crate::core::error::{require_positive, Error, Result};
use crate::core::microstructure::{INCLUSION, MATRIX};

use super::files::PixelScale;

/// How a voxel image is read: the grey-level threshold in (0, 1] and the voxel size
/// (`None`: the file's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeReading {
    pub threshold: f64,
    pub scale: Option<PixelScale>,
}

/// True when `path` names a voxel image by its extension (`.npy`, `.raw`, `.vtk`,
/// `.tif`, `.tiff`).
pub fn is_volume(path: &Path) -> bool {
    matches!(
        extension(path).as_str(),
        "npy" | "raw" | "vtk" | "tif" | "tiff"
    )
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// A sample type of a file.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Sample {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl Sample {
    fn bytes(self) -> usize {
        match self {
            Sample::U8 | Sample::I8 => 1,
            Sample::U16 | Sample::I16 => 2,
            Sample::U32 | Sample::I32 | Sample::F32 => 4,
            Sample::U64 | Sample::I64 | Sample::F64 => 8,
        }
    }

    /// The grey level of full white, when the type has one.
    fn full_scale(self) -> Option<f64> {
        match self {
            Sample::U8 => Some(255.0),
            Sample::I8 => Some(127.0),
            Sample::U16 => Some(65535.0),
            Sample::I16 => Some(32767.0),
            Sample::F32 | Sample::F64 => Some(1.0),
            _ => None,
        }
    }

    /// The value of one sample of `bytes` (its width), big- or little-endian.
    fn decode(self, bytes: &[u8], big: bool) -> f64 {
        let mut b = [0u8; 8];
        let n = self.bytes();
        b[..n].copy_from_slice(&bytes[..n]);
        if big {
            b[..n].reverse();
        }
        match self {
            Sample::U8 => f64::from(b[0]),
            Sample::I8 => f64::from(b[0] as i8),
            Sample::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Sample::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Sample::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Sample::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Sample::U64 => u64::from_le_bytes(b) as f64,
            Sample::I64 => i64::from_le_bytes(b) as f64,
            Sample::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Sample::F64 => f64::from_le_bytes(b),
        }
    }
}

/// Reads the voxel image `path` by its extension.
pub fn read_volume(path: &Path, reading: &VolumeReading) -> Result<VoxelBox> {
    if !(reading.threshold.is_finite() && reading.threshold > 0.0 && reading.threshold <= 1.0) {
        return Err(Error::invalid(format!(
            "image threshold must lie in (0, 1] (fraction of white), got {}",
            reading.threshold
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let raw = match extension(path).as_str() {
        "npy" => read_npy(&bytes),
        "raw" => read_raw(path, &bytes),
        "vtk" => read_vtk(&bytes),
        "tif" | "tiff" => read_tiff(&bytes),
        other => Err(Error::invalid(format!(
            "unknown voxel image kind '.{other}': expected .npy, .raw (with a JSON sidecar), \
             .vtk or a .tif stack"
        ))),
    }
    .map_err(|e| match e {
        Error::InvalidInput(m) => Error::invalid(format!("{}: {m}", path.display())),
        other => other,
    })?;
    let voxel = match reading.scale {
        Some(PixelScale::PixelSize(s)) => s,
        Some(PixelScale::CellWidth(w)) => w / raw.shape[0] as f64,
        None => raw.voxel_size.ok_or_else(|| {
            Error::invalid(format!(
                "{}: the voxel size is not in the file; give --pixel-size (m) or --cell-side (m)",
                path.display()
            ))
        })?,
    };
    require_positive("voxel size", voxel)?;
    let labels = segment(&raw, reading.threshold).map_err(|e| match e {
        Error::InvalidInput(m) => Error::invalid(format!("{}: {m}", path.display())),
        other => other,
    })?;
    let shape = raw.shape;
    let image = VoxelBox {
        periods: shape.map(|m| m as f64 * voxel),
        image: VoxelImage { shape, labels },
    };
    image.validate()?;
    Ok(image)
}

/// The samples of a file, x fastest, with their type and the file's voxel size.
struct RawVolume {
    shape: [usize; 3],
    values: Vec<f64>,
    sample: Sample,
    voxel_size: Option<f64>,
}

/// The phase labels of `raw` (module documentation).
fn segment(raw: &RawVolume, threshold: f64) -> Result<Vec<u8>> {
    if let Some(bad) = raw.values.iter().find(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "a voxel value is not finite ({bad})"
        )));
    }
    if raw.values.iter().all(|&v| v == 0.0 || v == 1.0) {
        return Ok(raw
            .values
            .iter()
            .map(|&v| if v == 1.0 { INCLUSION } else { MATRIX })
            .collect());
    }
    let full = raw.sample.full_scale().ok_or_else(|| {
        Error::invalid(format!(
            "{:?} samples other than 0 and 1: a wide integer image must hold labels (1 \
             inclusion, 0 matrix); grey levels are 8- or 16-bit or floats",
            raw.sample
        ))
    })?;
    if let Some(v) = raw.values.iter().find(|&&v| v < 0.0 || v > full) {
        return Err(Error::invalid(format!(
            "grey level {v} outside [0, {full}] for {:?} samples",
            raw.sample
        )));
    }
    Ok(raw
        .values
        .iter()
        .map(|&v| {
            if v / full >= threshold {
                INCLUSION
            } else {
                MATRIX
            }
        })
        .collect())
}

/// The samples of `data` (`count` samples of `sample`, x fastest).
fn samples(data: &[u8], count: usize, sample: Sample, big: bool) -> Result<Vec<f64>> {
    let need = count * sample.bytes();
    if data.len() < need {
        return Err(Error::invalid(format!(
            "the data hold {} bytes, fewer than the {need} of {count} {sample:?} samples",
            data.len()
        )));
    }
    Ok(data[..need]
        .chunks_exact(sample.bytes())
        .map(|b| sample.decode(b, big))
        .collect())
}

fn check_shape(shape: [usize; 3]) -> Result<usize> {
    if shape.contains(&0) {
        return Err(Error::invalid(format!(
            "empty voxel image of shape {shape:?}"
        )));
    }
    shape
        .iter()
        .try_fold(1usize, |n, &m| n.checked_mul(m))
        .ok_or_else(|| Error::invalid(format!("voxel image of shape {shape:?} is too large")))
}

/// A numpy `.npy` file (format versions 1 to 3) of a 3D array.
fn read_npy(bytes: &[u8]) -> Result<RawVolume> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(Error::invalid(
            "not a numpy .npy file (no \\x93NUMPY magic)",
        ));
    }
    let (header_len, start) = match bytes[6] {
        1 => (usize::from(u16::from_le_bytes([bytes[8], bytes[9]])), 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(Error::invalid(format!("unknown .npy format version {v}"))),
    };
    let header = bytes
        .get(start..start + header_len)
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| Error::invalid("truncated or non-text .npy header"))?;
    let field = |key: &str| -> Result<&str> {
        let at = header
            .find(&format!("'{key}'"))
            .ok_or_else(|| Error::invalid(format!(".npy header without '{key}': {header}")))?;
        let rest = &header[at + key.len() + 2..];
        let colon = rest
            .find(':')
            .ok_or_else(|| Error::invalid(format!("malformed .npy header: {header}")))?;
        Ok(rest[colon + 1..].trim_start())
    };
    let descr = field("descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or_else(|| Error::invalid(format!("malformed .npy descr in {header}")))?;
    let (order, code) = descr.split_at(1);
    let big = order == ">";
    let sample = match code {
        "b1" | "u1" => Sample::U8,
        "i1" => Sample::I8,
        "u2" => Sample::U16,
        "i2" => Sample::I16,
        "u4" => Sample::U32,
        "i4" => Sample::I32,
        "u8" => Sample::U64,
        "i8" => Sample::I64,
        "f4" => Sample::F32,
        "f8" => Sample::F64,
        _ => {
            return Err(Error::invalid(format!(
                "unsupported .npy type '{descr}' (bool, integers up to 64 bits, float32, float64)"
            )))
        }
    };
    let fortran = field("fortran_order")?.starts_with("True");
    let shape_text = field("shape")?;
    let inner = shape_text
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| Error::invalid(format!("malformed .npy shape in {header}")))?;
    let dims: Vec<usize> = inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::invalid(format!("malformed .npy shape in {header}")))?;
    let [nz, ny, nx] = dims[..] else {
        return Err(Error::invalid(format!(
            "a voxel image is a 3D array (nz, ny, nx); this .npy has shape {dims:?}"
        )));
    };
    let shape = [nx, ny, nz];
    let count = check_shape(shape)?;
    let flat = samples(&bytes[start + header_len..], count, sample, big)?;
    // Fortran order stores axis 0 (z) fastest: reorder to x fastest.
    let values = if fortran {
        let mut values = vec![0.0; count];
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    values[(z * ny + y) * nx + x] = flat[z + nz * (y + ny * x)];
                }
            }
        }
        values
    } else {
        flat
    };
    Ok(RawVolume {
        shape,
        values,
        sample,
        voxel_size: None,
    })
}

/// The JSON sidecar of a raw file.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Sidecar {
    shape: [usize; 3],
    #[serde(rename = "type")]
    sample: String,
    #[serde(default)]
    byte_order: Option<String>,
    #[serde(default)]
    voxel_size: Option<f64>,
}

/// A raw file with its JSON sidecar (module documentation).
fn read_raw(path: &Path, bytes: &[u8]) -> Result<RawVolume> {
    let mut appended = path.as_os_str().to_owned();
    appended.push(".json");
    let candidates = [PathBuf::from(appended), path.with_extension("json")];
    let sidecar_path = candidates.iter().find(|p| p.exists()).ok_or_else(|| {
        Error::invalid(format!(
            "a raw voxel image needs its JSON sidecar ({} or {}) with shape, type, and \
             optionally byte_order and voxel_size",
            candidates[0].display(),
            candidates[1].display()
        ))
    })?;
    let text = std::fs::read_to_string(sidecar_path).map_err(|e| Error::io(sidecar_path, e))?;
    let sidecar: Sidecar = serde_json::from_str(&text)
        .map_err(|e| Error::invalid(format!("sidecar {}: {e}", sidecar_path.display())))?;
    let sample = match sidecar.sample.as_str() {
        "uint8" => Sample::U8,
        "int8" => Sample::I8,
        "uint16" => Sample::U16,
        "int16" => Sample::I16,
        "uint32" => Sample::U32,
        "int32" => Sample::I32,
        "float32" => Sample::F32,
        "float64" => Sample::F64,
        other => {
            return Err(Error::invalid(format!(
                "sidecar type '{other}': expected uint8, int8, uint16, int16, uint32, int32, \
                 float32 or float64"
            )))
        }
    };
    let big = match sidecar.byte_order.as_deref() {
        None | Some("little") => false,
        Some("big") => true,
        Some(other) => {
            return Err(Error::invalid(format!(
                "sidecar byte_order '{other}': expected little or big"
            )))
        }
    };
    let count = check_shape(sidecar.shape)?;
    if bytes.len() != count * sample.bytes() {
        return Err(Error::invalid(format!(
            "the raw file holds {} bytes, and shape {:?} of {} needs {}",
            bytes.len(),
            sidecar.shape,
            sidecar.sample,
            count * sample.bytes()
        )));
    }
    Ok(RawVolume {
        shape: sidecar.shape,
        values: samples(bytes, count, sample, big)?,
        sample,
        voxel_size: sidecar.voxel_size,
    })
}

/// A legacy VTK file of structured points (ASCII or BINARY, big-endian), one scalar per
/// point (`POINT_DATA`, a voxel per point) or per cell (`CELL_DATA`).
fn read_vtk(bytes: &[u8]) -> Result<RawVolume> {
    // The header is text lines; BINARY data follow the LOOKUP_TABLE line.
    let mut at = 0;
    let mut binary = None;
    let mut dims = None;
    let mut spacing = None;
    let mut data_count = None;
    let mut cell_data = false;
    let mut sample = None;
    while at < bytes.len() {
        let end = bytes[at..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| at + p);
        let line = String::from_utf8_lossy(&bytes[at..end]).trim().to_string();
        at = end + 1;
        let words: Vec<&str> = line.split_whitespace().collect();
        let number = |k: usize| -> Result<f64> {
            words
                .get(k)
                .and_then(|w| w.parse::<f64>().ok())
                .ok_or_else(|| Error::invalid(format!("malformed VTK line '{line}'")))
        };
        match words.first().map(|w| w.to_ascii_uppercase()).as_deref() {
            Some("ASCII") => binary = Some(false),
            Some("BINARY") => binary = Some(true),
            Some("DATASET")
                if words.get(1).map(|w| w.to_ascii_uppercase()).as_deref()
                    != Some("STRUCTURED_POINTS") =>
            {
                return Err(Error::invalid(format!(
                    "a VTK voxel image is DATASET STRUCTURED_POINTS, not '{line}'"
                )));
            }
            Some("DIMENSIONS") => {
                dims = Some([number(1)?, number(2)?, number(3)?].map(|v| v as usize))
            }
            Some("SPACING") | Some("ASPECT_RATIO") => {
                spacing = Some([number(1)?, number(2)?, number(3)?])
            }
            Some("POINT_DATA") => data_count = Some(number(1)? as usize),
            Some("CELL_DATA") => {
                data_count = Some(number(1)? as usize);
                cell_data = true;
            }
            Some("SCALARS") => {
                sample = Some(match words.get(2).copied().unwrap_or("") {
                    "unsigned_char" | "bit" => Sample::U8,
                    "char" => Sample::I8,
                    "unsigned_short" => Sample::U16,
                    "short" => Sample::I16,
                    "unsigned_int" => Sample::U32,
                    "int" => Sample::I32,
                    "unsigned_long" => Sample::U64,
                    "long" => Sample::I64,
                    "float" => Sample::F32,
                    "double" => Sample::F64,
                    other => {
                        return Err(Error::invalid(format!(
                            "unsupported VTK scalar type '{other}'"
                        )))
                    }
                });
                if words.get(3).is_some_and(|c| *c != "1") {
                    return Err(Error::invalid("a VTK voxel image has one scalar per voxel"));
                }
            }
            Some("LOOKUP_TABLE") => break,
            _ => {}
        }
    }
    let (Some(binary), Some(dims), Some(count), Some(sample)) = (binary, dims, data_count, sample)
    else {
        return Err(Error::invalid(
            "a VTK voxel image needs ASCII or BINARY, DIMENSIONS, POINT_DATA or CELL_DATA, \
             SCALARS and LOOKUP_TABLE lines",
        ));
    };
    let shape = if cell_data {
        dims.map(|d| d.saturating_sub(1))
    } else {
        dims
    };
    let expected = check_shape(shape)?;
    if count != expected {
        return Err(Error::invalid(format!(
            "the VTK data count {count} is not that of the {shape:?} voxels"
        )));
    }
    let voxel_size = match spacing {
        Some([a, b, c]) if (a - b).abs() > 1e-9 * a || (a - c).abs() > 1e-9 * a => {
            return Err(Error::invalid(format!(
                "VTK spacing {a} x {b} x {c}: voxels must be cubes"
            )))
        }
        Some([a, _, _]) => Some(a),
        None => None,
    };
    let data = bytes.get(at..).unwrap_or(&[]);
    let values = if binary {
        samples(data, count, sample, true)?
    } else {
        let text = String::from_utf8_lossy(data);
        let values: Vec<f64> = text
            .split_whitespace()
            .take(count)
            .map(|w| w.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| Error::invalid("a VTK ASCII value is not a number"))?;
        if values.len() < count {
            return Err(Error::invalid(format!(
                "the VTK file holds {} values, fewer than {count}",
                values.len()
            )));
        }
        values
    };
    Ok(RawVolume {
        shape,
        values,
        sample,
        voxel_size,
    })
}

/// A multi-page TIFF stack of grey pages (8, 16, 32 or 64-bit integers or floats, one
/// sample per pixel, uncompressed, deflate or LZW): page k is the z slice k, all pages of
/// one size. TIFF resolution tags are not read: the voxel size comes from the options.
fn read_tiff(bytes: &[u8]) -> Result<RawVolume> {
    use tiff::decoder::{Decoder, DecodingResult};
    let bad = |e: tiff::TiffError| Error::invalid(format!("not a readable TIFF stack: {e}"));
    let mut decoder = Decoder::new(std::io::Cursor::new(bytes)).map_err(bad)?;
    let (nx, ny) = decoder.dimensions().map_err(bad)?;
    let (nx, ny) = (nx as usize, ny as usize);
    let mut values = Vec::new();
    let mut sample = None;
    let mut nz = 0;
    loop {
        let page = decoder.dimensions().map_err(bad)?;
        if page != (nx as u32, ny as u32) {
            return Err(Error::invalid(format!(
                "page {nz} is {} x {} pixels, page 0 {nx} x {ny}: a stack has pages of one size",
                page.0, page.1
            )));
        }
        let colour = decoder.colortype().map_err(bad)?;
        if !matches!(colour, tiff::ColorType::Gray(8 | 16 | 32 | 64)) {
            return Err(Error::invalid(format!(
                "page {nz} is {colour:?}: a voxel stack has grey pages of 8, 16, 32 or 64 bits"
            )));
        }
        let (kind, page_values): (Sample, Vec<f64>) = match decoder.read_image().map_err(bad)? {
            DecodingResult::U8(v) => (Sample::U8, v.into_iter().map(f64::from).collect()),
            DecodingResult::I8(v) => (Sample::I8, v.into_iter().map(f64::from).collect()),
            DecodingResult::U16(v) => (Sample::U16, v.into_iter().map(f64::from).collect()),
            DecodingResult::I16(v) => (Sample::I16, v.into_iter().map(f64::from).collect()),
            DecodingResult::U32(v) => (Sample::U32, v.into_iter().map(f64::from).collect()),
            DecodingResult::I32(v) => (Sample::I32, v.into_iter().map(f64::from).collect()),
            DecodingResult::U64(v) => (Sample::U64, v.into_iter().map(|x| x as f64).collect()),
            DecodingResult::I64(v) => (Sample::I64, v.into_iter().map(|x| x as f64).collect()),
            DecodingResult::F32(v) => (Sample::F32, v.into_iter().map(f64::from).collect()),
            DecodingResult::F64(v) => (Sample::F64, v),
            DecodingResult::F16(v) => (
                Sample::F32,
                v.into_iter().map(|x| f64::from(f32::from(x))).collect(),
            ),
        };
        if sample.is_some_and(|s| s != kind) {
            return Err(Error::invalid(format!(
                "page {nz} holds {kind:?} samples, page 0 {:?}: a stack has one sample type",
                sample.unwrap_or(kind)
            )));
        }
        if page_values.len() != nx * ny {
            return Err(Error::invalid(format!(
                "page {nz} holds {} samples for {nx} x {ny} pixels (one sample per pixel)",
                page_values.len()
            )));
        }
        sample = Some(kind);
        values.extend(page_values);
        nz += 1;
        if !decoder.more_images() {
            break;
        }
        decoder.next_image().map_err(bad)?;
    }
    let shape = [nx, ny, nz];
    check_shape(shape)?;
    Ok(RawVolume {
        shape,
        values,
        sample: sample.unwrap_or(Sample::U8),
        voxel_size: None,
    })
}

/// Writes `image` as a numpy `.npy` file of unsigned bytes (0 matrix, 1 inclusion),
/// shape (nz, ny, nx) in C order: it reads back as the same labels.
pub fn write_npy(path: &Path, image: &VoxelImage) -> Result<()> {
    let [nx, ny, nz] = image.shape;
    let header =
        format!("{{'descr': '|u1', 'fortran_order': False, 'shape': ({nz}, {ny}, {nx}), }}");
    crate::core::io::write_atomic(path, &npy_bytes(&header, &image.labels))
}

/// Writes `image` (voxel side `voxel_size`, m) by the extension of `path`: a numpy
/// `.npy` ([`write_npy`]), a multi-page TIFF stack `.tif`/`.tiff` (8-bit pages, one per z
/// slice, rows at their y index) or a binary VTK structured-points `.vtk` (cell data,
/// unsigned char, with the voxel size as its spacing). Labels are 0 (matrix) and 1
/// (inclusion): each file reads back as the same image.
pub fn write_volume(path: &Path, image: &VoxelImage, voxel_size: f64) -> Result<()> {
    require_positive("voxel size", voxel_size)?;
    let [nx, ny, nz] = image.shape;
    if check_shape(image.shape)? != image.labels.len() {
        return Err(Error::invalid(format!(
            "a voxel image of shape {:?} holds {} labels",
            image.shape,
            image.labels.len()
        )));
    }
    match extension(path).as_str() {
        "npy" => write_npy(path, image),
        "tif" | "tiff" => {
            let mut bytes = std::io::Cursor::new(Vec::new());
            let failed = |e: tiff::TiffError| Error::numerical(format!("TIFF encoding: {e}"));
            let mut encoder = tiff::encoder::TiffEncoder::new(&mut bytes).map_err(failed)?;
            for page in image.labels.chunks(nx * ny) {
                encoder
                    .write_image::<tiff::encoder::colortype::Gray8>(nx as u32, ny as u32, page)
                    .map_err(failed)?;
            }
            crate::core::io::write_atomic(path, bytes.get_ref())
        }
        "vtk" => {
            let mut bytes = format!(
                "# vtk DataFile Version 3.0\ndemhom voxel image (0 matrix, 1 inclusion)\n\
                 BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS {} {} {}\nORIGIN 0 0 0\n\
                 SPACING {voxel_size:e} {voxel_size:e} {voxel_size:e}\nCELL_DATA {}\n\
                 SCALARS phase unsigned_char 1\nLOOKUP_TABLE default\n",
                nx + 1,
                ny + 1,
                nz + 1,
                image.labels.len()
            )
            .into_bytes();
            bytes.extend_from_slice(&image.labels);
            bytes.push(b'\n');
            crate::core::io::write_atomic(path, &bytes)
        }
        other => Err(Error::invalid(format!(
            "{}: a voxel image is written as .npy, .tif or .vtk, not '.{other}'",
            path.display()
        ))),
    }
}

/// A version 1.0 `.npy` file of the header dictionary `header` and the array bytes
/// `data`: magic (6) + version (2) + length (2) + header padded with spaces and ended by
/// a newline so that the data start at a multiple of 64 bytes.
fn npy_bytes(header: &str, data: &[u8]) -> Vec<u8> {
    let mut header = header.to_string();
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image() -> VoxelImage {
        let shape = [5, 4, 3];
        let labels = (0..60)
            .map(|k| u8::from(k % 7 == 0 || k % 5 == 1))
            .collect();
        VoxelImage { shape, labels }
    }

    fn reading(threshold: f64) -> VolumeReading {
        VolumeReading {
            threshold,
            scale: Some(PixelScale::PixelSize(0.5)),
        }
    }

    /// A labels `.npy` written by `write_npy` reads back as the same labels and box.
    #[test]
    fn npy_labels_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scan.npy");
        write_npy(&path, &image()).unwrap();
        let read = read_volume(&path, &reading(0.5)).unwrap();
        assert_eq!(read.image, image());
        assert_eq!(read.periods, [2.5, 2.0, 1.5]);
    }

    /// The three formats agree on one grey-level volume: a raw 16-bit big-endian file, an
    /// ASCII VTK with its spacing, a binary VTK of cell data and a float `.npy` in
    /// Fortran order; grey levels split at the threshold.
    #[test]
    fn raw_vtk_and_npy_read_the_same_grey_volume() {
        let dir = tempfile::tempdir().unwrap();
        let [nx, ny, nz] = [4usize, 3, 2];
        let grey = |x: usize, y: usize, z: usize| (x + 2 * y + 3 * z) as f64 / 13.0;
        let mut flat = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    flat.push(grey(x, y, z));
                }
            }
        }
        let expected: Vec<u8> = flat.iter().map(|&g| u8::from(g >= 0.4)).collect();
        // Raw uint16, big-endian, with a sidecar that gives the voxel size.
        let raw = dir.path().join("scan.raw");
        let words: Vec<u8> = flat
            .iter()
            .flat_map(|g| ((g * 65535.0).round() as u16).to_be_bytes())
            .collect();
        std::fs::write(&raw, words).unwrap();
        std::fs::write(
            dir.path().join("scan.raw.json"),
            r#"{"shape": [4, 3, 2], "type": "uint16", "byte_order": "big", "voxel_size": 0.25}"#,
        )
        .unwrap();
        let own_size = VolumeReading {
            threshold: 0.4,
            scale: None,
        };
        let a = read_volume(&raw, &own_size).unwrap();
        assert_eq!(a.image.labels, expected);
        assert_eq!(a.periods, [1.0, 0.75, 0.5]);
        // ASCII VTK of point data, float.
        let vtk = dir.path().join("scan.vtk");
        let mut text = String::from(
            "# vtk DataFile Version 3.0\ntest\nASCII\nDATASET STRUCTURED_POINTS\n\
             DIMENSIONS 4 3 2\nORIGIN 0 0 0\nSPACING 0.25 0.25 0.25\nPOINT_DATA 24\n\
             SCALARS phase float 1\nLOOKUP_TABLE default\n",
        );
        for g in &flat {
            text.push_str(&format!("{g} "));
        }
        std::fs::write(&vtk, text).unwrap();
        let b = read_volume(&vtk, &own_size).unwrap();
        assert_eq!(b, a);
        // Binary VTK of cell data, unsigned char grey levels.
        let cells = dir.path().join("cells.vtk");
        let mut bytes = b"# vtk DataFile Version 3.0\ntest\nBINARY\nDATASET STRUCTURED_POINTS\n\
             DIMENSIONS 5 4 3\nSPACING 0.25 0.25 0.25\nCELL_DATA 24\n\
             SCALARS phase unsigned_char\nLOOKUP_TABLE default\n"
            .to_vec();
        bytes.extend(flat.iter().map(|g| (g * 255.0).round() as u8));
        std::fs::write(&cells, bytes).unwrap();
        let c = read_volume(&cells, &own_size).unwrap();
        assert_eq!(c, a);
        // Float64 .npy in Fortran order (z fastest), voxel size from the reading.
        let npy = dir.path().join("scan.npy");
        let mut data = Vec::new();
        for x in 0..nx {
            for y in 0..ny {
                for z in 0..nz {
                    data.extend_from_slice(&grey(x, y, z).to_le_bytes());
                }
            }
        }
        let header = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3, 4), }";
        std::fs::write(&npy, npy_bytes(header, &data)).unwrap();
        let d = read_volume(
            &npy,
            &VolumeReading {
                threshold: 0.4,
                scale: Some(PixelScale::CellWidth(1.0)),
            },
        )
        .unwrap();
        assert_eq!(d, a);
        // A TIFF stack of 16-bit pages, one z slice per page, y the row index.
        let tif = dir.path().join("scan.tif");
        let mut file = std::fs::File::create(&tif).unwrap();
        let mut encoder = tiff::encoder::TiffEncoder::new(&mut file).unwrap();
        for z in 0..nz {
            let page: Vec<u16> = (0..ny)
                .flat_map(|y| (0..nx).map(move |x| (grey(x, y, z) * 65535.0).round() as u16))
                .collect();
            encoder
                .write_image::<tiff::encoder::colortype::Gray16>(nx as u32, ny as u32, &page)
                .unwrap();
        }
        drop(file);
        let e = read_volume(
            &tif,
            &VolumeReading {
                threshold: 0.4,
                scale: Some(PixelScale::PixelSize(0.25)),
            },
        )
        .unwrap();
        assert_eq!(e, a);
    }

    /// Every written format reads back as the same box: labels, shape and (VTK) size.
    #[test]
    fn written_volumes_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let image = image();
        let sized = VolumeReading {
            threshold: 0.5,
            scale: Some(PixelScale::PixelSize(0.5)),
        };
        for name in ["box.npy", "box.tif", "box.vtk"] {
            let path = dir.path().join(name);
            write_volume(&path, &image, 0.5).unwrap();
            let back = read_volume(&path, &sized).unwrap();
            assert_eq!(back.image, image, "{name}");
            assert_eq!(back.periods, [2.5, 2.0, 1.5], "{name}");
        }
        let own_size = VolumeReading {
            threshold: 0.5,
            scale: None,
        };
        let vtk = read_volume(&dir.path().join("box.vtk"), &own_size).unwrap();
        assert_eq!(vtk.periods, [2.5, 2.0, 1.5]);
        let message = write_volume(&dir.path().join("box.png"), &image, 0.5)
            .unwrap_err()
            .to_string();
        assert!(message.contains(".npy, .tif or .vtk"), "{message}");
    }

    /// Bad files get clear errors: no sidecar, a size mismatch, a 2D array, no voxel
    /// size, wide integers that are not labels.
    #[test]
    fn bad_voxel_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let raw = dir.path().join("lone.raw");
        std::fs::write(&raw, [0u8; 8]).unwrap();
        let message = read_volume(&raw, &reading(0.5)).unwrap_err().to_string();
        assert!(message.contains("sidecar"), "{message}");
        std::fs::write(
            dir.path().join("lone.json"),
            r#"{"shape": [2, 2, 3], "type": "uint8"}"#,
        )
        .unwrap();
        let message = read_volume(&raw, &reading(0.5)).unwrap_err().to_string();
        assert!(message.contains("needs 12"), "{message}");
        std::fs::write(
            dir.path().join("lone.json"),
            r#"{"shape": [2, 2, 1], "type": "int32"}"#,
        )
        .unwrap();
        std::fs::write(&raw, [7u8; 16]).unwrap();
        let message = read_volume(&raw, &reading(0.5)).unwrap_err().to_string();
        assert!(message.contains("labels"), "{message}");
        let npy = dir.path().join("flat.npy");
        let header = "{'descr': '|u1', 'fortran_order': False, 'shape': (3, 4), }";
        std::fs::write(&npy, npy_bytes(header, &[0u8; 12])).unwrap();
        let message = read_volume(&npy, &reading(0.5)).unwrap_err().to_string();
        assert!(message.contains("3D array"), "{message}");
        let labels = dir.path().join("labels.npy");
        write_npy(&labels, &image()).unwrap();
        let no_size = VolumeReading {
            threshold: 0.5,
            scale: None,
        };
        let message = read_volume(&labels, &no_size).unwrap_err().to_string();
        assert!(message.contains("--pixel-size"), "{message}");
    }
}
