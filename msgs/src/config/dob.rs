//! `[controller.dob]`: gains of the observer-based controllers (SPEC §3–§4).

use super::{Range, RangeCheck};
use serde::{Deserialize, Serialize};

/// `[controller.dob]`: gains of the observer-based controllers (SPEC §3–§4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DobGains {
    /// `controller.dob.c1`: inner error decay rate C1, 1/s.
    pub c1: f64,
    /// `controller.dob.l1`: inner observer gain L1, 1/s.
    pub l1: f64,
    /// `controller.dob.c2`: outer error decay rate C2, 1/s.
    pub c2: f64,
    /// `controller.dob.l2`: outer observer gain L2, 1/s.
    pub l2: f64,
}

impl Default for DobGains {
    fn default() -> Self {
        DobGains {
            c1: 2.0,
            l1: 200.0,
            c2: 2.0,
            l2: 300.0,
        }
    }
}

impl DobGains {
    /// Every gain positive.
    pub(super) fn ranges(&self) -> [RangeCheck; 4] {
        [
            ("controller.dob.c1", self.c1, Range::Positive),
            ("controller.dob.l1", self.l1, Range::Positive),
            ("controller.dob.c2", self.c2, Range::Positive),
            ("controller.dob.l2", self.l2, Range::Positive),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{check_fixtures, Fixture};

    const FIXTURES: &[Fixture] = &[
        (
            "[controller.dob]\nc1 = 0.0\n",
            "x.toml: controller.dob.c1: must be > 0, got 0",
        ),
        (
            "[controller.dob]\nl2 = -300.0\n",
            "x.toml: controller.dob.l2: must be > 0, got -300",
        ),
        (
            "[controller.dob]\nl1 = nan\n",
            "x.toml: controller.dob.l1: must be a finite number, got NaN",
        ),
    ];

    #[test]
    fn fixtures_give_their_one_line_error() {
        check_fixtures(FIXTURES);
    }
}
