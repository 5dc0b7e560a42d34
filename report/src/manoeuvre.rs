//! The whole manoeuvre through a cusp, from the track and back onto it (pure).
//!
//! Theory of operation. [`orbit`](super::orbit)'s plans cover only the slow interval, where the
//! reference is slower than the lateral slip (V < |η̇|), and start and end with M already off D
//! by their radius: the way into and out of them is left out. A manoeuvre starts on the track
//! a pad before that interval and ends on it a pad after. On the track M is on D and drives
//! with the crab angle that lets it follow D, `Ḋ = ϑ·h + η̇·n` (forwards, ϑ > 0, or backwards,
//! [`on_track`]), which fixes the heading θ, the forward speed ϑ and their rates at both ends.
//! In between, θ(t) and ϑ(t) are the cubic Hermite curves that meet those end values and rates,
//! plus `Σ c_k·s²(1 − s)²·s^k` (s ∈ [0, 1] the phase; these vanish with their slopes at both
//! ends), and M is integrated from D at the start, `Ṁ = ϑ·h + η̇·n` under the plant's own slip
//! (midpoint rule). The torque is (2) in full along the path: the wheel speeds of (1)
//! inverted, `plant::Model`'s M v̇ (by differences) and holding torque. A Nelder–Mead search
//! (`argmin`) looks for the coefficients of least peak torque that keep |D − M| within a radius
//! and end on D ([`best`]), for each drive direction at the two ends, −1, 0 or +1 whole turn
//! added to the end heading, and each pad of [`PADS_S`]. The bound is tightened in stages
//! ([`HOMOTOPY_M`]), each search starting where the looser one ended: a direct search at the
//! final bound was measured to scatter by 10–20 N·m with the pad and the penalty weight.
//!
//! Like the plans, a manoeuvre is a witness for the plant, not a controller: it knows the slip
//! ahead. A manoeuvre found is an upper bound on the torque the aim needs (with the plant's own
//! masses and slip); a search that finds none proves nothing.
//!
//! The forward speed set free for a heading found (the cone programme and the search of the
//! heading around it, [`refine`]) is `manoeuvre/speed.rs`.

mod speed;
#[cfg(test)]
mod tests;

use outer_loop::Trajectory;
use plant::Model;
pub(super) use speed::{refine, Refined};

/// Coefficients per curve (θ and ϑ).
const K: usize = 5;
/// Integration steps over a manoeuvre.
pub(super) const STEPS: usize = 300;
/// The pads searched before and after the slow interval, s.
pub(super) const PADS_S: [f64; 2] = [1.0, 1.3];
/// The looser bounds on |D − M| searched first, m (then the bound asked).
pub(super) const HOMOTOPY_M: [f64; 4] = [0.6, 0.45, 0.36, 0.33];
/// Penalty of the search, N·m per m outside the bound or off D at the end.
const PENALTY: f64 = 1e4;
/// A manoeuvre counts when it keeps within the bound and ends on D to this, m.
pub(super) const ACCEPT_M: f64 = 1e-3;
/// [`refine`]'s passes over the heading's bumps: the simplex's steps (rad) and iterations each.
pub(super) const REFINE_PASSES: ([f64; 1], u64) = ([0.1], 100);
/// The weight of the forward speed's smoothing term in
/// [`least_torque_speed`](speed::least_torque_speed), N·m·s²/m²: where the peak torque does not
/// bind, the programme alone leaves ϑ free to zigzag between knots; this picks the smoothest of the
/// speeds of (nearly) equal peak (measured at the cusp of 20 s: the zigzag's energy Σ(Δ²ϑ)² 150
/// times smaller, the peak 0.002 N·m higher).
const SMOOTH: f64 = 1.0;
/// A refined manoeuvre is checked again at this many times as many knots.
pub(super) const CHECK_FACTOR: usize = 16;

/// The state of the on-track motion at time t in drive direction `dir` (±1): heading θ and
/// forward speed ϑ with `Ḋ = ϑ·h + η̇·n`; None where the reference is slower than the slip.
pub(super) fn on_track(model: &Model, traj: &Trajectory, t: f64, dir: f64) -> Option<(f64, f64)> {
    let v = traj.sample(t).v;
    let eta = model.signals.slip(t).eta_dot;
    let speed2 = v[0] * v[0] + v[1] * v[1];
    let fwd2 = speed2 - eta * eta;
    if fwd2 <= 0.0 {
        return None;
    }
    let fwd = dir * fwd2.sqrt();
    // Body-frame velocity (ϑ, η̇) at angle α from the heading: θ = angle(Ḋ) − α.
    let alpha = eta.atan2(fwd);
    Some((v[1].atan2(v[0]) - alpha, fwd))
}

/// The end values of one curve: (value, rate) at the start and at the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Ends {
    /// At t0.
    pub start: (f64, f64),
    /// At t1.
    pub end: (f64, f64),
}

/// `a` plus the whole turns that bring it within π of `near`.
fn unwrap_near(a: f64, near: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a - near + std::f64::consts::PI) / tau).floor()
}

/// θ and ϑ with their rates at time t on track, by central differences (h = 1 ms).
fn on_track_rates(model: &Model, traj: &Trajectory, t: f64, dir: f64) -> Option<[(f64, f64); 2]> {
    let h = 1e-3;
    let (th, v) = on_track(model, traj, t, dir)?;
    let (th_a, v_a) = on_track(model, traj, t - h, dir)?;
    let (th_b, v_b) = on_track(model, traj, t + h, dir)?;
    let th_a = unwrap_near(th_a, th);
    let th_b = unwrap_near(th_b, th);
    Some([
        (th, (th_b - th_a) / (2.0 * h)),
        (v, (v_b - v_a) / (2.0 * h)),
    ])
}

/// A manoeuvre over [t0, t1]: the end conditions of θ and ϑ and the bumps' coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Manoeuvre {
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// θ (rad) and θ̇ at the ends.
    pub theta: Ends,
    /// ϑ (m/s) and ϑ̇ at the ends.
    pub fwd: Ends,
    /// θ's bumps, rad.
    pub c_theta: [f64; K],
    /// ϑ's bumps, m/s.
    pub c_fwd: [f64; K],
}

/// Value and rate in s of the Hermite curve plus the bumps.
fn curve(e: &Ends, c: &[f64; K], s: f64, span: f64) -> (f64, f64) {
    let (p0, m0) = (e.start.0, e.start.1 * span);
    let (p1, m1) = (e.end.0, e.end.1 * span);
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    let d00 = 6.0 * s2 - 6.0 * s;
    let d10 = 3.0 * s2 - 4.0 * s + 1.0;
    let d01 = -6.0 * s2 + 6.0 * s;
    let d11 = 3.0 * s2 - 2.0 * s;
    let mut val = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
    let mut der = d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1;
    // b(s) = s²(1 − s)²·s^k, b' = s^(k+1)(1 − s)((k + 2)(1 − s) − 2s)
    let w = s * s * (1.0 - s) * (1.0 - s);
    for (k, ck) in c.iter().enumerate() {
        let sk = s.powi(k as i32);
        val += ck * w * sk;
        let kf = k as f64;
        der += ck * s.powi(k as i32 + 1) * (1.0 - s) * ((kf + 2.0) * (1.0 - s) - 2.0 * s);
    }
    (val, der / span)
}

/// How a manoeuvre goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Outcome {
    /// The larger wheel torque of (2) along it, N·m.
    pub torque: f64,
    /// The largest |D − M|, m.
    pub radius: f64,
    /// |D − M| at the end, m.
    pub end_miss: f64,
    /// The heading's turn from start to end, rad.
    pub turn: f64,
}

/// A manoeuvre's path at its knots `t0 + i·(t1 − t0)/STEPS`, i = 0..=STEPS: the heading θ
/// (rad), its rate θ̇ (rad/s) and the forward speed ϑ (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Knot {
    /// θ, rad.
    pub theta: f64,
    /// θ̇, rad/s.
    pub yaw_rate: f64,
    /// ϑ, m/s.
    pub fwd: f64,
}

impl Manoeuvre {
    /// The curves at the knots.
    pub fn knots(&self) -> Vec<Knot> {
        let span = self.t1 - self.t0;
        (0..=STEPS)
            .map(|i| {
                let s = i as f64 / STEPS as f64;
                let (theta, yaw_rate) = curve(&self.theta, &self.c_theta, s, span);
                let (fwd, _) = curve(&self.fwd, &self.c_fwd, s, span);
                Knot {
                    theta,
                    yaw_rate,
                    fwd,
                }
            })
            .collect()
    }

    /// Integrates M from D at t0 and the torque along the way.
    pub fn follow(&self, model: &Model, traj: &Trajectory) -> Outcome {
        follow(model, traj, (self.t0, self.t1), &self.knots())
    }
}

/// The time of knot `i` of `n` steps over [t0, t1].
fn knot_time((t0, t1): (f64, f64), i: usize, n: usize) -> f64 {
    t0 + i as f64 / n as f64 * (t1 - t0)
}

/// The wheel torques of (2) over the step of length `dt` from t to t2 (forward speeds `fwd` at
/// its two knots, yaw rates from `a`, `b`): `plant::Model`'s M v̇, with v̇ the wheel speeds'
/// difference over dt, plus the holding torque at the step's middle. Affine in the two forward speeds: the yaw rate fixes
/// the wheels' speed difference, so the B v and C η̇ of (2) are linear in the common speed.
fn step_torque(
    model: &Model,
    (t, t2, dt): (f64, f64, f64),
    (a, b): (&Knot, &Knot),
    fwd: (f64, f64),
) -> [f64; 2] {
    let mass = model.mass_matrix();
    let before = model.wheel_speeds_for(t, fwd.0, a.yaw_rate);
    let after = model.wheel_speeds_for(t2, fwd.1, b.yaw_rate);
    let accel = [(after[0] - before[0]) / dt, (after[1] - before[1]) / dt];
    let mid = [0.5 * (after[0] + before[0]), 0.5 * (after[1] + before[1])];
    let hold = model.holding_torque(0.5 * (t + t2), mid);
    [0, 1].map(|k| mass[(k, 0)] * accel[0] + mass[(k, 1)] * accel[1] + hold[k])
}

/// Integrates M from D at t0 along `knots` (n + 1 of them, evenly over [t0, t1]) by the
/// midpoint rule, `Ṁ = ϑ·h + η̇·n` under the plant's slip (θ and ϑ at the step's middle), and the torque
/// of (2) along the way ([`step_torque`]).
fn follow(model: &Model, traj: &Trajectory, span: (f64, f64), knots: &[Knot]) -> Outcome {
    trace(model, traj, span, knots, |_| {})
}

/// [`follow`], handing M at every knot after the first to `visit`.
fn trace(
    model: &Model,
    traj: &Trajectory,
    span: (f64, f64),
    knots: &[Knot],
    mut visit: impl FnMut([f64; 2]),
) -> Outcome {
    let n = knots.len() - 1;
    let dt = (span.1 - span.0) / n as f64;
    let mut m = traj.sample(span.0).p;
    let (mut torque, mut radius) = (0.0_f64, 0.0_f64);
    for i in 0..n {
        let (a, b) = (&knots[i], &knots[i + 1]);
        let (t, t2) = (knot_time(span, i, n), knot_time(span, i + 1, n));
        let (thm, fm) = (0.5 * (a.theta + b.theta), 0.5 * (a.fwd + b.fwd));
        let eta = model.signals.slip(0.5 * (t + t2)).eta_dot;
        let (sn, cs) = thm.sin_cos();
        m[0] += dt * (fm * cs - eta * sn);
        m[1] += dt * (fm * sn + eta * cs);
        for tau in step_torque(model, (t, t2, dt), (a, b), (a.fwd, b.fwd)) {
            // f64::max drops a NaN: such a path takes no finite torque.
            torque = if tau.is_nan() {
                f64::INFINITY
            } else {
                torque.max(tau.abs())
            };
        }
        visit(m);
        let d = traj.sample(t2).p;
        radius = radius.max((d[0] - m[0]).hypot(d[1] - m[1]));
    }
    let d = traj.sample(span.1).p;
    Outcome {
        torque,
        radius,
        end_miss: (d[0] - m[0]).hypot(d[1] - m[1]),
        turn: knots[n].theta - knots[0].theta,
    }
}

/// The manoeuvre over [t0, t1] with drive directions `dirs` at the ends and `turns` whole
/// turns added to the end heading (coefficients 0); None if either end is not on track.
fn base(
    model: &Model,
    traj: &Trajectory,
    (t0, t1): (f64, f64),
    dirs: (f64, f64),
    turns: f64,
) -> Option<Manoeuvre> {
    let [th0, f0] = on_track_rates(model, traj, t0, dirs.0)?;
    let [th1, f1] = on_track_rates(model, traj, t1, dirs.1)?;
    let th1_val = unwrap_near(th1.0, th0.0) + std::f64::consts::TAU * turns;
    Some(Manoeuvre {
        t0,
        t1,
        theta: Ends {
            start: th0,
            end: (th1_val, th1.1),
        },
        fwd: Ends { start: f0, end: f1 },
        c_theta: [0.0; K],
        c_fwd: [0.0; K],
    })
}

/// The search's cost: the peak torque plus [`PENALTY`] per m outside the bound or off D at
/// the end.
#[derive(Clone, Copy)]
struct Cost<'a> {
    model: &'a Model,
    traj: &'a Trajectory,
    base: Manoeuvre,
    max_radius: f64,
}

impl Cost<'_> {
    fn with(&self, p: &[f64]) -> Manoeuvre {
        let mut m = self.base;
        m.c_theta.copy_from_slice(&p[..K]);
        m.c_fwd.copy_from_slice(&p[K..]);
        m
    }
}

impl argmin::core::CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let o = self.with(p).follow(self.model, self.traj);
        let c = o.torque + PENALTY * ((o.radius - self.max_radius).max(0.0) + o.end_miss);
        Ok(if c.is_nan() { f64::INFINITY } else { c })
    }
}

/// One Nelder–Mead pass from `x`, the simplex's first steps 3·`step` (rad for θ's bumps, m/s
/// for ϑ's).
fn pass(problem: &Cost, x: Vec<f64>, step: f64, iters: u64) -> Vec<f64> {
    super::orbit::nelder_mead_pass(*problem, x, |_| 3.0 * step, iters)
}

/// The manoeuvre of least peak torque found that keeps |D − M| ≤ `max_radius` and ends on D
/// (to [`ACCEPT_M`]), around the slow interval [from, to], over the pads of [`PADS_S`] that stay
/// within [0, `end`], the drive directions at both ends (at the start only `start_dir`, if
/// given) and −1, 0, +1 extra turns: (pad, the manoeuvre, how it goes). None if no search ends
/// within the bounds. Deterministic.
pub(super) fn best(
    model: &Model,
    traj: &Trajectory,
    (from, to): (f64, f64),
    end: f64,
    max_radius: f64,
    start_dir: Option<f64>,
) -> Option<(f64, Manoeuvre, Outcome)> {
    use rayon::prelude::*;
    let dirs = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
    let starts: Vec<(f64, (f64, f64), f64)> = PADS_S
        .into_iter()
        .filter(|pad| from - pad >= 0.0 && to + pad <= end)
        .flat_map(|pad| dirs.map(|d| (pad, d)))
        .filter(|&(_, d)| start_dir.is_none_or(|s| s == d.0))
        .flat_map(|(pad, d)| [-1.0, 0.0, 1.0].map(|turns| (pad, d, turns)))
        .collect();
    // Each start on its own; the pick below goes in the starts' order, so the result does not
    // depend on the threads.
    let found: Vec<Option<(f64, Manoeuvre, Outcome)>> = starts
        .par_iter()
        .map(|&(pad, d, turns)| {
            let b = base(model, traj, (from - pad, to + pad), d, turns)?;
            let problem = Cost {
                model,
                traj,
                base: b,
                max_radius,
            };
            let mut x = vec![0.0; 2 * K];
            for r in HOMOTOPY_M.into_iter().filter(|&r| r > max_radius) {
                let loose = Cost {
                    max_radius: r,
                    ..problem
                };
                for step in [1.0, 0.3, 0.1] {
                    x = pass(&loose, x, step, 300);
                }
            }
            for step in [1.0, 0.3, 0.1, 0.03] {
                x = pass(&problem, x, step, 400);
            }
            let m = problem.with(&x);
            let o = m.follow(model, traj);
            (o.radius <= max_radius + ACCEPT_M && o.end_miss <= ACCEPT_M).then_some((pad, m, o))
        })
        .collect();
    found.into_iter().flatten().fold(
        None,
        |best: Option<(f64, Manoeuvre, Outcome)>, f| match best {
            Some(b) if b.2.torque <= f.2.torque => Some(b),
            _ => Some(f),
        },
    )
}
