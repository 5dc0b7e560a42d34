//! The crab-angle estimate of outer mode `crab` (SPEC §4, beyond the paper).
//!
//! Theory of operation. Under lateral slip the robot moves with a crab angle α between its
//! heading θ and the direction of M's velocity: in the body frame M's velocity is
//! (v_fwd, v_lat) with v_lat ≠ 0, α = atan2(v_lat, v_fwd). In `lookahead` mode the point P at l
//! along the heading tracks D' = D + l·u (u the reference direction), which leaves M about
//! 2l·sin(α/2) off D. `crab` advances D' along the heading the robot will have instead,
//! D' = D + l·R(−α̂)·u, so that P − l·(heading) = D.
//!
//! α̂ comes from the measured poses, never from the observer's d̂_p2 (which also contains the
//! motion of D' that α̂ itself causes: a loop that was measured to diverge in 0.15–3 s). Between
//! two samples Δt apart, M's velocity is the chord (p_k − p_{k−1})/Δt expressed in the body frame
//! at the mid heading (θ_{k−1} + θ_k)/2 — exact on a circular arc, so without lateral slip the
//! estimate is 0 to rounding there, and to the chord's O(Δt²) error where speed or yaw rate
//! change (on the heart without slip, with the drive's reversal off, that leaves M up to
//! 1.7e-5 m from `lookahead`'s; `tests/tests/crab.rs`). Both components are low-passed (exact
//! first order, time constant `controller.crab.tau_s`, so the filter is the same at every Δt),
//! α̂ = atan2 of the filtered components, held while the filtered speed is below
//! `controller.crab.min_speed_mps` (the direction of a standing robot means nothing) and while
//! it is beyond
//! ±`controller.crab.max_angle_rad` (then M moves against the direction of travel, as while the
//! robot turns round, which is no crab angle; holding keeps the estimate continuous).
//! The estimator also gives α̂'s rate over the last step, for the exact derivative of D': the
//! rate of the direction of M's velocity where α̂ follows it, 0 where α̂ is held, and no rate for
//! the jump of a held estimate that follows again (that jump, fed forward, once asked for
//! 336–2 159 rad/s at a heart's cusp; BENCHMARKS.md).
//!
//! The lead (`controller.crab.lead_filter_s` > 0). A first-order filter lags a steadily
//! turning angle by τ·α̇, and on the oval α turns at 1 rad/s, which left M τ·α̇·l ≈ 6 mm off D
//! (measured: 6.8 mm steady mean). The estimate returned is α̂ + τ·ᾱ̇, with ᾱ̇ α̂'s rate
//! low-passed over `lead_filter_s`: exact for a constant α̇ (measured: 2.0 mm). The rate filter
//! must be slow: a lead on the raw rate (or a faster velocity filter) puts M's own velocity back
//! into D' at high gain, and the oval at 20 N·m and the heart lose the robot (measured:
//! `lead_filter_s` = 0.1 s holds the oval at 20 N·m to 11.9 / 63.1 mm, 0.7 s to 2.1 / 5.3 mm).
//! Beyond ±`max_angle_rad`, unless the direction may reverse, the led estimate is clipped there.
//!
//! Only on track ([`CrabEstimator::fade`], `controller.crab.fade_s`). The rotation corrects the
//! small offset of a robot that tracks; off track its estimate describes a transient (after a
//! 250 ms stall of the velocity loop the robot has coasted 0.4 m under the slip), and rotating
//! D' by it sent M to e_p1 ≈ 0, the singular region of h (measured: +97 to +289 mm of steady
//! error after three such stalls). So the rotation is weighted by w = 3p² − 2p³, its phase p
//! moving at 1/`fade_s` towards 1 once the law's error |e_P| (its last step) is below l and
//! |α̂| below `controller.crab.fade_in_angle_rad`, towards 0 while |e_P| is above 2l
//! (unchanged otherwise), and off track the law is `lookahead`'s. The fade is judged by e_P,
//! not by |D − M|: off track the law is `lookahead`'s, which holds P on D' and M
//! 2l·sin(α/2) off D, more than l wherever |α| > 60°, so a rule on |D − M| could wait for
//! the rotation indefinitely (measured: M 85 mm off on average and up to 168 mm after the quick
//! campaign's stalls, the rotation back only at 5.28 s). And it waits for a calm angle: a robot
//! that coasted sideways through a stall comes back with α̂ near the ±1.45 rad clip, and fading
//! in a rotation that large sent e_p1 through 0 (measured, `supervisor faults --emulate
//! --set controller.outer_mode=crab [--quick]`: 160 of 160 and 20 of 20 runs pass with the
//! gate at 0.5–0.7 rad, 154 and 16 with the |D − M| rule; 0.3 rad: 7 of 20 quick, 0.8 rad: 17).
//! w's rate starts and ends at 0: a first order, whose rate jumps, stepped D' by l·α̂/τ per
//! second and asked for 989 N·m on the oval where M first came within l (0.5 s of smooth fade:
//! 36 N·m, as without the fade).
//!
//! The drive direction ([`Direction`]). A differential-drive robot can follow a path forwards
//! or backwards. Where the reference stops and leaves in the opposite direction (the heart's
//! cusps), turning round on the spot under lateral slip sends P through the singular region of
//! h (M beside D', e_p1 = 0) and the loop loses the robot; reversing does not. The direction
//! s = ±1 is chosen each time the reference speed rises through v0 after a stop: it reverses
//! when the reference leaves more than `controller.crab.reverse_angle_rad` (120°) from the
//! direction s drove in before, and is held until the next stop. A cusp (the reference
//! reverses, 180°) reverses it; a reference leaving across the heading does not. (With 90°,
//! the nearer direction, the heart's start, whose reference leaves at 90° to the heading, drove
//! backwards while M ran forwards, P trailing M, and a 20 N·m run diverged after 5 s.)
//! With s = −1 the controlled point P is l *behind* M along the heading (still l ahead along the
//! direction of travel), `e_P = e_p − (s·l, 0)`, and α̂ is measured from the direction of
//! travel, atan2(s·v_lat, s·v_fwd).
//!
//! Bumpless change of direction (`controller.crab.flip_blend_s`, in the position laws of the
//! `paper` module). When s changes, P moves from l ahead of M to l behind it: e_P jumps by 2l, and
//! M, which stood l behind D', now stands on it, e_p1 = 0, the singular point of h (measured on
//! the heart: 10–300 kN·m for a few ticks at each cusp, and a tracking error after the cusp
//! that varied from 15 to 400 mm with l). Instead D' starts where P now is, offset by
//! `δ0 = P_new − D'`, and the offset eases back, `δ = δ0·exp(−(t − t0)/τ_b)`, with δ̇ fed forward:
//! e_P starts at 0 and e_p1 at s·l.
//!
//! Reversing at ±90° ([`CrabEstimator::update_reversing`]). Where the lateral slip is as fast
//! as the path (the oval: |η̇| = |ẋ_D| = 1 m/s at t = π/2 + kπ), M must move straight sideways,
//! α = ±90°. The crab angle that lets M follow D solves sin α = η̇/|ẋ_D|, which has two
//! branches that touch there. Staying in forward drive (|α| ≤ 90°) means α turns back with a
//! kink: the heading's rate jumps by 2·|α̇| (2 rad/s on the oval, 8 rad/s between the wheels),
//! and the loop asks for 500–1 000 N·m for a few ticks twice a lap. The smooth branch carries
//! α on through ±90°, so the robot drives backwards for half a lap and forwards for the other
//! half while its heading turns at a constant rate, and its wheel speeds change smoothly
//! (measured on the oval after the transient: at most 19 N·m between the reversals, and a pulse
//! of 100–120 N·m for a few ticks at each reversal without a torque limit, where the small v_d
//! step of the changed h meets the velocity observer; under a 20 N·m limit it holds 6.7/12 mm).
//! So while the reference is at full speed (`full_speed_mps`) and M is within l of D
//! (tracking, not in a transient) α̂ follows M's velocity past `max_angle_rad`, and when |α̂|
//! passes `flip_angle_rad` (a little over π/2, for hysteresis) the drive direction s reverses
//! and α̂ → α̂ ∓ π: the direction of M's velocity and α̂'s rate are unchanged, e_P is unchanged,
//! only P moves to M's other side. Pure: no clock, no I/O, no allocation.

use msgs::config::CrabParams;

/// The estimate at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CrabAngle {
    /// α̂, rad (positive: M moves to the robot's left of its heading).
    pub alpha: f64,
    /// dα̂/dt over the last step, rad/s.
    pub rate: f64,
}

/// The pose-based crab-angle estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrabEstimator {
    params: CrabParams,
    prev: Option<[f64; 3]>,
    vel: Option<[f64; 2]>,
    yaw_rate: Option<f64>,
    /// The direction of M's filtered velocity from the direction of travel at the last step
    /// where M was fast enough to have one, rad: α̂'s rate is measured from it, not from a held
    /// estimate.
    dir: Option<f64>,
    alpha: f64,
    sign: f64,
    /// α̂'s rate, low-passed over `lead_filter_s`.
    rate_lp: f64,
    /// The phase of the rotation's weight (`fade_s`) and where it is heading (0 or 1).
    fade: (f64, f64),
    /// |e_P| of the law's last step.
    track: f64,
}

/// `a` wrapped into [−π, π).
pub(crate) fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a + std::f64::consts::PI) / tau).floor()
}

impl CrabEstimator {
    /// An estimator before its first pose (α̂ = 0).
    pub fn new(params: CrabParams) -> Self {
        CrabEstimator {
            params,
            prev: None,
            vel: None,
            yaw_rate: None,
            dir: None,
            alpha: 0.0,
            sign: 1.0,
            rate_lp: 0.0,
            fade: (0.0, 0.0),
            track: f64::INFINITY,
        }
    }

    /// |e_P| of the law's last step, m (infinite before the first): what [`Self::fade`] judges
    /// "on track" by.
    pub fn track_error(&self) -> f64 {
        self.track
    }

    /// Records |e_P| of the law's step, for the next [`Self::fade`].
    pub fn record_track_error(&mut self, e: f64) {
        self.track = e;
    }

    /// The rotation's weight w and its rate (`controller.crab.fade_s` > 0), judged by |e_P| of
    /// the law's last step (`track`): a phase p moves towards 1 at 1/`fade_s` once |e_P| < `l`
    /// *and* |α̂| (before the lead) < `controller.crab.fade_in_angle_rad`, towards 0 while
    /// |e_P| > 2l, and stays between; `w = 3p² − 2p³`, so w and its rate are continuous (a rate
    /// that jumped would step D' and so v_d). (1, 0) when `fade_s` = 0.
    pub fn fade(&mut self, track: f64, l: f64, dt: f64) -> (f64, f64) {
        let dur = self.params.fade_s;
        if dur <= 0.0 {
            return (1.0, 0.0);
        }
        let (p, mut goal) = self.fade;
        let calm = self.alpha.abs() < self.params.fade_in_angle_rad;
        if track < l && calm {
            goal = 1.0;
        } else if track > 2.0 * l {
            goal = 0.0;
        }
        let smooth = |p: f64| p * p * (3.0 - 2.0 * p);
        if !(dt > 0.0 && dt.is_finite()) {
            self.fade = (p, goal);
            return (smooth(p), 0.0);
        }
        let step = dt / dur;
        let next = if goal > p {
            (p + step).min(goal)
        } else {
            (p - step).max(goal)
        };
        self.fade = (next, goal);
        (smooth(next), (smooth(next) - smooth(p)) / dt)
    }

    /// The low-passed yaw rate θ̇ of the poses (same filter), rad/s, once known: with the wheel
    /// speeds it gives the yaw rate of the slip.
    pub fn yaw_rate(&self) -> Option<f64> {
        self.yaw_rate
    }

    /// The low-passed body-frame velocity of M (forward, lateral), m/s, once known.
    pub fn velocity(&self) -> Option<[f64; 2]> {
        self.vel
    }

    /// After a gap: the next pose starts the differences again (α̂ and the filtered velocity are
    /// kept).
    pub fn resume(&mut self) {
        self.prev = None;
    }

    /// Takes the pose (x, y, θ) measured `dt` seconds after the previous one and returns the
    /// estimate, for a robot driving forwards. The first pose (and a `dt` that is not positive
    /// and finite) changes nothing.
    pub fn update(&mut self, pose: [f64; 3], dt: f64) -> CrabAngle {
        self.update_in(pose, dt, 1.0)
    }

    /// The same for the drive direction `s` (±1): α̂ measured from the direction of travel
    /// s·heading, held beyond ±`max_angle_rad`. After the direction changes the held estimate
    /// starts again from 0.
    pub fn update_in(&mut self, pose: [f64; 3], dt: f64, s: f64) -> CrabAngle {
        self.step(pose, dt, s, false)
    }

    /// The same while the drive direction may reverse (the reference at full speed): α̂ follows
    /// the velocity beyond ±`max_angle_rad`, and past ±`flip_angle_rad` the direction of travel
    /// reverses, α̂ → α̂ ∓ π (module doc). Returns the estimate in the direction now in force and
    /// whether it reversed; the caller reverses its [`Direction`] with it.
    pub fn update_reversing(&mut self, pose: [f64; 3], dt: f64, s: f64) -> (CrabAngle, bool) {
        let a = self.step(pose, dt, s, true);
        if a.alpha.abs() > self.params.flip_angle_rad {
            self.sign = -self.sign;
            self.alpha = wrap_pi(self.alpha + std::f64::consts::PI);
            self.dir = self.dir.map(|d| wrap_pi(d + std::f64::consts::PI));
            // The direction of M's velocity did not move: α̂'s rate is unchanged.
            return (
                CrabAngle {
                    alpha: self.alpha + self.lead() * self.rate_lp,
                    rate: a.rate,
                },
                true,
            );
        }
        (a, false)
    }

    /// The lead on α̂: τ = `tau_s` when `lead_filter_s` > 0, else 0.
    fn lead(&self) -> f64 {
        if self.params.lead_filter_s > 0.0 {
            self.params.tau_s
        } else {
            0.0
        }
    }

    /// [`Self::step_raw`], then the lead: α̂ + τ·ᾱ̇ (module doc), and its rate.
    fn step(&mut self, pose: [f64; 3], dt: f64, s: f64, free: bool) -> CrabAngle {
        let changed = s != self.sign;
        let a = self.step_raw(pose, dt, s, free);
        let lead = self.lead();
        if changed {
            // α̂ restarted from 0 in the new direction: its rate over this step is no rate.
            self.rate_lp = 0.0;
        }
        if lead == 0.0 || changed || !(dt > 0.0 && dt.is_finite()) {
            return CrabAngle {
                alpha: a.alpha + lead * self.rate_lp,
                rate: a.rate,
            };
        }
        // Exact first order over dt, as the velocity filter.
        let k = 1.0 - (-dt / self.params.lead_filter_s).exp();
        let before = self.rate_lp;
        self.rate_lp += k * (a.rate - before);
        let alpha = a.alpha + lead * self.rate_lp;
        let max = self.params.max_angle_rad;
        if !free && alpha.abs() > max {
            // Held within the bound as α̂ itself is, unless the direction may reverse.
            return CrabAngle {
                alpha: max.copysign(alpha),
                rate: 0.0,
            };
        }
        CrabAngle {
            alpha,
            rate: a.rate + lead * (self.rate_lp - before) / dt,
        }
    }

    fn step_raw(&mut self, pose: [f64; 3], dt: f64, s: f64, free: bool) -> CrabAngle {
        if s != self.sign {
            self.sign = s;
            self.alpha = 0.0;
            self.dir = None;
        }
        // α̂'s rate over this step: that of the direction of M's velocity where α̂ follows it.
        let mut rate = 0.0;
        if let Some(p) = self.prev.filter(|_| dt > 0.0 && dt.is_finite()) {
            let (vx, vy) = ((pose[0] - p[0]) / dt, (pose[1] - p[1]) / dt);
            let turn = wrap_pi(pose[2] - p[2]);
            let mid = p[2] + 0.5 * turn;
            let (sn, cs) = mid.sin_cos();
            // T(θ_mid) of (21): world → body.
            let body = [cs * vx + sn * vy, -sn * vx + cs * vy];
            let k = 1.0 - (-dt / self.params.tau_s).exp();
            let v = match self.vel {
                None => body,
                Some(f) => [f[0] + k * (body[0] - f[0]), f[1] + k * (body[1] - f[1])],
            };
            self.vel = Some(v);
            let w = turn / dt;
            self.yaw_rate = Some(self.yaw_rate.map_or(w, |f| f + k * (w - f)));
            if v[0].hypot(v[1]) >= self.params.min_speed_mps {
                // From the direction of travel s·heading (continuous through ±90°, where the
                // oval's crab angle goes). Beyond ±max_angle, unless the direction may reverse,
                // the velocity is not a crab angle (the robot moves against its direction of
                // travel, e.g. while it turns round): hold the last estimate rather than clip.
                let a = (s * v[1]).atan2(s * v[0]);
                if free || a.abs() <= self.params.max_angle_rad {
                    // Measured from the velocity's direction at the previous step, which is
                    // α̂ itself unless α̂ was held there: a held estimate that starts to follow
                    // again jumps, and that jump is no motion (fed forward as a rate, through
                    // D' and v1, the jump from a held −1.34 rad to a free −2.83 rad at a
                    // heart's cusp asked for 336 rad/s, and the direction it reversed then
                    // chattered for three steps at up to 2 159 rad/s).
                    if let Some(d) = self.dir {
                        rate = wrap_pi(a - d) / dt;
                    }
                    self.alpha = a;
                }
                self.dir = Some(a);
            } else {
                self.dir = None;
            }
        }
        if dt > 0.0 && dt.is_finite() || self.prev.is_none() {
            self.prev = Some(pose);
        }
        CrabAngle {
            alpha: self.alpha,
            rate,
        }
    }
}

/// The drive direction of mode `crab` (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    sign: f64,
    stopped: bool,
    /// cos of `reverse_angle_rad`.
    reverse_cos: f64,
}

impl Default for Direction {
    fn default() -> Self {
        Direction {
            sign: 1.0,
            stopped: true,
            reverse_cos: 0.0,
        }
    }
}

impl Direction {
    /// Forwards, before the reference has moved; reverses to the nearer direction (90°).
    pub fn new() -> Self {
        Self::default()
    }

    /// Forwards, before the reference has moved; at a start from a stop it reverses only for a
    /// reference more than `angle` (rad, `controller.crab.reverse_angle_rad`) from the
    /// direction in force.
    pub fn with_reverse_angle(angle: f64) -> Self {
        Direction {
            reverse_cos: angle.cos(),
            ..Self::default()
        }
    }

    /// Reverses the direction in force (the crab angle passed ±`flip_angle_rad`).
    pub fn reverse(&mut self) {
        self.sign = -self.sign;
    }

    /// The sign s = ±1 in force.
    pub fn sign(&self) -> f64 {
        self.sign
    }

    /// Given the reference velocity ẋ_D, the heading θ and v0: the direction, and whether it
    /// has just changed.
    pub fn update(&mut self, ref_v: [f64; 2], theta: f64, v0: f64) -> (f64, bool) {
        let speed = ref_v[0].hypot(ref_v[1]);
        if speed < v0 {
            self.stopped = true;
            return (self.sign, false);
        }
        if !self.stopped {
            return (self.sign, false);
        }
        self.stopped = false;
        let (sn, cs) = theta.sin_cos();
        // The reference's component along the direction in force, against cos(angle)·|ẋ_D|.
        let along = self.sign * (ref_v[0] * cs + ref_v[1] * sn);
        let s = if along >= self.reverse_cos * speed {
            self.sign
        } else {
            -self.sign
        };
        let changed = s != self.sign;
        self.sign = s;
        (s, changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> CrabParams {
        CrabParams {
            tau_s: 0.02,
            max_angle_rad: 0.8,
            min_speed_mps: 0.1,
            full_speed_mps: 0.4,
            flip_angle_rad: 1.7,
            lead_filter_s: 0.0,
            flip_blend_s: 0.0,
            fade_s: 0.0,
            fade_in_angle_rad: std::f64::consts::PI,
            reverse_angle_rad: std::f64::consts::FRAC_PI_2,
        }
    }

    /// Moves `pose` over `dt` at the body velocity (fwd, lat) and yaw rate ω: the exact arc
    /// (its chord points along the mid heading).
    fn advance(pose: &mut [f64; 3], fwd: f64, lat: f64, omega: f64, dt: f64) {
        let th = pose[2];
        let mid = th + 0.5 * omega * dt;
        let chord = if omega.abs() > 0.0 {
            2.0 * (0.5 * omega * dt).sin() / omega
        } else {
            dt
        };
        let (s, c) = mid.sin_cos();
        pose[0] += chord * (c * fwd - s * lat);
        pose[1] += chord * (s * fwd + c * lat);
        pose[2] = th + omega * dt;
    }

    /// The oval's smooth branch: M's velocity turns at 1 rad/s in the body frame, α = t, from
    /// 1.2 rad on through ±90° to 2.4 rad. `update_reversing` follows it past max_angle (0.8),
    /// reverses exactly once, where α passes flip_angle (1.7), to α − π, with the rate
    /// continuous; `update_in` holds at the last angle within max_angle instead.
    #[test]
    fn reversing_follows_the_smooth_branch_through_ninety_degrees() {
        let dt = 0.002;
        let mut est = CrabEstimator::new(params());
        let mut held = CrabEstimator::new(params());
        let mut pose = [0.0, 0.0, 0.0];
        let (mut s, mut reversals) = (1.0f64, 0);
        let mut prev_rate: Option<f64> = None;
        for i in 0..600 {
            let alpha = 1.2 + i as f64 * dt;
            let (a, rev) = est.update_reversing(pose, dt, s);
            let h = held.update_in(pose, dt, 1.0);
            if rev {
                reversals += 1;
                s = -s;
                assert!(alpha > 1.7, "reversed at {alpha}");
            }
            if i > 200 {
                // Filtered (τ = 20 ms): α̂ lags the true α by about τ·α̇.
                let want = if s > 0.0 {
                    alpha
                } else {
                    alpha - std::f64::consts::PI
                };
                assert!(
                    (a.alpha - want + 0.02).abs() < 2e-3,
                    "{alpha}: α̂ {}",
                    a.alpha
                );
                assert!((a.rate - 1.0).abs() < 0.05, "rate {}", a.rate);
                if let Some(r) = prev_rate {
                    assert!((a.rate - r).abs() < 1e-3, "rate jumps at {alpha}");
                }
                prev_rate = Some(a.rate);
                assert!(
                    h.alpha.abs() <= 0.8 + 1e-12,
                    "update_in holds within max_angle"
                );
            }
            advance(&mut pose, alpha.cos(), alpha.sin(), -0.5, dt);
        }
        assert_eq!(reversals, 1);
        assert!(est.yaw_rate().is_some_and(|w| (w + 0.5).abs() < 1e-9));
    }

    /// The lead: M's velocity turns steadily at 1 rad/s in the body frame (α = t + 0.2, as on the
    /// oval). Without it α̂ lags by τ·α̇ (20 mrad); with it (`lead_filter_s` = 0.1 s) the lag is
    /// gone once the rate filter has settled, and the rate returned is still α̂'s rate.
    #[test]
    fn the_lead_cancels_the_filter_lag_of_a_steadily_turning_velocity() {
        let dt = 0.002;
        let base = CrabParams {
            max_angle_rad: 1.5,
            ..params()
        };
        let lead = CrabParams {
            lead_filter_s: 0.1,
            ..base
        };
        let (mut plain, mut led) = (CrabEstimator::new(base), CrabEstimator::new(lead));
        let mut pose = [0.0, 0.0, 0.0];
        let mut prev: Option<f64> = None;
        for i in 0..600 {
            let alpha = 0.2 + i as f64 * dt;
            let (p, l) = (plain.update(pose, dt), led.update(pose, dt));
            if let Some(a0) = prev.filter(|_| i > 1) {
                // The rate returned is the led angle's own, also while the rate filter settles.
                let fd = (l.alpha - a0) / dt;
                assert!((l.rate - fd).abs() < 1e-6, "{i}: rate {} vs {fd}", l.rate);
            }
            prev = Some(l.alpha);
            if i > 500 {
                // α̂ is the angle measured over the last step, whose midpoint was dt/2 ago.
                let want = alpha - 0.5 * dt;
                assert!(
                    (p.alpha - (want - 0.02)).abs() < 2e-3,
                    "plain α̂ {}",
                    p.alpha
                );
                assert!(
                    (l.alpha - want).abs() < 1e-3,
                    "led α̂ {} want {want}",
                    l.alpha
                );
                assert!((l.rate - 1.0).abs() < 0.01, "rate {}", l.rate);
            }
            advance(&mut pose, alpha.cos(), alpha.sin(), 0.0, dt);
        }
        // A sample without elapsed time changes nothing: the same led angle, no rate.
        let before = led.update(pose, dt);
        let still = led.update(pose, 0.0);
        assert_eq!(still.alpha, before.alpha, "dt = 0 keeps the lead");
        assert_eq!(still.rate, 0.0);
        // A change of direction restarts α̂ from 0 and drops the rate the lead had.
        let turned = led.update_in(pose, dt, -1.0);
        assert!(turned.alpha.abs() < 1e-12, "restarted: {}", turned.alpha);
        assert_eq!(turned.rate, 0.0);
    }

    /// The on-track weight: without `fade_s` always (1, 0); with it, 0 while far (start), then
    /// w = 3p² − 2p³ with p rising at 1/fade_s once within l (w = 1/2 at half the fade time, its
    /// rate 0 at the start and at the end), held between l and 2l, falling beyond 2l; the rate
    /// returned is the change over the step.
    #[test]
    fn the_rotation_fades_in_on_track_and_out_off_it() {
        let dt = 0.004;
        let mut off = CrabEstimator::new(params());
        assert_eq!(off.fade(5.0, 0.1, dt), (1.0, 0.0));
        let mut est = CrabEstimator::new(CrabParams {
            fade_s: 0.2,
            ..params()
        });
        assert_eq!(est.fade(0.5, 0.1, dt), (0.0, 0.0));
        let mut w = 0.0;
        let mut rates = Vec::new();
        for _ in 0..25 {
            let (next, rate) = est.fade(0.05, 0.1, dt);
            assert!((rate - (next - w) / dt).abs() < 1e-12);
            rates.push(rate);
            w = next;
        }
        assert!((w - 0.5).abs() < 1e-12, "w = {w} at half the fade");
        assert!(
            rates[0] < 0.1 * rates[24],
            "the rate starts near 0: {rates:?}"
        );
        let (held, _) = est.fade(0.15, 0.1, dt);
        assert!(held > w, "between l and 2l it keeps heading for 1");
        for _ in 0..40 {
            est.fade(0.05, 0.1, dt);
        }
        assert_eq!(
            est.fade(0.05, 0.1, dt),
            (1.0, 0.0),
            "settled at 1 with no rate"
        );
        let (out, rate) = est.fade(0.25, 0.1, dt);
        assert!(out < 1.0 && rate < 0.0, "beyond 2l it fades out");
        assert_eq!(est.fade(0.25, 0.1, 0.0), (out, 0.0), "no time, no change");
    }

    /// The fade-in waits for a calm estimate: a robot on track (|e_P| < l) that moves at 0.6 rad
    /// off its heading, as it coasts sideways after a stall, does not get the rotation while
    /// `fade_in_angle_rad` = 0.5; with 0.7 it does. Fading out does not wait.
    #[test]
    fn the_rotation_fades_in_only_at_a_calm_angle() {
        let dt = 0.004;
        let run = |gate: f64| {
            let mut est = CrabEstimator::new(CrabParams {
                fade_s: 0.2,
                fade_in_angle_rad: gate,
                max_angle_rad: 1.2,
                ..params()
            });
            let mut pose = [0.0, 0.0, 0.3];
            let (sin, cos) = 0.6f64.sin_cos();
            // The first sample only starts the differences: no estimate yet to judge.
            est.update_in(pose, dt, 1.0);
            advance(&mut pose, cos, sin, 0.0, dt);
            let mut w = 0.0;
            for _ in 0..200 {
                let a = est.update_in(pose, dt, 1.0);
                w = est.fade(0.05, 0.1, dt).0;
                assert!(a.alpha.abs() < 0.6 + 1e-9);
                advance(&mut pose, cos, sin, 0.0, dt);
            }
            assert!((est.update_in(pose, dt, 1.0).alpha - 0.6).abs() < 1e-6);
            (est, w)
        };
        let (mut gated, w) = run(0.5);
        assert_eq!(w, 0.0, "|α̂| = 0.6 > 0.5: no fade-in");
        let (mut open, w) = run(0.7);
        assert_eq!(w, 1.0, "|α̂| = 0.6 < 0.7: faded in");
        assert!(open.fade(0.25, 0.1, dt).0 < 1.0, "beyond 2l it fades out");
        assert_eq!(gated.fade(0.15, 0.1, dt).0, 0.0, "held between l and 2l");
    }

    /// A change of direction with the lead on: the estimate restarts at the angle measured from
    /// the new direction of travel, with no lead (the rate filter restarts too). Here the robot
    /// moves at 0.3 rad from straight backwards: held forwards (beyond max_angle), −0.3 rad
    /// once it drives backwards.
    #[test]
    fn a_change_of_direction_restarts_the_lead() {
        let dt = 0.004;
        let mut est = CrabEstimator::new(CrabParams {
            lead_filter_s: 0.1,
            ..params()
        });
        let mut pose = [0.0, 0.0, 0.0];
        let (fwd, lat) = (-(0.3f64.cos()), 0.3f64.sin());
        for _ in 0..50 {
            let a = est.update_in(pose, dt, 1.0);
            assert_eq!(a.alpha, 0.0, "held beyond max_angle");
            advance(&mut pose, fwd, lat, 0.0, dt);
        }
        let back = est.update_in(pose, dt, -1.0);
        assert!((back.alpha + 0.3).abs() < 1e-9, "α̂ = {}", back.alpha);
    }

    /// α̂ never passes flip_angle: no reversal, the same estimate as `update_in` while within
    /// max_angle.
    #[test]
    fn reversing_without_reaching_the_flip_angle_changes_nothing() {
        let dt = 0.004;
        let mut a = CrabEstimator::new(params());
        let mut b = CrabEstimator::new(params());
        let mut pose = [0.0, 0.0, 0.3];
        for _ in 0..300 {
            let (x, rev) = a.update_reversing(pose, dt, 1.0);
            assert!(!rev);
            assert_eq!(x, b.update_in(pose, dt, 1.0));
            advance(&mut pose, 1.0, 0.5, 0.3, dt);
        }
    }

    /// A robot driving forward at 1 m/s while it slips sideways at a known 0.4 m/s, turning
    /// at 0.5 rad/s: the estimate converges to atan2(0.4, 1).
    #[test]
    fn known_lateral_velocity_gives_its_crab_angle() {
        let (fwd, lat, omega, dt) = (1.0, 0.4, 0.5, 0.004);
        let mut est = CrabEstimator::new(params());
        let mut pose = [0.0, 0.0, 0.3];
        let mut last = CrabAngle::default();
        for _ in 0..200 {
            last = est.update(pose, dt);
            advance(&mut pose, fwd, lat, omega, dt);
        }
        let want = f64::atan2(lat, fwd);
        assert!(
            (last.alpha - want).abs() < 1e-9,
            "α̂ = {}, want {want}",
            last.alpha
        );
        assert!(last.rate.abs() < 1e-6, "steady: rate {}", last.rate);
        let v = est.velocity().unwrap();
        // The chord of an arc is sin(x)/x of its length (x = ωΔt/2): speeds to 2e-7.
        assert!((v[0] - fwd).abs() < 1e-6 && (v[1] - lat).abs() < 1e-6);
    }

    /// No lateral slip: the robot moves along its heading, on a curve: α̂ stays 0 to rounding.
    #[test]
    fn no_slip_gives_zero() {
        let mut est = CrabEstimator::new(params());
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        let (v, omega, dt) = (0.8, 1.3, 0.004);
        for _ in 0..500 {
            let a = est.update([x, y, th], dt);
            assert!(a.alpha.abs() < 1e-9, "α̂ = {}", a.alpha);
            let mid = th + 0.5 * omega * dt;
            let chord = 2.0 * (0.5 * omega * dt).sin() / omega * v;
            x += chord * mid.cos();
            y += chord * mid.sin();
            th += omega * dt;
        }
    }

    /// The filter: a step in lateral velocity reaches 1 − e^{−t/τ} of its crab angle's tangent,
    /// whatever the step length.
    #[test]
    fn low_pass_is_first_order_at_any_step() {
        for dt in [0.001, 0.004, 0.02] {
            let p = params();
            let mut est = CrabEstimator::new(p);
            let mut pose = [0.0, 0.0, 0.0];
            // Forward 1 m/s to settle the filter.
            for _ in 0..200 {
                est.update(pose, dt);
                pose[0] += dt;
            }
            // Then a lateral 0.5 m/s.
            let n = (0.02 / dt).round() as usize; // one time constant
            for _ in 0..n {
                pose[0] += dt;
                pose[1] += 0.5 * dt;
                est.update(pose, dt);
            }
            let v = est.velocity().unwrap();
            let want = 0.5 * (1.0 - (-1.0f64).exp());
            assert!(
                (v[1] - want).abs() < 1e-9,
                "dt {dt}: v_lat {} vs {want}",
                v[1]
            );
        }
    }

    /// Driving backwards (heading opposite to the motion) the angle is measured from the
    /// direction of travel: a backwards robot that slips to its right (its left as it travels)
    /// has the same crab angle as a forwards one slipping to its left.
    #[test]
    fn backwards_crab_angle_is_measured_from_the_direction_of_travel() {
        let mut est = CrabEstimator::new(params());
        let dt = 0.004;
        let mut pose = [0.0, 0.0, std::f64::consts::PI];
        let mut a = CrabAngle::default();
        for _ in 0..100 {
            a = est.update_in(pose, dt, -1.0);
            // Moving +x at 1 m/s while heading −x, and +y at 0.3 m/s.
            pose[0] += dt;
            pose[1] += 0.3 * dt;
        }
        assert!(
            (a.alpha - f64::atan2(0.3, 1.0)).abs() < 1e-9,
            "α̂ = {}",
            a.alpha
        );
    }

    #[test]
    fn the_direction_is_chosen_when_the_reference_leaves_a_stop() {
        let mut d = Direction::new();
        assert_eq!(
            d.update([0.05, 0.0], 0.0, 0.2),
            (1.0, false),
            "still stopped"
        );
        assert_eq!(d.update([1.0, 0.0], 0.0, 0.2), (1.0, false), "leaves ahead");
        // Moving: a reference behind the heading does not flip it (no stop in between).
        assert_eq!(d.update([-1.0, 0.0], 0.0, 0.2), (1.0, false));
        // Through a stop, then away opposite to the heading: reverse.
        assert_eq!(d.update([0.0, 0.0], 0.0, 0.2), (1.0, false));
        assert_eq!(d.update([-0.5, 0.1], 0.0, 0.2), (-1.0, true));
        assert_eq!(d.sign(), -1.0);
        // Another stop, leaving ahead of the heading again: forwards.
        d.update([0.0, 0.0], 0.0, 0.2);
        assert_eq!(d.update([0.3, 0.0], 0.1, 0.2), (1.0, true));
    }

    /// With a reverse angle of 120°: a start at 100° from the direction in force keeps it
    /// (either sign), at 130° reverses it; at 90° (`new`) the nearer direction wins.
    #[test]
    fn a_start_across_the_heading_keeps_the_direction() {
        let deg = |d: f64| d.to_radians();
        let v = |a: f64| [0.5 * a.cos(), 0.5 * a.sin()];
        let mut d = Direction::with_reverse_angle(deg(120.0));
        assert_eq!(d.update(v(deg(100.0)), 0.0, 0.2), (1.0, false));
        d.update([0.0, 0.0], 0.0, 0.2);
        assert_eq!(d.update(v(deg(-130.0)), 0.0, 0.2), (-1.0, true));
        // Now backwards (s = −1, the drive direction is θ + π): 100° from it keeps −1 …
        d.update([0.0, 0.0], 0.0, 0.2);
        assert_eq!(d.update(v(deg(180.0 + 100.0)), 0.0, 0.2), (-1.0, false));
        // … and 130° from it (50° from the heading) reverses to +1.
        d.update([0.0, 0.0], 0.0, 0.2);
        assert_eq!(d.update(v(deg(50.0)), 0.0, 0.2), (1.0, true));
        let mut near = Direction::new();
        assert_eq!(near.update(v(deg(100.0)), 0.0, 0.2), (-1.0, true));
    }

    /// A held estimate that follows M's velocity again (the reference reaching full speed,
    /// `update_reversing`) jumps to the velocity's direction; that jump is no motion and is
    /// not reported as a rate (its rate fed D' and v1: 336 rad/s asked at a heart's cusp, and
    /// the direction then reversed back and forth for three steps). M moving steadily
    /// sideways: the rate is 0 while held and 0 after the jump.
    #[test]
    fn a_held_estimate_that_follows_again_jumps_without_a_rate() {
        let mut est = CrabEstimator::new(params());
        let dt = 0.004;
        let mut p = [0.0, 0.0, 0.0];
        est.update(p, dt);
        for _ in 0..300 {
            p[1] += 1.0 * dt; // 1 m/s to the left of the heading: π/2, beyond the 0.8 bound.
            est.update(p, dt);
        }
        let held = est.update(p, dt);
        assert!(held.alpha <= 0.8, "held at the bound: {held:?}");
        p[1] += dt;
        let (a, reversed) = est.update_reversing(p, dt, 1.0);
        assert!(!reversed, "π/2 is within flip_angle 1.7");
        assert!(
            (a.alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-3,
            "{a:?}"
        );
        assert!(a.rate.abs() < 1e-6, "the jump is no rate: {a:?}");
        p[1] += dt;
        let (b, _) = est.update_reversing(p, dt, 1.0);
        assert!(b.rate.abs() < 1e-6, "{b:?}");
    }

    #[test]
    fn held_beyond_the_bound_and_at_low_speed_and_first_pose_is_zero() {
        let mut est = CrabEstimator::new(params());
        assert_eq!(est.update([0.0, 0.0, 0.0], 0.004).alpha, 0.0, "first pose");
        // 0.6 rad of crab (below the 0.8 bound): taken. The first direction of M's velocity
        // is a value, not a motion: no rate (from the initial 0 it would be 150 rad/s).
        let (c, s) = (0.6f64.cos(), 0.6f64.sin());
        let a = est.update([0.004 * c, 0.004 * s, 0.0], 0.004);
        assert!((a.alpha - 0.6).abs() < 1e-12);
        assert_eq!(a.rate, 0.0);
        // Then pure sideways motion (atan2 = π/2, beyond the bound): held, not clipped.
        let mut p = [0.004 * c, 0.004 * s, 0.0];
        let mut last = a;
        for _ in 0..200 {
            p[1] += 0.004;
            last = est.update(p, 0.004);
        }
        assert!(
            est.velocity().unwrap()[0] < 0.01,
            "the filter has turned sideways"
        );
        // It followed the turn up to the bound, then held (no jump to the clip or beyond).
        let held = last.alpha;
        assert!(held > 0.7 && held <= 0.8, "α̂ = {held}");
        assert_eq!(last.rate, 0.0);
        // Standing still: the filtered speed decays below 0.1 m/s; α̂ is held.
        for _ in 0..1000 {
            last = est.update(p, 0.004);
        }
        assert_eq!(last.alpha, held, "held");
        assert!(est.velocity().unwrap()[1] < 0.1);
        // No time passed: nothing changes.
        assert_eq!(est.update([5.0, 5.0, 1.0], 0.0).alpha, held);
    }

    /// The heading wraps at ±π between two poses (measured headings are in (−π, π]): the mid
    /// heading is taken across the wrap, so a robot driving straight along θ ≈ π without slip
    /// still has α̂ = 0 and its forward speed positive.
    #[test]
    fn heading_wrap_between_poses_is_not_a_turn() {
        let mut est = CrabEstimator::new(params());
        let dt = 0.004;
        let pi = std::f64::consts::PI;
        // Turning slowly through θ = π while moving along the heading at 1 m/s.
        let mut th: f64 = pi - 0.02;
        let (mut x, mut y) = (0.0, 0.0);
        for _ in 0..20 {
            let wrapped = if th > pi { th - 2.0 * pi } else { th };
            let a = est.update([x, y, wrapped], dt);
            assert!(a.alpha.abs() < 1e-6, "θ = {th}: α̂ = {}", a.alpha);
            let mid = th + 0.001;
            x += dt * mid.cos();
            y += dt * mid.sin();
            th += 0.002;
        }
        assert!(th > pi + 0.01, "the heading did cross π");
        let v = est.velocity().unwrap();
        assert!((v[0] - 1.0).abs() < 1e-3 && v[1].abs() < 1e-3, "{v:?}");
    }

    /// A sample without elapsed time (dt = 0, negative or NaN) changes nothing: not the
    /// estimate, not its rate (0, never 0/0), not the filtered velocity, and it does not become
    /// the pose the next difference starts from.
    #[test]
    fn samples_without_elapsed_time_are_ignored_entirely() {
        let dt = 0.004;
        let run = |bad: Option<f64>| {
            let mut est = CrabEstimator::new(params());
            let (c, s) = (0.3f64.cos(), 0.3f64.sin());
            let mut p = [0.0, 0.0, 0.0];
            for _ in 0..50 {
                est.update(p, dt);
                p[0] += dt * c;
                p[1] += dt * s;
            }
            let before = (est.update(p, dt), est.velocity());
            if let Some(b) = bad {
                let a = est.update([5.0, -5.0, 1.0], b);
                assert_eq!(a.alpha, before.0.alpha, "dt = {b}");
                assert_eq!(a.rate, 0.0, "dt = {b}");
                assert_eq!(est.velocity(), before.1, "dt = {b}");
            }
            p[0] += dt * c;
            p[1] += dt * s;
            (est.update(p, dt), est.velocity())
        };
        let clean = run(None);
        for bad in [0.0, -dt, f64::NAN, f64::INFINITY] {
            assert_eq!(run(Some(bad)), clean, "dt = {bad}");
        }
        assert!((clean.0.alpha - 0.3).abs() < 1e-9);
    }

    /// The direction chosen when the reference leaves a stop is the sign of the reference's
    /// component along the heading, for headings and directions all round (none at exactly
    /// 90°): forwards iff the angle between them is below 90°.
    #[test]
    fn direction_is_the_sign_of_the_reference_along_the_heading() {
        for i in 0..12 {
            let theta = -3.0 + 0.5 * i as f64;
            for j in 0..10 {
                let phi = -2.9 + 0.61 * j as f64;
                let v = [0.5 * phi.cos(), 0.5 * phi.sin()];
                let want = if (phi - theta).cos() > 0.0 { 1.0 } else { -1.0 };
                let mut d = Direction::new();
                assert_eq!(d.sign(), 1.0, "forwards before the reference moves");
                let (s, changed) = d.update(v, theta, 0.2);
                assert_eq!(s, want, "θ = {theta}, direction {phi}");
                assert_eq!(changed, want < 0.0);
                assert_eq!(d.sign(), want);
            }
        }
    }
}
