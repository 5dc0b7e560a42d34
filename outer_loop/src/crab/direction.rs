//! The drive direction s = ±1 of mode `crab` (the crab module's doc, "The drive direction").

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
