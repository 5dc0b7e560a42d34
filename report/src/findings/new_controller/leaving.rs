//! §5.7: leaving the cusps in step: the circles and plans about the moving D (`orbit.rs`),
//! the manoeuvre from the track and back (`manoeuvre.rs`) and the manoeuvres fed through the
//! loops (`followed.rs`).

use super::plan_figure::{cusp_plan_figure, CuspPlans};
use super::{list_or_none, AIM_CUSP_M};
use crate::cases::TARGET_TORQUE_NM;
use crate::format::Figures;
use crate::manoeuvre;
use crate::orbit;
use crate::run::Outcome;
use crate::ReportError;
use outer_loop::Trajectory;
use sim::metrics::CUSP_MARGIN_S;
use sim::plots::Figure;
use std::fmt::Write as _;

/// §5.7, after [`cusp_orbit_budget`](super::orbit_budget::cusp_orbit_budget): leaving in step. Per
/// cusp whose slow interval ends within the run: the circles about the moving D that the robot can
/// leave in step with the reference (`orbit::leaving_radius`), on each side, and the plan of least
/// torque within the aim's radius (`orbit::best_plan`); `law` lists the cusps where the
/// quasi-steady orbit of the aim's radius fits and the measured error is larger. `quick`
/// (`report --quick`) skips the searches of the manoeuvre from the track and back
/// (`manoeuvre::best`, `manoeuvre::refine`): they take about a minute, the rest of the report
/// seconds.
pub(super) fn cusp_leaving(
    w: &mut String,
    o: &Outcome,
    model: &plant::Model,
    law: &[String],
    figs: &mut Figures,
    quick: bool,
) -> Result<(), ReportError> {
    let found = search_cusp_plans(o, model, quick);
    let followed = (!quick).then(|| crate::followed::follow(&o.job.cfg, AIM_CUSP_M));
    let figure = cusp_plan_figure(o, model, &found, followed.as_ref());
    let mut in_step = InStep::new();
    let mut way = WayInAndOut::default();
    for CuspPlans {
        cusp: c,
        error: err,
        circles,
        plan,
        manoeuvre,
        refined,
        ..
    } in found
    {
        way.push(c, manoeuvre, refined);
        in_step.push(c, err, circles, plan);
    }
    if in_step.rows.is_empty() {
        return Ok(());
    }
    in_step.write_table(w);
    in_step.write_verdict(w, o, law);
    if quick {
        let _ = writeln!(
            w,
            "The way in and out (the manoeuvre from the track and back, `report/manoeuvre.rs`) \
             is searched by the full `supervisor report` only (about a minute of searches); \
             `--quick` skips it.\n"
        );
    } else {
        way.write(w);
        if let Some(f) = &followed {
            crate::followed::write(
                w,
                f,
                &o.job.cfg,
                &o.cusps.error_max_per_cusp_m,
                (AIM_CUSP_M, CUSP_MARGIN_S, TARGET_TORQUE_NM),
            );
        }
    }
    if let Some(fig) = figure {
        draw_cusp_plans(w, figs, &fig, quick)?;
    }
    Ok(())
}

/// The plans at each cusp of `o`'s run whose slow interval ends within the run, searched in
/// parallel: the circles, the plan and (unless `quick`) the manoeuvre and its refinement.
fn search_cusp_plans(o: &Outcome, model: &plant::Model, quick: bool) -> Vec<CuspPlans> {
    use rayon::prelude::*;
    let traj = &Trajectory::heart();
    let end = o.job.cfg.duration_s();
    let cusps = &o.cusps.error_max_per_cusp_m;
    cusps
        .par_iter()
        .filter_map(|&(c, err)| {
            let (from, to) = orbit::slow_interval(model, traj, c, end)?;
            (to < end).then(|| {
                let circles = [-1.0, 1.0]
                    .map(|side| orbit::leaving_radius(model, traj, from, to, side, MAX_LEAVING_M));
                let plan = orbit::best_plan(model, traj, from, to, AIM_CUSP_M);
                let manoeuvre = if quick {
                    None
                } else {
                    manoeuvre::best(model, traj, (from, to), end, AIM_CUSP_M, None)
                };
                let (steps, iters) = manoeuvre::REFINE_PASSES;
                let refined = manoeuvre.as_ref().and_then(|(_, m, _)| {
                    manoeuvre::refine(model, traj, m, AIM_CUSP_M, &steps, iters)
                });
                CuspPlans {
                    cusp: c,
                    error: err,
                    interval: (from, to),
                    circles,
                    plan,
                    manoeuvre,
                    refined,
                }
            })
        })
        .collect()
}

/// A circle about the moving D that leaves in step: (radius, how it goes).
type Circle = Option<(f64, orbit::Leaving)>;

/// The table of the circles and the plans at the cusps, and the lists of its verdict.
struct InStep {
    /// The table's rows, one per cusp.
    rows: Vec<String>,
    /// The cusps where the cheaper of the circle and the plan fits the limit.
    fit: Vec<String>,
    /// Those where it does not, or where none was found.
    short: Vec<String>,
    /// The cusps where no circle within the aim's radius fits the limit.
    circle_short: Vec<String>,
    /// The largest torque over the cusps of the cheaper of the circle and the plan, N·m.
    needed: f64,
    /// The cusp where that torque is needed, s.
    tightest: f64,
}

impl InStep {
    fn new() -> Self {
        Self {
            rows: Vec::new(),
            fit: Vec::new(),
            short: Vec::new(),
            circle_short: Vec::new(),
            needed: 0.0,
            tightest: f64::NAN,
        }
    }

    /// The row of the cusp at `c` (measured max error `err`): its circles, D behind and ahead
    /// of M, and its plan.
    fn push(
        &mut self,
        c: f64,
        err: f64,
        [behind, ahead]: [Circle; 2],
        plan: Option<(orbit::Plan, orbit::Leaving)>,
    ) {
        let cell = |l: Circle| {
            l.map_or_else(
                || format!("none up to {MAX_LEAVING_M} m | — | —"),
                |(rho, at)| format!("{rho:.2} | {:+.2} | {:.1}", at.turn, at.torque),
            )
        };
        let circle = [behind, ahead]
            .into_iter()
            .flatten()
            .filter(|(rho, _)| *rho <= AIM_CUSP_M)
            .map(|(_, at)| at.torque)
            .fold(f64::INFINITY, f64::min);
        if circle > TARGET_TORQUE_NM {
            self.circle_short.push(format!("{c} s"));
        }
        let planned = plan.map_or(f64::INFINITY, |(_, at)| at.torque).min(circle);
        if planned > self.needed {
            self.tightest = c;
        }
        self.needed = self.needed.max(planned);
        if planned <= TARGET_TORQUE_NM {
            self.fit.push(format!("{c} s ({planned:.1} N·m)"));
        } else if planned.is_finite() {
            self.short.push(format!("{c} s ({planned:.1} N·m)"));
        } else {
            self.short
                .push(format!("{c} s (none found within {AIM_CUSP_M} m)"));
        }
        let plan_cell = plan.map_or_else(
            || "none found | — | — | —".to_string(),
            |(p, at)| {
                let side = if p.beta[0].cos() > 0.0 {
                    "behind"
                } else {
                    "ahead"
                };
                format!(
                    "{side} | {:.2} | {:+.2} | {:.1}",
                    at.radius, at.turn, at.torque
                )
            },
        );
        self.rows.push(format!(
            "| {c} | {} | {} | {plan_cell} | {err:.2} |",
            cell(behind),
            cell(ahead)
        ));
    }

    /// The leaving-in-step table.
    fn write_table(&self, w: &mut String) {
        let _ = writeln!(
            w,
            "Leaving in step. An orbit must also end so that the robot can follow D out of the \
             cusp: at each end of the interval V = |η̇|, and M can only move with D by moving \
             straight across its own axis, so the heading there is fixed (the heading that follows \
             D sideways). The path's turn in between must take the robot from the one to the other \
             (else it must still turn, under the slip, while D leaves). `orbit::follow` takes a \
             path of M about the moving D, given by D's place in M's frame, d = ρ·(−cos β, −sin β) \
             (β = 0: D behind M on its axis, π: ahead), starts it on the heading that follows D at \
             the interval's start and integrates the heading that M's lateral velocity, the slip's \
             η̇, forces: θ̇ = (Ḋ·n − η̇ − ḋ₂)/d₁. The torque is (2) in full along the path, the \
             wheels' accelerations M v̇ included. First the circles about the moving D (ρ constant, \
             D on M's axis): the radius whose turn ends on the heading that follows D at the \
             interval's end (the widest such radius, by bisection). Then the plan: ρ and β \
             quadratic in time, the one of least peak torque that leaves in step with |D − M| ≤ \
             {AIM_CUSP_M} m, by a Nelder–Mead search (`argmin`, `orbit::best_plan`). The interval of \
             the cusp at 80 s ends with the run, so it has no end to leave by. A plan is a witness \
             for the plant, not a controller: it knows the slip ahead (an oracle), and it starts and \
             ends with M already off D by its radius (the way into and out of it, while V > |η̇|, \
             is not part of it).\n\n\
             | cusp t (s) | circle, D behind M: radius that leaves in step (m) | its turn (rad) | \
             its torque (N·m) | circle, D ahead of M: radius (m) | turn (rad) | torque (N·m) | plan \
             within {AIM_CUSP_M} m: D | largest \\|D − M\\| (m) | turn (rad) | torque (N·m) | \
             measured max error ±{CUSP_MARGIN_S} s (m) |\n\
             |---|---|---|---|---|---|---|---|---|---|---|---|\n{}\n",
            self.rows.join("\n")
        );
    }

    /// What the circles and the plans say about the aim at the target limit; `law` as for
    /// [`cusp_leaving`].
    fn write_verdict(&self, w: &mut String, o: &Outcome, law: &[String]) {
        let (fit, short, circle_short) = (&self.fit, &self.short, &self.circle_short);
        let (needed, tightest) = (self.needed, self.tightest);
        let circles = if circle_short.is_empty() {
            format!("A circle that leaves in step fits {TARGET_TORQUE_NM} N·m within {AIM_CUSP_M} m at every cusp with an end. ")
        } else {
            format!(
                "No circle that leaves in step fits both {AIM_CUSP_M} m and {TARGET_TORQUE_NM} N·m \
                 at: {}, so the quasi-steady fit above is too kind there. ",
                circle_short.join(", ")
            )
        };
        let verdict = if short.is_empty() {
            format!(
                "{circles}A plan that leaves in step within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at every cusp with an end: {}. So the aim is within the plant's reach (for a \
                 controller that knew the slip ahead, and up to the way into and out of the plan), \
                 and the excess is the law's: `crab` regulates its look-ahead point and plans no \
                 orbit, neither its side, nor its radius, nor its turn, ahead of the cusp: {}. The \
                 margin is thin: the tightest plan, at {tightest} s, leaves {:.1} N·m ({:.0} % of the \
                 limit) with the plant's own masses and the slip known ahead, where a law knows only \
                 the nominal masses (the plant's differ from them by {:.0} %) and learns the slip as it comes.",
                fit.join(", "),
                list_or_none(law),
                TARGET_TORQUE_NM - needed,
                100.0 * (TARGET_TORQUE_NM - needed) / TARGET_TORQUE_NM,
                100.0 * o.job.cfg.plant.uncertainty.abs()
            )
        } else {
            format!(
                "{circles}A plan that leaves in step within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at: {}; the best found needs more at: {}. By these plans the aim needs \
                 {needed:.1} N·m at the cusps (a wider family of plans could need less); `crab` \
                 plans no orbit at all, and its measured errors are larger still.",
                list_or_none(fit),
                short.join(", ")
            )
        };
        let _ = writeln!(w, "{verdict}\n");
    }
}

/// The table of the manoeuvres from the track and back at the cusps, and the lists of its
/// verdict.
#[derive(Default)]
struct WayInAndOut {
    /// The table's rows, one per cusp.
    rows: Vec<String>,
    /// The cusps where the manoeuvre fits the limit.
    fit: Vec<String>,
    /// Those where it does not, or where none was found.
    short: Vec<String>,
}

impl WayInAndOut {
    /// The row of the cusp at `c`: the manoeuvre found (pad, it, how it goes) and its
    /// refinement.
    fn push(
        &mut self,
        c: f64,
        manoeuvre: Option<(f64, manoeuvre::Manoeuvre, manoeuvre::Outcome)>,
        refined: Option<manoeuvre::Refined>,
    ) {
        let (man_rows, man_fit, man_short) = (&mut self.rows, &mut self.fit, &mut self.short);
        match manoeuvre {
            Some((pad, _, at)) => {
                // The refined manoeuvre, as checked at the finer knots, decides; without one
                // (the programme failed) the bumps' own.
                let (free, decide) = match refined {
                    Some(r) => (
                        format!(
                            "{:.1} | {:.4} / {:.1}",
                            r.outcome.torque, r.fine.radius, r.fine.torque
                        ),
                        r.fine,
                    ),
                    None => ("— | —".to_string(), at),
                };
                man_rows.push(format!(
                    "| {c} | {pad:.1} | {:.2} | {:+.2} | {:.1} | {free} |",
                    at.radius, at.turn, at.torque
                ));
                let within = decide.radius <= AIM_CUSP_M + manoeuvre::ACCEPT_M
                    && decide.end_miss <= manoeuvre::ACCEPT_M;
                if within && decide.torque <= TARGET_TORQUE_NM {
                    man_fit.push(format!(
                        "{c} s ({:.1} N·m, {:.1} N·m to spare)",
                        decide.torque,
                        TARGET_TORQUE_NM - decide.torque
                    ));
                } else if within {
                    man_short.push(format!(
                        "{c} s ({:.1} N·m, {:.0} % over)",
                        decide.torque,
                        100.0 * (decide.torque / TARGET_TORQUE_NM - 1.0)
                    ));
                } else {
                    man_short.push(format!(
                        "{c} s (the finer check leaves {AIM_CUSP_M} m: {:.4} m)",
                        decide.radius
                    ));
                }
            }
            None => {
                man_rows.push(format!("| {c} | none found | — | — | — | — | — |"));
                man_short.push(format!("{c} s (none found within {AIM_CUSP_M} m)"));
            }
        }
    }

    /// The way in and out: how the manoeuvres are found, their table and its verdict.
    fn write(&self, w: &mut String) {
        let (man_rows, man_fit, man_short) = (&self.rows, &self.fit, &self.short);
        let man_verdict = if man_short.is_empty() {
            format!(
                "A manoeuvre from the track and back within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at every cusp with an end, as checked at the finer knots: {}. The way in and \
                 out included, the aim is within the plant's reach for a controller that knew the \
                 slip ahead, with a margin larger than the plans over the interval alone suggested: \
                 the bumps held the forward speed to one family of curves, and the programme shows \
                 what that family cost. The excess of the measured errors is the law's.",
                man_fit.join(", ")
            )
        } else {
            format!(
                "A manoeuvre from the track and back within {AIM_CUSP_M} m fits {TARGET_TORQUE_NM} \
                 N·m at: {}; the best found needs more at: {}. Whether the aim fits \
                 {TARGET_TORQUE_NM} N·m at all is open at those cusps (the speed is optimal for the \
                 heading found, but another heading could need less; none found within the limit \
                 is no proof that none exists).",
                list_or_none(man_fit),
                man_short.join(", ")
            )
        };
        let _ = writeln!(
            w,
            "The way in and out. A manoeuvre (`report/manoeuvre.rs`) starts on the track {pads} s \
             before the interval and ends on it as long after: at both ends M is on D and drives \
             with the crab angle that follows D, Ḋ = ϑ·h + η̇·n (forwards or backwards), which fixes \
             the heading θ, the forward speed ϑ and their rates there. In between θ and ϑ are cubic \
             Hermite curves meeting those ends plus five bumps each (vanishing with their slopes at \
             both ends), M is integrated from D under the plant's slip ({steps} midpoint steps), \
             and the torque is (2) in full. A Nelder–Mead search finds the bumps of least peak \
             torque that keep |D − M| ≤ {AIM_CUSP_M} m and end on D, for each drive direction at \
             the two ends and −1, 0 or +1 extra turn, the bound tightened in stages from {loose} m \
             (a direct search scattered by 10–20 N·m).\n\n\
             Then the forward speed is set free. For a fixed heading the yaw rate is fixed, so (1) \
             and (2) are affine in ϑ: M's path is linear in it and each step's torque is affine in \
             ϑ at its two knots. The least peak torque over every forward speed at the knots, with \
             |D − M| ≤ {AIM_CUSP_M} m and M back on D at the end, is then a second-order cone \
             programme, solved exactly by an interior-point solver (`clarabel`); a \
             Nelder–Mead pass over the heading's bumps ({iters} iterations) takes that optimum as \
             its cost. The result is checked by integrating it again at {fine}× as many knots (the \
             heading from its curve, the speed interpolated). A manoeuvre found is a witness, an \
             upper bound on the torque the aim needs; none found proves nothing.\n\n\
             | cusp t (s) | pad (s) | largest \\|D − M\\| (m) | turn (rad) | torque, bumps (N·m) \
             | torque, speed free (N·m) | checked at {fine}× the knots: \\|D − M\\| (m) / torque (N·m) |\n\
             |---|---|---|---|---|---|---|\n{}\n\n{man_verdict}\n",
            man_rows.join("\n"),
            pads = manoeuvre::PADS_S
                .iter()
                .map(|p| format!("{p}"))
                .collect::<Vec<_>>()
                .join(" or "),
            loose = manoeuvre::HOMOTOPY_M[0],
            steps = manoeuvre::STEPS,
            iters = manoeuvre::REFINE_PASSES.1,
            fine = manoeuvre::CHECK_FACTOR,
        );
    }
}

/// Draws the figure of the plans at the cusps and writes its link and caption.
fn draw_cusp_plans(
    w: &mut String,
    figs: &mut Figures,
    fig: &Figure,
    quick: bool,
) -> Result<(), ReportError> {
    let path = figs.draw("cusp_plans.png", fig)?;
    let _ = writeln!(
        w,
        "![The plans at the heart's cusps beside the run at {TARGET_TORQUE_NM} N·m]({path})\n\n\
         Each panel: D (dashed) and, within ±{CUSP_MARGIN_S} s of the cusp, M in the run \
         with `crab` at {TARGET_TORQUE_NM} N·m, and M on the plan over the interval where \
         V < |η̇| (it starts and ends off D by its radius: the way into and out of it is \
         not part of the plan), M in the same run with the cusp planner (online, below){}.\n",
        if quick {
            ""
        } else {
            ", M on the manoeuvre from the track and back with the forward speed free \
             (it starts and ends on D), and M in the run with the manoeuvres fed through the \
             loops (each searched again for the run's drive direction, so at a cusp where \
             the run drives the other way it is another manoeuvre than the one drawn)"
        }
    );
    Ok(())
}

/// The widest circle about the moving D that [`cusp_leaving`] tries, m.
const MAX_LEAVING_M: f64 = 2.0;
