//! §5.3 of the discussion: the DOB's torque impulses against the step (19) predicts, and what a
//! torque limit costs.

use crate::cases::{Variant, ALL, SCENARIOS, SWEEP_TORQUE_LIMIT, V_DOB};
use crate::findings::{dob_oval, heart_cusps, phase, times};
use crate::format::nm;
use crate::run::{paper, sweep_points, Outcome};
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.3: the DOB's torque impulses and what a torque limit costs.
pub(super) fn torque_peaks(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.3 Torque peaks of the observer-based inner loop\n");
    for sc in SCENARIOS {
        if let Some(o) = paper(outcomes, sc, &V_DOB) {
            let _ = writeln!(
                w,
                "- {}: peak |τ| {} N·m in the first 0.1 s against a predicted M·(L1 + C1)·Δv_d \
                 of {} N·m; {} N·m after the first second.",
                sc.name(),
                nm(o.tau_peak_early_nm),
                nm(o.impulse_pred_nm),
                nm(o.tau_peak_late_nm)
            );
        }
    }
    let dob_oval = dob_oval(outcomes);
    let _ = writeln!(
        w,
        "\nThe paper does not show torques. Our DOB's torques are impulsive because L1 = {} \
         1/s turns every {} ms step of v_d into a jump of ≈ M·(L1 + C1)·Δv_d; a real drive \
         would saturate. The torque-limit sweep (§4) shows what a limit costs.\n",
        dob_oval
            .map(|o| o.job.cfg.controller.dob.l1)
            .unwrap_or(f64::NAN),
        dob_oval
            .map(|o| 1000.0 * o.job.cfg.rates.outer_dt())
            .unwrap_or(f64::NAN),
    );
    for v in ALL {
        smallest_torque_limit(w, outcomes, v);
    }
    let _ = writeln!(
        w,
        "\nA finish is not good tracking: the steady errors of the torque-limit table show \
         where a limit that is survived still costs accuracy. Divergence times on the heart \
         under a limit{}:",
        match heart_cusps(outcomes) {
            Some((c, _)) => format!(
                " (its cusps, where the reference stops and leaves in the opposite direction, \
                 are at {})",
                times(&c)
            ),
            None => String::new(),
        }
    );
    for v in ALL {
        let _ = writeln!(
            w,
            "- {}: {}.",
            v.label,
            heart_limit_divergences(outcomes, v)
        );
    }
    let _ = writeln!(w);
}

/// One bullet of §5.3: the smallest swept torque limit with which `v` finishes both scenarios.
fn smallest_torque_limit(w: &mut String, outcomes: &[Outcome], v: &Variant) {
    let points = |sc: &ScenarioKind| sweep_points(outcomes, SWEEP_TORQUE_LIMIT, *sc, v);
    let mut xs: Vec<f64> = SCENARIOS.iter().flat_map(&points).map(|(x, _)| x).collect();
    if xs.is_empty() {
        return;
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let finishes_both = |x: f64| {
        SCENARIOS
            .iter()
            .all(|sc| points(sc).iter().any(|(px, o)| *px == x && o.ok()))
    };
    let smallest = xs.into_iter().find(|x| finishes_both(*x));
    let _ = writeln!(
        w,
        "- {} with `robot.torque_limit_nm`: the smallest swept limit that finishes on \
         both scenarios is {}.",
        v.label,
        smallest
            .map(|x| format!("{x} N·m"))
            .unwrap_or_else(|| "none".into())
    );
}

/// "x N·m at t = .. s (phase)" for each torque limit under which `v` diverges on the heart.
fn heart_limit_divergences(outcomes: &[Outcome], v: &Variant) -> String {
    let cusps = heart_cusps(outcomes).map(|c| c.0).unwrap_or_default();
    let t: Vec<String> = sweep_points(outcomes, SWEEP_TORQUE_LIMIT, ScenarioKind::Heart, v)
        .iter()
        .filter_map(|(x, o)| {
            o.diverged_t
                .map(|t| format!("{x} N·m at t = {t:.2} s ({})", phase(&cusps, t)))
        })
        .collect();
    if t.is_empty() {
        "none".to_string()
    } else {
        t.join(", ")
    }
}
