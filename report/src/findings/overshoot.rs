//! §5.5 of the discussion: overshoot and oscillation in absolute terms.

use crate::cases::{PAPER, SCENARIOS, V_DOB, V_SMC};
use crate::run::{paper, Outcome};
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.5: overshoot and oscillation in absolute terms.
pub(super) fn overshoot_and_oscillation(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.5 Overshoot and oscillation\n");
    for p in PAPER {
        if let Some(o) = paper(outcomes, p.scenario, &p.variant) {
            overshoot_bullet(w, o);
        }
    }
    oscillation_note(w, outcomes);
}

/// One bullet of §5.5: a paper run's overshoot in m and its oscillation measures.
fn overshoot_bullet(w: &mut String, o: &Outcome) {
    let Some(r0) = o.rows.first() else { return };
    let (ex0, ey0) = ((r0.x_d - r0.x).abs(), (r0.y_d - r0.y).abs());
    let m = &o.metrics;
    let _ = writeln!(
        w,
        "- {}: overshoot x {:.1} % of |e_x(0)| = {:.3} m is {:.3} m; y {:.1} % of \
         |e_y(0)| = {:.3} m is {:.3} m; {} zero crossings from t = {:.1} s; torque TV {:.0} N·m.",
        o.job.label,
        m.overshoot_pct.x,
        ex0,
        m.overshoot_pct.x / 100.0 * ex0,
        m.overshoot_pct.y,
        ey0,
        m.overshoot_pct.y / 100.0 * ey0,
        m.oscillation.zero_crossings,
        m.oscillation.window_start_s,
        m.oscillation.torque_total_variation
    );
}

/// The period of the reference's rotation, s (a lap of the oval, a heart).
fn lap_s(sc: ScenarioKind) -> f64 {
    match sc {
        ScenarioKind::Oval => std::f64::consts::TAU,
        ScenarioKind::Heart => 40.0,
    }
}

/// §5.5, paragraph: crossings expected from rotation alone, SMC/DOB torque TV ratios.
fn oscillation_note(w: &mut String, outcomes: &[Outcome]) {
    let tv = |sc| {
        let d = paper(outcomes, sc, &V_DOB)?;
        let s = paper(outcomes, sc, &V_SMC)?;
        Some(
            s.metrics.oscillation.torque_total_variation
                / d.metrics.oscillation.torque_total_variation,
        )
    };
    let ratios_tv: Vec<(&str, f64)> = SCENARIOS
        .iter()
        .filter_map(|sc| tv(*sc).map(|r| (sc.name(), r)))
        .collect();
    let expected: Vec<String> = SCENARIOS
        .iter()
        .filter_map(|sc| paper(outcomes, *sc, &V_DOB).map(|o| (sc, o)))
        .map(|(sc, o)| {
            let window = o.job.cfg.duration_s() - o.metrics.oscillation.window_start_s;
            format!("{} ≈ {:.1}", sc.name(), 4.0 * window / lap_s(*sc))
        })
        .collect();
    let _ = writeln!(
        w,
        "\nOvershoot is taken per world axis over the first half of the run, so on the oval it \
         also counts the turning steady offset of §5.1 (and, for the SMC, its chattering \
         excursions); against initial errors of a few decimetres, excursions of the size of \
         the steady error read as tens of percent. The paper's \"no\" cannot be checked more \
         precisely without its definition. The zero crossings are of the world-frame \
         components e_x, e_y: a steady offset that turns with the path (as the look-ahead \
         offset does) crosses zero twice per lap in each component, about \
         4·(window)/(lap period) crossings ({}), so a handful of crossings is rotation, not \
         oscillation. The chattering measure is the torque total variation: the SMC's is {} \
         the DOB's.{}\n",
        expected.join(", "),
        ratios_tv
            .iter()
            .map(|(n, r)| format!("{r:.0}× ({n})"))
            .collect::<Vec<_>>()
            .join(", "),
        if !ratios_tv.is_empty() && ratios_tv.iter().all(|(_, r)| *r > 5.0) {
            " In kind this matches the paper's \"oscillation: yes\" for SMC and \"no\" for the \
             proposed controller."
        } else {
            " The difference is not large enough here to call one oscillating and the other not."
        }
    );
}
