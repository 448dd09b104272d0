//! PNG figures with an embedded font (no system fonts needed), written atomically.

use std::path::Path;
use std::sync::{Once, OnceLock};

use ab_glyph::{Font, FontRef, ScaleFont};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

use crate::core::error::{Error, Result};

static FONT: Once = Once::new();

/// The embedded font file.
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded DejaVu Sans as `sans-serif` (once per process).
pub fn ensure_font() {
    FONT.call_once(|| {
        // The font is a valid TrueType file shipped in assets/; registration cannot fail.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

/// The backend of every figure: the bitmap backend with its own text drawing.
pub type Canvas<'a> = TextBackend<BitMapBackend<'a>>;

/// A drawing backend that delegates everything to `B` except text, which it draws with
/// the embedded font placing each glyph at its pen position plus its left side bearing.
/// (plotters' ab_glyph text drawing puts each glyph's ink box at the pen position,
/// dropping the bearing: glyphs with a wide bearing, like F or M, are drawn too far left
/// and the gap after them looks like a space, "FF T" for "FFT".) The text box is the one
/// plotters measures (sum of advances and kerning), so layouts are unchanged.
pub struct TextBackend<B> {
    inner: B,
}

impl<B: DrawingBackend> TextBackend<B> {
    /// Wraps `inner`.
    pub fn new(inner: B) -> Self {
        TextBackend { inner }
    }
}

/// The parsed embedded font, `None` if it cannot be parsed (plotters then draws the text).
fn glyph_font() -> Option<&'static FontRef<'static>> {
    static PARSED: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    PARSED
        .get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
        .as_ref()
}

impl<B: DrawingBackend> DrawingBackend for TextBackend<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.present()
    }
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }
    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> std::result::Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        self.inner.estimate_text_size(text, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> std::result::Result<(), DrawingErrorKind<B::ErrorType>> {
        let color = style.color();
        let font = match glyph_font() {
            Some(font) if style.family().as_str() == "sans-serif" => font,
            _ => return self.inner.draw_text(text, style, pos),
        };
        if color.alpha == 0.0 {
            return Ok(());
        }
        // The anchor offsets of plotters' own text drawing, on the box it measures.
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -(max_x - min_x),
            HPos::Center => -(max_x - min_x) / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -(max_y - min_y) / 2,
            VPos::Bottom => -(max_y - min_y),
        };
        let transform = style.transform();
        let (w, h) = self.inner.get_size();
        let size = style.size() as f32;
        let scaled = font.as_scaled(size);
        let mut pen = 0f32;
        let mut previous = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = previous {
                pen += scaled.kern(p, id);
            }
            previous = Some(id);
            let glyph = id.with_scale_and_position(size, ab_glyph::point(pen, 0.0));
            pen += scaled.h_advance(id);
            let Some(outline) = scaled.outline_glyph(glyph) else {
                continue;
            };
            // The ink box from the pen position; baseline at half the size below the
            // top of the text box, as plotters places it.
            let bounds = outline.px_bounds();
            let x0 = bounds.min.x as i32 + dx - min_x;
            let y0 = (size / 2.0 + bounds.min.y) as i32 + dy - min_y;
            let mut result = Ok(());
            outline.draw(|x, y, coverage| {
                if result.is_err() || coverage <= 0.0 {
                    return;
                }
                let (tx, ty) = transform.transform(x0 + x as i32, y0 + y as i32);
                let (px, py) = (pos.0 + tx, pos.1 + ty);
                if px >= 0 && px < w as i32 && py >= 0 && py < h as i32 {
                    result = self
                        .inner
                        .draw_pixel((px, py), color.mix(f64::from(coverage)));
                }
            });
            result?;
        }
        Ok(())
    }
}

/// Converts any plotting error into [`Error::Numerical`] with context.
pub fn plot_err<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> Error + '_ {
    move |e| Error::numerical(format!("plotting {what}: {e}"))
}

/// Draws a `width` x `height` PNG with `draw` and writes it to `path` atomically
/// (rendered to a temporary file in the same folder, then renamed).
pub fn save_png<F>(path: &Path, width: u32, height: u32, draw: F) -> Result<()>
where
    F: FnOnce(&DrawingArea<Canvas<'_>, Shift>) -> Result<()>,
{
    ensure_font();
    // The suffix keeps the extension that selects the PNG encoder.
    let tmp = crate::core::io::temporary_beside(path, ".png")?;
    {
        let root = TextBackend::new(BitMapBackend::new(&tmp, (width, height))).into_drawing_area();
        root.fill(&WHITE)
            .map_err(plot_err(&path.display().to_string()))?;
        draw(&root)?;
        root.present()
            .map_err(plot_err(&path.display().to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
