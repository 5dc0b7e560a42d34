//! `slip`: a position-loop (outer-loop) law for the slipping differential-drive robot of SPEC
//! §1–§2 that regulates a point ahead of M in the world frame, with the slip estimated from the
//! poses and the wheel odometry. Pure: no clock, no I/O, no allocation per step.
//!
//! Theory of operation (equation numbers are SPEC's).
//!
//! Kinematics (1): Ṁ = ϑ e1(θ) + η̇ e2(θ), θ̇ = ω, with e1 = (cos θ, sin θ), e2 = (−sin θ, cos θ),
//! ϑ = r(φ̇R + φ̇L)/2 + γ̄, ω = r(φ̇R − φ̇L)/(2b) + γ_ω, where γ̄ = (γ̇R + γ̇L)/2 is the forward
//! slip and γ_ω = (γ̇R − γ̇L)/(2b) the yaw slip.
//!
//! 1. Slip estimate. Over the interval since the previous sample, the pose difference gives M's
//!    mean world velocity; rotated into the body frame at the mid heading it is (ϑ, η̇), and
//!    θ's difference is ω. Subtracting the odometry (the measured wheel speeds, trapezoidal mean)
//!    leaves (γ̄, η̇, γ_ω). Each is low-passed (time constant τ_f) and its rate estimated from the
//!    filtered value; the output is advanced by the filter's ramp lag plus one sample (half an
//!    interval of measurement delay, half an interval of zero-order hold), so a slowly varying
//!    slip is estimated without lag. Deviation from SPEC §4: no disturbance observer (27); the
//!    slip enters (22)'s d_p directly, from the pose, not from d̂_p (SPEC §4 warns that α̂ from
//!    d̂_p closes an unstable loop; this estimate never sees the law's own target).
//! 2. Heading reference. Exact tracking (SPEC §8) needs e2(θ)·ẋ_D = η̇. The law asks it of the
//!    velocity it wants M to have, V = ẋ_D + sat(C·(D − M), v_app) (so that where the slip
//!    cannot be cancelled the heading still turns the slip towards D): the crab heading
//!    θ* = atan2(V) − asin(η̂/|V|) driving forward (s = +1), or atan2(V) − π + asin(η̂/|V|)
//!    driving backward (s = −1), asin's argument clipped to ±1 where |η̂| > |V| (there the slip
//!    is turned along V). Both are formed as unit vectors (sin β = q, cos β = √(1 − q²)): no
//!    atan2, no asin. The law keeps a continuous (never wrapped) heading reference θ_r: its rate
//!    is the analytic θ̇* = ψ̇ ∓ β̇ plus a pull k_h·δ to the branch (δ the angle to it), the
//!    pull no faster than a stop at the yaw-acceleration bound allows (√(2 ω̇_max |δ|)), the rate
//!    bounded by ω_lim (item 4) and its change by ω̇_max·Δt (ω̇_max = r·a_max/b, under a limit
//!    L at most hold_share·L·r/(b(m11 − m12)), the differential mode of (2)): θ_r is a heading
//!    the robot can follow. Branch: forward, except where the reference itself is within SPEC
//!    §8's margin of the slip (|η̂| > |ẋ_D|/1.05): there, where the branches meet (|q| → 1,
//!    within the hysteresis), the one that turns less (on the oval that is a constant heading),
//!    else the nearer one by the hysteresis. Backward drive needs more torque (the wheels turn
//!    faster against the forward slip; B·v of (2) makes the yaw mode unstable backwards), so a
//!    transient on a slip-feasible path never reverses the drive. Deviation from the existing
//!    `crab` mode: no wrap of any angle enters a difference, so no ±π step is ever taken.
//!    Where |η̂|/|V| comes within SPEC §8's margin of 1 the constraint e2(θ)·V = η̂ stops
//!    fixing θ (its sensitivity e1·V → 0): there the feedforward rate and the pull fade
//!    (smoothstep in |1 − q|) to the rate held from the last well-conditioned step, the lesser
//!    of the two branches' where the drive may reverse, so θ_r passes a meeting point of the
//!    branches on the continuation that turns less (on the oval, the constant heading).
//! 3. Point P = M + s·l·e1(θ) tracks D' = D + s·l·e1(θ_r) (SPEC §4's look-ahead, the advance
//!    rotated by the crab angle; not faded with the speed: θ_r is continuous even at a cusp);
//!    Ḋ' = ẋ_D + s·l·θ̇_r·e2(θ_r). Ṗ_des = Ḋ' + sat(C·e, v_app), e = D' − P, in the world frame.
//!    When s changes, P and D' both move by 2l along ±e1 (θ ≈ θ_r): e does not step.
//! 4. Body commands, from Ṗ = ϑ e1 + (η̇ + s·l·ω) e2: ϑ = e1·Ṗ_des, ω_P = s(e2·Ṗ_des − η̂)/l.
//!    Where the slip outruns V (|η̂|/|V| from 1/1.05 to 1) P's lateral error cannot be removed
//!    and ω_P would spin the robot (ω = −η̇/l): ω blends (smoothstep) to the heading loop
//!    ω_H = θ̇_r + k_h(θ_r − θ); so does it where |ω_P| exceeds ω_max (up to 2ω_max: far off
//!    the path P's geometry no longer holds). |ω| ≤ ω_lim; the wheel part is ϑ_w = ϑ − γ̄̂, ω_w = ω − γ̂_ω, and
//!    v_d = ((ϑ_w + bω_w)/r, (ϑ_w − bω_w)/r) inverts (1). ω_lim is ω_max, and under a torque
//!    limit L also hold_share·L / (b_coeff·max|φ̇| + c_coeff·|η̂|): the part of (2)'s holding
//!    torque that grows with the (true) yaw rate, B v and C η̇, stays within a share of L, so
//!    the law never asks for a yaw rate the motors cannot hold (the spin-up mechanism of B·v).
//! 5. v_d changes by at most a_max·Δt per step (the change scaled as a whole): a physical wheel
//!    acceleration, which bounds the start-up torque (v_d would otherwise step from rest).
//! 6. Under a torque limit, the stop planner ([`crate::cusp`]) takes over where the reference
//!    ahead is slower than the slip lets M follow (the `Planned` wrapper below).
//!
//! Cost. One libm sin_cos every 250 samples (in between (sin θ, cos θ) are rotated on by the
//! heading change with a Taylor series exact to the last bit), one exp when Δt changes, two
//! square roots and one division per step; the square roots of the rare cases (saturation, a
//! branch beyond 45°, the pull's stopping bound) are out of line, so the compiler does not
//! compute them speculatively on every step.

use crate::cusp::CuspPlanner;
use crate::law::api::{LawContext, LawEntry, LawError, PositionLaw};
use crate::trajectory::Trajectory;
pub use crate::Measured;
use crate::PositionOutput;
use msgs::config::{CuspParams, RobotParams};
use msgs::robot::DynamicsCoeffs;
pub use paths::RefSample;
use std::f64::consts::PI;

/// Every numeric key of the law (9), SI units; `stop_planner` (a switch) is the tenth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipParams {
    /// l, m: P's distance ahead of M. Smallest value that keeps P's lever for the yaw command
    /// well conditioned at 250 Hz (SPEC §4: 0.05 m diverged with the paper's law).
    pub lookahead_m: f64,
    /// τ_f, s: slip-estimate low-pass. Several outer samples (4 ms) to smooth the differences,
    /// far below the slip's 1 rad/s so the lead compensates it exactly.
    pub filter_s: f64,
    /// C, 1/s: position gain on e = D' − P. Below the inner loop's bandwidth (~L1 = 200 /s)
    /// and the estimate's (1/τ_f) by more than 10×.
    pub gain_per_s: f64,
    /// v_app, m/s: bound on |C·e|, the approach speed far off track (a fraction of the paths'
    /// speeds, so the start does not ask for violent motion). Measured on the quick fault
    /// campaign's three 250 ms start-up stalls of the velocity loop at 250 phases 1 ms apart,
    /// which can leave the robot 1.5 m off with 3 s to come back: 0.6 / 0.7 / 0.8 m/s pass 224 /
    /// 249 / 250; 0.8 cost the oval at 20 N·m its 30 mm max (36 mm), 0.7 keeps it (12 mm).
    pub approach_mps: f64,
    /// k_h, 1/s: the heading reference's pull to θ* beyond the feedforward rate, and the gain
    /// of the heading loop where the slip outruns V; fast against the path (so θ_r ≈ θ*), slow
    /// against the 250 Hz step.
    pub heading_gain_per_s: f64,
    /// ω_max, rad/s: bound on the yaw rate (commanded and of θ_r); above what the feasible
    /// paths' crab heading needs (a few rad/s), below a spin.
    pub yaw_rate_max_rad_s: f64,
    /// a_max, rad/s²: bound on v_d's rate; a physical wheel acceleration (about 225 N·m on the
    /// differential inertia m11 − m12 ≈ 0.9 kg·m² of the real robot), well above what tracking
    /// needs (tens of rad/s²). Also sets θ_r's yaw-acceleration bound r·a_max/b. Measured on
    /// the quick fault campaign's three 250 ms start-up stalls of the velocity loop at 250
    /// phases 1 ms apart: the wheels, coasting fast after a stall, must stop before the forward
    /// slip carries the robot off; 100 / 150 / 200 / 250 / 300 rad/s² pass 229 / 217 / 212 /
    /// 224 / 237 and the worst tracking delta is 61 / 87 / 74 / 51 / 41 mm (the landscape is
    /// chaotic). 300 costs the heart's tracking max its 20 mm target (21.6 mm); 250 keeps it
    /// (17.5 mm), with a peak torque of 320 N·m.
    pub wheel_accel_max: f64,
    /// Share of the torque limit for the yaw-rate dependent holding torque and for θ_r's yaw
    /// acceleration, (0, 1]: SPEC §8 leaves L/2 for corrections; the rest of (2)'s loads
    /// (Q γ̈, G η̈, τ_d) are a few N·m.
    pub hold_share: f64,
    /// rad: hysteresis of the branch choice (s), so that noise near the branches' meeting
    /// point does not toggle it.
    pub flip_margin_rad: f64,
}

/// The defaults (reasons at the fields).
impl SlipParams {
    pub const LOOKAHEAD_M: f64 = 0.1;
    pub const FILTER_S: f64 = 0.01;
    pub const GAIN_PER_S: f64 = 4.0;
    pub const APPROACH_MPS: f64 = 0.7;
    pub const HEADING_GAIN_PER_S: f64 = 30.0;
    pub const YAW_RATE_MAX_RAD_S: f64 = 6.0;
    pub const WHEEL_ACCEL_MAX: f64 = 250.0;
    pub const HOLD_SHARE: f64 = 0.6;
    pub const FLIP_MARGIN_RAD: f64 = 0.2;
}

impl Default for SlipParams {
    fn default() -> Self {
        SlipParams {
            lookahead_m: Self::LOOKAHEAD_M,
            filter_s: Self::FILTER_S,
            gain_per_s: Self::GAIN_PER_S,
            approach_mps: Self::APPROACH_MPS,
            heading_gain_per_s: Self::HEADING_GAIN_PER_S,
            yaw_rate_max_rad_s: Self::YAW_RATE_MAX_RAD_S,
            wheel_accel_max: Self::WHEEL_ACCEL_MAX,
            hold_share: Self::HOLD_SHARE,
            flip_margin_rad: Self::FLIP_MARGIN_RAD,
        }
    }
}

/// First-order low-pass with a rate estimate, output advanced by its own ramp lag.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Lead {
    x: f64,
    rate: f64,
    started: bool,
}

impl Lead {
    /// Feeds measurement z with smoothing factor α = 1 − e^{−Δt/τ_f} (`inv_dt` = 1/Δt).
    fn feed(&mut self, z: f64, alpha: f64, inv_dt: f64) {
        if !self.started {
            self.x = z;
            self.rate = 0.0;
            self.started = true;
            return;
        }
        let x_new = self.x + alpha * (z - self.x);
        self.rate += alpha * ((x_new - self.x) * inv_dt - self.rate);
        self.x = x_new;
    }

    /// The value advanced by `lead` s.
    fn value(&self, lead: f64) -> f64 {
        self.x + self.rate * lead
    }
}

/// x − 2π·round(x/2π), in [−π, π]; only ever applied to a difference of angles (one
/// comparison for the usual small difference, `round` only for a difference beyond ±3π).
fn wrap(x: f64) -> f64 {
    const TAU: f64 = 2.0 * PI;
    if x.abs() <= PI {
        x
    } else if x > PI && x <= 3.0 * PI {
        x - TAU
    } else if (-3.0 * PI..-PI).contains(&x) {
        x + TAU
    } else {
        x - TAU * (x / TAU).round()
    }
}

/// sin and cos of a small angle x: for |x| ≤ 0.05 rad (12 rad/s over a 4 ms step) the Taylor
/// series to x³ and x⁴ (errors below x⁵/120 = 3·10⁻⁹ relative, 3·10⁻¹¹ at the 0.02 rad of a
/// normal step), else libm.
fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= 0.05 {
        let x2 = x * x;
        (
            x * (1.0 - x2 * (1.0 / 6.0)),
            1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0)),
        )
    } else {
        x.sin_cos()
    }
}

/// sin and cos of x for |x| ≤ 0.05 rad to the last bit (Taylor to x⁷ and x⁸: error below
/// x⁹/9! ≈ 5·10⁻¹⁸), else libm.
fn exact_small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= 0.05 {
        let x2 = x * x;
        (
            x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)))),
            1.0 - x2
                * 0.5
                * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0) * (1.0 - x2 * (1.0 / 56.0)))),
        )
    } else {
        x.sin_cos()
    }
}

/// `v` scaled to the length `len` (`n2` = |v|²). Out of line and cold: the saturated case is
/// the exception, and inline the compiler computes its square root and division every step.
#[cold]
#[inline(never)]
fn scale_to(v: [f64; 2], len: f64, n2: f64) -> [f64; 2] {
    let k = len / n2.sqrt();
    [v[0] * k, v[1] * k]
}

/// The signed chord ±√(2(1 − c)) (sign of s) for an angle beyond 45° (cold, see [`scale_to`]).
#[cold]
#[inline(never)]
fn chord_far(c: f64, s: f64) -> f64 {
    (2.0 * (1.0 - c)).max(0.0).sqrt().copysign(s)
}

/// √x out of line (cold, see [`scale_to`]).
#[cold]
#[inline(never)]
fn root_cold(x: f64) -> f64 {
    x.sqrt()
}

/// Samples between two libm evaluations of (sin θ, cos θ); in between they are rotated on by
/// the (small) heading change, which costs a few multiplications instead of a sin_cos.
const TRIG_REFRESH: u32 = 250;

/// The previous sample: pose, wheel speeds, and (sin θ, cos θ) of its heading.
type PrevSample = ([f64; 3], [f64; 2], (f64, f64));

/// The law's state.
#[derive(Debug, Clone, Copy)]
pub struct SlipLaw {
    p: SlipParams,
    r: f64,
    b: f64,
    /// 1/r, 1/l (the step multiplies: no division on its critical path).
    inv_r: f64,
    inv_l: f64,
    b_coeff: f64,
    c_coeff: f64,
    limit: Option<f64>,
    /// θ_r's yaw acceleration bound, rad/s².
    yaw_accel: f64,
    /// cos of the branch hysteresis and of its double-angle partner (constants).
    cos_margin: f64,
    sin_margin: f64,
    /// Previous sample: pose, wheel speeds, and (sin θ, cos θ) of its heading.
    prev: Option<PrevSample>,
    /// Samples since (sin θ, cos θ) were last taken from libm.
    trig_age: u32,
    /// γ̄ (m/s), η̇ (m/s), γ_ω (rad/s).
    est: [Lead; 3],
    /// Δt the filter constants below are for, α = 1 − e^{−Δt/τ_f}, the output lead (s).
    filter_dt: f64,
    inv_dt: f64,
    alpha: f64,
    lead_s: f64,
    /// θ_r (continuous, rad), its rate in force (rad/s), and (cos θ_r, sin θ_r).
    theta_ref: Option<(f64, f64, [f64; 2])>,
    /// Drive direction s = ±1.
    s: f64,
    /// After a gap: the old θ_r, next to which the next step restarts θ_r at the measurement.
    rebase_heading: Option<f64>,
    /// The previous v_d (rate limit).
    v_prev: Option<[f64; 2]>,
    /// The branch's feedforward rate θ̇* at the last step where the crab constraint was well
    /// conditioned (|η̂|/|V| ≤ 1/1.05), rad/s: held across the zone where it is not.
    held_rate: f64,
}

/// SPEC §8's speed margin: a path is slip-feasible where |ẋ_D| ≥ 1.05 |η̇|. Below
/// 1/1.05 the law is the point-P law; between it and 1 it blends to the heading loop.
const FEASIBLE_Q: f64 = 1.0 / 1.05;

impl SlipLaw {
    /// A law for the nominal robot `robot`, under the actuator limit `torque_limit_nm` (N·m per
    /// wheel, none = unlimited).
    pub fn new(robot: &RobotParams, torque_limit_nm: Option<f64>, params: SlipParams) -> SlipLaw {
        let c = DynamicsCoeffs::new(robot);
        let (sin_margin, cos_margin) = params.flip_margin_rad.sin_cos();
        // θ_r's yaw acceleration: the wheels' a_max in opposition, r·a_max/b, and under a
        // limit L what the share `hold_share` of L gives the differential mode of (2),
        // ω̇ = r·τ/(b(m11 − m12)) (nominal M).
        let mut yaw_accel = robot.r * params.wheel_accel_max / robot.b;
        if let Some(lim) = torque_limit_nm {
            yaw_accel =
                yaw_accel.min(params.hold_share * lim * robot.r / (robot.b * (c.m11 - c.m12)));
        }
        SlipLaw {
            p: params,
            r: robot.r,
            b: robot.b,
            inv_r: 1.0 / robot.r,
            inv_l: 1.0 / params.lookahead_m,
            b_coeff: c.b_coeff,
            c_coeff: c.c_coeff,
            limit: torque_limit_nm,
            yaw_accel,
            cos_margin,
            sin_margin,
            prev: None,
            trig_age: 0,
            est: [Lead::default(); 3],
            filter_dt: f64::NAN,
            inv_dt: 0.0,
            alpha: 1.0,
            lead_s: 0.0,
            theta_ref: None,
            s: 1.0,
            rebase_heading: None,
            v_prev: None,
            held_rate: 0.0,
        }
    }

    /// The slip estimate (γ̄ m/s, η̇ m/s, γ_ω rad/s), lead included.
    pub fn slip_estimate(&self) -> [f64; 3] {
        [
            self.est[0].value(self.lead_s),
            self.est[1].value(self.lead_s),
            self.est[2].value(self.lead_s),
        ]
    }

    /// θ_r (rad) and its rate (rad/s).
    pub fn heading_ref(&self) -> (f64, f64) {
        self.theta_ref.map_or((0.0, 0.0), |(t, w, _)| (t, w))
    }

    /// The drive direction s (±1).
    pub fn direction(&self) -> f64 {
        self.s
    }

    /// After a gap: the next step takes no difference across it (the estimate keeps its value,
    /// its rate is dropped), and the rate limit restarts from the measured wheel speeds.
    pub fn resume(&mut self) {
        // The heading reference restarts from the heading measured at the next step (unwrapped
        // next to the old one, the drive direction kept): during a gap the slip turns the
        // robot (measured: 0.6 rad in 250 ms on the oval), and a reference left where it was
        // would make the law swing the robot back against its own motion.
        if let Some((th, _, _)) = self.theta_ref {
            self.rebase_heading = Some(th);
        }
        self.prev = None;
        for e in &mut self.est {
            e.rate = 0.0;
        }
        self.v_prev = None;
    }

    /// Step 1: the slip estimate from the pose and wheel-speed differences; `sc` = (sin θ,
    /// cos θ) of this sample's heading.
    /// `sc` = (sin θ, cos θ) of this sample's heading, `d_theta` the heading change since the
    /// previous sample (wrapped) and `mid` = (sin, cos) of the mid heading θ0 + Δθ/2.
    fn estimate(&mut self, m: &Measured, sc: (f64, f64), d_theta: f64, mid: (f64, f64), dt: f64) {
        if let Some((p0, w0, _)) = self.prev {
            if dt > 0.0 {
                if dt != self.filter_dt {
                    self.filter_dt = dt;
                    self.inv_dt = 1.0 / dt;
                    self.alpha = 1.0 - (-dt / self.p.filter_s).exp();
                    // Ramp lag of the low-pass, Δt(1 − α)/α, plus half a sample of measurement
                    // delay (the differences are interval means) and half a sample of hold.
                    self.lead_s = dt * (1.0 - self.alpha) / self.alpha + dt;
                }
                let (sm, cm) = mid;
                let inv_dt = self.inv_dt;
                let (vx, vy) = ((m.pose[0] - p0[0]) * inv_dt, (m.pose[1] - p0[1]) * inv_dt);
                // (1) in the body frame at the mid heading: forward ϑ and lateral η̇.
                let fwd = cm * vx + sm * vy;
                let lat = -sm * vx + cm * vy;
                let (wr, wl) = (
                    0.5 * (w0[0] + m.wheel_speed[0]),
                    0.5 * (w0[1] + m.wheel_speed[1]),
                );
                let odo_fwd = self.r * (wr + wl) / 2.0;
                let odo_yaw = self.r * (wr - wl) / (2.0 * self.b);
                let a = self.alpha;
                self.est[0].feed(fwd - odo_fwd, a, inv_dt);
                self.est[1].feed(lat, a, inv_dt);
                self.est[2].feed(d_theta * inv_dt - odo_yaw, a, inv_dt);
            }
        }
        self.prev = Some((m.pose, m.wheel_speed, sc));
    }

    /// One outer step: the reference at this sample, the measurement, Δt since the previous step
    /// (s, > 0). Returns v_d = (φ̇R, φ̇L), rad/s.
    pub fn step(&mut self, r: &RefSample, m: &Measured, dt: f64) -> [f64; 2] {
        let dt = if dt > 0.0 && dt.is_finite() { dt } else { 0.0 };
        let theta = m.pose[2];
        // (sin θ, cos θ): the previous sample's rotated by the heading change, refreshed from
        // libm every TRIG_REFRESH samples and whenever the change is not small.
        // The mid heading θ0 + Δθ/2 (for the estimate) is (sin θ0, cos θ0) rotated by Δθ/2,
        // and this heading the mid one rotated by Δθ/2 again.
        let (st, ct, d_theta, mid) = match self.prev {
            Some((p0, _, (s0, c0))) => {
                let d = wrap(theta - p0[2]);
                let (sh, ch) = exact_small_sin_cos(0.5 * d);
                let mid = (s0 * ch + c0 * sh, c0 * ch - s0 * sh);
                if self.trig_age < TRIG_REFRESH && d.abs() <= 0.1 {
                    self.trig_age += 1;
                    (mid.0 * ch + mid.1 * sh, mid.1 * ch - mid.0 * sh, d, mid)
                } else {
                    self.trig_age = 0;
                    let (st, ct) = theta.sin_cos();
                    (st, ct, d, mid)
                }
            }
            None => {
                self.trig_age = 0;
                let (st, ct) = theta.sin_cos();
                (st, ct, 0.0, (st, ct))
            }
        };
        self.estimate(m, (st, ct), d_theta, mid, dt);
        let [g_fwd, eta, g_yaw] = self.slip_estimate();
        let eta_rate = self.est[1].rate;
        let (e1, e2) = ([ct, st], [-st, ct]);
        let l = self.p.lookahead_m;
        let (c_gain, v_app) = (self.p.gain_per_s, self.p.approach_mps);
        let sat = |v: [f64; 2]| {
            let n2 = v[0] * v[0] + v[1] * v[1];
            if n2 > v_app * v_app {
                scale_to(v, v_app, n2)
            } else {
                v
            }
        };

        // The yaw-rate bound (item 4), from the wheel speeds now.
        let mut w_lim = self.p.yaw_rate_max_rad_s;
        if let Some(lim) = self.limit {
            let v_max = m.wheel_speed[0].abs().max(m.wheel_speed[1].abs());
            let load = self.b_coeff * v_max + self.c_coeff * eta.abs();
            if load * w_lim > self.p.hold_share * lim {
                w_lim = self.p.hold_share * lim / load;
            }
        }

        // Step 2: the heading reference θ_r, started at the measured heading; advanced by the
        // rate of the previous step over Δt.
        // The drive starts forward (the branch rule below reverses it where the reference is
        // slow and the backward branch is the nearer).
        if let Some(old) = self.rebase_heading.take() {
            self.theta_ref = Some((old + wrap(theta - old), 0.0, [ct, st]));
        }
        let (mut th_r, rate_prev, mut u_r) = self.theta_ref.unwrap_or_else(|| {
            self.s = 1.0;
            (theta, 0.0, [ct, st])
        });
        let turn = rate_prev * dt;
        if turn != 0.0 {
            th_r += turn;
            let (sn, cs) = small_sin_cos(turn);
            u_r = [u_r[0] * cs - u_r[1] * sn, u_r[0] * sn + u_r[1] * cs];
            let k = 0.5 * (3.0 - (u_r[0] * u_r[0] + u_r[1] * u_r[1])); // renormalise
            u_r = [u_r[0] * k, u_r[1] * k];
        }
        // The velocity M should have: the reference's plus the correction of M's own error
        // (the crab heading is taken for it, so that where the slip cannot be cancelled the
        // heading still turns the slip towards D).
        let fb_m = sat([c_gain * (r.p[0] - m.pose[0]), c_gain * (r.p[1] - m.pose[1])]);
        let vel = [r.v[0] + fb_m[0], r.v[1] + fb_m[1]];
        let speed2 = vel[0] * vel[0] + vel[1] * vel[1];
        let speed = speed2.sqrt();
        let mut q_abs = f64::INFINITY;
        let (delta, target_rate) = if speed2 > 1e-18 {
            // |V|·cos β = √(|V|² − η̂²) (0 where the slip outruns V), and one division for both
            // 1/|V| and 1/max(cos β, 0.1).
            let root = (speed2 - eta * eta).max(0.0).sqrt();
            let den = root.max(0.1 * speed);
            let inv = 1.0 / (speed * den);
            let inv_speed = den * inv;
            let inv_cb = speed2 * inv;
            let inv_speed2 = inv_speed * inv_speed;
            let c = [vel[0] * inv_speed, vel[1] * inv_speed];
            let q_raw = eta * inv_speed;
            q_abs = q_raw.abs();
            let q = q_raw.clamp(-1.0, 1.0);
            let cb = root * inv_speed;
            // Forward branch e1(ψ − β) = R(−β)ĉ, backward e1(ψ − π + β) = −R(β)ĉ; sin β = q.
            let u_f = [cb * c[0] + q * c[1], -q * c[0] + cb * c[1]];
            let cross = vel[0] * r.a[1] - vel[1] * r.a[0];
            let psi_rate = cross * inv_speed2;
            let q_rate = if q_abs < 1.0 {
                let speed_rate = (vel[0] * r.a[0] + vel[1] * r.a[1]) * inv_speed;
                (eta_rate * speed - eta * speed_rate) * inv_speed2
            } else {
                0.0
            };
            // β̇ = q̇/√(1 − q²), the denominator bounded (β̇ is finite where the branches meet
            // on a smooth solution, but the estimate's q̇ is not exactly 0 there).
            let beta_rate = q_rate * inv_cb;
            let (r_f, r_b) = (psi_rate - beta_rate, psi_rate + beta_rate);
            // Angles to θ_r as (cos, sin).
            let (cf, sf) = (
                u_r[0] * u_f[0] + u_r[1] * u_f[1],
                u_r[0] * u_f[1] - u_r[1] * u_f[0],
            );
            // Backward drive needs more torque (the wheels turn faster against the forward
            // slip, and (2)'s B·v makes the yaw mode unstable backwards), so the drive reverses
            // only where the reference itself is within SPEC §8's margin of the slip; there a
            // transient on a slip-feasible path never reverses it.
            let ref_speed2 = r.v[0] * r.v[0] + r.v[1] * r.v[1];
            let ref_slow = eta * eta > FEASIBLE_Q * FEASIBLE_Q * ref_speed2;
            // The pull uses the signed chord 2 sin(δ/2) = ±√(2(1 − cos δ)) for the angle δ
            // to the branch: δ to third order, monotonic up to π, and no atan2.
            // Where the branch is within 45° its sine is used instead (δ to second order).
            let chord = |c: f64, s: f64| {
                if c >= std::f64::consts::FRAC_1_SQRT_2 {
                    s
                } else {
                    chord_far(c, s)
                }
            };
            // The rate to hold across the ill-conditioned zone (below): the branch's own, or,
            // where the reference is slow and the drive may reverse, the lesser of the two. At
            // a meeting point each branch continues smoothly as the other (sin β = q rises to
            // 1 and falls back, so β̇ changes sign): θ_r carrying the lesser rate through it
            // lands on the continuation that turns less (on the oval the constant heading, not
            // the spin at −2 rad/s that is also a smooth solution).
            let hold = if ref_slow {
                if r_b.abs() < r_f.abs() {
                    r_b
                } else {
                    r_f
                }
            } else if self.s > 0.0 {
                r_f
            } else {
                r_b
            };
            let (delta, rate) = if self.s > 0.0 && !ref_slow {
                (chord(cf, sf), r_f)
            } else {
                let u_b = [-(cb * c[0] - q * c[1]), -(q * c[0] + cb * c[1])];
                let (cb_, sb) = (
                    u_r[0] * u_b[0] + u_r[1] * u_b[1],
                    u_r[0] * u_b[1] - u_r[1] * u_b[0],
                );
                // A branch is nearer by the margin when cos(angle + margin) > cos(other).
                let nearer = |c_new: f64, s_new: f64, c_old: f64| {
                    c_new * self.cos_margin - s_new.abs() * self.sin_margin > c_old
                };
                let meeting = u_f[0] * u_b[0] + u_f[1] * u_b[1] > self.cos_margin && ref_slow;
                if meeting {
                    // Where the branches meet, the one nearer θ_r. Their rates there are the
                    // ill-conditioned ones (below) and cannot choose; θ_r has carried the held
                    // rate through the zone, so the nearer branch is the smooth continuation of
                    // the heading the robot has. Measured on the oval at 20 N·m: choosing by
                    // the rates there (the one that turns less) switched families at every
                    // meeting point of the start-up, 0.7 m off and 10 s to settle (steady
                    // 1.9 / 26 mm); by θ_r the robot changes family once, where the held rate
                    // takes it (steady 1.2 / 12 mm).
                    self.s = if cf >= cb_ { 1.0 } else { -1.0 };
                } else if self.s > 0.0 && nearer(cb_, sb, cf) {
                    self.s = -1.0;
                } else if self.s < 0.0 && nearer(cf, sf, cb_) {
                    self.s = 1.0;
                }
                if self.s > 0.0 {
                    (chord(cf, sf), r_f)
                } else {
                    (chord(cb_, sb), r_b)
                }
            };
            // Where the slip comes within SPEC §8's margin of V the crab constraint
            // e2(θ)·V = η̂ loses its hold on θ (its sensitivity is e1·V = |V| cos β → 0): β̇ =
            // q̇/cos β is the ratio of two vanishing, noisy numbers, and the branch angle swings
            // with the estimate's last digits (measured on the oval: q peaks at 0.9992, not 1,
            // so the branches do not cross, the one in force turns away by 0.06 rad before the
            // other is taken; θ_r turned 0.1 rad off at every meeting point, 20 N·m of yaw
            // torque saturated, 67 mm lost). There both the rate and the pull fade (the same
            // smoothstep as the yaw command below, in |1 − q|, so that beyond q = 1, where the
            // heading that turns the slip along V is well defined again, they come back) to the
            // rate held from the last well-conditioned step: a first-order extrapolation of the
            // heading, which on a smooth solution passes the meeting point with a continuous
            // rate, on the continuation that turns less.
            if q_abs <= FEASIBLE_Q {
                self.held_rate = hold;
                (delta, rate)
            } else {
                let x = ((1.0 - q_abs).abs() / (1.0 - FEASIBLE_Q)).min(1.0);
                let g = x * x * (3.0 - 2.0 * x);
                (g * delta, g * rate + (1.0 - g) * self.held_rate)
            }
        } else {
            (0.0, 0.0)
        };
        let k_h = self.p.heading_gain_per_s;
        // The pull towards the branch: k_h·δ, but no faster than the yaw acceleration allows
        // to stop at it, √(2 ω̇_max |δ|); then θ̇_r is bounded in rate (ω_lim) and in change
        // (ω̇_max Δt), so that θ_r is a heading the robot can follow (a step in θ̇_r asks a yaw
        // torque step: measured at a heart cusp under 20 N·m, the heading lost θ_r by 1.4 rad).
        let d_abs = delta.abs();
        // (k_h|δ| ≤ √(2ω̇|δ|) ⇔ |δ| ≤ 2ω̇/k_h²: the usual small δ takes no square root.)
        let pull = if k_h * k_h * d_abs <= 2.0 * self.yaw_accel {
            k_h * d_abs
        } else {
            root_cold(2.0 * self.yaw_accel * d_abs)
        };
        let want = (target_rate + pull.copysign(delta)).clamp(-w_lim, w_lim);
        let dw = self.yaw_accel * dt;
        let th_r_rate = if self.theta_ref.is_some() {
            rate_prev + (want - rate_prev).clamp(-dw, dw)
        } else {
            want
        };
        self.theta_ref = Some((th_r, th_r_rate, u_r));
        let s = self.s;

        // Step 3: D' and Ḋ' (look-ahead along the crab heading), P, and Ṗ_des.
        let dp = [r.p[0] + s * l * u_r[0], r.p[1] + s * l * u_r[1]];
        let dp_dot = [
            r.v[0] - s * l * th_r_rate * u_r[1],
            r.v[1] + s * l * th_r_rate * u_r[0],
        ];
        let pp = [m.pose[0] + s * l * ct, m.pose[1] + s * l * st];
        let fb = sat([c_gain * (dp[0] - pp[0]), c_gain * (dp[1] - pp[1])]);
        let pd = [dp_dot[0] + fb[0], dp_dot[1] + fb[1]];

        // Step 4: body commands from Ṗ = ϑ e1 + (η̇ + s·l·ω) e2, then (1) inverted. Where the
        // slip outruns the wanted velocity (|η̂| > |V|/1.05) P's lateral error cannot be
        // removed and its yaw command would spin the robot: the command blends (smoothstep)
        // to the heading loop θ̇_r + k_h(θ_r − θ).
        let fwd = e1[0] * pd[0] + e1[1] * pd[1];
        let w_p = s * (e2[0] * pd[0] + e2[1] * pd[1] - eta) * self.inv_l;
        // Likewise where the point-P law asks for more than ω_max (far off the path, after a
        // stall: P's lateral error over l), its geometry no longer holds (P cannot be swung
        // onto D' within the bound, and the saturated command spins the robot about M, as
        // measured after three 250 ms stalls of the velocity loop on the oval: 6 rad/s held
        // for a second, 1.7 m off): from ω_max to 2ω_max it blends to the heading loop, whose
        // θ_r turns M's velocity along V, towards D, within ω_max and ω̇_max.
        let w_max = self.p.yaw_rate_max_rad_s;
        let x_sat = (2.0 - w_p.abs() / w_max).clamp(0.0, 1.0);
        let x_q = if q_abs <= FEASIBLE_Q {
            1.0
        } else {
            ((1.0 - q_abs) / (1.0 - FEASIBLE_Q)).clamp(0.0, 1.0)
        };
        let x = x_sat.min(x_q);
        let omega = if x >= 1.0 {
            w_p
        } else {
            let w_h = th_r_rate + k_h * wrap(th_r - theta);
            let lam = x * x * (3.0 - 2.0 * x);
            lam * w_p + (1.0 - lam) * w_h
        }
        .clamp(-w_lim, w_lim);
        let fwd_w = fwd - g_fwd;
        let yaw_w = omega - g_yaw;
        let v = [
            (fwd_w + self.b * yaw_w) * self.inv_r,
            (fwd_w - self.b * yaw_w) * self.inv_r,
        ];

        // Step 5: the rate limit.
        let prev = self.v_prev.unwrap_or(m.wheel_speed);
        let max = self.p.wheel_accel_max * dt;
        let d = [v[0] - prev[0], v[1] - prev[1]];
        let big = d[0].abs().max(d[1].abs());
        let k = if big > max { max / big } else { 1.0 };
        let out = [prev[0] + k * d[0], prev[1] + k * d[1]];
        self.v_prev = Some(out);
        out
    }
}

/// The registry's entry: `controller.law = "slip"`, keys in `[controller.slip]`.
pub const ENTRY: LawEntry = LawEntry {
    name: "slip",
    summary: "the default: crab heading from the slip measured by the poses, point ahead in the world frame (beyond the paper)",
    build,
};

fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    let s = &mut ctx.section;
    let pos = |x: f64| x > 0.0;
    let p = SlipParams {
        lookahead_m: s.f64("lookahead_m", SlipParams::LOOKAHEAD_M, pos, "> 0")?,
        filter_s: s.f64("filter_s", SlipParams::FILTER_S, pos, "> 0")?,
        gain_per_s: s.f64("gain_per_s", SlipParams::GAIN_PER_S, pos, "> 0")?,
        approach_mps: s.f64("approach_mps", SlipParams::APPROACH_MPS, pos, "> 0")?,
        heading_gain_per_s: s.f64(
            "heading_gain_per_s",
            SlipParams::HEADING_GAIN_PER_S,
            pos,
            "> 0",
        )?,
        yaw_rate_max_rad_s: s.f64(
            "yaw_rate_max_rad_s",
            SlipParams::YAW_RATE_MAX_RAD_S,
            pos,
            "> 0",
        )?,
        wheel_accel_max: s.f64(
            "wheel_accel_max_rad_s2",
            SlipParams::WHEEL_ACCEL_MAX,
            pos,
            "> 0",
        )?,
        hold_share: s.f64(
            "hold_share",
            SlipParams::HOLD_SHARE,
            |x| x > 0.0 && x <= 1.0,
            "in (0, 1]",
        )?,
        flip_margin_rad: s.f64(
            "flip_margin_rad",
            SlipParams::FLIP_MARGIN_RAD,
            |x| (0.0..1.5).contains(&x),
            "in [0, 1.5)",
        )?,
    };
    let stop_planner = s.bool("stop_planner", true)?;
    ctx.section.finish()?;
    let cfg = ctx.cfg;
    let law = SlipLaw::new(&cfg.robot, cfg.robot.torque_limit_nm, p);
    // The stop planner at its own constants (`CuspParams::default()`, documented in
    // `cusp.rs`): `[controller.cusp]` tunes the `crab` law's copy, and the default law keeps
    // to its own keys.
    let planner = (stop_planner && cfg.robot.torque_limit_nm.is_some()).then(|| {
        CuspPlanner::new(
            CuspParams::default(),
            Trajectory::of(cfg),
            cfg.robot,
            cfg.robot.torque_limit_nm,
        )
    });
    Ok(Box::new(Planned { law, planner }))
}

/// The law with, under a torque limit, the stop planner ([`crate::cusp`]): where the reference
/// ahead slows below what the slip lets M follow (a stop, a cusp, a turn on the spot), no
/// law that regulates a point near M can keep it on D within a motor's torque (the yaw rate it
/// asks is |η̇|/l); the planner plans M's motion over the next seconds instead, from the slip
/// measured so far, and hands back once the reference is fast again. Measured on the heart at
/// 20 N·m: 0.29 m max within ±2 s of the cusps and 35 mm after them, against 1.45 m and 2.54 m
/// without it (`--set controller.slip.stop_planner=false`).
struct Planned {
    law: SlipLaw,
    planner: Option<CuspPlanner>,
}

impl PositionLaw for Planned {
    fn step(&mut self, t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        let mut o = PositionLaw::step(&mut self.law, t, r, m, dt);
        if let Some(p) = &mut self.planner {
            let was = p.active();
            if let Some(v) = p.step(t, m.pose, m.wheel_speed, dt, o.v_d) {
                // The law steps all along (its slip estimate stays current); its rate limit
                // continues from the planner's command.
                o.v_d = v;
                self.law.v_prev = Some(v);
            } else if was {
                // Handed back: the heading reference restarts at the measured heading, as
                // after a gap (the planner has turned the robot its own way).
                self.law.resume();
            }
        }
        o
    }

    fn resume(&mut self) {
        self.law.resume();
        if let Some(p) = &mut self.planner {
            p.resume();
        }
    }
}

impl PositionLaw for SlipLaw {
    fn step(&mut self, _t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        let v_d = SlipLaw::step(self, r, m, dt);
        let (st, ct) = m.pose[2].sin_cos();
        let e = [r.p[0] - m.pose[0], r.p[1] - m.pose[1]];
        let [g_fwd, eta, _] = self.slip_estimate();
        PositionOutput {
            v_d,
            desired: r.p,
            target: r.p,
            e_p: [ct * e[0] + st * e[1], -st * e[0] + ct * e[1]],
            d_hat: [g_fwd, eta],
        }
    }

    fn resume(&mut self) {
        SlipLaw::resume(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> RobotParams {
        RobotParams::default()
    }

    /// Kinematics (1) with constant body velocities, integrated exactly (circular arc).
    fn advance(pose: [f64; 3], fwd: f64, lat: f64, w: f64, dt: f64) -> [f64; 3] {
        // Integrate in small steps (RK-free: exact for constant ω via substeps).
        let n = 1000;
        let h = dt / n as f64;
        let mut p = pose;
        for _ in 0..n {
            let th = p[2] + 0.5 * w * h;
            let (s, c) = th.sin_cos();
            p[0] += (fwd * c - lat * s) * h;
            p[1] += (fwd * s + lat * c) * h;
            p[2] += w * h;
        }
        p
    }

    /// No slip, M on D facing the tangent, wheels at the reference's own speeds: v_d is the
    /// kinematic wheel speeds of the reference, (|ẋ_D| ± bψ̇)/r.
    #[test]
    fn no_slip_exact_start_gives_kinematic_wheel_speeds() {
        let rp = robot();
        // A circle of radius 2 at 1.5 m/s, counter-clockwise, at its start point (2, 0).
        let (rad, v) = (2.0, 1.5);
        let r = RefSample {
            p: [rad, 0.0],
            v: [0.0, v],
            a: [-v * v / rad, 0.0],
        };
        let psi_rate = v / rad;
        let want = [(v + rp.b * psi_rate) / rp.r, (v - rp.b * psi_rate) / rp.r];
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let m = Measured {
            pose: [rad, 0.0, PI / 2.0],
            wheel_speed: want,
        };
        let got = law.step(&r, &m, 0.004);
        assert!(
            (got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9,
            "{got:?} vs {want:?}"
        );
        assert_eq!(law.direction(), 1.0);
    }

    /// A known constant slip (γ̄, η̇, γ_ω) is recovered from the poses and wheel speeds.
    #[test]
    fn estimator_recovers_a_constant_slip() {
        let rp = robot();
        let (g_fwd, eta, g_yaw) = (0.7, -0.4, 0.3);
        let wheels = [5.0, 3.0];
        let odo_fwd = rp.r * (wheels[0] + wheels[1]) / 2.0;
        let odo_yaw = rp.r * (wheels[0] - wheels[1]) / (2.0 * rp.b);
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let mut pose = [0.3, -0.2, 3.0]; // near +π: the heading wraps on the way
        let r = RefSample {
            p: [0.0, 0.0],
            v: [1.0, 0.0],
            a: [0.0, 0.0],
        };
        let dt = 0.004;
        for _ in 0..200 {
            law.step(
                &r,
                &Measured {
                    pose: [pose[0], pose[1], wrap(pose[2])],
                    wheel_speed: wheels,
                },
                dt,
            );
            pose = advance(pose, odo_fwd + g_fwd, eta, odo_yaw + g_yaw, dt);
        }
        let est = law.slip_estimate();
        assert!((est[0] - g_fwd).abs() < 1e-4, "{est:?}");
        assert!((est[1] - eta).abs() < 1e-4, "{est:?}");
        assert!((est[2] - g_yaw).abs() < 1e-4, "{est:?}");
    }

    /// Signs: the robot at rest 0.3 m to the right of a reference going +x at 1 m/s, no slip:
    /// it drives forward and turns left (ω > 0: φ̇R > φ̇L).
    #[test]
    fn off_to_the_right_it_turns_left_and_drives_forward() {
        let rp = robot();
        let p = SlipParams {
            wheel_accel_max: 1e9,
            ..Default::default()
        };
        let mut law = SlipLaw::new(&rp, None, p);
        let r = RefSample {
            p: [0.0, 0.0],
            v: [1.0, 0.0],
            a: [0.0, 0.0],
        };
        let v = law.step(
            &r,
            &Measured {
                pose: [0.0, -0.3, 0.0],
                wheel_speed: [0.0; 2],
            },
            0.004,
        );
        assert!(v[0] > v[1], "{v:?}");
        assert!(v[0] + v[1] > 0.0, "{v:?}");
    }

    /// Closed loop on the kinematics (1) with an ideal inner loop (wheels = v_d) and a constant
    /// slip (γ̄, η̇, γ_ω), the lateral slip to the left: on a straight +x reference at 1 m/s the
    /// robot takes the crab heading to the right, θ = −asin(η̇/|ẋ_D|), and M converges onto D.
    #[test]
    fn constant_slip_closed_loop_takes_the_crab_heading_and_converges() {
        let rp = robot();
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let (g_fwd, eta, g_yaw) = (0.3, 0.5, 0.2);
        let dt = 0.004;
        let v_ref = 1.0;
        let mut pose = [0.0, 0.05, 0.0];
        let mut err = 0.0;
        let mut wheels = [0.0; 2];
        for k in 0..1000 {
            let t = k as f64 * dt;
            let r = RefSample {
                p: [v_ref * t, 0.0],
                v: [v_ref, 0.0],
                a: [0.0; 2],
            };
            err = (r.p[0] - pose[0]).hypot(r.p[1] - pose[1]);
            let w = law.step(
                &r,
                &Measured {
                    pose,
                    wheel_speed: wheels,
                },
                dt,
            );
            wheels = w;
            let fwd = rp.r * (w[0] + w[1]) / 2.0 + g_fwd;
            let yaw = rp.r * (w[0] - w[1]) / (2.0 * rp.b) + g_yaw;
            pose = advance(pose, fwd, eta, yaw, dt);
        }
        let crab = -(eta / v_ref).asin();
        assert!(err < 1e-3, "|D − M| = {err}");
        assert!(
            (pose[2] - crab).abs() < 0.01,
            "θ = {}, crab {crab}",
            pose[2]
        );
        let (th_r, _) = law.heading_ref();
        assert!((th_r - crab).abs() < 0.01, "θ_r = {th_r}");
        assert_eq!(law.direction(), 1.0);
    }

    /// The paper's oval under its slip, kinematically (the wheels do what v_d says): exact
    /// tracking holds the heading constant at π while the drive reverses twice a lap, at the
    /// points where the lateral slip is as fast as the path (|η̇| = |ẋ_D| = 1 m/s, sin β → 1).
    /// Started on that solution just before such a point (where the reference is slower than
    /// the slip's margin, so the law may take the backward branch it is on), the law keeps it
    /// through the next three: θ within 30 mrad of π (measured 15 mrad; with β̇ = q̇/cos β
    /// clipped there and the branch chosen by those rates, 74 mrad) and M within 2 mm of D.
    #[test]
    fn the_oval_passes_its_drive_reversals_on_the_constant_heading() {
        let rp = robot();
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let dt = 0.004;
        let t0 = 1.4;
        let reference = |t: f64| RefSample {
            p: [1.0 + t.sin(), t.cos()],
            v: [t.cos(), -t.sin()],
            a: [-t.sin(), -t.cos()],
        };
        let slip = |t: f64| {
            let (s, c) = t.sin_cos();
            (1.0 + 0.5 * (s + c), s, (s - c) / (2.0 * rp.b))
        };
        // On the solution: θ = π, M = D, the wheels at ϑ = −cos t, ω = 0 by (1) inverted.
        let (g, _, gw) = slip(t0);
        let fwd = -t0.cos() - g;
        let yaw = -gw;
        let mut wheels = [(fwd + rp.b * yaw) / rp.r, (fwd - rp.b * yaw) / rp.r];
        let mut pose = [1.0 + t0.sin(), t0.cos(), PI];
        let (mut worst_th, mut worst_e) = (0.0_f64, 0.0_f64);
        let steps = (4.0 * PI / dt) as usize;
        for k in 0..steps {
            let t = t0 + k as f64 * dt;
            let r = reference(t);
            if t > t0 + 1.0 {
                worst_e = worst_e.max((r.p[0] - pose[0]).hypot(r.p[1] - pose[1]));
                worst_th = worst_th.max((pose[2] - PI).abs());
            }
            let w = law.step(
                &r,
                &Measured {
                    pose,
                    wheel_speed: wheels,
                },
                dt,
            );
            wheels = w;
            let (g, eta, gw) = slip(t + 0.5 * dt);
            let fwd = rp.r * (w[0] + w[1]) / 2.0 + g;
            let yaw = rp.r * (w[0] - w[1]) / (2.0 * rp.b) + gw;
            pose = advance(pose, fwd, eta, yaw, dt);
        }
        assert!(worst_th < 0.03, "θ left π by {worst_th} rad");
        assert!(worst_e < 2e-3, "|D − M| reached {worst_e} m");
    }

    /// The rate limit bounds the change of v_d per step, from the measured wheel speeds.
    #[test]
    fn v_d_is_rate_limited_from_rest() {
        let rp = robot();
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let r = RefSample {
            p: [1.0, 0.0],
            v: [2.0, 0.0],
            a: [0.0; 2],
        };
        let v = law.step(
            &r,
            &Measured {
                pose: [0.0, 0.0, 0.0],
                wheel_speed: [0.0; 2],
            },
            0.004,
        );
        let max = SlipParams::WHEEL_ACCEL_MAX * 0.004;
        assert!(
            v[0].abs() <= max + 1e-12 && v[1].abs() <= max + 1e-12,
            "{v:?}"
        );
    }
    /// A measured heading that wraps (θ reported in (−π, π], crossing ±π) gives the same v_d as
    /// the continuous one: no angle wrap ever enters a difference as a 2π step.
    #[test]
    fn a_wrapped_heading_gives_the_same_commands_as_a_continuous_one() {
        let rp = robot();
        let mut cont = SlipLaw::new(&rp, None, SlipParams::default());
        let mut wrapped = SlipLaw::new(&rp, None, SlipParams::default());
        let dt = 0.004;
        // A circle of radius 2 at 1.5 m/s, started where the heading is near π.
        let (rad, v) = (2.0, 1.5);
        let w = v / rad;
        let mut worst: f64 = 0.0;
        for k in 0..500 {
            let t = k as f64 * dt;
            let ph = PI / 2.0 - 0.3 + w * t;
            let r = RefSample {
                p: [rad * ph.cos(), rad * ph.sin()],
                v: [-v * ph.sin(), v * ph.cos()],
                a: [-v * w * ph.cos(), -v * w * ph.sin()],
            };
            let th = ph + PI / 2.0; // passes π at t = 0.3/w = 0.4 s
            let wheels = [(v + rp.b * w) / rp.r, (v - rp.b * w) / rp.r];
            let a = cont.step(
                &r,
                &Measured {
                    pose: [r.p[0], r.p[1], th],
                    wheel_speed: wheels,
                },
                dt,
            );
            let b = wrapped.step(
                &r,
                &Measured {
                    pose: [r.p[0], r.p[1], wrap(th)],
                    wheel_speed: wheels,
                },
                dt,
            );
            worst = worst.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
        }
        assert!(worst < 1e-6, "v_d differs by {worst} rad/s");
    }

    /// After `resume`, a pose that jumped during the gap is not read as a velocity: the slip
    /// estimate is the one held before the gap.
    #[test]
    fn resume_takes_no_difference_across_the_gap() {
        let rp = robot();
        let mut law = SlipLaw::new(&rp, None, SlipParams::default());
        let r = RefSample {
            p: [0.0, 0.0],
            v: [1.0, 0.0],
            a: [0.0; 2],
        };
        let dt = 0.004;
        let mut pose = [0.0, 0.0, 0.0];
        for _ in 0..100 {
            law.step(
                &r,
                &Measured {
                    pose,
                    wheel_speed: [0.0; 2],
                },
                dt,
            );
            pose = advance(pose, 0.5, 0.2, 0.0, dt);
        }
        let before = law.slip_estimate();
        law.resume();
        pose[0] += 0.3; // moved during the gap
        law.step(
            &r,
            &Measured {
                pose,
                wheel_speed: [0.0; 2],
            },
            0.1,
        );
        let after = law.slip_estimate();
        for i in 0..3 {
            assert!(
                (after[i] - before[i]).abs() < 1e-3,
                "{before:?} → {after:?}"
            );
        }
    }
}
