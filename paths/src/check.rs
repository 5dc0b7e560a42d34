//! Feasibility of a path (SPEC §8): can M follow it exactly, and at what torque?
//!
//! Theory of operation. The lateral slip moves M sideways at η̇ whatever the wheels do (SPEC §2),
//! so exact tracking needs |ẋ_D| ≥ |η̇| at all times; with margin a path is *slip-feasible* when
//! min_t |ẋ_D| ≥ 1.05 · max_t |η̇|. Driving forward, exact tracking fixes the body-frame velocity
//! (ϑ, η̇) = Rᵀ(θ) ẋ_D, so ϑ = √(max(0, |ẋ_D|² − η̇²)) and θ = atan2(ẋ_D) − atan2(η̇, ϑ)
//! (unwrapped continuously in time), ω = θ̇. Kinematics (1) with the slip subtracted gives the
//! wheel speeds, r(φ̇R + φ̇L)/2 = ϑ − (γ̇R + γ̇L)/2 and r(φ̇R − φ̇L)/(2b) = ω − (γ̇R − γ̇L)/(2b);
//! dynamics (2) at the nominal parameters then gives the torque
//! τ = M v̇ + B v + Q γ̈ + C η̇ + G η̈ + τ_d. θ̇ and v̇ are central differences on the `dt` grid
//! (one-sided at the two ends); the first and last 50 ms are left out of the torque peaks (the
//! one-sided ends, and a run's start-up). Where |ẋ_D| < |η̇| exact tracking is impossible: ϑ = 0
//! is used there and the report says from when.
//!
//! A path is *feasible at a torque limit L* when it is slip-feasible and max_t |τᵢ(t)| ≤ L/2 for
//! both wheels (half the limit is left for start-up and for correcting errors); without a limit
//! the speed rule alone decides ([`PathReport::feasible_at`]).

use std::f64::consts::TAU;

use crate::Path;

/// The coefficients of (2) at the nominal parameters (SPEC §1). B, C are per unit yaw rate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Dynamics {
    /// M₁₁, kg·m².
    pub m11: f64,
    /// M₁₂, kg·m².
    pub m12: f64,
    /// mG r²/(2b): B = b_coeff·ω·[[0, 1], [−1, 0]], kg·m².
    pub b_coeff: f64,
    /// Q₁, kg·m.
    pub q1: f64,
    /// Q₂, kg·m.
    pub q2: f64,
    /// mG r/2: C = c_coeff·ω·(1, 1), kg·m.
    pub c_coeff: f64,
    /// mG a r/(2b): G = g_coeff·(1, −1), kg·m.
    pub g_coeff: f64,
    /// Wheel radius r, m.
    pub r: f64,
    /// Half the track b, m.
    pub b: f64,
}

/// The robot's parameters, SI (SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Robot {
    /// Platform mass mG, kg.
    pub m_g: f64,
    /// Wheel mass mw, kg.
    pub m_w: f64,
    /// Platform yaw inertia IG, kg·m².
    pub i_g: f64,
    /// Wheel spin inertia Iw, kg·m².
    pub i_w: f64,
    /// Wheel diametral inertia ID, kg·m².
    pub i_d: f64,
    /// M to the centre of mass, a, m.
    pub a: f64,
    /// Half the track, b, m.
    pub b: f64,
    /// Wheel radius r, m.
    pub r: f64,
}

impl Robot {
    /// SPEC §1's nominal parameters.
    pub const NOMINAL: Robot = Robot {
        m_g: 10.0,
        m_w: 2.0,
        i_g: 4.0,
        i_w: 0.1,
        i_d: 0.05,
        a: 0.2,
        b: 0.3,
        r: 0.15,
    };
}

impl Dynamics {
    /// The coefficients of (2) for `robot` (SPEC §1, with m₁₁'s a² of correction §7.1). The
    /// one evaluation of SPEC §1 in the workspace: `msgs::robot::DynamicsCoeffs` is this type.
    pub fn of(robot: &Robot) -> Dynamics {
        let Robot {
            m_g,
            m_w,
            i_g,
            i_w,
            i_d,
            a,
            b,
            r,
        } = *robot;
        let r2 = r * r;
        let b2 = b * b;
        let a2 = a * a;
        let rot = i_g + 2.0 * i_d;
        Dynamics {
            // m11 = mG(r²/4 + a²r²/(4b²)) + r²/(4b²)(IG + 2ID) + 2 mw r² + Iw   (§7.1)
            m11: m_g * (r2 / 4.0 + a2 * r2 / (4.0 * b2))
                + r2 / (4.0 * b2) * rot
                + 2.0 * m_w * r2
                + i_w,
            // m12 = mG(r²/4 − a²r²/(4b²)) − r²/(4b²)(IG + 2ID)
            m12: m_g * (r2 / 4.0 - a2 * r2 / (4.0 * b2)) - r2 / (4.0 * b2) * rot,
            b_coeff: m_g * r2 / (2.0 * b),
            q1: m_g * r / 4.0 * (1.0 + a2 / b2) + r / (4.0 * b) * rot,
            q2: m_g * r / 4.0 * (1.0 - a2 / b2) - r / (4.0 * b) * rot,
            c_coeff: m_g * r / 2.0,
            g_coeff: m_g * a * r / (2.0 * b),
            r,
            b,
        }
    }
}

/// The slip at one instant (SPEC §1–§2), wheel order (R, L).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Slip {
    /// Longitudinal slip velocities (γ̇R, γ̇L), m/s.
    pub gamma_dot: [f64; 2],
    /// Their rates (γ̈R, γ̈L), m/s².
    pub gamma_ddot: [f64; 2],
    /// Lateral slip velocity η̇, m/s.
    pub eta_dot: f64,
    /// Its rate η̈, m/s².
    pub eta_ddot: f64,
}

impl Slip {
    /// No slip.
    pub const NONE: Slip = Slip {
        gamma_dot: [0.0; 2],
        gamma_ddot: [0.0; 2],
        eta_dot: 0.0,
        eta_ddot: 0.0,
    };

    /// SPEC §2's slip times `scale`: (γ̇R, γ̇L, η̇) = (1 + sin t, 1 + cos t, sin t) m/s.
    pub fn paper(t: f64, scale: f64) -> Slip {
        let (s, c) = t.sin_cos();
        Slip {
            gamma_dot: [scale * (1.0 + s), scale * (1.0 + c)],
            gamma_ddot: [scale * c, -scale * s],
            eta_dot: scale * s,
            eta_ddot: scale * c,
        }
    }
}

/// SPEC §2's input disturbance times `scale`: τ_d = (1 + sin 0.2t, 1 + cos 0.2t) N·m.
pub fn paper_disturbance(t: f64, scale: f64) -> [f64; 2] {
    let (s, c) = (0.2 * t).sin_cos();
    [scale * (1.0 + s), scale * (1.0 + c)]
}

/// The exact-tracking torque at one instant.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TorqueSample {
    /// s.
    pub t_s: f64,
    /// (τR, τL), N·m.
    pub tau_nm: [f64; 2],
}

/// Both figures of SPEC §8 for one path over one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PathReport {
    /// The run length checked, s (a whole number of `dt_s` steps).
    pub duration_s: f64,
    /// The grid step, s.
    pub dt_s: f64,
    /// Path length over the run, m (trapezoidal ∫|ẋ_D| dt).
    pub length_m: f64,
    /// min_t |ẋ_D|, m/s.
    pub speed_min_mps: f64,
    /// The first instant of the minimum, s.
    pub speed_min_t_s: f64,
    /// max_t |ẋ_D|, m/s.
    pub speed_max_mps: f64,
    /// max_t |ẋ_D × ẍ_D|/|ẋ_D|³ where |ẋ_D| ≥ 1 mm/s, 1/m.
    pub curvature_max_per_m: f64,
    /// max_t |η̇|, m/s.
    pub eta_dot_max_mps: f64,
    /// speed_min / max |η̇| (∞ without lateral slip).
    pub slip_margin: f64,
    /// speed_min ≥ 1.05 · max |η̇|.
    pub slip_feasible: bool,
    /// The first instant where |ẋ_D| < |η̇| (exact tracking impossible; ϑ = 0 used), s.
    pub slip_infeasible_from_s: Option<f64>,
    /// Total time with |ẋ_D| < |η̇|, s.
    pub slip_infeasible_s: f64,
    /// max |τᵢ| per wheel (R, L) outside the first and last 50 ms, N·m.
    pub torque_peak_nm: [f64; 2],
    /// When each wheel's peak occurs, s.
    pub torque_peak_wheel_t_s: [f64; 2],
    /// When the larger of the two peaks occurs, s.
    pub torque_peak_t_s: f64,
    /// τ(t) every max(1, round(10 ms/dt)) steps (more for runs that would give more than
    /// [`MAX_SERIES`] entries), the whole run.
    pub torque: Vec<TorqueSample>,
}

/// A verdict and its one-line reason.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Verdict {
    /// Whether the path is feasible.
    pub feasible: bool,
    /// Why, naming the figure that decides.
    pub reason: String,
}

/// Ignored at each end of the run for the torque peaks, s.
const EDGE_S: f64 = 0.05;
/// SPEC §8's speed margin.
const SLIP_MARGIN: f64 = 1.05;

impl PathReport {
    /// SPEC §8's rule: feasible at L ⇔ slip-feasible and max_t |τᵢ| ≤ L/2 for both wheels;
    /// without a limit, the speed rule alone.
    pub fn feasible_at(&self, limit_nm: Option<f64>) -> Verdict {
        let no = |reason: String| Verdict {
            feasible: false,
            reason,
        };
        if !self.slip_feasible {
            let mut reason = format!(
                "speed {:.2} m/s at t = {:.2} s is below {SLIP_MARGIN} × max |η̇| = {:.2} m/s",
                self.speed_min_mps,
                self.speed_min_t_s,
                SLIP_MARGIN * self.eta_dot_max_mps
            );
            if let Some(t) = self.slip_infeasible_from_s {
                reason += &format!(
                    "; |ẋ_D| < |η̇| from t = {t:.2} s ({:.2} s in all): no exact tracking there",
                    self.slip_infeasible_s
                );
            }
            return no(reason);
        }
        let speed = format!(
            "speed ≥ {SLIP_MARGIN} × max |η̇| (min {:.2} m/s, max |η̇| {:.2} m/s)",
            self.speed_min_mps, self.eta_dot_max_mps
        );
        let Some(limit) = limit_nm else {
            return Verdict {
                feasible: true,
                reason: format!("{speed}; no torque limit given"),
            };
        };
        if limit.is_nan() || limit <= 0.0 {
            return no(format!("torque limit {limit} N·m is not a positive number"));
        }
        let half = 0.5 * limit;
        for (i, wheel) in ["R", "L"].iter().enumerate() {
            let peak = self.torque_peak_nm[i];
            if peak.is_nan() || peak > half {
                return no(format!(
                    "|τ_{wheel}| peaks at {peak:.2} N·m at t = {:.2} s, above L/2 = {half:.2} N·m",
                    self.torque_peak_wheel_t_s[i]
                ));
            }
        }
        Verdict {
            feasible: true,
            reason: format!(
                "{speed}; peak |τ| {:.2} N·m at t = {:.2} s ≤ L/2 = {half:.2} N·m",
                self.torque_peak_nm[0].max(self.torque_peak_nm[1]),
                self.torque_peak_t_s
            ),
        }
    }
}

/// x − 2π·round(x/2π): the angle in [−π, π].
fn wrap(x: f64) -> f64 {
    x - TAU * (x / TAU).round()
}

/// The derivative at a grid point from its neighbours `dt` apart: central where both exist,
/// one-sided at an end, 0 for a lone point.
fn difference(prev: Option<f64>, cur: f64, next: Option<f64>, dt: f64) -> f64 {
    match (prev, next) {
        (Some(a), Some(b)) => (b - a) / (2.0 * dt),
        (None, Some(b)) => (b - cur) / dt,
        (Some(a), None) => (cur - a) / dt,
        (None, None) => 0.0,
    }
}

/// The most grid points [`check`] takes (2·10⁶: 33 min at 1 ms); a longer run is cut there and
/// `duration_s` in the report says so.
pub const MAX_STEPS: usize = 2_000_000;
/// The most entries of the torque series.
pub const MAX_SERIES: usize = 100_000;

/// SPEC §8's figures for `path` over [0, `duration_s`] on a grid of `dt_s` (normally the plant
/// tick), with the slip and disturbance of the run as functions of t (each is called twice per
/// grid point). A `dt_s` that is not a positive finite number is taken as 1 ms, a `duration_s`
/// that is negative or not finite as 0; at most [`MAX_STEPS`] points. Memory: 16 bytes per
/// point, plus the decimated torque series.
pub fn check(
    path: &Path,
    duration_s: f64,
    dt_s: f64,
    dynamics: &Dynamics,
    slip: &dyn Fn(f64) -> Slip,
    disturbance: &dyn Fn(f64) -> [f64; 2],
) -> PathReport {
    let dt = if dt_s > 0.0 && dt_s.is_finite() {
        dt_s
    } else {
        1e-3
    };
    let duration = if duration_s >= 0.0 && duration_s.is_finite() {
        duration_s
    } else {
        0.0
    };
    let n = ((duration / dt + 1e-9) as usize).min(MAX_STEPS - 1) + 1;
    let time = |k: usize| k as f64 * dt;
    let f = path_figures(path, n, dt, slip);
    let Torques {
        peak,
        peak_t,
        torque,
    } = torques(&f, n, dt, dynamics, slip, disturbance);
    let t_end = time(n - 1);
    PathReport {
        duration_s: t_end,
        dt_s: dt,
        length_m: f.length,
        speed_min_mps: f.speed_min,
        speed_min_t_s: f.speed_min_t,
        speed_max_mps: f.speed_max,
        curvature_max_per_m: f.curvature,
        eta_dot_max_mps: f.eta_max,
        slip_margin: if f.eta_max > 0.0 {
            f.speed_min / f.eta_max
        } else {
            f64::INFINITY
        },
        slip_feasible: f.speed_min >= SLIP_MARGIN * f.eta_max,
        slip_infeasible_from_s: f.infeasible_from,
        slip_infeasible_s: f.infeasible_steps as f64 * dt,
        torque_peak_nm: peak,
        torque_peak_wheel_t_s: peak_t,
        torque_peak_t_s: if peak[1] > peak[0] {
            peak_t[1]
        } else {
            peak_t[0]
        },
        torque,
    }
}

/// Pass 1 of [`check`]: the path's figures, the forward speed ϑ and the unwrapped heading θ at
/// every grid point.
struct PathFigures {
    /// θ, unwrapped continuously in time, rad.
    theta: Vec<f64>,
    /// ϑ = √(max(0, |ẋ_D|² − η̇²)), m/s.
    forward: Vec<f64>,
    /// The first instant with |ẋ_D| < |η̇|, s.
    infeasible_from: Option<f64>,
    /// Grid points with |ẋ_D| < |η̇|.
    infeasible_steps: usize,
    /// min_t |ẋ_D|, m/s.
    speed_min: f64,
    /// The first instant of the minimum, s.
    speed_min_t: f64,
    /// max_t |ẋ_D|, m/s.
    speed_max: f64,
    /// Trapezoidal ∫|ẋ_D| dt, m.
    length: f64,
    /// max curvature where |ẋ_D| ≥ 1 mm/s, 1/m.
    curvature: f64,
    /// max_t |η̇|, m/s.
    eta_max: f64,
}

/// Pass 1 over the `n` grid points `dt` apart.
fn path_figures(path: &Path, n: usize, dt: f64, slip: &dyn Fn(f64) -> Slip) -> PathFigures {
    let time = |k: usize| k as f64 * dt;
    let mut theta: Vec<f64> = Vec::with_capacity(n);
    let mut forward = Vec::with_capacity(n);
    let (mut infeasible_from, mut infeasible_steps) = (None, 0usize);
    let (mut speed_min, mut speed_min_t, mut speed_max) = (f64::INFINITY, 0.0, 0.0f64);
    let (mut length, mut curvature, mut eta_max) = (0.0, 0.0f64, 0.0f64);
    let mut prev_speed = None;
    for k in 0..n {
        let t = time(k);
        let s = path.sample(t);
        let eta = slip(t).eta_dot;
        let speed2 = s.v[0] * s.v[0] + s.v[1] * s.v[1];
        let sp = s.v[0].hypot(s.v[1]);
        if sp < speed_min {
            (speed_min, speed_min_t) = (sp, t);
        }
        speed_max = speed_max.max(sp);
        if let Some(prev) = prev_speed {
            length += 0.5 * (sp + prev) * dt;
        }
        prev_speed = Some(sp);
        if sp >= 1e-3 {
            curvature = curvature.max((s.v[0] * s.a[1] - s.v[1] * s.a[0]).abs() / (sp * sp * sp));
        }
        eta_max = eta_max.max(eta.abs());
        if speed2 < eta * eta {
            infeasible_from.get_or_insert(t);
            infeasible_steps += 1;
        }
        let vartheta = (speed2 - eta * eta).max(0.0).sqrt();
        let raw = s.v[1].atan2(s.v[0]) - eta.atan2(vartheta);
        let th = match theta.last() {
            None => wrap(raw),
            Some(&prev) => prev + wrap(raw - prev),
        };
        theta.push(th);
        forward.push(vartheta);
    }
    PathFigures {
        theta,
        forward,
        infeasible_from,
        infeasible_steps,
        speed_min,
        speed_min_t,
        speed_max,
        length,
        curvature,
        eta_max,
    }
}

/// Pass 2 of [`check`]: the torque peaks per wheel, when they occur, and the decimated series.
struct Torques {
    /// max |τᵢ| per wheel (R, L) outside the first and last [`EDGE_S`], N·m.
    peak: [f64; 2],
    /// When each wheel's peak occurs, s.
    peak_t: [f64; 2],
    /// τ(t), decimated.
    torque: Vec<TorqueSample>,
}

/// Pass 2 over the `n` grid points `dt` apart: ω = θ̇, the wheel speeds of (1), v̇, and the
/// torque of (2).
fn torques(
    f: &PathFigures,
    n: usize,
    dt: f64,
    d: &Dynamics,
    slip: &dyn Fn(f64) -> Slip,
    disturbance: &dyn Fn(f64) -> [f64; 2],
) -> Torques {
    let time = |k: usize| k as f64 * dt;
    let (theta, forward) = (&f.theta, &f.forward);
    let omega = |k: usize| {
        let at = |j: Option<usize>| j.and_then(|j| theta.get(j)).copied();
        difference(at(k.checked_sub(1)), theta[k], at(Some(k + 1)), dt)
    };
    // (1) with the slip subtracted: r(φ̇R + φ̇L)/2 = ϑ − γ̄, r(φ̇R − φ̇L)/(2b) = ω − (γ̇R − γ̇L)/(2b).
    let wheels = |k: usize, sl: &Slip| {
        let lin = forward[k] - 0.5 * (sl.gamma_dot[0] + sl.gamma_dot[1]);
        let ang = d.b * (omega(k) - (sl.gamma_dot[0] - sl.gamma_dot[1]) / (2.0 * d.b));
        [(lin + ang) / d.r, (lin - ang) / d.r]
    };
    let t_end = time(n - 1);
    let inside = |t: f64| t >= EDGE_S - 1e-9 && t <= t_end - EDGE_S + 1e-9;
    let whole_run = !(0..n).any(|k| inside(time(k)));
    let decimate = ((0.01 / dt).round() as usize)
        .max(n.div_ceil(MAX_SERIES))
        .max(1);
    let mut peak = [0.0f64; 2];
    let mut peak_t = [0.0f64; 2];
    let mut torque = Vec::with_capacity(n / decimate + 1);
    let mut cur_slip = slip(0.0);
    let mut cur = wheels(0, &cur_slip);
    let mut prev: Option<[f64; 2]> = None;
    for k in 0..n {
        let next = (k + 1 < n).then(|| {
            let sl = slip(time(k + 1));
            (sl, wheels(k + 1, &sl))
        });
        let acc = [0, 1].map(|i| difference(prev.map(|p| p[i]), cur[i], next.map(|x| x.1[i]), dt));
        let tau = torque_of(d, acc, omega(k), cur, &cur_slip, disturbance(time(k)));
        if whole_run || inside(time(k)) {
            for i in 0..2 {
                // A NaN torque becomes the peak and stays (the verdict then fails).
                if !peak[i].is_nan() && (tau[i].is_nan() || tau[i].abs() > peak[i]) {
                    peak[i] = tau[i].abs();
                    peak_t[i] = time(k);
                }
            }
        }
        if k % decimate == 0 {
            torque.push(TorqueSample {
                t_s: time(k),
                tau_nm: tau,
            });
        }
        prev = Some(cur);
        if let Some((sl, v)) = next {
            (cur_slip, cur) = (sl, v);
        }
    }
    Torques {
        peak,
        peak_t,
        torque,
    }
}

/// (2): τ = M v̇ + B v + Q γ̈ + C η̇ + G η̈ + τ_d, with B v = b_coeff·ω·(φ̇L, −φ̇R), for the
/// wheel accelerations `acc`, yaw rate `w`, wheel speeds `v`, slip `sl` and disturbance `td`.
fn torque_of(
    d: &Dynamics,
    acc: [f64; 2],
    w: f64,
    v: [f64; 2],
    sl: &Slip,
    td: [f64; 2],
) -> [f64; 2] {
    [
        d.m11 * acc[0]
            + d.m12 * acc[1]
            + d.b_coeff * w * v[1]
            + d.q1 * sl.gamma_ddot[0]
            + d.q2 * sl.gamma_ddot[1]
            + d.c_coeff * w * sl.eta_dot
            + d.g_coeff * sl.eta_ddot
            + td[0],
        d.m12 * acc[0] + d.m11 * acc[1] - d.b_coeff * w * v[0]
            + d.q2 * sl.gamma_ddot[0]
            + d.q1 * sl.gamma_ddot[1]
            + d.c_coeff * w * sl.eta_dot
            - d.g_coeff * sl.eta_ddot
            + td[1],
    ]
}

#[cfg(test)]
mod tests;
