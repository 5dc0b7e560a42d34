//! §5.7: what the target limit can hold at a cusp, the quasi-steady orbit of M about D
//! (`orbit.rs`).

use super::leaving::cusp_leaving;
use super::{list_or_none, AIM_CUSP_M};
use crate::cases::{SWEEP_TORQUE_LIMIT, TARGET_TORQUE_NM, V_CRAB};
use crate::format::Figures;
use crate::orbit;
use crate::run::{sweep_point, Outcome};
use crate::ReportError;
use msgs::config::ScenarioKind;
use outer_loop::Trajectory;
use sim::metrics::CUSP_MARGIN_S;
use std::fmt::Write as _;

/// §5.7: what the target limit can hold at a cusp: the quasi-steady orbit of M about D on each
/// side (`orbit.rs`), over each interval where the reference is slower than the slip.
pub(super) fn cusp_orbit_budget(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let Some(o) = sweep_point(
        outcomes,
        SWEEP_TORQUE_LIMIT,
        ScenarioKind::Heart,
        &V_CRAB,
        TARGET_TORQUE_NM,
    ) else {
        return Ok(());
    };
    let model = plant::Model::from_config(&o.job.cfg);
    let traj = &Trajectory::heart();
    let end = o.job.cfg.duration_s();
    let share = |tau: f64| 100.0 * tau / TARGET_TORQUE_NM;
    let radius =
        |r: Option<f64>| r.map_or_else(|| format!("> {MAX_ORBIT_M}"), |r| format!("{r:.2}"));
    let side_name = |side: f64| {
        if side < 0.0 {
            "D behind M"
        } else {
            "D ahead of M"
        }
    };
    let mut fits: Vec<String> = Vec::new();
    let mut neither: Vec<String> = Vec::new();
    let mut law: Vec<String> = Vec::new();
    let mut rows: Vec<String> = Vec::new();
    for &(c, err) in &o.cusps.error_max_per_cusp_m {
        let Some((from, to)) = orbit::slow_interval(&model, traj, c, end) else {
            continue;
        };
        let [behind, ahead] = [-1.0, 1.0].map(|side| {
            let (tau, wheel) = orbit::interval_torque(&model, from, to, AIM_CUSP_M, side);
            let rho = orbit::smallest_radius(&model, from, to, side, TARGET_TORQUE_NM, MAX_ORBIT_M);
            (side, tau, wheel, rho)
        });
        let ok: Vec<&str> = [behind, ahead]
            .iter()
            .filter(|(_, tau, _, _)| *tau <= TARGET_TORQUE_NM)
            .map(|(side, ..)| side_name(*side))
            .collect();
        if ok.is_empty() {
            neither.push(format!("{c} s"));
        } else {
            fits.push(format!("{c} s ({})", ok.join(" or ")));
            if err > AIM_CUSP_M {
                law.push(format!("{c} s ({err:.2} m)"));
            }
        }
        rows.push(format!(
            "| {c} | {:.2} to {:+.2} | {:.1} ({:.0} %) | {:.1} ({:.0} %) | {} / {} | {:.1} | {err:.2} |",
            from - c,
            to - c,
            behind.1,
            share(behind.1),
            ahead.1,
            share(ahead.1),
            radius(behind.3),
            radius(ahead.3),
            behind.2,
        ));
    }
    if rows.is_empty() {
        return Ok(());
    }
    let _ = writeln!(
        w,
        "What {TARGET_TORQUE_NM} N·m can hold at a cusp. While V < |η̇| (the intervals in the table, clipped to the run), \
         the closest M can keep to D is a circle about it (`report/src/orbit.rs`): \
         M's velocity in its own frame is (ϑ, η̇), ϑ free and η̇ the slip's, so on a circle of \
         radius ρ the heading turns at |(ϑ, η̇)|/ρ, and the side of M that D is on, ahead \
         (e_p1 > 0) or behind, fixes the sense of that turn for a given η̇. The wheel speeds of \
         that motion ((1) inverted) and the torque that holds them ((2) with v̇ = 0, with the \
         plant's masses, slip and τ_d) come from `plant::Model`. Per cusp, over its interval, \
         the worst instant of the cheapest orbit (ϑ chosen at each instant) of the aim's radius \
         {AIM_CUSP_M} m on each side, and the smallest radius whose orbit fits the limit. This \
         is quasi-steady, a necessary condition and not a plan: the wheels' accelerations, into \
         the orbit and as the slip changes under it, come on top.\n\n\
         | cusp t (s) | V < \\|η̇\\| from / to (s) | {AIM_CUSP_M} m orbit, D behind M (N·m, share \
         of the limit) | {AIM_CUSP_M} m orbit, D ahead of M (N·m, share) | smallest orbit \
         within the limit, D behind / ahead (m) | its wheel speed, D behind, max \\|φ̇\\| \
         (rad/s) | measured max error ±{CUSP_MARGIN_S} s (m) |\n|---|---|---|---|---|---|---|\n{}\n",
        rows.join("\n")
    );
    let _ = writeln!(
        w,
        "A {AIM_CUSP_M} m orbit fits {TARGET_TORQUE_NM} N·m at: {}; on neither side at: {}.\n",
        list_or_none(&fits),
        list_or_none(&neither),
    );
    cusp_leaving(w, o, &model, &law, figs, quick)
}

/// The widest orbit [`cusp_orbit_budget`] tries, m.
const MAX_ORBIT_M: f64 = 5.0;
