//! §5.7: the targets for the new controller as a met/not-met table.

use super::AIM_CUSP_M;
use crate::cases::{SWEEP_TORQUE_LIMIT, TARGET_TORQUE_NM, V_CRAB, V_CRAB_PLAN};
use crate::format::status;
use crate::run::{paper, sweep_point, Outcome};
use msgs::config::ScenarioKind;
use sim::metrics::CUSP_MARGIN_S;
use sim::trace::TraceRow;
use std::fmt::Write as _;

/// The first time after which |D − M| stays ≤ `band` to the end of `rows`, if the last sample
/// is inside.
fn settling_time(rows: &[TraceRow], band: f64) -> Option<f64> {
    match rows.iter().rposition(|r| r.error_m() > band) {
        None => rows.first().map(|r| r.t),
        Some(i) => rows.get(i + 1).map(|r| r.t),
    }
}

/// One row of the targets table: the measured text and whether the target is met.
struct Check {
    case: String,
    target: String,
    run: String,
    measured: String,
    met: bool,
}

/// `value(o) ≤ limit_mm` on a run that must have finished.
fn at_most(
    case: &str,
    target: &str,
    o: Option<&Outcome>,
    limit_mm: f64,
    value: impl Fn(&Outcome) -> Option<f64>,
) -> Option<Check> {
    let o = o?;
    let (measured, met) = match o.diverged_t {
        Some(t) => (format!("diverged at t = {t:.2} s"), false),
        None => {
            let v = 1e3 * value(o)?;
            (
                format!("{v:.1} mm ({:.2}× the bound)", v / limit_mm),
                v <= limit_mm,
            )
        }
    };
    Some(Check {
        case: case.into(),
        target: format!("{target} ≤ {limit_mm} mm"),
        run: o.job.id.clone(),
        measured,
        met,
    })
}

/// The targets without a torque limit, mm: oval steady mean and max, heart tracking mean
/// and max (and the oval settles within the 2 cm band).
pub(super) const OVAL_STEADY_MEAN_MM: f64 = 5.0;
pub(super) const OVAL_STEADY_MAX_MM: f64 = 10.0;
pub(super) const HEART_TRACKING_MEAN_MM: f64 = 5.0;
pub(super) const HEART_TRACKING_MAX_MM: f64 = 20.0;

/// The four targets under the target torque limit, on the torque-limit sweep's oval and
/// heart points of one controller; `limited` names the case ("torque limit 20 N·m", …).
fn limited_checks(limited: &str, oval: Option<&Outcome>, heart: Option<&Outcome>) -> Vec<Check> {
    let mut rows = Vec::new();
    rows.extend(at_most(
        &format!("oval, {limited}"),
        "steady mean",
        oval,
        8.0,
        |o| Some(o.metrics.error.steady_mean_m),
    ));
    rows.extend(at_most(
        &format!("oval, {limited}"),
        "steady max",
        oval,
        30.0,
        |o| Some(o.metrics.error.steady_max_m),
    ));
    rows.extend(heart.map(|o| Check {
        case: format!("heart, {limited}"),
        target: format!("finishes its {} s", o.job.cfg.duration_s()),
        run: o.job.id.clone(),
        measured: status(o).replace("**", ""),
        met: o.ok(),
    }));
    rows.extend(at_most(
        &format!("heart, {limited}"),
        &format!("max error within ±{CUSP_MARGIN_S} s of the cusps"),
        heart,
        1000.0 * AIM_CUSP_M,
        |o| o.metrics.error.cusp_max_m,
    ));
    rows
}

/// A met/not-met table of `rows`.
fn checks_table(w: &mut String, rows: &[Check]) {
    let _ = writeln!(w, "| case | target | run | measured | met |");
    let _ = writeln!(w, "|---|---|---|---|---|");
    for c in rows {
        let _ = writeln!(
            w,
            "| {} | {} | `{}` | {} | {} |",
            c.case,
            c.target,
            c.run,
            c.measured,
            if c.met { "met" } else { "**not met**" }
        );
    }
}

/// §5.7, the targets of the issue as a met/not-met table.
pub(super) fn targets_table(w: &mut String, outcomes: &[Outcome]) {
    let oval = paper(outcomes, ScenarioKind::Oval, &V_CRAB);
    let heart = paper(outcomes, ScenarioKind::Heart, &V_CRAB);
    let lim = |sc| sweep_point(outcomes, SWEEP_TORQUE_LIMIT, sc, &V_CRAB, TARGET_TORQUE_NM);
    let (oval_l, heart_l) = (lim(ScenarioKind::Oval), lim(ScenarioKind::Heart));
    let free = "no torque limit";
    let limited = format!("torque limit {TARGET_TORQUE_NM} N·m");
    let band = 0.02;
    let mut rows: Vec<Check> = Vec::new();
    let mut push = |c: Option<Check>| rows.extend(c);
    push(at_most(
        &format!("oval, {free}"),
        "steady mean",
        oval,
        OVAL_STEADY_MEAN_MM,
        |o| Some(o.metrics.error.steady_mean_m),
    ));
    push(at_most(
        &format!("oval, {free}"),
        "steady max",
        oval,
        OVAL_STEADY_MAX_MM,
        |o| Some(o.metrics.error.steady_max_m),
    ));
    push(oval.map(|o| {
        let t = if o.ok() {
            settling_time(&o.rows, band)
        } else {
            None
        };
        Check {
            case: format!("oval, {free}"),
            target: format!("settles within the {} cm band", 100.0 * band),
            run: o.job.id.clone(),
            measured: match (o.diverged_t, t) {
                (Some(d), _) => format!("diverged at t = {d:.2} s"),
                (None, Some(t)) => format!("from t = {t:.2} s"),
                (None, None) => {
                    let last = o
                        .rows
                        .iter()
                        .rev()
                        .take_while(|r| r.t >= 0.5 * o.job.cfg.duration_s());
                    let over = last.filter(|r| r.error_m() > band).count();
                    format!("never ({over} ticks of the last half outside)")
                }
            },
            met: t.is_some(),
        }
    }));
    push(at_most(
        &format!("heart, {free}"),
        "tracking mean",
        heart,
        HEART_TRACKING_MEAN_MM,
        |o| Some(o.metrics.error.tracking_mean_m),
    ));
    push(at_most(
        &format!("heart, {free}"),
        "tracking max",
        heart,
        HEART_TRACKING_MAX_MM,
        |o| Some(o.metrics.error.tracking_max_m),
    ));
    rows.extend(limited_checks(&limited, oval_l, heart_l));
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "The issue's targets for the new controller, each checked on the run named (the paper's \
         case with `outer_mode = crab`, or the point of the torque-limit sweep):\n"
    );
    checks_table(w, &rows);
    let met = rows.iter().filter(|c| c.met).count();
    let _ = writeln!(w, "\n{met} of {} targets met.\n", rows.len());
    // The same limited targets with the cusp planner; without a torque limit the planner is not
    // built, so the unlimited rows above are its runs too.
    let plan = |sc| {
        sweep_point(
            outcomes,
            SWEEP_TORQUE_LIMIT,
            sc,
            &V_CRAB_PLAN,
            TARGET_TORQUE_NM,
        )
    };
    let (oval_p, heart_p) = (plan(ScenarioKind::Oval), plan(ScenarioKind::Heart));
    let planned = limited_checks(&format!("{limited}, cusp planner"), oval_p, heart_p);
    if planned.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "With the cusp planner (`controller.cusp.enabled = true`, `outer_loop::cusp`, below), \
         the limited targets on the same points of the torque-limit sweep:\n"
    );
    checks_table(w, &planned);
    let unlimited = rows.len().saturating_sub(4);
    let unlimited_met = rows.iter().take(unlimited).filter(|c| c.met).count();
    let p_met = planned.iter().filter(|c| c.met).count();
    let _ = writeln!(
        w,
        "\n{p_met} of {} met. The planner is built only under a torque limit, so the {unlimited} \
         targets without one are the runs above ({unlimited_met} of them met): with the planner \
         the new controller meets {} of {} targets.\n",
        planned.len(),
        unlimited_met + p_met,
        unlimited + planned.len()
    );
}
