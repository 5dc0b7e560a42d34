//! §5.7: the sweeps of the new controller (look-ahead, C2, near the paper's conditions)
//! against the five targets without a torque limit.

use super::targets::{
    HEART_TRACKING_MAX_MM, HEART_TRACKING_MEAN_MM, OVAL_STEADY_MAX_MM, OVAL_STEADY_MEAN_MM,
};
use crate::cases::{
    SWEEP_CRAB_C2, SWEEP_CRAB_OUTER_RATE, SWEEP_CRAB_SLIP, SWEEP_CRAB_UNCERTAINTY,
    SWEEP_LOOKAHEAD_CRAB, V_CRAB,
};
use crate::run::{paper, sweep_points, Outcome};
use msgs::config::ScenarioKind;
use std::fmt::Write as _;

/// §5.7, the look-ahead sweep of the new controller.
pub(super) fn crab_lookahead_sweep(w: &mut String, outcomes: &[Outcome]) {
    let mut lines = Vec::new();
    for (sc, what, f) in [
        (
            ScenarioKind::Oval,
            "steady mean",
            (|o: &Outcome| o.metrics.error.steady_mean_m) as fn(&Outcome) -> f64,
        ),
        (ScenarioKind::Heart, "tracking mean", |o: &Outcome| {
            o.metrics.error.tracking_mean_m
        }),
        (ScenarioKind::Heart, "tracking max", |o: &Outcome| {
            o.metrics.error.tracking_max_m
        }),
    ] {
        let pts = sweep_points(outcomes, SWEEP_LOOKAHEAD_CRAB, sc, &V_CRAB);
        if pts.is_empty() {
            continue;
        }
        let ok: Vec<(f64, f64)> = pts
            .iter()
            .filter(|(_, o)| o.ok())
            .map(|(x, o)| (*x, f(o)))
            .collect();
        let bad: Vec<String> = pts
            .iter()
            .filter_map(|(x, o)| o.diverged_t.map(|t| format!("l = {x} m (t = {t:.2} s)")))
            .collect();
        let (Some(lo), Some(hi)) = (
            ok.iter().min_by(|a, b| a.1.total_cmp(&b.1)),
            ok.iter().max_by(|a, b| a.1.total_cmp(&b.1)),
        ) else {
            lines.push(format!("{}: every l diverged.", sc.name()));
            continue;
        };
        lines.push(format!(
            "{} {what}: from {:.1} mm (l = {} m) to {:.1} mm (l = {} m) over the {} l that \
             finish{}",
            sc.name(),
            1e3 * lo.1,
            lo.0,
            1e3 * hi.1,
            hi.0,
            ok.len(),
            if bad.is_empty() {
                String::new()
            } else {
                format!("; diverged at {}", bad.join(", "))
            }
        ));
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        w,
        "The look-ahead sweep of the new controller (`{SWEEP_LOOKAHEAD_CRAB}`, §4):\n"
    );
    for l in lines {
        let _ = writeln!(w, "- {l}.");
    }
    let _ = writeln!(w);
}

/// §5.7: the C2 sweep of the new controller against the five targets without a torque limit
/// (oval steady mean ≤ 5 mm, steady max ≤ 10 mm, settled within 2 cm; heart tracking mean
/// ≤ 5 mm, tracking max ≤ 20 mm).
pub(super) fn crab_c2_sweep(w: &mut String, outcomes: &[Outcome]) {
    let intro = format!(
        "The position-loop gain of the new controller (`{SWEEP_CRAB_C2}`, §4; the paper's \
         C2 = 2 is kept by every other run). Each value against the five targets without a \
         torque limit:\n"
    );
    let Some(all) = crab_targets_along(w, outcomes, SWEEP_CRAB_C2, "C2 (1/s)", &intro) else {
        return;
    };
    let _ = writeln!(
        w,
        "\n{}\n",
        if all.is_empty() {
            "No swept C2 meets all five targets without a torque limit.".to_string()
        } else {
            format!(
                "All five targets without a torque limit are met at C2 = {} 1/s (a faster \
                 position loop than the paper's 2 1/s; `--set controller.dob.c2=…`); the \
                 torque-limit targets are not (the sweep above and the tables of this \
                 section are at C2 = 2).",
                all.join(", ")
            )
        }
    );
}

/// §5.7, last: how far the targets hold near the paper's conditions (the slip's scale, the
/// model error, the outer rate), each value against the five targets without a limit.
pub(super) fn crab_near_the_paper(w: &mut String, outcomes: &[Outcome]) {
    let Some(base) = paper(outcomes, ScenarioKind::Oval, &V_CRAB).map(|o| &o.job.cfg) else {
        return;
    };
    // Each sweep: its id, the table's header, its name in the text, and the paper case's value.
    let near = [
        (
            SWEEP_CRAB_SLIP,
            "slip scale",
            "slip scale",
            format!("{}", base.plant.slip_scale),
        ),
        (
            SWEEP_CRAB_UNCERTAINTY,
            "uncertainty",
            "uncertainty",
            format!("{}", base.plant.uncertainty),
        ),
        (
            SWEEP_CRAB_OUTER_RATE,
            "outer rate (Hz)",
            "outer rate",
            format!("{} Hz", base.rates.outer_hz),
        ),
    ];
    let mut any = false;
    for (id, header, what, at) in &near {
        let intro = if any {
            String::new()
        } else {
            format!(
                "How far the five targets without a torque limit hold near the paper's \
                 conditions (the sweeps `crab_slip`, `crab_uncertainty` and `crab_outer_rate` \
                 above; slip {}, uncertainty {} and {} are the case that the targets table \
                 checks). Every value against the five targets:\n",
                near[0].3, near[1].3, near[2].3
            )
        };
        let Some(all) = crab_targets_along(w, outcomes, id, header, &intro) else {
            continue;
        };
        any = true;
        let n = sweep_points(outcomes, id, ScenarioKind::Oval, &V_CRAB).len();
        let _ = writeln!(
            w,
            "\nAll five met at {} of {n} values of the {what} ({}; the targets table's: {at}).\n",
            all.len(),
            if all.is_empty() {
                "none".to_string()
            } else {
                all.join(", ")
            }
        );
    }
    if !any {
        return;
    }
    let heart: Vec<f64> = near
        .iter()
        .flat_map(|(id, ..)| sweep_points(outcomes, id, ScenarioKind::Heart, &V_CRAB))
        .filter(|(_, o)| o.ok())
        .map(|(_, o)| o.metrics.error.tracking_max_m)
        .collect();
    if let (Some(lo), Some(hi)) = (
        heart.iter().copied().reduce(f64::min),
        heart.iter().copied().reduce(f64::max),
    ) {
        let _ = writeln!(
            w,
            "Over these {} heart runs the tracking max goes from {:.1} to {:.1} mm: it is the \
             recovery after the cusps, the chaotic transient named at the start of this section, so the \
             heart's targets met at the paper's point are not a margin around it.\n",
            heart.len(),
            1e3 * lo,
            1e3 * hi
        );
    }
}

/// The table of a sweep of the new controller against the five targets without a torque
/// limit, after `intro`; the values (as printed) that meet all five, or None when the sweep
/// has not run on both scenarios.
fn crab_targets_along(
    w: &mut String,
    outcomes: &[Outcome],
    id: &str,
    param: &str,
    intro: &str,
) -> Option<Vec<String>> {
    let oval = sweep_points(outcomes, id, ScenarioKind::Oval, &V_CRAB);
    let heart = sweep_points(outcomes, id, ScenarioKind::Heart, &V_CRAB);
    if oval.is_empty() || heart.is_empty() {
        return None;
    }
    if !intro.is_empty() {
        let _ = writeln!(w, "{intro}");
    }
    let _ = writeln!(
        w,
        "| {param} | oval steady mean / max (mm) | oval settles | heart tracking mean / max (mm) | targets met |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|");
    let mut all = Vec::new();
    for (x, o) in &oval {
        let Some((_, h)) = heart.iter().find(|(hx, _)| hx == x) else {
            continue;
        };
        let cell = |o: &Outcome, a: f64, b: f64| {
            if o.ok() {
                format!("{:.1} / {:.1}", 1e3 * a, 1e3 * b)
            } else {
                format!("diverged at t = {:.2} s", o.diverged_t.unwrap_or(f64::NAN))
            }
        };
        let e = &o.metrics.error;
        let he = &h.metrics.error;
        let met = [
            o.ok() && 1e3 * e.steady_mean_m <= OVAL_STEADY_MEAN_MM,
            o.ok() && 1e3 * e.steady_max_m <= OVAL_STEADY_MAX_MM,
            o.ok() && o.metrics.settling_s.is_some(),
            h.ok() && 1e3 * he.tracking_mean_m <= HEART_TRACKING_MEAN_MM,
            h.ok() && 1e3 * he.tracking_max_m <= HEART_TRACKING_MAX_MM,
        ];
        let n = met.iter().filter(|m| **m).count();
        if n == met.len() {
            all.push(format!("{x}"));
        }
        let _ = writeln!(
            w,
            "| {x} | {} | {} | {} | {n} of 5 |",
            cell(o, e.steady_mean_m, e.steady_max_m),
            o.metrics
                .settling_s
                .filter(|_| o.ok())
                .map(|t| format!("from t = {t:.2} s"))
                .unwrap_or_else(|| "no".into()),
            cell(h, he.tracking_mean_m, he.tracking_max_m),
        );
    }
    Some(all)
}
