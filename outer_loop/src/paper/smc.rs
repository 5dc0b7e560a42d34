//! The sliding-mode kinematic controller of SPEC §5.

use super::blend::Blend;
use super::geometry::{h_inv, OuterGeometry};
use crate::crab::{CrabEstimator, Direction};
use crate::{Measured, PositionOutput};
use msgs::config::Switching;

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
    pub(super) crab: CrabEstimator,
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

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::*;
    use crate::crab::CrabAngle;
    use crate::paper::{PaperLaw, PositionController};
    use msgs::config::{ControllerKind, OuterMode};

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
        assert!(
            e[0].abs() > 0.05 || e[1].abs() > 0.05,
            "one outside the layer"
        );
        let rhs = spec_smc_rhs(pose[2], dp_dot, e);
        assert_h_v_is_minus(spec_h(e_m[0], e_m[1]), out.v_d, rhs);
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
}
