//! The hold-torque governor: with a torque limit, the position loop asks for no wheel speeds
//! whose Coriolis torque alone the motors could not hold (pure).
//!
//! Theory of operation. In (2) the torque a wheel needs just to hold its speed includes
//! `B v + C η̇`, `B = K_B ω [[0, 1], [−1, 0]]` (K_B = mG r²/(2b)) and `C = K_C ω (1, 1)`
//! (K_C = mG r/2), ω the true yaw rate, slip included: per wheel
//! `|τ_R| = |ω|·|K_B v_L + K_C η̇|`, `|τ_L| = |ω|·|−K_B v_R + K_C η̇|`, at most
//! `|ω|·(K_B max|v| + K_C |η̇|)`. It grows with the yaw rate *times* the wheel speed. Where the
//! reference is slower than the slip (the heart's start and cusps) the wheels spin backwards
//! against a forward slip of up to 1.7 m/s while the law asks for yaw rates of several rad/s,
//! and the product exceeds a 20 N·m motor: the wheel that must slow down cannot, the yaw rate
//! grows, and the robot spins away (measured: v_d = (−70, −90) rad/s asked at ω = 6.5 rad/s).
//!
//! The governor predicts that bound for the law's v_d, with ω = r(v_dR − v_dL)/(2b) + ω̂_s and
//! the nominal K_B, K_C, and where it exceeds `hold_share · torque_limit_nm` it scales v_d by
//! `k = √(budget / demand)`: both wheels alike, so the path's curvature is kept and only the
//! speed along it drops. (The bound is quadratic in a scaled v_d when the slip terms are small;
//! with them it is an approximation, re-evaluated at the next step.) ω̂_s, the slip's own yaw
//! rate, is θ̇ from successive poses minus the measured wheels' yaw rate, and η̂ M's lateral
//! velocity from the poses, both low-passed over `controller.hold_filter_s` (exact discrete
//! first order, k = 1 − exp(−Δt/τ)). Deviation from the paper: none of this is in it; with no
//! torque limit the governor is absent.

use crate::crab::wrap_pi;
use crate::Measured;
use msgs::config::{Config, RobotParams};
use msgs::robot::wheel_yaw_rate;

/// The governor's state: the pose before, and the filtered slip yaw rate and lateral velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldGovernor {
    /// `hold_share · torque_limit_nm`, N·m.
    pub budget: f64,
    k_b: f64,
    k_c: f64,
    robot: RobotParams,
    tau: f64,
    prev: Option<[f64; 3]>,
    slip_yaw: f64,
    lateral: f64,
}

impl HoldGovernor {
    /// The governor of a configuration; none without a torque limit.
    pub fn from_config(cfg: &Config) -> Option<Self> {
        let limit = cfg.actuator().torque_limit_nm?;
        let c = msgs::robot::coeffs(&cfg.robot);
        Some(HoldGovernor {
            budget: cfg.controller.hold_share * limit,
            k_b: c.b_coeff,
            k_c: c.c_coeff,
            robot: cfg.robot,
            tau: cfg.controller.hold_filter_s,
            prev: None,
            slip_yaw: 0.0,
            lateral: 0.0,
        })
    }

    /// After a gap: the next sample starts the pose differences again (the filtered values are
    /// kept).
    pub fn resume(&mut self) {
        self.prev = None;
    }

    /// The filtered slip yaw rate ω̂_s (rad/s) and lateral velocity η̂ (m/s).
    pub fn estimates(&self) -> (f64, f64) {
        (self.slip_yaw, self.lateral)
    }

    /// Updates ω̂_s and η̂ with the sample `m`, `dt` after the previous one.
    pub fn observe(&mut self, m: &Measured, dt: f64) {
        let [x, y, theta] = m.pose;
        if let Some([px, py, pt]) = self.prev {
            if dt > 0.0 && dt.is_finite() {
                let d_theta = wrap_pi(theta - pt);
                let wheels = wheel_yaw_rate(&self.robot, m.wheel_speed[0], m.wheel_speed[1]);
                let (sn, cs) = theta.sin_cos();
                // (1): the body-frame lateral velocity of M is η̇.
                let eta = (-sn * (x - px) + cs * (y - py)) / dt;
                let k = 1.0 - (-dt / self.tau).exp();
                self.slip_yaw += k * (d_theta / dt - wheels - self.slip_yaw);
                self.lateral += k * (eta - self.lateral);
            }
        }
        self.prev = Some(m.pose);
    }

    /// The bound `|ω|·(K_B max|v| + K_C |η̂|)` on the torque B v + C η̇ of (2) that holding
    /// `v` needs, N·m, with ω the yaw rate `v` gives plus ω̂_s.
    pub fn demand(&self, v: [f64; 2]) -> f64 {
        let w = wheel_yaw_rate(&self.robot, v[0], v[1]) + self.slip_yaw;
        w.abs() * (self.k_b * v[0].abs().max(v[1].abs()) + self.k_c * self.lateral.abs())
    }

    /// `v`, scaled by √(budget / demand) where the demand exceeds the budget.
    pub fn apply(&self, v: [f64; 2]) -> [f64; 2] {
        let demand = self.demand(v);
        if demand > self.budget {
            let k = (self.budget / demand).sqrt();
            [k * v[0], k * v[1]]
        } else {
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn governor(limit: f64, share: f64) -> HoldGovernor {
        let mut cfg = Config::default();
        cfg.robot.torque_limit_nm = Some(limit);
        cfg.controller.hold_share = share;
        cfg.controller.hold_filter_s = 0.05;
        HoldGovernor::from_config(&cfg).unwrap()
    }

    /// None without a limit; the budget is the share of the limit; K_B, K_C are SPEC §1's
    /// mG r²/(2b), mG r/2 with the nominal parameters.
    #[test]
    fn from_config_takes_the_share_and_the_nominal_coefficients() {
        assert_eq!(HoldGovernor::from_config(&Config::default()), None);
        let g = governor(20.0, 0.6);
        assert!((g.budget - 12.0).abs() < 1e-12);
        assert!((g.k_b - 10.0 * 0.15 * 0.15 / 0.6).abs() < 1e-12);
        assert!((g.k_c - 10.0 * 0.15 / 2.0).abs() < 1e-12);
        assert_eq!((g.robot.r, g.robot.b, g.tau), (0.15, 0.3, 0.05));
    }

    /// A synthetic pose sequence with a known slip yaw rate and lateral velocity: the robot
    /// turns at θ̇ = 1.2 rad/s of which the wheels give 0.2 (ω_s = 1), and moves sideways at
    /// η̇ = 0.5 m/s in its own frame; the filters converge to ω_s and η̇, through a θ wrap.
    #[test]
    fn estimates_converge_on_a_known_motion() {
        let mut g = governor(20.0, 0.6);
        let dt = 0.004;
        // wheels: r(φR − φL)/(2b) = 0.2 → φR − φL = 0.8
        let wheel_speed = [3.4, 2.6];
        let (mut x, mut y, mut th) = (0.0_f64, 0.0_f64, 3.0_f64);
        for _ in 0..500 {
            let wrapped = (th + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            g.observe(
                &Measured {
                    pose: [x, y, wrapped],
                    wheel_speed,
                },
                dt,
            );
            // Lateral motion at the mid-step heading (exact for the chord's direction).
            let mid = th + 0.6 * dt;
            x += -mid.sin() * 0.5 * dt;
            y += mid.cos() * 0.5 * dt;
            th += 1.2 * dt;
        }
        let (ws, eta) = g.estimates();
        assert!((ws - 1.0).abs() < 1e-3, "ω̂_s = {ws}");
        assert!((eta - 0.5).abs() < 2e-3, "η̂ = {eta}");
        // After resume the next sample only restarts the differences.
        g.resume();
        g.observe(
            &Measured {
                pose: [100.0, -50.0, 0.0],
                wheel_speed,
            },
            dt,
        );
        assert_eq!(g.estimates(), (ws, eta));
    }

    /// One step from rest is the exact first-order update, k = 1 − exp(−Δt/τ) times the
    /// measured value (θ̇ minus the wheels' yaw rate; the lateral velocity in the new pose's
    /// frame), and a sample with no time elapsed (Δt = 0, NaN, ∞) changes nothing.
    #[test]
    fn one_step_is_the_exact_first_order_update() {
        let mut g = governor(20.0, 0.6);
        let dt = 0.004;
        let wheel_speed = [1.0, 0.2];
        g.observe(
            &Measured {
                pose: [1.0, 2.0, 0.5],
                wheel_speed,
            },
            dt,
        );
        let pose = [1.0 + 0.003, 2.0 - 0.001, 0.5 + 0.006];
        g.observe(&Measured { pose, wheel_speed }, dt);
        let k = 1.0 - (-dt / 0.05_f64).exp();
        let slip = 0.006 / dt - 0.15 * 0.8 / 0.6;
        let (sn, cs) = pose[2].sin_cos();
        let eta = (-sn * 0.003 + cs * -0.001) / dt;
        let (ws, la) = g.estimates();
        assert!((ws - k * slip).abs() < 1e-12, "{ws} vs {}", k * slip);
        assert!((la - k * eta).abs() < 1e-12, "{la} vs {}", k * eta);
        for bad in [0.0, -dt, f64::NAN, f64::INFINITY] {
            g.observe(
                &Measured {
                    pose: [5.0, -3.0, 2.0],
                    wheel_speed,
                },
                bad,
            );
            assert_eq!(g.estimates(), (ws, la), "Δt = {bad}");
        }
    }

    /// The demand is the SPEC bound, and above the budget v_d is scaled (both wheels alike)
    /// until the demand, re-evaluated, is at most the budget when the slip terms are zero.
    #[test]
    fn apply_scales_v_d_to_the_budget() {
        let g = governor(20.0, 0.5);
        let (kb, r, b) = (g.k_b, g.robot.r, g.robot.b);
        let small = [1.0, 0.9];
        assert_eq!(g.apply(small), small, "under the budget: unchanged");
        let v = [-60.0, -80.0];
        let w = r * 20.0 / (2.0 * b);
        assert!((g.demand(v) - w * kb * 80.0).abs() < 1e-9);
        let out = g.apply(v);
        assert!(
            (out[0] / out[1] - 0.75).abs() < 1e-12,
            "ratio kept: {out:?}"
        );
        assert!((g.demand(out) - g.budget).abs() < 1e-9, "{}", g.demand(out));
        let mut slip = g;
        slip.slip_yaw = 2.0;
        slip.lateral = -0.8;
        let want = (r * 20.0 / (2.0 * b) + 2.0).abs() * (kb * 80.0 + slip.k_c * 0.8);
        assert!((slip.demand(v) - want).abs() < 1e-9);
        assert!(slip.demand(slip.apply(v)) < slip.demand(v));
    }
}
