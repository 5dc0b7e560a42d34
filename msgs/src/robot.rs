//! Coefficients of the robot's dynamics (2), SPEC §1, derived from [`RobotParams`].
//!
//! They live in the contract crate because two sides need them: the plant (with the true, i.e.
//! uncertain, parameters) and the velocity controllers (with the nominal ones), and those crates
//! must not depend on each other. Plain arithmetic, no allocation.

use crate::config::RobotParams;

/// Constant coefficients of (2). The ω-dependent terms are `B = b_coeff·ω·[[0, 1], [−1, 0]]` and
/// `C = c_coeff·ω·(1, 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsCoeffs {
    /// m11 of M, kg·m² (with correction §7.1: a² r²/(4b²), not a r²/(4b²)).
    pub m11: f64,
    /// m12 of M, kg·m².
    pub m12: f64,
    /// mG r²/(2b), the factor of ω in B, kg·m².
    pub b_coeff: f64,
    /// Q1 of Q, kg·m.
    pub q1: f64,
    /// Q2 of Q, kg·m.
    pub q2: f64,
    /// mG r/2, the factor of ω in C, kg·m.
    pub c_coeff: f64,
    /// mG a r/(2b), G = g_coeff·(1, −1), kg·m.
    pub g_coeff: f64,
}

impl DynamicsCoeffs {
    /// Evaluates SPEC §1 for the given parameters.
    pub fn new(p: &RobotParams) -> Self {
        // SPEC §1 is evaluated once, in `paths::check::Dynamics::of` (the feasibility check
        // needs it too, and `paths` cannot see this crate).
        let d = paths::check::Dynamics::of(&paths::check::Robot {
            m_g: p.m_g,
            m_w: p.m_w,
            i_g: p.i_g,
            i_w: p.i_w,
            i_d: p.i_d,
            a: p.a,
            b: p.b,
            r: p.r,
        });
        DynamicsCoeffs {
            m11: d.m11,
            m12: d.m12,
            b_coeff: d.b_coeff,
            q1: d.q1,
            q2: d.q2,
            c_coeff: d.c_coeff,
            g_coeff: d.g_coeff,
        }
    }

    /// M as a row-major 2×2 array.
    pub fn mass_matrix(&self) -> [[f64; 2]; 2] {
        [[self.m11, self.m12], [self.m12, self.m11]]
    }
}

/// Yaw rate the wheels alone would give (no slip): ω = r(φ̇R − φ̇L)/(2b), rad/s.
pub fn wheel_yaw_rate(p: &RobotParams, w_r: f64, w_l: f64) -> f64 {
    p.r * (w_r - w_l) / (2.0 * p.b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_matrix_and_wheel_yaw_rate() {
        let p = RobotParams::default();
        let c = DynamicsCoeffs::new(&p);
        assert_eq!(c.mass_matrix(), [[c.m11, c.m12], [c.m12, c.m11]]);
        // ω = r(φ̇R − φ̇L)/(2b) = 0.15·(5 − 2)/0.6
        assert!((wheel_yaw_rate(&p, 5.0, 2.0) - 0.75).abs() < 1e-15);
        assert!((wheel_yaw_rate(&p, 2.0, 5.0) + 0.75).abs() < 1e-15);
    }

    #[test]
    fn nominal_mass_matrix_matches_spec() {
        let c = DynamicsCoeffs::new(&RobotParams::default());
        assert!((c.m11 - 0.5275).abs() < 1e-4, "m11 = {}", c.m11);
        assert!((c.m12 + 0.225).abs() < 1e-4, "m12 = {}", c.m12);
    }
}
