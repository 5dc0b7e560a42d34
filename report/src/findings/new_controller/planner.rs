//! §5.7: the cusp planner (`outer_loop::cusp`) at the target limit beside `crab` alone.

use super::{list_or_none, AIM_CUSP_M};
use crate::cases::{
    Variant, SWEEP_PLAN_OUTER_RATE, SWEEP_PLAN_SLIP, SWEEP_PLAN_UNCERTAINTY, SWEEP_TORQUE_LIMIT,
    TARGET_TORQUE_NM, V_CRAB, V_CRAB_PLAN,
};
use crate::run::{paper, sweep_point, sweep_points, Outcome};
use msgs::config::ScenarioKind;
use sim::metrics::CUSP_MARGIN_S;
use std::fmt::Write as _;

/// §5.7: the cusp planner (`outer_loop::cusp`) at the target limit beside `crab` alone, per
/// cusp, and along the sweeps near the paper's point.
pub(super) fn cusp_planner(w: &mut String, outcomes: &[Outcome]) {
    let at = |v: &Variant| {
        sweep_point(
            outcomes,
            SWEEP_TORQUE_LIMIT,
            ScenarioKind::Heart,
            v,
            TARGET_TORQUE_NM,
        )
    };
    let (Some(crab), Some(plan)) = (at(&V_CRAB), at(&V_CRAB_PLAN)) else {
        return;
    };
    let p = &plan.job.cfg.controller.cusp;
    let _ = writeln!(
        w,
        "The cusp planner (`controller.cusp.enabled = true`, `outer_loop/src/cusp.rs`): an \
         online controller that makes the plan the manoeuvres above show is needed, from what \
         the position loop knows. Where the reference ahead (known: the trajectory is given) \
         slows below {on} m/s within the horizon of {h} s, and M is within {enter} m of D, it \
         takes over from the law; at every outer step it plans M's forward speed and yaw rate \
         over the horizon ({seg} linear segments) from the measured pose, with the slip measured \
         so far from the poses and the wheel speeds (low-passed over {f} s) and extrapolated along \
         its measured rate and curvature, fading over {pr} s: the slip ahead is not known, and \
         replanning at every step is what follows it. The cost is |D − M| along the horizon, \
         heavily its excess over {rad} m, the excess of the nominal torque (2) over {share} of \
         the limit, the wheel speeds, the changes between knots and |D − M| at the end; \
         {it} Levenberg–Marquardt iterations per step, warm-started from the last plan. It \
         hands back to the law (whose state has been stepped all along, its drive direction set \
         to the robot's) once the reference is faster than {off} m/s over the whole horizon and \
         M is within {exit} m of D (or farther than {rel} m: a plan that fails to catch up hands \
         over to the law's approach), and whenever M is farther than {abort} m. Without a torque limit it is not \
         built (the unlimited law holds the cusps within {free:.2} m by itself, above), and on \
         the oval it never takes over.\n",
        on = p.on_speed_mps,
        h = p.horizon_s,
        enter = p.enter_radius_m,
        seg = outer_loop::cusp::SEGMENTS,
        f = p.filter_s,
        pr = p.predict_s,
        rad = p.radius_m,
        share = p.torque_share,
        it = p.iterations,
        off = p.off_speed_mps,
        exit = p.exit_radius_m,
        rel = p.release_radius_m,
        abort = p.abort_radius_m,
        free = paper(outcomes, ScenarioKind::Heart, &V_CRAB)
            .and_then(|o| o.metrics.error.cusp_max_m)
            .unwrap_or(f64::NAN),
    );
    let per = |o: &Outcome, c: f64| {
        o.cusps
            .error_max_per_cusp_m
            .iter()
            .find(|(t, _)| (t - c).abs() < 1e-9)
            .map(|(_, e)| format!("{e:.3}"))
            .unwrap_or_else(|| "—".into())
    };
    let mut rows = Vec::new();
    for (c, _) in &crab.cusps.error_max_per_cusp_m {
        rows.push(format!("| {c} | {} | {} |", per(crab, *c), per(plan, *c)));
    }
    let cell = |o: &Outcome| match (o.diverged_t, o.metrics.error.cusp_max_m) {
        (Some(t), _) => format!("diverged at t = {t:.2} s"),
        (None, Some(e)) => format!(
            "finished, max {e:.3} m ({:.2}× the aim), saturated fraction {:.3}",
            e / AIM_CUSP_M,
            o.metrics.torque_saturated_fraction
        ),
        (None, None) => "finished".into(),
    };
    let _ = writeln!(
        w,
        "The heart at {TARGET_TORQUE_NM} N·m (`{}` and `{}`): `crab` alone {}; with the planner \
         {}. Max error within ±{CUSP_MARGIN_S} s of each cusp after the start (m):\n\n\
         | cusp t (s) | `crab` | `crab` + cusp planner |\n|---|---|---|\n{}\n",
        crab.job.id,
        plan.job.id,
        cell(crab),
        cell(plan),
        rows.join("\n")
    );
    aim_along_the_near_sweeps(w, outcomes);
}

/// How often `crab` and the planner meet the aim at the cusps along the sweeps near the
/// paper's point, at the target limit.
fn aim_along_the_near_sweeps(w: &mut String, outcomes: &[Outcome]) {
    let mut lines = Vec::new();
    let mut misses: Vec<f64> = Vec::new();
    let mut crab_all: Vec<f64> = Vec::new();
    for (id, name) in [
        (SWEEP_PLAN_SLIP, "slip scale"),
        (SWEEP_PLAN_UNCERTAINTY, "model error"),
        (SWEEP_PLAN_OUTER_RATE, "outer rate"),
    ] {
        let count = |v: &Variant| {
            let pts = sweep_points(outcomes, id, ScenarioKind::Heart, v);
            let ok: Vec<String> = pts
                .iter()
                .filter(|(_, o)| {
                    o.ok() && o.metrics.error.cusp_max_m.is_some_and(|e| e <= AIM_CUSP_M)
                })
                .map(|(x, _)| format!("{x}"))
                .collect();
            let div = pts.iter().filter(|(_, o)| !o.ok()).count();
            (ok, pts.len(), div)
        };
        let ((a, n, da), (b, m, db)) = (count(&V_CRAB), count(&V_CRAB_PLAN));
        if n == 0 && m == 0 {
            continue;
        }
        let cusp_of = |v: &Variant| -> Vec<f64> {
            sweep_points(outcomes, id, ScenarioKind::Heart, v)
                .iter()
                .filter(|(_, o)| o.ok())
                .filter_map(|(_, o)| o.metrics.error.cusp_max_m)
                .collect()
        };
        misses.extend(
            cusp_of(&V_CRAB_PLAN)
                .into_iter()
                .filter(|e| *e > AIM_CUSP_M),
        );
        crab_all.extend(cusp_of(&V_CRAB));
        let diverged = |d: usize| match d {
            0 => "none diverged".to_string(),
            d => format!("{d} diverged"),
        };
        lines.push(format!(
            "- {name} (`{id}`): the aim met at {} of {n} values by `crab` ({}), at {} of {m} with \
             the planner ({}; met at {}).",
            a.len(),
            diverged(da),
            b.len(),
            diverged(db),
            list_or_none(&b),
        ));
    }
    if !lines.is_empty() {
        let _ = writeln!(
            w,
            "Near the paper's point, at {TARGET_TORQUE_NM} N·m (the sweeps `{SWEEP_PLAN_SLIP}`, \
             `{SWEEP_PLAN_UNCERTAINTY}` and `{SWEEP_PLAN_OUTER_RATE}`, §4), the aim of \
             {AIM_CUSP_M} m at the cusps:\n\n{}\n\n{}\n",
            lines.join("\n"),
            range_text(&misses, &crab_all),
        );
    }
}

/// The sentence on the planner's misses along the near sweeps beside `crab`'s range there.
fn range_text(misses: &[f64], crab: &[f64]) -> String {
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{lo:.2} to {hi:.2} m")
    };
    let crab_text = if crab.is_empty() {
        String::new()
    } else {
        format!(" (`crab` alone, at the same points: {})", span(crab))
    };
    if misses.is_empty() {
        format!("The planner met the aim at every point that finished{crab_text}.")
    } else {
        format!(
            "Where the planner misses the aim its max error near the cusps is {}{crab_text}: \
             the result at a cusp is the outcome of a nonconvex search on a prediction of the \
             slip, not a margin.",
            span(misses)
        )
    }
}
