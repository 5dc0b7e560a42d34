//! Steps 2–5 of the law (module doc), after the slip estimate: the heading reference, the
//! point P on D', the body commands and (1) inverted, the rate limit.

use super::math::{chord_far, exact_small_sin_cos, root_cold, scale_to, small_sin_cos, wrap};
use super::{Measured, RefSample, SlipLaw, FEASIBLE_Q, TRIG_REFRESH};

/// The two crab branches of step 2 for the velocity V that M should have, and where they lie
/// from θ_r.
#[derive(Debug, Clone, Copy)]
struct Branches {
    /// V/|V|.
    c: [f64; 2],
    /// cos β and sin β = q (η̂/|V| clipped to ±1).
    cb: f64,
    q: f64,
    /// |η̂|/|V|, unclipped.
    q_abs: f64,
    /// The forward branch e1(ψ − β).
    u_f: [f64; 2],
    /// The forward and the backward branch's rate, ψ̇ ∓ β̇.
    r_f: f64,
    r_b: f64,
    /// The angle from θ_r to the forward branch as (cos, sin).
    cf: f64,
    sf: f64,
}

impl SlipLaw {
    /// One outer step: the reference at this sample, the measurement, Δt since the previous step
    /// (s, > 0). Returns v_d = (φ̇R, φ̇L), rad/s.
    pub fn step(&mut self, r: &RefSample, m: &Measured, dt: f64) -> [f64; 2] {
        let dt = if dt > 0.0 && dt.is_finite() { dt } else { 0.0 };
        let theta = m.pose[2];
        let (st, ct, d_theta, mid) = self.heading_trig(theta);
        self.estimate(m, (st, ct), d_theta, mid, dt);
        let [g_fwd, eta, g_yaw] = self.slip_estimate();
        let eta_rate = self.est[1].rate;
        let (e1, e2) = ([ct, st], [-st, ct]);
        let l = self.p.lookahead_m;
        let (c_gain, v_app) = (self.p.gain_per_s, self.p.approach_mps);
        let sat = |v: [f64; 2]| {
            let n2 = v[0] * v[0] + v[1] * v[1];
            if n2 > v_app * v_app {
                scale_to(v, v_app, n2)
            } else {
                v
            }
        };

        let w_lim = self.yaw_rate_bound(m, eta);

        // Step 2: the heading reference θ_r.
        let (th_r, rate_prev, u_r) = self.advance_heading_ref(theta, ct, st, dt);
        // The velocity M should have: the reference's plus the correction of M's own error
        // (the crab heading is taken for it, so that where the slip cannot be cancelled the
        // heading still turns the slip towards D).
        let fb_m = sat([c_gain * (r.p[0] - m.pose[0]), c_gain * (r.p[1] - m.pose[1])]);
        let vel = [r.v[0] + fb_m[0], r.v[1] + fb_m[1]];
        let speed2 = vel[0] * vel[0] + vel[1] * vel[1];
        let speed = speed2.sqrt();
        let (delta, target_rate, q_abs) = if speed2 > 1e-18 {
            let b = Self::branches(r, vel, speed2, speed, eta, eta_rate, u_r);
            let (delta, rate) = self.pick_branch(r, eta, u_r, b);
            (delta, rate, b.q_abs)
        } else {
            (0.0, 0.0, f64::INFINITY)
        };
        let th_r_rate = self.heading_rate(delta, target_rate, rate_prev, w_lim, dt);
        self.theta_ref = Some((th_r, th_r_rate, u_r));
        let s = self.s;

        // Step 3: D' and Ḋ' (look-ahead along the crab heading), P, and Ṗ_des.
        let dp = [r.p[0] + s * l * u_r[0], r.p[1] + s * l * u_r[1]];
        let dp_dot = [
            r.v[0] - s * l * th_r_rate * u_r[1],
            r.v[1] + s * l * th_r_rate * u_r[0],
        ];
        let pp = [m.pose[0] + s * l * ct, m.pose[1] + s * l * st];
        let fb = sat([c_gain * (dp[0] - pp[0]), c_gain * (dp[1] - pp[1])]);
        let pd = [dp_dot[0] + fb[0], dp_dot[1] + fb[1]];

        // Step 4: body commands from Ṗ = ϑ e1 + (η̇ + s·l·ω) e2, then (1) inverted.
        let fwd = e1[0] * pd[0] + e1[1] * pd[1];
        let w_p = s * (e2[0] * pd[0] + e2[1] * pd[1] - eta) * self.inv_l;
        let omega = self.yaw_command(w_p, th_r, th_r_rate, theta, q_abs, w_lim);
        let fwd_w = fwd - g_fwd;
        let yaw_w = omega - g_yaw;
        let v = [
            (fwd_w + self.b * yaw_w) * self.inv_r,
            (fwd_w - self.b * yaw_w) * self.inv_r,
        ];

        self.rate_limit(v, m, dt)
    }

    /// (sin θ, cos θ) of the heading `theta`, the heading change since the previous sample
    /// (wrapped) and (sin, cos) of the mid heading.
    fn heading_trig(&mut self, theta: f64) -> (f64, f64, f64, (f64, f64)) {
        // (sin θ, cos θ): the previous sample's rotated by the heading change, refreshed from
        // libm every TRIG_REFRESH samples and whenever the change is not small.
        // The mid heading θ0 + Δθ/2 (for the estimate) is (sin θ0, cos θ0) rotated by Δθ/2,
        // and this heading the mid one rotated by Δθ/2 again.
        match self.prev {
            Some((p0, _, (s0, c0))) => {
                let d = wrap(theta - p0[2]);
                let (sh, ch) = exact_small_sin_cos(0.5 * d);
                let mid = (s0 * ch + c0 * sh, c0 * ch - s0 * sh);
                if self.trig_age < TRIG_REFRESH && d.abs() <= 0.1 {
                    self.trig_age += 1;
                    (mid.0 * ch + mid.1 * sh, mid.1 * ch - mid.0 * sh, d, mid)
                } else {
                    self.trig_age = 0;
                    let (st, ct) = theta.sin_cos();
                    (st, ct, d, mid)
                }
            }
            None => {
                self.trig_age = 0;
                let (st, ct) = theta.sin_cos();
                (st, ct, 0.0, (st, ct))
            }
        }
    }

    /// The yaw-rate bound ω_lim (item 4), from the wheel speeds now and the lateral slip η̂.
    fn yaw_rate_bound(&self, m: &Measured, eta: f64) -> f64 {
        let mut w_lim = self.p.yaw_rate_max_rad_s;
        if let Some(lim) = self.limit {
            let v_max = m.wheel_speed[0].abs().max(m.wheel_speed[1].abs());
            let load = self.b_coeff * v_max + self.c_coeff * eta.abs();
            if load * w_lim > self.p.hold_share * lim {
                w_lim = self.p.hold_share * lim / load;
            }
        }
        w_lim
    }

    /// Step 2, the heading reference θ_r, started at the measured heading θ (`ct`, `st` its cos
    /// and sin); advanced by the rate of the previous step over Δt. Returns θ_r, that rate and
    /// (cos θ_r, sin θ_r).
    fn advance_heading_ref(
        &mut self,
        theta: f64,
        ct: f64,
        st: f64,
        dt: f64,
    ) -> (f64, f64, [f64; 2]) {
        // The drive starts forward (the branch rule below reverses it where the reference is
        // slow and the backward branch is the nearer).
        if let Some(old) = self.rebase_heading.take() {
            self.theta_ref = Some((old + wrap(theta - old), 0.0, [ct, st]));
        }
        let (mut th_r, rate_prev, mut u_r) = self.theta_ref.unwrap_or_else(|| {
            self.s = 1.0;
            (theta, 0.0, [ct, st])
        });
        let turn = rate_prev * dt;
        if turn != 0.0 {
            th_r += turn;
            let (sn, cs) = small_sin_cos(turn);
            u_r = [u_r[0] * cs - u_r[1] * sn, u_r[0] * sn + u_r[1] * cs];
            let k = 0.5 * (3.0 - (u_r[0] * u_r[0] + u_r[1] * u_r[1])); // renormalise
            u_r = [u_r[0] * k, u_r[1] * k];
        }
        (th_r, rate_prev, u_r)
    }

    /// Step 2, the crab branches for the velocity `vel` = V (|V|² = `speed2` > 0, |V| =
    /// `speed`) under the lateral slip η̂ = `eta` changing at `eta_rate`, seen from θ_r's
    /// direction `u_r`.
    fn branches(
        r: &RefSample,
        vel: [f64; 2],
        speed2: f64,
        speed: f64,
        eta: f64,
        eta_rate: f64,
        u_r: [f64; 2],
    ) -> Branches {
        // |V|·cos β = √(|V|² − η̂²) (0 where the slip outruns V), and one division for both
        // 1/|V| and 1/max(cos β, 0.1).
        let root = (speed2 - eta * eta).max(0.0).sqrt();
        let den = root.max(0.1 * speed);
        let inv = 1.0 / (speed * den);
        let inv_speed = den * inv;
        let inv_cb = speed2 * inv;
        let inv_speed2 = inv_speed * inv_speed;
        let c = [vel[0] * inv_speed, vel[1] * inv_speed];
        let q_raw = eta * inv_speed;
        let q_abs = q_raw.abs();
        let q = q_raw.clamp(-1.0, 1.0);
        let cb = root * inv_speed;
        // Forward branch e1(ψ − β) = R(−β)ĉ, backward e1(ψ − π + β) = −R(β)ĉ; sin β = q.
        let u_f = [cb * c[0] + q * c[1], -q * c[0] + cb * c[1]];
        let cross = vel[0] * r.a[1] - vel[1] * r.a[0];
        let psi_rate = cross * inv_speed2;
        let q_rate = if q_abs < 1.0 {
            let speed_rate = (vel[0] * r.a[0] + vel[1] * r.a[1]) * inv_speed;
            (eta_rate * speed - eta * speed_rate) * inv_speed2
        } else {
            0.0
        };
        // β̇ = q̇/√(1 − q²), the denominator bounded (β̇ is finite where the branches meet
        // on a smooth solution, but the estimate's q̇ is not exactly 0 there).
        let beta_rate = q_rate * inv_cb;
        let (r_f, r_b) = (psi_rate - beta_rate, psi_rate + beta_rate);
        // Angles to θ_r as (cos, sin).
        let (cf, sf) = (
            u_r[0] * u_f[0] + u_r[1] * u_f[1],
            u_r[0] * u_f[1] - u_r[1] * u_f[0],
        );
        Branches {
            c,
            cb,
            q,
            q_abs,
            u_f,
            r_f,
            r_b,
            cf,
            sf,
        }
    }

    /// Step 2, the branch in force (the drive direction s, with its hysteresis) and the angle δ
    /// to it as a chord, with the feedforward rate θ̇*; both faded to the held rate where the
    /// crab constraint is ill-conditioned. Returns (δ, θ̇*).
    fn pick_branch(&mut self, r: &RefSample, eta: f64, u_r: [f64; 2], b: Branches) -> (f64, f64) {
        let Branches {
            c,
            cb,
            q,
            q_abs,
            u_f,
            r_f,
            r_b,
            cf,
            sf,
        } = b;
        // Backward drive needs more torque (the wheels turn faster against the forward
        // slip, and (2)'s B·v makes the yaw mode unstable backwards), so the drive reverses
        // only where the reference itself is within SPEC §8's margin of the slip; there a
        // transient on a slip-feasible path never reverses it.
        let ref_speed2 = r.v[0] * r.v[0] + r.v[1] * r.v[1];
        let ref_slow = eta * eta > FEASIBLE_Q * FEASIBLE_Q * ref_speed2;
        // The pull uses the signed chord 2 sin(δ/2) = ±√(2(1 − cos δ)) for the angle δ
        // to the branch: δ to third order, monotonic up to π, and no atan2.
        // Where the branch is within 45° its sine is used instead (δ to second order).
        let chord = |c: f64, s: f64| {
            if c >= std::f64::consts::FRAC_1_SQRT_2 {
                s
            } else {
                chord_far(c, s)
            }
        };
        // The rate to hold across the ill-conditioned zone (below): the branch's own, or,
        // where the reference is slow and the drive may reverse, the lesser of the two. At
        // a meeting point each branch continues smoothly as the other (sin β = q rises to
        // 1 and falls back, so β̇ changes sign): θ_r carrying the lesser rate through it
        // lands on the continuation that turns less (on the oval the constant heading, not
        // the spin at −2 rad/s that is also a smooth solution).
        let hold = if ref_slow {
            if r_b.abs() < r_f.abs() {
                r_b
            } else {
                r_f
            }
        } else if self.s > 0.0 {
            r_f
        } else {
            r_b
        };
        let (delta, rate) = if self.s > 0.0 && !ref_slow {
            (chord(cf, sf), r_f)
        } else {
            let u_b = [-(cb * c[0] - q * c[1]), -(q * c[0] + cb * c[1])];
            let (cb_, sb) = (
                u_r[0] * u_b[0] + u_r[1] * u_b[1],
                u_r[0] * u_b[1] - u_r[1] * u_b[0],
            );
            // A branch is nearer by the margin when cos(angle + margin) > cos(other).
            let nearer = |c_new: f64, s_new: f64, c_old: f64| {
                c_new * self.cos_margin - s_new.abs() * self.sin_margin > c_old
            };
            let meeting = u_f[0] * u_b[0] + u_f[1] * u_b[1] > self.cos_margin && ref_slow;
            if meeting {
                // Where the branches meet, the one nearer θ_r. Their rates there are the
                // ill-conditioned ones (below) and cannot choose; θ_r has carried the held
                // rate through the zone, so the nearer branch is the smooth continuation of
                // the heading the robot has. Measured on the oval at 20 N·m: choosing by
                // the rates there (the one that turns less) switched families at every
                // meeting point of the start-up, 0.7 m off and 10 s to settle (steady
                // 1.9 / 26 mm); by θ_r the robot changes family once, where the held rate
                // takes it (steady 1.2 / 12 mm).
                self.s = if cf >= cb_ { 1.0 } else { -1.0 };
            } else if self.s > 0.0 && nearer(cb_, sb, cf) {
                self.s = -1.0;
            } else if self.s < 0.0 && nearer(cf, sf, cb_) {
                self.s = 1.0;
            }
            if self.s > 0.0 {
                (chord(cf, sf), r_f)
            } else {
                (chord(cb_, sb), r_b)
            }
        };
        // Where the slip comes within SPEC §8's margin of V the crab constraint
        // e2(θ)·V = η̂ loses its hold on θ (its sensitivity is e1·V = |V| cos β → 0): β̇ =
        // q̇/cos β is the ratio of two vanishing, noisy numbers, and the branch angle swings
        // with the estimate's last digits (measured on the oval: q peaks at 0.9992, not 1,
        // so the branches do not cross, the one in force turns away by 0.06 rad before the
        // other is taken; θ_r turned 0.1 rad off at every meeting point, 20 N·m of yaw
        // torque saturated, 67 mm lost). There both the rate and the pull fade (the same
        // smoothstep as the yaw command below, in |1 − q|, so that beyond q = 1, where the
        // heading that turns the slip along V is well defined again, they come back) to the
        // rate held from the last well-conditioned step: a first-order extrapolation of the
        // heading, which on a smooth solution passes the meeting point with a continuous
        // rate, on the continuation that turns less.
        if q_abs <= FEASIBLE_Q {
            self.held_rate = hold;
            (delta, rate)
        } else {
            let x = ((1.0 - q_abs).abs() / (1.0 - FEASIBLE_Q)).min(1.0);
            let g = x * x * (3.0 - 2.0 * x);
            (g * delta, g * rate + (1.0 - g) * self.held_rate)
        }
    }

    /// Step 2, θ̇_r: the feedforward rate `target_rate` plus the pull to the branch at the angle
    /// `delta`, bounded by ω_lim = `w_lim` and in its change from `rate_prev` over Δt.
    fn heading_rate(
        &self,
        delta: f64,
        target_rate: f64,
        rate_prev: f64,
        w_lim: f64,
        dt: f64,
    ) -> f64 {
        let k_h = self.p.heading_gain_per_s;
        // The pull towards the branch: k_h·δ, but no faster than the yaw acceleration allows
        // to stop at it, √(2 ω̇_max |δ|); then θ̇_r is bounded in rate (ω_lim) and in change
        // (ω̇_max Δt), so that θ_r is a heading the robot can follow (a step in θ̇_r asks a yaw
        // torque step: measured at a heart cusp under 20 N·m, the heading lost θ_r by 1.4 rad).
        let d_abs = delta.abs();
        // (k_h|δ| ≤ √(2ω̇|δ|) ⇔ |δ| ≤ 2ω̇/k_h²: the usual small δ takes no square root.)
        let pull = if k_h * k_h * d_abs <= 2.0 * self.yaw_accel {
            k_h * d_abs
        } else {
            root_cold(2.0 * self.yaw_accel * d_abs)
        };
        let want = (target_rate + pull.copysign(delta)).clamp(-w_lim, w_lim);
        let dw = self.yaw_accel * dt;
        if self.theta_ref.is_some() {
            rate_prev + (want - rate_prev).clamp(-dw, dw)
        } else {
            want
        }
    }

    /// Step 4, the yaw command ω from the point-P law's `w_p`, blended to the heading loop on
    /// θ_r = `th_r` (rate `th_r_rate`, the heading `theta`) where the slip outruns V
    /// (|η̂|/|V| = `q_abs`) or `w_p` exceeds ω_max; bounded by ω_lim = `w_lim`.
    fn yaw_command(
        &self,
        w_p: f64,
        th_r: f64,
        th_r_rate: f64,
        theta: f64,
        q_abs: f64,
        w_lim: f64,
    ) -> f64 {
        let k_h = self.p.heading_gain_per_s;
        // Where the slip outruns the wanted velocity (|η̂| > |V|/1.05) P's lateral error cannot
        // be removed and its yaw command would spin the robot: the command blends (smoothstep)
        // to the heading loop θ̇_r + k_h(θ_r − θ).
        // Likewise where the point-P law asks for more than ω_max (far off the path, after a
        // stall: P's lateral error over l), its geometry no longer holds (P cannot be swung
        // onto D' within the bound, and the saturated command spins the robot about M, as
        // measured after three 250 ms stalls of the velocity loop on the oval: 6 rad/s held
        // for a second, 1.7 m off): from ω_max to 2ω_max it blends to the heading loop, whose
        // θ_r turns M's velocity along V, towards D, within ω_max and ω̇_max.
        let w_max = self.p.yaw_rate_max_rad_s;
        let x_sat = (2.0 - w_p.abs() / w_max).clamp(0.0, 1.0);
        let x_q = if q_abs <= FEASIBLE_Q {
            1.0
        } else {
            ((1.0 - q_abs) / (1.0 - FEASIBLE_Q)).clamp(0.0, 1.0)
        };
        let x = x_sat.min(x_q);
        if x >= 1.0 {
            w_p
        } else {
            let w_h = th_r_rate + k_h * wrap(th_r - theta);
            let lam = x * x * (3.0 - 2.0 * x);
            lam * w_p + (1.0 - lam) * w_h
        }
        .clamp(-w_lim, w_lim)
    }

    /// Step 5: the rate limit, v_d within a_max·Δt of the previous output (the measured wheel
    /// speeds after a restart), the change scaled as a whole.
    fn rate_limit(&mut self, v: [f64; 2], m: &Measured, dt: f64) -> [f64; 2] {
        let prev = self.v_prev.unwrap_or(m.wheel_speed);
        let max = self.p.wheel_accel_max * dt;
        let d = [v[0] - prev[0], v[1] - prev[1]];
        let big = d[0].abs().max(d[1].abs());
        let k = if big > max { max / big } else { 1.0 };
        let out = [prev[0] + k * d[0], prev[1] + k * d[1]];
        self.v_prev = Some(out);
        out
    }
}
