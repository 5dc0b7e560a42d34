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
//!    ahead is slower than the slip lets M follow (the `Planned` wrapper, `slip/entry.rs`).
//!
//! Cost. One libm sin_cos every 250 samples (in between (sin θ, cos θ) are rotated on by the
//! heading change with a Taylor series exact to the last bit), one exp when Δt changes, two
//! square roots and one division per step; the square roots of the rare cases (saturation, a
//! branch beyond 45°, the pull's stopping bound) are out of line, so the compiler does not
//! compute them speculatively on every step.

mod entry;
mod estimate;
mod math;
mod step;
#[cfg(test)]
mod tests;

pub use crate::Measured;
pub use entry::ENTRY;
use estimate::Lead;
use msgs::config::RobotParams;
pub use paths::RefSample;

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
        let c = msgs::robot::coeffs(robot);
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
}
