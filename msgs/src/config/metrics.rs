//! `[metrics]`: how a run is scored (definitions in REPRODUCTION.md).

use super::{Range, RangeCheck};
use serde::{Deserialize, Serialize};

/// `[metrics]`: how a run is scored (definitions in REPRODUCTION.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// `metrics.settle_band_m`: settling time = first time after which |D − M| stays below
    /// this, m.
    pub settle_band_m: f64,
    /// `metrics.crossing_hysteresis_m`: an error component counts as crossing zero when it goes
    /// from below −h to above +h or back, m.
    pub crossing_hysteresis_m: f64,
    /// `metrics.divergence_bound_m`: a run whose |D − M| exceeds this is stopped as diverged, m.
    pub divergence_bound_m: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            settle_band_m: 0.02,
            crossing_hysteresis_m: 0.001,
            divergence_bound_m: 10.0,
        }
    }
}

impl MetricsConfig {
    /// The band and the bound positive, the hysteresis ≥ 0.
    pub(super) fn ranges(&self) -> [RangeCheck; 3] {
        [
            ("metrics.settle_band_m", self.settle_band_m, Range::Positive),
            (
                "metrics.crossing_hysteresis_m",
                self.crossing_hysteresis_m,
                Range::NonNegative,
            ),
            (
                "metrics.divergence_bound_m",
                self.divergence_bound_m,
                Range::Positive,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{check_fixtures, Fixture};

    const FIXTURES: &[Fixture] = &[
        (
            "[metrics]\nsettle_band_m = 0.0\n",
            "x.toml: metrics.settle_band_m: must be > 0, got 0",
        ),
        (
            "[metrics]\ncrossing_hysteresis_m = -0.001\n",
            "x.toml: metrics.crossing_hysteresis_m: must be >= 0, got -0.001",
        ),
        (
            "[metrics]\ndivergence_bound_m = inf\n",
            "x.toml: metrics.divergence_bound_m: must be a finite number, got inf",
        ),
    ];

    #[test]
    fn fixtures_give_their_one_line_error() {
        check_fixtures(FIXTURES);
    }
}
