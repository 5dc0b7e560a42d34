//! `[realtime]`: process set-up of `supervisor run` (ignored by `supervisor sim`), and the clock
//! of a multi-process run.

use super::{check_timeout_ms, invalid, Config, ValidationError};
use serde::{Deserialize, Serialize};

/// Clock of a multi-process run (DESIGN "Two clocks").
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// Wall-clock time, loops at their rates.
    #[default]
    Realtime,
    /// Simulated time; every hand-off is waited for; deterministic.
    Lockstep,
}

impl ClockMode {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        }
    }
}

/// Real-time settings of one loop process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LoopRt {
    /// SCHED_FIFO priority 1..=99; 0 = stay at normal (SCHED_OTHER) priority.
    pub priority: u8,
    /// CPU to pin the loop thread to; absent = no affinity.
    pub cpu: Option<usize>,
    /// The loop's deadline budget, µs: a cycle misses its deadline when its start lateness plus
    /// its compute time exceed it; absent = the loop's period.
    pub budget_us: Option<u32>,
}

impl Default for LoopRt {
    fn default() -> Self {
        LoopRt {
            priority: 80,
            cpu: None,
            budget_us: None,
        }
    }
}

/// `[realtime]`: process set-up of `supervisor run` (ignored by `supervisor sim`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeConfig {
    /// `realtime.plant.priority`, `realtime.plant.cpu`.
    pub plant: LoopRt,
    /// `realtime.inner.priority`, `realtime.inner.cpu`.
    pub inner: LoopRt,
    /// `realtime.outer.priority`, `realtime.outer.cpu`.
    pub outer: LoopRt,
    /// `realtime.mlockall`: lock all pages of the loop processes in memory.
    pub mlockall: bool,
    /// `realtime.heartbeat_timeout_ms`: a child whose messages stop for this long is declared
    /// dead by the supervisor, ms.
    pub heartbeat_timeout_ms: u32,
    /// `realtime.startup_timeout_ms`: how long the supervisor waits for all children to be
    /// ready, ms.
    pub startup_timeout_ms: u32,
    /// `realtime.gap_event_ms`: a loop that steps more than this late on its own period, or on
    /// an input older than this, has lived through a gap: the supervisor logs a `gap` event
    /// with its duration, ms.
    pub gap_event_ms: u32,
    /// `realtime.supervisor.priority` (SCHED_FIFO, 0 = normal): the supervisor's watchdog
    /// thread, which puts the plant in its safe state as soon as a loop dies; `.cpu` pins it.
    pub supervisor: LoopRt,
    /// `realtime.max_lag_ms`: when the plant falls further behind real time than this (its
    /// tick k published later than start + k·period + this), the supervisor says so and the
    /// run fails, unless `allow_lag`, ms.
    pub max_lag_ms: u32,
    /// `realtime.allow_lag`: only warn (once) when the plant falls behind `max_lag_ms`.
    pub allow_lag: bool,
}

impl Default for RealtimeConfig {
    fn default() -> Self {
        RealtimeConfig {
            plant: LoopRt {
                priority: 80,
                cpu: None,
                budget_us: None,
            },
            inner: LoopRt {
                priority: 79,
                cpu: None,
                budget_us: None,
            },
            outer: LoopRt {
                priority: 70,
                cpu: None,
                budget_us: None,
            },
            mlockall: true,
            heartbeat_timeout_ms: 500,
            startup_timeout_ms: 10_000,
            gap_event_ms: 5,
            max_lag_ms: 1000,
            allow_lag: false,
            supervisor: LoopRt {
                priority: 60,
                cpu: None,
                budget_us: None,
            },
        }
    }
}

impl RealtimeConfig {
    /// The four threads' `(key, settings)`, in the order their rules are checked.
    fn threads(&self) -> [(&'static str, LoopRt); 4] {
        [
            ("realtime.plant", self.plant),
            ("realtime.inner", self.inner),
            ("realtime.outer", self.outer),
            ("realtime.supervisor", self.supervisor),
        ]
    }

    /// Every SCHED_FIFO priority in 0..=99.
    pub(super) fn check_priorities(&self) -> Result<(), ValidationError> {
        for (key, rt) in self.threads() {
            if rt.priority > 99 {
                return Err(invalid(
                    &format!("{key}.priority"),
                    format!("{} is outside 0..=99", rt.priority),
                ));
            }
        }
        Ok(())
    }

    /// The supervisor's timeouts and intervals: positive and at most
    /// [`super::MAX_TIMEOUT_MS`].
    pub(super) fn check_timeouts(&self) -> Result<(), ValidationError> {
        check_timeout_ms(
            "realtime.heartbeat_timeout_ms",
            Some(self.heartbeat_timeout_ms),
        )?;
        check_timeout_ms("realtime.startup_timeout_ms", Some(self.startup_timeout_ms))?;
        check_timeout_ms("realtime.gap_event_ms", Some(self.gap_event_ms))?;
        check_timeout_ms("realtime.max_lag_ms", Some(self.max_lag_ms))
    }

    /// The loops' deadline budgets, when given, are positive (the supervisor has none).
    pub(super) fn check_budgets(&self) -> Result<(), ValidationError> {
        for (key, rt) in &self.threads()[..3] {
            if rt.budget_us == Some(0) {
                return Err(invalid(&format!("{key}.budget_us"), "must be positive"));
            }
        }
        Ok(())
    }
}

impl Config {
    /// The deadline budgets of plant, inner loop and outer loop, ns: `realtime.<loop>.budget_us`
    /// or the loop's period (its one rounding, [`crate::schedule::Rates::period_ns`]).
    pub fn budgets_ns(&self) -> [u64; 3] {
        let r = &self.rates;
        let rt = &self.realtime;
        let b = |l: &LoopRt, hz: u32| match l.budget_us {
            Some(us) => us as u64 * 1000,
            None => crate::schedule::Rates::period_ns(hz),
        };
        [
            b(&rt.plant, r.plant_hz),
            b(&rt.inner, r.inner_hz),
            b(&rt.outer, r.outer_hz),
        ]
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::testing::{edge, serde_name, Boundary, Fixture};
    use super::super::MAX_TIMEOUT_MS;
    use super::*;

    pub(crate) const BOUNDARIES: &[Boundary] = &[
        edge!(realtime.inner.priority: 99, 100),
        edge!(realtime.supervisor.priority: 99, 100),
        edge!(realtime.plant.priority: 99, 100),
        edge!(realtime.heartbeat_timeout_ms: 1, 0),
        edge!(realtime.heartbeat_timeout_ms: MAX_TIMEOUT_MS, MAX_TIMEOUT_MS + 1),
        edge!(realtime.startup_timeout_ms: MAX_TIMEOUT_MS, MAX_TIMEOUT_MS + 1),
        edge!(realtime.startup_timeout_ms: 1, 0),
        edge!(realtime.gap_event_ms: MAX_TIMEOUT_MS, MAX_TIMEOUT_MS + 1),
        edge!(realtime.gap_event_ms: 1, 0),
        edge!(realtime.max_lag_ms: MAX_TIMEOUT_MS, MAX_TIMEOUT_MS + 1),
        edge!(realtime.max_lag_ms: 1, 0),
        edge!(realtime.outer.budget_us: Some(1), Some(0)),
    ];

    pub(crate) const FIXTURES: &[Fixture] = &[
        (
            "[realtime.plant]\npriority = 100\n",
            "x.toml: realtime.plant.priority: 100 is outside 0..=99",
        ),
        (
            "[realtime.inner]\npriority = 255\n",
            "x.toml: realtime.inner.priority: 255 is outside 0..=99",
        ),
        (
            "[realtime.outer]\npriority = 120\n",
            "x.toml: realtime.outer.priority: 120 is outside 0..=99",
        ),
        (
            "[realtime.supervisor]\npriority = 100\n",
            "x.toml: realtime.supervisor.priority: 100 is outside 0..=99",
        ),
        (
            "[realtime]\nheartbeat_timeout_ms = 0\n",
            "x.toml: realtime.heartbeat_timeout_ms: must be positive",
        ),
        (
            "[realtime]\nstartup_timeout_ms = 600001\n",
            "x.toml: realtime.startup_timeout_ms: 600001 ms is longer than the maximum, 600000 ms",
        ),
        (
            "[realtime]\ngap_event_ms = 0\n",
            "x.toml: realtime.gap_event_ms: must be positive",
        ),
        (
            "[realtime]\nmax_lag_ms = 700000\n",
            "x.toml: realtime.max_lag_ms: 700000 ms is longer than the maximum, 600000 ms",
        ),
        (
            "[realtime.plant]\nbudget_us = 0\n",
            "x.toml: realtime.plant.budget_us: must be positive",
        ),
        (
            "[realtime.inner]\nbudget_us = 0\n",
            "x.toml: realtime.inner.budget_us: must be positive",
        ),
        (
            "[realtime.outer]\nbudget_us = 0\n",
            "x.toml: realtime.outer.budget_us: must be positive",
        ),
    ];

    /// The supervisor's budget is not a rule: it has none (its thread is not a loop).
    #[test]
    fn only_the_loops_have_budgets() {
        let mut c = Config::default();
        c.realtime.supervisor.budget_us = Some(0);
        assert_eq!(c.validate(), Ok(()));
    }

    #[test]
    fn names_are_the_config_file_spelling() {
        for k in [ClockMode::Realtime, ClockMode::Lockstep] {
            assert_eq!(k.name(), serde_name(k));
        }
    }

    #[test]
    fn budgets_default_to_the_period_or_take_budget_us() {
        let mut c = Config::default();
        assert_eq!(c.budgets_ns(), [1_000_000, 1_000_000, 4_000_000]);
        c.rates.inner_hz = 500;
        c.realtime.plant.budget_us = Some(300);
        assert_eq!(c.budgets_ns(), [300_000, 2_000_000, 4_000_000]);
        // The period's own rounding (to the nearest ns), not the integer division's floor.
        c.rates = crate::schedule::Rates {
            plant_hz: 21,
            inner_hz: 7,
            outer_hz: 7,
        };
        assert_eq!(c.budgets_ns()[1..], [142_857_143, 142_857_143]);
    }
}
