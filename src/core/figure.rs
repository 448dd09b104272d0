//! Figures as plain data: what a study wants drawn (panels of lines, markers, polygons
//! and disks in data coordinates), stored with the study's record and rendered to PNG by
//! the report. Nothing here draws.

use serde::{Deserialize, Serialize};

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// Black.
pub const BLACK: Rgb = [0, 0, 0];

/// Ten distinct line colours, for series by index.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// The colour of series `k`.
pub fn series_colour(k: usize) -> Rgb {
    PALETTE[k % PALETTE.len()]
}

/// A figure: panels side by side under an optional heading, `width` x `height` pixels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// PNG file name in the output folder.
    pub file: String,
    pub width: u32,
    pub height: u32,
    /// Heading across the whole figure.
    pub title: Option<String>,
    /// Panels of equal size, left to right (top to bottom when `stacked`).
    pub panels: Vec<Panel>,
    #[serde(default)]
    pub stacked: bool,
}

impl Figure {
    /// Panels side by side in a `width` x `height` PNG named `file`.
    pub fn new(file: &str, width: u32, height: u32, panels: Vec<Panel>) -> Figure {
        Figure {
            file: file.to_string(),
            width,
            height,
            title: None,
            panels,
            stacked: false,
        }
    }
}

/// One panel: a caption, two axes and layers drawn in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Panel {
    pub caption: String,
    pub x: Axis,
    pub y: Axis,
    /// Ticks, labels and axis titles; without them only the data are drawn (a map to
    /// scale).
    pub axes: bool,
    pub layers: Vec<Layer>,
    /// Where the legend of the labelled layers goes (none when `None`).
    pub legend: Option<Corner>,
    /// A colour bar at the right of the panel.
    pub colour_bar: Option<ColourBar>,
}

impl Panel {
    /// A chart with axes and, for labelled layers, a legend in `legend`.
    pub fn chart(caption: &str, x: Axis, y: Axis, layers: Vec<Layer>, legend: Corner) -> Panel {
        Panel {
            caption: caption.to_string(),
            x,
            y,
            axes: true,
            layers,
            legend: Some(legend),
            colour_bar: None,
        }
    }

    /// A map to scale over [x0, x1] x [y0, y1] without axes.
    pub fn map(caption: &str, x: [f64; 2], y: [f64; 2], layers: Vec<Layer>) -> Panel {
        Panel {
            caption: caption.to_string(),
            x: Axis::linear("", x[0], x[1]),
            y: Axis::linear("", y[0], y[1]),
            axes: false,
            layers,
            legend: None,
            colour_bar: None,
        }
    }
}

/// An axis: title and range in data units, linear or logarithmic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    pub label: String,
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Axis {
    /// A linear axis over [lo, hi].
    pub fn linear(label: &str, lo: f64, hi: f64) -> Axis {
        Axis {
            label: label.to_string(),
            lo,
            hi,
            log: false,
        }
    }

    /// A logarithmic axis over [lo, hi] (both > 0).
    pub fn log(label: &str, lo: f64, hi: f64) -> Axis {
        Axis {
            log: true,
            ..Axis::linear(label, lo, hi)
        }
    }

    /// A linear axis spanning `values` padded by `pad` of their range (a unit range
    /// around a single value; [0, 1] when there are none).
    pub fn fit(label: &str, values: impl IntoIterator<Item = f64>, pad: f64) -> Axis {
        let (lo, hi) = values
            .into_iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return Axis::linear(label, 0.0, 1.0);
        }
        let margin = (pad * (hi - lo)).max(1e-6 * hi.abs().max(1e-3));
        Axis::linear(label, lo - margin, hi + margin)
    }
}

/// A corner of a panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Corner {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// What a panel draws, in data coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Layer {
    /// Filled polygons (`fills[k]` for `rings[k]`), outlined when `outline` is given.
    Polygons {
        rings: Vec<Vec<[f64; 2]>>,
        fills: Vec<Rgb>,
        outline: Option<Rgb>,
    },
    /// Filled disks to scale, outlined when `outline` is given.
    Disks {
        centres: Vec<[f64; 2]>,
        radii: Vec<f64>,
        fills: Vec<Rgb>,
        outline: Option<Rgb>,
    },
    /// A polyline of `width` pixels; listed in the legend when labelled.
    Line {
        label: Option<String>,
        points: Vec<[f64; 2]>,
        colour: Rgb,
        width: u32,
    },
    /// Markers of `size` pixels; listed in the legend when labelled.
    Markers {
        label: Option<String>,
        points: Vec<[f64; 2]>,
        colour: Rgb,
        size: u32,
        shape: Marker,
    },
}

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Marker {
    Dot,
    Cross,
}

/// A colour bar: the scale's colours over [lo, hi] with a title.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ColourBar {
    pub label: String,
    pub lo: f64,
    pub hi: f64,
    pub scale: ColourScale,
}

/// A map from [0, 1] to colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ColourScale {
    /// Blue (0) through white (0.5) to red (1).
    BlueWhiteRed,
}

impl ColourScale {
    /// The colour of `s` (clamped to [0, 1]).
    pub fn colour(self, s: f64) -> Rgb {
        let s = if s.is_finite() {
            s.clamp(0.0, 1.0)
        } else {
            0.5
        };
        let lerp = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
        match self {
            ColourScale::BlueWhiteRed => {
                let (from, to, t) = if s < 0.5 {
                    ([40.0, 70.0, 190.0], [245.0, 245.0, 245.0], s / 0.5)
                } else {
                    ([245.0, 245.0, 245.0], [200.0, 40.0, 40.0], (s - 0.5) / 0.5)
                };
                [
                    lerp(from[0], to[0], t),
                    lerp(from[1], to[1], t),
                    lerp(from[2], to[2], t),
                ]
            }
        }
    }
}

impl Layer {
    /// An unlabelled polyline.
    pub fn line(points: Vec<[f64; 2]>, colour: Rgb, width: u32) -> Layer {
        Layer::Line {
            label: None,
            points,
            colour,
            width,
        }
    }

    /// A labelled polyline.
    pub fn labelled_line(label: &str, points: Vec<[f64; 2]>, colour: Rgb, width: u32) -> Layer {
        Layer::Line {
            label: Some(label.to_string()),
            points,
            colour,
            width,
        }
    }

    /// Unlabelled markers.
    pub fn markers(points: Vec<[f64; 2]>, colour: Rgb, size: u32, shape: Marker) -> Layer {
        Layer::Markers {
            label: None,
            points,
            colour,
            size,
            shape,
        }
    }
}

/// The closed outline of the rectangle [x0, x1] x [y0, y1].
pub fn rectangle(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
}

/// The closed outline of the circle of centre `c` and radius `r` by `segments` chords.
pub fn circle(c: [f64; 2], r: f64, segments: usize) -> Vec<[f64; 2]> {
    (0..=segments)
        .map(|m| {
            let a = std::f64::consts::TAU * m as f64 / segments as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}
