//! `outer_loop`: reference trajectories and the kinematic (position) controllers, pure.
//!
//! Theory of operation (SPEC §4). The error of M to a desired point, in the robot frame,
//! `e_p = T (x_D − x, y_D − y)` (21), obeys `ė_p = T ẋ_D + h v + d_p` (22) where v = (φ̇R, φ̇L)
//! is the wheel-speed command (sent to the inner loop as v_d) and d_p lumps the slip. The laws
//! need h⁻¹, and `det h = −r² e_p1/(2b)` vanishes on track, so the paper's (28) is replaced
//! (correction §7.3) by one of two modes:
//!
//! - `lookahead`: regulate the point P at l ahead of M, `e_P = e_p − (l, 0)`, with h still
//!   evaluated at M's error (e_p1 → l, invertible), and the desired point advanced by l along
//!   the reference direction, `D' = D + l·ẋ_D / max(|ẋ_D|, v0)`, so that M (not P) tracks D.
//! - `switch`: regulate M itself, with e_p1 replaced by sign(e_p1)·γ inside h when |e_p1| < γ.
//! - `crab` (beyond the paper, SPEC §4): `lookahead` with the advance rotated by the crab angle
//!   estimated from the poses ([`crab`]), `D' = D + l·R(−α̂)·ẋ_D / max(|ẋ_D|, v0)`, so that M
//!   itself tracks D under lateral slip instead of sitting 2l·sin(α/2) off it.
//!
//! With a torque limit the position loop asks for no wheel speed the torque cannot reach: v_d
//! is scaled down where holding it would need more than `hold_share` of the limit for the
//! torque B v + C η̇ of (2) alone ([`governor`]), then changes by at most
//! `accel_share · τ_max / λ_max(M)` per second ([`RateLimit`]); far off track the DOB law's
//! C2·e_P term takes e_P clipped to `approach_error_m`.
//!
//! [`DobPosition`] is (24)–(27) with the sign of (26) corrected (§7.2) and the observer
//! discretised as SPEC §3 says (`msgs::observer`); [`SmcPosition`] is the SPEC §5 baseline. Each
//! `step` takes the time, the measured pose and the interval Δt actually elapsed since the
//! previous step (SPEC §4 "Time", from the tick numbers) and returns v_d. [`gate`] holds the
//! rules that decide when the loop steps, holds (cascade anti-windup) or restarts. No clock, no
//! I/O, no allocation.

pub mod crab;
pub mod cusp;
pub mod disturbance;
pub mod gate;
pub mod governor;
pub mod law;
pub mod pid;
pub mod plan;
pub mod slip;

pub use law::PositionLaw;
pub mod trajectory;

use crab::{CrabAngle, CrabEstimator, Direction};
pub use governor::HoldGovernor;
use msgs::config::{Config, ControllerKind, OuterMode, Switching};
use msgs::observer::DisturbanceObserver;
use msgs::robot::DynamicsCoeffs;
use nalgebra::{Matrix2, Vector2};

pub use trajectory::{RefSample, Trajectory};

/// What the position loop measures at one sample: the pose and the wheel speeds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// (x, y, θ) of M, m, m, rad.
    pub pose: [f64; 3],
    /// (φ̇R, φ̇L), rad/s: the speeds the wheels actually achieved (fed to the observer).
    pub wheel_speed: [f64; 2],
}

/// Output of one position-loop step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PositionOutput {
    /// Wheel-speed reference v_d = (φ̇R, φ̇L) for the inner loop, rad/s.
    pub v_d: [f64; 2],
    /// The desired point D(t) of the scenario, m (what M must track; the metrics use it).
    pub desired: [f64; 2],
    /// The point the law regulates towards: D' (lookahead, crab) or D (switch), m.
    pub target: [f64; 2],
    /// The regulated error in the robot frame: e_P (lookahead) or e_p (switch), m.
    pub e_p: [f64; 2],
    /// Disturbance estimate d̂_p, m/s (zero for SMC).
    pub d_hat: [f64; 2],
}

/// Geometry and mode shared by both position laws.
#[derive(Debug, Clone)]
pub struct OuterGeometry {
    /// Reference trajectory.
    pub trajectory: Trajectory,
    /// Singularity treatment.
    pub mode: OuterMode,
    /// Look-ahead l, m.
    pub lookahead_m: f64,
    /// v0 of the reference advance, m/s.
    pub v0: f64,
    /// γ of the switch mode, m.
    pub gamma: f64,
    /// Smallest |e_p1| used inside h in lookahead mode, m. In lookahead e_p1 → l, so the guard
    /// is inactive unless P runs more than l − floor ahead of D' during a transient.
    pub h_floor: f64,
    /// Wheel radius r, m.
    pub r: f64,
    /// Half track b, m.
    pub b: f64,
    /// The crab estimate's parameters (mode `crab`).
    pub crab: msgs::config::CrabParams,
}

/// What both laws need at one instant.
#[derive(Debug, Clone, Copy)]
struct Frame {
    desired: [f64; 2],
    target: [f64; 2],
    /// e_P (lookahead) or e_p (switch), robot frame.
    e: Vector2<f64>,
    /// h of (22), with the mode's treatment of e_p1.
    h: Matrix2<f64>,
    /// T ẋ_target, robot frame.
    t_xdot: Vector2<f64>,
}

impl OuterGeometry {
    /// From a configuration.
    pub fn from_config(cfg: &Config) -> Self {
        OuterGeometry {
            trajectory: Trajectory::of(cfg),
            mode: cfg.controller.outer_mode,
            lookahead_m: cfg.controller.lookahead_m,
            v0: cfg.controller.advance_min_speed_mps,
            gamma: cfg.controller.switch_gamma_m,
            h_floor: cfg.controller.h_floor_m,
            r: cfg.robot.r,
            b: cfg.robot.b,
            crab: cfg.controller.crab,
        }
    }

    /// Mode `crab`: updates the drive direction and the estimator with the pose, given the
    /// reference sample `r` of this instant; returns α̂, the direction s and whether it just
    /// changed. Other modes: (0, +1, false).
    fn crab_angle(
        &self,
        est: &mut CrabEstimator,
        dir: &mut Direction,
        r: &RefSample,
        pose: [f64; 3],
        dt: f64,
    ) -> (CrabAngle, f64, bool) {
        match self.mode {
            OuterMode::Crab => {
                let v = r.v;
                let (s, flipped) = dir.update(v, pose[2], self.v0);
                let never = self.crab.flip_angle_rad >= std::f64::consts::PI;
                // Reverse only while tracking: M within l of D and the reference at full speed.
                let dist = (r.p[0] - pose[0]).hypot(r.p[1] - pose[1]);
                let far = dist > self.lookahead_m;
                let (w, w_dot) = est.fade(est.track_error(), self.lookahead_m, dt);
                let faded = |a: CrabAngle| CrabAngle {
                    alpha: w * a.alpha,
                    rate: w * a.rate + w_dot * a.alpha,
                };
                if flipped || never || far || v[0].hypot(v[1]) < self.crab.full_speed_mps {
                    return (faded(est.update_in(pose, dt, s)), s, flipped);
                }
                let (a, reversed) = est.update_reversing(pose, dt, s);
                if reversed {
                    dir.reverse();
                }
                (faded(a), dir.sign(), reversed)
            }
            // Named, not `_`: a new mode must say here whether it crabs.
            OuterMode::Lookahead | OuterMode::Switch => (CrabAngle::default(), 1.0, false),
        }
    }

    /// The advanced desired point `D' = D + l·ẋ_D / max(|ẋ_D|, v0)` and its exact time
    /// derivative (SPEC §4, lookahead).
    pub fn advanced_target(&self, s: &RefSample) -> ([f64; 2], [f64; 2]) {
        let l = self.lookahead_m;
        let v = Vector2::from(s.v);
        let a = Vector2::from(s.a);
        let speed = v.norm();
        let (offset, offset_dot) = if speed > self.v0 {
            // u = ẋ/|ẋ|, u̇ = (ẍ − u (u·ẍ)) / |ẋ|
            let u = v / speed;
            (u * l, (a - u * u.dot(&a)) * (l / speed))
        } else {
            (v * (l / self.v0), a * (l / self.v0))
        };
        (
            (Vector2::from(s.p) + offset).into(),
            (v + offset_dot).into(),
        )
    }

    /// h of (22) for the robot-frame error (e1, e2).
    fn h(&self, e1: f64, e2: f64) -> Matrix2<f64> {
        let (r, b) = (self.r, self.b);
        Matrix2::new(
            (e2 / b - 1.0) * r / 2.0,
            -(e2 / b + 1.0) * r / 2.0,
            -e1 * r / (2.0 * b),
            e1 * r / (2.0 * b),
        )
    }

    /// The crab mode's advance: D' = D + l·R(−α̂)·u and its exact derivative, including the
    /// rotation's rate α̂̇ (d/dt R(−α̂) = −α̂̇ J R(−α̂), J the 90° rotation).
    pub fn crab_target(&self, s: &RefSample, a: CrabAngle) -> ([f64; 2], [f64; 2]) {
        let (d, d_dot) = self.advanced_target(s);
        // Near a stop of the reference the rotation fades out with the speed, linearly from
        // `controller.crab.full_speed_mps` down to v0, as the advance itself does below v0:
        // there M's velocity is the slip's, not the path's.
        let v = Vector2::from(s.v);
        let speed = v.norm();
        let v0 = self.v0;
        let full = self.crab.full_speed_mps.max(v0 * (1.0 + 1e-9));
        let (w, w_dot) = if speed >= full {
            (1.0, 0.0)
        } else if speed <= v0 {
            (0.0, 0.0)
        } else {
            let span = full - v0;
            (
                (speed - v0) / span,
                v.dot(&Vector2::from(s.a)) / (speed * span),
            )
        };
        let a = CrabAngle {
            alpha: a.alpha * w,
            rate: a.rate * w + a.alpha * w_dot,
        };
        let off = Vector2::new(d[0] - s.p[0], d[1] - s.p[1]);
        let off_dot = Vector2::new(d_dot[0] - s.v[0], d_dot[1] - s.v[1]);
        let (sn, cs) = (-a.alpha).sin_cos();
        let rot = Matrix2::new(cs, -sn, sn, cs);
        let j = Matrix2::new(0.0, -1.0, 1.0, 0.0);
        let off_r = rot * off;
        let off_r_dot = rot * off_dot - j * off_r * a.rate;
        (
            [s.p[0] + off_r[0], s.p[1] + off_r[1]],
            [s.v[0] + off_r_dot[0], s.v[1] + off_r_dot[1]],
        )
    }

    fn frame(
        &self,
        s: &RefSample,
        pose: [f64; 3],
        crab: CrabAngle,
        s_dir: f64,
        offset: Option<([f64; 2], [f64; 2])>,
    ) -> Frame {
        let (mut target, mut target_dot) = match self.mode {
            OuterMode::Lookahead => self.advanced_target(s),
            OuterMode::Crab => self.crab_target(s, crab),
            OuterMode::Switch => (s.p, s.v),
        };
        if let Some((d, d_dot)) = offset {
            for k in 0..2 {
                target[k] += d[k];
                target_dot[k] += d_dot[k];
            }
        }
        let (sin_t, cos_t) = pose[2].sin_cos();
        // (21): T = [[cos θ, sin θ], [−sin θ, cos θ]]
        let rot = Matrix2::new(cos_t, sin_t, -sin_t, cos_t);
        let e_m = rot * Vector2::new(target[0] - pose[0], target[1] - pose[1]);
        let t_xdot = rot * Vector2::from(target_dot);
        let (e, e1_in_h) = match self.mode {
            OuterMode::Lookahead | OuterMode::Crab => {
                let floor = self.h_floor;
                let e1 = if e_m[0].abs() < floor {
                    floor.copysign(e_m[0])
                } else {
                    e_m[0]
                };
                (e_m - Vector2::new(s_dir * self.lookahead_m, 0.0), e1)
            }
            OuterMode::Switch => {
                let g = self.gamma;
                let e1 = if e_m[0].abs() < g {
                    g.copysign(e_m[0])
                } else {
                    e_m[0]
                };
                (e_m, e1)
            }
        };
        Frame {
            desired: s.p,
            target,
            e,
            h: self.h(e1_in_h, e_m[1]),
            t_xdot,
        }
    }
}

/// The yaw rate the wheels give without slip, r(φ̇R − φ̇L)/(2b) of (1), rad/s.
fn wheel_yaw_rate_of(g: &OuterGeometry, wheel_speed: [f64; 2]) -> f64 {
    g.r * (wheel_speed[0] - wheel_speed[1]) / (2.0 * g.b)
}

/// Mode `crab`, bumpless direction change: at the change D' is moved to where P now is
/// (M + s·l along the heading), `δ0 = P_new − D'`, and the offset eases back,
/// `δ(t) = δ0·exp(−(t − t0)/τ_b)`, `δ̇ = −δ/τ_b` (`controller.crab.flip_blend_s`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Blend {
    t0: f64,
    delta0: [f64; 2],
    tau: f64,
}

impl Blend {
    /// Starts a blend at time `t0` from D' (`target`) to P's new place, or none when τ_b = 0.
    fn start(g: &OuterGeometry, t0: f64, target: [f64; 2], pose: [f64; 3], s: f64) -> Option<Self> {
        let tau = g.crab.flip_blend_s;
        if tau <= 0.0 {
            return None;
        }
        let (sn, cs) = pose[2].sin_cos();
        let l = s * g.lookahead_m;
        Some(Blend {
            t0,
            delta0: [pose[0] + l * cs - target[0], pose[1] + l * sn - target[1]],
            tau,
        })
    }

    /// The offset and its rate at time t.
    fn offset(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let k = (-(t - self.t0).max(0.0) / self.tau).exp();
        let d = [self.delta0[0] * k, self.delta0[1] * k];
        (d, [-d[0] / self.tau, -d[1] / self.tau])
    }

    /// Over once the offset has decayed below 1e-12 of where it started (20 time constants
    /// would be 2e-9: 28 leave nothing a metre-scale double can hold).
    fn over(&self, t: f64) -> bool {
        t - self.t0 > 28.0 * self.tau
    }

    /// One step of a law's blend: started at a change of direction (`flipped`, the crab angle
    /// `a` and direction `s` of this step), dropped once over; the offset in force at `t`.
    #[allow(clippy::too_many_arguments)]
    fn step(
        slot: &mut Option<Blend>,
        g: &OuterGeometry,
        t: f64,
        r: &RefSample,
        a: CrabAngle,
        pose: [f64; 3],
        s: f64,
        flipped: bool,
    ) -> Option<([f64; 2], [f64; 2])> {
        if flipped {
            *slot = Blend::start(g, t, g.crab_target(r, a).0, pose, s);
        }
        *slot = slot.filter(|b| !b.over(t));
        slot.map(|b| b.offset(t))
    }
}

/// h⁻¹ in closed form; h is invertible whenever its e_p1 ≠ 0, which both modes guarantee.
fn h_inv(h: &Matrix2<f64>) -> Matrix2<f64> {
    let det = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)];
    Matrix2::new(h[(1, 1)], -h[(0, 1)], -h[(1, 0)], h[(0, 0)]) / det
}

/// The paper's kinematic controller with disturbance observer, (24)–(27).
#[derive(Debug, Clone)]
pub struct DobPosition {
    geometry: OuterGeometry,
    c2: f64,
    observer: DisturbanceObserver,
    crab: CrabEstimator,
    direction: Direction,
    /// T ẋ_D' and h at the previous sample: with the wheel speeds achieved since, (27)'s drift
    /// over the last interval.
    last: Option<(Vector2<f64>, Matrix2<f64>)>,
    blend: Option<Blend>,
    /// `controller.approach_error_m` under a torque limit: the C2·e term uses e clipped to it.
    approach: Option<f64>,
    /// A drive direction to take at the next step (the cusp planner's hand-back).
    pending_direction: Option<f64>,
}

impl DobPosition {
    /// Gains C2, L2 (1/s).
    pub fn new(geometry: OuterGeometry, c2: f64, l2: f64) -> Self {
        let crab_params = geometry.crab;
        DobPosition {
            geometry,
            c2,
            observer: DisturbanceObserver::new(l2),
            crab: CrabEstimator::new(crab_params),
            direction: Direction::with_reverse_angle(crab_params.reverse_angle_rad),
            last: None,
            blend: None,
            approach: None,
            pending_direction: None,
        }
    }

    /// The law with (26)'s C2·e_P term taken on e_P clipped to the length `bound` (m), or on
    /// e_P itself for `None` (the paper's law). The observer always sees the whole e_P.
    pub fn with_approach_error(mut self, bound: Option<f64>) -> Self {
        self.approach = bound;
        self
    }

    /// Mode `crab`: drive in direction `s` (±1) from the next step on, with the bumpless change
    /// of a reversal where it differs from the direction in force (the cusp planner hands back
    /// a robot that may have turned round).
    pub fn take_direction(&mut self, s: f64) {
        self.pending_direction = Some(s);
    }

    /// After a gap (see [`gate`]): keeps d̂_p, restarts the observer's differences from the next
    /// sample.
    pub fn resume(&mut self) {
        self.observer.resume();
        self.crab.resume();
        self.last = None;
    }

    /// One step at time `t` (s) from the measured pose and wheel speeds; `dt` (s) is the time
    /// elapsed since the previous step's sample (ignored on the first step).
    pub fn step(&mut self, t: f64, m: &Measured, dt: f64) -> PositionOutput {
        let r = self.geometry.trajectory.sample(t);
        let (a, mut s, mut flipped) =
            self.geometry
                .crab_angle(&mut self.crab, &mut self.direction, &r, m.pose, dt);
        if let Some(want) = self.pending_direction.take() {
            if self.geometry.mode == OuterMode::Crab && want != s {
                self.direction.reverse();
                s = self.direction.sign();
                flipped = true;
            }
        }
        if flipped {
            // P moved to the other side of M (without the blend e_P jumps by 2l): not a
            // disturbance.
            self.observer.resume();
            self.last = None;
            // d_p2 = −ω_s e_p1 − η̇ of (22), ω_s the slip's yaw rate, and e_p1 ≈ s·l jumps by
            // 2·s·l (s the new sign): shift d̂_p2 by what the flip itself changes, with ω_s =
            // θ̇ (poses) − the wheels' yaw rate; else the law sees a 2·ω_s·l step in d̂_p2 and
            // asks for a yaw-rate step of 2·ω_s (measured: 1 000 N·m impulses on the oval).
            if let Some(w) = self.crab.yaw_rate() {
                let g = &self.geometry;
                let w_slip = w - wheel_yaw_rate_of(g, m.wheel_speed);
                self.observer
                    .shift([0.0, -w_slip * 2.0 * s * g.lookahead_m]);
            }
        }
        let g = &self.geometry;
        let off = Blend::step(&mut self.blend, g, t, &r, a, m.pose, s, flipped);
        let f = g.frame(&r, m.pose, a, s, off);
        self.crab.record_track_error(f.e.norm());
        let (v_d, d_hat) = self.law(&f, m.wheel_speed, dt);
        PositionOutput {
            v_d,
            desired: f.desired,
            target: f.target,
            e_p: f.e.into(),
            d_hat,
        }
    }

    /// (24)–(27) on one frame, with the wheel speeds achieved since the previous sample: returns
    /// (v_d, d̂_p).
    fn law(&mut self, f: &Frame, wheel_speed: [f64; 2], dt: f64) -> ([f64; 2], [f64; 2]) {
        // (27)'s known drift of e_p over the interval that just ended, T ẋ_D + h v with T ẋ_D and
        // h of the previous sample. Deviation (SPEC §4): v is the wheel speeds actually
        // achieved (measured now, at the end of the interval), not the command v1 + v2 (then
        // T ẋ_D + h v = h v2): when the velocity loop lags or saturates, a command-fed observer
        // reads the tracking error as a disturbance and winds up (measured: a 250 ms stall of
        // this loop diverged that way); fed the achieved speeds it estimates d_p only.
        let drift = self
            .last
            .map(|(t_xdot, h)| t_xdot + h * Vector2::from(wheel_speed))
            .unwrap_or_else(Vector2::zeros);
        // d̂_p = z_p + K e_p, the discretisation of (27) (SPEC §3, msgs::observer); 0 at first.
        let d_hat = Vector2::from(self.observer.estimate(f.e.into(), dt, drift.into()));
        let hi = h_inv(&f.h);
        // (24): v1 = −h⁻¹ T ẋ_D (ẋ_D' in lookahead)
        let v1 = -(hi * f.t_xdot);
        // (26), sign corrected (§7.2): v2 = −h⁻¹ (C2 e_p + d̂_p). Deviation under a torque
        // limit: e_p clipped to `approach_error_m`. Far off track the lever of the yaw term is
        // l (P's distance from M), so the law asks ω ≈ C2·|e_P|/l: 30 rad/s at 1.5 m, which no
        // limited motor holds (see `governor`); clipped, it asks an approach at C2 times the
        // bound.
        let e = match self.approach {
            Some(bound) if f.e.norm() > bound => f.e * (bound / f.e.norm()),
            _ => f.e,
        };
        let v2 = -(hi * (e * self.c2 + d_hat));
        self.last = Some((f.t_xdot, f.h));
        ((v1 + v2).into(), d_hat.into())
    }
}

/// Sliding-mode kinematic controller of SPEC §5 (our law; the paper's reference [18] gives
/// none), with the exponential reaching law: `v = −h⁻¹ (T ẋ_D' + C_p e_P + K_p sw(e_P))`, which
/// gives `ė_P = −C_p e_P − K_p sw(e_P) + d_p`. The linear part is the DOB law's (C_p = C2 by
/// default), so the switching term stands where the DOB has `d̂_p`. Same geometry (look-ahead
/// or switch) as the DOB law. SPEC §5's bare `−h⁻¹(T ẋ_D' + K_p sgn(e_P))` is C_p = 0.
#[derive(Debug, Clone)]
pub struct SmcPosition {
    geometry: OuterGeometry,
    c_p: f64,
    k_p: f64,
    switching: Switching,
    phi: f64,
    crab: CrabEstimator,
    direction: Direction,
    blend: Option<Blend>,
}

impl SmcPosition {
    /// Gains C_p (1/s), K_p (m/s), switching function and boundary layer φ (m).
    pub fn new(
        geometry: OuterGeometry,
        c_p: f64,
        k_p: f64,
        switching: Switching,
        phi: f64,
    ) -> Self {
        let crab_params = geometry.crab;
        SmcPosition {
            geometry,
            c_p,
            k_p,
            switching,
            phi,
            crab: CrabEstimator::new(crab_params),
            direction: Direction::with_reverse_angle(crab_params.reverse_angle_rad),
            blend: None,
        }
    }

    /// One step at time `t` from the measured pose (the wheel speeds are unused: static law;
    /// `dt` only feeds the crab estimate of mode `crab`).
    pub fn step(&mut self, t: f64, m: &Measured, dt: f64) -> PositionOutput {
        let r = self.geometry.trajectory.sample(t);
        let (a, s, flipped) =
            self.geometry
                .crab_angle(&mut self.crab, &mut self.direction, &r, m.pose, dt);
        let g = &self.geometry;
        let off = Blend::step(&mut self.blend, g, t, &r, a, m.pose, s, flipped);
        let f = g.frame(&r, m.pose, a, s, off);
        self.crab.record_track_error(f.e.norm());
        let sw = f.e.map(|s| self.switching.apply(s, self.phi));
        let v = -(h_inv(&f.h) * (f.t_xdot + f.e * self.c_p + sw * self.k_p));
        PositionOutput {
            v_d: v.into(),
            desired: f.desired,
            target: f.target,
            e_p: f.e.into(),
            d_hat: [0.0; 2],
        }
    }
}

/// The v_d rate limit that keeps the position loop within the torque limit: each wheel's
/// reference changes by at most `max_rate · Δt` per step (`controller.accel_share`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimit {
    /// rad/s².
    pub max_rate: f64,
    prev: Option<[f64; 2]>,
}

impl RateLimit {
    /// The limit of a configuration: `accel_share · torque_limit_nm / λ_max(M)` with the nominal
    /// M (its largest eigenvalue, m11 + |m12|: the most inertia a torque on the wheels meets);
    /// none without a torque limit.
    pub fn from_config(cfg: &Config) -> Option<RateLimit> {
        let limit = cfg.robot.torque_limit_nm?;
        let c = DynamicsCoeffs::new(&cfg.robot);
        Some(RateLimit {
            max_rate: cfg.controller.accel_share * limit / (c.m11 + c.m12.abs()),
            prev: None,
        })
    }

    /// `v` limited to within `max_rate · dt` of the previous output (the first passes). The
    /// change is scaled as a whole, so it keeps its direction: clamping each wheel on its own
    /// moved both by the same step when both asked for more, which froze the yaw command
    /// (measured: the heart at 20 N·m held a 13.6 rad/s difference for seconds while spinning).
    pub fn apply(&mut self, v: [f64; 2], dt: f64) -> [f64; 2] {
        let out = match self.prev {
            Some(p) if dt > 0.0 && dt.is_finite() => {
                let m = self.max_rate * dt;
                let d = [v[0] - p[0], v[1] - p[1]];
                let big = d[0].abs().max(d[1].abs());
                let k = if big > m { m / big } else { 1.0 };
                [p[0] + k * d[0], p[1] + k * d[1]]
            }
            _ => v,
        };
        self.prev = Some(out);
        out
    }
}

/// The position law chosen by `controller.kind`.
#[derive(Debug, Clone)]
pub enum PaperLaw {
    /// (24)–(27).
    Dob(DobPosition),
    /// SPEC §5.
    Smc(SmcPosition),
}

/// The configured position controller: its law, and under a torque limit the hold-torque
/// governor and the v_d rate limit.
#[derive(Debug, Clone)]
pub struct PositionController {
    /// The law.
    pub law: PaperLaw,
    /// With `robot.torque_limit_nm`.
    pub limit: Option<RateLimit>,
    /// With `robot.torque_limit_nm`.
    pub governor: Option<HoldGovernor>,
    /// With `controller.cusp.enabled` (DOB law).
    pub cusp: Option<cusp::CuspPlanner>,
}

impl PositionController {
    /// Builds the configured controller.
    pub fn from_config(cfg: &Config) -> Self {
        let g = OuterGeometry::from_config(cfg);
        let c = &cfg.controller;
        let trajectory = g.trajectory.clone();
        let law = match c.kind {
            ControllerKind::Dob => PaperLaw::Dob(
                DobPosition::new(g, c.dob.c2, c.dob.l2)
                    .with_approach_error(cfg.robot.torque_limit_nm.map(|_| c.approach_error_m)),
            ),
            ControllerKind::Smc => PaperLaw::Smc(SmcPosition::new(
                g,
                c.smc.c_p,
                c.smc.k_p,
                c.smc.switching,
                c.smc.phi_p,
            )),
        };
        let cusp = (c.cusp.enabled
            && c.kind == ControllerKind::Dob
            && cfg.robot.torque_limit_nm.is_some())
        .then(|| cusp::CuspPlanner::new(c.cusp, trajectory, cfg.robot, cfg.robot.torque_limit_nm));
        PositionController {
            law,
            limit: RateLimit::from_config(cfg),
            governor: HoldGovernor::from_config(cfg),
            cusp,
        }
    }

    /// After a gap: the warm restart of the gate's `restart` rule (DOB: keep d̂_p, drop the
    /// sample before the gap; both: the crab estimate starts its differences again).
    pub fn resume(&mut self) {
        match &mut self.law {
            PaperLaw::Dob(c) => c.resume(),
            PaperLaw::Smc(c) => c.crab.resume(),
        }
        if let Some(g) = &mut self.governor {
            g.resume();
        }
        if let Some(p) = &mut self.cusp {
            p.resume();
        }
    }

    /// One step; see [`DobPosition::step`]. Under a torque limit v_d is governed (scaled to
    /// the hold-torque budget), replaced by the cusp planner's while it is in command
    /// ([`cusp`]), then rate-limited. The law steps every time, so that its state is current
    /// when the planner hands back.
    pub fn step(&mut self, t: f64, m: &Measured, dt: f64) -> PositionOutput {
        let mut o = match &mut self.law {
            PaperLaw::Dob(c) => c.step(t, m, dt),
            PaperLaw::Smc(c) => c.step(t, m, dt),
        };
        if let Some(g) = &mut self.governor {
            g.observe(m, dt);
            o.v_d = g.apply(o.v_d);
        }
        if let Some(p) = &mut self.cusp {
            let was = p.active();
            if let Some(v) = p.step(t, m.pose, m.wheel_speed, dt, o.v_d) {
                o.v_d = v;
            } else if was {
                // Handed back: the law drives in the direction of the heading that points along
                // the reference (the planner may have left the robot turned round).
                if let PaperLaw::Dob(c) = &mut self.law {
                    let rv = c.geometry.trajectory.sample(t).v;
                    let (sn, cs) = m.pose[2].sin_cos();
                    let want = if rv[0] * cs + rv[1] * sn >= 0.0 {
                        1.0
                    } else {
                        -1.0
                    };
                    c.take_direction(want);
                }
            }
        }
        if let Some(l) = &mut self.limit {
            o.v_d = l.apply(o.v_d, dt);
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry(mode: OuterMode) -> OuterGeometry {
        OuterGeometry::from_config(&Config {
            controller: msgs::config::ControllerConfig {
                outer_mode: mode,
                ..Default::default()
            },
            ..Default::default()
        })
    }

    /// Poses on the oval's reference (offset `off` m sideways in the world x direction) with
    /// the crab angle α = 1.2 + t rad, passing ±90° as on the smooth branch: the drive
    /// directions `crab_angle` returns over 0.8 s at 250 Hz.
    fn crab_directions(g: &OuterGeometry, off: f64) -> Vec<(f64, f64, bool)> {
        let (mut est, mut dir) = (CrabEstimator::new(g.crab), Direction::new());
        let dt = 0.004;
        (0..200)
            .map(|i| {
                let t = i as f64 * dt;
                let r = g.trajectory.sample(t);
                let psi = r.v[1].atan2(r.v[0]);
                let pose = [r.p[0] + off, r.p[1], psi - (1.2 + t)];
                let (a, s, changed) = g.crab_angle(&mut est, &mut dir, &r, pose, dt);
                (a.alpha, s, changed)
            })
            .collect()
    }

    /// Tracking (M on D, the oval at full speed): the direction reverses exactly once, after
    /// α̂ passed flip_angle, to α̂ − π within the next half turn. Far from D (0.2 m > l) or with
    /// flip_angle = π it never reverses and α̂ is held within max_angle.
    #[test]
    fn crab_reverses_only_while_tracking_at_full_speed() {
        let mut g = geometry(OuterMode::Crab);
        // The estimate itself, not faded in by the on-track weight (crab.rs tests that).
        g.crab.fade_s = 0.0;
        let on = crab_directions(&g, 0.0);
        let flips: Vec<usize> = (0..on.len()).filter(|&i| on[i].2).collect();
        assert_eq!(flips.len(), 1, "{flips:?}");
        let k = flips[0];
        assert!(
            on[k - 1].0 > 1.5 && on[k - 1].0 <= g.crab.flip_angle_rad,
            "{:?}",
            on[k - 1]
        );
        assert!(
            (on[k].0 + std::f64::consts::PI - on[k - 1].0).abs() < 0.1,
            "{:?}",
            on[k]
        );
        assert!(on[..k].iter().all(|x| x.1 == 1.0) && on[k..].iter().all(|x| x.1 == -1.0));
        for off in [0.2, -0.2] {
            let far = crab_directions(&g, off);
            assert!(
                far.iter().all(|x| !x.2 && x.1 == 1.0),
                "reversed {off} m off D"
            );
        }
        let mut never = g.clone();
        never.crab.flip_angle_rad = std::f64::consts::PI;
        let held = crab_directions(&never, 0.0);
        assert!(held
            .iter()
            .all(|x| !x.2 && x.0.abs() <= g.crab.max_angle_rad + 1e-12));
        // Below full speed (full_speed above the oval's 1 m/s) it holds as well.
        let mut slow = g;
        slow.crab.full_speed_mps = 1.5;
        assert!(crab_directions(&slow, 0.0).iter().all(|x| !x.2));
    }

    /// The bumpless direction change: at t0 the offset puts D' where P now is (e_P = 0, e_p1 =
    /// s·l inside h, so det h = −r²·s·l/(2b) ≠ 0), it decays as exp(−(t − t0)/τ_b) with the
    /// exact rate, and τ_b = 0 gives no blend.
    #[test]
    fn a_direction_change_starts_d_prime_at_p_and_eases_back() {
        let g = geometry(OuterMode::Crab);
        let r = g.trajectory.sample(1.0);
        let a = CrabAngle {
            alpha: 0.3,
            rate: 0.1,
        };
        let pose = [r.p[0] + 0.05, r.p[1] - 0.2, 2.0];
        let s = -1.0;
        let target = g.crab_target(&r, a).0;
        let b = Blend::start(&g, 1.0, target, pose, s).expect("τ_b > 0");
        let f = g.frame(&r, pose, a, s, Some(b.offset(1.0)));
        assert!(f.e.norm() < 1e-12, "e_P = {:?}", f.e);
        // The offset's rate is fed forward: T (ẋ_D' + δ̇).
        let (target_dot, (_, d_dot)) = (g.crab_target(&r, a).1, b.offset(1.0));
        let (sn, cs) = pose[2].sin_cos();
        let v = [target_dot[0] + d_dot[0], target_dot[1] + d_dot[1]];
        let want = [cs * v[0] + sn * v[1], -sn * v[0] + cs * v[1]];
        assert!((f.t_xdot[0] - want[0]).abs() < 1e-12 && (f.t_xdot[1] - want[1]).abs() < 1e-12);
        let det = f.h.determinant();
        let want = -g.r * g.r * s * g.lookahead_m / (2.0 * g.b);
        assert!((det - want).abs() < 1e-12, "det h {det}, want {want}");
        let tau = g.crab.flip_blend_s;
        let (d0, _) = b.offset(1.0);
        let (d1, v1) = b.offset(1.0 + tau);
        let h = 1e-6;
        let (dp, _) = b.offset(1.0 + tau + h);
        let (dm, _) = b.offset(1.0 + tau - h);
        for k in 0..2 {
            assert!((d1[k] - d0[k] / std::f64::consts::E).abs() < 1e-12);
            assert!((v1[k] - (dp[k] - dm[k]) / (2.0 * h)).abs() < 1e-6);
        }
        assert!(!b.over(1.0 + 27.0 * tau) && b.over(1.0 + 29.0 * tau));
        let mut jump = g;
        jump.crab.flip_blend_s = 0.0;
        assert_eq!(Blend::start(&jump, 1.0, target, pose, s), None);
    }

    /// Both laws, mode `crab`: a heading against the reference as it leaves its stop changes the
    /// drive direction at the first step; from then on the target is the blended D', which
    /// starts where P now is (e_P = 0) and eases back to the crab advance.
    #[test]
    fn both_laws_blend_after_a_change_of_direction() {
        let mut cfg = config(OuterMode::Crab, ControllerKind::Dob);
        cfg.scenario.path = "heart".into();
        let dt = 0.004;
        for kind in [ControllerKind::Dob, ControllerKind::Smc] {
            cfg.controller.kind = kind;
            let g = OuterGeometry::from_config(&cfg);
            let mut pc = PositionController::from_config(&cfg);
            let t0 = 20.5;
            let r = g.trajectory.sample(t0);
            let back = r.v[1].atan2(r.v[0]) + std::f64::consts::PI;
            let pose = [r.p[0] + 0.1, r.p[1] - 0.05, back];
            let first = pc.step(t0, &measured(pose), dt);
            assert!(
                (first.e_p[0].hypot(first.e_p[1])) < 1e-12,
                "{kind:?}: e_P {:?}",
                first.e_p
            );
            let t1 = t0 + dt;
            let next = pc.step(t1, &measured(pose), dt);
            let raw = g
                .crab_target(&g.trajectory.sample(t1), CrabAngle::default())
                .0;
            let moved = (next.target[0] - raw[0]).hypot(next.target[1] - raw[1]);
            assert!(
                moved > 1e-3,
                "{kind:?}: the blend still holds D' off its place"
            );
        }
    }

    /// At a reversal d̂_p2 moves by exactly what the reversal changes in d_p2 = −ω_s·e_p1 − η̇
    /// of (22): e_p1 ≈ s·l flips, so d̂_p2 → d̂_p2 − 2·ω_s·s·l (s the new sign), with ω_s the
    /// poses' yaw rate (here −2 rad/s) minus the wheels', r(φ̇R − φ̇L)/(2b) = 0.5 rad/s.
    #[test]
    fn a_reversal_shifts_d_hat_p2_by_the_slip_yaw_rate_term() {
        let mut g = geometry(OuterMode::Crab);
        // M is held on D at 1.2–2 rad off its heading (|e_P| ≈ 2l·sin(α/2) > l without the
        // rotation): the rotation always applied, as once faded in.
        g.crab.fade_s = 0.0;
        let mut c = DobPosition::new(g.clone(), 2.0, 300.0);
        let dt = 0.004;
        let wheels = [3.0, 1.0];
        let mut prev: Option<PositionOutput> = None;
        let mut seen = 0;
        for i in 0..200 {
            let t = i as f64 * dt;
            let r = g.trajectory.sample(t);
            let psi = r.v[1].atan2(r.v[0]);
            let m = Measured {
                pose: [r.p[0], r.p[1], psi - (1.2 + t)],
                wheel_speed: wheels,
            };
            let o = c.step(t, &m, dt);
            if let Some(p) = prev {
                let jump = (o.target[0] - p.target[0]).hypot(o.target[1] - p.target[1]);
                if jump > 1.5 * g.lookahead_m {
                    seen += 1;
                    let w_slip = -2.0 - g.r * (wheels[0] - wheels[1]) / (2.0 * g.b);
                    // The new sign is s = −1: shift −ω_s·2·s·l = 2·ω_s·l.
                    let s_new = -1.0;
                    let want = -w_slip * 2.0 * s_new * g.lookahead_m;
                    assert!((o.d_hat[0] - p.d_hat[0]).abs() < 1e-12, "d̂_p1 kept");
                    assert!(
                        (o.d_hat[1] - p.d_hat[1] - want).abs() < 1e-6,
                        "d̂_p2 moved {} for {want}",
                        o.d_hat[1] - p.d_hat[1]
                    );
                }
            }
            prev = Some(o);
        }
        assert_eq!(seen, 1);
    }

    #[test]
    fn h_inverse_is_inverse_and_det_matches_spec() {
        let g = geometry(OuterMode::Lookahead);
        let h = g.h(0.13, -0.07);
        let det = h.determinant();
        assert!((det - (-g.r * g.r * 0.13 / (2.0 * g.b))).abs() < 1e-15);
        assert!((h * h_inv(&h) - Matrix2::identity()).norm() < 1e-12);
    }

    #[test]
    fn advanced_target_derivative_is_exact() {
        for traj in [Trajectory::oval(), Trajectory::heart()] {
            let g = OuterGeometry {
                trajectory: traj.clone(),
                ..geometry(OuterMode::Lookahead)
            };
            for i in 1..300 {
                let t = i as f64 * 0.27;
                let hh = 1e-6;
                let (pa, _) = g.advanced_target(&traj.sample(t - hh));
                let (pb, _) = g.advanced_target(&traj.sample(t + hh));
                let (_, d) = g.advanced_target(&traj.sample(t));
                for k in 0..2 {
                    let fd = (pb[k] - pa[k]) / (2.0 * hh);
                    assert!(
                        (fd - d[k]).abs() < 1e-4,
                        "{traj:?} t={t} k={k}: {fd} vs {}",
                        d[k]
                    );
                }
            }
        }
    }

    /// (27) discretised as SPEC §3 says, driven by the error model it assumes,
    /// `e_{k+1} = e_k + Δt (T ẋ_D + h v + d_p)` with v the wheel speeds achieved over the step
    /// (here: not the command, which the wheels follow only halfway), h changing every step and
    /// a constant d_p:
    /// the estimation error shrinks by exactly e^{−L2 Δt} per step at 1, 4, 8 and 20 ms (the old
    /// form's 1 − L2Δt is −0.2 at 4 ms and outside the unit circle beyond 6.7 ms).
    #[test]
    fn outer_observer_pole_is_exp_minus_l2_dt() {
        let g = geometry(OuterMode::Lookahead);
        let l2 = 300.0;
        let d = Vector2::new(0.3, -0.8);
        for dt in [0.001, 0.004, 0.008, 0.020] {
            let mut c = DobPosition::new(g.clone(), 2.0, l2);
            let mut e = Vector2::new(0.2, 0.1);
            let t_xdot = Vector2::new(0.5, -0.2);
            let pole = (-l2 * dt).exp();
            let mut prev: Option<Vector2<f64>> = None;
            let mut achieved = Vector2::new(3.0, -1.0);
            let mut v_prev = Vector2::new(3.0, -1.0);
            for _ in 0..10 {
                let h = g.h(0.1 + e[0], e[1]);
                let f = Frame {
                    desired: [0.0; 2],
                    target: [0.0; 2],
                    e,
                    h,
                    t_xdot,
                };
                let (v, d_hat) = c.law(&f, achieved.into(), dt);
                let v = Vector2::from(v);
                let err = Vector2::from(d_hat) - d;
                if let Some(p) = prev {
                    for i in 0..2 {
                        assert!(
                            (err[i] - pole * p[i]).abs() < 1e-12,
                            "dt = {dt}: error {} after {}, expected pole {pole}",
                            err[i],
                            p[i]
                        );
                    }
                }
                prev = Some(err);
                // The wheels get halfway from their last speed to the command.
                achieved = (v_prev + v) / 2.0;
                e += (t_xdot + h * achieved + d) * dt;
                v_prev = achieved;
            }
        }
    }

    /// With the kinematics exactly as the law assumes (wheels follow v_d, no slip), the
    /// regulated error decays like e^{−C2 t}, at 1 kHz and at 50 Hz (where the old observer
    /// discretisation was unstable).
    #[test]
    fn dob_law_regulates_the_look_ahead_point() {
        for dt in [1e-3, 2e-2] {
            regulates_at(dt);
        }
    }

    fn regulates_at(dt: f64) {
        let g = geometry(OuterMode::Lookahead);
        let mut c = DobPosition::new(g.clone(), 2.0, 300.0);
        let (r, b) = (g.r, g.b);
        let mut pose = [0.7, 1.2, 0.0];
        let n = (3.0 / dt).round() as usize;
        let mut e0 = None;
        let mut wheels = [0.0; 2];
        for k in 0..n {
            let t = k as f64 * dt;
            let out = c.step(
                t,
                &Measured {
                    pose,
                    wheel_speed: wheels,
                },
                dt,
            );
            // Perfect velocity loop: the wheels run at v_d over the step.
            wheels = out.v_d;
            e0.get_or_insert(Vector2::from(out.e_p).norm());
            let [wr, wl] = out.v_d;
            let fwd = r * (wr + wl) / 2.0;
            let om = r * (wr - wl) / (2.0 * b);
            pose[0] += fwd * pose[2].cos() * dt;
            pose[1] += fwd * pose[2].sin() * dt;
            pose[2] += om * dt;
        }
        let out = c.step(
            3.0,
            &Measured {
                pose,
                wheel_speed: wheels,
            },
            dt,
        );
        let e = Vector2::from(out.e_p).norm();
        let bound = e0.unwrap() * (-2.0_f64 * 3.0).exp() * 1.5 + 1e-3;
        assert!(e < bound, "dt = {dt}: |e_P| = {e}, bound {bound}");
    }

    // ---- The laws against SPEC §4–§5 restated with plain arithmetic (r = 0.15 m, b = 0.3 m). ----

    const R: f64 = 0.15;
    const B: f64 = 0.3;

    /// h of (22), written out from SPEC §4.
    fn spec_h(e1: f64, e2: f64) -> [[f64; 2]; 2] {
        [
            [(e2 / B - 1.0) * R / 2.0, -(e2 / B + 1.0) * R / 2.0],
            [-e1 * R / (2.0 * B), e1 * R / (2.0 * B)],
        ]
    }

    /// T of (21) applied to a world vector.
    fn spec_t(theta: f64, w: [f64; 2]) -> [f64; 2] {
        let (s, c) = theta.sin_cos();
        [c * w[0] + s * w[1], -s * w[0] + c * w[1]]
    }

    /// Tᵀ: body → world.
    fn spec_t_inv(theta: f64, w: [f64; 2]) -> [f64; 2] {
        let (s, c) = theta.sin_cos();
        [c * w[0] - s * w[1], s * w[0] + c * w[1]]
    }

    /// The oval (34) and the look-ahead advance of SPEC §4 at speed 1 m/s > v0:
    /// D' = D + l ẋ_D, ẋ_D' = ẋ_D + l ẍ_D (the oval's ẍ_D is normal to ẋ_D). Returns (D, D', ẋ_D').
    fn spec_oval_advanced(t: f64, l: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (s, c) = t.sin_cos();
        let d = [1.0 + s, c];
        (d, [d[0] + l * c, d[1] - l * s], [c - l * s, -s - l * c])
    }

    /// `h v = −rhs` to rounding, i.e. v = −h⁻¹ rhs.
    fn assert_h_v_is_minus(h: [[f64; 2]; 2], v: [f64; 2], rhs: [f64; 2]) {
        for i in 0..2 {
            let hv = h[i][0] * v[0] + h[i][1] * v[1];
            assert!(
                (hv + rhs[i]).abs() < 1e-9 * (1.0 + rhs[i].abs()),
                "row {i}: h v = {hv}, −rhs = {}",
                -rhs[i]
            );
        }
    }

    fn config(mode: OuterMode, kind: ControllerKind) -> Config {
        let mut cfg = Config::default();
        cfg.controller.outer_mode = mode;
        cfg.controller.kind = kind;
        cfg.controller.smc.c_p = 1.5;
        cfg.controller.smc.k_p = 0.3;
        cfg.controller.smc.switching = Switching::Saturation;
        cfg.controller.smc.phi_p = 0.05;
        cfg
    }

    fn measured(pose: [f64; 3]) -> Measured {
        Measured {
            pose,
            wheel_speed: [0.0; 2],
        }
    }

    #[test]
    fn geometry_takes_every_key_of_the_configuration() {
        let mut cfg = Config::default();
        cfg.scenario.path = "heart".into();
        cfg.controller.outer_mode = OuterMode::Switch;
        cfg.controller.lookahead_m = 0.3;
        cfg.controller.advance_min_speed_mps = 0.15;
        cfg.controller.switch_gamma_m = 0.07;
        cfg.controller.h_floor_m = 0.02;
        cfg.controller.crab.tau_s = 0.5;
        cfg.robot.r = 0.2;
        cfg.robot.b = 0.4;
        let g = OuterGeometry::from_config(&cfg);
        assert_eq!(g.trajectory, Trajectory::heart());
        assert_eq!(g.mode, OuterMode::Switch);
        assert_eq!(
            (g.lookahead_m, g.v0, g.gamma, g.h_floor, g.r, g.b),
            (0.3, 0.15, 0.07, 0.02, 0.2, 0.4)
        );
        assert_eq!(g.crab, cfg.controller.crab);
    }

    /// SPEC §5's position law in lookahead mode: v = −h⁻¹ (T ẋ_D' + C_p e_P + K_p sat(e_P/φ)),
    /// e_P = e_p − (l, 0), h at M's error; one component inside the boundary layer, one outside.
    #[test]
    fn smc_lookahead_is_the_spec_law() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Smc);
        let mut c = SmcPosition::new(
            OuterGeometry::from_config(&cfg),
            1.5,
            0.3,
            Switching::Saturation,
            0.05,
        );
        let (t, l) = (1.3, 0.1);
        let pose = [1.5, 0.6, 0.4];
        let out = c.step(t, &measured(pose), 0.004);
        let (d, dp, dp_dot) = spec_oval_advanced(t, l);
        let e_m = spec_t(pose[2], [dp[0] - pose[0], dp[1] - pose[1]]);
        let e = [e_m[0] - l, e_m[1]];
        for i in 0..2 {
            assert!((out.desired[i] - d[i]).abs() < 1e-12);
            assert!((out.target[i] - dp[i]).abs() < 1e-12);
            assert!((out.e_p[i] - e[i]).abs() < 1e-12);
        }
        assert_eq!(out.d_hat, [0.0; 2]);
        let sat = |x: f64| (x / 0.05).clamp(-1.0, 1.0);
        assert!(
            e[0].abs() > 0.05 || e[1].abs() > 0.05,
            "one outside the layer"
        );
        let t_x = spec_t(pose[2], dp_dot);
        let rhs = [
            t_x[0] + 1.5 * e[0] + 0.3 * sat(e[0]),
            t_x[1] + 1.5 * e[1] + 0.3 * sat(e[1]),
        ];
        assert_h_v_is_minus(spec_h(e_m[0], e_m[1]), out.v_d, rhs);
    }

    /// Switch mode regulates M itself towards D (no advance), and inside h replaces e_p1 by
    /// sign(e_p1)·γ when |e_p1| < γ (both signs); outside the band h uses e_p1 itself.
    #[test]
    fn switch_mode_replaces_small_e_p1_by_gamma_inside_h() {
        let cfg = config(OuterMode::Switch, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let (t, theta): (f64, f64) = (0.7, 0.4);
        let (s, c) = t.sin_cos();
        let (d, d_dot) = ([1.0 + s, c], [c, -s]);
        for (e_m, e1_in_h) in [
            ([0.02, -0.1], 0.05),
            ([-0.02, 0.08], -0.05),
            ([0.2, 0.01], 0.2),
            ([-0.3, 0.0], -0.3),
        ] {
            let off = spec_t_inv(theta, e_m);
            let pose = [d[0] - off[0], d[1] - off[1], theta];
            let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
            let out = law.step(t, &measured(pose), 0.004);
            assert_eq!(out.target, out.desired);
            for i in 0..2 {
                assert!((out.target[i] - d[i]).abs() < 1e-12);
                assert!(
                    (out.e_p[i] - e_m[i]).abs() < 1e-12,
                    "e = e_p in switch mode"
                );
            }
            let sat = |x: f64| (x / 0.05).clamp(-1.0, 1.0);
            let t_x = spec_t(theta, d_dot);
            let rhs = [
                t_x[0] + 1.5 * e_m[0] + 0.3 * sat(e_m[0]),
                t_x[1] + 1.5 * e_m[1] + 0.3 * sat(e_m[1]),
            ];
            assert_h_v_is_minus(spec_h(e1_in_h, e_m[1]), out.v_d, rhs);
        }
    }

    /// Lookahead mode keeps |e_p1| inside h at least `h_floor_m` (sign kept), and uses e_p1
    /// itself above it.
    #[test]
    fn lookahead_floor_guards_h() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let (t, theta, l) = (2.1, -0.3, 0.1);
        let (_, dp, dp_dot) = spec_oval_advanced(t, l);
        for (e_m, e1_in_h) in [
            ([0.01, 0.03], 0.05),
            ([-0.01, 0.03], -0.05),
            ([0.07, -0.02], 0.07),
        ] {
            let off = spec_t_inv(theta, e_m);
            let pose = [dp[0] - off[0], dp[1] - off[1], theta];
            let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
            let out = law.step(t, &measured(pose), 0.004);
            let e = [e_m[0] - l, e_m[1]];
            let sat = |x: f64| (x / 0.05).clamp(-1.0, 1.0);
            let t_x = spec_t(theta, dp_dot);
            let rhs = [
                t_x[0] + 1.5 * e[0] + 0.3 * sat(e[0]),
                t_x[1] + 1.5 * e[1] + 0.3 * sat(e[1]),
            ];
            assert_h_v_is_minus(spec_h(e1_in_h, e_m[1]), out.v_d, rhs);
        }
    }

    /// (24)–(27) through `DobPosition::step`: the first step is −h⁻¹(T ẋ_D' + C2 e_P) (d̂_p = 0);
    /// the second's d̂_p is SPEC §3's recurrence with the drift T ẋ_D' + h v of the first
    /// sample and the wheel speeds measured at the second, and its v_d is (24) + (26) with it.
    #[test]
    fn dob_steps_are_24_to_27() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let (c2, l2, l, dt) = (2.0, 300.0, 0.1, 0.004);
        let mut c = DobPosition::new(OuterGeometry::from_config(&cfg), c2, l2);
        let frame_at = |t: f64, pose: [f64; 3]| {
            let (_, dp, dp_dot) = spec_oval_advanced(t, l);
            let e_m = spec_t(pose[2], [dp[0] - pose[0], dp[1] - pose[1]]);
            (
                [e_m[0] - l, e_m[1]],
                spec_h(e_m[0], e_m[1]),
                spec_t(pose[2], dp_dot),
            )
        };
        let (t0, pose0) = (1.0, [1.6, 0.5, 0.2]);
        let out0 = c.step(t0, &measured(pose0), dt);
        let (e0, h0, tx0) = frame_at(t0, pose0);
        assert_eq!(out0.d_hat, [0.0; 2]);
        assert_h_v_is_minus(h0, out0.v_d, [tx0[0] + c2 * e0[0], tx0[1] + c2 * e0[1]]);

        let (t1, pose1) = (t0 + dt, [1.603, 0.497, 0.21]);
        let wheels = [2.5, 1.5];
        let out1 = c.step(
            t1,
            &Measured {
                pose: pose1,
                wheel_speed: wheels,
            },
            dt,
        );
        let (e1, h1, tx1) = frame_at(t1, pose1);
        let drift = [
            tx0[0] + h0[0][0] * wheels[0] + h0[0][1] * wheels[1],
            tx0[1] + h0[1][0] * wheels[0] + h0[1][1] * wheels[1],
        ];
        let a = (-l2 * dt).exp();
        let k = (1.0 - a) / dt;
        let d_hat = [
            k * (e1[0] - e0[0]) - (1.0 - a) * drift[0],
            k * (e1[1] - e0[1]) - (1.0 - a) * drift[1],
        ];
        for (i, (got, want)) in out1.d_hat.iter().zip(d_hat).enumerate() {
            assert!(
                (got - want).abs() < 1e-9 * (1.0 + want.abs()),
                "d̂[{i}] = {got}, want {want}"
            );
        }
        assert!(d_hat[0].abs() > 0.1 && d_hat[1].abs() > 0.1);
        assert_h_v_is_minus(
            h1,
            out1.v_d,
            [
                tx1[0] + c2 * e1[0] + d_hat[0],
                tx1[1] + c2 * e1[1] + d_hat[1],
            ],
        );
    }

    /// `with_approach_error`: (26)'s C2·e_P term takes e_P clipped to the bound, in the first
    /// step (d̂_p = 0) and after it (the observer sees the whole e_P); a bound above |e_P|
    /// changes nothing. `from_config` sets it only under a torque limit.
    #[test]
    fn approach_error_clips_only_the_c2_term() {
        let mut cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let (c2, l) = (2.0, 0.1);
        let g = OuterGeometry::from_config(&cfg);
        let (t, pose) = (1.0, [0.4, 1.1, 1.0]);
        let (_, dp, dp_dot) = spec_oval_advanced(t, l);
        let e_m = spec_t(pose[2], [dp[0] - pose[0], dp[1] - pose[1]]);
        let e = [e_m[0] - l, e_m[1]];
        let norm = e[0].hypot(e[1]);
        assert!(norm > 0.5, "far off track: |e_P| = {norm}");
        let (h, tx) = (spec_h(e_m[0], e_m[1]), spec_t(pose[2], dp_dot));
        let bound = 0.25;
        let mut c = DobPosition::new(g.clone(), c2, 300.0).with_approach_error(Some(bound));
        let out = c.step(t, &measured(pose), 0.004);
        let k = bound / norm;
        assert_h_v_is_minus(h, out.v_d, [tx[0] + c2 * k * e[0], tx[1] + c2 * k * e[1]]);
        for (got, want) in out.e_p.iter().zip(e) {
            assert!((got - want).abs() < 1e-12, "e_P is reported whole");
        }
        let mut wide = DobPosition::new(g.clone(), c2, 300.0).with_approach_error(Some(2.0 * norm));
        let mut paper = DobPosition::new(g.clone(), c2, 300.0);
        assert_eq!(
            wide.step(t, &measured(pose), 0.004),
            paper.step(t, &measured(pose), 0.004)
        );
        let law = |cfg: &Config| match PositionController::from_config(cfg).law {
            PaperLaw::Dob(d) => d.approach,
            PaperLaw::Smc(_) => unreachable!(),
        };
        assert_eq!(law(&cfg), None);
        cfg.robot.torque_limit_nm = Some(20.0);
        cfg.controller.approach_error_m = 0.3;
        assert_eq!(law(&cfg), Some(0.3));
    }

    /// `resume` keeps d̂_p through a gap in which the pose jumped: the next step reports the
    /// held estimate (without the resume, the jump is read as a disturbance); the same through
    /// `PositionController`.
    #[test]
    fn dob_resume_holds_the_estimate() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let dt = 0.004;
        let run_up = |pc: &mut PositionController| {
            let mut last = PositionOutput::default();
            for k in 0..30 {
                let t = k as f64 * dt;
                let pose = [0.7 + 0.5 * t, 1.2 - 0.3 * t, 0.1 * t];
                last = pc.step(
                    t,
                    &Measured {
                        pose,
                        wheel_speed: [1.0, 2.0],
                    },
                    dt,
                );
            }
            last
        };
        let mut pc = PositionController::from_config(&cfg);
        assert!(matches!(pc.law, PaperLaw::Dob(_)));
        let held = run_up(&mut pc).d_hat;
        assert!(held[0].abs() > 1e-3 && held[1].abs() > 1e-3, "{held:?}");
        let mut cold = pc.clone();
        pc.resume();
        let jumped = measured([0.2, 1.9, 0.5]);
        assert_eq!(pc.step(0.2, &jumped, 0.1).d_hat, held);
        let d = cold.step(0.2, &jumped, 0.1).d_hat;
        assert!(
            (d[0] - held[0]).abs() > 1e-2,
            "without resume: {d:?} vs {held:?}"
        );
    }

    /// Mode `crab` with the SMC law: `PositionController::resume` restarts the crab estimate's
    /// differences, so a pose jump across the gap is not read as a lateral velocity; the
    /// target is then the crab advance with the held α̂ and zero rate.
    #[test]
    fn smc_crab_resume_restarts_the_crab_differences() {
        let mut cfg = config(OuterMode::Crab, ControllerKind::Smc);
        // Without the lead and the on-track weight, so that the held α̂ is the filtered
        // direction itself.
        cfg.controller.crab.lead_filter_s = 0.0;
        cfg.controller.crab.fade_s = 0.0;
        let g = OuterGeometry::from_config(&cfg);
        let dt = 0.004;
        let mut pc = PositionController::from_config(&cfg);
        assert!(matches!(pc.law, PaperLaw::Smc(_)));
        // Drive along the heading (0) at 1 m/s while slipping left at 0.3 m/s.
        let mut pose = [0.7, 1.2, 0.0];
        let mut t = 0.0;
        for _ in 0..100 {
            pc.step(t, &measured(pose), dt);
            pose[0] += dt;
            pose[1] += 0.3 * dt;
            t += dt;
        }
        let held = match &pc.law {
            PaperLaw::Smc(c) => {
                let mut est = c.crab;
                est.update_in(pose, 0.0, 1.0).alpha
            }
            PaperLaw::Dob(_) => unreachable!(),
        };
        assert!((held - 0.3f64.atan()).abs() < 1e-6, "α̂ = {held}");
        let mut cold = pc.clone();
        pc.resume();
        let jumped = [pose[0] + 0.5, pose[1] + 0.2, 0.0];
        let out = pc.step(t, &measured(jumped), dt);
        let want = g.crab_target(
            &g.trajectory.sample(t),
            CrabAngle {
                alpha: held,
                rate: 0.0,
            },
        );
        assert_eq!(out.target, want.0);
        let other = cold.step(t, &measured(jumped), dt);
        assert_ne!(other.target, out.target, "without resume the jump moves α̂");
    }

    /// The rate limit: λ_max(M) = m11 + |m12| of SPEC §1's M (nominal), `accel_share · τ_max /
    /// λ_max` rad/s², each wheel clamped to the previous output ± max_rate·Δt, the first
    /// output and one without elapsed time passed through.
    #[test]
    fn rate_limit_from_the_torque_limit() {
        let mut cfg = Config::default();
        assert_eq!(RateLimit::from_config(&cfg), None);
        cfg.robot.torque_limit_nm = Some(2.0);
        cfg.controller.accel_share = 0.5;
        let (m_g, m_w, i_g, i_w, i_d, a, b, r) = (10.0, 2.0, 4.0, 0.1, 0.05, 0.2, 0.3, 0.15);
        let m11 = m_g * (r * r / 4.0 + a * a * r * r / (4.0 * b * b))
            + r * r / (4.0 * b * b) * (i_g + 2.0 * i_d)
            + 2.0 * m_w * r * r
            + i_w;
        let m12: f64 = m_g * (r * r / 4.0 - a * a * r * r / (4.0 * b * b))
            - r * r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        let want = 0.5 * 2.0 / (m11 + m12.abs());
        let mut rl = RateLimit::from_config(&cfg).unwrap();
        assert!(
            (rl.max_rate - want).abs() < 1e-12,
            "{} vs {want}",
            rl.max_rate
        );
        rl.max_rate = 100.0;
        assert_eq!(rl.apply([5.0, -5.0], 0.01), [5.0, -5.0], "first passes");
        assert_eq!(rl.apply([5.5, -5.5], 0.01), [5.5, -5.5], "within 1 rad/s");
        assert_eq!(
            rl.apply([9.0, -9.0], 0.01),
            [6.5, -6.5],
            "clamped, both signs"
        );
        assert_eq!(rl.apply([0.0, 0.0], 0.02), [4.5, -4.5]);
        assert_eq!(rl.apply([1.0, 2.0], 0.0), [1.0, 2.0], "no time: passed");
        assert_eq!(rl.apply([9.0, 9.0], f64::NAN), [9.0, 9.0]);
        assert_eq!(rl.apply([0.0, 0.0], 0.001), [8.9, 8.9]);
        // A change is scaled as a whole: (+4, +1) asked, 1 allowed → (+1, +0.25), the ratio
        // kept (per-wheel clamping would give (+1, +1) and lose the difference).
        let mut rl = RateLimit::from_config(&cfg).unwrap();
        rl.max_rate = 100.0;
        rl.apply([0.0, 0.0], 0.01);
        assert_eq!(rl.apply([4.0, 1.0], 0.01), [1.0, 0.25]);
        assert_eq!(rl.apply([1.0 - 8.0, 0.25 + 2.0], 0.01), [0.0, 0.5]);
    }

    /// `PositionController::step` is the law's step, rate-limited under a torque limit.
    #[test]
    fn position_controller_steps_the_law_then_limits() {
        let mut cfg = config(OuterMode::Lookahead, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
        let mut pc = PositionController::from_config(&cfg);
        assert!(pc.limit.is_none());
        let m = measured([1.5, 0.6, 0.4]);
        assert_eq!(pc.step(1.3, &m, 0.004), law.step(1.3, &m, 0.004));

        cfg.robot.torque_limit_nm = Some(1.0);
        let mut pc = PositionController::from_config(&cfg);
        let (mut gov, mut rl) = (pc.governor.unwrap(), pc.limit.unwrap());
        let max = rl.max_rate * 0.004;
        let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
        let (m1, m2) = (measured([0.7, 1.2, 0.0]), measured([0.2, 1.9, 2.0]));
        let first = pc.step(0.0, &m1, 0.004);
        gov.observe(&m1, 0.004);
        let want1 = rl.apply(gov.apply(law.step(0.0, &m1, 0.004).v_d), 0.004);
        assert_eq!(first.v_d, want1);
        let free = law.step(0.004, &m2, 0.004);
        let second = pc.step(0.004, &m2, 0.004);
        gov.observe(&m2, 0.004);
        let governed = gov.apply(free.v_d);
        assert!(gov.demand(free.v_d) > gov.budget, "the governor acts");
        assert_ne!(governed, free.v_d);
        let want2 = rl.apply(governed, 0.004);
        assert_eq!(second.v_d, want2);
        let step = (want2[0] - want1[0]).abs().max((want2[1] - want1[1]).abs());
        assert!(
            (step - max).abs() < 1e-12,
            "the rate limit acts: {step} vs {max}"
        );
        assert_eq!(second.e_p, free.e_p, "only v_d is limited");
        // resume restarts the governor's pose differences.
        pc.resume();
        assert_eq!(pc.governor.unwrap().estimates(), gov.estimates());
    }

    /// The crab advance: without α̂ it is the look-ahead advance; at full speed it is that
    /// advance rotated by −α̂ about D; below v0 the rotation is gone; and its derivative is
    /// exact (finite differences of the position along a varying α̂ with its rate), through
    /// the fade between v0 and `full_speed_mps` near the heart's cusps.
    #[test]
    fn crab_target_rotates_the_advance_and_its_derivative_is_exact() {
        let g = OuterGeometry {
            trajectory: Trajectory::heart(),
            ..geometry(OuterMode::Crab)
        };
        let zero = CrabAngle::default();
        let oval = Trajectory::oval().sample(0.9);
        assert_eq!(g.crab_target(&oval, zero), g.advanced_target(&oval));
        let alpha: f64 = 0.4;
        let (dp, _) = g.crab_target(&oval, CrabAngle { alpha, rate: 0.0 });
        let (adv, _) = g.advanced_target(&oval);
        let off = [adv[0] - oval.p[0], adv[1] - oval.p[1]];
        let (s, c) = (-alpha).sin_cos();
        let want = [
            oval.p[0] + c * off[0] - s * off[1],
            oval.p[1] + s * off[0] + c * off[1],
        ];
        assert!((dp[0] - want[0]).abs() < 1e-12 && (dp[1] - want[1]).abs() < 1e-12);
        let cusp = Trajectory::heart().sample(20.0);
        assert_eq!(
            g.crab_target(&cusp, CrabAngle { alpha, rate: 1.0 }),
            g.advanced_target(&cusp)
        );
        let a_of = |t: f64| CrabAngle {
            alpha: 0.3 * (2.0 * t).sin(),
            rate: 0.6 * (2.0 * t).cos(),
        };
        let mut faded = 0;
        for i in 0..400 {
            let t = 18.0 + i as f64 * 0.01;
            let speed = {
                let v = Trajectory::heart().sample(t).v;
                v[0].hypot(v[1])
            };
            if speed > g.v0 && speed < g.crab.full_speed_mps {
                faded += 1;
            }
            let hh = 1e-6;
            let (pa, _) = g.crab_target(&Trajectory::heart().sample(t - hh), a_of(t - hh));
            let (pb, _) = g.crab_target(&Trajectory::heart().sample(t + hh), a_of(t + hh));
            let (_, d) = g.crab_target(&Trajectory::heart().sample(t), a_of(t));
            for k in 0..2 {
                let fd = (pb[k] - pa[k]) / (2.0 * hh);
                assert!(
                    (fd - d[k]).abs() < 1e-4,
                    "t = {t}, k = {k}: {fd} vs {}",
                    d[k]
                );
            }
        }
        assert!(faded > 20, "the fade band was crossed ({faded} samples)");
    }

    /// The crab rotation's fade between v0 and `full_speed_mps`: at a reference speed between
    /// them the advance is rotated by −α̂·(|ẋ_D| − v0)/(full − v0) (its value; the derivative is
    /// checked above), and with `full_speed_mps` at or below v0 (which `validate` allows) the
    /// rotation is off up to v0 inclusive and full just above it, without a division by zero.
    #[test]
    fn crab_rotation_fades_linearly_and_survives_full_speed_below_v0() {
        let g = geometry(OuterMode::Crab);
        let (v0, full, l) = (g.v0, g.crab.full_speed_mps, g.lookahead_m);
        assert_eq!((v0, full, l), (0.2, 0.8, 0.1));
        let alpha = 0.4;
        let at = |g: &OuterGeometry, speed: f64| {
            let s = RefSample {
                p: [1.0, 2.0],
                v: [speed, 0.0],
                a: [0.3, -0.7],
            };
            let (dp, d_dot) = g.crab_target(&s, CrabAngle { alpha, rate: 0.0 });
            assert!(d_dot.iter().all(|x| x.is_finite()));
            // The advance is l along the path (+x), rotated: its angle is the rotation.
            let off = [dp[0] - 1.0, dp[1] - 2.0];
            assert!((off[0].hypot(off[1]) - l).abs() < 1e-12);
            off[1].atan2(off[0])
        };
        for speed in [0.35, 0.5, 0.65] {
            let want = -alpha * (speed - v0) / (full - v0);
            let got = at(&g, speed);
            assert!((got - want).abs() < 1e-12, "speed {speed}: {got} vs {want}");
        }
        assert!(
            (at(&g, 0.9) + alpha).abs() < 1e-12,
            "full above full_speed_mps"
        );
        let low = OuterGeometry {
            crab: msgs::config::CrabParams {
                full_speed_mps: 0.1,
                ..g.crab
            },
            ..g
        };
        assert_eq!(at(&low, v0), 0.0, "no rotation at v0 itself");
        assert!(
            (at(&low, v0 * 1.001) + alpha).abs() < 1e-12,
            "full just above v0"
        );
    }
}
