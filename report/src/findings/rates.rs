//! §5.6 of the discussion: the loop rates, the slowest outer rates that finish.

use crate::cases::{
    Sweep, Variant, BOTH, INNER_RATE_KEY, SCENARIOS, SWEEPS, SWEEP_OUTER_RATE, V_DOB,
};
use crate::findings::split_finished;
use crate::format::{m4, nm};
use crate::run::{sweep_points, Outcome};
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.6: the slowest outer rates that finish, on the default rates and on the rate grid.
pub(super) fn loop_rates(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.6 Loop rates\n");
    for sc in SCENARIOS {
        outer_rate_bullet(w, outcomes, sc);
    }
    for sw in SWEEPS {
        if let Some(inner) = sw.fixed_value(INNER_RATE_KEY) {
            for v in BOTH {
                rate_grid_bullet(w, outcomes, sw, inner, v);
            }
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's gains are continuous-time. An earlier version of this report integrated \
         the observers' `ż` exactly but kept L on the sampled e, which leaves the \
         estimation-error pole at 1 − L2·Δt: the outer loop then needed about 150–200 Hz and \
         diverged at 100 Hz and below, and the boundary was blamed on the loop delay. With the \
         discrete gain K the pole is e^{{−L2·Δt}} ∈ (0, 1) at every rate: the observers' \
         stability no longer depends on the loop rate. The rates still change the result, \
         through the loop delay and the v_d held between outer steps; what the sweeps show:"
    );
    rate_effect(w, outcomes);
}

/// §5.6, closing bullets: which swept DOB outer rates diverge (every rate-grid sweep
/// included), and how the steady error and the peak torque of the default-rates sweep change
/// from its fastest to its slowest finishing rate.
fn rate_effect(w: &mut String, outcomes: &[Outcome]) {
    let mut all = 0;
    let mut diverged = Vec::new();
    for sw in SWEEPS.iter().filter(|s| s.key == "rates.outer_hz") {
        for sc in SCENARIOS {
            for (x, o) in sweep_points(outcomes, sw.id, sc, &V_DOB) {
                all += 1;
                if !o.ok() {
                    diverged.push(format!("{} {} at {x} Hz", sw.id, sc.name()));
                }
            }
        }
    }
    if all == 0 {
        return;
    }
    let _ = writeln!(
        w,
        "\n- DOB: {} of {all} swept outer-rate points diverge{}.",
        diverged.len(),
        if diverged.is_empty() {
            ": no rate boundary is left within the swept range, down to its slowest rate"
                .to_string()
        } else {
            format!(" ({})", diverged.join(", "))
        }
    );
    for sc in SCENARIOS {
        let pts: Vec<(f64, &Outcome)> = sweep_points(outcomes, SWEEP_OUTER_RATE, sc, &V_DOB)
            .into_iter()
            .filter(|(_, o)| o.ok())
            .collect();
        let (Some(slow), Some(fast)) = (
            pts.iter().min_by(|a, b| a.0.total_cmp(&b.0)),
            pts.iter().max_by(|a, b| a.0.total_cmp(&b.0)),
        ) else {
            continue;
        };
        if slow.0 == fast.0 {
            continue;
        }
        let _ = writeln!(
            w,
            "- {} DOB, outer {} Hz → {} Hz: steady mean {} m → {} m, peak torque {} N·m → {} N·m.",
            sc.name(),
            fast.0,
            slow.0,
            m4(fast.1.metrics.error.steady_mean_m),
            m4(slow.1.metrics.error.steady_mean_m),
            nm(fast.1.metrics.torque_peak_nm),
            nm(slow.1.metrics.torque_peak_nm),
        );
    }
    let _ = writeln!(w);
}

/// One bullet of §5.6: the outer-rate sweep of the DOB on `sc`.
fn outer_rate_bullet(w: &mut String, outcomes: &[Outcome], sc: ScenarioKind) {
    let pts = sweep_points(outcomes, SWEEP_OUTER_RATE, sc, &V_DOB);
    let (ok, bad) = split_finished(&pts);
    if ok.is_empty() && bad.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "- {} DOB, inner 1000 Hz: slowest outer rate that finishes {} Hz; diverged at {}.",
        sc.name(),
        ok.iter()
            .copied()
            .reduce(f64::min)
            .map(|x| format!("{x}"))
            .unwrap_or_else(|| "none".into()),
        if bad.is_empty() {
            "none".into()
        } else {
            bad.iter()
                .map(|x| format!("{x} Hz"))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
}

/// One bullet of §5.6: a rate-grid sweep (inner rate `inner` Hz fixed) for `v`, the slowest
/// outer rate that finishes on each scenario.
fn rate_grid_bullet(w: &mut String, outcomes: &[Outcome], sw: &Sweep, inner: &str, v: &Variant) {
    let mut plant_hz = None;
    let slowest: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| {
            let pts = sweep_points(outcomes, sw.id, *sc, v);
            let first = pts.first()?;
            plant_hz.get_or_insert(first.1.job.cfg.rates.plant_hz);
            let ok = pts
                .iter()
                .filter(|(_, o)| o.ok())
                .map(|(x, _)| *x)
                .reduce(f64::min);
            Some(format!(
                "{} {}",
                sc.name(),
                ok.map(|x| format!("{x} Hz"))
                    .unwrap_or_else(|| "none".into())
            ))
        })
        .collect();
    let Some(plant_hz) = plant_hz else { return };
    let _ = writeln!(
        w,
        "- {} with plant {plant_hz} Hz and inner {inner} Hz: slowest outer rate that \
         finishes: {}.",
        v.label,
        slowest.join(", ")
    );
}
