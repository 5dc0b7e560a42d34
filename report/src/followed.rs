//! The cusp manoeuvres through the loops (§5.7): does the stack carry out a plan?
//!
//! Theory of operation. [`manoeuvre`]'s manoeuvres are paths of M, checked against (2) with the
//! plant's own masses, and they know the slip ahead. This runs the heart again at the torque
//! limit with `crab`, with the position law's v_d replaced, around each cusp with an end, by the
//! manoeuvre's wheel speeds plus a tracking law on the pose (`outer_loop::plan`, with its
//! `TRACKING_GAINS`), through the stack's velocity loop (the `inner_loop` library: its DOB, the
//! nominal masses, the limit) and the plant. The cusps go in time order: each manoeuvre is
//! searched again for the drive direction that the run with the earlier manoeuvres has a pad
//! ([`manoeuvre::PADS_S`]) before the slow interval, since a manoeuvre that starts forwards
//! cannot take over from a robot driving backwards. A measurement of what a plan is worth to the
//! loops, not a controller: the plan and its wheel speeds use the slip ahead (an oracle).

use super::run::CuspWindows;
use super::{manoeuvre, orbit};
use msgs::config::Config;
use outer_loop::plan::{PlanFollower, PlanKnot, TRACKING_GAINS as GAINS};
use outer_loop::Trajectory;
use plant::Model;
use sim::trace::TraceRow;
use sim::Simulator;

/// The plan's knots, at this many times the manoeuvre's ([`manoeuvre::Refined::resampled`]).
const FACTOR: usize = 4;

/// One cusp's manoeuvre in the run.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Followed {
    /// The cusp, s.
    pub cusp: f64,
    /// The drive direction the run had a pad before the slow interval (+1 forwards).
    pub dir: f64,
    /// The manoeuvre's span, s.
    pub span: (f64, f64),
    /// Its peak torque by (2) at the finer check, N·m.
    pub plan_torque: f64,
    /// The largest |M − the plan's M| over the span in the run, m.
    pub deviation_m: f64,
    /// The largest |D − M| within the cusp margin in the run, m.
    pub error_m: f64,
    /// The peak |τ| over the span in the run, N·m.
    pub torque_nm: f64,
}

/// The run with every manoeuvre found.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct FollowedRun {
    /// Per cusp with a manoeuvre, in time order.
    pub cusps: Vec<Followed>,
    /// The bound on |D − M| the manoeuvres were searched within, m.
    pub bound_m: f64,
    /// Cusps with an end where no manoeuvre was found for the run's drive direction, s.
    pub missing: Vec<f64>,
    /// Cusps whose slow interval ends with the run (no end to leave by, so no manoeuvre), s.
    pub no_end: Vec<f64>,
    /// When the run diverged, s.
    pub diverged_t: Option<f64>,
    /// The largest |D − M| within the margin of every cusp after the start, with the cusp, m.
    pub cusp_max: Option<(f64, f64)>,
    /// The run's trace (up to a divergence).
    pub rows: Vec<TraceRow>,
}

/// The run of `cfg` with `plans` in force: its rows, and when it diverged.
fn run(cfg: &Config, plans: &[Vec<PlanKnot>]) -> (Vec<TraceRow>, Option<f64>) {
    let follower = PlanFollower::new(plans.to_vec(), GAINS, cfg.robot.r, cfg.robot.b);
    let mut sim = Simulator::new(cfg).with_plans(follower);
    let mut rows = Vec::new();
    let diverged = sim.run(|rec| rows.push(rec.row())).err().map(|e| e.t_s());
    (rows, diverged)
}

/// The sign of M's forward speed in `rows` at time `t` (its velocity along the heading).
fn drive_dir(rows: &[TraceRow], t: f64) -> Option<f64> {
    let i = rows.partition_point(|r| r.t < t);
    let (a, b) = (rows.get(i.checked_sub(1)?)?, rows.get(i)?);
    let (sn, cs) = a.theta.sin_cos();
    let fwd = (b.x - a.x) * cs + (b.y - a.y) * sn;
    Some(if fwd >= 0.0 { 1.0 } else { -1.0 })
}

/// The heart of `cfg` with the manoeuvres of `max_radius` fed forward around its cusps (module
/// doc).
pub(super) fn follow(cfg: &Config, max_radius: f64) -> FollowedRun {
    let model = Model::from_config(cfg);
    let traj = &Trajectory::of(cfg);
    let end = cfg.duration_s();
    let cusps: Vec<f64> = traj.cusps(end).into_iter().filter(|&c| c > 0.0).collect();
    let mut plans: Vec<Vec<PlanKnot>> = Vec::new();
    let mut found: Vec<(f64, f64, (f64, f64), f64)> = Vec::new();
    let (mut missing, mut no_end) = (Vec::new(), Vec::new());
    for &c in &cusps {
        let Some((from, to)) = orbit::slow_interval(&model, traj, c, end) else {
            continue;
        };
        if to >= end {
            no_end.push(c);
            continue;
        }
        let (rows, _) = run(cfg, &plans);
        let Some(dir) = drive_dir(&rows, from - manoeuvre::PADS_S[0]) else {
            missing.push(c);
            continue;
        };
        let (steps, iters) = manoeuvre::REFINE_PASSES;
        let refined = manoeuvre::best(&model, traj, (from, to), end, max_radius, Some(dir))
            .and_then(|(_, m, _)| manoeuvre::refine(&model, traj, &m, max_radius, &steps, iters));
        match refined {
            Some(r) => {
                let knots = r.plan_knots(&model, traj, FACTOR);
                found.push((c, dir, (r.heading.t0, r.heading.t1), r.fine.torque));
                plans.push(knots);
            }
            None => missing.push(c),
        }
    }
    let (rows, diverged_t) = run(cfg, &plans);
    // The max |D − M| within the cusp margin of each cusp after the start, as the metrics take it.
    let near = CuspWindows::of(&rows, &cusps).error_max_per_cusp_m;
    let error_at = |c: f64| near.iter().find(|x| x.0 == c).map_or(0.0, |x| x.1);
    let follower = PlanFollower::new(plans, GAINS, cfg.robot.r, cfg.robot.b);
    let per_cusp = found
        .into_iter()
        .map(|(cusp, dir, span, plan_torque)| {
            let within: Vec<&TraceRow> = rows
                .iter()
                .filter(|r| span.0 <= r.t && r.t <= span.1)
                .collect();
            let deviation_m = within
                .iter()
                .filter_map(|r| follower.at(r.t).map(|k| (k.m[0] - r.x).hypot(k.m[1] - r.y)))
                .fold(0.0, f64::max);
            let torque_nm = within
                .iter()
                .map(|r| r.tau_r.abs().max(r.tau_l.abs()))
                .fold(0.0, f64::max);
            Followed {
                cusp,
                dir,
                span,
                plan_torque,
                deviation_m,
                error_m: error_at(cusp),
                torque_nm,
            }
        })
        .collect();
    let cusp_max = near
        .iter()
        .map(|&(c, e)| (e, c))
        .reduce(|b, x| if b.0 >= x.0 { b } else { x });
    FollowedRun {
        cusps: per_cusp,
        bound_m: max_radius,
        missing,
        no_end,
        diverged_t,
        cusp_max,
        rows,
    }
}

/// §5.7's paragraph and table on `f`, the run of `cfg` (at `limit` N·m) with the manoeuvres
/// within `aim` m; `before` is the max error within `margin` s of each cusp without them.
pub(super) fn write(
    w: &mut String,
    f: &FollowedRun,
    cfg: &Config,
    before: &[(f64, f64)],
    (aim, margin, limit): (f64, f64, f64),
) {
    use std::fmt::Write as _;
    let model = Model::from_config(cfg);
    let eta = |t: f64| model.signals.slip(t).eta_dot;
    let rows: Vec<String> = f
        .cusps
        .iter()
        .map(|c| {
            let was = before
                .iter()
                .find(|b| b.0 == c.cusp)
                .map_or("—".to_string(), |b| format!("{:.2}", b.1));
            format!(
                "| {} | {} | {:.2} to {:.2} | {:+.2} / {:+.2} / {:+.2} | {:.1} | {:.3} | {:.1} | {:.3} | {was} |",
                c.cusp,
                if c.dir > 0.0 { "forwards" } else { "backwards" },
                c.span.0,
                c.span.1,
                eta(c.span.0),
                eta(c.cusp),
                eta(c.span.1),
                c.plan_torque,
                c.deviation_m,
                c.torque_nm,
                c.error_m,
            )
        })
        .collect();
    let _ = writeln!(
        w,
        "The manoeuvres through the loops (`report/followed.rs`). A manoeuvre is a path checked \
         against (2); the same run as above (`crab` at {limit} N·m) is made again with the \
         position law's v_d replaced, over each manoeuvre's span, by its wheel speeds ((1) \
         inverted under the plant's slip) plus a tracking law on the pose (`outer_loop::plan`: \
         Δϑ = k_x·e_x, Δω = k_θ·e_θ + k_y·e_y with k_x = {} 1/s, k_y = {} 1/(m·s), k_θ = {} 1/s), \
         through the stack's velocity loop (the `inner_loop` library: its DOB, the nominal masses, the limit) and the plant. The cusps go in \
         time order, each manoeuvre searched again for the drive direction the run has {} s \
         before the slow interval (one that starts forwards cannot take over from a robot \
         driving backwards). An oracle's plan through the stack's loops, not a controller.\n\n\
         | cusp t (s) | drive at entry | manoeuvre (s) | lateral slip η̇ at its start / the cusp / its end (m/s) | its torque by (2) (N·m) | largest \\|M − plan\\| in the run (m) | peak \\|τ\\| over it (N·m) | max error ±{margin} s (m) | without the manoeuvres (m) |\n\
         |---|---|---|---|---|---|---|---|---|\n{}\n",
        GAINS.k_x,
        GAINS.k_y,
        GAINS.k_theta,
        manoeuvre::PADS_S[0],
        rows.join("\n")
    );
    let mut verdict = match f.diverged_t {
        Some(t) => format!("With the manoeuvres the run diverged at t = {t:.2} s."),
        None => {
            let dev = f.cusps.iter().map(|c| c.deviation_m).fold(0.0, f64::max);
            let (lo, hi) = f
                .cusps
                .iter()
                .map(|c| c.error_m)
                .fold((f64::INFINITY, 0.0_f64), |(a, b), e| (a.min(e), b.max(e)));
            let mut s = format!(
                "With the manoeuvres the run finished. Over them M kept within {:.0} mm of the \
                 plan, at {limit} N·m, and the max error within ±{margin} s of those cusps is \
                 {lo:.3} to {hi:.3} m, against the aim's {aim} m: the plans' own bound is {} m, \
                 and the loops add what they miss of the plan.",
                1000.0 * dev,
                f.bound_m
            );
            if let Some((e, c)) = f.cusp_max {
                let _ = write!(
                    s,
                    " Over every cusp after the start the max is {e:.3} m, at {c} s{}.",
                    if f.no_end.contains(&c) {
                        ", which has no manoeuvre (its slow interval ends with the run)"
                    } else if f.missing.contains(&c) {
                        ", where no manoeuvre was found"
                    } else {
                        ""
                    }
                );
            }
            s
        }
    };
    if !f.missing.is_empty() {
        let list: Vec<String> = f.missing.iter().map(|c| format!("{c} s")).collect();
        let _ = write!(
            verdict,
            " No manoeuvre was found for the run's drive direction at: {}.",
            list.join(", ")
        );
    }
    // Where the lateral slip changes sign within a manoeuvre (sampled every 10 ms): there a
    // plan made from the slip at its start would have it wrong in sign.
    let flips: Vec<String> = f
        .cusps
        .iter()
        .filter(|c| {
            let n = ((c.span.1 - c.span.0) / 0.01).ceil() as usize;
            let (lo, hi) = (0..=n)
                .map(|i| eta((c.span.0 + i as f64 * 0.01).min(c.span.1)))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| {
                    (a.min(e), b.max(e))
                });
            lo < 0.0 && hi > 0.0
        })
        .map(|c| format!("{} s", c.cusp))
        .collect();
    let _ = writeln!(
        w,
        "{verdict} So what `crab` lacks for the aim is the plan, not the loops' ability to carry \
         one out; and a plan needs the slip over the seconds ahead, which the loops learn only \
         as it comes (the lateral slip changes sign within the manoeuvre at: {}).\n",
        if flips.is_empty() {
            "none".to_string()
        } else {
            flips.join(", ")
        }
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64, x: f64, theta: f64) -> TraceRow {
        TraceRow {
            t,
            x,
            theta,
            ..Default::default()
        }
    }

    /// The drive direction is the sign of M's motion along its heading.
    #[test]
    fn the_drive_direction_is_the_motion_along_the_heading() {
        let fwd = [row(0.0, 0.0, 0.0), row(0.001, 0.001, 0.0)];
        assert_eq!(drive_dir(&fwd, 0.0005), Some(1.0));
        let back = [
            row(0.0, 0.0, std::f64::consts::PI),
            row(0.001, 0.001, std::f64::consts::PI),
        ];
        assert_eq!(drive_dir(&back, 0.0005), Some(-1.0));
        assert_eq!(drive_dir(&fwd, 5.0), None);
    }
}
