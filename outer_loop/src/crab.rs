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

mod direction;
#[cfg(test)]
mod tests;

pub use direction::Direction;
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
