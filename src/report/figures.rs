//! The figures of the comparison tables: value versus contrast on a log axis, one line
//! per method; a lower panel of relative differences to the reference row; the Young
//! modulus in the two panels of the paper's Fig. 8 (c <= 1 and c >= 1).

use crate::core::figure::{series_colour, Axis, Corner, Figure, Layer, Marker, Panel};
use crate::report::tables::Table;

/// A named line with its colour index.
type Series = (String, usize, Vec<[f64; 2]>);

/// Points (contrast, y) of a row inside [c_lo, c_hi].
fn points(contrasts: &[f64], values: &[Option<f64>], c_lo: f64, c_hi: f64) -> Vec<[f64; 2]> {
    contrasts
        .iter()
        .zip(values)
        .filter_map(|(&c, v)| v.map(|v| [c, v]))
        .filter(|p| p[0] >= c_lo && p[0] <= c_hi)
        .collect()
}

/// One log-x panel with a line and markers per series and a legend.
fn panel(title: &str, y_label: &str, (c_lo, c_hi): (f64, f64), series: &[Series]) -> Panel {
    let mut layers = Vec::new();
    for (name, k, pts) in series {
        let colour = series_colour(*k);
        layers.push(Layer::labelled_line(name, pts.clone(), colour, 2));
        layers.push(Layer::markers(pts.clone(), colour, 3, Marker::Dot));
    }
    Panel::chart(
        title,
        Axis::log("contrast c", c_lo, c_hi),
        Axis::fit(
            y_label,
            series.iter().flat_map(|s| s.2.iter().map(|p| p[1])),
            0.08,
        ),
        layers,
        Corner::UpperLeft,
    )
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

/// Values versus contrast (top) and relative differences to `reference` (bottom, %),
/// as `file`.
pub fn table_figure(table: &Table, reference: Option<&str>, skip: &[&str], file: &str) -> Figure {
    let span = contrast_span(table);
    let label = table.spec.property.label();
    let mut panels = vec![panel(
        table.spec.title,
        label,
        span,
        &series_of(table, skip, span.0, span.1),
    )];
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
        panels.push(panel(
            &format!("relative difference to {} (%)", ref_row.label),
            "difference (%)",
            span,
            &diffs,
        ));
    }
    Figure {
        stacked: true,
        ..Figure::new(file, 1000, 900, panels)
    }
}

/// The paper's Fig. 8: the table in two panels, c <= 1 (left) and c >= 1 (right).
pub fn two_panel_figure(table: &Table, skip: &[&str], file: &str) -> Figure {
    let (lo, hi) = contrast_span(table);
    let label = table.spec.property.label();
    let (lo, hi) = (lo.min(0.5), hi.max(2.0));
    Figure::new(
        file,
        1400,
        600,
        vec![
            panel(
                "(a) c <= 1",
                label,
                (lo, 1.0),
                &series_of(table, skip, lo, 1.0),
            ),
            panel(
                "(b) c >= 1",
                label,
                (1.0, hi),
                &series_of(table, skip, 1.0, hi),
            ),
        ],
    )
}
