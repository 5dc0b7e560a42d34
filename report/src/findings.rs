//! The generated discussion, §5 of the report, and the one-line findings under each sweep.
//!
//! Theory of operation. Every sentence either prints numbers taken from the outcomes or is
//! chosen by a condition evaluated on them ("diverged", "below", "above", "met"); nothing is
//! assumed about a run that was not made (a missing run drops its sentence or its row).
//! [`findings`] writes the subsections 5.1–5.7, one function each; the entries they argue from
//! are named by the constants of [`super::cases`]. [`sweep_findings`] depends on nothing but
//! the sweep's own points, so a new sweep gets its findings for free.
//!
//! Each subsection is a module of `findings/`: `steady_error` (5.1), `lookahead` (5.2),
//! `torque_peaks` (5.3), `smc` (5.4), `overshoot` (5.5), `rates` (5.6) and `new_controller`
//! (5.7, itself in parts); this file keeps the sweep findings and the look-ups they share.

mod lookahead;
mod new_controller;
mod overshoot;
mod rates;
mod smc;
mod steady_error;
mod torque_peaks;

use super::cases::{value_text, Sweep, SWEEP_LOOKAHEAD, V_DOB};
use super::format::Figures;
use super::run::{paper, sweep_point, Curve, Outcome};
use super::ReportError;
use lookahead::choice_of_lookahead;
use msgs::config::ScenarioKind;
use new_controller::new_controller;
use outer_loop::Trajectory;
use overshoot::overshoot_and_oscillation;
use rates::loop_rates;
use smc::smc_baseline;
use std::fmt::Write as _;
use steady_error::steady_error_under_slip;
use torque_peaks::torque_peaks;

/// Generated one-line conclusions under a sweep's table: per curve, which points diverged and
/// when.
pub(super) fn sweep_findings(w: &mut String, sw: &Sweep, curves: &[Curve<'_>]) {
    for (sc, v, pts) in curves {
        let (ok, _) = split_finished(pts);
        let name = format!("{} {}", sc.name(), v.label);
        let bad: Vec<String> = pts
            .iter()
            .filter_map(|(x, o)| {
                o.diverged_t
                    .map(|t| format!("{} (at t = {t:.2} s)", value_text(sw.key, *x)))
            })
            .collect();
        let line = if bad.is_empty() {
            format!("{name}: every point finished.")
        } else if ok.is_empty() {
            format!(
                "{name}: every point diverged: {} = {}.",
                sw.key,
                bad.join(", ")
            )
        } else {
            format!("{name}: diverged at {} = {}.", sw.key, bad.join(", "))
        };
        let _ = writeln!(w, "- {line}");
    }
    let _ = writeln!(w);
}

/// The x of the points that finished and of those that diverged, in point order.
fn split_finished(pts: &[(f64, &Outcome)]) -> (Vec<f64>, Vec<f64>) {
    let xs = |finished: bool| {
        pts.iter()
            .filter(|(_, o)| o.ok() == finished)
            .map(|(x, _)| *x)
            .collect()
    };
    (xs(true), xs(false))
}

/// The generated discussion: facts checked on the runs, with the numbers they rest on.
pub(super) fn findings(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(w, "## 5. Where and why our results differ from the paper\n");
    steady_error_under_slip(w, outcomes);
    choice_of_lookahead(w, outcomes);
    torque_peaks(w, outcomes);
    smc_baseline(w, outcomes);
    overshoot_and_oscillation(w, outcomes);
    loop_rates(w, outcomes);
    new_controller(w, outcomes, figs, quick)
}

/// The DOB's oval paper run.
fn dob_oval(outcomes: &[Outcome]) -> Option<&Outcome> {
    paper(outcomes, ScenarioKind::Oval, &V_DOB)
}

/// The point of the look-ahead sweep (full slip, DOB) at l on `sc`.
fn lookahead_point(outcomes: &[Outcome], sc: ScenarioKind, l: f64) -> Option<&Outcome> {
    sweep_point(outcomes, SWEEP_LOOKAHEAD, sc, &V_DOB, l)
}

/// The heart's cusps within its paper run and the largest |ẋ_D| at them, m/s.
fn heart_cusps(outcomes: &[Outcome]) -> Option<(Vec<f64>, f64)> {
    let o = paper(outcomes, ScenarioKind::Heart, &V_DOB)?;
    let traj = &Trajectory::heart();
    let cusps = traj.cusps(o.job.cfg.duration_s());
    let v = cusps
        .iter()
        .map(|c| {
            let v = traj.sample(*c).v;
            v[0].hypot(v[1])
        })
        .fold(0.0, f64::max);
    Some((cusps, v))
}

/// "t = 0, 20, 40 s".
fn times(ts: &[f64]) -> String {
    let t: Vec<String> = ts.iter().map(|t| format!("{t}")).collect();
    format!("t = {} s", t.join(", "))
}

/// Where a divergence at `t` sits among the reference's cusps: in the initial approach (before
/// the first cusp after the start) or how long after the last cusp before it.
fn phase(cusps: &[f64], t: f64) -> String {
    let later: Vec<f64> = cusps.iter().copied().filter(|c| *c > 0.0).collect();
    match later.iter().rev().find(|c| **c <= t) {
        Some(c) => format!("{:.2} s after the cusp at t = {c} s", t - c),
        None => match later.first() {
            Some(first) => format!(
                "in the initial approach, before the first cusp after the start (t = {first} s)"
            ),
            None => "no cusp".into(),
        },
    }
}
