//! §5.2 of the discussion: the choice of the look-ahead distance l, by a rule evaluated on the
//! look-ahead sweep.

use crate::cases::{L_VALUES, SCENARIOS};
use crate::findings::{dob_oval, lookahead_point};
use crate::format::{m4, nm};
use crate::run::Outcome;
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.2: the choice of l, by a rule evaluated on the look-ahead sweep.
pub(super) fn choice_of_lookahead(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.2 The choice of the look-ahead distance l\n");
    let present: Vec<f64> = L_VALUES
        .iter()
        .copied()
        .filter(|l| lookahead_point(outcomes, ScenarioKind::Oval, *l).is_some())
        .collect();
    if present.is_empty() {
        return;
    }
    for l in &present {
        lookahead_bullet(w, outcomes, *l);
    }
    let _ = writeln!(
        w,
        "\nRule (\"smallest l with margin on both scenarios\"): the smallest swept l that \
         finishes on both scenarios, whose n next smaller swept values also finish on both \
         (a stability margin of n grid steps), and whose peak torque is within 2× of the \
         lowest peak torque of the sweep (away from the torque blow-up at the edge). The \
         steady error grows ∝ l (§5.1), so no larger l is wanted."
    );
    let show = |l: Option<f64>| {
        l.map(|l| format!("l = {l} m"))
            .unwrap_or_else(|| "no swept l".into())
    };
    let (one, two) = (
        lookahead_rule(outcomes, &present, 1),
        lookahead_rule(outcomes, &present, 2),
    );
    let l_default = dob_oval(outcomes)
        .map(|o| o.job.cfg.controller.lookahead_m)
        .unwrap_or(f64::NAN);
    let is_default = |l: Option<f64>| l.is_some_and(|l| (l - l_default).abs() < 1e-12);
    let _ = writeln!(
        w,
        "With a margin of one grid step this gives {}; with two grid steps, {}. The \
         default is `controller.lookahead_m = {l_default}`{}.\n",
        show(one),
        show(two),
        if is_default(two) {
            ": the two-step rule, the conservative choice; the one-step choice trades that \
             margin for a proportionally smaller steady error (table above)"
        } else if is_default(one) {
            ": the one-step rule"
        } else {
            ", which neither rule gives in this run: the default should be revisited"
        }
    );
}

/// One bullet of §5.2: the look-ahead sweep's DOB runs at l on both scenarios.
fn lookahead_bullet(w: &mut String, outcomes: &[Outcome], l: f64) {
    let cells: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| lookahead_point(outcomes, *sc, l).map(|o| (sc, o)))
        .map(|(sc, o)| match o.diverged_t {
            Some(t) => format!("{} diverges at t = {t:.2} s", sc.name()),
            None => format!(
                "{} steady {} m, peak torque {} N·m",
                sc.name(),
                m4(o.metrics.error.steady_mean_m),
                nm(o.metrics.torque_peak_nm)
            ),
        })
        .collect();
    let _ = writeln!(w, "- l = {l} m: {}.", cells.join("; "));
}

/// The rule of §5.2 with a margin of `steps` grid steps: the smallest swept l such that l and
/// the `steps` next smaller swept values finish on both scenarios, and whose peak torque is
/// within 2× of the smallest peak torque over the l that finish on both (not at the torque
/// blow-up near the edge).
fn lookahead_rule(outcomes: &[Outcome], present: &[f64], steps: usize) -> Option<f64> {
    let ok_both = |l: f64| {
        SCENARIOS.iter().all(|sc| {
            lookahead_point(outcomes, *sc, l)
                .map(|o| o.ok())
                .unwrap_or(false)
        })
    };
    let peak = |l: f64| {
        SCENARIOS
            .iter()
            .filter_map(|sc| lookahead_point(outcomes, *sc, l))
            .map(|o| o.metrics.torque_peak_nm)
            .fold(0.0, f64::max)
    };
    let min_peak = present
        .iter()
        .filter(|l| ok_both(**l))
        .map(|l| peak(*l))
        .fold(f64::INFINITY, f64::min);
    present
        .iter()
        .enumerate()
        .find(|(i, l)| {
            *i >= steps
                && (0..=steps).all(|j| ok_both(present[i - j]))
                && peak(**l) <= 2.0 * min_peak
        })
        .map(|(_, l)| *l)
}
