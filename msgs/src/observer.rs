//! The discrete disturbance observer of both loops, (20) and (27), SPEC §3 "Discretisation".
//!
//! Theory of operation. Each loop has an error `e` (e_v or e_p) whose dynamics are a known drift
//! `f` (what the law itself makes happen) plus an unknown disturbance `d`:
//! `ė = f + d`. The paper's continuous observer is `d̂ = z + L e`, `ż = −L z − L (L e + f)`,
//! whose estimation error decays as e^{−Lt}. Sampled with a step Δt, the estimate must use the
//! discrete gain `K = (1 − a)/Δt` with `a = e^{−LΔt}` wherever L multiplies e (SPEC §3): with L
//! itself, the closed-loop estimation error obeys `d̃_{k+1} = (1 − LΔt) d̃_k` (forward Euler,
//! unstable for LΔt > 2); with K it obeys `d̃_{k+1} = a d̃_k`, a pole in (0, 1) for every Δt.
//!
//! SPEC §3 writes the corrected recurrence for a constant step:
//!
//! ```text
//! d̂_k   = z_k + K e_k
//! z_k+1 = a z_k − (1 − a) (K e_k + f_k)
//! ```
//!
//! Eliminating z gives the equivalent form implemented here,
//!
//! ```text
//! d̂_k = a d̂_{k−1} + K (e_k − e_{k−1}) − (1 − a) f_{k−1},   a, K from Δt_k = t_k − t_{k−1}
//! ```
//!
//! where f_{k−1} is the known drift of e over the interval that just ended, given with the new
//! sample: the velocity loop knows it when it applies τ_{k−1}; the position loop only at sample k,
//! because its drift uses the wheel speeds actually achieved over the interval (SPEC §4).
//!
//! which stays exact when the step varies (SPEC §4 "Time": a loop steps with the interval
//! actually elapsed between the samples it uses, which it only knows once the new sample is
//! there). For a constant Δt the two forms are the same recurrence.
//!
//! After a gap in which the drift did not act as the loop assumed (the plant's drive sat in its safe
//! state, or the reference was held at zero), the difference `e_k − e_{k−1}` across the gap says
//! nothing about d: [`DisturbanceObserver::resume`] keeps the estimate (the slip and the
//! disturbance are properties of the robot and the ground, not of the loop) and starts the
//! differences again from the next sample. This is the observer freeze of DOB anti-windup
//! schemes; a cold restart to d̂ = 0 would throw away the slip compensation and kick the loop. With `ė = f + d` sampled as
//! `e_k = e_{k−1} + Δt (f_{k−1} + d)`, `d̂_k − d = a (d̂_{k−1} − d)`: the pole is `a = e^{−LΔt}`
//! (tested at Δt = 1, 4, 8 and 20 ms below). The first sample gives `d̂ = 0` (SPEC: "initialise z
//! so that d̂ starts at 0"). Pure: no clock, no I/O, no allocation.

/// One sample the observer remembers: the estimate and the error.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    d_hat: [f64; 2],
    e: [f64; 2],
}

/// What the observer holds between two samples.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Memory {
    /// Nothing yet: the next estimate is 0.
    Empty,
    /// An estimate kept through a gap: the next estimate repeats it.
    Held([f64; 2]),
    /// The previous sample: the next estimate follows the recurrence.
    Sample(Sample),
}

/// Two-channel discrete disturbance observer with gain L (1/s). Call [`Self::estimate`] with
/// each new sample of the error, the time since the previous one and the known drift of the
/// error over that interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver {
    gain: f64,
    memory: Memory,
}

impl DisturbanceObserver {
    /// An observer with gain `gain` = L (1/s), before its first sample.
    pub fn new(gain: f64) -> Self {
        DisturbanceObserver {
            gain,
            memory: Memory::Empty,
        }
    }

    /// The observer gain L, 1/s.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// The estimation-error pole `a = e^{−LΔt}` and the discrete gain `K = (1 − a)/Δt` for a step
    /// Δt (s) > 0.
    pub fn discrete_gains(gain: f64, dt: f64) -> (f64, f64) {
        let a = (-gain * dt).exp();
        (a, (1.0 - a) / dt)
    }

    /// The estimate d̂_k at a new sample `e` of the error, taken `dt` seconds after the previous
    /// one, given `drift`, the known drift f_{k−1} of e over that interval (its unit per s;
    /// ignored without a previous sample). The first sample (or the first after
    /// [`Self::reset`]) gives 0, the first after [`Self::resume`] the estimate held; a `dt` that
    /// is not positive and finite (no time has passed) repeats the previous estimate.
    pub fn estimate(&mut self, e: [f64; 2], dt: f64, drift: [f64; 2]) -> [f64; 2] {
        let d_hat = match self.memory {
            Memory::Empty => [0.0; 2],
            Memory::Held(d_hat) => d_hat,
            Memory::Sample(p) if !(dt > 0.0 && dt.is_finite()) => return p.d_hat,
            Memory::Sample(p) => {
                let (a, k) = Self::discrete_gains(self.gain, dt);
                // d̂_k = a d̂_{k−1} + K (e_k − e_{k−1}) − (1 − a) f_{k−1}   (20), (27), SPEC §3
                let step = |i: usize| a * p.d_hat[i] + k * (e[i] - p.e[i]) - (1.0 - a) * drift[i];
                [step(0), step(1)]
            }
        };
        self.memory = Memory::Sample(Sample { d_hat, e });
        d_hat
    }

    /// True before the first sample (and after [`Self::reset`] or [`Self::resume`]): the next
    /// estimate ignores the drift.
    pub fn is_fresh(&self) -> bool {
        !matches!(self.memory, Memory::Sample(_))
    }

    /// After a gap: keeps the last estimate and forgets the last sample, so that the next
    /// estimate repeats it and the differences start again from there.
    pub fn resume(&mut self) {
        if let Memory::Sample(p) = self.memory {
            self.memory = Memory::Held(p.d_hat);
        }
    }

    /// Adds `delta` to the estimate held or last given (nothing before the first sample).
    pub fn shift(&mut self, delta: [f64; 2]) {
        match &mut self.memory {
            Memory::Empty => {}
            Memory::Held(d) => {
                d[0] += delta[0];
                d[1] += delta[1];
            }
            Memory::Sample(p) => {
                p.d_hat[0] += delta[0];
                p.d_hat[1] += delta[1];
            }
        }
    }

    /// Moves the last sample of the error by `delta` (nothing without one), so that the next
    /// difference does not see a change of the error that is known not to be a disturbance
    /// (a reference that jumped at a restart).
    pub fn shift_error(&mut self, delta: [f64; 2]) {
        if let Memory::Sample(p) = &mut self.memory {
            p.e[0] += delta[0];
            p.e[1] += delta[1];
        }
    }

    /// Forgets everything: the next estimate is 0 again.
    pub fn reset(&mut self) {
        self.memory = Memory::Empty;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `shift_error` moves the last sample: the next difference is taken from the moved one.
    #[test]
    fn shift_error_moves_the_difference_base() {
        let mut o = DisturbanceObserver::new(100.0);
        o.shift_error([1.0, 1.0]);
        assert_eq!(o.estimate([1.0, 2.0], 0.01, [0.0; 2]), [0.0; 2]);
        let mut p = o;
        o.shift_error([0.5, -0.25]);
        let a = o.estimate([1.5, 2.0], 0.01, [0.0; 2]);
        let b = p.estimate([1.5 - 0.5, 2.0 + 0.25], 0.01, [0.0; 2]);
        assert_eq!(a, b);
        // The first component's change is taken from the moved sample (1.5 → 1.5): none.
        assert_eq!(a[0], 0.0);
        assert!(a[1] > 0.0, "{a:?}");
    }

    /// `shift` moves the estimate held or last given, and the recurrence goes on from there;
    /// before the first sample there is nothing to shift.
    #[test]
    fn shift_moves_the_estimate_and_the_recurrence_continues_from_it() {
        let mut o = DisturbanceObserver::new(100.0);
        o.shift([5.0, 5.0]);
        assert_eq!(o.estimate([1.0, 2.0], 0.01, [0.0; 2]), [0.0; 2]);
        let mut p = o;
        o.shift([0.5, -0.25]);
        let a = o.estimate([1.5, 2.5], 0.01, [0.1, 0.2]);
        let b = p.estimate([1.5, 2.5], 0.01, [0.1, 0.2]);
        let (pole, _) = DisturbanceObserver::discrete_gains(100.0, 0.01);
        assert!((a[0] - b[0] - pole * 0.5).abs() < 1e-12);
        assert!((a[1] - b[1] + pole * 0.25).abs() < 1e-12);
        o.resume();
        o.shift([1.0, 1.0]);
        let held = o.estimate([9.0, 9.0], 0.01, [0.0; 2]);
        assert_eq!(held, [a[0] + 1.0, a[1] + 1.0]);
    }

    /// `ė = f + d` sampled exactly as the observer assumes, with a drift that changes every step
    /// and a constant unknown d: the estimation error shrinks by exactly e^{−LΔt} per step, for
    /// both loops' gains and steps from 1 to 20 ms (the old form, 1 − LΔt, is negative or
    /// unstable for most of these).
    #[test]
    fn estimation_error_pole_is_exp_minus_l_dt() {
        let d = [0.7, -1.9];
        for gain in [200.0, 300.0] {
            for dt in [0.001, 0.004, 0.008, 0.020] {
                let mut obs = DisturbanceObserver::new(gain);
                let mut e = [0.3, -0.2];
                let pole = (-gain * dt).exp();
                let mut prev_err: Option<[f64; 2]> = None;
                let mut f_prev = [0.0; 2];
                for k in 0..12 {
                    let d_hat = obs.estimate(e, dt, f_prev);
                    let err = [d_hat[0] - d[0], d_hat[1] - d[1]];
                    if k == 0 {
                        assert_eq!(d_hat, [0.0, 0.0], "the first estimate is 0");
                    }
                    if let Some(p) = prev_err {
                        for i in 0..2 {
                            // d̃_k = a d̃_{k−1}, to rounding (the estimate is O(1)).
                            assert!(
                                (err[i] - pole * p[i]).abs() < 1e-12,
                                "L = {gain}, dt = {dt}: error {} after {}, pole {pole}",
                                err[i],
                                p[i]
                            );
                        }
                    }
                    prev_err = Some(err);
                    let f = [(k as f64).sin() * 3.0, 1.0 - 0.1 * k as f64];
                    e = [e[0] + dt * (f[0] + d[0]), e[1] + dt * (f[1] + d[1])];
                    f_prev = f;
                }
            }
        }
    }

    /// The pole is positive at every step: the estimate approaches d from one side and never
    /// flips sign from step to step, even when LΔt = 6.
    #[test]
    fn estimate_is_monotone_for_long_steps() {
        let d = [2.0, -2.0];
        let mut obs = DisturbanceObserver::new(300.0);
        let mut e = [0.0; 2];
        let dt = 0.02;
        let mut last = [0.0; 2];
        for _ in 0..5 {
            let d_hat = obs.estimate(e, dt, [0.0; 2]);
            assert!(d_hat[0] >= last[0] && d_hat[0] <= d[0] + 1e-12);
            assert!(d_hat[1] <= last[1] && d_hat[1] >= d[1] - 1e-12);
            last = d_hat;
            e = [e[0] + dt * d[0], e[1] + dt * d[1]];
        }
        assert!((last[0] - d[0]).abs() < 1e-6);
    }

    /// Varying steps (what a late or batched sample gives): still exact, pole e^{−LΔt_k}.
    #[test]
    fn varying_steps_stay_exact() {
        let d = [1.5, 0.25];
        let f = [-0.5, 0.5];
        let mut obs = DisturbanceObserver::new(200.0);
        let mut e = [0.0; 2];
        let steps = [0.001, 0.001, 0.020, 0.002, 0.004, 0.100, 0.001];
        let mut prev_err: Option<[f64; 2]> = None;
        let mut dt_in = 0.001;
        for &dt in &steps {
            let d_hat = obs.estimate(e, dt_in, f);
            let err = [d_hat[0] - d[0], d_hat[1] - d[1]];
            if let Some(p) = prev_err {
                let pole = (-200.0 * dt_in).exp();
                assert!((err[0] - pole * p[0]).abs() < 1e-9 * (1.0 + p[0].abs()));
                assert!((err[1] - pole * p[1]).abs() < 1e-9 * (1.0 + p[1].abs()));
            }
            prev_err = Some(err);
            e = [e[0] + dt * (f[0] + d[0]), e[1] + dt * (f[1] + d[1])];
            dt_in = dt;
        }
    }

    #[test]
    fn no_elapsed_time_repeats_the_estimate_and_reset_restarts() {
        let mut obs = DisturbanceObserver::new(200.0);
        assert!(obs.is_fresh());
        obs.estimate([0.0; 2], 0.001, [0.0; 2]);
        assert!(!obs.is_fresh());
        let a = obs.estimate([0.01, 0.0], 0.001, [0.0; 2]);
        assert!(a[0] > 0.0);
        assert_eq!(obs.estimate([5.0, 5.0], 0.0, [0.0; 2]), a);
        assert_eq!(obs.estimate([5.0, 5.0], f64::NAN, [0.0; 2]), a);
        // Nothing was stored by the two calls above: the next difference is from [0.01, 0].
        let b = obs.estimate([0.01, 0.0], 0.001, [0.0; 2]);
        assert!(b[0] < a[0], "no jump read from the ignored samples");
        obs.reset();
        assert!(obs.is_fresh());
        assert_eq!(obs.estimate([5.0, 5.0], 0.001, [1.0; 2]), [0.0; 2]);
    }

    /// A gap where the drift did not act (e jumps): after `resume` the jump is not read as a
    /// disturbance; the estimate is kept and converges again from the next sample.
    #[test]
    fn resume_keeps_the_estimate_and_ignores_the_jump_across_the_gap() {
        let d = [1.0, -1.0];
        let dt = 0.001;
        let mut obs = DisturbanceObserver::new(200.0);
        let mut e = [0.0; 2];
        let mut d_hat = [0.0; 2];
        for _ in 0..100 {
            d_hat = obs.estimate(e, dt, [0.0; 2]);
            e = [e[0] + dt * d[0], e[1] + dt * d[1]];
        }
        assert!((d_hat[0] - d[0]).abs() < 1e-6);
        obs.resume();
        assert!(obs.is_fresh());
        // 100 ms later, the error has jumped by something the model did not predict.
        let e = [e[0] + 3.0, e[1] - 5.0];
        assert_eq!(
            obs.estimate(e, 0.1, [9.0; 2]),
            d_hat,
            "held through the gap"
        );
        let e2 = [e[0] + dt * d[0], e[1] + dt * d[1]];
        let after = obs.estimate(e2, dt, [0.0; 2]);
        assert!((after[0] - d[0]).abs() < 1e-6 && (after[1] - d[1]).abs() < 1e-6);
    }

    #[test]
    fn gain_is_what_it_was_built_with() {
        assert_eq!(DisturbanceObserver::new(123.0).gain(), 123.0);
    }

    #[test]
    fn discrete_gain_tends_to_l() {
        let (a, k) = DisturbanceObserver::discrete_gains(300.0, 1e-7);
        assert!((k - 300.0).abs() < 1e-2, "K = {k}");
        assert!(a < 1.0 && a > 0.99);
        let (a, k) = DisturbanceObserver::discrete_gains(300.0, 0.004);
        assert!((a - (-1.2f64).exp()).abs() < 1e-15);
        assert!((k - (1.0 - a) / 0.004).abs() < 1e-12);
    }
}
