//! Paper-style figures as PNG files (plotters, bitmap backend, embedded font).
//!
//! Theory of operation: every figure is described by plain data first, a [`Figure`] made of
//! stacked [`Panel`]s, each holding named [`Series`] of `(x, y)` points, and only then drawn by
//! [`draw`]. The builders ([`trajectory_figure`], [`error_figure`], [`torque_figure`],
//! [`observer_figure`], [`sweep_figure`]) turn run data into such a description: they take
//! `&[TraceRow]` (see [`Run`]) or `(t, value)` slices, never a simulator, so the same functions
//! draw a figure of a fresh simulation (`supervisor report`) or of data read back from a log
//! (`supervisor replay plot`). A caller may edit the returned [`Figure`] (titles, sizes, extra
//! series) before drawing it.
//!
//! Text is rendered with DejaVu Sans, embedded in the binary (`assets/DejaVuSans.ttf`, licence
//! beside it) and registered with plotters' `ab_glyph` backend, so figures render the same on a
//! machine without any system font or fontconfig.
//!
//! Long series are thinned before drawing by keeping, per bucket of consecutive points, the
//! first, the minimum, the maximum and the last point ([`MAX_POINTS`] buckets), so chattering
//! torques keep their envelope and a 80 000-sample run draws quickly and compresses well.
//!
//! The legend goes into the corner of the panel with the fewest data points.
//!
//! Log axes are drawn as a linear axis over log10 of the values, labelled with the original
//! values; non-positive values on a log axis are dropped.

use crate::trace::TraceRow;

mod axes;
mod draw;
mod figures;

pub use draw::{draw, register_font};
pub use figures::*;

/// Bucket count above which a line series is thinned (each bucket keeps ≤ 4 points).
pub const MAX_POINTS: usize = 3000;

/// Default figure width, px.
pub const WIDTH_PX: u32 = 1100;

/// Default height of one stacked panel, px.
pub const PANEL_HEIGHT_PX: u32 = 350;

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

/// Black, for references.
pub const BLACK_RGB: Rgb = (0, 0, 0);

/// Distinct colours (the "tab10" palette); [`color`] cycles through them.
pub const PALETTE: [Rgb; 10] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// The i-th palette colour (cycling).
pub fn color(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The embedded font could not be registered (should not happen: it is a compile-time asset).
    #[error("cannot load the embedded font: {0}")]
    Font(String),
    /// Drawing or encoding the PNG failed (includes I/O errors on the file).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// The PNG file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The figure has no panel.
    #[error("figure {0:?} has no panel")]
    Empty(String),
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesKind {
    /// Solid line.
    Line,
    /// Dashed line (references).
    Dashed,
    /// Solid line with a filled circle at every point (sweeps).
    LineMarkers,
    /// Dashed line with an open circle at every point (sweeps: a second family of curves in
    /// the same colours).
    DashedMarkers,
    /// A cross at every point. A non-finite y puts the cross on the top edge of the panel:
    /// this is how sweeps mark a diverged run.
    Crosses,
}

/// One named curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text; empty = no legend entry.
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Line, dashed, markers or crosses.
    pub kind: SeriesKind,
    /// Colour.
    pub color: Rgb,
}

impl Series {
    /// A solid line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Series {
        Series {
            name: name.into(),
            points,
            kind: SeriesKind::Line,
            color,
        }
    }

    /// A dashed line.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Series {
        Series {
            kind: SeriesKind::Dashed,
            ..Series::line(name, points, color)
        }
    }

    /// A (t, value) series from trace rows.
    pub fn from_rows(
        name: impl Into<String>,
        rows: &[TraceRow],
        color: Rgb,
        f: impl Fn(&TraceRow) -> f64,
    ) -> Series {
        Series::line(name, rows.iter().map(|r| (r.t, f(r))).collect(), color)
    }
}

/// One chart: axes, labels and curves. Panels of a figure are stacked vertically.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the chart; empty = none.
    pub title: String,
    /// x-axis description with unit, e.g. `t (s)`.
    pub x_label: String,
    /// y-axis description with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Log10 x axis.
    pub log_x: bool,
    /// Log10 y axis.
    pub log_y: bool,
    /// Same scale on both axes (x–y plots).
    pub equal_aspect: bool,
    /// Fixed y range (after nothing: in data units); `None` = fit the data.
    pub y_range: Option<(f64, f64)>,
}

impl Panel {
    /// A linear panel.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            log_x: false,
            log_y: false,
            equal_aspect: false,
            y_range: None,
        }
    }
}

/// A whole PNG: a title and stacked panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Figure title, at the top.
    pub title: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Width, px.
    pub width: u32,
    /// Height of each panel, px.
    pub panel_height: u32,
}

impl Figure {
    /// A figure of the default size.
    pub fn new(title: impl Into<String>, panels: Vec<Panel>) -> Figure {
        Figure {
            title: title.into(),
            panels,
            width: WIDTH_PX,
            panel_height: PANEL_HEIGHT_PX,
        }
    }
}

/// One controller's run, for the comparison figures: a label (legend text) and its trace.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Legend text, e.g. `DOB (proposed)`.
    pub label: &'a str,
    /// The trace, one row per plant tick.
    pub rows: &'a [TraceRow],
}

/// One sweep curve: `(parameter, value)` with `None` for a run that diverged.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCurve {
    /// Legend text, e.g. `oval, DOB`.
    pub name: String,
    /// Points in parameter order.
    pub points: Vec<(f64, Option<f64>)>,
    /// Colour; `None`: the palette colour of the curve's index.
    pub color: Option<Rgb>,
    /// Dashed line with open markers instead of a solid line with filled ones.
    pub dashed: bool,
}

impl SweepCurve {
    /// A solid curve in the palette colour of its index.
    pub fn new(name: impl Into<String>, points: Vec<(f64, Option<f64>)>) -> SweepCurve {
        SweepCurve {
            name: name.into(),
            points,
            color: None,
            dashed: false,
        }
    }
}
