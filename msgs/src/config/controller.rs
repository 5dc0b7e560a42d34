//! `[controller]`: which laws run and how; its typed sub-sections are in `dob`, `smc`, `crab`
//! and `cusp`, every other sub-table is a law's own section (`controller.laws`).

use super::overrides::Override;
use super::rates::period_ms;
use super::{invalid, Config, Range, RangeCheck, Rates, ValidationError};
use super::{CrabParams, CuspParams, DobGains, SmcGains};
use serde::{Deserialize, Serialize};

/// The velocity loop's stale-reference limit when `controller.stale_ref_ms` is absent (and two
/// outer periods are shorter), ms.
pub const DEFAULT_STALE_REF_MS: u32 = 50;

/// The default position law (`controller.law`).
pub const DEFAULT_LAW: &str = "slip";

/// The laws of the paper's family, named by their outer mode (and `smc`): giving one sets
/// `controller.kind` and `controller.outer_mode` to match.
pub const PAPER_LAWS: [&str; 4] = ["crab", "lookahead", "switch", "smc"];

/// The typed sub-tables of `[controller]`; any other sub-table is a law's own section.
const CONTROLLER_TABLES: [&str; 5] = ["dob", "smc", "crab", "cusp", "laws"];

/// Which controller pair runs: the paper's observer-based one or the SMC baseline (SPEC §5).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Disturbance-observer controllers (16)–(27).
    #[default]
    Dob,
    /// Sliding-mode baseline (SPEC §5).
    Smc,
}

impl ControllerKind {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Dob => "dob",
            ControllerKind::Smc => "smc",
        }
    }
}

/// How the outer loop avoids the singularity of h (SPEC §4, correction §7.3).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum OuterMode {
    /// Control a point P at `lookahead_m` ahead of M, with the reference advanced by the same.
    #[default]
    Lookahead,
    /// Closest reading of (28): |e_p1| < γ is replaced by sign(e_p1)·γ inside h.
    Switch,
    /// Beyond the paper (SPEC §4): `lookahead` with the advance rotated by the estimated crab
    /// angle, so that M itself (not only P) tracks D under lateral slip.
    Crab,
}

impl OuterMode {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            OuterMode::Lookahead => "lookahead",
            OuterMode::Switch => "switch",
            OuterMode::Crab => "crab",
        }
    }
}

/// `[controller]`: which laws run and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// `controller.law`: the position law, a name in `outer_loop::law::LAWS`: `slip` (the
    /// default, beyond the paper), `pid` (the worked example of docs/WRITE_A_CONTROLLER.md),
    /// or one of the paper's family `crab` | `lookahead` | `switch` | `smc` (these set
    /// `kind` and `outer_mode` to match). A document or `--set` that gives `kind` or
    /// `outer_mode` but not `law` selects the paper's family: `smc` for kind `smc`, else the
    /// outer mode.
    pub law: String,
    /// `[controller.<law>]`: each law's own section, parsed and validated by the law (an
    /// unknown key is an error naming it). Every sub-table of `[controller]` that is not one of
    /// the typed ones below lands here.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    #[schemars(skip)]
    pub laws: std::collections::BTreeMap<String, toml::Table>,
    /// `controller.kind`: the velocity law, `dob` | `smc`.
    pub kind: ControllerKind,
    /// `controller.velocity_law`: a velocity law of `inner_loop::law::VELOCITY_LAWS` by name,
    /// in place of `kind`'s (absent: `kind`'s, `dob` or `smc`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_law: Option<String>,
    /// `controller.outer_mode`: `crab` (default, beyond the paper) | `lookahead` (the paper's,
    /// as corrected) | `switch` (SPEC §4).
    pub outer_mode: OuterMode,
    /// `controller.lookahead_m`: look-ahead distance l, m (lookahead mode).
    pub lookahead_m: f64,
    /// `controller.advance_min_speed_mps`: v0 of the reference advance
    /// `D' = D + l·ẋ_D / max(|ẋ_D|, v0)`, m/s.
    pub advance_min_speed_mps: f64,
    /// `controller.switch_gamma_m`: γ of the switch mode, m.
    pub switch_gamma_m: f64,
    /// `controller.h_floor_m`: in lookahead mode, |e_p1| inside h is kept ≥ this (sign kept),
    /// a guard against the singularity when P runs more than l ahead of D', m.
    pub h_floor_m: f64,
    /// `controller.accel_share`: with a torque limit, the position loop changes v_d no faster
    /// than `accel_share · torque_limit_nm / λ_max(M)` (rad/s²: the wheel acceleration that
    /// share of the torque gives; the rest is left for the disturbances), in (0, 1].
    pub accel_share: f64,
    /// `controller.hold_share`: with a torque limit, the position loop scales v_d down (both
    /// wheels alike) where the torque B v + C η̇ of (2) needed to hold it would exceed this
    /// share of the limit (`outer_loop::governor`), in (0, 1].
    pub hold_share: f64,
    /// `controller.hold_filter_s`: time constant of the governor's low-pass on the slip yaw
    /// rate and the lateral velocity measured from the poses, s.
    pub hold_filter_s: f64,
    /// `controller.approach_error_m`: with a torque limit, the DOB position law's C2·e_P term
    /// uses e_P clipped to this length, m: far off track the law asks for an approach at
    /// C2 times this, not for the yaw rate C2·|e_P|/l that a large error gives.
    pub approach_error_m: f64,
    /// `controller.stale_ref_ms`: in realtime, the inner loop holds v_d = 0 when the newest
    /// velocity reference answers a state older than this (simulated time), ms; at least one
    /// outer period. Absent: [`DEFAULT_STALE_REF_MS`] or two outer periods, whichever is longer
    /// ([`Config::stale_ref_ticks`]).
    pub stale_ref_ms: Option<u32>,
    /// `[controller.dob]`.
    pub dob: DobGains,
    /// `[controller.smc]`.
    pub smc: SmcGains,
    /// `[controller.crab]`.
    pub crab: CrabParams,
    /// `[controller.cusp]`.
    pub cusp: CuspParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            law: DEFAULT_LAW.into(),
            velocity_law: None,
            laws: std::collections::BTreeMap::new(),
            kind: ControllerKind::Dob,
            outer_mode: OuterMode::Crab,
            lookahead_m: 0.1,
            advance_min_speed_mps: 0.2,
            switch_gamma_m: 0.05,
            h_floor_m: 0.05,
            accel_share: 0.9,
            hold_share: 0.6,
            hold_filter_s: 0.05,
            approach_error_m: 0.25,
            stale_ref_ms: None,
            dob: DobGains::default(),
            smc: SmcGains::default(),
            crab: CrabParams::default(),
            cusp: CuspParams::default(),
        }
    }
}

impl ControllerConfig {
    /// The outer law's geometry, the sub-sections' numbers, then the torque-limit shares and
    /// filters, in this order.
    pub(super) fn ranges(&self) -> Vec<RangeCheck> {
        let mut checks = vec![
            ("controller.lookahead_m", self.lookahead_m, Range::Positive),
            (
                "controller.advance_min_speed_mps",
                self.advance_min_speed_mps,
                Range::Positive,
            ),
            ("controller.h_floor_m", self.h_floor_m, Range::Positive),
            (
                "controller.switch_gamma_m",
                self.switch_gamma_m,
                Range::Positive,
            ),
        ];
        checks.extend(self.dob.ranges());
        checks.extend(self.smc.ranges());
        checks.extend(self.crab.ranges());
        checks.extend(self.cusp.ranges());
        checks.extend([
            ("controller.accel_share", self.accel_share, Range::Positive),
            ("controller.hold_share", self.hold_share, Range::Positive),
            (
                "controller.hold_filter_s",
                self.hold_filter_s,
                Range::Positive,
            ),
            (
                "controller.approach_error_m",
                self.approach_error_m,
                Range::Positive,
            ),
        ]);
        checks
    }

    /// The shares of the torque limit are at most 1 (`controller.cusp.torque_share` is checked
    /// next, by [`CuspParams`]).
    pub(super) fn check_shares(&self) -> Result<(), ValidationError> {
        share_at_most_one("controller.accel_share", self.accel_share)?;
        share_at_most_one("controller.hold_share", self.hold_share)
    }

    /// A stale-reference limit of at least one outer period (its bound,
    /// [`super::MAX_TIMEOUT_MS`], is checked with the other timeouts).
    pub(super) fn check_stale_ref_period(&self, r: &Rates) -> Result<(), ValidationError> {
        if let Some(ms) = self.stale_ref_ms {
            if (ms as f64) < period_ms(r.outer_hz) {
                return Err(invalid(
                    "controller.stale_ref_ms",
                    format!(
                        "{ms} ms is shorter than one outer period ({} ms at rates.outer_hz = {} Hz)",
                        period_ms(r.outer_hz),
                        r.outer_hz
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// A share of the torque limit is at most 1 (its range, > 0, is checked with the others).
pub(super) fn share_at_most_one(key: &str, share: f64) -> Result<(), ValidationError> {
    if share > 1.0 {
        return Err(invalid(key, format!("must be at most 1, got {share}")));
    }
    Ok(())
}

/// `[controller]`: moves every sub-table that is not a typed one into `controller.laws` (the
/// laws' own sections), and settles `controller.law` against `kind` / `outer_mode`: an
/// override of `kind` or `outer_mode` without one of `law` selects the paper's family, as does
/// a document that gives `kind` or `outer_mode` but no `law`; a paper law sets the two to
/// match.
pub(super) fn select_law(table: &mut toml::Table, overrides: &[Override]) {
    let ctl = table
        .entry("controller".to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let toml::Value::Table(ctl) = ctl else {
        return;
    };
    let sections: Vec<String> = ctl
        .iter()
        .filter(|(k, v)| v.is_table() && !CONTROLLER_TABLES.contains(&k.as_str()))
        .map(|(k, _)| k.clone())
        .collect();
    for name in sections {
        if let Some(v) = ctl.remove(&name) {
            let laws = ctl
                .entry("laws".to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let toml::Value::Table(laws) = laws {
                laws.insert(name, v);
            }
        }
    }
    let given = |k: &str| overrides.iter().any(|o| o.key == format!("controller.{k}"));
    if (given("kind") || given("outer_mode")) && !given("law") {
        ctl.remove("law");
    }
    let text = |v: Option<&toml::Value>| v.and_then(|v| v.as_str()).map(str::to_string);
    if !ctl.contains_key("law") && (ctl.contains_key("kind") || ctl.contains_key("outer_mode")) {
        // Derived from them: `kind` and `outer_mode` stay as given (and are validated as such).
        let law = match text(ctl.get("kind")).as_deref() {
            Some("smc") => "smc".to_string(),
            _ => text(ctl.get("outer_mode")).unwrap_or_else(|| "crab".into()),
        };
        ctl.insert("law".into(), toml::Value::String(law));
        return;
    }
    match text(ctl.get("law")).as_deref() {
        Some("smc") => {
            ctl.insert("kind".into(), toml::Value::String("smc".into()));
        }
        Some(mode @ ("crab" | "lookahead" | "switch")) => {
            ctl.insert("kind".into(), toml::Value::String("dob".into()));
            ctl.insert("outer_mode".into(), toml::Value::String(mode.into()));
        }
        _ => {}
    }
}

impl Config {
    /// The stale-reference limit in plant ticks: `controller.stale_ref_ms`, or when absent
    /// [`DEFAULT_STALE_REF_MS`] or two outer periods, whichever is longer.
    pub fn stale_ref_ticks(&self) -> u64 {
        let s = crate::schedule::Schedule::new(&self.rates);
        match self.controller.stale_ref_ms {
            Some(ms) => s.ms_to_ticks(ms),
            None => s.ms_to_ticks(DEFAULT_STALE_REF_MS).max(2 * s.outer_every()),
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, serde_name, Boundary, Fixture};
    use super::super::MAX_TIMEOUT_MS;
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(controller.accel_share: 1.0, 1.0 + 1e-9),
        edge!(controller.hold_share: 1.0, 1.0 + 1e-9),
        edge!(controller.hold_share: 1e-9, 0.0),
        edge!(controller.hold_filter_s: 1e-9, 0.0),
        edge!(controller.approach_error_m: 1e-9, -1e-9),
        edge!(controller.stale_ref_ms: Some(4), Some(3)),
        edge!(controller.stale_ref_ms: Some(MAX_TIMEOUT_MS), Some(u32::MAX)),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[controller]\nlookahead_m = 0.0\n",
            "x.toml: controller.lookahead_m: must be > 0, got 0",
        ),
        (
            "[controller]\naccel_share = 1.5\n",
            "x.toml: controller.accel_share: must be at most 1, got 1.5",
        ),
        (
            "[controller]\nhold_share = 2\n",
            "x.toml: controller.hold_share: must be at most 1, got 2",
        ),
        (
            "[controller]\nstale_ref_ms = 3\n",
            "x.toml: controller.stale_ref_ms: 3 ms is shorter than one outer period (4 ms at \
             rates.outer_hz = 250 Hz)",
        ),
        (
            "[controller]\nstale_ref_ms = 600001\n",
            "x.toml: controller.stale_ref_ms: 600001 ms is longer than the maximum, 600000 ms",
        ),
    ];

    /// `name()` is the spelling of the config file (serde's), for every variant.
    #[test]
    fn names_are_the_config_file_spelling() {
        for k in [ControllerKind::Dob, ControllerKind::Smc] {
            assert_eq!(k.name(), serde_name(k));
        }
        for k in [OuterMode::Lookahead, OuterMode::Switch, OuterMode::Crab] {
            assert_eq!(k.name(), serde_name(k));
        }
    }

    #[test]
    fn stale_ref_defaults_to_50_ms_or_two_outer_periods() {
        let mut c = Config::default();
        assert_eq!(c.stale_ref_ticks(), 50);
        c.rates.outer_hz = 10;
        assert_eq!(c.stale_ref_ticks(), 200, "two outer periods of 100 ms");
        c.controller.stale_ref_ms = Some(30);
        assert_eq!(c.stale_ref_ticks(), 30);
    }
}
