//! The velocity controllers of the paper and its baseline, DOB (19)–(20) and SMC (SPEC §5),
//! with the nominal dynamics they share (see the crate's documentation).

use crate::recovery::Recovery;
use msgs::config::{RobotParams, Switching};
use msgs::observer::DisturbanceObserver;
use msgs::robot::wheel_yaw_rate;
use nalgebra::{Matrix2, Vector2};

/// Output of one velocity-loop step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityOutput {
    /// Torque (τR, τL) to apply, after saturation, N·m.
    pub tau: [f64; 2],
    /// Wheel-speed error e_v = v − v_d, rad/s.
    pub e_v: [f64; 2],
    /// Disturbance estimate d̂_v, rad/s² (zero for SMC).
    pub d_hat: [f64; 2],
}

/// Nominal M, M⁻¹ and the B coefficient known to the controller.
#[derive(Debug, Clone, Copy)]
struct NominalDynamics {
    params: RobotParams,
    m: Matrix2<f64>,
    m_inv: Matrix2<f64>,
    b_coeff: f64,
}

impl NominalDynamics {
    fn new(params: RobotParams) -> Self {
        let c = msgs::robot::coeffs(&params);
        let m = Matrix2::new(c.m11, c.m12, c.m12, c.m11);
        NominalDynamics {
            params,
            m,
            m_inv: m.try_inverse().expect("nominal M is positive definite"),
            b_coeff: c.b_coeff,
        }
    }

    /// B of (2) with ω from the measured wheel speeds only (no slip is measured).
    fn b(&self, v: &Vector2<f64>) -> Matrix2<f64> {
        let bw = self.b_coeff * wheel_yaw_rate(&self.params, v[0], v[1]);
        Matrix2::new(0.0, bw, -bw, 0.0)
    }
}

/// The torque limit, yaw first: τ = (c + δ, c − δ) with the yaw torque δ = (τR − τL)/2 clamped
/// to ±l, then the common torque c = (τR + τL)/2 to what is left, ±(l − |δ|); each wheel stays
/// within ±l. Clamping each wheel on its own instead cut δ whenever the common torque was
/// large: under slip the yaw torque B v needs grows with ω times the wheel speed, so losing
/// it let the robot spin up (measured: the heart at 20 N·m spun at 5 rad/s and diverged).
/// A common-torque shortfall changes the speed along the heading instead; under the forward
/// slip that is not always a slow-down (where the yaw takes the whole limit, as at the heart's
/// cusps, the wheels' common speed falls towards 0 and the slip carries M on at up to
/// 1.7 m/s), but it is the lesser loss: a prototype measured scaling both wheels alike, and
/// common torque first, worse on the heart at 20, 30 and 50 N·m (max error ±2 s of the cusps
/// up to 1.8 and 3.0 m against 1.05 m; common-first diverged at 30 N·m).
pub fn saturate(tau: Vector2<f64>, limit: Option<f64>) -> Vector2<f64> {
    match limit {
        Some(l) if tau[0].abs() <= l && tau[1].abs() <= l => tau,
        Some(l) => {
            let yaw = (0.5 * (tau[0] - tau[1])).clamp(-l, l);
            let left = l - yaw.abs();
            let common = (0.5 * (tau[0] + tau[1])).clamp(-left, left);
            Vector2::new(common + yaw, common - yaw)
        }
        None => tau,
    }
}

/// The paper's velocity controller with disturbance observer, (19)–(20).
#[derive(Debug, Clone, Copy)]
pub struct DobVelocity {
    nominal: NominalDynamics,
    c1: f64,
    torque_limit: Option<f64>,
    observer: DisturbanceObserver,
    /// (20)'s known drift of e_v over the step that started at the previous sample.
    drift: [f64; 2],
    /// The previous step's reference, rad/s.
    v_d_prev: [f64; 2],
    /// Steps after a restart in which a jump of the reference is not taken as a disturbance.
    settling: u8,
    /// The faster decay of the error a gap leaves ([`DobVelocity::with_recovery`]).
    recovery: Recovery,
}

/// Steps after [`DobVelocity::resume`] whose reference jumps are rebased: the first step after
/// a stall may run on the held (stale) reference and the next on the fresh one.
const RESTART_STEPS: u8 = 2;

impl DobVelocity {
    /// Gains C1, L1 (1/s), nominal parameters and an optional torque limit (N·m).
    pub fn new(params: RobotParams, c1: f64, l1: f64, torque_limit: Option<f64>) -> Self {
        DobVelocity {
            nominal: NominalDynamics::new(params),
            c1,
            torque_limit,
            observer: DisturbanceObserver::new(l1),
            drift: [0.0; 2],
            v_d_prev: [0.0; 2],
            settling: 0,
            recovery: Recovery::NONE,
        }
    }

    /// The same, with the error a gap leaves decaying at `c_recover` (1/s, at least C1)
    /// instead of C1 after each [`Self::resume`], as far as the torque limit leaves room
    /// ([`Recovery`]).
    pub fn with_recovery(mut self, c_recover: f64) -> Self {
        self.recovery = Recovery::new(self.c1, c_recover);
        self
    }

    /// After a gap (see [`gate`]): keeps d̂_v, restarts the observer's differences from the next
    /// sample, and for [`RESTART_STEPS`] steps takes a jump of the reference as known, not as a
    /// disturbance. Deviation from (20): there e_v = v − v_d, so a step of v_d is a step of e_v
    /// and enters d̂_v as K·Δv_d; after a stall the reference jumps from the held one (or the
    /// stale-reference stop) to the fresh one, and that impulse (measured: −490 and −660 N·m
    /// one tick after a 100 ms stall on the oval, the robot thrown 0.6 m off) is not a
    /// disturbance of the plant.
    pub fn resume(&mut self) {
        self.observer.resume();
        self.settling = RESTART_STEPS;
        self.recovery.start();
    }

    /// One step: measured wheel speeds `v`, reference `v_d` (rad/s), and `dt` (s), the time
    /// elapsed since the previous step's sample (ignored on the first step).
    pub fn step(&mut self, v: [f64; 2], v_d: [f64; 2], dt: f64) -> VelocityOutput {
        let v = Vector2::from(v);
        let e = v - Vector2::from(v_d);
        let nd = &self.nominal;
        if self.settling > 0 {
            self.settling -= 1;
            // The previous error as if measured against this reference (see `resume`).
            let jump = [v_d[0] - self.v_d_prev[0], v_d[1] - self.v_d_prev[1]];
            self.observer.shift_error([-jump[0], -jump[1]]);
        }
        self.v_d_prev = v_d;
        // d̂_v = z_v + K e_v, the discretisation of (20) (SPEC §3, msgs::observer); 0 at first.
        let d_hat = Vector2::from(self.observer.estimate(e.into(), dt, self.drift));
        let b = nd.b(&v);
        // (19): τ = (B − M C1) e_v − M d̂_v, then the torque limit.
        let tau1 = (b - nd.m * self.c1) * e - nd.m * d_hat;
        // Deviation from (19) after a gap only: C1 + s in place of C1 ([`Recovery`]); the
        // first step after the gap does not count towards its window (its Δt is the gap).
        let first = self.settling + 1 == RESTART_STEPS;
        let tau1 = self.recovery.apply(
            tau1,
            nd.m * e,
            self.torque_limit,
            if first { 0.0 } else { dt },
        );
        let tau = saturate(tau1, self.torque_limit);
        // (20)'s known drift of e_v over the coming step, −M⁻¹B e_v + M⁻¹τ, fed the applied
        // (saturated) torque.
        self.drift = (nd.m_inv * tau - nd.m_inv * b * e).into();
        VelocityOutput {
            tau: tau.into(),
            e_v: e.into(),
            d_hat: d_hat.into(),
        }
    }
}

/// Sliding-mode velocity controller of SPEC §5. The paper's reference [18] gives no equations;
/// this is the conventional law with the exponential reaching law (Gao & Hung):
/// `τ = B e_v − M (C_v e_v + K_v sw(e_v))`, which gives `ė_v = −C_v e_v − K_v sw(e_v) + d_v`.
/// The linear part is the DOB law's (C_v = C1 by default), so the comparison isolates what the
/// observer adds: the switching term replaces `−d̂_v`. Where K_v > |d_v| the surface e_v = 0 is
/// reached; otherwise |e_v| stays bounded by (|d_v| − K_v)/C_v. SPEC §5's bare
/// `τ = B e_v − M K_v sgn(e_v)` is the special case C_v = 0.
#[derive(Debug, Clone, Copy)]
pub struct SmcVelocity {
    nominal: NominalDynamics,
    c_v: f64,
    k_v: f64,
    switching: Switching,
    phi: f64,
    torque_limit: Option<f64>,
}

impl SmcVelocity {
    /// Gains C_v (1/s), K_v (rad/s²), switching function and boundary layer φ (rad/s).
    pub fn new(
        params: RobotParams,
        c_v: f64,
        k_v: f64,
        switching: Switching,
        phi: f64,
        torque_limit: Option<f64>,
    ) -> Self {
        SmcVelocity {
            nominal: NominalDynamics::new(params),
            c_v,
            k_v,
            switching,
            phi,
            torque_limit,
        }
    }

    /// One step: measured wheel speeds `v`, reference `v_d`; `dt` is unused (static law).
    pub fn step(&mut self, v: [f64; 2], v_d: [f64; 2], _dt: f64) -> VelocityOutput {
        let v = Vector2::from(v);
        let e = v - Vector2::from(v_d);
        let sw = e.map(|s| self.switching.apply(s, self.phi));
        let nd = &self.nominal;
        let tau = saturate(
            nd.b(&v) * e - nd.m * (e * self.c_v + sw * self.k_v),
            self.torque_limit,
        );
        VelocityOutput {
            tau: tau.into(),
            e_v: e.into(),
            d_hat: [0.0; 2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed loop on the exactly known error dynamics plus a constant unknown d_v: the estimate
    /// must converge as `d̂ = d (1 − e^{−L1 t})` (observer error dynamics ė_d = −L1 e_d).
    #[test]
    fn constant_disturbance_estimated_at_rate_l1() {
        let params = RobotParams::default();
        let (c1, l1, dt) = (2.0, 200.0, 1e-4);
        let mut ctl = DobVelocity::new(params, c1, l1, None);
        let nd = NominalDynamics::new(params);
        let d = Vector2::new(3.0, -1.5);
        let v_d = Vector2::new(2.0, 1.0);
        let mut v = v_d;
        let mut t = 0.0;
        let mut worst = 0.0_f64;
        for _ in 0..1000 {
            let out = ctl.step(v.into(), v_d.into(), dt);
            let expected = d * (1.0 - (-l1 * t).exp());
            let got = Vector2::from(out.d_hat);
            worst = worst.max((got - expected).norm() / d.norm());
            // Plant: v̇ = −M⁻¹B e + M⁻¹τ + d (with v_d constant), fine Euler substeps.
            let tau = Vector2::from(out.tau);
            for _ in 0..10 {
                let e = v - v_d;
                let vdot = -nd.m_inv * nd.b(&v) * e + nd.m_inv * tau + d;
                v += vdot * (dt / 10.0);
            }
            t += dt;
        }
        let final_err = (Vector2::from(ctl.step(v.into(), v_d.into(), dt).d_hat) - d).norm();
        assert!(final_err < 1e-3 * d.norm(), "final error {final_err}");
        assert!(worst < 0.03, "deviation from the exponential: {worst}");
    }

    /// (20) discretised as SPEC §3 says, wired through the controller and driven by the error
    /// model it assumes, `e_{k+1} = e_k + Δt (−M⁻¹B e_k + M⁻¹τ_k + d)` (B from the measured
    /// speeds, which change every step): the estimation error shrinks by exactly e^{−L1 Δt} per
    /// step at 1, 4, 8 and 20 ms.
    #[test]
    fn velocity_observer_pole_is_exp_minus_l1_dt() {
        let params = RobotParams::default();
        let nd = NominalDynamics::new(params);
        let l1 = 200.0;
        let d = Vector2::new(4.0, -2.5);
        let v_d = Vector2::new(3.0, 1.0);
        for dt in [0.001, 0.004, 0.008, 0.020] {
            let mut ctl = DobVelocity::new(params, 2.0, l1, None);
            let pole = (-l1 * dt).exp();
            let mut v = v_d + Vector2::new(0.5, -0.3);
            let mut prev: Option<Vector2<f64>> = None;
            for _ in 0..10 {
                let out = ctl.step(v.into(), v_d.into(), dt);
                let err = Vector2::from(out.d_hat) - d;
                if let Some(p) = prev {
                    for i in 0..2 {
                        assert!(
                            (err[i] - pole * p[i]).abs() < 1e-9,
                            "dt = {dt}: error {} after {}, pole {pole}",
                            err[i],
                            p[i]
                        );
                    }
                }
                prev = Some(err);
                let e = v - v_d;
                let tau = Vector2::from(out.tau);
                v += (-nd.m_inv * nd.b(&v) * e + nd.m_inv * tau + d) * dt;
            }
        }
    }

    /// The controller does something: on a plant with the error dynamics it assumes, a
    /// constant disturbance and a 20 ms step (L1Δt = 4: the old discretisation diverged), the
    /// wheel-speed error goes to zero.
    #[test]
    fn velocity_loop_converges_at_long_steps() {
        let params = RobotParams::default();
        let nd = NominalDynamics::new(params);
        let d = Vector2::new(4.0, -2.5);
        let v_d = Vector2::new(3.0, 1.0);
        let dt = 0.02;
        let mut ctl = DobVelocity::new(params, 2.0, 200.0, None);
        let mut v = Vector2::new(0.0, 0.0);
        let e0 = (v - v_d).norm();
        for _ in 0..300 {
            let out = ctl.step(v.into(), v_d.into(), dt);
            let e = v - v_d;
            v += (-nd.m_inv * nd.b(&v) * e + nd.m_inv * Vector2::from(out.tau) + d) * dt;
        }
        let e = (v - v_d).norm();
        assert!(e < 1e-3 * e0, "|e_v| = {e} after 6 s (from {e0})");
    }

    #[test]
    fn smc_sign_has_no_state_and_opposes_error() {
        let mut c = SmcVelocity::new(
            RobotParams::default(),
            0.0,
            30.0,
            Switching::Sign,
            0.5,
            None,
        );
        let out = c.step([1.0, 1.0], [0.0, 0.0], 1e-3);
        // ω = 0 so B = 0; τ = −M K sgn(e) = −30 (m11 + m12) on both wheels.
        let m = msgs::robot::coeffs(&RobotParams::default());
        assert!((out.tau[0] + 30.0 * (m.m11 + m.m12)).abs() < 1e-12);
    }

    /// SPEC §1's M and B for the nominal parameters, restated from the formulas (not from
    /// `DynamicsCoeffs`): (m11, m12, mG r²/(2b)).
    fn spec_m_and_b_coeff() -> (f64, f64, f64) {
        let (m_g, m_w, i_g, i_w, i_d, a, b, r) = (10.0, 2.0, 4.0, 0.1, 0.05, 0.2, 0.3, 0.15);
        let m11 = m_g * (r * r / 4.0 + a * a * r * r / (4.0 * b * b))
            + r * r / (4.0 * b * b) * (i_g + 2.0 * i_d)
            + 2.0 * m_w * r * r
            + i_w;
        let m12 = m_g * (r * r / 4.0 - a * a * r * r / (4.0 * b * b))
            - r * r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        (m11, m12, m_g * r * r / (2.0 * b))
    }

    /// `B e − M x` of (19) written out component by component, with B from the measured wheel
    /// speeds `v` (ω = r(vR − vL)/(2b), B = mG r²/(2b) ω [[0, 1], [−1, 0]]).
    fn spec_b_e_minus_m_x(v: [f64; 2], e: [f64; 2], x: [f64; 2]) -> [f64; 2] {
        let (m11, m12, bc) = spec_m_and_b_coeff();
        let omega = 0.15 * (v[0] - v[1]) / (2.0 * 0.3);
        let bw = bc * omega;
        [
            bw * e[1] - (m11 * x[0] + m12 * x[1]),
            -bw * e[0] - (m12 * x[0] + m11 * x[1]),
        ]
    }

    fn assert_close(got: [f64; 2], want: [f64; 2], what: &str) {
        for i in 0..2 {
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * (1.0 + want[i].abs()),
                "{what}[{i}]: got {}, want {}",
                got[i],
                want[i]
            );
        }
    }

    /// The first step of the DOB law (d̂_v = 0) is exactly (19)'s `(B − M C1) e_v`, with the
    /// robot turning (vR ≠ vL, so B ≠ 0 and its antisymmetry shows) and unequal wheel errors.
    #[test]
    fn dob_first_step_is_law_19_with_the_measured_yaw_rate() {
        let c1 = 2.0;
        let mut ctl = DobVelocity::new(RobotParams::default(), c1, 200.0, None);
        let (v, v_d) = ([5.0, 2.0], [4.0, 3.5]);
        let e = [1.0, -1.5];
        let out = ctl.step(v, v_d, 1e-3);
        assert_eq!(out.e_v, e);
        assert_eq!(out.d_hat, [0.0; 2], "d̂ starts at 0");
        let want = spec_b_e_minus_m_x(v, e, [c1 * e[0], c1 * e[1]]);
        assert_close(out.tau, want, "τ");
        // The B term is not negligible here, so the check above sees its sign.
        let (_, _, bc) = spec_m_and_b_coeff();
        assert!(bc * 0.75 * 1.5 > 0.4);
    }

    /// On a later step, (19)'s `− M d̂_v` term: τ = (B − M C1) e_v − M d̂_v with the d̂_v the
    /// step reports, and d̂_v is the observer recurrence of SPEC §3 fed (20)'s drift
    /// `−M⁻¹B e + M⁻¹τ` of the previous step (recomputed here from its τ and e).
    #[test]
    fn dob_later_step_subtracts_m_times_the_estimate() {
        let (c1, l1, dt) = (2.0, 200.0, 1e-3);
        let mut ctl = DobVelocity::new(RobotParams::default(), c1, l1, None);
        let (v0, v_d) = ([5.0, 2.0], [4.0, 3.5]);
        let first = ctl.step(v0, v_d, dt);
        let v1 = [4.2, 3.0];
        let out = ctl.step(v1, v_d, dt);
        let e1 = [v1[0] - v_d[0], v1[1] - v_d[1]];
        assert_eq!(out.e_v, e1);
        // Drift over the first step: M⁻¹(τ0 − B(v0) e0), from the 2×2 inverse by hand.
        let (m11, m12, bc) = spec_m_and_b_coeff();
        let det = m11 * m11 - m12 * m12;
        let bw = bc * 0.15 * (v0[0] - v0[1]) / 0.6;
        let e0 = first.e_v;
        let rhs = [first.tau[0] - bw * e0[1], first.tau[1] + bw * e0[0]];
        let drift = [
            (m11 * rhs[0] - m12 * rhs[1]) / det,
            (-m12 * rhs[0] + m11 * rhs[1]) / det,
        ];
        let a = (-l1 * dt).exp();
        let k = (1.0 - a) / dt;
        let d_hat = [
            k * (e1[0] - e0[0]) - (1.0 - a) * drift[0],
            k * (e1[1] - e0[1]) - (1.0 - a) * drift[1],
        ];
        assert_close(out.d_hat, d_hat, "d̂");
        assert!(d_hat[0].abs() > 1.0 && d_hat[1].abs() > 1.0);
        let x = [c1 * e1[0] + d_hat[0], c1 * e1[1] + d_hat[1]];
        assert_close(out.tau, spec_b_e_minus_m_x(v1, e1, x), "τ");
    }

    /// The torque limit holds each wheel within [−limit, limit], both signs, and leaves a torque
    /// inside it untouched.
    #[test]
    fn torque_limit_clamps_both_signs_and_passes_small_torques() {
        let limit = 0.5;
        let mut ctl = DobVelocity::new(RobotParams::default(), 2.0, 200.0, Some(limit));
        // At rest, e = (−10, 10): (19) gives τ = −2 M e, far beyond the limit on both sides.
        let out = ctl.step([0.0, 0.0], [10.0, -10.0], 1e-3);
        assert_eq!(out.tau, [limit, -limit]);
        let mut ctl = DobVelocity::new(RobotParams::default(), 2.0, 200.0, Some(limit));
        let out = ctl.step([0.0, 0.0], [-10.0, 10.0], 1e-3);
        assert_eq!(out.tau, [-limit, limit]);
        let mut ctl = DobVelocity::new(RobotParams::default(), 2.0, 200.0, Some(limit));
        let mut free = DobVelocity::new(RobotParams::default(), 2.0, 200.0, None);
        let small = ctl.step([0.0, 0.0], [0.1, 0.05], 1e-3);
        assert_eq!(small.tau, free.step([0.0, 0.0], [0.1, 0.05], 1e-3).tau);
        assert!(small.tau[0].abs() < limit && small.tau[0] != 0.0);
    }

    /// The limit keeps the yaw torque first: (12, −4) at l = 10 is yaw 8, common 4 → common
    /// clamped to 2 → (10, −6); per-wheel clamping would give (10, −4), yaw 7. Yaw beyond l is
    /// clamped to ±l with no common torque; inside the box nothing changes.
    #[test]
    fn saturation_keeps_the_yaw_torque_first() {
        let s = |a: f64, b: f64| <[f64; 2]>::from(saturate(Vector2::new(a, b), Some(10.0)));
        assert_eq!(s(12.0, -4.0), [10.0, -6.0]);
        assert_eq!(s(-4.0, 12.0), [-6.0, 10.0]);
        assert_eq!(s(-12.0, 4.0), [-10.0, 6.0]);
        assert_eq!(s(30.0, -10.0), [10.0, -10.0]);
        assert_eq!(s(30.0, 30.0), [10.0, 10.0]);
        assert_eq!(s(3.0, -9.5), [3.0, -9.5]);
        assert_eq!(s(10.0, 10.0), [10.0, 10.0]);
        assert_eq!(
            <[f64; 2]>::from(saturate(Vector2::new(50.0, -7.0), None)),
            [50.0, -7.0]
        );
        // A small common torque keeps its sign: yaw 9.9, common −0.2 → −0.1 within what is left.
        let [r, l] = s(9.7, -10.1);
        assert!(
            (r - 9.8).abs() < 1e-12 && (l + 10.0).abs() < 1e-12,
            "({r}, {l})"
        );
        for (a, b) in [(25.0, 3.0), (-14.0, -2.0), (9.0, 11.0), (-30.0, 29.0)] {
            let [r, l] = s(a, b);
            assert!(
                r.abs() <= 10.0 + 1e-12 && l.abs() <= 10.0 + 1e-12,
                "{a},{b}"
            );
        }
    }

    /// `resume` (the warm restart after a gap) keeps d̂_v: the next step reports the held
    /// estimate however much e_v jumped across the gap, and the step after that follows the
    /// recurrence again from that sample. Without the resume the jump is read as a disturbance.
    #[test]
    fn dob_resume_holds_the_estimate_across_a_gap() {
        let run_up = |ctl: &mut DobVelocity| {
            let mut last = VelocityOutput::default();
            for k in 0..20 {
                let v = [3.0 + 0.01 * k as f64, 1.0 - 0.02 * k as f64];
                last = ctl.step(v, [3.0, 1.0], 1e-3);
            }
            last
        };
        let mut ctl = DobVelocity::new(RobotParams::default(), 2.0, 200.0, None);
        let held = run_up(&mut ctl).d_hat;
        assert!(held[0] != 0.0 && held[1] != 0.0);
        let mut cold = ctl;
        ctl.resume();
        let after = ctl.step([0.0, 5.0], [3.0, 1.0], 0.1);
        assert_eq!(after.d_hat, held, "held through the gap");
        let not_resumed = cold.step([0.0, 5.0], [3.0, 1.0], 0.1);
        assert!((not_resumed.d_hat[0] - held[0]).abs() > 1.0);
        // The same through the law object the shells use.
        let mut dob = DobVelocity::new(RobotParams::default(), 2.0, 200.0, None);
        run_up(&mut dob);
        let mut vc = crate::VelocityController::with_law(Box::new(dob));
        vc.resume();
        assert_eq!(vc.step([0.0, 5.0], [3.0, 1.0], 0.1).d_hat, held);
        // SMC has no state: resume changes nothing.
        let mut smc = crate::VelocityController::with_law(Box::new(SmcVelocity::new(
            RobotParams::default(),
            2.0,
            30.0,
            Switching::Sign,
            0.5,
            None,
        )));
        let before = smc.step([2.0, 1.0], [1.0, 1.5], 1e-3);
        smc.resume();
        assert_eq!(smc.step([2.0, 1.0], [1.0, 1.5], 1e-3), before);
    }

    /// The recovery's window (crate::recovery) starts at `resume` and runs on the steps'
    /// Δt from the second step after it: a first step 200 ms after the gap leaves it whole.
    #[test]
    fn dob_recovery_window_counts_from_the_step_after_the_gap() {
        let mut ctl =
            DobVelocity::new(RobotParams::default(), 2.0, 200.0, None).with_recovery(20.0);
        ctl.step([1.0, 1.0], [1.0, 1.0], 1e-3);
        assert!(!ctl.recovery.active());
        ctl.resume();
        ctl.step([1.5, 1.0], [1.0, 1.0], 0.2);
        let mut steps = 0;
        while ctl.recovery.active() && steps < 1000 {
            ctl.step([1.5, 1.0], [1.0, 1.0], 1e-3);
            steps += 1;
        }
        assert!(
            (250..=251).contains(&steps),
            "{steps} steps of 1 ms after the first"
        );
    }

    /// For [`RESTART_STEPS`] steps after `resume` a jump of the reference is known, not a
    /// disturbance: the estimate is the one of a reference that had not jumped (to rounding),
    /// and after those steps a jump is read as the observer reads any change of e_v.
    #[test]
    fn dob_after_resume_takes_a_reference_jump_as_known_for_its_restart_steps() {
        let mut ctl = DobVelocity::new(RobotParams::default(), 2.0, 200.0, None);
        for k in 0..20 {
            let v = [3.0 + 0.01 * k as f64, 1.0 - 0.02 * k as f64];
            ctl.step(v, [3.0, 1.0], 1e-3);
        }
        ctl.resume();
        ctl.step([3.1, 0.7], [3.0, 1.0], 0.05);
        let (mut jumped, mut steady, mut plain) = (ctl, ctl, ctl);
        // An unchanged reference shifts nothing: the step is the one without the restart rule.
        plain.settling = 0;
        assert_eq!(
            steady.clone().step([3.2, 0.6], [3.0, 1.0], 1e-3),
            plain.step([3.2, 0.6], [3.0, 1.0], 1e-3)
        );
        let dv = [0.8, -1.3];
        // Within the restart steps: the jumped reference's estimate is the steady one's.
        let a = jumped
            .step([3.2, 0.6], [3.0 + dv[0], 1.0 + dv[1]], 1e-3)
            .d_hat;
        let b = steady.step([3.2, 0.6], [3.0, 1.0], 1e-3).d_hat;
        for i in 0..2 {
            assert!((a[i] - b[i]).abs() < 1e-9, "{a:?} against {b:?}");
        }
        // After them: a further jump moves the estimate as a change of e_v does.
        for _ in 0..RESTART_STEPS {
            jumped.step([3.2, 0.6], [3.0 + dv[0], 1.0 + dv[1]], 1e-3);
        }
        let mut later = jumped;
        let c = jumped
            .step([3.2, 0.6], [3.0 + 2.0 * dv[0], 1.0 + 2.0 * dv[1]], 1e-3)
            .d_hat;
        let d = later
            .step([3.2, 0.6], [3.0 + dv[0], 1.0 + dv[1]], 1e-3)
            .d_hat;
        assert!(
            (c[0] - d[0]).abs() > 1.0 && (c[1] - d[1]).abs() > 1.0,
            "{c:?} against {d:?}"
        );
    }

    /// SPEC §5's SMC law `τ = B e_v − M (C_v e_v + K_v sw(e_v))` with B ≠ 0, C_v ≠ 0, the
    /// boundary layer (one wheel inside it, one outside) and a reference that is not zero, so
    /// that e_v = v − v_d, not v + v_d.
    #[test]
    fn smc_step_is_the_spec_law() {
        let (c_v, k_v, phi) = (2.0, 30.0, 0.5);
        let mut c = SmcVelocity::new(
            RobotParams::default(),
            c_v,
            k_v,
            Switching::Saturation,
            phi,
            None,
        );
        let (v, v_d) = ([5.0, 2.0], [4.8, 3.0]);
        let e = [0.2, -1.0];
        let out = c.step(v, v_d, 1e-3);
        for (got, want) in out.e_v.iter().zip(e) {
            assert!((got - want).abs() < 1e-12, "e_v {got}, want {want}");
        }
        assert_eq!(out.d_hat, [0.0; 2]);
        let sw = [0.2 / phi, -1.0];
        let x = [c_v * e[0] + k_v * sw[0], c_v * e[1] + k_v * sw[1]];
        let want = spec_b_e_minus_m_x(v, out.e_v, x);
        for (i, (got, w)) in out.tau.iter().zip(want).enumerate() {
            assert!((got - w).abs() < 1e-9, "τ[{i}] = {got}, want {w}");
        }
        // With a torque limit the same law is clamped.
        let mut lim = SmcVelocity::new(
            RobotParams::default(),
            c_v,
            k_v,
            Switching::Saturation,
            phi,
            Some(1.0),
        );
        let t = lim.step(v, v_d, 1e-3).tau;
        assert_eq!(
            t,
            <[f64; 2]>::from(saturate(Vector2::from(want), Some(1.0)))
        );
        assert!(t[0].abs() <= 1.0 && t[1].abs() <= 1.0 && t != want);
    }

    /// `from_config` builds the configured law with the configured gains, and the enum's step is
    /// that law's step (not a default output).
    #[test]
    fn velocity_controller_from_config_steps_the_configured_law() {
        use msgs::config::{Config, ControllerKind};
        let mut cfg = Config::default();
        cfg.controller.dob.c1 = 3.0;
        cfg.robot.torque_limit_nm = None;
        let mut vc = crate::VelocityController::from_config(&cfg);
        let (v, v_d) = ([5.0, 2.0], [4.0, 3.5]);
        let out = vc.step(v, v_d, 1e-3);
        let e = [1.0, -1.5];
        assert_close(out.tau, spec_b_e_minus_m_x(v, e, [3.0, -4.5]), "DOB τ");
        assert_eq!(out.e_v, e);

        cfg.controller.kind = ControllerKind::Smc;
        cfg.controller.smc.c_v = 1.0;
        cfg.controller.smc.k_v = 10.0;
        cfg.controller.smc.switching = Switching::Sign;
        let mut vc = crate::VelocityController::from_config(&cfg);
        let out = vc.step(v, v_d, 1e-3);
        let x = [1.0 * e[0] + 10.0, 1.0 * e[1] - 10.0];
        assert_close(out.tau, spec_b_e_minus_m_x(v, e, x), "SMC τ");
    }
}
