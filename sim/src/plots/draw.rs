//! Drawing a [`Figure`] into a PNG file: the font, the figure's title and each panel's axes,
//! curves and legend.

use super::axes::{dashes, legend_corner, padded, thin, tick_label, to_axes};
use super::{Figure, Panel, PlotError, Series, SeriesKind};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ColorType, ImageEncoder};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::OnceLock;

/// A panel's drawing area.
type Area<'b> = DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>;
/// A panel's chart, linear axes in drawing space.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Height of the x-axis label area, px.
const LABEL_X_PX: u32 = 70;
/// Width of the y-axis label area, px.
const LABEL_Y_PX: u32 = 100;

/// Registers the embedded DejaVu Sans as plotters' `sans-serif` (once per process); every
/// figure that draws text needs it first.
pub fn register_font() -> Result<(), PlotError> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        static BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, BYTES)
            .map_err(|_| "DejaVuSans.ttf is not a valid font".to_string())
    })
    .clone()
    .map_err(PlotError::Font)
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

fn draw_into(path: &Path, fig: &Figure, root: &Area<'_>, title_h: u32) -> Result<(), PlotError> {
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

/// One panel into `area` (`width` × `height` px): its curves in drawing space, the axes
/// fitted to them, and the legend in the emptiest corner.
fn draw_panel(
    path: &Path,
    panel: &Panel,
    area: &Area<'_>,
    width: u32,
    height: u32,
) -> Result<(), PlotError> {
    let mapped = mapped_series(panel);
    let ((x0, x1), (y0, y1)) = ranges(panel, &mapped, width, height);
    let mut chart = chart(path, panel, area, (x0, x1), (y0, y1))?;
    let mut any_label = false;
    for (si, (s, pts)) in panel.series.iter().zip(&mapped).enumerate() {
        // An empty series is still given its legend entry (e.g. the "diverged" key).
        if pts.is_empty() && s.name.is_empty() {
            continue;
        }
        let px = (
            width.saturating_sub(LABEL_Y_PX + 45).max(1) as f64 / (x1 - x0),
            height.saturating_sub(LABEL_X_PX + 70).max(1) as f64 / (y1 - y0),
        );
        draw_series(path, &mut chart, si, s, pts, px, (y0, y1))?;
        any_label |= !s.name.is_empty();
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

/// Every series' points in drawing space (log10 where asked, undrawable points dropped), the
/// lines thinned.
fn mapped_series(panel: &Panel) -> Vec<Vec<(f64, f64)>> {
    let (lx, ly) = (panel.log_x, panel.log_y);
    panel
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
        .collect()
}

/// The axes' ranges in drawing space: the data padded (more on y with marks on the top edge),
/// or the panel's fixed y range; with `equal_aspect`, the tighter range widened about its
/// centre.
fn ranges(
    panel: &Panel,
    mapped: &[Vec<(f64, f64)>],
    width: u32,
    height: u32,
) -> ((f64, f64), (f64, f64)) {
    let ly = panel.log_y;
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
    if panel.equal_aspect {
        // Same metres per pixel on both axes: widen the tighter range about its centre.
        let w_px = (width.saturating_sub(LABEL_Y_PX + 40)).max(1) as f64;
        let h_px = (height.saturating_sub(LABEL_X_PX + 40)).max(1) as f64;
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
    ((x0, x1), (y0, y1))
}

/// The panel's chart over `x` × `y` (drawing space): caption, mesh, axis descriptions and tick
/// labels (the original values on log axes).
fn chart<'a, 'b>(
    path: &Path,
    panel: &Panel,
    area: &'a Area<'b>,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<Chart<'a, 'b>, PlotError> {
    let (lx, ly) = (panel.log_x, panel.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(15)
        .margin_right(30)
        .x_label_area_size(LABEL_X_PX)
        .y_label_area_size(LABEL_Y_PX);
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
    Ok(chart)
}

/// Series `s` (the `si`-th of its panel), its points `pts` in drawing space, drawn in its kind
/// (`px`: pixels per drawing unit, for the dashes; `y`: the y range, for the crosses on the top
/// edge), with its legend entry if it is named.
fn draw_series<'a, 'b: 'a>(
    path: &Path,
    chart: &mut Chart<'a, 'b>,
    si: usize,
    s: &Series,
    pts: &[(f64, f64)],
    px: (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), PlotError> {
    let c = RGBColor(s.color.0, s.color.1, s.color.2);
    let style = ShapeStyle::from(&c).stroke_width(2);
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{sweep_figure, SweepCurve, BLACK_RGB};
    use super::*;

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
