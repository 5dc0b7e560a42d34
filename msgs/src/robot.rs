//! Coefficients of the robot's dynamics (2), SPEC §1, derived from [`RobotParams`].
//!
//! They live in the contract crate because two sides need them: the plant (with the true, i.e.
//! uncertain, parameters) and the velocity controllers (with the nominal ones), and those crates
//! must not depend on each other. Plain arithmetic, no allocation.

use crate::config::RobotParams;

/// Constant coefficients of (2): M's m11, m12, `b_coeff`, Q's q1, q2, `c_coeff`, `g_coeff` (and
/// r, b). The ω-dependent terms are `B = b_coeff·ω·[[0, 1], [−1, 0]]` and
/// `C = c_coeff·ω·(1, 1)`. The type is the feasibility check's: SPEC §1 is evaluated once, in
/// [`paths::check::Dynamics::of`] (the check needs it too, and `paths` cannot see this crate).
pub type DynamicsCoeffs = paths::check::Dynamics;

/// The coefficients of (2) for the parameters `p` (SPEC §1).
pub fn coeffs(p: &RobotParams) -> DynamicsCoeffs {
    paths::check::Dynamics::of(&p.body())
}

/// Yaw rate the wheels alone would give (no slip): ω = r(φ̇R − φ̇L)/(2b), rad/s.
pub fn wheel_yaw_rate(p: &RobotParams, w_r: f64, w_l: f64) -> f64 {
    p.r * (w_r - w_l) / (2.0 * p.b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_and_wheel_yaw_rate() {
        let p = RobotParams::default();
        let c = coeffs(&p);
        assert_eq!((c.r, c.b), (p.r, p.b));
        // ω = r(φ̇R − φ̇L)/(2b) = 0.15·(5 − 2)/0.6
        assert!((wheel_yaw_rate(&p, 5.0, 2.0) - 0.75).abs() < 1e-15);
        assert!((wheel_yaw_rate(&p, 2.0, 5.0) + 0.75).abs() < 1e-15);
    }

    #[test]
    fn nominal_mass_matrix_matches_spec() {
        let c = coeffs(&RobotParams::default());
        assert!((c.m11 - 0.5275).abs() < 1e-4, "m11 = {}", c.m11);
        assert!((c.m12 + 0.225).abs() < 1e-4, "m12 = {}", c.m12);
    }
}
