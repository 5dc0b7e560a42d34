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

use outer_loop::Trajectory;
use plant::Model;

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
/// The weight of the forward speed's smoothing term in [`least_torque_speed`], N·m·s²/m²: where
/// the peak torque does not bind, the programme alone leaves ϑ free to zigzag between knots; this
/// picks the smoothest of the speeds of (nearly) equal peak (measured at the cusp of 20 s: the
/// zigzag's energy Σ(Δ²ϑ)² 150 times smaller, the peak 0.002 N·m higher).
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

/// The forward speed of least peak torque for a given heading (a second-order cone programme,
/// solved by `clarabel`).
///
/// For fixed θ(t) the yaw rate is fixed, so the wheels' speed difference is too, and (1)–(2)
/// are affine in the forward speed: M moves by `Ṁ = ϑ·h + η̇·n` with h and n known, and the
/// torque of each step is affine in ϑ at its two knots ([`step_torque`]). Over the knots'
/// ϑ_i (ϑ_0 and ϑ_N fixed to the track's, as the manoeuvre's ends are), the positions M_i
/// (integrated as [`follow`] does, as equalities) and the peak torque τ̄, the programme
///
/// ```text
/// minimise   τ̄ + PENALTY·σ + SMOOTH·Σ(ϑ_i+1 − ϑ_i)²/2
/// subject to −τ̄ ≤ τ_k,i(ϑ_i, ϑ_i+1) ≤ τ̄,   |M_i − D(t_i)| ≤ ρ + σ,   |M_N − D(t_N)| ≤ σ,   σ ≥ 0
/// ```
///
/// is convex, so its optimum is the least peak torque over every forward-speed profile at the
/// knots, not only a family of curves. σ > 0 says the heading cannot keep M within ρ and end on
/// D. (The small smoothing term only chooses among speeds of equal peak; [`SMOOTH`].) Returns
/// (ϑ at the knots, τ̄ + PENALTY·σ), or None if the solver fails.
pub(super) fn least_torque_speed(
    model: &Model,
    traj: &Trajectory,
    span: (f64, f64),
    heading: &[Knot],
    ends: (f64, f64),
    max_radius: f64,
) -> Option<(Vec<f64>, f64)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };
    let n = heading.len() - 1;
    let dt = (span.1 - span.0) / n as f64;
    // Variables: ϑ_0..ϑ_N, then (Mx, My)_0..N, then τ̄ and σ.
    let fwd = |i: usize| i;
    let mx = |i: usize| n + 1 + 2 * i;
    let my = |i: usize| n + 2 + 2 * i;
    let (peak, slack) = (3 * (n + 1), 3 * (n + 1) + 1);
    let vars = slack + 1;
    let mut rows = Rows::default();
    // Equalities: the ends' forward speeds, M_0 = D(t0), and the midpoint rule of [`follow`].
    rows.push(&[(fwd(0), 1.0)], ends.0);
    rows.push(&[(fwd(n), 1.0)], ends.1);
    let d0 = traj.sample(span.0).p;
    rows.push(&[(mx(0), 1.0)], d0[0]);
    rows.push(&[(my(0), 1.0)], d0[1]);
    for i in 0..n {
        let (t, t2) = (knot_time(span, i, n), knot_time(span, i + 1, n));
        let thm = 0.5 * (heading[i].theta + heading[i + 1].theta);
        let eta = model.signals.slip(0.5 * (t + t2)).eta_dot;
        let (sn, cs) = thm.sin_cos();
        let h = 0.5 * dt;
        rows.push(
            &[
                (mx(i + 1), 1.0),
                (mx(i), -1.0),
                (fwd(i), -h * cs),
                (fwd(i + 1), -h * cs),
            ],
            -dt * eta * sn,
        );
        rows.push(
            &[
                (my(i + 1), 1.0),
                (my(i), -1.0),
                (fwd(i), -h * sn),
                (fwd(i + 1), -h * sn),
            ],
            dt * eta * cs,
        );
    }
    let zeros = rows.b.len();
    // Inequalities: σ ≥ 0 and τ̄ ∓ τ ≥ 0 for each wheel and step, τ = c + c_a·ϑ_i + c_b·ϑ_i+1.
    rows.push(&[(slack, -1.0)], 0.0);
    for i in 0..n {
        let times = (knot_time(span, i, n), knot_time(span, i + 1, n), dt);
        let knots = (&heading[i], &heading[i + 1]);
        let c = step_torque(model, times, knots, (0.0, 0.0));
        let ca = step_torque(model, times, knots, (1.0, 0.0));
        let cb = step_torque(model, times, knots, (0.0, 1.0));
        for k in 0..2 {
            let (a, bb) = (ca[k] - c[k], cb[k] - c[k]);
            rows.push(&[(peak, -1.0), (fwd(i), a), (fwd(i + 1), bb)], -c[k]);
            rows.push(&[(peak, -1.0), (fwd(i), -a), (fwd(i + 1), -bb)], c[k]);
        }
    }
    let nonneg = rows.b.len() - zeros;
    // Cones: (ρ + σ, M_i − D(t_i)), and (σ, M_N − D(t_N)) at the end.
    for i in 1..=n {
        let d = traj.sample(knot_time(span, i, n)).p;
        rows.push(&[(slack, -1.0)], if i < n { max_radius } else { 0.0 });
        rows.push(&[(mx(i), -1.0)], -d[0]);
        rows.push(&[(my(i), -1.0)], -d[1]);
    }
    let mut cones = vec![
        SupportedConeT::ZeroConeT(zeros),
        SupportedConeT::NonnegativeConeT(nonneg),
    ];
    cones.extend((0..n).map(|_| SupportedConeT::SecondOrderConeT(3)));
    let Rows { i, j, v, b } = rows;
    let a = CscMatrix::new_from_triplets(b.len(), vars, i, j, v);
    // [`SMOOTH`]·Σ(ϑ_i+1 − ϑ_i)²/2: the upper triangle of its Hessian (repeats are summed).
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for (a, b, v) in [(i, i, SMOOTH), (i + 1, i + 1, SMOOTH), (i, i + 1, -SMOOTH)] {
            pi.push(fwd(a));
            pj.push(fwd(b));
            pv.push(v);
        }
    }
    let p = CscMatrix::new_from_triplets(vars, vars, pi, pj, pv);
    let mut q = vec![0.0; vars];
    q[peak] = 1.0;
    q[slack] = PENALTY;
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .ok()?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    let sol = &solver.solution;
    matches!(
        sol.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    )
    .then(|| (sol.x[..=n].to_vec(), sol.x[peak] + PENALTY * sol.x[slack]))
}

/// The constraint rows of [`least_torque_speed`] as triplets: row r says that
/// `b_r − Σ_j A_rj·x_j` lies in the row's cone.
#[derive(Default)]
struct Rows {
    i: Vec<usize>,
    j: Vec<usize>,
    v: Vec<f64>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, entries: &[(usize, f64)], rhs: f64) {
        let r = self.b.len();
        for &(c, v) in entries {
            self.i.push(r);
            self.j.push(c);
            self.v.push(v);
        }
        self.b.push(rhs);
    }
}

/// A manoeuvre whose forward speed is free at every knot: the heading of a [`Manoeuvre`] and
/// the forward speed [`least_torque_speed`] gives it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Refined {
    /// The manoeuvre whose heading (and ends) it keeps.
    pub heading: Manoeuvre,
    /// The knots, ϑ from the programme.
    pub knots: Vec<Knot>,
    /// How it goes, by [`follow`] (not the programme's own figure).
    pub outcome: Outcome,
    /// How it goes at [`CHECK_FACTOR`] times as many knots ([`Refined::resampled`]).
    pub fine: Outcome,
}

impl Refined {
    /// M along it, from D at the start, at the programme's knots.
    pub fn path(&self, model: &Model, traj: &Trajectory) -> Vec<[f64; 2]> {
        let span = (self.heading.t0, self.heading.t1);
        let mut path = vec![traj.sample(span.0).p];
        trace(model, traj, span, &self.knots, |m| path.push(m));
        path
    }

    /// The plan for `outer_loop::plan` at `factor` times as many knots ([`Refined::resampled`]):
    /// M's place, the heading and the wheel speeds of (1) inverted under the plant's slip
    /// (`plant::Model::wheel_speeds_for`), at each knot.
    pub fn plan_knots(
        &self,
        model: &Model,
        traj: &Trajectory,
        factor: usize,
    ) -> Vec<outer_loop::plan::PlanKnot> {
        let span = (self.heading.t0, self.heading.t1);
        let knots = self.resampled(factor);
        let n = knots.len() - 1;
        let mut path = vec![traj.sample(span.0).p];
        trace(model, traj, span, &knots, |m| path.push(m));
        knots
            .iter()
            .zip(path)
            .enumerate()
            .map(|(i, (k, m))| {
                let t = knot_time(span, i, n);
                outer_loop::plan::PlanKnot {
                    t,
                    m,
                    theta: k.theta,
                    v_d: model.wheel_speeds_for(t, k.fwd, k.yaw_rate),
                }
            })
            .collect()
    }

    /// The same path at `factor` times as many knots: θ and θ̇ from the heading's curves, ϑ
    /// interpolated linearly between the programme's knots. [`follow`] on it checks the plan
    /// at a finer step than the one it was optimised at.
    pub fn resampled(&self, factor: usize) -> Vec<Knot> {
        let m = &self.heading;
        let span = m.t1 - m.t0;
        let n = STEPS * factor;
        (0..=n)
            .map(|j| {
                let s = j as f64 / n as f64;
                let (theta, yaw_rate) = curve(&m.theta, &m.c_theta, s, span);
                let (i, frac) = (j / factor, (j % factor) as f64 / factor as f64);
                let fwd = if i == STEPS {
                    self.knots[STEPS].fwd
                } else {
                    self.knots[i].fwd + frac * (self.knots[i + 1].fwd - self.knots[i].fwd)
                };
                Knot {
                    theta,
                    yaw_rate,
                    fwd,
                }
            })
            .collect()
    }
}

/// The cost of a heading for the programme: its optimum (∞ if the solver fails). The problem
/// is [`Cost`]'s; only θ's bumps are searched.
#[derive(Clone, Copy)]
struct HeadingCost<'a>(Cost<'a>);

impl HeadingCost<'_> {
    fn with(&self, p: &[f64]) -> Manoeuvre {
        let mut m = self.0.base;
        m.c_theta.copy_from_slice(p);
        m
    }

    fn solve(&self, m: &Manoeuvre) -> Option<(Vec<Knot>, f64)> {
        let mut knots = m.knots();
        let (fwd, cost) = least_torque_speed(
            self.0.model,
            self.0.traj,
            (m.t0, m.t1),
            &knots,
            (m.fwd.start.0, m.fwd.end.0),
            self.0.max_radius,
        )?;
        for (k, f) in knots.iter_mut().zip(fwd) {
            k.fwd = f;
        }
        Some((knots, cost))
    }
}

impl argmin::core::CostFunction for HeadingCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.solve(&self.with(p)).map_or(f64::INFINITY, |(_, c)| {
            if c.is_nan() {
                f64::INFINITY
            } else {
                c
            }
        }))
    }
}

/// From manoeuvre `m`: the forward speed of least torque for its heading, then a Nelder–Mead
/// search over the heading's bumps with that inner optimum as the cost (passes of `iters`
/// iterations at each of `steps`, rad). None if the programme fails on the result.
pub(super) fn refine(
    model: &Model,
    traj: &Trajectory,
    m: &Manoeuvre,
    max_radius: f64,
    steps: &[f64],
    iters: u64,
) -> Option<Refined> {
    let problem = HeadingCost(Cost {
        model,
        traj,
        base: *m,
        max_radius,
    });
    let mut x = m.c_theta.to_vec();
    for &step in steps {
        x = super::orbit::nelder_mead_pass(problem, x, |_| 3.0 * step, iters);
    }
    let heading = problem.with(&x);
    let (knots, _) = problem.solve(&heading)?;
    let span = (heading.t0, heading.t1);
    let outcome = follow(model, traj, span, &knots);
    let mut r = Refined {
        heading,
        knots,
        outcome,
        fine: outcome,
    };
    r.fine = follow(model, traj, span, &r.resampled(CHECK_FACTOR));
    Some(r)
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

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::Config;

    /// On the track M's velocity (ϑ, η̇) in the body frame is the reference's: Ḋ = ϑ·h + η̇·n,
    /// in either drive direction, and there is no such motion where V < |η̇|.
    #[test]
    fn on_track_follows_the_reference() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        for t in [5.0, 13.0, 18.5, 22.0, 37.0] {
            let v = traj.sample(t).v;
            let eta = model.signals.slip(t).eta_dot;
            for dir in [1.0, -1.0] {
                let (th, fwd) = on_track(&model, traj, t, dir).expect("on track");
                let (sn, cs) = th.sin_cos();
                let m = [fwd * cs - eta * sn, fwd * sn + eta * cs];
                assert!(
                    (m[0] - v[0]).abs() < 1e-12 && (m[1] - v[1]).abs() < 1e-12,
                    "{t}"
                );
                assert!(fwd * dir > 0.0);
            }
        }
        assert!(
            on_track(&model, traj, 20.0, 1.0).is_none(),
            "V = 0 at the cusp"
        );
    }

    /// The curves meet their end values and rates whatever the bumps, and the rate they report
    /// is their derivative.
    #[test]
    fn curves_meet_their_ends_and_their_rate_is_the_derivative() {
        let e = Ends {
            start: (0.4, -1.3),
            end: (3.9, 0.7),
        };
        let c = [0.5, -2.0, 1.5, 0.3, -0.8];
        let span = 2.5;
        let (v0, r0) = curve(&e, &c, 0.0, span);
        let (v1, r1) = curve(&e, &c, 1.0, span);
        assert!((v0 - 0.4).abs() < 1e-12 && (r0 + 1.3).abs() < 1e-12);
        assert!((v1 - 3.9).abs() < 1e-12 && (r1 - 0.7).abs() < 1e-12);
        for s in [0.1, 0.37, 0.5, 0.81] {
            let h = 1e-6;
            let d =
                (curve(&e, &c, s + h, span).0 - curve(&e, &c, s - h, span).0) / (2.0 * h * span);
            assert!((d - curve(&e, &c, s, span).1).abs() < 1e-6, "{s}");
        }
    }

    /// At the heart's cusp of 60 s the search finds a manoeuvre from the track and back that
    /// keeps M within 0.3 m of D and takes less than 20 N·m (measured 14.9 N·m), and the same
    /// search gives the same bits.
    #[test]
    fn a_manoeuvre_through_the_cusp_of_sixty_seconds_fits_twenty_newton_metres() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let iv = super::super::orbit::slow_interval(&model, traj, 60.0, 80.0).expect("slow");
        let (pad, m, o) = best(&model, traj, iv, 80.0, 0.3, None).expect("a manoeuvre");
        assert!(o.radius <= 0.301 && o.end_miss <= 1e-3, "{o:?}");
        assert!(o.torque < 20.0, "{o:?}");
        assert!(PADS_S.contains(&pad));
        assert_eq!(
            m.follow(&model, traj),
            o,
            "the outcome is the manoeuvre's own"
        );
        assert_eq!(
            best(&model, traj, iv, 80.0, 0.3, None).map(|b| b.2),
            Some(o)
        );
    }

    /// The programme on one heading (the Hermite curve without bumps at 60 s): its speed
    /// starts and ends at the track's, keeps M within the bound and ends on D, its optimum is
    /// the peak torque that (2) gives along it, and a looser bound never costs more; where the
    /// bound cannot be kept, the cost says so.
    #[test]
    fn the_programme_keeps_its_bounds_and_its_optimum_is_the_torque_along_it() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let (from, to) =
            super::super::orbit::slow_interval(&model, traj, 60.0, 80.0).expect("slow");
        let m = base(&model, traj, (from - 1.0, to + 1.0), (1.0, 1.0), 0.0).expect("on track");
        let mut knots = m.knots();
        let ends = (m.fwd.start.0, m.fwd.end.0);
        let mut before = f64::INFINITY;
        for rho in [1.0, 2.0, 4.0] {
            let (fwd, cost) =
                least_torque_speed(&model, traj, (m.t0, m.t1), &knots, ends, rho).expect("solved");
            assert!((fwd[0] - ends.0).abs() < 1e-6 && (fwd[STEPS] - ends.1).abs() < 1e-6);
            for (k, f) in knots.iter_mut().zip(&fwd) {
                k.fwd = *f;
            }
            let o = follow(&model, traj, (m.t0, m.t1), &knots);
            assert!(o.radius <= rho + 1e-6 && o.end_miss < 1e-6, "{rho}: {o:?}");
            assert!(
                (o.torque - cost).abs() < 1e-3 * cost,
                "{rho}: {o:?} against {cost}"
            );
            assert!(cost <= before + 1e-6, "{rho}: {cost} after {before}");
            before = cost;
        }
        // Without bumps this heading cannot keep M within 0.5 m: the slack takes the excess
        // (measured 0.044 m), and the cost says so.
        let (fwd, cost) =
            least_torque_speed(&model, traj, (m.t0, m.t1), &knots, ends, 0.5).expect("solved");
        for (k, f) in knots.iter_mut().zip(&fwd) {
            k.fwd = *f;
        }
        let o = follow(&model, traj, (m.t0, m.t1), &knots);
        assert!(
            o.radius > 0.5 + 0.01 && cost > PENALTY * 0.01,
            "{o:?}: {cost}"
        );
    }

    /// A witness at the cusp of 20 s, the tightest: the heading the report's search found
    /// (pad 1 s, forwards in, backwards out, no extra turn), with the forward speed of the
    /// programme, keeps M within 0.3 m of D and takes less than 20 N·m, also at 16 times as many
    /// knots (measured 16.3 N·m, 0.3001 m).
    #[test]
    fn a_manoeuvre_through_the_cusp_of_twenty_seconds_fits_twenty_newton_metres() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let (from, to) =
            super::super::orbit::slow_interval(&model, traj, 20.0, 80.0).expect("slow");
        let mut m = base(&model, traj, (from - 1.0, to + 1.0), (1.0, -1.0), 0.0).expect("on track");
        m.c_theta = [
            -47.30357933983494,
            63.83860105123702,
            111.59580731341362,
            -25.553803610338647,
            -100.94215200663697,
        ];
        let r = refine(&model, traj, &m, 0.3, &[], 0).expect("solved");
        for o in [r.outcome, r.fine] {
            assert!(
                o.radius <= 0.3 + ACCEPT_M && o.end_miss <= ACCEPT_M,
                "{o:?}"
            );
            assert!(o.torque < 20.0, "{o:?}");
        }
        assert_eq!(r.heading, m, "no pass, the heading is kept");
        assert_eq!(r.knots.len(), STEPS + 1);
        assert_eq!(r.path(&model, traj).len(), STEPS + 1);
    }
}
