//! Mode `crab`'s bumpless change of the drive direction, shared by both paper laws.

use super::geometry::OuterGeometry;
use crate::crab::CrabAngle;
use crate::trajectory::RefSample;

/// Mode `crab`, bumpless direction change: at the change D' is moved to where P now is
/// (M + s·l along the heading), `δ0 = P_new − D'`, and the offset eases back,
/// `δ(t) = δ0·exp(−(t − t0)/τ_b)`, `δ̇ = −δ/τ_b` (`controller.crab.flip_blend_s`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Blend {
    t0: f64,
    delta0: [f64; 2],
    tau: f64,
}

impl Blend {
    /// Starts a blend at time `t0` from D' (`target`) to P's new place, or none when τ_b = 0.
    pub(super) fn start(
        g: &OuterGeometry,
        t0: f64,
        target: [f64; 2],
        pose: [f64; 3],
        s: f64,
    ) -> Option<Self> {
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
    pub(super) fn offset(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let k = (-(t - self.t0).max(0.0) / self.tau).exp();
        let d = [self.delta0[0] * k, self.delta0[1] * k];
        (d, [-d[0] / self.tau, -d[1] / self.tau])
    }

    /// Over once the offset has decayed below 1e-12 of where it started (20 time constants
    /// would be 2e-9: 28 leave nothing a metre-scale double can hold).
    pub(super) fn over(&self, t: f64) -> bool {
        t - self.t0 > 28.0 * self.tau
    }

    /// One step of a law's blend: started at a change of direction (`flipped`, the crab angle
    /// `a` and direction `s` of this step), dropped once over; the offset in force at `t`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn step(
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

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::*;
    use msgs::config::OuterMode;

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
}
