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
mod paper;
pub mod pid;
pub mod plan;
pub mod slip;
pub mod task;
#[cfg(test)]
mod test_support;

pub use law::PositionLaw;
pub mod trajectory;

pub use governor::HoldGovernor;
pub use paper::{DobPosition, OuterGeometry, PaperLaw, PositionController, RateLimit, SmcPosition};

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
