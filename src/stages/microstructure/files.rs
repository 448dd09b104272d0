//! Microstructure files: circles as CSV or JSON, segmented images as PNG or PNM.
//!
//! Lengths in every file are in m. Every reader validates the cell it returns
//! ([`PeriodicCell::validate`]), so an overlapping pair of circles, a circle larger than
//! the cell or an image with a single phase is refused with the file's path in the
//! message; an unreadable, empty or malformed file is an error too, never a panic.
//!
//! # Circles, CSV (`FILE.csv`)
//!
//! Lines starting with `#` are comments; blank lines are skipped; fields are separated
//! by commas and may be padded with spaces. First the header `lx,ly` and one row with
//! the cell periods, then the header `x,y,r` and one row per circle (centre and radius):
//!
//! ```text
//! # a 1 mm square cell with two fibres
//! lx,ly
//! 0.001,0.001
//! x,y,r
//! 0.00025,0.00025,0.0001
//! 0.00075,0.00075,0.0001
//! ```
//!
//! # Circles, JSON (`FILE.json`)
//!
//! The serde form of [`PeriodicCell`]: an object with the periods `lx`, `ly` and either
//! `circles`, a list of `{"centre": [x, y], "radius": r}`, or `image`,
//! `{"nx": .., "ny": .., "labels": [..]}` (row-major from the bottom row, 0 matrix,
//! 1 inclusion). No other key is accepted.
//!
//! ```text
//! {"lx": 0.001, "ly": 0.001,
//!  "circles": [{"centre": [0.00025, 0.00025], "radius": 0.0001}]}
//! ```
//!
//! # Segmented images (`FILE.png`, `FILE.pgm`, `.pbm`, `.ppm`, `.pnm`, `.pam`)
//!
//! Any PNG or PNM image the `image` crate decodes, 8 or 16 bits; colour is converted to
//! its luma. A pixel's grey level is its sample over the full scale of the format (0
//! black, 1 white; a PNM maxval below full scale is rescaled by the decoder; in a PBM,
//! bit 0 is white). Pixels whose grey level is at or above the threshold are
//! inclusion, the others matrix ([`ImageReading::threshold`]). The first row of the file
//! is the top of the cell (y = Ly). Pixels are square, of the size given by
//! [`PixelScale`].

use std::path::Path;

use crate::core::error::{require_positive, Error, Result};
use crate::core::io::write_atomic;
use crate::core::microstructure::{Circle, PeriodicCell, PhaseImage, Phases, INCLUSION, MATRIX};

/// The size of the square pixels of an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PixelScale {
    /// Side of one pixel (m): Lx = nx s, Ly = ny s.
    PixelSize(f64),
    /// Width Lx of the cell (m), the side of the cell for a square image:
    /// Ly = Lx ny / nx.
    CellWidth(f64),
}

/// How a segmented image is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageReading {
    /// Grey level in (0, 1] (fraction of white) from which a pixel is inclusion:
    /// inclusion when grey >= threshold, matrix below. 0.5 splits a black-and-white
    /// image with white fibres.
    pub threshold: f64,
    /// The pixel size.
    pub scale: PixelScale,
}

/// The file kinds the readers know, from the file extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// `.csv`: circles.
    Csv,
    /// `.json`: the serde form of [`PeriodicCell`].
    Json,
    /// `.png`, `.pgm`, `.pbm`, `.ppm`, `.pnm`, `.pam`: a segmented image.
    Image,
}

impl FileKind {
    /// The kind of `path` from its extension, or an error naming the known ones.
    pub fn of(path: &Path) -> Result<FileKind> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "csv" => Ok(FileKind::Csv),
            "json" => Ok(FileKind::Json),
            "png" | "pgm" | "pbm" | "ppm" | "pnm" | "pam" => Ok(FileKind::Image),
            _ => Err(Error::invalid(format!(
                "{}: unknown microstructure file kind '.{ext}': expected .csv, .json, .png \
                 or a PNM image (.pgm, .pbm, .ppm, .pnm, .pam)",
                path.display()
            ))),
        }
    }
}

/// Reads the microstructure in `path`, by its extension ([`FileKind`]); `image` says how
/// to read a segmented image and is required for one.
pub fn read(path: &Path, image: Option<&ImageReading>) -> Result<PeriodicCell> {
    match FileKind::of(path)? {
        FileKind::Csv => read_csv(path),
        FileKind::Json => read_json(path),
        FileKind::Image => match image {
            Some(reading) => read_image(path, reading),
            None => Err(Error::invalid(format!(
                "{}: a segmented image needs a threshold and a pixel size or cell width",
                path.display()
            ))),
        },
    }
}

/// The bytes of `path`, or an error when it cannot be read or is empty.
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::invalid(format!("{}: empty file", path.display())));
    }
    Ok(bytes)
}

/// `result` with the path prefixed to an invalid-input message.
fn in_file<T>(path: &Path, result: Result<T>) -> Result<T> {
    result.map_err(|e| match e {
        Error::InvalidInput(m) => Error::invalid(format!("{}: {m}", path.display())),
        other => other,
    })
}

/// Reads a CSV file of circles (format in the module documentation).
pub fn read_csv(path: &Path) -> Result<PeriodicCell> {
    let bytes = read_bytes(path)?;
    let cell = in_file(path, parse_csv(&bytes))?;
    in_file(path, cell.validate())?;
    Ok(cell)
}

fn parse_csv(bytes: &[u8]) -> Result<PeriodicCell> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| Error::invalid(format!("not a readable CSV: {e}")))?;
        let line = record.position().map_or(0, |p| p.line());
        let fields: Vec<String> = record.iter().map(str::to_owned).collect();
        if fields.iter().all(|f| f.is_empty()) {
            continue;
        }
        rows.push((line, fields));
    }
    let mut rows = rows.into_iter();
    header(rows.next(), &["lx", "ly"], "at the start of the file")?;
    let Some((line, periods)) = rows.next() else {
        return Err(Error::invalid(
            "no row of cell periods after the header `lx,ly`",
        ));
    };
    let [lx, ly] = numbers::<2>(line, &periods, &["lx", "ly"])?;
    header(rows.next(), &["x", "y", "r"], "after the cell periods")?;
    let mut circles = Vec::new();
    for (line, fields) in rows {
        let [x, y, r] = numbers::<3>(line, &fields, &["x", "y", "r"])?;
        circles.push(Circle {
            centre: [x, y],
            radius: r,
        });
    }
    if circles.is_empty() {
        return Err(Error::invalid("no circle row after the header `x,y,r`"));
    }
    Ok(PeriodicCell::with_circles(lx, ly, circles))
}

/// Checks that `row` (line number, fields) is the header `names`; `place` says where it
/// was expected.
fn header(row: Option<(u64, Vec<String>)>, names: &[&str], place: &str) -> Result<()> {
    match row {
        None => Err(Error::invalid(format!(
            "no header `{}` {place}: the file holds the header `lx,ly`, one row of cell \
             periods, then the header `x,y,r` and one row per circle",
            names.join(",")
        ))),
        Some((line, fields)) if fields != names => Err(Error::invalid(format!(
            "line {line}: expected the header `{}`, got `{}`",
            names.join(","),
            fields.join(",")
        ))),
        Some(_) => Ok(()),
    }
}

/// The `N` numbers of a CSV row named `names`.
fn numbers<const N: usize>(line: u64, fields: &[String], names: &[&str; N]) -> Result<[f64; N]> {
    if fields.len() != N {
        return Err(Error::invalid(format!(
            "line {line}: expected {N} columns `{}`, got {}: `{}`",
            names.join(","),
            fields.len(),
            fields.join(",")
        )));
    }
    let mut out = [0.0; N];
    for (k, (field, name)) in fields.iter().zip(names).enumerate() {
        out[k] = field.parse::<f64>().map_err(|_| {
            Error::invalid(format!(
                "line {line}: column {name}: '{field}' is not a number"
            ))
        })?;
    }
    Ok(out)
}

/// Writes a cell of circles as CSV (format in the module documentation; numbers in the
/// shortest form that reads back to the same `f64`). An image cell is refused.
pub fn write_csv(path: &Path, cell: &PeriodicCell) -> Result<()> {
    let Phases::Circles(circles) = &cell.phases else {
        return Err(Error::invalid(format!(
            "{}: only a cell of circles is written as CSV (write an image as PNG or PGM)",
            path.display()
        )));
    };
    let mut text = format!("lx,ly\n{},{}\nx,y,r\n", cell.lx, cell.ly);
    for c in circles {
        text.push_str(&format!("{},{},{}\n", c.centre[0], c.centre[1], c.radius));
    }
    write_atomic(path, text.as_bytes())
}

/// Reads a JSON microstructure (the serde form of [`PeriodicCell`]).
pub fn read_json(path: &Path) -> Result<PeriodicCell> {
    let bytes = read_bytes(path)?;
    let cell = in_file(path, parse_json(&bytes))?;
    in_file(path, cell.validate())?;
    Ok(cell)
}

fn parse_json(bytes: &[u8]) -> Result<PeriodicCell> {
    let value: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| Error::invalid(format!("not JSON: {e}")))?;
    let Some(object) = value.as_object() else {
        return Err(Error::invalid(
            "expected a JSON object with `lx`, `ly` and `circles` (or `image`)",
        ));
    };
    if let Some(key) = object
        .keys()
        .find(|k| !["lx", "ly", "circles", "image"].contains(&k.as_str()))
    {
        return Err(Error::invalid(format!(
            "unknown key `{key}`: expected `lx`, `ly` and `circles` (or `image`)"
        )));
    }
    for key in ["lx", "ly"] {
        if !object.contains_key(key) {
            return Err(Error::invalid(format!("missing key `{key}` (m)")));
        }
    }
    match (object.contains_key("circles"), object.contains_key("image")) {
        (true, true) => {
            return Err(Error::invalid(
                "both `circles` and `image`: a cell holds one or the other",
            ))
        }
        (false, false) => return Err(Error::invalid("no `circles` (nor `image`)")),
        _ => {}
    }
    serde_json::from_value(value).map_err(|e| Error::invalid(format!("bad microstructure: {e}")))
}

/// Writes a cell as JSON (its serde form; numbers read back to the same `f64`).
pub fn write_json(path: &Path, cell: &PeriodicCell) -> Result<()> {
    let text = serde_json::to_string_pretty(cell)
        .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
    write_atomic(path, text.as_bytes())
}

/// Reads a segmented image (format in the module documentation).
pub fn read_image(path: &Path, reading: &ImageReading) -> Result<PeriodicCell> {
    if !(reading.threshold.is_finite() && reading.threshold > 0.0 && reading.threshold <= 1.0) {
        return Err(Error::invalid(format!(
            "image threshold must lie in (0, 1] (fraction of white), got {}",
            reading.threshold
        )));
    }
    match reading.scale {
        PixelScale::PixelSize(s) => require_positive("pixel size", s)?,
        PixelScale::CellWidth(w) => require_positive("cell width", w)?,
    }
    let bytes = read_bytes(path)?;
    let decoded = image::ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?
        .decode()
        .map_err(|e| {
            Error::invalid(format!(
                "{}: not a readable PNG or PNM image: {e}",
                path.display()
            ))
        })?;
    let grey = decoded.to_luma16();
    let (nx, ny) = (grey.width() as usize, grey.height() as usize);
    if nx == 0 || ny == 0 {
        return Err(Error::invalid(format!(
            "{}: the image is empty ({nx} x {ny} pixels)",
            path.display()
        )));
    }
    // The grey level as one correctly rounded division, so that an 8-bit sample k,
    // widened to 257 k, gives the same f64 as k / 255 and a threshold of k / 255 selects
    // exactly the samples >= k.
    let full_scale = f64::from(u16::MAX);
    let mut labels = vec![MATRIX; nx * ny];
    for (column, row, pixel) in grey.enumerate_pixels() {
        if f64::from(pixel.0[0]) / full_scale >= reading.threshold {
            // File rows run top-down; the phase image's from the bottom.
            let j = ny - 1 - row as usize;
            labels[j * nx + column as usize] = INCLUSION;
        }
    }
    let (lx, ly) = match reading.scale {
        PixelScale::PixelSize(s) => (nx as f64 * s, ny as f64 * s),
        PixelScale::CellWidth(w) => (w, w * ny as f64 / nx as f64),
    };
    let cell = PeriodicCell::with_image(lx, ly, PhaseImage { nx, ny, labels });
    in_file(path, cell.validate())?;
    Ok(cell)
}

/// Writes a phase image as an 8-bit grey image, inclusion white (255) and matrix black
/// (0), top row first, in the format of the extension of `path` (`.png` or a PNM
/// extension; `.pgm` for the binary PGM). It reads back with any threshold in (0, 1].
pub fn write_image(path: &Path, image: &PhaseImage) -> Result<()> {
    let format = image::ImageFormat::from_path(path).map_err(|_| {
        Error::invalid(format!(
            "{}: an image is written as .png or .pgm",
            path.display()
        ))
    })?;
    if image.nx == 0 || image.ny == 0 || image.labels.len() != image.nx * image.ny {
        return Err(Error::invalid(format!(
            "{}: cannot write an image of {} x {} pixels with {} labels",
            path.display(),
            image.nx,
            image.ny,
            image.labels.len()
        )));
    }
    let (nx, ny) = (image.nx, image.ny);
    let mut grey = Vec::with_capacity(nx * ny);
    for row in 0..ny {
        let j = ny - 1 - row;
        grey.extend(image.labels[j * nx..(j + 1) * nx].iter().map(|&l| {
            if l == INCLUSION {
                255u8
            } else {
                0
            }
        }));
    }
    let buffer = image::GrayImage::from_raw(nx as u32, ny as u32, grey)
        .ok_or_else(|| Error::invalid(format!("{}: image too large", path.display())))?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    buffer
        .write_to(&mut bytes, format)
        .map_err(|e| Error::invalid(format!("{}: cannot encode the image: {e}", path.display())))?;
    write_atomic(path, &bytes.into_inner())
}
