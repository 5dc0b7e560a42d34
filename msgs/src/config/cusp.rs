//! `[controller.cusp]`: the receding-horizon cusp planner (`outer_loop::cusp`).

use super::controller::share_at_most_one;
use super::{invalid, Range, RangeCheck, ValidationError};
use serde::{Deserialize, Serialize};

/// `[controller.cusp]`: the receding-horizon cusp planner (`outer_loop::cusp`, beyond the
/// paper): where the reference is slower than the slip lets M be, it plans M's motion instead
/// of the law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct CuspParams {
    /// `controller.cusp.enabled`: whether the planner runs (DOB law, any outer mode, and only
    /// under `robot.torque_limit_nm`). Default true.
    pub enabled: bool,
    /// `controller.cusp.horizon_s`: the plan's horizon H, s.
    pub horizon_s: f64,
    /// `controller.cusp.on_speed_mps`: the planner takes over where the reference is slower
    /// than this somewhere within the horizon, m/s.
    pub on_speed_mps: f64,
    /// `controller.cusp.off_speed_mps`: it keeps command until the reference is faster than
    /// this over the whole horizon (and M is within `exit_radius_m` of D), m/s.
    pub off_speed_mps: f64,
    /// `controller.cusp.enter_radius_m`: it takes over only with M this close to D, m.
    pub enter_radius_m: f64,
    /// `controller.cusp.exit_radius_m`: once the reference is fast again, it hands back when M
    /// is this close to D, m.
    pub exit_radius_m: f64,
    /// `controller.cusp.release_radius_m`: once the reference is fast, it also hands back when M
    /// is farther than this from D (a plan that fails to catch up), m.
    pub release_radius_m: f64,
    /// `controller.cusp.abort_radius_m`: it hands back to the law when M is farther than this
    /// from D, m.
    pub abort_radius_m: f64,
    /// `controller.cusp.radius_m`: the distance from D beyond which the plan pays heavily, m.
    pub radius_m: f64,
    /// `controller.cusp.torque_share`: the plan keeps the torque (2) of the nominal robot
    /// within this share of `robot.torque_limit_nm`, in (0, 1].
    pub torque_share: f64,
    /// `controller.cusp.filter_s`: time constant of the low-pass on the slip measured from the
    /// poses, s.
    pub filter_s: f64,
    /// `controller.cusp.rate_filter_s`: time constant of the low-pass on the slip's rates, s.
    pub rate_filter_s: f64,
    /// `controller.cusp.predict_s`: the plan takes the slip to go on at its measured rate,
    /// fading with this time constant, s; 0 = held at its estimate.
    pub predict_s: f64,
    /// `controller.cusp.iterations`: Levenberg–Marquardt iterations per step.
    pub iterations: u32,
    /// `controller.cusp.weight_error`: weight of |D − M| along the horizon, 1/m.
    pub weight_error: f64,
    /// `controller.cusp.weight_radius`: weight of |D − M|'s excess over `radius_m`, 1/m.
    pub weight_radius: f64,
    /// `controller.cusp.weight_torque`: weight of the torque's excess, 1/(N·m).
    pub weight_torque: f64,
    /// `controller.cusp.weight_change`: weight of the change of ϑ (and b·ω) between knots, s/m.
    pub weight_change: f64,
    /// `controller.cusp.weight_wheel`: weight of the wheel speeds, s/rad: of two motions that
    /// keep M as close, the plan takes the one on slower wheels (under a forward longitudinal
    /// slip, driving forwards).
    pub weight_wheel: f64,
    /// `controller.cusp.weight_end`: weight of |D − M| at the horizon's end, 1/m.
    pub weight_end: f64,
}

impl Default for CuspParams {
    fn default() -> Self {
        CuspParams {
            enabled: true,
            horizon_s: 1.8,
            on_speed_mps: 0.9,
            off_speed_mps: 1.5,
            enter_radius_m: 0.3,
            exit_radius_m: 0.05,
            release_radius_m: 0.6,
            abort_radius_m: 1.5,
            radius_m: 0.2,
            torque_share: 0.9,
            filter_s: 0.03,
            rate_filter_s: 0.15,
            predict_s: 2.0,
            iterations: 4,
            weight_error: 1.0,
            weight_radius: 20.0,
            weight_torque: 5.0,
            weight_change: 0.3,
            weight_wheel: 0.005,
            weight_end: 5.0,
        }
    }
}

impl CuspParams {
    /// Horizon, speeds, radii and share positive; filters and weights ≥ 0.
    pub(super) fn ranges(&self) -> [RangeCheck; 18] {
        let p = Range::Positive;
        let n = Range::NonNegative;
        [
            ("controller.cusp.horizon_s", self.horizon_s, p),
            ("controller.cusp.on_speed_mps", self.on_speed_mps, p),
            ("controller.cusp.off_speed_mps", self.off_speed_mps, p),
            ("controller.cusp.enter_radius_m", self.enter_radius_m, p),
            ("controller.cusp.exit_radius_m", self.exit_radius_m, p),
            ("controller.cusp.release_radius_m", self.release_radius_m, p),
            ("controller.cusp.abort_radius_m", self.abort_radius_m, p),
            ("controller.cusp.radius_m", self.radius_m, p),
            ("controller.cusp.torque_share", self.torque_share, p),
            ("controller.cusp.filter_s", self.filter_s, n),
            ("controller.cusp.rate_filter_s", self.rate_filter_s, n),
            ("controller.cusp.predict_s", self.predict_s, n),
            ("controller.cusp.weight_error", self.weight_error, n),
            ("controller.cusp.weight_radius", self.weight_radius, n),
            ("controller.cusp.weight_torque", self.weight_torque, n),
            ("controller.cusp.weight_change", self.weight_change, n),
            ("controller.cusp.weight_wheel", self.weight_wheel, n),
            ("controller.cusp.weight_end", self.weight_end, n),
        ]
    }

    /// The torque share at most 1, the hand-back speed at least the take-over one, at least one
    /// iteration.
    pub(super) fn check(&self) -> Result<(), ValidationError> {
        share_at_most_one("controller.cusp.torque_share", self.torque_share)?;
        if self.off_speed_mps < self.on_speed_mps {
            return Err(invalid(
                "controller.cusp.off_speed_mps",
                format!(
                    "must be at least controller.cusp.on_speed_mps ({}), got {}",
                    self.on_speed_mps, self.off_speed_mps
                ),
            ));
        }
        if self.iterations == 0 {
            return Err(invalid("controller.cusp.iterations", "must be at least 1"));
        }
        Ok(())
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, Boundary, Fixture};

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(controller.cusp.iterations: 1, 0),
        (
            "controller.cusp.off_speed_mps",
            |c| c.controller.cusp.off_speed_mps = c.controller.cusp.on_speed_mps,
            |c| c.controller.cusp.off_speed_mps = c.controller.cusp.on_speed_mps * 0.99,
        ),
        (
            "controller.cusp.torque_share",
            |c| c.controller.cusp.torque_share = 1.0,
            |c| c.controller.cusp.torque_share = 1.0 + 1e-9,
        ),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[controller.cusp]\nhorizon_s = 0.0\n",
            "x.toml: controller.cusp.horizon_s: must be > 0, got 0",
        ),
        (
            "[controller.cusp]\ntorque_share = 1.5\n",
            "x.toml: controller.cusp.torque_share: must be at most 1, got 1.5",
        ),
        (
            "[controller.cusp]\noff_speed_mps = 0.5\n",
            "x.toml: controller.cusp.off_speed_mps: must be at least \
             controller.cusp.on_speed_mps (0.9), got 0.5",
        ),
        (
            "[controller.cusp]\niterations = 0\n",
            "x.toml: controller.cusp.iterations: must be at least 1",
        ),
    ];
}
