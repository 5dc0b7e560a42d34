//! Running the jobs: [`execute`] (one job → [`Outcome`]), [`run_all`] (every job, on every
//! core), and the look-ups of the outcomes that the markdown and the findings share.
//!
//! Theory of operation. [`execute`] runs one job with [`Simulator`] to its end or its
//! divergence (a diverged run is an [`Outcome`] with `diverged = Some(..)`, not an error),
//! keeps the trace and, when the job asks for it, the observer estimates, the true d_p of
//! (22) (`outer_loop::disturbance`) and the reference speed beside the lateral slip, scores the
//! trace with [`Metrics::of`] (its cusps and its torque limit) and adds the measures of the
//! module doc of [`super`]. The physics of those measures comes from the control libraries;
//! this file only reads the trace.

use super::cases::{extra_id, paper_id, Group, Job, Variant};
use inner_loop::impulse::torque_step_nm;
use msgs::config::{Config, ControllerKind, OuterMode, ScenarioKind};
use outer_loop::disturbance::slip_disturbance;
use outer_loop::Trajectory;
use rayon::prelude::*;
use sim::metrics::{Metrics, CUSP_MARGIN_S};
use sim::trace::TraceRow;
use sim::{Simulator, TickRecord};

/// The result of one job.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The job.
    pub job: Job,
    /// Metrics over the samples that were run (the whole run unless it diverged).
    pub metrics: Metrics,
    /// `Some(message)` (with the time) when the run diverged.
    pub diverged: Option<String>,
    /// Time of divergence, s.
    pub diverged_t: Option<f64>,
    /// See the module doc of [`super`].
    pub initial_peak_m: f64,
    /// See the module doc of [`super`] (lookahead runs; 0 otherwise).
    pub misalignment_m: f64,
    /// Peak |τ| over t < 0.1 s, N·m.
    pub tau_peak_early_nm: f64,
    /// Peak |τ| over t ≥ 1 s, N·m.
    pub tau_peak_late_nm: f64,
    /// Predicted initial torque impulse ‖M (L1 + C1) Δv_d‖∞ (DOB), N·m.
    pub impulse_pred_nm: f64,
    /// The run near the reference's cusps against the rest (module doc of [`super`]).
    pub cusps: CuspWindows,
    /// The reference speed against the lateral slip, when captured.
    pub slow_reference: Option<SlowReference>,
    /// The trace, when captured.
    pub rows: Vec<TraceRow>,
    /// (t, d̂_v) at inner ticks, when captured.
    pub d_v: Vec<(f64, [f64; 2])>,
    /// (t, d̂_p) at outer ticks, when captured.
    pub d_p: Vec<(f64, [f64; 2])>,
    /// (t, true d_p of (22)) at outer ticks, when captured.
    pub d_p_true: Vec<(f64, [f64; 2])>,
}

impl Outcome {
    /// Finished without diverging.
    pub fn ok(&self) -> bool {
        self.diverged.is_none()
    }
    /// Steady-state mean error when finished.
    pub fn steady(&self) -> Option<f64> {
        self.ok().then_some(self.metrics.error.steady_mean_m)
    }
}

/// The samples within ±[`CUSP_MARGIN_S`] of the reference's cusps after the start (the start's
/// own cusp holds the initial transient) against the samples after t = [`CUSP_MARGIN_S`] away
/// from them. Every field is `None` where its window has no sample (the oval has no cusp).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CuspWindows {
    /// (t_c, max |D − M| within ±`CUSP_MARGIN_S` of t_c) per cusp after the start, m.
    pub error_max_per_cusp_m: Vec<(f64, f64)>,
    /// 99th percentile of |τ| (both wheels) near the cusps, N·m.
    pub tau_p99_near_nm: Option<f64>,
    /// 99th percentile of |τ| away from them, N·m.
    pub tau_p99_away_nm: Option<f64>,
    /// Peak |τ| near the cusps, N·m.
    pub tau_max_near_nm: Option<f64>,
    /// Peak |τ| away from them, N·m.
    pub tau_max_away_nm: Option<f64>,
    /// Peak wheel speed |φ̇| near the cusps, rad/s.
    pub wheel_max_near_rad_s: Option<f64>,
    /// Peak wheel speed |φ̇| away from them, rad/s.
    pub wheel_max_away_rad_s: Option<f64>,
}

/// Where the reference is slower than the lateral slip: V = |ẋ_D| < |η̇| (SPEC §2's physics
/// warning: M then cannot follow D, its lateral velocity in the body frame is η̇ whatever the
/// wheels do).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SlowReference {
    /// Fraction of the run's ticks with V < |η̇|.
    pub fraction: f64,
    /// Per cusp of the reference within the run: (cusp t_c, s before it, s after it) — the
    /// interval around t_c over which V < |η̇| holds without a break (0, 0 if it does not hold
    /// at t_c).
    pub around_cusps: Vec<(f64, f64, f64)>,
}

impl SlowReference {
    /// From the samples (t, V, |η̇|) of a run and its cusps.
    fn of(samples: &[(f64, f64, f64)], cusps: &[f64]) -> SlowReference {
        if samples.is_empty() {
            return SlowReference::default();
        }
        let slow = |i: usize| samples[i].1 < samples[i].2;
        let n_slow = (0..samples.len()).filter(|&i| slow(i)).count();
        let end = samples[samples.len() - 1].0;
        let around_cusps = cusps
            .iter()
            .filter(|&&c| c <= end)
            .map(|&c| {
                let i = samples.partition_point(|s| s.0 < c).min(samples.len() - 1);
                if !slow(i) {
                    return (c, 0.0, 0.0);
                }
                let (mut a, mut b) = (i, i);
                while a > 0 && slow(a - 1) {
                    a -= 1;
                }
                while b + 1 < samples.len() && slow(b + 1) {
                    b += 1;
                }
                (c, c - samples[a].0, samples[b].0 - c)
            })
            .collect();
        SlowReference {
            fraction: n_slow as f64 / samples.len() as f64,
            around_cusps,
        }
    }
}

/// The 99th percentile (nearest rank) of `v`; `None` when empty.
fn p99(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let k = ((0.99 * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    let (_, x, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    Some(*x)
}

impl CuspWindows {
    /// The windows of a trace whose reference has cusps at `cusps`.
    pub(super) fn of(rows: &[TraceRow], cusps: &[f64]) -> CuspWindows {
        let later: Vec<f64> = cusps.iter().copied().filter(|c| *c > 0.0).collect();
        if later.is_empty() {
            return CuspWindows::default();
        }
        let near = |t: f64| later.iter().any(|c| (t - c).abs() <= CUSP_MARGIN_S);
        let (mut n, mut a): (Vec<&TraceRow>, Vec<&TraceRow>) = (Vec::new(), Vec::new());
        for r in rows {
            if near(r.t) {
                n.push(r);
            } else if r.t > CUSP_MARGIN_S {
                a.push(r);
            }
        }
        let tau = |rs: &[&TraceRow]| -> Vec<f64> {
            rs.iter()
                .flat_map(|r| [r.tau_r.abs(), r.tau_l.abs()])
                .collect()
        };
        let max = |v: Vec<f64>| v.into_iter().reduce(f64::max);
        let wheel = |rs: &[&TraceRow]| -> Vec<f64> {
            rs.iter().flat_map(|r| [r.w_r.abs(), r.w_l.abs()]).collect()
        };
        let error_max_per_cusp_m: Vec<(f64, f64)> = later
            .iter()
            .filter_map(|&c| {
                max(rows
                    .iter()
                    .filter(|r| (r.t - c).abs() <= CUSP_MARGIN_S)
                    .map(|r| r.error_m())
                    .collect())
                .map(|e| (c, e))
            })
            .collect();
        CuspWindows {
            error_max_per_cusp_m,
            tau_p99_near_nm: p99(tau(&n)),
            tau_p99_away_nm: p99(tau(&a)),
            tau_max_near_nm: max(tau(&n)),
            tau_max_away_nm: max(tau(&a)),
            wheel_max_near_rad_s: max(wheel(&n)),
            wheel_max_away_rad_s: max(wheel(&a)),
        }
    }
}

/// The observer estimates and the true d_p, at the ticks that produce them.
#[derive(Debug, Default)]
struct Estimates {
    d_v: Vec<(f64, [f64; 2])>,
    d_p: Vec<(f64, [f64; 2])>,
    d_p_true: Vec<(f64, [f64; 2])>,
}

impl Estimates {
    /// Records what tick `r` produced, for a run with half track `b` and look-ahead `l` (0 in
    /// switch mode).
    fn push(&mut self, r: &TickRecord, b: f64, l: f64) {
        if let Some(i) = r.inner {
            self.d_v.push((r.t, i.d_hat));
        }
        if let Some(o) = r.outer {
            self.d_p.push((r.t, o.d_hat));
            // (22) with M's own error e_p = e_P + (l, 0).
            let e_m = [o.e_p[0] + l, o.e_p[1]];
            let d = slip_disturbance(e_m, r.slip.gamma_dot, r.slip.eta_dot, b);
            self.d_p_true.push((r.t, d));
        }
    }
}

/// Runs one job to its end or its divergence and scores it.
pub fn execute(job: &Job) -> Outcome {
    let cfg = &job.cfg;
    let mut sim = Simulator::new(cfg);
    let mut rows = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    let mut est = Estimates::default();
    let l_eff = if is_lookahead(cfg) {
        cfg.controller.lookahead_m
    } else {
        0.0
    };
    let b = cfg.robot.b;
    let traj = &Trajectory::of(cfg);
    // (t, V = |ẋ_D|, |η̇|) per tick, when captured.
    let mut speeds: Vec<(f64, f64, f64)> = Vec::new();
    let result = sim.run(|r| {
        rows.push(r.row());
        if job.capture {
            est.push(r, b, l_eff);
            let v = traj.sample(r.t).v;
            speeds.push((r.t, v[0].hypot(v[1]), r.slip.eta_dot.abs()));
        }
    });
    let metrics = Metrics::of(&rows, cfg);
    let cusps = traj.cusps(cfg.duration_s());
    let (diverged, diverged_t) = match &result {
        Ok(_) => (None, None),
        Err(e) => (Some(e.to_string()), Some(e.t_s())),
    };
    Outcome {
        job: job.clone(),
        metrics,
        diverged,
        diverged_t,
        initial_peak_m: initial_peak_m(&rows),
        misalignment_m: misalignment_m(cfg, &rows),
        tau_peak_early_nm: tau_peak_nm(&rows, |t| t < 0.1),
        tau_peak_late_nm: tau_peak_nm(&rows, |t| t >= 1.0),
        impulse_pred_nm: impulse_pred_nm(cfg, &rows),
        cusps: CuspWindows::of(&rows, &cusps),
        slow_reference: job.capture.then(|| SlowReference::of(&speeds, &cusps)),
        rows: if job.capture { rows } else { Vec::new() },
        d_v: est.d_v,
        d_p: est.d_p,
        d_p_true: est.d_p_true,
    }
}

fn is_lookahead(cfg: &Config) -> bool {
    cfg.controller.outer_mode == OuterMode::Lookahead
}

/// Peak initial oscillation (module doc of [`super`]): with t_c the first time
/// |e| ≤ 0.1·|e(0)|, the max of |e| over [t_c, t_c + 20 s]; NaN if |e| never gets there.
fn initial_peak_m(rows: &[TraceRow]) -> f64 {
    let Some(r0) = rows.first() else {
        return f64::NAN;
    };
    let e0 = r0.error_m();
    let Some(i) = rows.iter().position(|r| r.error_m() <= 0.1 * e0) else {
        return f64::NAN;
    };
    let tc = rows[i].t;
    rows[i..]
        .iter()
        .take_while(|r| r.t <= tc + 20.0)
        .map(TraceRow::error_m)
        .fold(0.0, f64::max)
}

fn wrap_pi(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor()
}

/// Heading misalignment to the reference tangent over the last half (module doc of
/// [`super`]): the mean of 2·l·sin(|α|/2) over the samples where |ẋ_D| ≥ v0; 0 in switch mode.
fn misalignment_m(cfg: &Config, rows: &[TraceRow]) -> f64 {
    if !is_lookahead(cfg) || rows.is_empty() {
        return 0.0;
    }
    let l = cfg.controller.lookahead_m;
    let traj = &Trajectory::of(cfg);
    let v0 = cfg.controller.advance_min_speed_mps;
    let (mut sum, mut n) = (0.0, 0usize);
    for r in &rows[rows.len() / 2..] {
        let v = traj.sample(r.t).v;
        if v[0].hypot(v[1]) >= v0 {
            let alpha = wrap_pi(r.theta - v[1].atan2(v[0]));
            sum += 2.0 * l * (0.5 * alpha.abs()).sin();
            n += 1;
        }
    }
    if n > 0 {
        sum / n as f64
    } else {
        0.0
    }
}

/// Peak |τ| over both wheels at the samples whose time satisfies `when`, N·m.
fn tau_peak_nm(rows: &[TraceRow], when: impl Fn(f64) -> bool) -> f64 {
    rows.iter()
        .filter(|r| when(r.t))
        .map(|r| r.tau_r.abs().max(r.tau_l.abs()))
        .fold(0.0, f64::max)
}

/// The largest torque step (19) predicts from the recorded v_d steps in t < 0.1 s
/// (`inner_loop::impulse`), N·m; 0 for the SMC.
fn impulse_pred_nm(cfg: &Config, rows: &[TraceRow]) -> f64 {
    if cfg.controller.kind != ControllerKind::Dob {
        return 0.0;
    }
    let m = msgs::robot::coeffs(&cfg.robot);
    let dob = &cfg.controller.dob;
    rows.windows(2)
        .filter(|w| w[1].t < 0.1)
        .map(|w| {
            let dv_d = [w[1].vd_r - w[0].vd_r, w[1].vd_l - w[0].vd_l];
            torque_step_nm(&m, dob.l1, dob.c1, dv_d)
        })
        .fold(0.0, f64::max)
}

/// Runs every job in parallel (rayon), ticking `progress` once per finished job. The outcomes
/// are in job order whatever the scheduling.
pub fn run_all(jobs: &[Job], progress: &indicatif::ProgressBar) -> Vec<Outcome> {
    // Long runs first so the last core is not left with a heart run at the end.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(jobs[i].cfg.ticks()));
    let mut done: Vec<(usize, Outcome)> = order
        .par_iter()
        .map(|&i| {
            let o = execute(&jobs[i]);
            progress.inc(1);
            (i, o)
        })
        .collect();
    done.sort_by_key(|(i, _)| *i);
    done.into_iter().map(|(_, o)| o).collect()
}

/// A sweep's points on one scenario for one variant, in job order.
pub(super) type Curve<'a> = (ScenarioKind, Variant, Vec<(f64, &'a Outcome)>);

/// The outcome of the job `id`.
pub(super) fn find<'a>(outcomes: &'a [Outcome], id: &str) -> Option<&'a Outcome> {
    outcomes.iter().find(|o| o.job.id == id)
}

/// The outcome of a paper case (or of the new controller beside them).
pub(super) fn paper<'a>(
    outcomes: &'a [Outcome],
    sc: ScenarioKind,
    v: &Variant,
) -> Option<&'a Outcome> {
    find(outcomes, &paper_id(sc, v))
}

/// The outcome of an extra case (`cases::EXTRAS` by name).
pub(super) fn extra<'a>(
    outcomes: &'a [Outcome],
    sc: ScenarioKind,
    name: &str,
) -> Option<&'a Outcome> {
    find(outcomes, &extra_id(sc, name))
}

/// The points (x, outcome) of `sweep` on `sc` for `v`, in job order.
pub(super) fn sweep_points<'a>(
    outcomes: &'a [Outcome],
    sweep: &str,
    sc: ScenarioKind,
    v: &Variant,
) -> Vec<(f64, &'a Outcome)> {
    outcomes
        .iter()
        .filter_map(|o| match o.job.group {
            Group::Sweep {
                sweep: s,
                variant,
                x,
            } if s == sweep && variant == v.name && o.job.cfg.scenario.paper() == Some(sc) => {
                Some((x, o))
            }
            _ => None,
        })
        .collect()
}

/// The point of `sweep` at x (to 1e-12).
pub(super) fn sweep_point<'a>(
    outcomes: &'a [Outcome],
    sweep: &str,
    sc: ScenarioKind,
    v: &Variant,
    x: f64,
) -> Option<&'a Outcome> {
    sweep_points(outcomes, sweep, sc, v)
        .into_iter()
        .find(|(px, _)| (*px - x).abs() < 1e-12)
        .map(|(_, o)| o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(p99(v), Some(198.0));
        assert_eq!(p99(vec![3.0]), Some(3.0));
        assert_eq!(p99(Vec::new()), None);
    }

    /// The slow interval around a cusp is measured without a break, on both sides.
    #[test]
    fn slow_reference_intervals() {
        // 0.1 s samples over 10 s; V < |η̇| on [3.0, 5.5] and at 8.0 only.
        let s: Vec<(f64, f64, f64)> = (0..=100)
            .map(|i| {
                let t = i as f64 * 0.1;
                let slow = (3.0 - 1e-9..=5.5 + 1e-9).contains(&t) || (t - 8.0).abs() < 1e-9;
                (t, if slow { 0.0 } else { 1.0 }, 0.5)
            })
            .collect();
        let r = SlowReference::of(&s, &[4.0, 7.0, 20.0]);
        assert!((r.fraction - 27.0 / 101.0).abs() < 1e-12);
        assert_eq!(r.around_cusps.len(), 2);
        let (c, a, b) = r.around_cusps[0];
        assert!(c == 4.0 && (a - 1.0).abs() < 1e-9 && (b - 1.5).abs() < 1e-9);
        assert_eq!(r.around_cusps[1], (7.0, 0.0, 0.0));
    }

    #[test]
    fn wrap_is_in_range() {
        for a in [-10.0, -3.2, 0.0, 3.2, 10.0] {
            let w = wrap_pi(a);
            assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&w));
            assert!(((a - w) / std::f64::consts::TAU).fract().abs() < 1e-9);
        }
    }
}
