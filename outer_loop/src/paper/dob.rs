//! The paper's kinematic controller with disturbance observer, (24)–(27).

use super::blend::Blend;
use super::geometry::{h_inv, wheel_yaw_rate_of, Frame, OuterGeometry};
use crate::crab::{CrabEstimator, Direction};
use crate::{Measured, PositionOutput};
use msgs::config::OuterMode;
use msgs::observer::DisturbanceObserver;
use nalgebra::{Matrix2, Vector2};

/// The paper's kinematic controller with disturbance observer, (24)–(27).
#[derive(Debug, Clone)]
pub struct DobPosition {
    pub(super) geometry: OuterGeometry,
    c2: f64,
    observer: DisturbanceObserver,
    crab: CrabEstimator,
    direction: Direction,
    /// T ẋ_D' and h at the previous sample: with the wheel speeds achieved since, (27)'s drift
    /// over the last interval.
    last: Option<(Vector2<f64>, Matrix2<f64>)>,
    blend: Option<Blend>,
    /// `controller.approach_error_m` under a torque limit: the C2·e term uses e clipped to it.
    approach: Option<f64>,
    /// A drive direction to take at the next step (the cusp planner's hand-back).
    pending_direction: Option<f64>,
}

impl DobPosition {
    /// Gains C2, L2 (1/s).
    pub fn new(geometry: OuterGeometry, c2: f64, l2: f64) -> Self {
        let crab_params = geometry.crab;
        DobPosition {
            geometry,
            c2,
            observer: DisturbanceObserver::new(l2),
            crab: CrabEstimator::new(crab_params),
            direction: Direction::with_reverse_angle(crab_params.reverse_angle_rad),
            last: None,
            blend: None,
            approach: None,
            pending_direction: None,
        }
    }

    /// The law with (26)'s C2·e_P term taken on e_P clipped to the length `bound` (m), or on
    /// e_P itself for `None` (the paper's law). The observer always sees the whole e_P.
    pub fn with_approach_error(mut self, bound: Option<f64>) -> Self {
        self.approach = bound;
        self
    }

    /// Mode `crab`: drive in direction `s` (±1) from the next step on, with the bumpless change
    /// of a reversal where it differs from the direction in force (the cusp planner hands back
    /// a robot that may have turned round).
    pub fn take_direction(&mut self, s: f64) {
        self.pending_direction = Some(s);
    }

    /// After a gap (see [`gate`](crate::gate)): keeps d̂_p, restarts the observer's differences
    /// from the next sample.
    pub fn resume(&mut self) {
        self.observer.resume();
        self.crab.resume();
        self.last = None;
    }

    /// One step at time `t` (s) from the measured pose and wheel speeds; `dt` (s) is the time
    /// elapsed since the previous step's sample (ignored on the first step).
    pub fn step(&mut self, t: f64, m: &Measured, dt: f64) -> PositionOutput {
        let r = self.geometry.trajectory.sample(t);
        let (a, mut s, mut flipped) =
            self.geometry
                .crab_angle(&mut self.crab, &mut self.direction, &r, m.pose, dt);
        if let Some(want) = self.pending_direction.take() {
            if self.geometry.mode == OuterMode::Crab && want != s {
                self.direction.reverse();
                s = self.direction.sign();
                flipped = true;
            }
        }
        if flipped {
            // P moved to the other side of M (without the blend e_P jumps by 2l): not a
            // disturbance.
            self.observer.resume();
            self.last = None;
            // d_p2 = −ω_s e_p1 − η̇ of (22), ω_s the slip's yaw rate, and e_p1 ≈ s·l jumps by
            // 2·s·l (s the new sign): shift d̂_p2 by what the flip itself changes, with ω_s =
            // θ̇ (poses) − the wheels' yaw rate; else the law sees a 2·ω_s·l step in d̂_p2 and
            // asks for a yaw-rate step of 2·ω_s (measured: 1 000 N·m impulses on the oval).
            if let Some(w) = self.crab.yaw_rate() {
                let g = &self.geometry;
                let w_slip = w - wheel_yaw_rate_of(g, m.wheel_speed);
                self.observer
                    .shift([0.0, -w_slip * 2.0 * s * g.lookahead_m]);
            }
        }
        let g = &self.geometry;
        let off = Blend::step(&mut self.blend, g, t, &r, a, m.pose, s, flipped);
        let f = g.frame(&r, m.pose, a, s, off);
        self.crab.record_track_error(f.e.norm());
        let (v_d, d_hat) = self.law(&f, m.wheel_speed, dt);
        PositionOutput {
            v_d,
            desired: f.desired,
            target: f.target,
            e_p: f.e.into(),
            d_hat,
        }
    }

    /// (24)–(27) on one frame, with the wheel speeds achieved since the previous sample: returns
    /// (v_d, d̂_p).
    fn law(&mut self, f: &Frame, wheel_speed: [f64; 2], dt: f64) -> ([f64; 2], [f64; 2]) {
        // (27)'s known drift of e_p over the interval that just ended, T ẋ_D + h v with T ẋ_D and
        // h of the previous sample. Deviation (SPEC §4): v is the wheel speeds actually
        // achieved (measured now, at the end of the interval), not the command v1 + v2 (then
        // T ẋ_D + h v = h v2): when the velocity loop lags or saturates, a command-fed observer
        // reads the tracking error as a disturbance and winds up (measured: a 250 ms stall of
        // this loop diverged that way); fed the achieved speeds it estimates d_p only.
        let drift = self
            .last
            .map(|(t_xdot, h)| t_xdot + h * Vector2::from(wheel_speed))
            .unwrap_or_else(Vector2::zeros);
        // d̂_p = z_p + K e_p, the discretisation of (27) (SPEC §3, msgs::observer); 0 at first.
        let d_hat = Vector2::from(self.observer.estimate(f.e.into(), dt, drift.into()));
        let hi = h_inv(&f.h);
        // (24): v1 = −h⁻¹ T ẋ_D (ẋ_D' in lookahead)
        let v1 = -(hi * f.t_xdot);
        // (26), sign corrected (§7.2): v2 = −h⁻¹ (C2 e_p + d̂_p). Deviation under a torque
        // limit: e_p clipped to `approach_error_m`. Far off track the lever of the yaw term is
        // l (P's distance from M), so the law asks ω ≈ C2·|e_P|/l: 30 rad/s at 1.5 m, which no
        // limited motor holds (see `governor`); clipped, it asks an approach at C2 times the
        // bound.
        let e = match self.approach {
            Some(bound) if f.e.norm() > bound => f.e * (bound / f.e.norm()),
            _ => f.e,
        };
        let v2 = -(hi * (e * self.c2 + d_hat));
        self.last = Some((f.t_xdot, f.h));
        ((v1 + v2).into(), d_hat.into())
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::*;
    use crate::paper::{PaperLaw, PositionController};
    use msgs::config::{Config, ControllerKind};

    /// At a reversal d̂_p2 moves by exactly what the reversal changes in d_p2 = −ω_s·e_p1 − η̇
    /// of (22): e_p1 ≈ s·l flips, so d̂_p2 → d̂_p2 − 2·ω_s·s·l (s the new sign), with ω_s the
    /// poses' yaw rate (here −2 rad/s) minus the wheels', r(φ̇R − φ̇L)/(2b) = 0.5 rad/s.
    #[test]
    fn a_reversal_shifts_d_hat_p2_by_the_slip_yaw_rate_term() {
        let mut g = geometry(OuterMode::Crab);
        // M is held on D at 1.2–2 rad off its heading (|e_P| ≈ 2l·sin(α/2) > l without the
        // rotation): the rotation always applied, as once faded in.
        g.crab.fade_s = 0.0;
        let mut c = DobPosition::new(g.clone(), 2.0, 300.0);
        let dt = 0.004;
        let wheels = [3.0, 1.0];
        let mut prev: Option<PositionOutput> = None;
        let mut seen = 0;
        for i in 0..200 {
            let t = i as f64 * dt;
            let r = g.trajectory.sample(t);
            let psi = r.v[1].atan2(r.v[0]);
            let m = Measured {
                pose: [r.p[0], r.p[1], psi - (1.2 + t)],
                wheel_speed: wheels,
            };
            let o = c.step(t, &m, dt);
            if let Some(p) = prev {
                let jump = (o.target[0] - p.target[0]).hypot(o.target[1] - p.target[1]);
                if jump > 1.5 * g.lookahead_m {
                    seen += 1;
                    let w_slip = -2.0 - g.r * (wheels[0] - wheels[1]) / (2.0 * g.b);
                    // The new sign is s = −1: shift −ω_s·2·s·l = 2·ω_s·l.
                    let s_new = -1.0;
                    let want = -w_slip * 2.0 * s_new * g.lookahead_m;
                    assert!((o.d_hat[0] - p.d_hat[0]).abs() < 1e-12, "d̂_p1 kept");
                    assert!(
                        (o.d_hat[1] - p.d_hat[1] - want).abs() < 1e-6,
                        "d̂_p2 moved {} for {want}",
                        o.d_hat[1] - p.d_hat[1]
                    );
                }
            }
            prev = Some(o);
        }
        assert_eq!(seen, 1);
    }

    /// (27) discretised as SPEC §3 says, driven by the error model it assumes,
    /// `e_{k+1} = e_k + Δt (T ẋ_D + h v + d_p)` with v the wheel speeds achieved over the step
    /// (here: not the command, which the wheels follow only halfway), h changing every step and
    /// a constant d_p:
    /// the estimation error shrinks by exactly e^{−L2 Δt} per step at 1, 4, 8 and 20 ms (the old
    /// form's 1 − L2Δt is −0.2 at 4 ms and outside the unit circle beyond 6.7 ms).
    #[test]
    fn outer_observer_pole_is_exp_minus_l2_dt() {
        let g = geometry(OuterMode::Lookahead);
        let l2 = 300.0;
        let d = Vector2::new(0.3, -0.8);
        for dt in [0.001, 0.004, 0.008, 0.020] {
            let mut c = DobPosition::new(g.clone(), 2.0, l2);
            let mut e = Vector2::new(0.2, 0.1);
            let t_xdot = Vector2::new(0.5, -0.2);
            let pole = (-l2 * dt).exp();
            let mut prev: Option<Vector2<f64>> = None;
            let mut achieved = Vector2::new(3.0, -1.0);
            let mut v_prev = Vector2::new(3.0, -1.0);
            for _ in 0..10 {
                let h = g.h(0.1 + e[0], e[1]);
                let f = Frame {
                    desired: [0.0; 2],
                    target: [0.0; 2],
                    e,
                    h,
                    t_xdot,
                };
                let (v, d_hat) = c.law(&f, achieved.into(), dt);
                let v = Vector2::from(v);
                let err = Vector2::from(d_hat) - d;
                if let Some(p) = prev {
                    for i in 0..2 {
                        assert!(
                            (err[i] - pole * p[i]).abs() < 1e-12,
                            "dt = {dt}: error {} after {}, expected pole {pole}",
                            err[i],
                            p[i]
                        );
                    }
                }
                prev = Some(err);
                // The wheels get halfway from their last speed to the command.
                achieved = (v_prev + v) / 2.0;
                e += (t_xdot + h * achieved + d) * dt;
                v_prev = achieved;
            }
        }
    }

    /// With the kinematics exactly as the law assumes (wheels follow v_d, no slip), the
    /// regulated error decays like e^{−C2 t}, at 1 kHz and at 50 Hz (where the old observer
    /// discretisation was unstable).
    #[test]
    fn dob_law_regulates_the_look_ahead_point() {
        for dt in [1e-3, 2e-2] {
            regulates_at(dt);
        }
    }

    fn regulates_at(dt: f64) {
        let g = geometry(OuterMode::Lookahead);
        let mut c = DobPosition::new(g.clone(), 2.0, 300.0);
        let (r, b) = (g.r, g.b);
        let mut pose = [0.7, 1.2, 0.0];
        let n = (3.0 / dt).round() as usize;
        let mut e0 = None;
        let mut wheels = [0.0; 2];
        for k in 0..n {
            let t = k as f64 * dt;
            let out = c.step(
                t,
                &Measured {
                    pose,
                    wheel_speed: wheels,
                },
                dt,
            );
            // Perfect velocity loop: the wheels run at v_d over the step.
            wheels = out.v_d;
            e0.get_or_insert(Vector2::from(out.e_p).norm());
            let [wr, wl] = out.v_d;
            let fwd = r * (wr + wl) / 2.0;
            let om = r * (wr - wl) / (2.0 * b);
            pose[0] += fwd * pose[2].cos() * dt;
            pose[1] += fwd * pose[2].sin() * dt;
            pose[2] += om * dt;
        }
        let out = c.step(
            3.0,
            &Measured {
                pose,
                wheel_speed: wheels,
            },
            dt,
        );
        let e = Vector2::from(out.e_p).norm();
        let bound = e0.unwrap() * (-2.0_f64 * 3.0).exp() * 1.5 + 1e-3;
        assert!(e < bound, "dt = {dt}: |e_P| = {e}, bound {bound}");
    }

    /// (24)–(27) through `DobPosition::step`: the first step is −h⁻¹(T ẋ_D' + C2 e_P) (d̂_p = 0);
    /// the second's d̂_p is SPEC §3's recurrence with the drift T ẋ_D' + h v of the first
    /// sample and the wheel speeds measured at the second, and its v_d is (24) + (26) with it.
    #[test]
    fn dob_steps_are_24_to_27() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let (c2, l2, l, dt) = (2.0, 300.0, 0.1, 0.004);
        let mut c = DobPosition::new(OuterGeometry::from_config(&cfg), c2, l2);
        let frame_at = |t: f64, pose: [f64; 3]| {
            let (_, dp, dp_dot) = spec_oval_advanced(t, l);
            let e_m = spec_t(pose[2], [dp[0] - pose[0], dp[1] - pose[1]]);
            (
                [e_m[0] - l, e_m[1]],
                spec_h(e_m[0], e_m[1]),
                spec_t(pose[2], dp_dot),
            )
        };
        let (t0, pose0) = (1.0, [1.6, 0.5, 0.2]);
        let out0 = c.step(t0, &measured(pose0), dt);
        let (e0, h0, tx0) = frame_at(t0, pose0);
        assert_eq!(out0.d_hat, [0.0; 2]);
        assert_h_v_is_minus(h0, out0.v_d, [tx0[0] + c2 * e0[0], tx0[1] + c2 * e0[1]]);

        let (t1, pose1) = (t0 + dt, [1.603, 0.497, 0.21]);
        let wheels = [2.5, 1.5];
        let out1 = c.step(
            t1,
            &Measured {
                pose: pose1,
                wheel_speed: wheels,
            },
            dt,
        );
        let (e1, h1, tx1) = frame_at(t1, pose1);
        let drift = [
            tx0[0] + h0[0][0] * wheels[0] + h0[0][1] * wheels[1],
            tx0[1] + h0[1][0] * wheels[0] + h0[1][1] * wheels[1],
        ];
        let a = (-l2 * dt).exp();
        let k = (1.0 - a) / dt;
        let d_hat = [
            k * (e1[0] - e0[0]) - (1.0 - a) * drift[0],
            k * (e1[1] - e0[1]) - (1.0 - a) * drift[1],
        ];
        for (i, (got, want)) in out1.d_hat.iter().zip(d_hat).enumerate() {
            assert!(
                (got - want).abs() < 1e-9 * (1.0 + want.abs()),
                "d̂[{i}] = {got}, want {want}"
            );
        }
        assert!(d_hat[0].abs() > 0.1 && d_hat[1].abs() > 0.1);
        assert_h_v_is_minus(
            h1,
            out1.v_d,
            [
                tx1[0] + c2 * e1[0] + d_hat[0],
                tx1[1] + c2 * e1[1] + d_hat[1],
            ],
        );
    }

    /// `with_approach_error`: (26)'s C2·e_P term takes e_P clipped to the bound, in the first
    /// step (d̂_p = 0) and after it (the observer sees the whole e_P); a bound above |e_P|
    /// changes nothing. `from_config` sets it only under a torque limit.
    #[test]
    fn approach_error_clips_only_the_c2_term() {
        let mut cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let (c2, l) = (2.0, 0.1);
        let g = OuterGeometry::from_config(&cfg);
        let (t, pose) = (1.0, [0.4, 1.1, 1.0]);
        let (_, dp, dp_dot) = spec_oval_advanced(t, l);
        let e_m = spec_t(pose[2], [dp[0] - pose[0], dp[1] - pose[1]]);
        let e = [e_m[0] - l, e_m[1]];
        let norm = e[0].hypot(e[1]);
        assert!(norm > 0.5, "far off track: |e_P| = {norm}");
        let (h, tx) = (spec_h(e_m[0], e_m[1]), spec_t(pose[2], dp_dot));
        let bound = 0.25;
        let mut c = DobPosition::new(g.clone(), c2, 300.0).with_approach_error(Some(bound));
        let out = c.step(t, &measured(pose), 0.004);
        let k = bound / norm;
        assert_h_v_is_minus(h, out.v_d, [tx[0] + c2 * k * e[0], tx[1] + c2 * k * e[1]]);
        for (got, want) in out.e_p.iter().zip(e) {
            assert!((got - want).abs() < 1e-12, "e_P is reported whole");
        }
        let mut wide = DobPosition::new(g.clone(), c2, 300.0).with_approach_error(Some(2.0 * norm));
        let mut paper = DobPosition::new(g.clone(), c2, 300.0);
        assert_eq!(
            wide.step(t, &measured(pose), 0.004),
            paper.step(t, &measured(pose), 0.004)
        );
        let law = |cfg: &Config| match PositionController::from_config(cfg).law {
            PaperLaw::Dob(d) => d.approach,
            PaperLaw::Smc(_) => unreachable!(),
        };
        assert_eq!(law(&cfg), None);
        cfg.robot.torque_limit_nm = Some(20.0);
        cfg.controller.approach_error_m = 0.3;
        assert_eq!(law(&cfg), Some(0.3));
    }

    /// `resume` keeps d̂_p through a gap in which the pose jumped: the next step reports the
    /// held estimate (without the resume, the jump is read as a disturbance); the same through
    /// `PositionController`.
    #[test]
    fn dob_resume_holds_the_estimate() {
        let cfg = config(OuterMode::Lookahead, ControllerKind::Dob);
        let dt = 0.004;
        let run_up = |pc: &mut PositionController| {
            let mut last = PositionOutput::default();
            for k in 0..30 {
                let t = k as f64 * dt;
                let pose = [0.7 + 0.5 * t, 1.2 - 0.3 * t, 0.1 * t];
                last = pc.step(
                    t,
                    &Measured {
                        pose,
                        wheel_speed: [1.0, 2.0],
                    },
                    dt,
                );
            }
            last
        };
        let mut pc = PositionController::from_config(&cfg);
        assert!(matches!(pc.law, PaperLaw::Dob(_)));
        let held = run_up(&mut pc).d_hat;
        assert!(held[0].abs() > 1e-3 && held[1].abs() > 1e-3, "{held:?}");
        let mut cold = pc.clone();
        pc.resume();
        let jumped = measured([0.2, 1.9, 0.5]);
        assert_eq!(pc.step(0.2, &jumped, 0.1).d_hat, held);
        let d = cold.step(0.2, &jumped, 0.1).d_hat;
        assert!(
            (d[0] - held[0]).abs() > 1e-2,
            "without resume: {d:?} vs {held:?}"
        );
    }
}
