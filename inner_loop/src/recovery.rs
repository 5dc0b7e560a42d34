//! The velocity loop's recovery after a gap: beyond the paper, a deviation from (19) that acts
//! only after a warm restart ([`crate::DobVelocity::resume`]).
//!
//! Theory of operation. With (19) the closed loop is `ė_v = −C1 e_v + (d_v − d̂_v)`: the
//! observer removes the disturbance at L1 = 200/s, but an error of the *state* (wheel speeds
//! away from v_d) decays only at C1 = 2/s, a time constant of 0.5 s. In steady tracking there is
//! no such error; after a stall of the velocity loop there is, since the plant's drive coasted
//! through it (its safe state): up to about 1 rad/s after 30 ms. At C1 that error took a second
//! to go and the robot drifted up to 10 mm off meanwhile (measured on the oval with the host
//! noise of `supervisor faults`: steady mean 1.9–3.9 mm against 0.95 mm without it, from the
//! phase of the stalls alone, `sim --stall`). So for [`TIME_CONSTANTS`] time constants of
//! C_r = `controller.dob.c1_recover` (5/s by default) after each restart the law uses C1 + s in
//! place of C1:
//! `τ = τ₁ − s·M e_v`, τ₁ the torque of (19), s = C_r − C1, or less where a wheel would need
//! more than the torque limit ([`headroom`]); where (19) itself already needs more, s = 0 and
//! the limit clips (19) as before, so the recovery never adds to a saturation. The observer is
//! fed the torque applied, as always, so d̂_v stays an estimate of d_v. After the window the
//! error left is e⁻⁵ < 1 % of what the gap left, and (19) takes over with no visible step.
//! Without a gap nothing changes, to the bit.
//!
//! Why 5/s (BENCHMARKS.md, "The velocity loop's recovery after a gap"): the host noise of
//! `faults --quick`, emulated at 20 phases for each of 5 seeds, passes 100 of 100 (steady mean
//! at most 3.51 mm against the 3.90 mm bound) instead of 91 (up to 5.50 mm); the suite's 100 ms
//! stall recovers at 20 N·m in a median 0.68 s instead of 1.20 s. Faster is not better for every
//! law: at 8/s the `crab` comparison law diverges at one phase of the heart's host noise, and
//! from 10/s the paper's `lookahead` fails the quick campaign's 250 ms stalls at start-up (17 of
//! 20 phases at 10/s, 12 of 20 at 20/s). Pure: no clock, no I/O, no allocation.

use nalgebra::Vector2;

/// How long the recovery lasts after a restart, in time constants 1/C_r.
pub const TIME_CONSTANTS: f64 = 5.0;

/// The recovery's state: its extra rate and the time left of its window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recovery {
    /// C_r − C1, 1/s (0: no recovery).
    extra: f64,
    /// The window's length, s.
    window_s: f64,
    /// Time left of the window, s (≤ 0: outside it).
    left_s: f64,
}

impl Recovery {
    /// No recovery: (19) as it is, always.
    pub const NONE: Recovery = Recovery {
        extra: 0.0,
        window_s: 0.0,
        left_s: 0.0,
    };

    /// The recovery at rate `c_recover` (1/s) of a law with gain `c1`; none where
    /// `c_recover <= c1`.
    pub fn new(c1: f64, c_recover: f64) -> Self {
        if c_recover.partial_cmp(&c1) != Some(std::cmp::Ordering::Greater) {
            return Self::NONE;
        }
        Recovery {
            extra: c_recover - c1,
            window_s: TIME_CONSTANTS / c_recover,
            left_s: 0.0,
        }
    }

    /// A restart: the window starts (again).
    pub fn start(&mut self) {
        self.left_s = self.window_s;
    }

    /// True inside the window.
    pub fn active(&self) -> bool {
        self.left_s > 0.0
    }

    /// The torque of a step: `tau1` (the law's, before the limit) less s·`m_e` (M e_v) inside
    /// the window, else `tau1`; then the window runs on by `elapsed` (s).
    pub fn apply(
        &mut self,
        tau1: Vector2<f64>,
        m_e: Vector2<f64>,
        limit: Option<f64>,
        elapsed: f64,
    ) -> Vector2<f64> {
        if !self.active() {
            return tau1;
        }
        self.left_s -= elapsed;
        tau1 - m_e * headroom(tau1, m_e, self.extra, limit)
    }
}

/// The largest s in [0, `s_max`] with |τ₁ᵢ − s·gᵢ| ≤ l on both wheels (a linear condition in
/// s per wheel), or 0 where (19) itself already needs more than l on a wheel; `s_max` without
/// a limit.
pub fn headroom(tau1: Vector2<f64>, g: Vector2<f64>, s_max: f64, limit: Option<f64>) -> f64 {
    let Some(l) = limit else { return s_max };
    let mut s = s_max;
    for i in 0..2 {
        let room = if tau1[i].abs() > l {
            0.0
        } else if g[i] > 0.0 {
            (tau1[i] + l) / g[i]
        } else if g[i] < 0.0 {
            (tau1[i] - l) / g[i]
        } else {
            s_max
        };
        s = s.min(room);
    }
    s
}

#[cfg(test)]
mod tests;
