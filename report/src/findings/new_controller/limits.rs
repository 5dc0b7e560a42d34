//! §5.7: the smallest torque limit at which each controller finishes, holds and meets the aim.

use super::AIM_CUSP_M;
use crate::cases::{ALL, SCENARIOS, SWEEPS, SWEEP_TORQUE_LIMIT};
use crate::run::{paper, sweep_points, Outcome};
use msgs::config::ScenarioKind;
use sim::metrics::CUSP_MARGIN_S;
use std::fmt::Write as _;

/// A run "holds" its reference when it finishes with a steady max error at most this, m (the
/// issue's bound on the heart's error at its cusps).
pub(super) const HOLD_BOUND_M: f64 = 0.3;

/// Finished with steady max ≤ [`HOLD_BOUND_M`].
pub(super) fn holds(o: &Outcome) -> bool {
    o.ok() && o.metrics.error.steady_max_m <= HOLD_BOUND_M
}

/// The smallest swept value whose point and every larger swept point pass `pass`, and the
/// smallest that passes at all.
fn smallest_passing(
    pts: &[(f64, &Outcome)],
    pass: impl Fn(&Outcome) -> bool,
) -> (Option<f64>, Option<f64>) {
    let mut sorted: Vec<(f64, bool)> = pts.iter().map(|(x, o)| (*x, pass(o))).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let any = sorted.iter().find(|p| p.1).map(|p| p.0);
    let from = sorted
        .iter()
        .rposition(|p| !p.1)
        .map_or(sorted.first().map(|p| p.0), |i| {
            sorted.get(i + 1).map(|p| p.0)
        });
    (from, any)
}

/// §5.7, the smallest torque limit at which each controller finishes each scenario, and at
/// which it holds it.
pub(super) fn smallest_limits_table(w: &mut String, outcomes: &[Outcome]) {
    let Some(sw) = SWEEPS.iter().find(|s| s.id == SWEEP_TORQUE_LIMIT) else {
        return;
    };
    let any = ALL.iter().any(|v| {
        SCENARIOS
            .iter()
            .any(|sc| !sweep_points(outcomes, sw.id, *sc, v).is_empty())
    });
    if !any {
        return;
    }
    let _ = writeln!(
        w,
        "The smallest torque limit with which each controller finishes each scenario (runs its \
         full 20 s / 80 s without diverging), with which it holds it (finishes with a steady \
         max error ≤ {HOLD_BOUND_M} m), and with which it meets the issue's aim at the heart's \
         cusps (finishes with a max error ≤ {AIM_CUSP_M} m within ±{CUSP_MARGIN_S} s of every \
         cusp after the start), from the `{}` sweep (§4); the last column is that max error \
         without a torque limit (the paper's case):\n",
        sw.id
    );
    let _ = writeln!(
        w,
        "| controller | oval: finishes | oval: holds | heart: finishes | heart: holds | heart: \
         cusps ≤ {AIM_CUSP_M} m | heart cusps, no limit (m) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    let cusp_aim =
        |o: &Outcome| o.ok() && o.metrics.error.cusp_max_m.is_some_and(|e| e <= AIM_CUSP_M);
    for v in ALL {
        let mut cells: Vec<String> = Vec::new();
        for sc in SCENARIOS {
            let pts = sweep_points(outcomes, sw.id, sc, v);
            let lo = pts.iter().map(|(x, _)| *x).fold(f64::INFINITY, f64::min);
            let hi = pts
                .iter()
                .map(|(x, _)| *x)
                .fold(f64::NEG_INFINITY, f64::max);
            let mut passes: Vec<&dyn Fn(&Outcome) -> bool> = vec![&|o: &Outcome| o.ok(), &holds];
            if sc == ScenarioKind::Heart {
                passes.push(&cusp_aim);
            }
            for pass in passes {
                cells.push(match smallest_passing(&pts, pass) {
                    (_, None) if pts.is_empty() => "not run".into(),
                    (_, None) => format!("none of {lo}–{hi} N·m"),
                    (Some(from), Some(first)) if from == first => format!("{from} N·m"),
                    (from, Some(first)) => format!(
                        "{first} N·m, but not every larger one (all from {})",
                        from.map(|x| format!("{x} N·m"))
                            .unwrap_or_else(|| "none".into())
                    ),
                });
            }
        }
        cells.push(
            match paper(outcomes, ScenarioKind::Heart, v)
                .map(|o| (o.diverged_t, o.metrics.error.cusp_max_m))
            {
                Some((Some(t), _)) => format!("diverged at t = {t:.2} s"),
                Some((None, Some(e))) => format!("{e:.2}"),
                _ => "—".into(),
            },
        );
        let _ = writeln!(w, "| {} | {} |", v.label, cells.join(" | "));
    }
    let _ = writeln!(w);
}
