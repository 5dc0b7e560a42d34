//! `[controller.dob]`: gains of the observer-based controllers (SPEC §3–§4).

use super::{invalid, Range, RangeCheck, ValidationError};
use serde::{Deserialize, Serialize};

/// `[controller.dob]`: gains of the observer-based controllers (SPEC §3–§4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct DobGains {
    /// `controller.dob.c1`: inner error decay rate C1, 1/s.
    pub c1: f64,
    /// `controller.dob.l1`: inner observer gain L1, 1/s.
    pub l1: f64,
    /// `controller.dob.c1_recover`: inner error decay rate after a gap of the velocity loop,
    /// 1/s, at least C1 (= C1: none). For five of its time constants after a warm restart the
    /// velocity error the gap left decays at this rate instead of C1, as far as the torque
    /// limit leaves room (beyond the paper: with C1 = 2 such an error took seconds to go).
    pub c1_recover: f64,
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
            c1_recover: 5.0,
            c2: 2.0,
            l2: 300.0,
        }
    }
}

impl DobGains {
    /// Every gain positive.
    pub(super) fn ranges(&self) -> [RangeCheck; 5] {
        [
            ("controller.dob.c1", self.c1, Range::Positive),
            ("controller.dob.l1", self.l1, Range::Positive),
            (
                "controller.dob.c1_recover",
                self.c1_recover,
                Range::Positive,
            ),
            ("controller.dob.c2", self.c2, Range::Positive),
            ("controller.dob.l2", self.l2, Range::Positive),
        ]
    }

    /// The recovery rate no slower than C1.
    pub(super) fn check_recovery(&self) -> Result<(), ValidationError> {
        if self.c1_recover < self.c1 {
            return Err(invalid(
                "controller.dob.c1_recover",
                format!(
                    "must be at least controller.dob.c1 ({}), got {}",
                    self.c1, self.c1_recover
                ),
            ));
        }
        Ok(())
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
            "[controller.dob]\nc1 = 5.0\nc1_recover = 4.0\n",
            "x.toml: controller.dob.c1_recover: must be at least controller.dob.c1 (5), got 4",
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
