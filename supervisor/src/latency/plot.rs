//! The latency histograms as OSADL and rt-tests draw them: wake-up latency (µs) on the x axis,
//! the count on a log y axis, one line per series; and the raw histograms as CSV.

use super::Series;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;

/// Why a histogram file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum HistogramError {
    /// The embedded font did not register.
    #[error(transparent)]
    Font(#[from] sim::plots::PlotError),
    /// plotters could not draw or encode the PNG.
    #[error("{0}")]
    Draw(String),
    /// Creating or writing the CSV file failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

fn draw_err(e: impl std::fmt::Display) -> HistogramError {
    HistogramError::Draw(e.to_string())
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(200, 30, 30),
    RGBColor(30, 90, 200),
    RGBColor(20, 150, 60),
];

/// Draws `series` into a PNG at `path`.
pub fn histogram_png(path: &Path, title: &str, series: &[&Series]) -> Result<(), HistogramError> {
    // The largest latency or count over every bucket (10 at least).
    let most = |of: fn(&(u64, u64)) -> u64| {
        series
            .iter()
            .flat_map(|s| s.histogram.iter().map(of))
            .max()
            .unwrap_or(10)
            .max(10)
    };
    let (max_us, max_n) = (most(|b| b.0), most(|b| b.1));
    sim::plots::register_font()?;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(draw_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (1u64..max_us + 1).log_scale(),
            (1u64..max_n * 2).log_scale(),
        )
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("latency (µs, log)")
        .y_desc("samples (log)")
        .draw()
        .map_err(draw_err)?;
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        let pts: Vec<(u64, u64)> = s
            .histogram
            .iter()
            .map(|&(us, n)| (us.max(1), n.max(1)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
            .map_err(draw_err)?
            .label(format!(
                "{} (p99 {:.0} µs, max {:.0} µs)",
                s.name, s.wake.p99_us, s.wake.max_us
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(draw_err)?;
    root.present().map_err(draw_err)
}

/// Writes `series,us,count` rows.
pub fn histogram_csv(path: &Path, series: &[&Series]) -> Result<(), HistogramError> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "series,latency_us,count")?;
    for s in series {
        for (us, n) in &s.histogram {
            writeln!(f, "{},{us},{n}", s.name)?;
        }
    }
    Ok(f.flush()?)
}
