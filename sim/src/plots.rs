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
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ImageEncoder};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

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

/// Figure (a) of the paper (its Figs. 3 and 5): the reference D (dashed, black) and M's path
/// for each run in the x–y plane, same scale on both axes. The reference is taken from the
/// first run's `x_d, y_d`.
pub fn trajectory_figure(title: &str, runs: &[Run<'_>]) -> Figure {
    let mut series = Vec::new();
    if let Some(first) = runs.first() {
        series.push(Series::dashed(
            "reference D",
            first.rows.iter().map(|r| (r.x_d, r.y_d)).collect(),
            BLACK_RGB,
        ));
    }
    for (i, run) in runs.iter().enumerate() {
        series.push(Series::line(
            format!("M, {}", run.label),
            run.rows.iter().map(|r| (r.x, r.y)).collect(),
            color(i),
        ));
    }
    let mut p = Panel::new("", "x (m)", "y (m)", series);
    p.equal_aspect = true;
    Figure {
        title: title.into(),
        panels: vec![p],
        width: WIDTH_PX,
        panel_height: 880,
    }
}

/// Figure (b) (the paper's Figs. 4 and 6): world-frame error components e_x = x_D − x,
/// e_y = y_D − y and |e| = |D − M| against time, one panel each, one curve per run.
pub fn error_figure(title: &str, runs: &[Run<'_>]) -> Figure {
    type Get = fn(&TraceRow) -> f64;
    let parts: [(&str, &str, Get); 3] = [
        ("e_x = x_D − x", "e_x (m)", |r| r.x_d - r.x),
        ("e_y = y_D − y", "e_y (m)", |r| r.y_d - r.y),
        ("|e| = |D − M|", "|e| (m)", TraceRow::error_m),
    ];
    let panels = parts
        .iter()
        .map(|(name, unit, f)| {
            let series = runs
                .iter()
                .enumerate()
                .map(|(i, run)| Series::from_rows(run.label, run.rows, color(i), f))
                .collect();
            Panel::new(*name, "t (s)", *unit, series)
        })
        .collect();
    Figure::new(title, panels)
}

/// Figure (c): wheel torques τ_R, τ_L against time, one panel per run (their scales differ by
/// orders of magnitude between DOB and a chattering SMC).
pub fn torque_figure(title: &str, runs: &[Run<'_>]) -> Figure {
    let panels = runs
        .iter()
        .map(|run| {
            Panel::new(
                run.label,
                "t (s)",
                "torque (N·m)",
                vec![
                    Series::from_rows("τ_R (right)", run.rows, color(0), |r| r.tau_r),
                    Series::from_rows("τ_L (left)", run.rows, color(1), |r| r.tau_l),
                ],
            )
        })
        .collect();
    Figure::new(title, panels)
}

/// Figure (d): the DOB's disturbance estimates against time: the inner observer's d̂_v
/// (rad/s², one sample per inner tick) and the outer observer's d̂_p (m/s, one per outer tick),
/// each as `(t, [right or 1st, left or 2nd])`. Optional `truth_p`: the true d_p of (22) to draw
/// dashed beside d̂_p.
pub fn observer_figure(
    title: &str,
    d_v: &[(f64, [f64; 2])],
    d_p: &[(f64, [f64; 2])],
    truth_p: Option<&[(f64, [f64; 2])]>,
) -> Figure {
    let comp = |s: &[(f64, [f64; 2])], i: usize| s.iter().map(|(t, v)| (*t, v[i])).collect();
    let inner = Panel::new(
        "inner observer (20): estimate of d_v",
        "t (s)",
        "est. d_v (rad/s²)",
        vec![
            Series::line("est. d_v,R (right)", comp(d_v, 0), color(0)),
            Series::line("est. d_v,L (left)", comp(d_v, 1), color(1)),
        ],
    );
    let mut outer_series = vec![
        Series::line("est. d_p,1 (forward)", comp(d_p, 0), color(0)),
        Series::line("est. d_p,2 (lateral)", comp(d_p, 1), color(1)),
    ];
    if let Some(tp) = truth_p {
        outer_series.push(Series::dashed("true d_p,1", comp(tp, 0), color(2)));
        outer_series.push(Series::dashed("true d_p,2", comp(tp, 1), color(3)));
    }
    let outer = Panel::new(
        "outer observer (27): estimate of d_p",
        "t (s)",
        "est. d_p (m/s)",
        outer_series,
    );
    Figure::new(title, vec![inner, outer])
}

/// Figure (e): a metric against a swept parameter, one curve per `curves` entry (lines with
/// markers over the runs that finished, solid or dashed, in the curve's colour; a cross on the
/// top edge for each diverged run).
pub fn sweep_figure(
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[SweepCurve],
    log_x: bool,
    log_y: bool,
) -> Figure {
    let mut series = Vec::new();
    let mut diverged = Vec::new();
    for (i, c) in curves.iter().enumerate() {
        let ok: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter_map(|(x, y)| y.map(|y| (*x, y)))
            .collect();
        let col = c.color.unwrap_or(color(i));
        series.push(Series {
            name: c.name.clone(),
            points: ok,
            kind: if c.dashed {
                SeriesKind::DashedMarkers
            } else {
                SeriesKind::LineMarkers
            },
            color: col,
        });
        let bad: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|(_, y)| y.is_none())
            .map(|(x, _)| (*x, f64::INFINITY))
            .collect();
        if !bad.is_empty() {
            diverged.push(Series {
                name: String::new(),
                points: bad,
                kind: SeriesKind::Crosses,
                color: col,
            });
        }
    }
    if !diverged.is_empty() {
        series.extend(diverged);
        series.push(Series {
            name: "diverged (in the curve's colour)".into(),
            points: Vec::new(),
            kind: SeriesKind::Crosses,
            color: BLACK_RGB,
        });
    }
    let mut p = Panel::new("", x_label, y_label, series);
    p.log_x = log_x;
    p.log_y = log_y;
    Figure {
        title: title.into(),
        panels: vec![p],
        width: WIDTH_PX,
        panel_height: 700,
    }
}

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` (once per process); every
/// figure that draws text needs it first.
pub fn register_font() -> Result<(), PlotError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        static BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, BYTES)
            .map_err(|_| "DejaVuSans.ttf is not a valid font".to_string())
    })
    .clone()
    .map_err(PlotError::Font)
}

/// Min/max-preserving thinning: per bucket, the first, min, max and last points in order.
fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= 4 * MAX_POINTS {
        return points.to_vec();
    }
    let size = points.len().div_ceil(MAX_POINTS);
    let mut out = Vec::with_capacity(4 * MAX_POINTS);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let mut idx = [0, lo.min(hi), lo.max(hi), chunk.len() - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push(chunk[i]);
                last = i;
            }
        }
    }
    out
}

/// Maps a point to drawing space (log10 where asked); `None` if it cannot be drawn.
fn to_axes(p: (f64, f64), log_x: bool, log_y: bool) -> Option<(f64, f64)> {
    let f = |v: f64, log: bool| {
        if log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    };
    let x = f(p.0, log_x)?;
    let y = if p.1.is_infinite() {
        p.1
    } else {
        f(p.1, log_y)?
    };
    (x.is_finite() && !y.is_nan()).then_some((x, y))
}

fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        let d = if lo.abs() > 1e-9 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - d, hi + d);
    }
    let d = (hi - lo) * frac;
    (lo - d, hi + d)
}

/// `x` with two significant digits, plain in [1e-3, 1e5), else in exponent form.
fn two_significant(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&x.abs()) {
        return format!("{x:.1e}");
    }
    let e = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(e - 1);
    let r = (x / scale).round() * scale;
    let digits = (1 - e).max(0) as usize;
    let s = format!("{r:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn tick_label(v: f64, log: bool) -> String {
    if log {
        two_significant(10f64.powf(v))
    } else {
        let a = v.abs();
        if a < 1e-9 {
            return "0".into();
        }
        if !(1e-3..1e5).contains(&a) {
            format!("{v:.1e}")
        } else {
            let s = format!("{v:.3}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            if s == "-0" {
                "0".into()
            } else {
                s.into()
            }
        }
    }
}

/// The corner of the panel with the fewest data points (points on the top edge count as top),
/// where the legend hides the least.
fn legend_corner(
    series: &[Vec<(f64, f64)>],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (fx, fy) = (0.4, 0.4);
    let mut count = [0usize; 4]; // UR, UL, LR, LL
    for &(x, y) in series.iter().flatten() {
        let right = x >= x1 - fx * (x1 - x0);
        let left = x <= x0 + fx * (x1 - x0);
        let top = y.is_infinite() || y >= y1 - fy * (y1 - y0);
        let bottom = y.is_finite() && y <= y0 + fy * (y1 - y0);
        count[0] += (right && top) as usize;
        count[1] += (left && top) as usize;
        count[2] += (right && bottom) as usize;
        count[3] += (left && bottom) as usize;
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    [
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::LowerLeft,
    ][best]
        .clone()
}

/// Splits a polyline into dashes of `on` px separated by `off` px, measuring length in pixels
/// with the scale `px` (pixels per data unit on x and y).
fn dashes(pts: &[(f64, f64)], px: (f64, f64), on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let (mut drawing, mut left) = (true, on);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let seg = ((b.0 - a.0) * px.0).hypot((b.1 - a.1) * px.1);
        let mut pos = 0.0;
        if drawing && cur.is_empty() {
            cur.push(a);
        }
        while seg - pos > left {
            pos += left;
            let f = pos / seg;
            let p = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
            if drawing {
                cur.push(p);
                out.push(std::mem::take(&mut cur));
                left = off;
            } else {
                cur.push(p);
                left = on;
            }
            drawing = !drawing;
        }
        left -= seg - pos;
        if drawing {
            cur.push(b);
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Draws `fig` into the PNG file `path` (created or overwritten).
pub fn draw(path: &Path, fig: &Figure) -> Result<(), PlotError> {
    register_font()?;
    if fig.panels.is_empty() {
        return Err(PlotError::Empty(fig.title.clone()));
    }
    let title_h = 60u32;
    let height = title_h + fig.panel_height * fig.panels.len() as u32;
    // Drawn into memory, then encoded with the best zlib compression (a third smaller than
    // plotters' default encoder on these figures).
    let mut buf = vec![0u8; fig.width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (fig.width, height)).into_drawing_area();
        draw_into(path, fig, &root, title_h)?;
    }
    let file = std::fs::File::create(path).map_err(|e| draw_err(path, e))?;
    PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        CompressionType::Best,
        FilterType::Adaptive,
    )
    .write_image(&buf, fig.width, height, ColorType::Rgb8)
    .map_err(|e| draw_err(path, e))
}

fn draw_into(
    path: &Path,
    fig: &Figure,
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title_h: u32,
) -> Result<(), PlotError> {
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let (top, body) = root.split_vertically(title_h);
    top.draw_text(
        &fig.title,
        &TextStyle::from(("sans-serif", 30).into_font()).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ),
        ),
        (fig.width as i32 / 2, title_h as i32 / 2),
    )
    .map_err(|e| draw_err(path, e))?;
    let areas = body.split_evenly((fig.panels.len(), 1));
    for (panel, area) in fig.panels.iter().zip(areas) {
        draw_panel(path, panel, &area, fig.width, fig.panel_height)?;
    }
    root.present().map_err(|e| draw_err(path, e))?;
    Ok(())
}

fn draw_panel(
    path: &Path,
    panel: &Panel,
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    let (lx, ly) = (panel.log_x, panel.log_y);
    let mapped: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .filter_map(|p| to_axes(*p, lx, ly))
                .collect();
            match s.kind {
                SeriesKind::Line | SeriesKind::Dashed => thin(&pts),
                _ => pts,
            }
        })
        .collect();
    let finite = || mapped.iter().flatten().filter(|p| p.1.is_finite());
    let (mut x0, mut x1) = mapped
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let (mut y0, mut y1) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    let has_top_marks = mapped.iter().flatten().any(|p| p.1.is_infinite());
    (x0, x1) = padded(x0, x1, 0.03);
    (y0, y1) = match panel.y_range {
        Some((a, b)) if ly => (a.max(1e-300).log10(), b.max(1e-300).log10()),
        Some(r) => r,
        None => padded(y0, y1, if has_top_marks { 0.12 } else { 0.05 }),
    };
    let (label_x, label_y) = (70u32, 100u32);
    if panel.equal_aspect {
        // Same metres per pixel on both axes: widen the tighter range about its centre.
        let w_px = (width.saturating_sub(label_y + 40)).max(1) as f64;
        let h_px = (height.saturating_sub(label_x + 40)).max(1) as f64;
        let (sx, sy) = ((x1 - x0) / w_px, (y1 - y0) / h_px);
        if sx > sy {
            let c = 0.5 * (y0 + y1);
            let half = 0.5 * sx * h_px;
            (y0, y1) = (c - half, c + half);
        } else {
            let c = 0.5 * (x0 + x1);
            let half = 0.5 * sy * w_px;
            (x0, x1) = (c - half, c + half);
        }
    }
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(15)
        .margin_right(30)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, ("sans-serif", 24));
    }
    let mut chart = builder
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    let fx = move |v: &f64| tick_label(*v, lx);
    let fy = move |v: &f64| tick_label(*v, ly);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style(("sans-serif", 22))
        .label_style(("sans-serif", 18))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let mut any_label = false;
    for (si, (s, pts)) in panel.series.iter().zip(&mapped).enumerate() {
        // An empty series is still given its legend entry (e.g. the "diverged" key).
        if pts.is_empty() && s.name.is_empty() {
            continue;
        }
        let c = RGBColor(s.color.0, s.color.1, s.color.2);
        let style = ShapeStyle::from(&c).stroke_width(2);
        let px = (
            width.saturating_sub(label_y + 45).max(1) as f64 / (x1 - x0),
            height.saturating_sub(label_x + 70).max(1) as f64 / (y1 - y0),
        );
        let anno = match s.kind {
            SeriesKind::Line => chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(|e| draw_err(path, e))?,
            SeriesKind::Dashed => chart
                .draw_series(
                    dashes(pts, px, 12.0, 7.0)
                        .into_iter()
                        .map(|d| PathElement::new(d, style)),
                )
                .map_err(|e| draw_err(path, e))?,
            SeriesKind::DashedMarkers => {
                chart
                    .draw_series(
                        dashes(pts, px, 12.0, 7.0)
                            .into_iter()
                            .map(|d| PathElement::new(d, style)),
                    )
                    .map_err(|e| draw_err(path, e))?;
                chart
                    .draw_series(
                        pts.iter()
                            .map(|p| Circle::new(*p, 6, style.stroke_width(2))),
                    )
                    .map_err(|e| draw_err(path, e))?
            }
            SeriesKind::LineMarkers => {
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), style))
                    .map_err(|e| draw_err(path, e))?;
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 5, style.filled())))
                    .map_err(|e| draw_err(path, e))?
            }
            SeriesKind::Crosses => {
                let top = y1 - (0.04 + 0.025 * (si % 4) as f64) * (y1 - y0);
                chart
                    .draw_series(pts.iter().map(|p| {
                        let y = if p.1.is_finite() { p.1 } else { top };
                        Cross::new((p.0, y), 8, style.stroke_width(3))
                    }))
                    .map_err(|e| draw_err(path, e))?
            }
        };
        if !s.name.is_empty() {
            any_label = true;
            let kind = s.kind;
            anno.label(s.name.clone()).legend(move |(x, y)| {
                let st = ShapeStyle::from(&c).stroke_width(3);
                // A cross for crosses (one polyline through the centre), two dashes for dashed
                // kinds, else a short line.
                let (a, b) = match kind {
                    SeriesKind::Crosses => (
                        vec![(6, -7), (20, 7), (13, 0), (6, 7), (20, -7)],
                        Vec::new(),
                    ),
                    SeriesKind::Dashed | SeriesKind::DashedMarkers => {
                        (vec![(0, 0), (9, 0)], vec![(15, 0), (24, 0)])
                    }
                    _ => (vec![(0, 0), (24, 0)], Vec::new()),
                };
                EmptyElement::at((x, y)) + PathElement::new(a, st) + PathElement::new(b, st)
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 18))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(legend_corner(&mapped, (x0, x1), (y0, y1)))
            .draw()
            .map_err(|e| draw_err(path, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_envelope() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64, if i % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let t = thin(&pts);
        assert!(t.len() <= 4 * MAX_POINTS);
        assert_eq!(t.first(), pts.first());
        assert_eq!(t.last(), pts.last());
        let max = t.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = t.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!((min, max), (-1.0, 1.0));
    }

    #[test]
    fn labels_are_short() {
        assert_eq!(two_significant(3162.278), "3200");
        assert_eq!(two_significant(0.0631), "0.063");
        assert_eq!(two_significant(0.398), "0.4");
        assert_eq!(tick_label(-1.1e-16, false), "0");
        assert_eq!(tick_label(0.25, false), "0.25");
    }

    #[test]
    fn dashes_alternate() {
        let pts = [(0.0, 0.0), (100.0, 0.0)];
        let d = dashes(&pts, (1.0, 1.0), 10.0, 5.0);
        assert_eq!(d.len(), 7);
        assert!((d[0][1].0 - 10.0).abs() < 1e-9 && (d[1][0].0 - 15.0).abs() < 1e-9);
    }

    #[test]
    fn draws_a_png_with_text() {
        let dir = std::env::temp_dir().join(format!("plots-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("sweep.png");
        let fig = sweep_figure(
            "test sweep",
            "l (m)",
            "error (m)",
            &[
                SweepCurve::new(
                    "a",
                    vec![(0.02, None), (0.05, Some(0.04)), (0.1, Some(0.08))],
                ),
                SweepCurve {
                    color: Some(BLACK_RGB),
                    dashed: true,
                    ..SweepCurve::new("b", vec![(0.02, Some(0.01)), (0.1, Some(0.02))])
                },
            ],
            false,
            true,
        );
        draw(&path, &fig).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
