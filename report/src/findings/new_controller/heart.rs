//! §5.7: why the heart is lost at the target torque limit, from the runs.

use super::limits::{holds, HOLD_BOUND_M};
use crate::cases::{
    Variant, ALL, EXTRA_ONREF, EXTRA_ONREF_CRAB, SWEEP_TORQUE_LIMIT, TARGET_TORQUE_NM, V_CRAB,
};
use crate::findings::{heart_cusps, phase};
use crate::format::{m4, nm};
use crate::run::{extra, paper, sweep_point, sweep_points, Outcome, SlowReference};
use msgs::config::ScenarioKind;
use sim::metrics::CUSP_MARGIN_S;
use sim::trace::TraceRow;
use std::fmt::Write as _;

/// §5.7: why the heart fails under the target limit, from the runs: where its divergences sit
/// (the initial approach or after a cusp), whether the oval is held at that limit, how much of
/// the run the reference is slower than the slip, and the torque the unlimited run takes near
/// the cusps against elsewhere.
pub(super) fn heart_under_the_target_limit(w: &mut String, outcomes: &[Outcome]) {
    let Some(free) = paper(outcomes, ScenarioKind::Heart, &V_CRAB) else {
        return;
    };
    let Some((cusps, _)) = heart_cusps(outcomes) else {
        return;
    };
    let first_later = cusps.iter().copied().find(|c| *c > 0.0);
    let crab_finishes =
        at_target_limit(outcomes, ScenarioKind::Heart, &V_CRAB).is_some_and(Outcome::ok);
    let _ = writeln!(
        w,
        "{} at {TARGET_TORQUE_NM} N·m, from the runs (what these laws do and ask for, not a \
         proof of what no law could do). First, at that limit:\n",
        if crab_finishes {
            "The heart"
        } else {
            "Why our controllers lose the heart"
        }
    );
    let (in_approach, heart_runs) = heart_at_the_limit(w, outcomes, &cusps, first_later);
    let (oval_held, oval_runs) = oval_at_the_limit(w, outcomes);
    if heart_runs > 0 && in_approach == heart_runs {
        lost_in_the_approach(w, outcomes, free, oval_runs > 0 && oval_held == 0);
    }
    diverged_after_a_cusp(w, outcomes, &cusps, first_later);
    if let Some(s) = &free.slow_reference {
        slower_than_the_slip(w, free, s);
    }
    cusp_torque_demand(w, free);
}

/// The point of the torque-limit sweep at the target limit for `v` on `sc`.
fn at_target_limit<'a>(
    outcomes: &'a [Outcome],
    sc: ScenarioKind,
    v: &Variant,
) -> Option<&'a Outcome> {
    sweep_point(outcomes, SWEEP_TORQUE_LIMIT, sc, v, TARGET_TORQUE_NM)
}

/// Each controller's run on `sc` at the target limit, in [`ALL`]'s order (those that ran).
fn runs_at_target_limit(
    outcomes: &[Outcome],
    sc: ScenarioKind,
) -> impl Iterator<Item = (&'static Variant, &Outcome)> {
    ALL.iter()
        .filter_map(move |v| at_target_limit(outcomes, sc, v).map(|o| (v, o)))
}

/// One bullet per controller on the heart at the target limit; (the runs lost before the
/// first cusp after the start, the runs).
fn heart_at_the_limit(
    w: &mut String,
    outcomes: &[Outcome],
    cusps: &[f64],
    first_later: Option<f64>,
) -> (usize, usize) {
    let mut in_approach = 0;
    let mut heart_runs = 0;
    for (v, o) in runs_at_target_limit(outcomes, ScenarioKind::Heart) {
        heart_runs += 1;
        if o.diverged_t
            .is_some_and(|t| first_later.is_some_and(|c| t < c))
        {
            in_approach += 1;
        }
        let _ = writeln!(
            w,
            "- heart {} at {TARGET_TORQUE_NM} N·m: {}.",
            v.label,
            match o.diverged_t {
                Some(t) => format!("diverged at t = {t:.2} s, {}", phase(cusps, t)),
                None => format!(
                    "finished, max error within ±{CUSP_MARGIN_S} s of the cusps {} m, \
                     saturated fraction {:.3}",
                    o.metrics
                        .error
                        .cusp_max_m
                        .map(m4)
                        .unwrap_or_else(|| "n/a".into()),
                    o.metrics.torque_saturated_fraction
                ),
            }
        );
    }
    (in_approach, heart_runs)
}

/// One bullet per controller on the oval at the target limit; (the runs that hold it
/// ([`holds`]), the runs).
fn oval_at_the_limit(w: &mut String, outcomes: &[Outcome]) -> (usize, usize) {
    let mut oval_held = 0;
    let mut oval_runs = 0;
    for (v, o) in runs_at_target_limit(outcomes, ScenarioKind::Oval) {
        oval_runs += 1;
        let held = holds(o);
        oval_held += held as usize;
        let _ = writeln!(
            w,
            "- oval {} at {TARGET_TORQUE_NM} N·m: {}.",
            v.label,
            match o.diverged_t {
                Some(t) => format!("diverged at t = {t:.2} s"),
                None => format!(
                    "finished, {} (steady mean {} m, steady max {} m), saturated fraction {:.3}",
                    if held { "held" } else { "not held" },
                    m4(o.metrics.error.steady_mean_m),
                    m4(o.metrics.error.steady_max_m),
                    o.metrics.torque_saturated_fraction
                ),
            }
        );
    }
    (oval_held, oval_runs)
}

/// Every controller is lost before the heart's first cusp after the start: the approach from
/// the initial error, or (the runs started on the reference) leaving the cusp at t = 0;
/// `oval_lost`: none of the controllers holds the oval at the target limit either.
fn lost_in_the_approach(w: &mut String, outcomes: &[Outcome], free: &Outcome, oval_lost: bool) {
    // The same limit started on the reference (no initial error): is it the approach?
    let onref: Vec<(&str, &Outcome)> = [("DOB", EXTRA_ONREF), ("DOB crab", EXTRA_ONREF_CRAB)]
        .iter()
        .filter_map(|(l, n)| extra(outcomes, ScenarioKind::Heart, n).map(|o| (*l, o)))
        .collect();
    let onref_lost = !onref.is_empty() && onref.iter().all(|(_, o)| o.diverged_t.is_some());
    let e0 = free.rows.first().map(TraceRow::error_m).unwrap_or(f64::NAN);
    let oval = if oval_lost {
        format!(
            ", as it fails the oval, which none of the controllers holds at \
             {TARGET_TORQUE_NM} N·m (held: finished with steady max ≤ {HOLD_BOUND_M} m)"
        )
    } else {
        String::new()
    };
    if onref.is_empty() {
        let _ = writeln!(
            w,
            "\nEvery controller is lost at {TARGET_TORQUE_NM} N·m before the heart's first \
             cusp after the start, in the approach from the initial error ({e0:.2} m){oval}."
        );
    } else {
        let each: Vec<String> = onref
            .iter()
            .map(|(l, o)| match o.diverged_t {
                Some(t) => format!("{l} diverged at t = {t:.2} s"),
                None => {
                    format!(
                        "{l} finished (max error within ±{CUSP_MARGIN_S} s of the cusps {} m)",
                        o.metrics
                            .error
                            .cusp_max_m
                            .map(m4)
                            .unwrap_or_else(|| "n/a".into())
                    )
                }
            })
            .collect();
        let _ = writeln!(
            w,
            "\nEvery controller is lost at {TARGET_TORQUE_NM} N·m before the heart's first \
             cusp after the start{oval}. Started on the reference instead, at its cusp with \
             the heading it leaves in and no initial error (the extra cases of §3): {}. {}",
            each.join("; "),
            if onref_lost {
                format!(
                    "So the initial error ({e0:.2} m) is not the cause: leaving the cusp at \
                     t = 0 under the slip already loses the robot at this limit."
                )
            } else {
                format!(
                    "So at this limit it is the approach from the initial error ({e0:.2} m) \
                     that fails."
                )
            }
        );
    }
}

/// "Second, the cusps": per controller, the torque limits under which it diverges after a cusp.
fn diverged_after_a_cusp(
    w: &mut String,
    outcomes: &[Outcome],
    cusps: &[f64],
    first_later: Option<f64>,
) {
    let _ = writeln!(
        w,
        "\nSecond, the cusps. Under the limits where the heart gets past its approach, the runs \
         that still diverge do so after a cusp:\n"
    );
    for v in ALL {
        let after: Vec<String> = sweep_points(outcomes, SWEEP_TORQUE_LIMIT, ScenarioKind::Heart, v)
            .iter()
            .filter_map(|(x, o)| {
                let t = o.diverged_t?;
                first_later
                    .is_some_and(|c| t >= c)
                    .then(|| format!("{x} N·m at t = {t:.2} s ({})", phase(cusps, t)))
            })
            .collect();
        let _ = writeln!(
            w,
            "- {}: {}.",
            v.label,
            if after.is_empty() {
                "none".to_string()
            } else {
                after.join(", ")
            }
        );
    }
}

/// The bullet on how much of the heart's run the reference is slower than the slip, and around
/// each cusp.
fn slower_than_the_slip(w: &mut String, free: &Outcome, s: &SlowReference) {
    let around: Vec<String> = s
        .around_cusps
        .iter()
        .map(|(c, a, b)| {
            if *a == 0.0 && *b == 0.0 {
                format!("t = {c} s: not slower there")
            } else {
                format!("t = {c} s: from {a:.2} s before to {b:.2} s after")
            }
        })
        .collect();
    let _ = writeln!(
        w,
        "- The reference speed V = |ẋ_D| is below the lateral slip |η̇| (the slip the plant \
         applied, `plant::Signals`) over {:.1} % of the heart's {} s; around each cusp, \
         without a break: {}.",
        100.0 * s.fraction,
        free.job.cfg.duration_s(),
        around.join("; ")
    );
}

/// The torque the unlimited crab run takes near the cusps against elsewhere, and what that
/// says about the target limit.
fn cusp_torque_demand(w: &mut String, free: &Outcome) {
    let c = &free.cusps;
    if let (Some(pn), Some(pa), Some(mn), Some(ma)) = (
        c.tau_p99_near_nm,
        c.tau_p99_away_nm,
        c.tau_max_near_nm,
        c.tau_max_away_nm,
    ) {
        let _ =
            writeln!(
            w,
            "- The unlimited crab run (`{}`) takes, within ±{CUSP_MARGIN_S} s of the cusps after \
             the start, |τ| p99 {} N·m and max {} N·m; elsewhere (t > {CUSP_MARGIN_S} s) p99 {} \
             N·m and max {} N·m. Peak wheel speed |φ̇| near the cusps {} rad/s, elsewhere {} \
             rad/s.",
            free.job.id,
            nm(pn),
            nm(mn),
            nm(pa),
            nm(ma),
            c.wheel_max_near_rad_s.map(nm).unwrap_or_else(|| "n/a".into()),
            c.wheel_max_away_rad_s.map(nm).unwrap_or_else(|| "n/a".into()),
        );
        let verdict = if pa <= TARGET_TORQUE_NM && pn > TARGET_TORQUE_NM {
            format!(
                "away from the cusps {TARGET_TORQUE_NM} N·m covers 99 % of what the unlimited \
                 law asks for; within ±{CUSP_MARGIN_S} s of them its 99th percentile is {:.0}× \
                 the limit",
                pn / TARGET_TORQUE_NM
            )
        } else if pn > TARGET_TORQUE_NM {
            format!(
                "both near the cusps and away from them the unlimited law asks for more than \
                 {TARGET_TORQUE_NM} N·m at its 99th percentile"
            )
        } else {
            format!(
                "the unlimited law's 99th percentile is within {TARGET_TORQUE_NM} N·m near the \
                 cusps too, so the torque alone does not explain a failure there"
            )
        };
        let _ = writeln!(
            w,
            "\nWhile V < |η̇|, M cannot follow D whatever the wheels do: its lateral velocity in \
             the body frame is η̇, so the reference is left behind until it is faster than the \
             slip again, and the only way the law keeps P (l ahead of M) near D' is to spin the \
             robot fast enough that P's own lateral motion cancels η̇ (a yaw rate of the order \
             of |η̇|/l), which takes wheel speeds and torques far above those of tracking. In \
             the runs, {verdict}. (Under a limit the position loop also rate-limits v_d, so a \
             limited run asks for less than the unlimited one: these percentiles are the \
             unlimited law's demand, not a bound on what a limited law needs.)\n"
        );
    }
}
