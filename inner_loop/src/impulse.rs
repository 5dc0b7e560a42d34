//! The torque step that (19) makes when the reference v_d steps.
//!
//! Theory of operation (SPEC §3). The DOB law is `τ = (B − M C1) e_v − M d̂_v` (19) with
//! `d̂_v = z_v + L1 e_v` (20). The outer loop holds v_d between its ticks, so at an outer tick
//! v_d steps by Δv_d while the wheel speeds v and the observer state z_v have not moved: e_v
//! steps by −Δv_d and d̂_v by −L1 Δv_d, and τ steps by `M (L1 + C1) Δv_d − B Δv_d`. With the
//! paper's L1 = 200 the first term dominates (B is proportional to the yaw rate), so
//! [`torque_step_nm`] returns its largest wheel component `‖M (L1 + C1) Δv_d‖∞`, with the
//! nominal M of SPEC §1. It uses the continuous gain L1; the discrete observer
//! (`msgs::observer`) uses K = (1 − e^{−L1 Δt})/Δt ≤ L1 in its place, so the step it actually
//! makes is slightly smaller at long inner steps. Pure: no state, no I/O, no allocation.

use msgs::robot::DynamicsCoeffs;

/// `‖M (L1 + C1) Δv_d‖∞`, N·m: the largest wheel torque step (19) makes when v_d steps by
/// `dv_d` (rad/s), for the nominal M of `m` and the gains `l1`, `c1` (1/s).
pub fn torque_step_nm(m: &DynamicsCoeffs, l1: f64, c1: f64, dv_d: [f64; 2]) -> f64 {
    let gain = l1 + c1;
    // (19): M (L1 + C1) Δv_d, M = [[m11, m12], [m12, m11]].
    let right = gain * (m.m11 * dv_d[0] + m.m12 * dv_d[1]);
    let left = gain * (m.m12 * dv_d[0] + m.m11 * dv_d[1]);
    right.abs().max(left.abs())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DobVelocity;
    use msgs::config::RobotParams;

    #[test]
    fn no_step_no_torque_step() {
        let m = msgs::robot::coeffs(&RobotParams::default());
        assert_eq!(torque_step_nm(&m, 200.0, 2.0, [0.0, 0.0]), 0.0);
    }

    #[test]
    fn is_the_larger_component_of_m_times_the_step() {
        let m = msgs::robot::coeffs(&RobotParams::default());
        let dv = [0.5, -2.0];
        let right = 202.0 * (m.m11 * 0.5 - m.m12 * 2.0);
        let left = 202.0 * (m.m12 * 0.5 - m.m11 * 2.0);
        let want = right.abs().max(left.abs());
        assert!((torque_step_nm(&m, 200.0, 2.0, dv) - want).abs() <= 1e-12 * want);
    }

    /// The DOB law itself, at rest (B = 0) and with a short step (K → L1): its torque jumps by
    /// the prediction when v_d steps.
    #[test]
    fn matches_the_dob_law() {
        let params = RobotParams::default();
        let (c1, l1) = (2.0, 200.0);
        let mut ctl = DobVelocity::new(params, c1, l1, None);
        let before = ctl.step([0.0, 0.0], [0.0, 0.0], 1e-6);
        let dv = [1.5, 0.4];
        let after = ctl.step([0.0, 0.0], dv, 1e-6);
        let jump = (after.tau[0] - before.tau[0])
            .abs()
            .max((after.tau[1] - before.tau[1]).abs());
        let pred = torque_step_nm(&msgs::robot::coeffs(&params), l1, c1, dv);
        assert!(
            (jump - pred).abs() < 1e-3 * pred,
            "torque step {jump} N·m, predicted {pred} N·m"
        );
    }
}
