//! Helpers of the in-process simulation tests (`tests/tests/crab.rs`, `tests/tests/report.rs`):
//! a configuration simulated to its trace and its metrics, the simulator's error as an
//! [`anyhow::Error`].

use anyhow::Result;
use msgs::config::Config;
use sim::metrics::Metrics;
use sim::trace::TraceRow;

/// The trace of `cfg`, simulated in process.
pub fn simulate(cfg: &Config) -> Result<Vec<TraceRow>> {
    sim::simulate(cfg).map_err(|e| anyhow::anyhow!("{e}"))
}

/// The metrics of `cfg`'s simulated trace, with its cusps and torque limit
/// ([`Metrics::of`]).
pub fn metrics(cfg: &Config) -> Result<Metrics> {
    Ok(Metrics::of(&simulate(cfg)?, cfg))
}

/// [`metrics`] of the embedded configuration with the dotted-key overrides `sets`
/// ([`crate::config`]).
pub fn metrics_of(sets: &[(&str, &str)]) -> Result<Metrics> {
    metrics(&crate::config(sets))
}
