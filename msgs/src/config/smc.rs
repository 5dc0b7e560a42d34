//! `[controller.smc]`: gains of the sliding-mode baseline (SPEC §5) and its switching function.

use super::{Range, RangeCheck};
use serde::{Deserialize, Serialize};

/// Switching function of the SMC baseline.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Switching {
    /// Pure sign function: chatters, like the paper's baseline.
    #[default]
    Sign,
    /// Boundary layer: sat(s/φ) with the `phi_*` widths.
    Saturation,
}

impl Switching {
    /// The switching function of both SMC laws: `sign(s)` (0 at 0) or `sat(s/φ)`.
    pub fn apply(self, s: f64, phi: f64) -> f64 {
        match self {
            Switching::Sign => {
                if s > 0.0 {
                    1.0
                } else if s < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Switching::Saturation => (s / phi).clamp(-1.0, 1.0),
        }
    }
}

/// `[controller.smc]`: gains of the sliding-mode baseline (SPEC §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SmcGains {
    /// `controller.smc.c_p`: outer linear reaching rate, 1/s (same role as C2).
    pub c_p: f64,
    /// `controller.smc.c_v`: inner linear reaching rate, 1/s (same role as C1).
    pub c_v: f64,
    /// `controller.smc.k_p`: outer switching gain K_p, m/s (bounds |d_p| of (22)).
    pub k_p: f64,
    /// `controller.smc.k_v`: inner switching gain K_v, rad/s² (bounds |d_v|).
    pub k_v: f64,
    /// `controller.smc.switching`: `sign` (chattering) | `saturation` (boundary layer).
    pub switching: Switching,
    /// `controller.smc.phi_p`: outer boundary-layer width, m (saturation only).
    pub phi_p: f64,
    /// `controller.smc.phi_v`: inner boundary-layer width, rad/s (saturation only).
    pub phi_v: f64,
}

impl Default for SmcGains {
    fn default() -> Self {
        SmcGains {
            c_p: 2.0,
            c_v: 50.0,
            k_p: 1.0,
            k_v: 50.0,
            switching: Switching::Sign,
            phi_p: 0.02,
            phi_v: 0.5,
        }
    }
}

impl SmcGains {
    /// The reaching rates ≥ 0, the switching gains and boundary layers positive.
    pub(super) fn ranges(&self) -> [RangeCheck; 6] {
        [
            ("controller.smc.c_p", self.c_p, Range::NonNegative),
            ("controller.smc.c_v", self.c_v, Range::NonNegative),
            ("controller.smc.k_p", self.k_p, Range::Positive),
            ("controller.smc.k_v", self.k_v, Range::Positive),
            ("controller.smc.phi_p", self.phi_p, Range::Positive),
            ("controller.smc.phi_v", self.phi_v, Range::Positive),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{check_fixtures, Fixture};
    use super::*;

    const FIXTURES: &[Fixture] = &[
        (
            "[controller.smc]\nc_v = -1.0\n",
            "x.toml: controller.smc.c_v: must be >= 0, got -1",
        ),
        (
            "[controller.smc]\nphi_p = 0.0\n",
            "x.toml: controller.smc.phi_p: must be > 0, got 0",
        ),
    ];

    #[test]
    fn fixtures_give_their_one_line_error() {
        check_fixtures(FIXTURES);
    }

    #[test]
    fn switching_functions() {
        let sign = Switching::Sign;
        assert_eq!(sign.apply(0.3, 0.5), 1.0);
        assert_eq!(sign.apply(-1e-9, 0.5), -1.0);
        assert_eq!(sign.apply(0.0, 0.5), 0.0);
        let sat = Switching::Saturation;
        assert_eq!(sat.apply(0.2, 0.5), 0.4);
        assert_eq!(sat.apply(-0.2, 0.5), -0.4);
        assert_eq!(sat.apply(3.0, 0.5), 1.0);
        assert_eq!(sat.apply(-3.0, 0.5), -1.0);
    }
}
