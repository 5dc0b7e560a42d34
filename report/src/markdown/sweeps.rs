//! §4 of REPRODUCTION.md: per sweep its table, its figure and its one-line findings.

use super::variant_color;
use crate::cases::{value_text, Measure, Sweep, SCENARIOS, SWEEPS};
use crate::findings::sweep_findings;
use crate::format::{m4, nm, Figures};
use crate::run::{sweep_points, Curve, Outcome};
use crate::ReportError;
use msgs::config::{ControllerKind, OuterMode, ScenarioKind};
use sim::plots::{self, Figure, SweepCurve};
use std::fmt::Write as _;

/// §4: every sweep that has points.
pub(super) fn sweeps(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
) -> Result<(), ReportError> {
    let _ = writeln!(w, "## 4. Sweeps (SPEC §6)\n");
    let _ = writeln!(
        w,
        "Each point is a full-length run (oval 20 s, heart 80 s) under all of SPEC §2 except \
         the swept key (and the keys fixed for that sweep). A run that leaves \
         `metrics.divergence_bound_m` or whose state is not finite is marked diverged, with \
         the time, and drawn as a cross on the top edge of the figure. Each table names its \
         rows and each figure its panels (by default the steady mean error and the peak \
         torque); a curve is one scenario and one controller, `DOB crab` the new controller \
         (`controller.outer_mode = crab`).\n"
    );
    for sw in SWEEPS {
        let curves = sweep_curves(outcomes, sw);
        if curves.is_empty() {
            continue;
        }
        let _ = writeln!(w, "### {} (`{}`)\n", sw.title, sw.key);
        if !sw.fixed.is_empty() {
            let f: Vec<String> = sw
                .fixed
                .iter()
                .map(|(k, v)| format!("`{k} = {v}`"))
                .collect();
            let _ = writeln!(w, "Fixed for this sweep: {}.\n", f.join(", "));
        }
        sweep_table(w, sw, &curves);
        let f = figs.draw(&format!("sweep_{}.png", sw.id), &sweep_figure(sw, &curves))?;
        let _ = writeln!(w, "![{}]({f})\n", sw.title);
        sweep_findings(w, sw, &curves);
    }
    Ok(())
}

/// The sweep's curves, one per scenario and variant that has points.
fn sweep_curves<'a>(outcomes: &'a [Outcome], sw: &Sweep) -> Vec<Curve<'a>> {
    SCENARIOS
        .iter()
        .flat_map(|sc| sw.variants.iter().map(move |v| (*sc, *v)))
        .map(|(sc, v)| (sc, v, sweep_points(outcomes, sw.id, sc, &v)))
        .filter(|(_, _, p)| !p.is_empty())
        .collect()
}

impl Measure {
    /// Row label (with unit).
    fn row_label(self) -> &'static str {
        match self {
            Measure::SteadyMean => "steady mean (m)",
            Measure::SteadyMax => "steady max (m)",
            Measure::TrackingMean => "tracking mean (m)",
            Measure::TrackingMax => "tracking max (m)",
            Measure::CuspMax => "max near cusps (m)",
            Measure::PeakTorque => "peak τ (N·m)",
            Measure::Saturated => "saturated fraction",
        }
    }

    /// Panel title and y-axis label.
    fn panel(self) -> (&'static str, &'static str) {
        match self {
            Measure::SteadyMean => ("steady-state error", "steady mean |D − M| (m)"),
            Measure::SteadyMax => ("steady-state max error", "steady max |D − M| (m)"),
            Measure::TrackingMean => ("tracking error (cusps' ±2 s out)", "tracking mean (m)"),
            Measure::TrackingMax => ("tracking max error (cusps' ±2 s out)", "tracking max (m)"),
            Measure::CuspMax => ("max error within ±2 s of the cusps", "max near cusps (m)"),
            Measure::PeakTorque => ("peak torque", "peak |τ| (N·m)"),
            Measure::Saturated => (
                "fraction of ticks with a wheel at the torque limit",
                "saturated fraction",
            ),
        }
    }

    /// Log y axis in the figure.
    fn log_y(self) -> bool {
        self != Measure::Saturated
    }

    /// The value of an outcome (`None`: not defined for this run, e.g. no cusp).
    pub(super) fn of(self, o: &Outcome) -> Option<f64> {
        let (m, e) = (&o.metrics, &o.metrics.error);
        match self {
            Measure::SteadyMean => Some(e.steady_mean_m),
            Measure::SteadyMax => Some(e.steady_max_m),
            Measure::TrackingMean => Some(e.tracking_mean_m),
            Measure::TrackingMax => Some(e.tracking_max_m),
            Measure::CuspMax => o.metrics.error.cusp_max_m,
            Measure::PeakTorque => Some(m.torque_peak_nm),
            Measure::Saturated => Some(m.torque_saturated_fraction),
        }
    }

    /// The value as table text.
    fn text(self, v: f64) -> String {
        match self {
            Measure::PeakTorque => nm(v),
            Measure::Saturated => format!("{v:.3}"),
            _ => m4(v),
        }
    }
}

/// The sweep's table: one column per swept value; per curve the sweep's rows (the first also
/// names a divergence and its time, the others are "—" for a diverged run), and for a
/// look-ahead sweep's `lookahead`-mode DOB curve steady mean / l and the prediction.
fn sweep_table(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    let xs = sweep_columns(w, sw, curves);
    let finished = |f: fn(f64, &Outcome) -> String| {
        move |x: f64, o: &Outcome| if o.ok() { f(x, o) } else { "—".into() }
    };
    for (sc, v, pts) in curves {
        let name = format!("{} {}", sc.name(), v.label);
        let row = |w: &mut String, what: &str, cell: &dyn Fn(f64, &Outcome) -> String| {
            sweep_row(w, &format!("{name} {what}"), &xs, pts, cell)
        };
        for (i, m) in sw.rows.iter().enumerate() {
            if pts.iter().all(|(_, o)| m.of(o).is_none()) {
                continue;
            }
            row(w, m.row_label(), &|_, o| match (o.diverged_t, i) {
                (Some(t), 0) => format!("diverged at t = {t:.2} s"),
                (Some(_), _) => "—".into(),
                (None, _) => m.of(o).map(|x| m.text(x)).unwrap_or_else(|| "—".into()),
            });
        }
        let lookahead_dob = pts.first().is_some_and(|(_, o)| {
            o.job.cfg.controller.kind == ControllerKind::Dob
                && o.job.cfg.controller.outer_mode == OuterMode::Lookahead
        });
        if sw.lookahead_rows && lookahead_dob {
            row(
                w,
                "steady mean / l",
                &finished(|x, o| format!("{:.3}", o.metrics.error.steady_mean_m / x)),
            );
            row(
                w,
                "predicted 2l·sin(α/2) (m)",
                &finished(|_, o| m4(o.misalignment_m)),
            );
        }
    }
    let _ = writeln!(w);
}

/// Writes the head of a sweep table and returns its columns: every swept value that has a
/// point, ascending.
fn sweep_columns(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) -> Vec<f64> {
    let mut xs: Vec<f64> = curves
        .iter()
        .flat_map(|(_, _, p)| p.iter().map(|(x, _)| *x))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let _ = write!(w, "| case |");
    for x in &xs {
        let _ = write!(w, " {} |", value_text(sw.key, *x));
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---|".repeat(xs.len()));
    xs
}

/// One row of a sweep table: `cell` for each x that has a point, "—" for the others.
fn sweep_row(
    w: &mut String,
    label: &str,
    xs: &[f64],
    pts: &[(f64, &Outcome)],
    cell: &dyn Fn(f64, &Outcome) -> String,
) {
    let _ = write!(w, "| {label} |");
    for x in xs {
        let text = match pts.iter().find(|(px, _)| px == x) {
            Some((_, o)) => cell(*x, o),
            None => "—".into(),
        };
        let _ = write!(w, " {text} |");
    }
    let _ = writeln!(w);
}

/// The sweep's figure: one panel per measure of `sw.panels` against the swept value, one
/// curve per (scenario, variant).
fn sweep_figure(sw: &Sweep, curves: &[Curve<'_>]) -> Figure {
    let panels = sw
        .panels
        .iter()
        .map(|m| {
            let sc: Vec<SweepCurve> = curves
                .iter()
                .filter(|(_, _, pts)| pts.iter().any(|(_, o)| m.of(o).is_some()))
                .map(|(sc, v, pts)| SweepCurve {
                    name: format!("{}, {}", sc.name(), v.label),
                    // A finished run without the measure (no cusp) is left out; a diverged
                    // one is a cross.
                    points: pts
                        .iter()
                        .filter(|(_, o)| !o.ok() || m.of(o).is_some())
                        .map(|(x, o)| (*x, if o.ok() { m.of(o) } else { None }))
                        .collect(),
                    color: Some(variant_color(v)),
                    dashed: *sc == ScenarioKind::Heart,
                })
                .collect();
            let (title, y) = m.panel();
            let mut p = plots::sweep_figure("", sw.param, y, &sc, sw.log_x, m.log_y())
                .panels
                .remove(0);
            p.title = title.into();
            p
        })
        .collect();
    let mut fig = Figure::new(sw.title, panels);
    fig.panel_height = 560;
    fig
}
