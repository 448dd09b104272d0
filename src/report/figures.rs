//! PNG plots of the comparison tables: value versus contrast on a log axis, one line per
//! method; a lower panel of relative differences to the reference row; the Young modulus
//! in the two panels of the paper's Fig. 8 (c <= 1 and c >= 1).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::core::error::Result;
use crate::core::plot::{plot_err, save_png};
use crate::report::tables::Table;

/// A distinct colour per row index.
pub fn series_colour(k: usize) -> RGBColor {
    const PALETTE: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    PALETTE[k % PALETTE.len()]
}

/// Points (contrast, y) of a row inside [c_lo, c_hi].
fn points(contrasts: &[f64], values: &[Option<f64>], c_lo: f64, c_hi: f64) -> Vec<(f64, f64)> {
    contrasts
        .iter()
        .zip(values)
        .filter_map(|(&c, v)| v.map(|v| (c, v)))
        .filter(|(c, _)| *c >= c_lo && *c <= c_hi)
        .collect()
}

/// A named line with its colour index.
type Series = (String, usize, Vec<(f64, f64)>);

fn y_range(series: &[Series]) -> (f64, f64) {
    let ys = series.iter().flat_map(|(_, _, p)| p.iter().map(|q| q.1));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-6 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// One log-x panel with a line and markers per series and a legend.
fn panel(
    area: &DrawingArea<crate::core::plot::Canvas<'_>, Shift>,
    title: &str,
    y_label: &str,
    (c_lo, c_hi): (f64, f64),
    series: &[Series],
) -> Result<()> {
    let err = plot_err(title);
    let (y_lo, y_hi) = y_range(series);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((c_lo..c_hi).log_scale(), y_lo..y_hi)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("contrast c")
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .x_label_formatter(&|x| format!("{x}"))
        .draw()
        .map_err(&err)?;
    for (name, k, pts) in series {
        let colour = series_colour(*k);
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(&err)?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
            .map_err(&err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(&err)?;
    Ok(())
}

/// The rows drawn in the figures: every row but the bounds (`skip`, by label), which
/// would dwarf the estimates; the CSV and Markdown tables keep them.
fn series_of(table: &Table, skip: &[&str], c_lo: f64, c_hi: f64) -> Vec<Series> {
    table
        .rows
        .iter()
        .enumerate()
        .filter(|(_, r)| !skip.contains(&r.label.as_str()))
        .map(|(k, r)| {
            (
                r.label.clone(),
                k,
                points(&table.contrasts, &r.values, c_lo, c_hi),
            )
        })
        .filter(|(_, _, p)| !p.is_empty())
        .collect()
}

fn contrast_span(table: &Table) -> (f64, f64) {
    let lo = table
        .contrasts
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let hi = table
        .contrasts
        .iter()
        .cloned()
        .fold(f64::NEG_INFINITY, f64::max);
    if lo < hi {
        (lo, hi)
    } else {
        (lo / 2.0, lo * 2.0)
    }
}

/// Values versus contrast (top) and relative differences to `reference` (bottom, %).
pub fn plot_table(
    table: &Table,
    reference: Option<&str>,
    skip: &[&str],
    path: &Path,
) -> Result<()> {
    let span = contrast_span(table);
    let label = table.spec.property.label();
    save_png(path, 1000, 900, |root| {
        let (top, bottom) = root.split_vertically(520);
        panel(
            &top,
            table.spec.title,
            label,
            span,
            &series_of(table, skip, span.0, span.1),
        )?;
        if let Some(ref_row) = reference.and_then(|r| table.row(r)) {
            let diffs: Vec<Series> = table
                .rows
                .iter()
                .enumerate()
                .filter(|(_, r)| r.label != ref_row.label && !skip.contains(&r.label.as_str()))
                .map(|(k, r)| {
                    let rel: Vec<Option<f64>> = r
                        .values
                        .iter()
                        .zip(&ref_row.values)
                        .map(|(v, w)| match (v, w) {
                            (Some(v), Some(w)) if *w != 0.0 => Some(100.0 * (v - w) / w),
                            _ => None,
                        })
                        .collect();
                    (
                        r.label.clone(),
                        k,
                        points(&table.contrasts, &rel, span.0, span.1),
                    )
                })
                .filter(|(_, _, p)| !p.is_empty())
                .collect();
            panel(
                &bottom,
                &format!("relative difference to {} (%)", ref_row.label),
                "difference (%)",
                span,
                &diffs,
            )?;
        }
        Ok(())
    })
}

/// The paper's Fig. 8: the table in two panels, c <= 1 (left) and c >= 1 (right).
pub fn plot_two_panels(table: &Table, skip: &[&str], path: &Path) -> Result<()> {
    let (lo, hi) = contrast_span(table);
    let label = table.spec.property.label();
    save_png(path, 1400, 600, |root| {
        let (left, right) = root.split_horizontally(700);
        let (lo, hi) = (lo.min(0.5), hi.max(2.0));
        panel(
            &left,
            "(a) c <= 1",
            label,
            (lo, 1.0),
            &series_of(table, skip, lo, 1.0),
        )?;
        panel(
            &right,
            "(b) c >= 1",
            label,
            (1.0, hi),
            &series_of(table, skip, 1.0, hi),
        )?;
        Ok(())
    })
}
