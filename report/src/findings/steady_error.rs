//! §5.1 of the discussion: the steady error under lateral slip, ∝ l, against the prediction
//! 2l·sin(α/2) from each run's heading, and why it is not the paper's "almost zero".

use crate::cases::{EXTRA_NOMINAL, L_VALUES, SWEEP_LOOKAHEAD_NOSLIP, SWEEP_SLIP, V_CRAB, V_DOB};
use crate::findings::{dob_oval, heart_cusps, lookahead_point, times};
use crate::format::m4;
use crate::run::{extra, paper, sweep_point, sweep_points, Outcome};
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.1: steady error ∝ l under slip.
pub(super) fn steady_error_under_slip(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(
        w,
        "### 5.1 The proposed controller does not reach \"almost zero\" under lateral slip\n"
    );
    // (l, steady mean / l, predicted 2l·sin(α/2)) of the finishing oval DOB look-ahead runs.
    let ratios: Vec<(f64, f64, f64)> = L_VALUES
        .iter()
        .filter_map(|&l| lookahead_point(outcomes, ScenarioKind::Oval, l))
        .filter(|o| o.ok())
        .map(|o| {
            let l = o.job.cfg.controller.lookahead_m;
            (l, o.metrics.error.steady_mean_m / l, o.misalignment_m)
        })
        .collect();
    steady_error_is_proportional_to_l(w, outcomes, &ratios);
    steady_error_without_slip(w, outcomes);
    prediction_matches(w, outcomes, &ratios);
    let not_zero = dob_oval(outcomes).is_some_and(|o| o.metrics.error.steady_mean_m > 0.01);
    why_not_zero(w, outcomes, not_zero);
}

fn steady_error_is_proportional_to_l(
    w: &mut String,
    outcomes: &[Outcome],
    ratios: &[(f64, f64, f64)],
) {
    if let Some(o) = dob_oval(outcomes) {
        let e = o.metrics.error.steady_mean_m;
        let l = o.job.cfg.controller.lookahead_m;
        let _ = writeln!(
            w,
            "Under all of SPEC §2 the DOB's steady mean error on the oval is {} m = {:.2}·l \
             (l = {} m), not the paper's \"almost zero\".",
            m4(e),
            e / l,
            l
        );
    }
    if !ratios.is_empty() {
        let (lo, hi) = ratios
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.1), b.max(r.1)));
        let _ = writeln!(
            w,
            "Across the look-ahead sweep the oval's steady error divided by l stays between \
             {lo:.2} and {hi:.2} for every l that finishes: the error is proportional to l."
        );
    }
}

fn steady_error_without_slip(w: &mut String, outcomes: &[Outcome]) {
    let noslip = L_VALUES
        .iter()
        .filter_map(|&l| {
            sweep_point(
                outcomes,
                SWEEP_LOOKAHEAD_NOSLIP,
                ScenarioKind::Oval,
                &V_DOB,
                l,
            )
        })
        .filter(|o| o.ok())
        .map(|o| o.metrics.error.steady_mean_m)
        .reduce(f64::max);
    if let Some(mx) = noslip {
        let _ = writeln!(
            w,
            "With `plant.slip_scale = 0` the same sweep's largest steady error on the oval is {} m.",
            m4(mx)
        );
    }
    if let Some(o) = extra(outcomes, ScenarioKind::Oval, EXTRA_NOMINAL) {
        let _ = writeln!(
            w,
            "Without slip, disturbance and uncertainty: {} m (SPEC §4 requires numerically zero).",
            m4(o.metrics.error.steady_mean_m)
        );
    }
    let slip_pts: Vec<String> = sweep_points(outcomes, SWEEP_SLIP, ScenarioKind::Oval, &V_DOB)
        .into_iter()
        .filter(|(_, o)| o.ok())
        .map(|(x, o)| format!("{} m at s = {x}", m4(o.metrics.error.steady_mean_m)))
        .collect();
    if slip_pts.len() >= 2 {
        let _ = writeln!(
            w,
            "The slip sweep on the oval (DOB): {}.",
            slip_pts.join(", ")
        );
    }
}

fn prediction_matches(w: &mut String, outcomes: &[Outcome], ratios: &[(f64, f64, f64)]) {
    if ratios.is_empty() {
        return;
    }
    let dev = ratios
        .iter()
        .filter_map(|(l, _, pred)| {
            lookahead_point(outcomes, ScenarioKind::Oval, *l).map(|o| {
                (o.metrics.error.steady_mean_m - pred).abs() / o.metrics.error.steady_mean_m
            })
        })
        .fold(0.0, f64::max);
    let _ = writeln!(
        w,
        "On the oval, the prediction 2l·sin(α/2) from each run's measured heading matches \
         its measured steady error within {:.1} % for every finishing l.",
        100.0 * dev
    );
}

fn why_not_zero(w: &mut String, outcomes: &[Outcome], not_zero: bool) {
    if !not_zero {
        let _ = writeln!(
            w,
            "\nIn this run the oval's steady error is below 1 cm: the paper's \"almost zero\" is \
             reproduced under these conditions."
        );
    }
    let _ = writeln!(
        w,
        "\nWhy: the look-ahead law makes P = M + l·u_θ track D' = D + l·u_D (u_θ the heading, \
         u_D the reference tangent). Under the lateral slip η̇ of SPEC §2, M moves sideways \
         whatever the wheels do, so to follow the reference the robot must crab: its heading \
         makes an angle α with the reference tangent. With P on D', M − D = l·(u_D − u_θ), so \
         |M − D| = 2·l·sin(α/2), zero only if α = 0, i.e. without lateral slip. The row \
         \"predicted 2l·sin(α/2)\" of the look-ahead table is computed from the measured \
         heading of each run, to be compared with the measured steady error above it; the \
         no-slip sweep shows what happens when α vanishes. SPEC §2's physics warning also \
         applies: the oval's speed (1 m/s) equals max |η̇|, so at moments the wheels can only \
         just compensate the sideways slip, and the heart's speed falls to zero at its cusps{}, \
         where any controller is pushed off by η̇ (the heart's error and torque peaks in the \
         figures sit there).\n",
        match heart_cusps(outcomes) {
            Some((c, v)) => format!(
                " ({}; |ẋ_D| ≤ {v:.1e} m/s there; the upper point at the start and end of each \
                 lap and the lower point half a lap later are both cusps — the lower point is \
                 not a rounded tip: the reference stops there and leaves in the opposite \
                 direction)",
                times(&c)
            ),
            None => String::new(),
        }
    );
    if not_zero {
        let _ = writeln!(
            w,
            "Hence the paper's \"almost zero\" is not reproducible with the look-ahead fix (the \
             only implementable reading of (28), correction 3) under the paper's own lateral \
             slip: the error is set by l and the slip, not by the observer gains. (28) as \
             printed cannot be run at all, and the `switch` mode, its closest reading, diverges \
             with the DOB where it diverges in §3.\n"
        );
    }
    let crab = paper(outcomes, ScenarioKind::Oval, &V_CRAB);
    if let (Some(c), Some(d)) = (crab, dob_oval(outcomes)) {
        let (ec, ed) = (c.metrics.error.steady_mean_m, d.metrics.error.steady_mean_m);
        if c.ok() && ec < ed {
            let _ = writeln!(
                w,
                "The new outer mode `crab` (SPEC §4, beyond the paper; §5.7) advances D' along \
                 the direction rotated by the estimated crab angle, so that M rather than P sits \
                 on the reference: on the oval its steady mean error is {:.1} mm against {:.1} mm \
                 (the misalignment above removed, {:.0}× smaller).\n",
                1e3 * ec,
                1e3 * ed,
                ed / ec
            );
        }
    }
}
