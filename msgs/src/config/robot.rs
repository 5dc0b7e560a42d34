//! `[robot]`: the nominal parameters of SPEC §1 (what the controllers know).

use super::{Range, RangeCheck};
use serde::{Deserialize, Serialize};

/// `[robot]`: the nominal parameters of SPEC §1 (what the controllers know).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// `robot.m_g`: platform mass mG, kg.
    pub m_g: f64,
    /// `robot.m_w`: wheel mass mw, kg.
    pub m_w: f64,
    /// `robot.i_g`: platform yaw inertia IG, kg·m².
    pub i_g: f64,
    /// `robot.i_w`: wheel spin inertia Iw, kg·m².
    pub i_w: f64,
    /// `robot.i_d`: wheel diametral inertia ID, kg·m².
    pub i_d: f64,
    /// `robot.a`: distance from M to the centre of mass G, m.
    pub a: f64,
    /// `robot.b`: half the track width, m.
    pub b: f64,
    /// `robot.r`: wheel radius, m.
    pub r: f64,
    /// `robot.torque_limit_nm`: the motors' symmetric wheel-torque limit, N·m; absent = none
    /// (the paper's cases). The plant applies no more than it, as a motor would; both loops
    /// read this one value: the velocity loop saturates its command and feeds its observer the
    /// torque applied, the position loop asks for no more acceleration than it gives.
    /// `robot.torque_limit_nm` is accepted as its old spelling.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limit_nm: Option<f64>,
}

impl Default for RobotParams {
    /// SPEC §1's nominal robot ([`paths::check::Robot::NOMINAL`]), no torque limit.
    fn default() -> Self {
        let paths::check::Robot {
            m_g,
            m_w,
            i_g,
            i_w,
            i_d,
            a,
            b,
            r,
        } = paths::check::Robot::NOMINAL;
        RobotParams {
            m_g,
            m_w,
            i_g,
            i_w,
            i_d,
            a,
            b,
            r,
            torque_limit_nm: None,
        }
    }
}

impl RobotParams {
    /// Its masses, inertias and geometry as SPEC §1's dynamics and §8's check take them.
    pub fn body(&self) -> paths::check::Robot {
        paths::check::Robot {
            m_g: self.m_g,
            m_w: self.m_w,
            i_g: self.i_g,
            i_w: self.i_w,
            i_d: self.i_d,
            a: self.a,
            b: self.b,
            r: self.r,
        }
    }

    /// The same robot with every mass and inertia multiplied by `1 + uncertainty` (SPEC §2);
    /// geometry (a, b, r) is unchanged.
    pub fn with_mass_scale(self, uncertainty: f64) -> Self {
        let k = 1.0 + uncertainty;
        RobotParams {
            m_g: self.m_g * k,
            m_w: self.m_w * k,
            i_g: self.i_g * k,
            i_w: self.i_w * k,
            i_d: self.i_d * k,
            ..self
        }
    }

    /// Masses, inertias and geometry: positive (`a` may be 0).
    pub(super) fn ranges(&self) -> [RangeCheck; 8] {
        [
            ("robot.m_g", self.m_g, Range::Positive),
            ("robot.m_w", self.m_w, Range::Positive),
            ("robot.i_g", self.i_g, Range::Positive),
            ("robot.i_w", self.i_w, Range::Positive),
            ("robot.i_d", self.i_d, Range::Positive),
            ("robot.a", self.a, Range::NonNegative),
            ("robot.b", self.b, Range::Positive),
            ("robot.r", self.r, Range::Positive),
        ]
    }

    /// `robot.torque_limit_nm`, when given, is positive (checked after every other range).
    pub(super) fn torque_limit_range(&self) -> Option<RangeCheck> {
        self.torque_limit_nm
            .map(|l| ("robot.torque_limit_nm", l, Range::Positive))
    }
}

/// The actuators as every component sees them, resolved from `[robot]` by [`Config::actuator`]
/// (the one place the torque limit is read from the configuration; the plant, both loops,
/// the fault campaign and the path check all take it from here).
///
/// [`Config::actuator`]: super::Config::actuator
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// The motors' symmetric wheel-torque limit, N·m (`robot.torque_limit_nm`, validated
    /// positive and finite); `None`: no limit.
    pub torque_limit_nm: Option<f64>,
}

impl Actuator {
    /// The most torque a motor gives, N·m: the limit, or +∞ without one.
    pub fn max_torque_nm(&self) -> f64 {
        self.torque_limit_nm.unwrap_or(f64::INFINITY)
    }
}

impl super::Config {
    /// The actuators of this configuration (see [`Actuator`]): read the torque limit here,
    /// never from `robot.torque_limit_nm` directly.
    pub fn actuator(&self) -> Actuator {
        Actuator {
            torque_limit_nm: self.robot.torque_limit_nm,
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, Boundary, Fixture};
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(robot.m_g: 1e-9, 0.0),
        edge!(robot.a: 0.0, -1e-9),
        edge!(robot.torque_limit_nm: Some(1e-9), Some(f64::NAN)),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[robot]\nm_g = 0.0\n",
            "x.toml: robot.m_g: must be > 0, got 0",
        ),
        (
            "[robot]\na = -0.1\n",
            "x.toml: robot.a: must be >= 0, got -0.1",
        ),
        (
            "[robot]\ntorque_limit_nm = inf\n",
            "x.toml: robot.torque_limit_nm: must be a finite number, got inf",
        ),
        (
            "[controller]\ntorque_limit_nm = 0.0\n",
            "x.toml: robot.torque_limit_nm: must be > 0, got 0",
        ),
    ];

    /// SPEC §2's uncertainty: masses and inertias × (1 + u), geometry unchanged.
    #[test]
    fn mass_scale_scales_masses_and_inertias_only() {
        let p = RobotParams::default();
        let q = p.with_mass_scale(0.2);
        assert_eq!(
            [q.m_g, q.m_w, q.i_g, q.i_w, q.i_d],
            [10.0 * 1.2, 2.0 * 1.2, 4.0 * 1.2, 0.1 * 1.2, 0.05 * 1.2]
        );
        assert_eq!((q.a, q.b, q.r), (p.a, p.b, p.r));
        let q = p.with_mass_scale(-0.5);
        assert_eq!(q.m_g, 5.0);
    }
}
