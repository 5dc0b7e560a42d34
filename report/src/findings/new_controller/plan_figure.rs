//! §5.7: the figure of the plans at the heart's cusps beside the run.

use crate::cases::TARGET_TORQUE_NM;
use crate::manoeuvre;
use crate::orbit;
use crate::run::Outcome;
use outer_loop::Trajectory;
use sim::metrics::CUSP_MARGIN_S;
use sim::plots::{self, Figure, Panel, Series};
use sim::trace::TraceRow;

/// What `cusp_leaving` finds at one cusp, and what its figure draws.
pub(super) struct CuspPlans {
    /// The cusp's time, s.
    pub(super) cusp: f64,
    /// The measured max error within ±[`CUSP_MARGIN_S`] of it, m.
    pub(super) error: f64,
    /// Its slow interval, s.
    pub(super) interval: (f64, f64),
    /// The circles on M's axis that leave in step, D behind and ahead: (radius, how it goes).
    pub(super) circles: [Option<(f64, orbit::Leaving)>; 2],
    /// The plan of least torque within the aim's radius.
    pub(super) plan: Option<(orbit::Plan, orbit::Leaving)>,
    /// The manoeuvre from the track and back of least torque within it: (pad, it, how it goes).
    pub(super) manoeuvre: Option<(f64, manoeuvre::Manoeuvre, manoeuvre::Outcome)>,
    /// That manoeuvre with its forward speed free at every knot and its heading searched again.
    pub(super) refined: Option<manoeuvre::Refined>,
}

/// M's (x, y) in `rows` within ±[`CUSP_MARGIN_S`] of the cusp at `cusp`, s.
fn m_near(rows: &[TraceRow], cusp: f64) -> Vec<(f64, f64)> {
    rows.iter()
        .filter(|r| (r.t - cusp).abs() <= CUSP_MARGIN_S)
        .map(|r| (r.x, r.y))
        .collect()
}

/// The figure of [`cusp_leaving`](super::leaving::cusp_leaving): per cusp with a plan, one x–y
/// panel with D over the cusp's ±[`CUSP_MARGIN_S`], M in `o`'s run (re-simulated with its trace), M
/// on the plan and M on the refined manoeuvre from the track and back.
pub(super) fn cusp_plan_figure(
    o: &Outcome,
    model: &plant::Model,
    found: &[CuspPlans],
    followed: Option<&crate::followed::FollowedRun>,
) -> Option<Figure> {
    let traj = &Trajectory::heart();
    let mut job = o.job.clone();
    job.capture = true;
    let run = crate::run::execute(&job);
    // The same run with the cusp planner.
    job.cfg.controller.cusp.enabled = true;
    let planned = crate::run::execute(&job);
    let panels: Vec<Panel> = found
        .iter()
        .filter_map(|f| {
            let (c, (from, to)) = (f.cusp, f.interval);
            let (plan, at) = f.plan.as_ref()?;
            let near: Vec<&TraceRow> = run
                .rows
                .iter()
                .filter(|r| (r.t - c).abs() <= CUSP_MARGIN_S)
                .collect();
            let d: Vec<(f64, f64)> = near.iter().map(|r| (r.x_d, r.y_d)).collect();
            let m: Vec<(f64, f64)> = near.iter().map(|r| (r.x, r.y)).collect();
            let p: Vec<(f64, f64)> = orbit::plan_path(model, traj, from, to, plan)
                .into_iter()
                .map(|(_, x, y)| (x, y))
                .collect();
            let mut series = vec![
                Series::dashed("reference D", d, plots::BLACK_RGB),
                Series::line(
                    format!("M, crab at {TARGET_TORQUE_NM} N·m"),
                    m,
                    plots::color(1),
                ),
                Series::line("M, plan (V < |η̇|)", p, plots::color(0)),
            ];
            let mut title = format!(
                "cusp at {c} s: plan within {:.2} m at {:.1} N·m",
                at.radius, at.torque
            );
            if let Some(r) = &f.refined {
                let path = r
                    .path(model, traj)
                    .into_iter()
                    .map(|[x, y]| (x, y))
                    .collect();
                series.push(Series::line(
                    "M, manoeuvre from the track and back",
                    path,
                    plots::color(2),
                ));
                title += &format!("; manoeuvre {:.1} N·m", r.fine.torque);
            }
            let pm = m_near(&planned.rows, c);
            if !pm.is_empty() {
                series.push(Series::line(
                    format!("M, crab + cusp planner at {TARGET_TORQUE_NM} N·m"),
                    pm,
                    plots::color(4),
                ));
            }
            if let Some(f) = followed.filter(|f| f.cusps.iter().any(|x| x.cusp == c)) {
                series.push(Series::line(
                    format!("M, manoeuvres fed through the loops at {TARGET_TORQUE_NM} N·m"),
                    m_near(&f.rows, c),
                    plots::color(3),
                ));
            }
            let mut panel = Panel::new(title, "x (m)", "y (m)", series);
            panel.equal_aspect = true;
            Some(panel)
        })
        .collect();
    (!panels.is_empty()).then(|| Figure {
        title: "The heart's cusps: plans that leave in step, manoeuvres, and the run".into(),
        width: plots::WIDTH_PX,
        panel_height: 600,
        panels,
    })
}
