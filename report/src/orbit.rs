//! What the plant's torque can hold at a cusp: orbits of M about D (pure).
//!
//! Theory of operation. Where the reference is slower than the lateral slip (V < |η̇|), M
//! cannot stay on D: its velocity in its own frame is (ϑ, η̇), ϑ free (the wheels) but η̇ the
//! slip's. The closest M can keep to a D that (nearly) stands still is a circle about D. On a
//! circle of radius ρ the velocity turns with the heading (its body-frame components do not
//! change), at `ω = k·|(ϑ, η̇)|/ρ`, k = +1 counter-clockwise, and D sits at
//! `ρ·k·(−η̇, ϑ)/|(ϑ, η̇)|` in the body frame, to the left of the velocity for k = +1. So
//! `e_p1 = −k·ρ·η̇/|(ϑ, η̇)|`: the side of the orbit, D ahead of M (σ = +1, e_p1 > 0) or behind
//! it (σ = −1), fixes `k = −σ·sign(η̇)`. (1) inverted gives the wheel speeds of (ϑ, ω) and (2)
//! with v̇ = 0 the torque that holds them, both from `plant::Model`, with the plant's own masses,
//! slip and τ_d. The orbit's torque at an instant is the smallest over ϑ of the larger of the two
//! wheels' torques; over an interval, the largest of those per-instant values.
//!
//! This is quasi-steady, a necessary condition and not a plan: it leaves out the wheels' own
//! acceleration (the slip changes under the orbit, and entering and leaving it changes the
//! wheel speeds), and D's own motion (V < |η̇| there, not 0).
//!
//! Leaving in step ([`follow`], [`leaving_radius`], [`best_plan`]). At both ends of the
//! interval V = |η̇|: M moves with D only by moving straight across its own axis, so the heading
//! there is fixed, and the path's turn in between must take the robot from the one to the
//! other, or it cannot follow D out of the cusp. A path is given by D's place in M's frame,
//! d(t) ([`Plan`]); M's lateral velocity must be the slip's η̇, which fixes the heading's rate,
//! `θ̇ = (Ḋ·n − η̇ − ḋ₂)/d₁`, so the turn, and with it the heading the path ends on, follows
//! from d. For a circle with D on M's axis the turn is a function of the radius, and the radius
//! that leaves in step is a root (scan and bisection); with ρ and β quadratic in time a
//! Nelder–Mead search (`argmin`) finds the plan of least peak torque within a radius. The
//! torque is (2) in full along the path, M v̇ included. A plan is a witness for the plant, not
//! a controller: it knows the slip ahead, and it starts and ends with M off D by its radius.

use outer_loop::Trajectory;
use plant::Model;

/// M's forward speeds ϑ searched for the cheapest orbit, m/s: −3 to 3 in steps of 0.01.
const FORWARD_STEPS: i32 = 300;
const FORWARD_STEP_MPS: f64 = 0.01;
/// Time step over an interval, s.
const SAMPLE_S: f64 = 0.01;

/// The orbit's yaw rate ω (rad/s) and D's place in M's frame (m), for M's forward speed `fwd`
/// and lateral slip `eta` (m/s), radius `rho` (m) and side `side` (+1: D ahead of M, −1:
/// behind it).
pub(super) fn orbit_motion(eta: f64, fwd: f64, rho: f64, side: f64) -> (f64, [f64; 2]) {
    let speed = fwd.hypot(eta);
    let k = -side * if eta < 0.0 { -1.0 } else { 1.0 };
    if speed == 0.0 {
        return (0.0, [side * rho, 0.0]);
    }
    (
        k * speed / rho,
        [-k * rho * eta / speed, k * rho * fwd / speed],
    )
}

/// The cheapest orbit at time `t`: (the larger wheel torque |τ|, N·m; the forward speed ϑ it
/// takes, m/s; the larger wheel speed |φ̇|, rad/s).
pub(super) fn orbit_torque(model: &Model, t: f64, rho: f64, side: f64) -> (f64, f64, f64) {
    let eta = model.signals.slip(t).eta_dot;
    let mut best = (f64::INFINITY, 0.0, 0.0);
    for i in -FORWARD_STEPS..=FORWARD_STEPS {
        let fwd = f64::from(i) * FORWARD_STEP_MPS;
        let (omega, _) = orbit_motion(eta, fwd, rho, side);
        let v = model.wheel_speeds_for(t, fwd, omega);
        let tau = model.holding_torque(t, v);
        let peak = tau[0].abs().max(tau[1].abs());
        if peak < best.0 {
            best = (peak, fwd, v[0].abs().max(v[1].abs()));
        }
    }
    best
}

/// The interval around the cusp `c` (s) over which the reference `traj` is slower than the
/// plant's lateral slip, V = |ẋ_D| < |η̇|, without a break, within `[0, end]`, in steps of 1 ms;
/// `None` where it is not slower at `c`.
pub(super) fn slow_interval(
    model: &Model,
    traj: &Trajectory,
    c: f64,
    end: f64,
) -> Option<(f64, f64)> {
    let slow = |t: f64| {
        let v = traj.sample(t).v;
        v[0].hypot(v[1]) < model.signals.slip(t).eta_dot.abs()
    };
    if !slow(c) {
        return None;
    }
    let step = 1e-3;
    let walk = |dir: f64| {
        let mut k = 0u32;
        loop {
            let t = c + dir * f64::from(k + 1) * step;
            if !(0.0..=end).contains(&t) || !slow(t) {
                return c + dir * f64::from(k) * step;
            }
            k += 1;
        }
    };
    Some((walk(-1.0), walk(1.0)))
}

/// The instants of `[from, to]`, [`SAMPLE_S`] apart, both ends included.
fn instants(from: f64, to: f64) -> impl Iterator<Item = f64> {
    let n = ((to - from) / SAMPLE_S).ceil().max(0.0) as usize;
    (0..=n).map(move |i| (from + i as f64 * SAMPLE_S).min(to))
}

/// Over `[from, to]`: the largest of the per-instant [`orbit_torque`]s (N·m) and the largest
/// wheel speed those cheapest orbits take (rad/s).
pub(super) fn interval_torque(
    model: &Model,
    from: f64,
    to: f64,
    rho: f64,
    side: f64,
) -> (f64, f64) {
    instants(from, to)
        .map(|t| orbit_torque(model, t, rho, side))
        .fold((0.0, 0.0), |(tau, wheel), (t2, _, w2)| {
            (tau.max(t2), wheel.max(w2))
        })
}

/// The smallest radius (m, to 1 mm) whose orbit on `side` fits `limit` N·m over `[from, to]`,
/// by bisection (a wider orbit turns slower and takes less torque); `None` if not even
/// `max_rho` m fits.
pub(super) fn smallest_radius(
    model: &Model,
    from: f64,
    to: f64,
    side: f64,
    limit: f64,
    max_rho: f64,
) -> Option<f64> {
    let fits = |rho: f64| interval_torque(model, from, to, rho, side).0 <= limit;
    if !fits(max_rho) {
        return None;
    }
    let (mut lo, mut hi) = (0.0_f64, max_rho);
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// A path of M about the moving D over a slow interval `[from, to]`: D's place in M's frame,
/// `d(σ) = ρ(σ)·(−cos β(σ), −sin β(σ))` with σ = (t − from)/(to − from) ∈ [0, 1] and ρ, β
/// quadratic in σ (coefficients of 1, σ, σ²). β = 0 puts D behind M on its axis, β = π ahead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Plan {
    /// ρ(σ) = rho[0] + rho[1]·σ + rho[2]·σ², m.
    pub rho: [f64; 3],
    /// β(σ), rad, likewise.
    pub beta: [f64; 3],
}

impl Plan {
    /// The circle of radius `rho` with D on M's axis, behind M (`side` −1) or ahead (+1).
    pub fn circle(rho: f64, side: f64) -> Plan {
        let beta = if side < 0.0 {
            0.0
        } else {
            std::f64::consts::PI
        };
        Plan {
            rho: [rho, 0.0, 0.0],
            beta: [beta, 0.0, 0.0],
        }
    }

    fn from_params(p: &[f64]) -> Plan {
        Plan {
            rho: [p[0], p[1], p[2]],
            beta: [p[3], p[4], p[5]],
        }
    }

    fn params(&self) -> Vec<f64> {
        self.rho.iter().chain(self.beta.iter()).copied().collect()
    }

    /// (ρ, β) and their rates in σ at σ.
    fn at(&self, s: f64) -> ([f64; 2], [f64; 2]) {
        let q = |c: &[f64; 3]| (c[0] + c[1] * s + c[2] * s * s, c[1] + 2.0 * c[2] * s);
        let (r, r_s) = q(&self.rho);
        let (b, b_s) = q(&self.beta);
        ([r, b], [r_s, b_s])
    }

    /// D in M's frame, d, and its time derivative, over an interval of `span` s.
    fn offset(&self, s: f64, span: f64) -> ([f64; 2], [f64; 2]) {
        let ([r, b], [r_s, b_s]) = self.at(s);
        let (sn, cs) = b.sin_cos();
        let (r_t, b_t) = (r_s / span, b_s / span);
        (
            [-r * cs, -r * sn],
            [-r_t * cs + r * b_t * sn, -r_t * sn - r * b_t * cs],
        )
    }
}

/// How a [`Plan`] goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Leaving {
    /// The heading's turn over the interval, rad.
    pub turn: f64,
    /// The heading at the interval's end less the heading that follows D there, wrapped to
    /// [−π, π), rad: 0 when the robot can leave with the reference.
    pub miss: f64,
    /// The larger wheel torque of (2) along the path, M v̇ included, N·m.
    pub torque: f64,
    /// The largest |D − M| along it, m.
    pub radius: f64,
}

/// Integration steps of [`follow`] over an interval, and of the search in [`best_plan`].
const PLAN_STEPS: usize = 1000;
const SEARCH_STEPS: usize = 250;

/// The heading θ whose left normal n = (−sin θ, cos θ) points along `dir` (a nonzero vector).
fn heading_of_normal(dir: [f64; 2]) -> f64 {
    dir[1].atan2(dir[0]) - std::f64::consts::FRAC_PI_2
}

/// The heading that follows D sideways at an end of a slow interval, where V = |η̇|: M's
/// velocity η̇·n must be Ḋ, so n = Ḋ/η̇.
fn sideways_heading(model: &Model, traj: &Trajectory, t: f64) -> f64 {
    let v = traj.sample(t).v;
    let s = if model.signals.slip(t).eta_dot < 0.0 {
        -1.0
    } else {
        1.0
    };
    heading_of_normal([s * v[0], s * v[1]])
}

/// M's motion on a plan at time `t` and heading `th`: (ϑ, θ̇). With D = M + R(θ)·d, Ḋ in M's
/// frame is (ϑ, η̇) + θ̇·J·d + ḋ (J the 90° rotation), and its lateral part must hold with the
/// slip's η̇, so `θ̇ = (Ḋ·n − η̇ − ḋ₂)/d₁` and `ϑ = Ḋ·h + θ̇·d₂ − ḋ₁`.
fn plan_motion(
    model: &Model,
    traj: &Trajectory,
    plan: &Plan,
    (from, span): (f64, f64),
    t: f64,
    th: f64,
) -> (f64, f64) {
    let v = traj.sample(t).v;
    let eta = model.signals.slip(t).eta_dot;
    let (sn, cs) = th.sin_cos();
    let (d, d_dot) = plan.offset((t - from) / span, span);
    let w = (-sn * v[0] + cs * v[1] - eta - d_dot[1]) / d[0];
    (cs * v[0] + sn * v[1] + w * d[1] - d_dot[0], w)
}

/// M on `plan` over `[from, to]`, from the heading that follows D sideways at `from` (where
/// V = |η̇|, M moves with D only across its own axis); θ is integrated (RK4) to `to`, where the
/// heading must again be the one that follows D, or the robot cannot leave the cusp with the
/// reference (it would still have to turn, under the slip, while D leaves). The torque is (2)
/// in full along the path: `plant::Model`'s M v̇ (v̇ by differences of the wheel speeds of (1)
/// inverted) plus its holding torque.
pub(super) fn follow(model: &Model, traj: &Trajectory, from: f64, to: f64, plan: &Plan) -> Leaving {
    follow_in(model, traj, from, to, plan, PLAN_STEPS, &mut |_, _| {})
}

/// M's path on `plan` over `[from, to]`, (t, x, y) at [`PLAN_STEPS`] + 1 instants: M = D − R(θ)·d.
pub(super) fn plan_path(
    model: &Model,
    traj: &Trajectory,
    from: f64,
    to: f64,
    plan: &Plan,
) -> Vec<(f64, f64, f64)> {
    let span = (to - from).max(1e-9);
    let mut path = Vec::with_capacity(PLAN_STEPS + 1);
    follow_in(model, traj, from, to, plan, PLAN_STEPS, &mut |t, th| {
        let p = traj.sample(t).p;
        let (d, _) = plan.offset((t - from) / span, span);
        let (sn, cs) = th.sin_cos();
        path.push((
            t,
            p[0] - (cs * d[0] - sn * d[1]),
            p[1] - (sn * d[0] + cs * d[1]),
        ));
    });
    path
}

/// [`follow`] in `steps` steps (the search of [`best_plan`] takes [`SEARCH_STEPS`]), telling
/// `at` the time and heading at each step's start and at the end.
fn follow_in(
    model: &Model,
    traj: &Trajectory,
    from: f64,
    to: f64,
    plan: &Plan,
    steps: usize,
    at: &mut dyn FnMut(f64, f64),
) -> Leaving {
    let span = (to - from).max(1e-9);
    let motion = |t: f64, th: f64| plan_motion(model, traj, plan, (from, span), t, th);
    let wheels = |t: f64, th: f64| {
        let (fwd, w) = motion(t, th);
        model.wheel_speeds_for(t, fwd, w)
    };
    let dt = span / steps as f64;
    let start = sideways_heading(model, traj, from);
    let mass = model.mass_matrix();
    let rate = |t: f64, th: f64| motion(t, th).1;
    let reach = |s: f64| {
        let d = plan.offset(s, span).0;
        d[0].hypot(d[1])
    };
    let (mut th, mut torque, mut radius) = (start, 0.0_f64, reach(0.0));
    let mut before = wheels(from, th);
    for i in 0..steps {
        let t = from + i as f64 * dt;
        at(t, th);
        let k1 = rate(t, th);
        let k2 = rate(t + 0.5 * dt, th + 0.5 * dt * k1);
        let k3 = rate(t + 0.5 * dt, th + 0.5 * dt * k2);
        let k4 = rate(t + dt, th + dt * k3);
        let next = th + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        let after = wheels(t + dt, next);
        // (2) at the step's middle: M v̇ + the holding torque of the mean wheel speeds.
        let accel = [(after[0] - before[0]) / dt, (after[1] - before[1]) / dt];
        let mid = [0.5 * (after[0] + before[0]), 0.5 * (after[1] + before[1])];
        let hold = model.holding_torque(t + 0.5 * dt, mid);
        for k in 0..2 {
            let inertial = mass[(k, 0)] * accel[0] + mass[(k, 1)] * accel[1];
            let tau = (inertial + hold[k]).abs();
            // f64::max drops a NaN (d₁ → 0 makes θ̇ one): such a path takes no finite torque.
            torque = if tau.is_nan() {
                f64::INFINITY
            } else {
                torque.max(tau)
            };
        }
        radius = radius.max(reach((i + 1) as f64 / steps as f64));
        th = next;
        before = after;
    }
    at(to, th);
    let pi = std::f64::consts::PI;
    let off = th - sideways_heading(model, traj, to);
    Leaving {
        turn: th - start,
        miss: off - std::f64::consts::TAU * ((off + pi) / std::f64::consts::TAU).floor(),
        torque,
        radius,
    }
}

/// The widest circle ([`Plan::circle`]) on `side`, of at most `max_rho` m, that the robot can
/// leave in step ([`follow`]'s miss = 0, to 1 mm of radius): the turn falls as the radius
/// grows, so the miss is scanned from `max_rho` down in 5 mm steps and the first change of sign
/// (not a wrap through ±π) is bisected; `None` if there is none down to 5 cm.
pub(super) fn leaving_radius(
    model: &Model,
    traj: &Trajectory,
    from: f64,
    to: f64,
    side: f64,
    max_rho: f64,
) -> Option<(f64, Leaving)> {
    let miss = |rho: f64| follow(model, traj, from, to, &Plan::circle(rho, side)).miss;
    let step = 5e-3;
    let mut hi = max_rho;
    let mut m_hi = miss(hi);
    while hi - step >= 0.05 {
        let lo = hi - step;
        let m_lo = miss(lo);
        if m_lo.signum() != m_hi.signum() && (m_lo - m_hi).abs() < std::f64::consts::PI {
            let (mut a, mut b, m_b) = (lo, hi, m_hi);
            while b - a > 1e-3 {
                let mid = 0.5 * (a + b);
                if miss(mid).signum() == m_b.signum() {
                    b = mid;
                } else {
                    a = mid;
                }
            }
            let rho = 0.5 * (a + b);
            return Some((rho, follow(model, traj, from, to, &Plan::circle(rho, side))));
        }
        hi = lo;
        m_hi = m_lo;
    }
    None
}

/// The search of [`best_plan`]: the peak torque, plus a penalty that makes a plan which does
/// not leave in step, leaves `max_radius`, comes within 5 cm of M or puts D less than 70° off
/// M's axis (|cos β| < 0.36: d₁ → 0, where θ̇ of [`plan_motion`] is singular) worse than any
/// that does.
struct PlanCost<'a> {
    model: &'a Model,
    traj: &'a Trajectory,
    from: f64,
    to: f64,
    max_radius: f64,
}

/// Penalty weights of [`PlanCost`]: N·m per rad of miss, per m or per unit of cos β outside
/// the bounds (at each of 21 samples of σ).
const MISS_WEIGHT: f64 = 200.0;
const BOUND_WEIGHT: f64 = 1000.0;
/// The smallest |cos β| a plan may take (β at most 1.2 rad from M's axis).
const MIN_AXIS_COS: f64 = 0.362_357_754_476_673_6;

impl PlanCost<'_> {
    fn violation(&self, plan: &Plan) -> f64 {
        (0..=20)
            .map(|k| {
                let ([r, b], _) = plan.at(f64::from(k) / 20.0);
                (r - self.max_radius).max(0.0)
                    + (0.05 - r).max(0.0)
                    + (MIN_AXIS_COS - b.cos().abs()).max(0.0)
            })
            .sum()
    }
}

impl argmin::core::CostFunction for PlanCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        let plan = Plan::from_params(p);
        let at = follow_in(
            self.model,
            self.traj,
            self.from,
            self.to,
            &plan,
            SEARCH_STEPS,
            &mut |_, _| {},
        );
        let cost = at.torque + MISS_WEIGHT * at.miss.abs() + BOUND_WEIGHT * self.violation(&plan);
        // A NaN (a heading lost where d₁ → 0) would break the simplex's ordering.
        Ok(if cost.is_nan() { f64::INFINITY } else { cost })
    }
}

/// The Nelder–Mead search of [`best_plan`]: a first pass from every start (iterations), then
/// from the best `PLAN_KEEP` of them passes with the simplex shrunk by each factor of
/// `PLAN_REFINE` (iterations each).
const PLAN_FIRST_ITERS: u64 = 200;
const PLAN_KEEP: usize = 2;
const PLAN_REFINE: [f64; 3] = [0.5, 0.2, 0.05];
const PLAN_REFINE_ITERS: u64 = 300;
/// The simplex's first steps in the coefficients of ρ (m) and β (rad).
const PLAN_STEPS_AT: [f64; 6] = [0.03, 0.05, 0.05, 0.3, 0.3, 0.3];

/// One Nelder–Mead pass (`argmin`) of `cost` from `x`, the simplex's other vertices `step(i)`
/// along each coordinate i; the best parameters found (`x` if the solver fails). Both searches
/// of the report's cusp analysis (`best_plan`, `manoeuvre::best`) take their passes here.
pub(super) fn nelder_mead_pass<C>(
    cost: C,
    x: Vec<f64>,
    step: impl Fn(usize) -> f64,
    iters: u64,
) -> Vec<f64>
where
    C: argmin::core::CostFunction<Param = Vec<f64>, Output = f64>,
{
    use argmin::core::{Executor, State};
    use argmin::solver::neldermead::NelderMead;
    let simplex: Vec<Vec<f64>> = std::iter::once(x.clone())
        .chain((0..x.len()).map(|i| {
            let mut y = x.clone();
            y[i] += step(i);
            y
        }))
        .collect();
    match Executor::new(cost, NelderMead::new(simplex))
        .configure(|s| s.max_iters(iters))
        .run()
    {
        Ok(res) => res.state().get_best_param().cloned().unwrap_or(x),
        Err(_) => x,
    }
}

/// One pass of [`best_plan`]'s search from `x` with the simplex `scale` × [`PLAN_STEPS_AT`].
fn plan_pass(problem: &PlanCost, x: Vec<f64>, scale: f64, iters: u64) -> Vec<f64> {
    nelder_mead_pass(
        PlanCost { ..*problem },
        x,
        |i| scale * PLAN_STEPS_AT[i],
        iters,
    )
}

/// The plan of least peak torque ([`follow`]) that leaves in step and keeps M within
/// `max_radius` m of D, by a Nelder–Mead search (`argmin`) over the six coefficients: from
/// starts on a circle of `max_radius` − 1 cm, D behind or ahead of M and on or 0.6 rad off its
/// axis either way; the best two are refined. `None` if the best plan found does not leave in
/// step (|miss| ≤ 0.01 rad) within the bounds. Deterministic: the same interval gives the same
/// plan, bit for bit.
pub(super) fn best_plan(
    model: &Model,
    traj: &Trajectory,
    from: f64,
    to: f64,
    max_radius: f64,
) -> Option<(Plan, Leaving)> {
    use argmin::core::CostFunction;
    let problem = PlanCost {
        model,
        traj,
        from,
        to,
        max_radius,
    };
    let score = |x: &Vec<f64>| problem.cost(x).unwrap_or(f64::INFINITY);
    let mut first: Vec<(Vec<f64>, f64)> = [-1.0, 1.0]
        .into_iter()
        .flat_map(|side| [0.0, -0.6, 0.6].map(|tilt| (side, tilt)))
        .flat_map(|(side, tilt)| [0.0, -1.0, 1.0].map(|slope| (side, tilt, slope)))
        .map(|(side, tilt, slope)| {
            let mut x = Plan::circle(max_radius - 0.01, side).params();
            x[3] += tilt;
            x[4] = slope;
            let x = plan_pass(&problem, x, 1.0, PLAN_FIRST_ITERS);
            let c = score(&x);
            (x, c)
        })
        .collect();
    first.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, _) = first
        .into_iter()
        .take(PLAN_KEEP)
        .map(|(mut x, _)| {
            for scale in PLAN_REFINE {
                x = plan_pass(&problem, x, scale, PLAN_REFINE_ITERS);
            }
            let c = score(&x);
            (x, c)
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let plan = Plan::from_params(&x);
    let at = follow(model, traj, from, to, &plan);
    (at.miss.abs() <= 0.01 && problem.violation(&plan) <= 1e-3).then_some((plan, at))
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::{Config, RobotParams};
    use plant::Signals;

    /// The circle's geometry: D at ρ from M, across the velocity, on the asked side, and fixed
    /// in the world: with M's world velocity R(θ)(ϑ, η̇) and D = M + R(θ)·d, Ḋ = 0 needs
    /// (ϑ, η̇) + ω·J·d = 0 (J the 90° rotation).
    #[test]
    fn the_orbit_is_a_circle_about_a_fixed_point_on_its_side() {
        for (eta, fwd) in [(0.9, 0.35), (-0.6, 0.2), (0.3, -1.1), (-1.0, 0.0)] {
            for side in [1.0, -1.0] {
                let rho = 0.3;
                let (omega, d) = orbit_motion(eta, fwd, rho, side);
                assert!((d[0].hypot(d[1]) - rho).abs() < 1e-12);
                assert!(d[0] * side > 0.0, "{eta} {fwd} {side}: d = {d:?}");
                // J d = (−d2, d1)
                let res = [fwd - omega * d[1], eta + omega * d[0]];
                assert!(res[0].abs() < 1e-12 && res[1].abs() < 1e-12, "{res:?}");
                assert!((omega.abs() - fwd.hypot(eta) / rho).abs() < 1e-12);
            }
        }
    }

    /// Without slip and disturbance M can stand still: the cheapest orbit takes no torque,
    /// at ϑ = 0; with them it takes some, and the bisection finds a radius that fits.
    #[test]
    fn without_slip_the_orbit_is_free_and_with_it_the_radius_is_found() {
        let quiet = Model::with_params(
            RobotParams::default(),
            Signals {
                slip_scale: 0.0,
                disturbance_scale: 0.0,
            },
        );
        let (tau, fwd, wheel) = orbit_torque(&quiet, 20.0, 0.3, -1.0);
        assert_eq!((tau, fwd, wheel), (0.0, 0.0, 0.0));
        let model = Model::from_config(&Config::default());
        let (tau, _) = interval_torque(&model, 19.5, 20.5, 0.3, -1.0);
        assert!(tau > 1.0, "{tau}");
        let rho = smallest_radius(&model, 19.5, 20.5, -1.0, tau, 5.0).expect("fits");
        assert!(rho <= 0.3 + 1e-3, "{rho}");
        let inside = interval_torque(&model, 19.5, 20.5, rho - 0.01, -1.0).0;
        assert!(inside > tau, "{inside} against {tau}");
        assert_eq!(smallest_radius(&model, 19.5, 20.5, -1.0, 0.0, 5.0), None);
    }

    /// The heart's reference stops at its cusps, so it is slower than a slip that does not
    /// vanish there, over an interval that the run's end clips; the oval (1 m/s) is never
    /// slower than its slip at t = 0 (η̇ = 0).
    #[test]
    fn slow_intervals_hold_the_cusp_and_stop_at_the_run_end() {
        let model = Model::from_config(&Config::default());
        let (a, b) = slow_interval(&model, &Trajectory::heart(), 20.0, 80.0).expect("slow");
        assert!(a < 20.0 && b > 20.0 && b - a > 1.0, "{a} {b}");
        let (a80, b80) = slow_interval(&model, &Trajectory::heart(), 80.0, 80.0).expect("slow");
        assert!(a80 < 80.0 && b80 == 80.0, "{a80} {b80}");
        assert_eq!(slow_interval(&model, &Trajectory::oval(), 0.0, 20.0), None);
    }

    /// A plan is a motion the plant can make: with (ϑ, θ̇) from `plan_motion`, M = D − R(θ)·d
    /// moves, in its own frame, at ϑ along its axis and at exactly the slip's η̇ across it (by
    /// differences over 1 µs), for circles on either side and for a plan whose radius and angle
    /// change, at any heading and instant.
    #[test]
    fn a_plan_moves_the_robot_across_its_axis_at_the_slip() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let curved = Plan {
            rho: [0.22, 0.15, -0.1],
            beta: [2.9, -0.8, 0.3],
        };
        let (from, span) = (19.2, 1.9);
        for (t, th) in [(19.7, 0.4), (20.2, -2.0), (20.9, 2.9)] {
            for plan in [Plan::circle(0.25, -1.0), Plan::circle(0.25, 1.0), curved] {
                let (fwd, w) = plan_motion(&model, traj, &plan, (from, span), t, th);
                let m = |dt: f64| {
                    let p = traj.sample(t + dt).p;
                    let (d, _) = plan.offset((t + dt - from) / span, span);
                    let (sn, cs) = (th + w * dt).sin_cos();
                    [
                        p[0] - (cs * d[0] - sn * d[1]),
                        p[1] - (sn * d[0] + cs * d[1]),
                    ]
                };
                let h = 1e-6;
                let (a, b) = (m(-h), m(h));
                let vel = [(b[0] - a[0]) / (2.0 * h), (b[1] - a[1]) / (2.0 * h)];
                let (sn, cs) = th.sin_cos();
                let along = cs * vel[0] + sn * vel[1];
                let lateral = -sn * vel[0] + cs * vel[1];
                let eta = model.signals.slip(t).eta_dot;
                assert!(
                    (lateral - eta).abs() < 1e-6,
                    "{t} {plan:?}: {lateral} vs {eta}"
                );
                assert!((along - fwd).abs() < 1e-6, "{t} {plan:?}: {along} vs {fwd}");
            }
        }
    }

    /// The turn falls as the circle widens, and the leaving radius is where the heading at the
    /// end is the one that follows D: the miss changes sign across it (heart, cusp at 40 s).
    #[test]
    fn the_leaving_radius_is_where_the_miss_changes_sign() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let (a, b) = slow_interval(&model, traj, 40.0, 80.0).expect("slow");
        let turns: Vec<f64> = [0.2, 0.3, 0.4]
            .iter()
            .map(|&r| {
                follow(&model, traj, a, b, &Plan::circle(r, -1.0))
                    .turn
                    .abs()
            })
            .collect();
        assert!(turns[0] > turns[1] && turns[1] > turns[2], "{turns:?}");
        let (rho, at) = leaving_radius(&model, traj, a, b, -1.0, 2.0).expect("leaves");
        assert!(at.miss.abs() < 0.02, "{at:?}");
        let below = follow(&model, traj, a, b, &Plan::circle(rho - 0.01, -1.0)).miss;
        let above = follow(&model, traj, a, b, &Plan::circle(rho + 0.01, -1.0)).miss;
        assert!(below.signum() != above.signum(), "{below} {above}");
        assert!(at.torque > 0.0 && at.torque.is_finite());
    }

    /// A plan's ḋ is the time derivative of its d (by differences), over an interval of 1.7 s.
    #[test]
    fn a_plans_offset_rate_is_its_derivative() {
        let plan = Plan {
            rho: [0.25, 0.1, -0.08],
            beta: [3.0, -0.9, 0.4],
        };
        let span = 1.7;
        for s in [0.0, 0.3, 0.77, 1.0] {
            let (_, rate) = plan.offset(s, span);
            let h = 1e-6;
            let (a, b) = (plan.offset(s - h, span).0, plan.offset(s + h, span).0);
            for k in 0..2 {
                let diff = (b[k] - a[k]) / (2.0 * h * span);
                assert!(
                    (diff - rate[k]).abs() < 1e-6,
                    "{s} {k}: {diff} vs {}",
                    rate[k]
                );
            }
        }
    }

    /// The search finds, at the heart's cusp of 40 s, a plan that leaves in step within the
    /// radius asked and takes less torque than the circle on M's axis that leaves in step.
    #[test]
    fn the_best_plan_leaves_in_step_and_beats_the_circle() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let (a, b) = slow_interval(&model, traj, 40.0, 80.0).expect("slow");
        let (_, circle) = leaving_radius(&model, traj, a, b, -1.0, 2.0).expect("leaves");
        let (plan, at) = best_plan(&model, traj, a, b, 0.3).expect("a plan");
        assert!(at.miss.abs() <= 0.01, "{at:?}");
        assert!(at.radius <= 0.301, "{at:?}");
        assert!(at.torque < circle.torque, "{at:?} against {circle:?}");
        assert_eq!(best_plan(&model, traj, a, b, 0.3), Some((plan, at)));
    }

    /// D on M (ρ = 0, d₁ = 0) leaves the heading's rate undefined and the path's wheel speeds
    /// NaN: such a path takes no finite torque (not the 0 N·m a NaN-dropping max would give),
    /// and the search's cost is not NaN.
    #[test]
    fn a_path_with_an_undefined_heading_takes_no_finite_torque() {
        let model = Model::from_config(&Config::default());
        let traj = &Trajectory::heart();
        let (a, b) = slow_interval(&model, traj, 40.0, 80.0).expect("slow");
        let on_m = Plan {
            rho: [0.0, 0.0, 0.0],
            beta: [0.0, 0.0, 0.0],
        };
        assert_eq!(follow(&model, traj, a, b, &on_m).torque, f64::INFINITY);
        let problem = PlanCost {
            model: &model,
            traj,
            from: a,
            to: b,
            max_radius: 0.3,
        };
        use argmin::core::CostFunction;
        let cost = problem.cost(&on_m.params()).expect("a cost");
        assert!(!cost.is_nan(), "{cost}");
    }
}
