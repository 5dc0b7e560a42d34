//! Drawing-space helpers: thinning, log mapping, ranges, tick labels, the legend's corner and
//! dashes.

use super::MAX_POINTS;
use plotters::prelude::SeriesLabelPosition;

/// Min/max-preserving thinning: per bucket, the first, min, max and last points in order.
pub(super) fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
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
pub(super) fn to_axes(p: (f64, f64), log_x: bool, log_y: bool) -> Option<(f64, f64)> {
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

pub(super) fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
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

pub(super) fn tick_label(v: f64, log: bool) -> String {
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
pub(super) fn legend_corner(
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
pub(super) fn dashes(
    pts: &[(f64, f64)],
    px: (f64, f64),
    on: f64,
    off: f64,
) -> Vec<Vec<(f64, f64)>> {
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
}
