//! The one configuration file of the stack, shared by every process.
//!
//! Theory of operation: a TOML document is parsed into a [`toml::Table`], the command line's
//! `--set dotted.key=value` overrides are written into that table, and only then is it
//! deserialised (serde, `deny_unknown_fields` everywhere) and checked by [`Config::validate`].
//! Every error names the origin (the file, the embedded default or the `--set` that caused it) and
//! the dotted key, on one line. Parsing is pure: the caller reads the file.
//!
//! Every field has a default; the defaults are the paper's oval scenario (SPEC §6) under all of
//! SPEC §2, so an empty file is the embedded default. Units are in the key names.
//!
//! One file per section of the document, each with its struct, its defaults, its rules and
//! their tests: `scenario`, `robot`, `plant`, `rates`, `controller` (and its sub-sections
//! `dob`, `smc`, `crab`, `cusp`), `metrics`, `realtime`; `load` parses a document and applies
//! the overrides. Every public item is re-exported here: its path is `msgs::config::X`.

use serde::{Deserialize, Serialize};
use std::fmt;

mod controller;
mod crab;
mod cusp;
mod dob;
mod load;
mod metrics;
mod overrides;
mod plant;
mod rates;
mod realtime;
mod robot;
mod scenario;
mod smc;
#[cfg(test)]
mod testing;

pub use controller::{
    ControllerConfig, ControllerKind, OuterMode, DEFAULT_LAW, DEFAULT_STALE_REF_MS, PAPER_LAWS,
};
pub use crab::CrabParams;
pub use cusp::CuspParams;
pub use dob::DobGains;
pub use metrics::MetricsConfig;
pub use overrides::Override;
pub use plant::{PlantConfig, DEFAULT_TORQUE_TIMEOUT_MS};
pub use rates::{Rates, MAX_RATE_HZ};
pub use realtime::{ClockMode, LoopRt, RealtimeConfig};
pub use robot::{Actuator, RobotParams};
pub use scenario::{ScenarioConfig, ScenarioKind, MAX_TICKS};
pub use smc::{SmcGains, Switching};

/// The longest any `*_ms` timeout or interval of the configuration may be (10 minutes): every
/// one is a safety or liveness bound, and time arithmetic on them stays far from overflow.
pub const MAX_TIMEOUT_MS: u32 = 600_000;

/// Name used as the origin of the embedded default configuration.
pub const EMBEDDED: &str = "<embedded default>";

/// A configuration error: where it came from, which key, what is wrong. Displayed on one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct ConfigError {
    /// The file name, [`EMBEDDED`], or `--set KEY=VALUE` when an override caused it.
    pub origin: String,
    /// Dotted key, e.g. `plant.slip_scale`; empty when the document itself is malformed.
    pub key: String,
    /// What is wrong, on one line.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.origin.is_empty() && self.key.is_empty() {
            write!(f, "{}", self.message)
        } else if self.key.is_empty() {
            write!(f, "{}: {}", self.origin, self.message)
        } else {
            write!(f, "{}: {}: {}", self.origin, self.key, self.message)
        }
    }
}

/// A rule of [`Config::validate`] that a configuration breaks: the offending dotted key and
/// what is wrong, on one line. The loader adds the origin, making it a [`ConfigError`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct ValidationError {
    /// Dotted key, e.g. `rates.outer_hz`.
    pub key: String,
    /// What is wrong, on one line.
    pub message: String,
}

/// The error of a broken rule on `key`.
fn invalid(key: &str, message: impl Into<String>) -> ValidationError {
    ValidationError {
        key: key.to_string(),
        message: message.into(),
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[scenario]`.
    pub scenario: ScenarioConfig,
    /// `[robot]`: nominal parameters.
    pub robot: RobotParams,
    /// `[plant]`: test conditions of the emulated robot.
    pub plant: PlantConfig,
    /// `[rates]`.
    pub rates: Rates,
    /// `[controller]`.
    pub controller: ControllerConfig,
    /// `[metrics]`.
    pub metrics: MetricsConfig,
    /// `[realtime]`.
    pub realtime: RealtimeConfig,
}

impl Config {
    /// Serialises the resolved configuration as TOML (for logs and child processes).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a validated Config always serialises")
    }

    /// Checks ranges and consistency. Returns the offending dotted key and what is wrong.
    ///
    /// Each rule lives in the file of the section it guards. A configuration that breaks
    /// several rules is reported on the first one in this order: every range first (robot,
    /// plant's test conditions, controller with its sub-sections, plant's safe state, metrics,
    /// then `scenario.duration_s` and `robot.torque_limit_nm` when given), then the rules
    /// below, top to bottom.
    pub fn validate(&self) -> Result<(), ValidationError> {
        for (key, value, range) in self.ranges() {
            range.check(value).map_err(|m| invalid(key, m))?;
        }
        self.scenario.check_start_offset()?;
        self.scenario.check_path()?;
        self.controller.crab.check_max_angle()?;
        self.scenario.check_start_pose()?;
        self.controller.crab.check_flip_angle()?;
        self.controller.check_shares()?;
        self.controller.cusp.check()?;
        self.controller.dob.check_recovery()?;
        self.controller.crab.check_reverse_angle()?;
        self.rates.check()?;
        self.plant.check(&self.rates)?;
        self.controller.check_stale_ref_period(&self.rates)?;
        self.realtime.check_priorities()?;
        self.realtime.check_timeouts()?;
        check_timeout_ms("plant.torque_timeout_ms", self.plant.torque_timeout_ms)?;
        check_timeout_ms("controller.stale_ref_ms", self.controller.stale_ref_ms)?;
        self.realtime.check_budgets()?;
        self.check_run_length()
    }

    /// Every number with a range of its own, with its key and range, in the order they are
    /// checked.
    fn ranges(&self) -> Vec<RangeCheck> {
        let mut checks = Vec::new();
        checks.extend(self.robot.ranges());
        checks.extend(self.plant.model_ranges());
        checks.extend(self.controller.ranges());
        checks.extend(self.plant.safe_state_ranges());
        checks.extend(self.metrics.ranges());
        checks.extend(self.scenario.duration_range());
        checks.extend(self.robot.torque_limit_range());
        checks
    }
}

/// A number's range check: its dotted key, its value, its range.
type RangeCheck = (&'static str, f64, Range);

/// The range a number of the configuration must lie in (every one must also be finite).
#[derive(Clone, Copy)]
enum Range {
    Positive,
    NonNegative,
    AboveMinusOne,
}

impl Range {
    fn check(self, v: f64) -> Result<(), String> {
        if !v.is_finite() {
            return Err(format!("must be a finite number, got {v}"));
        }
        match self {
            Range::Positive if v <= 0.0 => Err(format!("must be > 0, got {v}")),
            Range::NonNegative if v < 0.0 => Err(format!("must be >= 0, got {v}")),
            Range::AboveMinusOne if v <= -1.0 => Err(format!("must be > -1, got {v}")),
            _ => Ok(()),
        }
    }
}

/// A `*_ms` timeout or interval: positive and at most [`MAX_TIMEOUT_MS`] (absent: no rule).
fn check_timeout_ms(key: &str, ms: Option<u32>) -> Result<(), ValidationError> {
    match ms {
        Some(0) => Err(invalid(key, "must be positive")),
        Some(ms) if ms > MAX_TIMEOUT_MS => Err(invalid(
            key,
            format!("{ms} ms is longer than the maximum, {MAX_TIMEOUT_MS} ms"),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::testing::{fixture_key, key_literals, rule_code, SECTIONS};
    use super::*;

    #[test]
    fn empty_document_is_the_default() {
        let c = Config::from_toml_str("", EMBEDDED, &[]).unwrap();
        assert_eq!(c, Config::default());
        assert_eq!(c.ticks(), 20_000);
        assert_eq!(c.rates.outer_every(), 4);
    }

    #[test]
    fn resolved_config_round_trips() {
        let c = Config::default();
        let back = Config::from_toml_str(&c.to_toml(), EMBEDDED, &[]).unwrap();
        assert_eq!(c, back);
    }

    /// A configuration far from the default survives `to_toml` and back (the children get
    /// theirs this way): every section, optional keys set.
    #[test]
    fn non_default_config_round_trips() {
        let mut c = Config::default();
        c.scenario.path = "heart".into();
        c.scenario.duration_s = Some(12.5);
        c.robot.m_g = 11.0;
        c.plant.torque_timeout_ms = Some(7);
        c.rates.inner_hz = 500;
        c.controller.kind = ControllerKind::Smc;
        c.controller.outer_mode = OuterMode::Crab;
        c.robot.torque_limit_nm = Some(3.5);
        c.controller.smc.switching = Switching::Saturation;
        c.metrics.settle_band_m = 0.03;
        c.realtime.inner.cpu = Some(1);
        c.realtime.allow_lag = true;
        assert_eq!(c.validate(), Ok(()));
        let text = c.to_toml();
        assert!(text.contains("heart") && text.contains("crab"), "{text}");
        assert_eq!(Config::from_toml_str(&text, EMBEDDED, &[]).unwrap(), c);
    }

    /// The three ranges, at their edges and on non-finite values, with the message naming the
    /// value.
    #[test]
    fn ranges_reject_exactly_their_complement() {
        for r in [Range::Positive, Range::NonNegative, Range::AboveMinusOne] {
            for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                assert!(r.check(v).unwrap_err().contains("finite"));
            }
            assert_eq!(r.check(1.0), Ok(()));
        }
        assert_eq!(Range::Positive.check(1e-300), Ok(()));
        assert_eq!(Range::Positive.check(0.0), Err("must be > 0, got 0".into()));
        assert!(Range::Positive.check(-1.0).is_err());
        assert_eq!(Range::NonNegative.check(0.0), Ok(()));
        assert_eq!(
            Range::NonNegative.check(-0.5),
            Err("must be >= 0, got -0.5".into())
        );
        assert_eq!(Range::AboveMinusOne.check(-0.5), Ok(()));
        assert_eq!(
            Range::AboveMinusOne.check(-1.0),
            Err("must be > -1, got -1".into())
        );
        assert!(Range::AboveMinusOne.check(-2.0).is_err());
    }

    #[test]
    fn error_display_is_one_line_with_or_without_a_key() {
        let e = ConfigError {
            origin: "f.toml".into(),
            key: "plant.slip_scale".into(),
            message: "must be >= 0, got -1".into(),
        };
        assert_eq!(
            e.to_string(),
            "f.toml: plant.slip_scale: must be >= 0, got -1"
        );
        let e = ConfigError {
            key: String::new(),
            ..e
        };
        assert_eq!(e.to_string(), "f.toml: must be >= 0, got -1");
        // A TOML syntax error: no key, the document named, the parser's message on one line.
        let e = Config::from_toml_str("[plant\nslip_scale = 1\n", "bad.toml", &[]).unwrap_err();
        assert_eq!((e.origin.as_str(), e.key.as_str()), ("bad.toml", ""));
        assert!(!e.message.is_empty() && !e.message.contains('\n'), "{e}");
        assert_eq!(super::load::one_line("a\n  b\tc "), "a b c");
        let v = invalid("rates.outer_hz", "must be a positive rate in Hz");
        assert_eq!(
            v.to_string(),
            "rates.outer_hz: must be a positive rate in Hz"
        );
    }

    #[test]
    fn timeouts_are_positive_and_at_most_the_maximum() {
        assert_eq!(check_timeout_ms("k.x_ms", None), Ok(()));
        assert_eq!(check_timeout_ms("k.x_ms", Some(1)), Ok(()));
        assert_eq!(check_timeout_ms("k.x_ms", Some(MAX_TIMEOUT_MS)), Ok(()));
        assert_eq!(
            check_timeout_ms("k.x_ms", Some(0)),
            Err(invalid("k.x_ms", "must be positive"))
        );
        assert_eq!(
            check_timeout_ms("k.x_ms", Some(MAX_TIMEOUT_MS + 1)),
            Err(invalid(
                "k.x_ms",
                "600001 ms is longer than the maximum, 600000 ms"
            ))
        );
    }

    /// Each section's rules draw each line where its boundary cases say (the last value
    /// accepted passes, the first rejected fails on that key), and each of its TOML fixtures
    /// gives its one-line error. The cases live beside the rules, in the section's file.
    #[test]
    fn every_sections_boundaries_and_fixtures_hold() {
        for s in testing::SECTIONS {
            testing::check_boundaries(s.boundaries);
            testing::check_fixtures(s.fixtures);
        }
    }

    /// Every rule of `Config::validate` has a fixture that trips it: every range-checked key is
    /// tripped here by `-1` (which every range rejects), and every key a section's file names
    /// outside its ranges and its tests is a key (or the prefix of the keys) of that section's
    /// boundary cases and of its TOML fixtures. A new rule without both fails this test.
    #[test]
    fn every_validate_rule_has_a_fixture() {
        let mut all = Config::default();
        all.scenario.duration_s = Some(1.0);
        all.robot.torque_limit_nm = Some(1.0);
        let ranged = all.ranges();
        assert_eq!(ranged.len(), 63);
        for (key, _, _) in ranged {
            let o = Override {
                key: key.to_string(),
                value: "-1".into(),
            };
            let e = Config::from_toml_str("", "x.toml", &[o]).expect_err(key);
            assert_eq!(e.key, key, "{e}");
        }
        let covered = |k: &str, keys: Vec<&str>| {
            keys.iter()
                .any(|f| *f == k || f.starts_with(&format!("{k}.")))
        };
        let mut n = 0;
        for s in SECTIONS {
            for key in key_literals(&rule_code(s.source)) {
                n += 1;
                let boundary = s.boundaries.iter().map(|b| b.0).collect();
                assert!(covered(&key, boundary), "{}: {key}: no boundary", s.name);
                let toml = s.fixtures.iter().map(|f| fixture_key(f.1)).collect();
                assert!(covered(&key, toml), "{}: {key}: no fixture", s.name);
            }
        }
        assert!(n >= 25, "the scan found only {n} rule keys");
    }
}
