//! Renders a [`Figure`] (plain data) to a PNG file: panels side by side (or stacked),
//! each a chart with linear or logarithmic axes, its layers drawn in order, a legend of
//! the labelled layers and an optional colour bar.

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::core::error::Result;
use crate::core::figure::{ColourBar, Corner, Figure, Layer, Marker, Panel, Rgb};
use crate::report::plot::{plot_err, save_png, Canvas};

type Area<'a> = DrawingArea<Canvas<'a>, Shift>;

/// Width of the colour-bar strip at the right of a panel (pixels).
const BAR_WIDTH: u32 = 180;
/// Height of the figure heading (pixels).
const HEADING: u32 = 60;

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Draws `figure` into `out/figure.file` (atomically) and returns the path.
pub fn render(figure: &Figure, out: &Path) -> Result<PathBuf> {
    let path = out.join(&figure.file);
    let err = plot_err(&figure.file);
    save_png(&path, figure.width, figure.height, |root| {
        let body = match &figure.title {
            Some(title) => {
                let (head, body) = root.split_vertically(HEADING);
                head.draw_text(
                    title,
                    &("sans-serif", 26).into_font().color(&BLACK),
                    (24, 18),
                )
                .map_err(&err)?;
                body
            }
            None => root.clone(),
        };
        let n = figure.panels.len().max(1);
        let areas = if figure.stacked {
            body.split_evenly((n, 1))
        } else {
            body.split_evenly((1, n))
        };
        for (panel, area) in figure.panels.iter().zip(&areas) {
            draw_panel(panel, area)?;
        }
        Ok(())
    })?;
    Ok(path)
}

/// Draws every figure of `figures` into `out` (in parallel) and returns the paths.
pub fn render_all(figures: &[Figure], out: &Path) -> Result<Vec<PathBuf>> {
    use rayon::prelude::*;
    figures.par_iter().map(|f| render(f, out)).collect()
}

fn draw_panel(panel: &Panel, area: &Area<'_>) -> Result<()> {
    let chart_area = match &panel.colour_bar {
        Some(bar) => {
            let width = area.dim_in_pixel().0;
            let (left, right) = area.split_horizontally(width.saturating_sub(BAR_WIDTH));
            draw_colour_bar(bar, &right)?;
            left
        }
        None => area.clone(),
    };
    let (x, y) = (&panel.x, &panel.y);
    match (x.log, y.log) {
        (false, false) => chart(panel, &chart_area, x.lo..x.hi, y.lo..y.hi),
        (true, false) => chart(panel, &chart_area, (x.lo..x.hi).log_scale(), y.lo..y.hi),
        (false, true) => chart(panel, &chart_area, x.lo..x.hi, (y.lo..y.hi).log_scale()),
        (true, true) => chart(
            panel,
            &chart_area,
            (x.lo..x.hi).log_scale(),
            (y.lo..y.hi).log_scale(),
        ),
    }
}

/// The label of a tick on a log axis: only the ticks at 1, 2 and 5 times a power of ten
/// are labelled (a log axis spanning less than two decades gets a tick at every integer
/// multiple, whose labels would overlap), in the shortest of plain and exponent form.
fn log_tick_label(v: &f64) -> String {
    if !(v.is_finite() && *v > 0.0) {
        return String::new();
    }
    let exponent = v.log10().floor();
    let mantissa = v / 10f64.powf(exponent);
    let lead = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| (mantissa / m - 1.0).abs() < 1e-6);
    let Some(lead) = lead else {
        return String::new();
    };
    let value = lead * 10f64.powf(exponent);
    let plain = if (1e-3..1e6).contains(&value) {
        let text = format!("{value:.3}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        String::new()
    };
    let exp = format!("{value:e}");
    if plain.is_empty() || plain.len() > exp.len() {
        exp
    } else {
        plain
    }
}

fn position(corner: Corner) -> SeriesLabelPosition {
    match corner {
        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
        Corner::UpperRight => SeriesLabelPosition::UpperRight,
        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        Corner::LowerRight => SeriesLabelPosition::LowerRight,
    }
}

fn chart<X, Y>(panel: &Panel, area: &Area<'_>, x: X, y: Y) -> Result<()>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = plot_err(&panel.caption);
    let mut chart = if panel.axes {
        ChartBuilder::on(area)
            .caption(&panel.caption, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)
            .map_err(&err)?
    } else {
        // A map: the caption in a 40-pixel strip, then the data area with fixed margins
        // (10 above and below, 35 at the sides).
        let (strip, body) = area.split_vertically(40);
        strip
            .draw_text(
                &panel.caption,
                &("sans-serif", 22).into_font().color(&BLACK),
                (36, 8),
            )
            .map_err(&err)?;
        ChartBuilder::on(&body)
            .margin_top(10)
            .margin_bottom(10)
            .margin_left(35)
            .margin_right(35)
            .build_cartesian_2d(x, y)
            .map_err(&err)?
    };
    if panel.axes {
        let mut mesh = chart.configure_mesh();
        mesh.disable_mesh()
            .x_desc(&panel.x.label)
            .y_desc(&panel.y.label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15));
        if panel.x.log {
            mesh.x_label_formatter(&log_tick_label);
        }
        if panel.y.log {
            mesh.y_label_formatter(&log_tick_label);
        }
        mesh.draw().map_err(&err)?;
    }
    let mut labelled = false;
    for layer in &panel.layers {
        match layer {
            Layer::Polygons {
                rings,
                fills,
                outline,
            } => {
                for (ring, fill) in rings.iter().zip(fills) {
                    fill_ring(&mut chart, ring, *fill, *outline, &panel.caption)?;
                }
            }
            Layer::Disks {
                centres,
                radii,
                fills,
                outline,
            } => {
                for ((c, r), fill) in centres.iter().zip(radii).zip(fills) {
                    let ring = crate::core::figure::circle(*c, *r, 40);
                    fill_ring(&mut chart, &ring, *fill, *outline, &panel.caption)?;
                }
            }
            Layer::Line {
                label,
                points,
                colour,
                width,
            } => {
                let style = rgb(*colour).stroke_width(*width);
                let pts: Vec<(f64, f64)> = points.iter().map(|p| (p[0], p[1])).collect();
                let drawn = chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(&err)?;
                if let Some(label) = label {
                    labelled = true;
                    drawn
                        .label(label)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
            Layer::Markers {
                label,
                points,
                colour,
                size,
                shape,
            } => {
                let colour = rgb(*colour);
                let size = *size as i32;
                let pts = points.iter().map(|p| (p[0], p[1]));
                let drawn = match shape {
                    Marker::Dot => chart
                        .draw_series(pts.map(|p| Circle::new(p, size, colour.filled())))
                        .map_err(&err)?,
                    Marker::Cross => chart
                        .draw_series(pts.map(|p| Cross::new(p, size, colour.stroke_width(2))))
                        .map_err(&err)?,
                };
                if let Some(label) = label {
                    labelled = true;
                    drawn
                        .label(label)
                        .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
                }
            }
        }
    }
    if let (true, Some(corner)) = (labelled, panel.legend) {
        chart
            .configure_series_labels()
            .position(position(corner))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(&err)?;
    }
    Ok(())
}

/// Fills the polygon `ring` (data coordinates) with `fill` and, when given, draws its
/// closed outline in `outline`.
fn fill_ring<X, Y>(
    chart: &mut ChartContext<'_, Canvas<'_>, Cartesian2d<X, Y>>,
    ring: &[[f64; 2]],
    fill: Rgb,
    outline: Option<Rgb>,
    what: &str,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let err = plot_err(what);
    let mut pts: Vec<(f64, f64)> = ring.iter().map(|p| (p[0], p[1])).collect();
    chart
        .draw_series(std::iter::once(Polygon::new(
            pts.clone(),
            rgb(fill).filled(),
        )))
        .map_err(&err)?;
    if let Some(line) = outline {
        if let (Some(&first), Some(&last)) = (pts.first(), pts.last()) {
            if first != last {
                pts.push(first);
            }
        }
        chart
            .draw_series(std::iter::once(PathElement::new(pts, rgb(line))))
            .map_err(&err)?;
    }
    Ok(())
}

fn draw_colour_bar(bar: &ColourBar, area: &Area<'_>) -> Result<()> {
    let err = plot_err(&bar.label);
    let span = if bar.hi > bar.lo {
        bar.hi - bar.lo
    } else {
        1.0
    };
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(45)
        .margin_right(20)
        .y_label_area_size(100)
        .build_cartesian_2d(0.0..1.0, bar.lo..(bar.lo + span))
        .map_err(&err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&bar.label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .y_label_formatter(&|v| format!("{v:.2e}"))
        .draw()
        .map_err(&err)?;
    let steps = 100;
    chart
        .draw_series((0..steps).map(|k| {
            let a = bar.lo + span * k as f64 / steps as f64;
            let b = bar.lo + span * (k + 1) as f64 / steps as f64;
            let s = (k as f64 + 0.5) / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], rgb(bar.scale.colour(s)).filled())
        }))
        .map_err(&err)?;
    Ok(())
}

#[cfg(test)]
mod log_label_tests {
    use super::log_tick_label;

    #[test]
    fn only_one_two_five_times_a_power_of_ten_are_labelled() {
        for (v, label) in [
            (100.0, "100"),
            (1000.0, "1e3"),
            (2000.0, "2e3"),
            (3000.0, ""),
            (50000.0, "5e4"),
            (1e6, "1e6"),
            (0.01, "0.01"),
            (2e-5, "2e-5"),
            (7e-5, ""),
            (0.0, ""),
        ] {
            assert_eq!(log_tick_label(&v), label, "{v}");
        }
    }
}
