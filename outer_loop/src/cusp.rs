//! The cusp planner (`controller.cusp`, beyond the paper): a receding-horizon plan of M's motion
//! where the reference is slower than the slip can let M be.
//!
//! Theory of operation. Under lateral slip M moves sideways in its own frame at η̇ whatever the
//! wheels do (SPEC §1, (1)), so where the reference is slower than |η̇| (the heart's cusps) M
//! cannot stay on D: the closest it can keep is a loop about D, and the look-ahead laws, which
//! regulate a point l ahead of M, ask for a yaw rate of |η̇|/l there, far beyond a 20 N·m motor.
//! The planner takes over from the law where the reference within the horizon H (`horizon_s`)
//! slows below `on_speed_mps` and M is within `enter_radius_m` of D. At every step it plans M's
//! forward speed ϑ and yaw rate ω over the next H, piecewise linear over [`SEGMENTS`] segments,
//! from the measured pose, with what it knows:
//!
//! - the reference over the horizon (the trajectory is known ahead);
//! - the slip only as measured so far: M's body-frame velocity and yaw rate from the successive
//!   poses (the chord at the mid heading, exact on an arc), minus what the wheels give by (1),
//!   low-passed (`filter_s`): the longitudinal slip γ̄, the slip's yaw rate ω_s and the lateral
//!   slip η̇, with their rates and curvatures (`rate_filter_s`). The plan takes each to go on
//!   along them, fading with `predict_s`, x(τ) = x̂ + ẋ̂·T(1 − e^{−τ/T}) + ½ẍ̂·τ²·e^{−τ/T}: the
//!   slip ahead is not known, and replanning at every step is what follows it;
//! - the robot's nominal dynamics (2), for the torque the plan needs (the plant's masses differ
//!   by 20 %, and τ_d and Q γ̈ are left out: `torque_share` < 1 leaves room for them).
//!
//! The plan minimises, by Levenberg–Marquardt on forward differences (`iterations` per step,
//! warm-started from the previous plan shifted in time), the sum of squares of: |D − M| along
//! the horizon, its excess over `radius_m` (heavily), the excess of the torque (2) over
//! `torque_share` of `robot.torque_limit_nm` (the wheel speeds from (1) inverted with the
//! predicted slip, their accelerations from the segment's rates), the wheel speeds (of two
//! motions that keep M as close, the one on slower wheels: under the forward slip, forwards),
//! the change of ϑ and b·ω between knots, and |D − M| at the horizon's end. The command is the
//! plan's (ϑ, ω) one step ahead, as wheel speeds by (1) inverted.
//!
//! It hands back to the law, whose state has been stepped all along, once the reference is
//! faster than `off_speed_mps` over the whole horizon and M is within `exit_radius_m` of D or
//! farther than `release_radius_m` (a plan that fails to catch a fast reference up: the law's
//! approach does better; not after a gap in the plan, where the law would get a robot a stall
//! threw off), and at once when M is farther than `abort_radius_m`.
//!
//! It is an online controller: no oracle, the slip is learnt as it comes. Pure: no clock, no
//! I/O, no allocation (fixed-size arrays on the stack, about 30 kB).

use crate::trajectory::Trajectory;
use msgs::config::{CuspParams, RobotParams};
use msgs::robot::DynamicsCoeffs;
use nalgebra::{SMatrix, SVector};

/// Segments of the plan over the horizon.
pub const SEGMENTS: usize = 8;
const PARAMS: usize = 2 * SEGMENTS;
const SUBSTEPS: usize = 4;
const STEPS: usize = SEGMENTS * SUBSTEPS;
/// Residuals: per step 2 (D − M), 1 (excess radius), 2 (excess torque), 2 (wheel speeds); 2 per
/// knot (its changes); 2 at the end (D − M).
const RESIDUALS: usize = STEPS * 7 + PARAMS + 2;

type Params = SVector<f64, PARAMS>;

/// A low-passed signal with its low-passed rate and curvature (the differences of the filtered
/// signal, filtered again).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Tracked {
    x: f64,
    rate: f64,
    acc: f64,
}

impl Tracked {
    /// A signal first measured at `x`, its rate and curvature 0.
    fn start(x: f64) -> Self {
        Tracked {
            x,
            ..Self::default()
        }
    }

    /// With the raw sample `raw` taken `dt` later: the signal low-passed over `tau`, its rate and
    /// curvature over `rate_tau`.
    fn update(self, raw: f64, dt: f64, tau: f64, rate_tau: f64) -> Self {
        let x = low_pass(self.x, raw, dt, tau);
        let rate = low_pass(self.rate, (x - self.x) / dt, dt, rate_tau);
        let acc = low_pass(self.acc, (rate - self.rate) / dt, dt, rate_tau);
        Tracked { x, rate, acc }
    }

    /// x̂ + ẋ̂·k + ẍ̂·q (the prediction of [`CuspPlanner::slip_at`]).
    fn ahead(&self, k: f64, q: f64) -> f64 {
        self.x + self.rate * k + self.acc * q
    }
}

/// The slip as the planner measures it from the poses and the wheel speeds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct SlipEstimate {
    /// γ̄ = (γ̇R + γ̇L)/2, m/s.
    fwd: Tracked,
    /// ω_s = (γ̇R − γ̇L)/(2b), rad/s.
    yaw: Tracked,
    /// η̇, m/s.
    lat: Tracked,
    /// M's forward speed and yaw rate (filtered), m/s and rad/s.
    speed: f64,
    omega: f64,
}

/// The slip a plan assumes at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slip {
    /// γ̄, m/s.
    fwd: f64,
    /// ω_s, rad/s.
    yaw: f64,
    /// η̇, m/s.
    lat: f64,
    /// η̈, m/s².
    lat_rate: f64,
}

/// What the planner needs of a sample: time, pose, wheel speeds.
#[derive(Debug, Clone, Copy)]
struct Start {
    t: f64,
    pose: [f64; 3],
    fwd: f64,
    omega: f64,
}

/// The receding-horizon cusp planner.
#[derive(Debug, Clone)]
pub struct CuspPlanner {
    params: CuspParams,
    trajectory: Trajectory,
    robot: RobotParams,
    coeffs: DynamicsCoeffs,
    torque_max: Option<f64>,
    /// The previous pose and wheel speeds.
    prev: Option<([f64; 3], [f64; 2])>,
    slip: Option<SlipEstimate>,
    /// The plan in force: its start time, start (ϑ, ω) and knots.
    plan: Option<(f64, [f64; 2], Params)>,
    /// The last command as (ϑ, ω).
    last: Option<[f64; 2]>,
    /// Steps planned so far (for the tests).
    planned: u64,
    /// A gap came while a plan was in force: until it hands back, the planner keeps command
    /// however far M is (up to `abort_radius_m`).
    gapped: bool,
}

/// `a` wrapped into [−π, π).
fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

/// Exact first-order low-pass of `x` towards `raw` over `dt` with time constant `tau`.
fn low_pass(x: f64, raw: f64, dt: f64, tau: f64) -> f64 {
    if tau <= 0.0 {
        return raw;
    }
    let a = (-dt / tau).exp();
    a * x + (1.0 - a) * raw
}

impl CuspPlanner {
    /// A planner for the trajectory, the nominal robot and the torque limit (if any).
    pub fn new(
        params: CuspParams,
        trajectory: Trajectory,
        robot: RobotParams,
        torque_limit: Option<f64>,
    ) -> Self {
        CuspPlanner {
            params,
            trajectory,
            robot,
            coeffs: msgs::robot::coeffs(&robot),
            torque_max: torque_limit.map(|l| l * params.torque_share),
            prev: None,
            slip: None,
            plan: None,
            last: None,
            planned: 0,
            gapped: false,
        }
    }

    /// Whether the planner is in command.
    pub fn active(&self) -> bool {
        self.plan.is_some()
    }

    /// Steps planned so far.
    pub fn planned(&self) -> u64 {
        self.planned
    }

    /// After a gap: the next sample starts the differences again, and the next plan starts from
    /// M's motion as last measured, not from the last command (the robot coasted meanwhile). A
    /// plan in force stays in force, as its warm start, and keeps command until M is back on D
    /// (not released beyond `release_radius_m`): handing back in the middle of a cusp leaves
    /// the law an orbit it did not make (measured: a 5 ms stall of the velocity loop at the
    /// heart's cusp of 20 s then cost 86 mm of steady mean).
    pub fn resume(&mut self) {
        self.prev = None;
        self.last = None;
        self.gapped |= self.plan.is_some();
    }

    /// Updates the slip estimate with the sample `dt` after the previous one.
    fn observe(&mut self, pose: [f64; 3], wheels: [f64; 2], dt: f64) {
        let Some((p0, w0)) = self.prev else {
            self.prev = Some((pose, wheels));
            return;
        };
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        self.prev = Some((pose, wheels));
        let (r, b) = (self.robot.r, self.robot.b);
        let dth = wrap(pose[2] - p0[2]);
        let mid = p0[2] + 0.5 * dth;
        let (sn, cs) = mid.sin_cos();
        let (dx, dy) = (pose[0] - p0[0], pose[1] - p0[1]);
        // The chord in the body frame at the mid heading, (1) over the interval: exact on an
        // arc once its length is scaled by (Δθ/2)/sin(Δθ/2).
        let half = 0.5 * dth;
        let arc = if half.abs() > 1e-9 {
            half / half.sin()
        } else {
            1.0
        };
        let v_fwd = arc * (cs * dx + sn * dy) / dt;
        let v_lat = arc * (-sn * dx + cs * dy) / dt;
        let omega = dth / dt;
        let wr = 0.5 * (wheels[0] + w0[0]);
        let wl = 0.5 * (wheels[1] + w0[1]);
        // (1): ϑ = r(φ̇R + φ̇L)/2 + γ̄, ω = r(φ̇R − φ̇L)/(2b) + ω_s.
        let fwd_slip = v_fwd - r * (wr + wl) / 2.0;
        let yaw_slip = omega - r * (wr - wl) / (2.0 * b);
        let tau = self.params.filter_s;
        self.slip = Some(match self.slip {
            None => SlipEstimate {
                fwd: Tracked::start(fwd_slip),
                yaw: Tracked::start(yaw_slip),
                lat: Tracked::start(v_lat),
                speed: v_fwd,
                omega,
            },
            Some(s) => {
                let rt = self.params.rate_filter_s;
                SlipEstimate {
                    fwd: s.fwd.update(fwd_slip, dt, tau, rt),
                    yaw: s.yaw.update(yaw_slip, dt, tau, rt),
                    lat: s.lat.update(v_lat, dt, tau, rt),
                    speed: low_pass(s.speed, v_fwd, dt, tau),
                    omega: low_pass(s.omega, omega, dt, tau),
                }
            }
        });
    }

    /// The slowest reference speed over the horizon from `t`.
    fn slowest_ahead(&self, t: f64) -> f64 {
        let h = self.params.horizon_s;
        (0..=STEPS)
            .map(|i| {
                let v = self.trajectory.sample(t + h * i as f64 / STEPS as f64).v;
                v[0].hypot(v[1])
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// One step at time `t` with the measured pose and wheel speeds, `dt` after the previous
    /// sample, and the law's command `law_v_d`: the planner's wheel-speed command while it is
    /// in command, else None (the law's stands).
    pub fn step(
        &mut self,
        t: f64,
        pose: [f64; 3],
        wheels: [f64; 2],
        dt: f64,
        law_v_d: [f64; 2],
    ) -> Option<[f64; 2]> {
        self.observe(pose, wheels, dt);
        let slip = self.slip?;
        let (r, b) = (self.robot.r, self.robot.b);
        // Hysteresis: it takes over where the reference ahead slows below `on_speed_mps`, and
        // keeps command until it is above `off_speed_mps` over the whole horizon.
        let v_min = self.slowest_ahead(t);
        let slow = if self.plan.is_some() {
            v_min < self.params.off_speed_mps
        } else {
            v_min < self.params.on_speed_mps
        };
        let d = self.trajectory.sample(t).p;
        let dist = (d[0] - pose[0]).hypot(d[1] - pose[1]);
        let to_motion = |v: [f64; 2]| {
            [
                r * (v[0] + v[1]) / 2.0 + slip.fwd.x,
                r * (v[0] - v[1]) / (2.0 * b) + slip.yaw.x,
            ]
        };
        // Once the reference is fast again: back to the law with M on D, or with M farther than
        // `release_radius_m` (the law's approach catches a fast reference up better than a
        // plan that failed to).
        let done = !slow
            && (self.plan.is_none()
                || dist < self.params.exit_radius_m
                || (dist > self.params.release_radius_m && !self.gapped));
        if done || dist > self.params.abort_radius_m {
            self.plan = None;
            self.gapped = false;
            self.last = Some(to_motion(law_v_d));
            return None;
        }
        if self.plan.is_none() && dist > self.params.enter_radius_m {
            self.last = Some(to_motion(law_v_d));
            return None;
        }
        let start_cmd = self.last.unwrap_or([slip.speed, slip.omega]);
        let start = Start {
            t,
            pose,
            fwd: start_cmd[0],
            omega: start_cmd[1],
        };
        let x0 = self.warm_start(&start);
        let x = self.solve(&start, &slip, x0);
        // The command one step ahead (the interval just measured stands for the next).
        let ahead = if dt > 0.0 && dt.is_finite() {
            dt
        } else {
            self.params.horizon_s / STEPS as f64
        };
        let [fwd, omega] = Self::motion_at(&start, &x, ahead, self.params.horizon_s);
        self.plan = Some((t, [start.fwd, start.omega], x));
        self.last = Some([fwd, omega]);
        self.planned += 1;
        // (1) inverted with the slip estimates.
        let sl = self.slip_at(&slip, t, t + ahead);
        let (u, w) = (fwd - sl.fwd, omega - sl.yaw);
        Some([(u + b * w) / r, (u - b * w) / r])
    }

    /// The previous plan shifted to start at `start.t`, or a plan holding the start's motion.
    fn warm_start(&self, start: &Start) -> Params {
        let h = self.params.horizon_s;
        let mut x = Params::zeros();
        match self.plan {
            Some((t0, s0, p)) => {
                let prev = Start {
                    t: t0,
                    pose: start.pose,
                    fwd: s0[0],
                    omega: s0[1],
                };
                for j in 0..SEGMENTS {
                    let tau = (start.t - t0) + h * (j + 1) as f64 / SEGMENTS as f64;
                    let m = Self::motion_at(&prev, &p, tau.min(h), h);
                    x[2 * j] = m[0];
                    x[2 * j + 1] = m[1];
                }
            }
            None => {
                for j in 0..SEGMENTS {
                    x[2 * j] = start.fwd;
                    x[2 * j + 1] = start.omega;
                }
            }
        }
        x
    }

    /// (ϑ, ω) of the plan `x` from `start` at `tau` into the horizon `h`.
    fn motion_at(start: &Start, x: &Params, tau: f64, h: f64) -> [f64; 2] {
        let seg = h / SEGMENTS as f64;
        let f = (tau / seg).clamp(0.0, SEGMENTS as f64);
        let j = (f.floor() as usize).min(SEGMENTS - 1);
        let frac = f - j as f64;
        let knot = |k: usize| -> [f64; 2] {
            if k == 0 {
                [start.fwd, start.omega]
            } else {
                [x[2 * (k - 1)], x[2 * (k - 1) + 1]]
            }
        };
        let (a, b) = (knot(j), knot(j + 1));
        [a[0] + frac * (b[0] - a[0]), a[1] + frac * (b[1] - a[1])]
    }

    /// The residuals of plan `x` (module doc) into `out`; returns the cost ½|r|².
    fn residuals(
        &self,
        start: &Start,
        slip: &SlipEstimate,
        refs: &[[f64; 2]; STEPS],
        x: &Params,
        out: &mut [f64; RESIDUALS],
    ) -> f64 {
        let p = &self.params;
        let (r, b) = (self.robot.r, self.robot.b);
        let c = &self.coeffs;
        let h = p.horizon_s;
        let seg = h / SEGMENTS as f64;
        let dt = seg / SUBSTEPS as f64;
        let (mut px, mut py, mut th) = (start.pose[0], start.pose[1], start.pose[2]);
        let knot = |k: usize| -> [f64; 2] {
            if k == 0 {
                [start.fwd, start.omega]
            } else {
                [x[2 * (k - 1)], x[2 * (k - 1) + 1]]
            }
        };
        let mut i = 0;
        for j in 0..SEGMENTS {
            let (ka, kb) = (knot(j), knot(j + 1));
            // The segment's rates: dϑ/dt, dω/dt.
            let (acc, yaw_acc) = ((kb[0] - ka[0]) / seg, (kb[1] - ka[1]) / seg);
            for s in 0..SUBSTEPS {
                let f_mid = (s as f64 + 0.5) / SUBSTEPS as f64;
                let sl = self.slip_at(slip, start.t, start.t + (j as f64 + f_mid) * seg);
                let eta = sl.lat;
                let fwd = ka[0] + f_mid * (kb[0] - ka[0]);
                let omega = ka[1] + f_mid * (kb[1] - ka[1]);
                // (1) at the mid heading over the substep.
                let (sn, cs) = (th + 0.5 * omega * dt).sin_cos();
                px += dt * (fwd * cs - eta * sn);
                py += dt * (fwd * sn + eta * cs);
                th += omega * dt;
                let k = j * SUBSTEPS + s;
                let (ex, ey) = (refs[k][0] - px, refs[k][1] - py);
                let dist = ex.hypot(ey);
                out[i] = p.weight_error * ex;
                out[i + 1] = p.weight_error * ey;
                out[i + 2] = p.weight_radius * (dist - p.radius_m).max(0.0);
                // (2) with the wheel speeds of (1) inverted: M v̇ + B v + C η̇ + G η̈.
                let (u, w) = (fwd - sl.fwd, omega - sl.yaw);
                let (vr, vl) = ((u + b * w) / r, (u - b * w) / r);
                let (ar, al) = ((acc + b * yaw_acc) / r, (acc - b * yaw_acc) / r);
                let tau_r = c.m11 * ar
                    + c.m12 * al
                    + c.b_coeff * omega * vl
                    + c.c_coeff * omega * eta
                    + c.g_coeff * sl.lat_rate;
                let tau_l = c.m12 * ar + c.m11 * al - c.b_coeff * omega * vr
                    + c.c_coeff * omega * eta
                    - c.g_coeff * sl.lat_rate;
                let (e_r, e_l) = match self.torque_max {
                    Some(m) => ((tau_r.abs() - m).max(0.0), (tau_l.abs() - m).max(0.0)),
                    None => (0.0, 0.0),
                };
                out[i + 3] = p.weight_torque * e_r;
                out[i + 4] = p.weight_torque * e_l;
                out[i + 5] = p.weight_wheel * vr;
                out[i + 6] = p.weight_wheel * vl;
                i += 7;
            }
            out[i] = p.weight_change * (kb[0] - ka[0]);
            out[i + 1] = p.weight_change * b * (kb[1] - ka[1]);
            i += 2;
        }
        let last = refs[STEPS - 1];
        out[i] = p.weight_end * (last[0] - px);
        out[i + 1] = p.weight_end * (last[1] - py);
        0.5 * out.iter().map(|v| v * v).sum::<f64>()
    }

    /// The slip assumed at time `t` of a plan made at `now_t` (module doc): each component goes
    /// on along its measured rate and curvature, which fade with the time constant `predict_s`,
    /// x(τ) = x̂ + ẋ̂·T(1 − e^{−τ/T}) + ½ẍ̂·τ²·e^{−τ/T}; held (x̂) for T = 0.
    fn slip_at(&self, now: &SlipEstimate, now_t: f64, t: f64) -> Slip {
        let tp = self.params.predict_s;
        if tp <= 0.0 {
            return Slip {
                fwd: now.fwd.x,
                yaw: now.yaw.x,
                lat: now.lat.x,
                lat_rate: 0.0,
            };
        }
        let tau = (t - now_t).max(0.0);
        let decay = (-tau / tp).exp();
        let k = tp * (1.0 - decay);
        let q = 0.5 * tau * tau * decay;
        Slip {
            fwd: now.fwd.ahead(k, q),
            yaw: now.yaw.ahead(k, q),
            lat: now.lat.ahead(k, q),
            lat_rate: (now.lat.rate + now.lat.acc * tau) * decay,
        }
    }

    /// D over the horizon from `t`.
    fn references(&self, t: f64) -> [[f64; 2]; STEPS] {
        let h = self.params.horizon_s;
        let mut refs = [[0.0; 2]; STEPS];
        for (k, r) in refs.iter_mut().enumerate() {
            *r = self
                .trajectory
                .sample(t + h * (k + 1) as f64 / STEPS as f64)
                .p;
        }
        refs
    }

    /// Levenberg–Marquardt from `x0`, `iterations` steps.
    fn solve(&self, start: &Start, slip: &SlipEstimate, x0: Params) -> Params {
        let refs = self.references(start.t);
        let mut x = x0;
        let mut r0 = [0.0; RESIDUALS];
        let mut r1 = [0.0; RESIDUALS];
        let mut jac = [[0.0; RESIDUALS]; PARAMS];
        let mut cost = self.residuals(start, slip, &refs, &x, &mut r0);
        let mut lambda = 1e-2;
        for _ in 0..self.params.iterations {
            for (k, col) in jac.iter_mut().enumerate() {
                let step = 1e-6 * (1.0 + x[k].abs());
                let mut xk = x;
                xk[k] += step;
                self.residuals(start, slip, &refs, &xk, &mut r1);
                for (c, (a, b)) in col.iter_mut().zip(r1.iter().zip(r0.iter())) {
                    *c = (a - b) / step;
                }
            }
            let mut jtj = SMatrix::<f64, PARAMS, PARAMS>::zeros();
            let mut jtr = Params::zeros();
            for a in 0..PARAMS {
                jtr[a] = jac[a].iter().zip(r0.iter()).map(|(j, r)| j * r).sum();
                for bb in a..PARAMS {
                    let v: f64 = jac[a].iter().zip(jac[bb].iter()).map(|(p, q)| p * q).sum();
                    jtj[(a, bb)] = v;
                    jtj[(bb, a)] = v;
                }
            }
            let mut improved = false;
            for _ in 0..8 {
                let mut a = jtj;
                for k in 0..PARAMS {
                    a[(k, k)] += lambda * (jtj[(k, k)] + 1e-6);
                }
                let Some(ch) = a.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let dx = ch.solve(&(-jtr));
                let xn = x + dx;
                let cn = self.residuals(start, slip, &refs, &xn, &mut r1);
                if cn.is_finite() && cn < cost {
                    x = xn;
                    cost = cn;
                    r0 = r1;
                    lambda = (lambda / 3.0).max(1e-9);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SPEC §2 slip at time t: (γ̇R, γ̇L, η̇).
    fn slip(t: f64) -> [f64; 3] {
        [1.0 + t.sin(), 1.0 + t.cos(), t.sin()]
    }

    /// Moves `pose` over `dt` with the wheel speeds `w` under the slip `s` by (1), on the exact
    /// arc.
    fn advance(pose: &mut [f64; 3], w: [f64; 2], s: [f64; 3], dt: f64) {
        let p = RobotParams::default();
        let fwd = p.r * (w[0] + w[1]) / 2.0 + (s[0] + s[1]) / 2.0;
        let omega = p.r * (w[0] - w[1]) / (2.0 * p.b) + (s[0] - s[1]) / (2.0 * p.b);
        let mid = pose[2] + 0.5 * omega * dt;
        let chord = if omega != 0.0 {
            2.0 * (0.5 * omega * dt).sin() / omega
        } else {
            dt
        };
        let (sn, cs) = mid.sin_cos();
        pose[0] += chord * (cs * fwd - sn * s[2]);
        pose[1] += chord * (sn * fwd + cs * s[2]);
        pose[2] += omega * dt;
    }

    fn planner(traj: Trajectory) -> CuspPlanner {
        CuspPlanner::new(
            CuspParams {
                enabled: true,
                ..CuspParams::default()
            },
            traj,
            RobotParams::default(),
            Some(20.0),
        )
    }

    /// With constant wheel speeds and slip the estimate is the slip, from the poses alone
    /// (the chord at the mid heading is exact on an arc), and its rates are zero.
    #[test]
    fn the_slip_is_measured_from_the_poses_and_the_wheels() {
        let mut p = planner(Trajectory::heart());
        let (w, s) = ([6.0, 4.0], [0.7, 0.3, -0.4]);
        let mut pose = [1.0, 2.0, 0.3];
        for _ in 0..2000 {
            p.observe(pose, w, 0.004);
            advance(&mut pose, w, s, 0.004);
        }
        let e = p.slip.expect("estimated");
        let b = RobotParams::default().b;
        assert!((e.fwd.x - 0.5).abs() < 1e-9, "{e:?}");
        assert!((e.yaw.x - 0.4 / (2.0 * b)).abs() < 1e-9, "{e:?}");
        assert!((e.lat.x + 0.4).abs() < 1e-9, "{e:?}");
        assert!(e.lat.rate.abs() < 1e-6 && e.lat.acc.abs() < 1e-6);
    }

    /// The oval's reference never slows below 1 m/s: the planner never takes over, whatever M
    /// does.
    #[test]
    fn the_planner_never_takes_over_on_the_oval() {
        let mut p = planner(Trajectory::oval());
        let mut pose = [1.0, 1.0, 0.0];
        for k in 0..2500 {
            let t = k as f64 * 0.004;
            assert_eq!(p.step(t, pose, [5.0, 5.0], 0.004, [5.0, 5.0]), None);
            advance(&mut pose, [5.0, 5.0], slip(t), 0.004);
        }
        assert_eq!(p.planned(), 0);
    }

    /// On a kinematic robot (the wheels at v_d at once) under the full slip of SPEC §2, started
    /// on D 1.5 s before the heart's cusp at 20 s, the planner takes over, keeps M within the
    /// aim of 0.3 m of D through the cusp, where the reference is slower than the slip, and
    /// hands back once the reference is fast again and M is on D.
    #[test]
    fn the_planner_keeps_m_near_d_through_a_heart_cusp_and_hands_back() {
        let traj = Trajectory::heart();
        let rp = RobotParams::default();
        let t0 = 18.5;
        let d0 = traj.sample(t0);
        let s0 = slip(t0);
        let speed = d0.v[0].hypot(d0.v[1]);
        // The heading whose body velocity (ϑ, η̇) is Ḋ.
        let fwd = (speed * speed - s0[2] * s0[2]).sqrt();
        let theta = d0.v[1].atan2(d0.v[0]) - s0[2].atan2(fwd);
        let mut pose = [d0.p[0], d0.p[1], theta];
        let w0 = (fwd - (s0[0] + s0[1]) / 2.0) / rp.r;
        let mut w = [w0, w0];
        let mut p = planner(traj.clone());
        let (dt, sub) = (0.004, 4);
        let (mut worst, mut active_at_cusp, mut handed_back) = (0.0f64, false, None);
        for k in 0..1500 {
            let t = t0 + k as f64 * dt;
            if let Some(v) = p.step(t, pose, w, dt, w) {
                assert!(v.iter().all(|x| x.is_finite()));
                w = v;
            } else if p.planned() > 0 && handed_back.is_none() {
                handed_back = Some(t);
            }
            if (t - 20.0).abs() < 0.5 * dt {
                active_at_cusp = p.active();
            }
            for j in 0..sub {
                advance(
                    &mut pose,
                    w,
                    slip(t + j as f64 * dt / sub as f64),
                    dt / sub as f64,
                );
            }
            if handed_back.is_none() {
                let d = traj.sample(t + dt).p;
                worst = worst.max((d[0] - pose[0]).hypot(d[1] - pose[1]));
            }
        }
        assert!(active_at_cusp, "the planner is in command at the cusp");
        assert!(worst <= 0.3, "max |D − M| while planning {worst:.3} m");
        let back = handed_back.expect("handed back");
        assert!((21.0..24.0).contains(&back), "handed back at {back}");
    }

    /// Once the reference is fast, a plan farther than `release_radius_m` from D hands back,
    /// unless a gap came while it was in force: then it keeps command (up to `abort_radius_m`),
    /// since the law would be handed a robot that a stall threw off (measured with `faults
    /// --emulate` on the heart at 20 N·m: 61 of the long stalls' 80 runs pass, 49 without).
    #[test]
    fn after_a_gap_the_plan_keeps_command_beyond_the_release_radius() {
        let traj = Trajectory::heart();
        let run = |gap: bool| {
            let mut p = planner(traj.clone());
            let d = traj.sample(19.0).p;
            let pose = [d[0], d[1], 0.0];
            p.step(19.0, pose, [1.0, 1.0], 0.004, [1.0, 1.0]);
            assert!(p
                .step(19.004, pose, [1.0, 1.0], 0.004, [1.0, 1.0])
                .is_some());
            if gap {
                p.resume();
                p.step(19.5, pose, [1.0, 1.0], 0.004, [1.0, 1.0]);
            }
            // 23 s: the reference fast over the whole horizon, M 0.8 m from D.
            let r = traj.sample(23.0);
            let off = [r.p[0] + 0.8, r.p[1], 0.0];
            p.step(23.0, off, [1.0, 1.0], 0.004, [1.0, 1.0]).is_some()
        };
        assert!(!run(false), "without a gap the plan hands back");
        assert!(run(true), "after a gap the plan keeps command");
    }

    /// A gap keeps the plan in force and the slip estimate, and restarts the differences: the
    /// next step plans again (from M's motion as last measured).
    #[test]
    fn resume_keeps_the_plan_and_restarts_the_differences() {
        let mut p = planner(Trajectory::heart());
        let d = Trajectory::heart().sample(19.0).p;
        let pose = [d[0], d[1], 0.0];
        p.step(19.0, pose, [1.0, 1.0], 0.004, [1.0, 1.0]);
        assert!(p
            .step(19.004, pose, [1.0, 1.0], 0.004, [1.0, 1.0])
            .is_some());
        p.resume();
        assert!(p.active() && p.prev.is_none() && p.last.is_none() && p.slip.is_some());
        assert!(p
            .step(19.008, pose, [1.0, 1.0], 0.004, [1.0, 1.0])
            .is_some());
    }
}
