//! PNG figures with an embedded font (no system fonts needed), written atomically.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::core::error::{Error, Result};

static FONT: Once = Once::new();

/// Registers the embedded DejaVu Sans as `sans-serif` (once per process).
pub fn ensure_font() {
    FONT.call_once(|| {
        // The font is a valid TrueType file shipped in assets/; registration cannot fail.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        );
    });
}

/// Converts any plotting error into [`Error::Numerical`] with context.
pub fn plot_err<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> Error + '_ {
    move |e| Error::numerical(format!("plotting {what}: {e}"))
}

/// Draws a `width` x `height` PNG with `draw` and writes it to `path` atomically
/// (rendered to a temporary file in the same folder, then renamed).
pub fn save_png<F>(path: &Path, width: u32, height: u32, draw: F) -> Result<()>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
{
    ensure_font();
    // The suffix keeps the extension that selects the PNG encoder.
    let tmp = crate::core::io::temporary_beside(path, ".png")?;
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(plot_err(&path.display().to_string()))?;
        draw(&root)?;
        root.present()
            .map_err(plot_err(&path.display().to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
