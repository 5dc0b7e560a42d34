//! The forward speed set free: for a manoeuvre's heading, the forward speed of least peak
//! torque at every knot as a second-order cone programme ([`least_torque_speed`], `clarabel`),
//! and the Nelder–Mead search of the heading's bumps around it ([`refine`]).

use super::{
    curve, follow, knot_time, step_torque, trace, Cost, Knot, Manoeuvre, Outcome, CHECK_FACTOR,
    PENALTY, SMOOTH, STEPS,
};
use outer_loop::Trajectory;
use plant::Model;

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
pub(crate) struct Refined {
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
pub(crate) fn refine(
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
        x = crate::orbit::nelder_mead_pass(problem, x, |_| 3.0 * step, iters);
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
