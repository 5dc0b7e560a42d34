//! §1 of REPRODUCTION.md: the conditions, the paper's Table 1 beside our measurements and the
//! numbers of the paper's text.

use crate::cases::{PAPER, V_DOB, V_SMC};
use crate::format::{m4, nm, status};
use crate::run::{paper, Outcome};
use msgs::config::{Config, ScenarioKind, Switching};
use sim::metrics::CUSP_MARGIN_S;
use std::fmt::Write as _;

/// §1: the conditions, then Table 1 of the paper beside our measurements.
pub(super) fn table_1(w: &mut String, outcomes: &[Outcome], base: &Config) {
    let _ = writeln!(w, "## 1. The paper's Table 1 beside our measurements\n");
    conditions(w, base);
    let _ = writeln!(
        w,
        "The proposed controller is the paper's as corrected (SPEC §4 `lookahead`); the third \
         row of each scenario is the new controller (SPEC §4 `crab`, beyond the paper: the \
         paper has no entry for it). *Tracking* is the steady window without ±{CUSP_MARGIN_S} s \
         around every cusp of the reference (the heart's t = 0, 20, 40, 60, 80 s; the oval has \
         none, so there it equals the steady figures); definitions in §6.\n"
    );
    let _ = writeln!(
        w,
        "| scenario | controller | paper: steady-state error (m) | ours: steady mean / max (m) | \
         ours: tracking mean / max (m) | paper: overshoot (%) | ours: overshoot x / y (%) | \
         paper: oscillation | ours: zero crossings / torque TV (N·m) | ours: max / RMS error \
         (m) | ours: settling (s) | ours: peak torque (N·m) | status |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in PAPER {
        let Some(o) = paper(outcomes, p.scenario, &p.variant) else {
            continue;
        };
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} / {} | {} / {} | {} | {:.1} / {:.1} | {} | {} / {:.0} | {} / {} | {} | {} | {} |",
            p.scenario.name(),
            p.label,
            p.steady_error,
            m4(m.error.steady_mean_m),
            m4(m.error.steady_max_m),
            m4(m.error.tracking_mean_m),
            m4(m.error.tracking_max_m),
            p.overshoot,
            m.overshoot_pct.x,
            m.overshoot_pct.y,
            p.oscillation,
            m.oscillation.zero_crossings,
            m.oscillation.torque_total_variation,
            m4(m.error.max_m),
            m4(m.error.rms_m),
            m.settling_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "never".into()),
            nm(m.torque_peak_nm),
            status(o),
        );
    }
    let _ = writeln!(w);
}

/// §1, the conditions of every run: the base configuration's scales, gains, mode and rates.
fn conditions(w: &mut String, base: &Config) {
    let (d, s) = (&base.controller.dob, &base.controller.smc);
    let _ = writeln!(
        w,
        "Both scenarios with slip × {}, input disturbance × {}, plant masses and inertias × \
         (1 + {}) (SPEC §2 is 1, 1, 0.2), gains C1 = {}, L1 = {}, C2 = {}, L2 = {}; SMC \
         c_p = {}, c_v = {}, k_p = {}, k_v = {}, {} switching; outer mode {}, look-ahead l = {} m, \
         rates plant/inner/outer = {}/{}/{} Hz.\n",
        base.plant.slip_scale,
        base.plant.disturbance_scale,
        base.plant.uncertainty,
        d.c1,
        d.l1,
        d.c2,
        d.l2,
        s.c_p,
        s.c_v,
        s.k_p,
        s.k_v,
        match s.switching {
            Switching::Sign => "sign",
            Switching::Saturation => "saturation",
        },
        base.controller.outer_mode.name(),
        base.controller.lookahead_m,
        base.rates.plant_hz,
        base.rates.inner_hz,
        base.rates.outer_hz,
    );
}

/// §1, second table: the numbers of the paper's text.
pub(super) fn paper_text_numbers(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(
        w,
        "The paper's text adds numbers that its table does not have; here they are beside ours \
         (definitions in §6):\n"
    );
    let _ = writeln!(w, "| quantity | paper | ours |");
    let _ = writeln!(w, "|---|---|---|");
    let g = |sc, v| paper(outcomes, sc, v);
    if let (Some(so), Some(sh), Some(dh)) = (
        g(ScenarioKind::Oval, &V_SMC),
        g(ScenarioKind::Heart, &V_SMC),
        g(ScenarioKind::Heart, &V_DOB),
    ) {
        for (name, paper_m, o) in [("oval", "0.11", so), ("heart", "0.1", sh)] {
            let e = &o.metrics.error;
            let _ = writeln!(
                w,
                "| SMC position error, {name} | ≈ {paper_m} m | steady mean {} m, steady max {} m, RMS {} m |",
                m4(e.steady_mean_m),
                m4(e.steady_max_m),
                m4(e.rms_m)
            );
        }
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, SMC | 0.4 m | {} m |",
            m4(sh.initial_peak_m)
        );
        let _ = writeln!(
            w,
            "| peak initial oscillation, heart, proposed | 0.2 m | {} m |",
            m4(dh.initial_peak_m)
        );
    }
    let _ = writeln!(w);
}
