//! The figure builders: run data in, a [`Figure`] description out (nothing drawn).

use super::{color, Figure, Panel, Run, Series, SeriesKind, SweepCurve, BLACK_RGB};
use crate::trace::TraceRow;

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
        panel_height: 880,
        ..Figure::new(title, vec![p])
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
        panel_height: 700,
        ..Figure::new(title, vec![p])
    }
}
