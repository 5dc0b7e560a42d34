//! §5.7 of the discussion: the new controller (outer mode `crab`) beside the paper's, one
//! module per part: the targets table, the smallest torque limits, the heart under the target
//! limit, the orbit budget and leaving in step at the cusps (with their figure), the cusp
//! planner and the sweeps of the new controller.

mod heart;
mod leaving;
mod limits;
mod orbit_budget;
mod plan_figure;
mod planner;
mod sweeps;
mod targets;

use crate::cases::{SCENARIOS, V_CRAB, V_DOB};
use crate::format::{status, Figures};
use crate::run::{paper, Outcome};
use crate::ReportError;
use heart::heart_under_the_target_limit;
use limits::smallest_limits_table;
use orbit_budget::cusp_orbit_budget;
use planner::cusp_planner;
use std::fmt::Write as _;
use sweeps::{crab_c2_sweep, crab_lookahead_sweep, crab_near_the_paper};
use targets::targets_table;

/// §5.7: the new controller beside the paper's, against the targets; the smallest
/// torque limits; why the heart is lost at the target limit; its look-ahead sweep.
pub(super) fn new_controller(
    w: &mut String,
    outcomes: &[Outcome],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(
        w,
        "### 5.7 The new controller: outer mode `crab` (beyond the paper)\n"
    );
    crab_beside_lookahead(w, outcomes);
    let _ = writeln!(
        w,
        "\nOn the oval the lateral slip η̇ = sin t is as fast as the path (1 m/s) at t = π/2 + kπ, \
         where M must move straight sideways (α = ±90°). There the two crab angles that let M \
         follow D (sin α = η̇/|ẋ_D|) meet: staying in forward drive turns α back with a kink, a \
         step of 2 rad/s in the heading's rate that a torque limit cannot follow; `crab` carries \
         α on and reverses its drive direction (`controller.crab.flip_angle_rad`), so the robot \
         drives backwards for half of each lap. The `torque_limit` sweep shows what that buys \
         under a limit. On the heart the reference is faster than the slip except near its \
         cusps, and the recovery after each cusp is sensitive to every parameter (see the \
         tracking max along the C2 and look-ahead sweeps below): the heart's tracking max is a \
         property of a chaotic transient, not a smooth function of the gains.\n"
    );
    targets_table(w, outcomes);
    smallest_limits_table(w, outcomes);
    heart_under_the_target_limit(w, outcomes);
    cusp_orbit_budget(w, outcomes, figs, quick)?;
    cusp_planner(w, outcomes);
    crab_lookahead_sweep(w, outcomes);
    crab_c2_sweep(w, outcomes);
    crab_near_the_paper(w, outcomes);
    Ok(())
}

/// §5.7, first paragraph: the crab runs beside the `lookahead` ones, without a limit.
fn crab_beside_lookahead(w: &mut String, outcomes: &[Outcome]) {
    for sc in SCENARIOS {
        let (Some(c), Some(d)) = (paper(outcomes, sc, &V_CRAB), paper(outcomes, sc, &V_DOB)) else {
            continue;
        };
        let (ec, ed) = (&c.metrics.error, &d.metrics.error);
        let _ = writeln!(
            w,
            "- {}, no torque limit: crab steady mean / max {:.1} / {:.1} mm, tracking mean / \
             max {:.1} / {:.1} mm ({}); `lookahead` {:.1} / {:.1} mm and {:.1} / {:.1} mm ({}).",
            sc.name(),
            1e3 * ec.steady_mean_m,
            1e3 * ec.steady_max_m,
            1e3 * ec.tracking_mean_m,
            1e3 * ec.tracking_max_m,
            status(c),
            1e3 * ed.steady_mean_m,
            1e3 * ed.steady_max_m,
            1e3 * ed.tracking_mean_m,
            1e3 * ed.tracking_max_m,
            status(d),
        );
    }
    let _ = writeln!(w);
}

/// The items joined with commas, or "none".
fn list_or_none(v: &[String]) -> String {
    if v.is_empty() {
        "none".to_string()
    } else {
        v.join(", ")
    }
}

/// The aim for the error at the heart's cusps under the target torque limit, m.
const AIM_CUSP_M: f64 = 0.3;
