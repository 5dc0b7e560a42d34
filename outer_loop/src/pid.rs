//! `pid`: the worked example of a plug-in law (docs/WRITE_A_CONTROLLER.md walks through it).
//! A PI controller with velocity feedforward on the point P at l ahead of M, written only
//! against [`PositionLaw`].
//!
//! Theory of operation. P = M + l·e1(θ) moves as Ṗ = ϑ·e1 + l·ω·e2 (kinematics (1) without
//! slip), an invertible map from (ϑ, ω) for l > 0, unlike M's own (SPEC §4, correction §7.3).
//! The law asks P for the reference's velocity plus a PI correction of P's error to the
//! advanced point D' = D + l·ẋ_D/|ẋ_D| (so that M, not P, is brought onto D):
//! Ṗ_des = Ḋ' + K_p·e + K_i·∫e, e = D' − P, in the world frame; then ϑ = e1·Ṗ_des,
//! ω = e2·Ṗ_des / l and v_d = ((ϑ + bω)/r, (ϑ − bω)/r) inverts (1). It knows nothing of the
//! slip: the integral takes up what is constant of it, the rest is error (the suite shows how
//! much). The integral is clamped to `integral_limit_m` (anti-windup) and dropped on `resume`.

use crate::law::api::{LawContext, LawEntry, LawError, PositionLaw};
use crate::{Measured, PositionOutput, RefSample};

/// The registry's entry (one line in [`crate::law::LAWS`]).
pub const ENTRY: LawEntry = LawEntry {
    name: "pid",
    summary: "worked example: PI with feedforward on the look-ahead point, no slip model",
    build,
};

/// The law's state and parameters.
#[derive(Debug, Clone)]
pub struct Pid {
    l: f64,
    kp: f64,
    ki: f64,
    i_max: f64,
    r: f64,
    b: f64,
    /// ∫e dt, world frame, m·s.
    integral: [f64; 2],
}

fn build(mut ctx: LawContext) -> Result<Box<dyn PositionLaw>, LawError> {
    let s = &mut ctx.section;
    let l = s.f64("lookahead_m", 0.1, |x| x > 0.0, "> 0")?;
    // The slip is a 1 rad/s sinusoid of up to 1 m/s and a PI only attenuates it by its loop gain
    // there: the gains are as high as keep every path of `supervisor suite` that is feasible
    // at 20 N·m from diverging (10 and 25 lost two of them).
    let kp = s.f64("kp_per_s", 6.0, |x| x > 0.0, "> 0")?;
    let ki = s.f64("ki_per_s2", 10.0, |x| x >= 0.0, ">= 0")?;
    let i_max = s.f64("integral_limit_m", 1.0, |x| x >= 0.0, ">= 0")?;
    ctx.section.finish()?;
    let robot = &ctx.cfg.robot;
    Ok(Box::new(Pid {
        l,
        kp,
        ki,
        i_max,
        r: robot.r,
        b: robot.b,
        integral: [0.0; 2],
    }))
}

impl PositionLaw for Pid {
    fn step(&mut self, _t: f64, r: &RefSample, m: &Measured, dt: f64) -> PositionOutput {
        let (st, ct) = m.pose[2].sin_cos();
        let speed = r.v[0].hypot(r.v[1]);
        // D' = D + l·ẋ_D/|ẋ_D| (SPEC §4's advance; none while the reference stands still).
        let (adv, adv_dot) = if speed > 1e-6 {
            let u = [r.v[0] / speed, r.v[1] / speed];
            // d/dt of l·u = l·(ẍ_D − (u·ẍ_D)u)/|ẋ_D|.
            let along = u[0] * r.a[0] + u[1] * r.a[1];
            let du = [
                (r.a[0] - along * u[0]) / speed,
                (r.a[1] - along * u[1]) / speed,
            ];
            (
                [self.l * u[0], self.l * u[1]],
                [self.l * du[0], self.l * du[1]],
            )
        } else {
            ([0.0; 2], [0.0; 2])
        };
        let target = [r.p[0] + adv[0], r.p[1] + adv[1]];
        let p = [m.pose[0] + self.l * ct, m.pose[1] + self.l * st];
        let e = [target[0] - p[0], target[1] - p[1]];
        for (i, e) in e.iter().enumerate() {
            self.integral[i] = (self.integral[i] + e * dt).clamp(-self.i_max, self.i_max);
        }
        let pd = [
            r.v[0] + adv_dot[0] + self.kp * e[0] + self.ki * self.integral[0],
            r.v[1] + adv_dot[1] + self.kp * e[1] + self.ki * self.integral[1],
        ];
        let fwd = ct * pd[0] + st * pd[1];
        let yaw = (-st * pd[0] + ct * pd[1]) / self.l;
        PositionOutput {
            v_d: [(fwd + self.b * yaw) / self.r, (fwd - self.b * yaw) / self.r],
            desired: r.p,
            target,
            e_p: [ct * e[0] + st * e[1], -st * e[0] + ct * e[1]],
            d_hat: [0.0; 2],
        }
    }

    fn resume(&mut self) {
        self.integral = [0.0; 2];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{at, steady};
    use msgs::Config;

    fn law() -> Box<dyn PositionLaw> {
        let c = Config::from_toml_str("[controller]\nlaw = \"pid\"", "t", &[]).unwrap();
        crate::law::build(&c).unwrap()
    }

    /// On the point, facing the reference, no error: v_d is the kinematic wheel speeds of a
    /// straight line, |ẋ_D|/r on both wheels.
    #[test]
    fn on_a_straight_line_it_commands_the_reference_speed() {
        let mut p = law();
        let r = steady([1.0, 2.0], [1.5, 0.0]);
        let m = at([1.0, 2.0, 0.0], [10.0, 10.0]);
        let o = p.step(0.0, &r, &m, 0.004);
        assert!(
            (o.v_d[0] - 10.0).abs() < 1e-12 && (o.v_d[1] - 10.0).abs() < 1e-12,
            "{o:?}"
        );
        assert_eq!(o.desired, [1.0, 2.0]);
        assert_eq!(p.safe_output(), [0.0; 2]);
    }

    /// M to the right of a line it should follow: the law turns left (the right wheel faster),
    /// and the integral builds while the error stays and is dropped on resume.
    #[test]
    fn an_error_to_the_left_turns_left_and_integrates() {
        let mut p = law();
        let r = steady([0.0, 0.5], [1.0, 0.0]);
        let m = at([0.0, 0.0, 0.0], [0.0; 2]);
        let first = p.step(0.0, &r, &m, 0.004).v_d;
        assert!(first[0] > first[1], "{first:?}");
        let mut later = first;
        for _ in 0..100 {
            later = p.step(0.0, &r, &m, 0.004).v_d;
        }
        assert!(
            later[0] - later[1] > first[0] - first[1],
            "{first:?} {later:?}"
        );
        p.resume();
        let again = p.step(0.0, &r, &m, 0.004).v_d;
        assert!((again[0] - first[0]).abs() < 1e-12, "{again:?} {first:?}");
    }

    /// Without slip, started on a circle facing its tangent, with wheels that do what v_d says:
    /// the point ahead stays on the advanced reference, so M stays on D (to the integration's
    /// rounding) and the integral stays 0. Every term of the feedforward counts here: the
    /// advance's rate l·(ẍ_D − (u·ẍ_D)u)/|ẋ_D| turns the point with the tangent, and (1)
    /// inverted turns it into the wheel speeds.
    #[test]
    fn on_a_circle_without_slip_it_stays_on_the_reference() {
        let mut p = law();
        let (rad, w) = (2.0_f64, 0.6_f64); // m, rad/s: 1.2 m/s
        let reference = |t: f64| {
            let (s, c) = (w * t).sin_cos();
            RefSample {
                p: [rad * c, rad * s],
                v: [-rad * w * s, rad * w * c],
                a: [-rad * w * w * c, -rad * w * w * s],
            }
        };
        let robot = msgs::config::RobotParams::default();
        let dt = 0.004;
        let mut pose = [rad, 0.0, std::f64::consts::FRAC_PI_2];
        let mut wheels = [0.0; 2];
        let mut worst = 0.0_f64;
        for k in 0..2500 {
            let t = k as f64 * dt;
            let r = reference(t);
            worst = worst.max((r.p[0] - pose[0]).hypot(r.p[1] - pose[1]));
            let o = p.step(
                t,
                &r,
                &Measured {
                    pose,
                    wheel_speed: wheels,
                },
                dt,
            );
            wheels = o.v_d;
            // (1) without slip, integrated exactly over the step (an arc).
            let fwd = robot.r * (wheels[0] + wheels[1]) / 2.0;
            let yaw = robot.r * (wheels[0] - wheels[1]) / (2.0 * robot.b);
            let n = 200;
            let h = dt / n as f64;
            for _ in 0..n {
                let th = pose[2] + 0.5 * yaw * h;
                pose[0] += fwd * th.cos() * h;
                pose[1] += fwd * th.sin() * h;
                pose[2] += yaw * h;
            }
        }
        assert!(worst < 1e-4, "|D − M| reached {worst} m");
        let expected = [
            (rad * w + robot.b * w) / robot.r,
            (rad * w - robot.b * w) / robot.r,
        ];
        assert!(
            (wheels[0] - expected[0]).abs() < 1e-2 && (wheels[1] - expected[1]).abs() < 1e-2,
            "{wheels:?} against {expected:?}"
        );
    }

    /// Every gain's range is checked, and every gain is used: with M off the point, turned,
    /// the output is the law written out (P and I on e in the world frame, e_p in the body
    /// frame, (1) inverted), the integral after n steps n·e·Δt, clamped at its limit.
    #[test]
    fn the_gains_are_checked_and_each_enters_the_command() {
        let bad = |k: &str, v: &str| {
            let t = format!("[controller]\nlaw = \"pid\"\n[controller.pid]\n{k} = {v}");
            crate::law::build(&Config::from_toml_str(&t, "t", &[]).unwrap()).is_err()
        };
        assert!(bad("lookahead_m", "0") && bad("kp_per_s", "0"));
        assert!(bad("ki_per_s2", "-1") && bad("integral_limit_m", "-1"));
        assert!(!bad("ki_per_s2", "0") && !bad("integral_limit_m", "0"));

        let t = "[controller]\nlaw = \"pid\"\n[controller.pid]\nlookahead_m = 0.2\nkp_per_s = 3\nki_per_s2 = 5\nintegral_limit_m = 0.05";
        let mut p = crate::law::build(&Config::from_toml_str(t, "t", &[]).unwrap()).unwrap();
        let robot = msgs::config::RobotParams::default();
        let r = RefSample {
            p: [1.0, 2.0],
            v: [0.0, 1.0],
            a: [0.5, 0.4],
        };
        let th = 0.3_f64;
        let (st, ct) = th.sin_cos();
        let m = Measured {
            pose: [0.8, 1.7, th],
            wheel_speed: [0.0; 2],
        };
        let (l, kp, ki, dt) = (0.2, 3.0, 5.0, 0.01);
        // D' = D + l·u, u = (0, 1); u̇ = (ẍ − (u·ẍ)u)/|ẋ| = (0.5, 0): the speed-up 0.4 drops out.
        let target = [1.0, 2.0 + l];
        let pt = [0.8 + l * ct, 1.7 + l * st];
        let e = [target[0] - pt[0], target[1] - pt[1]];
        for n in 1..=20 {
            let o = p.step(0.0, &r, &m, dt);
            let i = [
                (e[0] * dt * n as f64).clamp(-0.05, 0.05),
                (e[1] * dt * n as f64).clamp(-0.05, 0.05),
            ];
            let pd = [
                0.0 + l * 0.5 + kp * e[0] + ki * i[0],
                1.0 + kp * e[1] + ki * i[1],
            ];
            let fwd = ct * pd[0] + st * pd[1];
            let yaw = (-st * pd[0] + ct * pd[1]) / l;
            let want = [
                (fwd + robot.b * yaw) / robot.r,
                (fwd - robot.b * yaw) / robot.r,
            ];
            for k in 0..2 {
                assert!(
                    (o.v_d[k] - want[k]).abs() < 1e-9,
                    "step {n}: {o:?} against {want:?}"
                );
            }
            assert_eq!(o.target, target);
            let ep = [ct * e[0] + st * e[1], -st * e[0] + ct * e[1]];
            assert!((o.e_p[0] - ep[0]).abs() < 1e-12 && (o.e_p[1] - ep[1]).abs() < 1e-12);
        }
    }
}
