//! The geometry both paper laws share: the reference advance of each mode (SPEC §4), the error
//! frame (21)–(22) with the mode's treatment of e_p1 inside h, and h⁻¹.

use crate::crab::{CrabAngle, CrabEstimator, Direction};
use crate::trajectory::{RefSample, Trajectory};
use msgs::config::{Config, OuterMode};
use nalgebra::{Matrix2, Vector2};

/// Geometry and mode shared by both position laws.
#[derive(Debug, Clone)]
pub struct OuterGeometry {
    /// Reference trajectory.
    pub trajectory: Trajectory,
    /// Singularity treatment.
    pub mode: OuterMode,
    /// Look-ahead l, m.
    pub lookahead_m: f64,
    /// v0 of the reference advance, m/s.
    pub v0: f64,
    /// γ of the switch mode, m.
    pub gamma: f64,
    /// Smallest |e_p1| used inside h in lookahead mode, m. In lookahead e_p1 → l, so the guard
    /// is inactive unless P runs more than l − floor ahead of D' during a transient.
    pub h_floor: f64,
    /// Wheel radius r, m.
    pub r: f64,
    /// Half track b, m.
    pub b: f64,
    /// The crab estimate's parameters (mode `crab`).
    pub crab: msgs::config::CrabParams,
}

/// What both laws need at one instant.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    pub(super) desired: [f64; 2],
    pub(super) target: [f64; 2],
    /// e_P (lookahead) or e_p (switch), robot frame.
    pub(super) e: Vector2<f64>,
    /// h of (22), with the mode's treatment of e_p1.
    pub(super) h: Matrix2<f64>,
    /// T ẋ_target, robot frame.
    pub(super) t_xdot: Vector2<f64>,
}

impl OuterGeometry {
    /// From a configuration.
    pub fn from_config(cfg: &Config) -> Self {
        OuterGeometry {
            trajectory: Trajectory::of(cfg),
            mode: cfg.controller.outer_mode,
            lookahead_m: cfg.controller.lookahead_m,
            v0: cfg.controller.advance_min_speed_mps,
            gamma: cfg.controller.switch_gamma_m,
            h_floor: cfg.controller.h_floor_m,
            r: cfg.robot.r,
            b: cfg.robot.b,
            crab: cfg.controller.crab,
        }
    }

    /// Mode `crab`: updates the drive direction and the estimator with the pose, given the
    /// reference sample `r` of this instant; returns α̂, the direction s and whether it just
    /// changed. Other modes: (0, +1, false).
    pub(super) fn crab_angle(
        &self,
        est: &mut CrabEstimator,
        dir: &mut Direction,
        r: &RefSample,
        pose: [f64; 3],
        dt: f64,
    ) -> (CrabAngle, f64, bool) {
        match self.mode {
            OuterMode::Crab => {
                let v = r.v;
                let (s, flipped) = dir.update(v, pose[2], self.v0);
                let never = self.crab.flip_angle_rad >= std::f64::consts::PI;
                // Reverse only while tracking: M within l of D and the reference at full speed.
                let dist = (r.p[0] - pose[0]).hypot(r.p[1] - pose[1]);
                let far = dist > self.lookahead_m;
                let (w, w_dot) = est.fade(est.track_error(), self.lookahead_m, dt);
                let faded = |a: CrabAngle| CrabAngle {
                    alpha: w * a.alpha,
                    rate: w * a.rate + w_dot * a.alpha,
                };
                if flipped || never || far || v[0].hypot(v[1]) < self.crab.full_speed_mps {
                    return (faded(est.update_in(pose, dt, s)), s, flipped);
                }
                let (a, reversed) = est.update_reversing(pose, dt, s);
                if reversed {
                    dir.reverse();
                }
                (faded(a), dir.sign(), reversed)
            }
            // Named, not `_`: a new mode must say here whether it crabs.
            OuterMode::Lookahead | OuterMode::Switch => (CrabAngle::default(), 1.0, false),
        }
    }

    /// The advanced desired point `D' = D + l·ẋ_D / max(|ẋ_D|, v0)` and its exact time
    /// derivative (SPEC §4, lookahead).
    pub fn advanced_target(&self, s: &RefSample) -> ([f64; 2], [f64; 2]) {
        let l = self.lookahead_m;
        let v = Vector2::from(s.v);
        let a = Vector2::from(s.a);
        let speed = v.norm();
        let (offset, offset_dot) = if speed > self.v0 {
            // u = ẋ/|ẋ|, u̇ = (ẍ − u (u·ẍ)) / |ẋ|
            let u = v / speed;
            (u * l, (a - u * u.dot(&a)) * (l / speed))
        } else {
            (v * (l / self.v0), a * (l / self.v0))
        };
        (
            (Vector2::from(s.p) + offset).into(),
            (v + offset_dot).into(),
        )
    }

    /// h of (22) for the robot-frame error (e1, e2).
    pub(super) fn h(&self, e1: f64, e2: f64) -> Matrix2<f64> {
        let (r, b) = (self.r, self.b);
        Matrix2::new(
            (e2 / b - 1.0) * r / 2.0,
            -(e2 / b + 1.0) * r / 2.0,
            -e1 * r / (2.0 * b),
            e1 * r / (2.0 * b),
        )
    }

    /// The crab mode's advance: D' = D + l·R(−α̂)·u and its exact derivative, including the
    /// rotation's rate α̂̇ (d/dt R(−α̂) = −α̂̇ J R(−α̂), J the 90° rotation).
    pub fn crab_target(&self, s: &RefSample, a: CrabAngle) -> ([f64; 2], [f64; 2]) {
        let (d, d_dot) = self.advanced_target(s);
        // Near a stop of the reference the rotation fades out with the speed, linearly from
        // `controller.crab.full_speed_mps` down to v0, as the advance itself does below v0:
        // there M's velocity is the slip's, not the path's.
        let v = Vector2::from(s.v);
        let speed = v.norm();
        let v0 = self.v0;
        let full = self.crab.full_speed_mps.max(v0 * (1.0 + 1e-9));
        let (w, w_dot) = if speed >= full {
            (1.0, 0.0)
        } else if speed <= v0 {
            (0.0, 0.0)
        } else {
            let span = full - v0;
            (
                (speed - v0) / span,
                v.dot(&Vector2::from(s.a)) / (speed * span),
            )
        };
        let a = CrabAngle {
            alpha: a.alpha * w,
            rate: a.rate * w + a.alpha * w_dot,
        };
        let off = Vector2::new(d[0] - s.p[0], d[1] - s.p[1]);
        let off_dot = Vector2::new(d_dot[0] - s.v[0], d_dot[1] - s.v[1]);
        let (sn, cs) = (-a.alpha).sin_cos();
        let rot = Matrix2::new(cs, -sn, sn, cs);
        let j = Matrix2::new(0.0, -1.0, 1.0, 0.0);
        let off_r = rot * off;
        let off_r_dot = rot * off_dot - j * off_r * a.rate;
        (
            [s.p[0] + off_r[0], s.p[1] + off_r[1]],
            [s.v[0] + off_r_dot[0], s.v[1] + off_r_dot[1]],
        )
    }

    pub(super) fn frame(
        &self,
        s: &RefSample,
        pose: [f64; 3],
        crab: CrabAngle,
        s_dir: f64,
        offset: Option<([f64; 2], [f64; 2])>,
    ) -> Frame {
        let (mut target, mut target_dot) = match self.mode {
            OuterMode::Lookahead => self.advanced_target(s),
            OuterMode::Crab => self.crab_target(s, crab),
            OuterMode::Switch => (s.p, s.v),
        };
        if let Some((d, d_dot)) = offset {
            for k in 0..2 {
                target[k] += d[k];
                target_dot[k] += d_dot[k];
            }
        }
        let (sin_t, cos_t) = pose[2].sin_cos();
        // (21): T = [[cos θ, sin θ], [−sin θ, cos θ]]
        let rot = Matrix2::new(cos_t, sin_t, -sin_t, cos_t);
        let e_m = rot * Vector2::new(target[0] - pose[0], target[1] - pose[1]);
        let t_xdot = rot * Vector2::from(target_dot);
        let (e, e1_in_h) = match self.mode {
            OuterMode::Lookahead | OuterMode::Crab => {
                let floor = self.h_floor;
                let e1 = if e_m[0].abs() < floor {
                    floor.copysign(e_m[0])
                } else {
                    e_m[0]
                };
                (e_m - Vector2::new(s_dir * self.lookahead_m, 0.0), e1)
            }
            OuterMode::Switch => {
                let g = self.gamma;
                let e1 = if e_m[0].abs() < g {
                    g.copysign(e_m[0])
                } else {
                    e_m[0]
                };
                (e_m, e1)
            }
        };
        Frame {
            desired: s.p,
            target,
            e,
            h: self.h(e1_in_h, e_m[1]),
            t_xdot,
        }
    }
}

/// The yaw rate the wheels give without slip, r(φ̇R − φ̇L)/(2b) of (1), rad/s.
pub(super) fn wheel_yaw_rate_of(g: &OuterGeometry, wheel_speed: [f64; 2]) -> f64 {
    g.r * (wheel_speed[0] - wheel_speed[1]) / (2.0 * g.b)
}

/// h⁻¹ in closed form; h is invertible whenever its e_p1 ≠ 0, which both modes guarantee.
pub(super) fn h_inv(h: &Matrix2<f64>) -> Matrix2<f64> {
    let det = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)];
    Matrix2::new(h[(1, 1)], -h[(0, 1)], -h[(1, 0)], h[(0, 0)]) / det
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::*;
    use crate::paper::SmcPosition;
    use msgs::config::{ControllerKind, Switching};

    /// Poses on the oval's reference (offset `off` m sideways in the world x direction) with
    /// the crab angle α = 1.2 + t rad, passing ±90° as on the smooth branch: the drive
    /// directions `crab_angle` returns over 0.8 s at 250 Hz.
    fn crab_directions(g: &OuterGeometry, off: f64) -> Vec<(f64, f64, bool)> {
        let (mut est, mut dir) = (CrabEstimator::new(g.crab), Direction::new());
        let dt = 0.004;
        (0..200)
            .map(|i| {
                let t = i as f64 * dt;
                let r = g.trajectory.sample(t);
                let psi = r.v[1].atan2(r.v[0]);
                let pose = [r.p[0] + off, r.p[1], psi - (1.2 + t)];
                let (a, s, changed) = g.crab_angle(&mut est, &mut dir, &r, pose, dt);
                (a.alpha, s, changed)
            })
            .collect()
    }

    /// Tracking (M on D, the oval at full speed): the direction reverses exactly once, after
    /// α̂ passed flip_angle, to α̂ − π within the next half turn. Far from D (0.2 m > l) or with
    /// flip_angle = π it never reverses and α̂ is held within max_angle.
    #[test]
    fn crab_reverses_only_while_tracking_at_full_speed() {
        let mut g = geometry(OuterMode::Crab);
        // The estimate itself, not faded in by the on-track weight (crab.rs tests that).
        g.crab.fade_s = 0.0;
        let on = crab_directions(&g, 0.0);
        let flips: Vec<usize> = (0..on.len()).filter(|&i| on[i].2).collect();
        assert_eq!(flips.len(), 1, "{flips:?}");
        let k = flips[0];
        assert!(
            on[k - 1].0 > 1.5 && on[k - 1].0 <= g.crab.flip_angle_rad,
            "{:?}",
            on[k - 1]
        );
        assert!(
            (on[k].0 + std::f64::consts::PI - on[k - 1].0).abs() < 0.1,
            "{:?}",
            on[k]
        );
        assert!(on[..k].iter().all(|x| x.1 == 1.0) && on[k..].iter().all(|x| x.1 == -1.0));
        for off in [0.2, -0.2] {
            let far = crab_directions(&g, off);
            assert!(
                far.iter().all(|x| !x.2 && x.1 == 1.0),
                "reversed {off} m off D"
            );
        }
        let mut never = g.clone();
        never.crab.flip_angle_rad = std::f64::consts::PI;
        let held = crab_directions(&never, 0.0);
        assert!(held
            .iter()
            .all(|x| !x.2 && x.0.abs() <= g.crab.max_angle_rad + 1e-12));
        // Below full speed (full_speed above the oval's 1 m/s) it holds as well.
        let mut slow = g;
        slow.crab.full_speed_mps = 1.5;
        assert!(crab_directions(&slow, 0.0).iter().all(|x| !x.2));
    }

    #[test]
    fn geometry_takes_every_key_of_the_configuration() {
        let mut cfg = Config::default();
        cfg.scenario.path = "heart".into();
        cfg.controller.outer_mode = OuterMode::Switch;
        cfg.controller.lookahead_m = 0.3;
        cfg.controller.advance_min_speed_mps = 0.15;
        cfg.controller.switch_gamma_m = 0.07;
        cfg.controller.h_floor_m = 0.02;
        cfg.controller.crab.tau_s = 0.5;
        cfg.robot.r = 0.2;
        cfg.robot.b = 0.4;
        let g = OuterGeometry::from_config(&cfg);
        assert_eq!(g.trajectory, Trajectory::heart());
        assert_eq!(g.mode, OuterMode::Switch);
        assert_eq!(
            (g.lookahead_m, g.v0, g.gamma, g.h_floor, g.r, g.b),
            (0.3, 0.15, 0.07, 0.02, 0.2, 0.4)
        );
        assert_eq!(g.crab, cfg.controller.crab);
    }

    #[test]
    fn h_inverse_is_inverse_and_det_matches_spec() {
        let g = geometry(OuterMode::Lookahead);
        let h = g.h(0.13, -0.07);
        let det = h.determinant();
        assert!((det - (-g.r * g.r * 0.13 / (2.0 * g.b))).abs() < 1e-15);
        assert!((h * h_inv(&h) - Matrix2::identity()).norm() < 1e-12);
    }

    /// The rate `target` gives with its position at `t` is the position's central difference
    /// over ±1 µs, to 1e-4 m/s.
    fn assert_rate_is_exact(target: impl Fn(f64) -> ([f64; 2], [f64; 2]), t: f64, what: &str) {
        let hh = 1e-6;
        let ((pa, _), (pb, _), (_, d)) = (target(t - hh), target(t + hh), target(t));
        for k in 0..2 {
            let fd = (pb[k] - pa[k]) / (2.0 * hh);
            assert!(
                (fd - d[k]).abs() < 1e-4,
                "{what} t = {t}, k = {k}: {fd} vs {}",
                d[k]
            );
        }
    }

    #[test]
    fn advanced_target_derivative_is_exact() {
        for traj in [Trajectory::oval(), Trajectory::heart()] {
            let g = OuterGeometry {
                trajectory: traj.clone(),
                ..geometry(OuterMode::Lookahead)
            };
            for i in 1..300 {
                let t = i as f64 * 0.27;
                let target = |t: f64| g.advanced_target(&traj.sample(t));
                assert_rate_is_exact(target, t, &format!("{traj:?}"));
            }
        }
    }

    /// Switch mode regulates M itself towards D (no advance), and inside h replaces e_p1 by
    /// sign(e_p1)·γ when |e_p1| < γ (both signs); outside the band h uses e_p1 itself.
    #[test]
    fn switch_mode_replaces_small_e_p1_by_gamma_inside_h() {
        let cfg = config(OuterMode::Switch, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let (t, theta): (f64, f64) = (0.7, 0.4);
        let (s, c) = t.sin_cos();
        let (d, d_dot) = ([1.0 + s, c], [c, -s]);
        for (e_m, e1_in_h) in [
            ([0.02, -0.1], 0.05),
            ([-0.02, 0.08], -0.05),
            ([0.2, 0.01], 0.2),
            ([-0.3, 0.0], -0.3),
        ] {
            let off = spec_t_inv(theta, e_m);
            let pose = [d[0] - off[0], d[1] - off[1], theta];
            let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
            let out = law.step(t, &measured(pose), 0.004);
            assert_eq!(out.target, out.desired);
            for i in 0..2 {
                assert!((out.target[i] - d[i]).abs() < 1e-12);
                assert!(
                    (out.e_p[i] - e_m[i]).abs() < 1e-12,
                    "e = e_p in switch mode"
                );
            }
            let rhs = spec_smc_rhs(theta, d_dot, e_m);
            assert_h_v_is_minus(spec_h(e1_in_h, e_m[1]), out.v_d, rhs);
        }
    }

    /// Lookahead mode keeps |e_p1| inside h at least `h_floor_m` (sign kept), and uses e_p1
    /// itself above it.
    #[test]
    fn lookahead_floor_guards_h() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Smc);
        let g = OuterGeometry::from_config(&cfg);
        let (t, theta, l) = (2.1, -0.3, 0.1);
        let (_, dp, dp_dot) = spec_oval_advanced(t, l);
        for (e_m, e1_in_h) in [
            ([0.01, 0.03], 0.05),
            ([-0.01, 0.03], -0.05),
            ([0.07, -0.02], 0.07),
        ] {
            let off = spec_t_inv(theta, e_m);
            let pose = [dp[0] - off[0], dp[1] - off[1], theta];
            let mut law = SmcPosition::new(g.clone(), 1.5, 0.3, Switching::Saturation, 0.05);
            let out = law.step(t, &measured(pose), 0.004);
            let e = [e_m[0] - l, e_m[1]];
            let rhs = spec_smc_rhs(theta, dp_dot, e);
            assert_h_v_is_minus(spec_h(e1_in_h, e_m[1]), out.v_d, rhs);
        }
    }

    /// The crab advance: without α̂ it is the look-ahead advance; at full speed it is that
    /// advance rotated by −α̂ about D; below v0 the rotation is gone; and its derivative is
    /// exact (finite differences of the position along a varying α̂ with its rate), through
    /// the fade between v0 and `full_speed_mps` near the heart's cusps.
    #[test]
    fn crab_target_rotates_the_advance_and_its_derivative_is_exact() {
        let g = OuterGeometry {
            trajectory: Trajectory::heart(),
            ..geometry(OuterMode::Crab)
        };
        let zero = CrabAngle::default();
        let oval = Trajectory::oval().sample(0.9);
        assert_eq!(g.crab_target(&oval, zero), g.advanced_target(&oval));
        let alpha: f64 = 0.4;
        let (dp, _) = g.crab_target(&oval, CrabAngle { alpha, rate: 0.0 });
        let (adv, _) = g.advanced_target(&oval);
        let off = [adv[0] - oval.p[0], adv[1] - oval.p[1]];
        let (s, c) = (-alpha).sin_cos();
        let want = [
            oval.p[0] + c * off[0] - s * off[1],
            oval.p[1] + s * off[0] + c * off[1],
        ];
        assert!((dp[0] - want[0]).abs() < 1e-12 && (dp[1] - want[1]).abs() < 1e-12);
        let cusp = Trajectory::heart().sample(20.0);
        assert_eq!(
            g.crab_target(&cusp, CrabAngle { alpha, rate: 1.0 }),
            g.advanced_target(&cusp)
        );
        let a_of = |t: f64| CrabAngle {
            alpha: 0.3 * (2.0 * t).sin(),
            rate: 0.6 * (2.0 * t).cos(),
        };
        let mut faded = 0;
        for i in 0..400 {
            let t = 18.0 + i as f64 * 0.01;
            let speed = {
                let v = Trajectory::heart().sample(t).v;
                v[0].hypot(v[1])
            };
            if speed > g.v0 && speed < g.crab.full_speed_mps {
                faded += 1;
            }
            let target = |t: f64| g.crab_target(&Trajectory::heart().sample(t), a_of(t));
            assert_rate_is_exact(target, t, "crab");
        }
        assert!(faded > 20, "the fade band was crossed ({faded} samples)");
    }

    /// The crab rotation's fade between v0 and `full_speed_mps`: at a reference speed between
    /// them the advance is rotated by −α̂·(|ẋ_D| − v0)/(full − v0) (its value; the derivative is
    /// checked above), and with `full_speed_mps` at or below v0 (which `validate` allows) the
    /// rotation is off up to v0 inclusive and full just above it, without a division by zero.
    #[test]
    fn crab_rotation_fades_linearly_and_survives_full_speed_below_v0() {
        let g = geometry(OuterMode::Crab);
        let (v0, full, l) = (g.v0, g.crab.full_speed_mps, g.lookahead_m);
        assert_eq!((v0, full, l), (0.2, 0.8, 0.1));
        let alpha = 0.4;
        let at = |g: &OuterGeometry, speed: f64| {
            let s = RefSample {
                p: [1.0, 2.0],
                v: [speed, 0.0],
                a: [0.3, -0.7],
            };
            let (dp, d_dot) = g.crab_target(&s, CrabAngle { alpha, rate: 0.0 });
            assert!(d_dot.iter().all(|x| x.is_finite()));
            // The advance is l along the path (+x), rotated: its angle is the rotation.
            let off = [dp[0] - 1.0, dp[1] - 2.0];
            assert!((off[0].hypot(off[1]) - l).abs() < 1e-12);
            off[1].atan2(off[0])
        };
        for speed in [0.35, 0.5, 0.65] {
            let want = -alpha * (speed - v0) / (full - v0);
            let got = at(&g, speed);
            assert!((got - want).abs() < 1e-12, "speed {speed}: {got} vs {want}");
        }
        assert!(
            (at(&g, 0.9) + alpha).abs() < 1e-12,
            "full above full_speed_mps"
        );
        let low = OuterGeometry {
            crab: msgs::config::CrabParams {
                full_speed_mps: 0.1,
                ..g.crab
            },
            ..g
        };
        assert_eq!(at(&low, v0), 0.0, "no rotation at v0 itself");
        assert!(
            (at(&low, v0 * 1.001) + alpha).abs() < 1e-12,
            "full just above v0"
        );
    }
}
