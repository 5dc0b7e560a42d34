//! Following a planned motion of M through the loops: v_d fed forward from a plan, with
//! feedback on the pose (beyond the paper; used by `supervisor report`, not by the stack).
//!
//! Theory of operation. A plan gives, at knots in time, M's place, its heading θ, forward speed
//! ϑ and yaw rate θ̇, and the wheel speeds that make that motion under the slip the plan
//! assumed, (1) inverted. Between two knots everything is interpolated linearly. The wheel-speed
//! reference is the plan's plus the increments of a unicycle tracking law on the pose error in
//! the robot frame, (e_x, e_y) to the plan's M and e_θ to its heading:
//! `Δϑ = k_x·e_x`, `Δω = k_θ·e_θ + k_y·e_y`, `Δφ̇R = (Δϑ + b·Δω)/r`, `Δφ̇L = (Δϑ − b·Δω)/r`
//! (nominal r, b). The report's cusp manoeuvres are such plans, made with the plant's own slip
//! ahead (an oracle): following them measures what the loops do with a plan, not a controller
//! that could make one. Pure: no clock, no I/O, no allocation per step.

/// One knot of a plan.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanKnot {
    /// Time, s.
    pub t: f64,
    /// M's place (x, y), m.
    pub m: [f64; 2],
    /// Heading θ, rad.
    pub theta: f64,
    /// The wheel speeds (φ̇R, φ̇L) of the planned motion, rad/s.
    pub v_d: [f64; 2],
}

/// The feedback gains of [`PlanFollower`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanGains {
    /// k_x, 1/s.
    pub k_x: f64,
    /// k_y, 1/(m·s).
    pub k_y: f64,
    /// k_θ, 1/s.
    pub k_theta: f64,
}

/// The gains the report follows its manoeuvres with: k_x = 2 1/s (the paper's C2), k_θ = 4 1/s,
/// k_y = 6 1/(m·s).
pub const TRACKING_GAINS: PlanGains = PlanGains {
    k_x: 2.0,
    k_y: 6.0,
    k_theta: 4.0,
};

/// Plans over disjoint spans, each a list of knots in time order.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanFollower {
    plans: Vec<Vec<PlanKnot>>,
    gains: PlanGains,
    r: f64,
    b: f64,
}

/// `a` wrapped into [−π, π).
fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

impl PlanFollower {
    /// Follows `plans` (each of at least two knots, in time order) with `gains`, for wheels of
    /// radius `r` on a half track `b` (m).
    pub fn new(plans: Vec<Vec<PlanKnot>>, gains: PlanGains, r: f64, b: f64) -> Self {
        let plans = plans.into_iter().filter(|p| p.len() >= 2).collect();
        PlanFollower { plans, gains, r, b }
    }

    /// The plan's knot interpolated at `t`, if a plan spans it.
    pub fn at(&self, t: f64) -> Option<PlanKnot> {
        let p = self
            .plans
            .iter()
            .find(|p| p[0].t <= t && t <= p[p.len() - 1].t)?;
        let i = p.partition_point(|k| k.t <= t).clamp(1, p.len() - 1);
        let (a, b) = (&p[i - 1], &p[i]);
        let f = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        let lerp = |x: f64, y: f64| x + f * (y - x);
        Some(PlanKnot {
            t,
            m: [lerp(a.m[0], b.m[0]), lerp(a.m[1], b.m[1])],
            theta: a.theta + f * wrap(b.theta - a.theta),
            v_d: [lerp(a.v_d[0], b.v_d[0]), lerp(a.v_d[1], b.v_d[1])],
        })
    }

    /// The wheel-speed reference at `t` for the measured pose (x, y, θ): the plan's, corrected
    /// by the tracking law (module doc); None where no plan spans `t`.
    pub fn v_d(&self, t: f64, pose: [f64; 3]) -> Option<[f64; 2]> {
        let k = self.at(t)?;
        let (sn, cs) = pose[2].sin_cos();
        let (dx, dy) = (k.m[0] - pose[0], k.m[1] - pose[1]);
        // (21)'s T: the error in the robot frame.
        let (e_x, e_y) = (cs * dx + sn * dy, -sn * dx + cs * dy);
        let e_theta = wrap(k.theta - pose[2]);
        let g = &self.gains;
        let fwd = g.k_x * e_x;
        let yaw = g.k_theta * e_theta + g.k_y * e_y;
        Some([
            k.v_d[0] + (fwd + self.b * yaw) / self.r,
            k.v_d[1] + (fwd - self.b * yaw) / self.r,
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knot(t: f64, x: f64, theta: f64, v: f64) -> PlanKnot {
        PlanKnot {
            t,
            m: [x, 0.0],
            theta,
            v_d: [v, v + 1.0],
        }
    }

    const GAINS: PlanGains = TRACKING_GAINS;

    /// Between knots the plan is interpolated (the heading the short way round); outside every
    /// plan there is none.
    #[test]
    fn the_plan_is_interpolated_within_its_span_only() {
        let pi = std::f64::consts::PI;
        let f = PlanFollower::new(
            vec![
                vec![
                    knot(1.0, 0.0, pi - 0.1, 2.0),
                    knot(2.0, 1.0, -pi + 0.1, 4.0),
                ],
                vec![knot(5.0, 0.0, 0.0, 0.0)],
            ],
            GAINS,
            0.15,
            0.3,
        );
        let k = f.at(1.25).expect("spanned");
        assert!((k.m[0] - 0.25).abs() < 1e-12 && (k.v_d[0] - 2.5).abs() < 1e-12);
        assert!((k.v_d[1] - 3.5).abs() < 1e-12);
        assert!((wrap(k.theta - (pi - 0.05))).abs() < 1e-12, "{}", k.theta);
        assert_eq!(f.at(0.99), None);
        assert_eq!(f.at(2.01), None);
        // A plan of one knot spans nothing.
        assert_eq!(f.at(5.0), None);
        assert_eq!(f.v_d(3.0, [0.0; 3]), None);
    }

    /// On the plan the reference is the plan's; off it, each error moves the wheels the way
    /// that closes it: ahead (e_x > 0) both faster, to the left (e_y > 0) or a heading to turn
    /// left (e_θ > 0) the right wheel faster than the left, by the law's increments.
    #[test]
    fn the_feedback_closes_each_error() {
        let f = PlanFollower::new(
            vec![vec![knot(0.0, 0.0, 0.0, 3.0), knot(1.0, 0.0, 0.0, 3.0)]],
            GAINS,
            0.15,
            0.3,
        );
        assert_eq!(f.v_d(0.5, [0.0, 0.0, 0.0]), Some([3.0, 4.0]));
        let behind = f.v_d(0.5, [-0.1, 0.0, 0.0]).expect("spanned");
        let want = 2.0 * 0.1 / 0.15;
        assert!((behind[0] - 3.0 - want).abs() < 1e-12 && (behind[1] - 4.0 - want).abs() < 1e-12);
        let right = f.v_d(0.5, [0.0, -0.1, 0.0]).expect("spanned");
        let d = 0.3 * 6.0 * 0.1 / 0.15;
        assert!((right[0] - 3.0 - d).abs() < 1e-12 && (right[1] - 4.0 + d).abs() < 1e-12);
        let turned = f.v_d(0.5, [0.0, 0.0, -0.2]).expect("spanned");
        // Heading −0.2 rad: the plan's M at the origin is still on M; e_θ = +0.2.
        let d = 0.3 * 4.0 * 0.2 / 0.15;
        assert!((turned[0] - 3.0 - d).abs() < 1e-12 && (turned[1] - 4.0 + d).abs() < 1e-12);
    }
}
