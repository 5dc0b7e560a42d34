//! Loop timing statistics and the end-of-run report of a process.
//!
//! Every histogram is allocated once, before the loop starts, with fixed bounds (1 ns to 10 s,
//! 3 significant digits); recording saturates at the bounds and never allocates, so the hot path
//! stays allocation-free. At the end each process writes one [`ProcessReport`] (JSON) into the
//! run directory; the supervisor reads it back into its summary.

use crate::rt::RtInForce;
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Highest value a histogram tracks, ns (10 s).
const MAX_NS: u64 = 10_000_000_000;

/// Percentiles of one distribution, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Percentiles {
    /// Samples recorded.
    pub count: u64,
    /// Minimum, µs.
    pub min_us: f64,
    /// Median, µs.
    pub p50_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

/// A fixed-bounds histogram of durations in ns.
pub struct DurationHistogram(Histogram<u64>);

impl Default for DurationHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl DurationHistogram {
    /// Allocates the histogram (do this before the loop).
    pub fn new() -> Self {
        DurationHistogram(
            Histogram::new_with_bounds(1, MAX_NS, 3).expect("constant bounds are valid"),
        )
    }

    /// Records one duration, ns; values outside the bounds are clamped. No allocation.
    pub fn record(&mut self, ns: u64) {
        self.0.saturating_record(ns.clamp(1, MAX_NS));
    }

    /// The recorded distribution as (µs, count) pairs, one per µs that holds samples (for
    /// plots and CSV; done once at the end, it allocates).
    pub fn buckets_us(&self) -> Vec<(u64, u64)> {
        let mut out: Vec<(u64, u64)> = Vec::new();
        for v in self.0.iter_recorded() {
            let us = v.value_iterated_to() / 1000;
            match out.last_mut() {
                Some((b, n)) if *b == us => *n += v.count_at_value(),
                _ => out.push((us, v.count_at_value())),
            }
        }
        out
    }

    /// The percentiles, µs.
    pub fn percentiles(&self) -> Percentiles {
        let h = &self.0;
        if h.is_empty() {
            return Percentiles::default();
        }
        let us = |v: u64| v as f64 / 1000.0;
        Percentiles {
            count: h.len(),
            min_us: us(h.min()),
            p50_us: us(h.value_at_quantile(0.5)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
        }
    }
}

/// Timing of one loop: what it measures in its hot path.
pub struct LoopStats {
    /// Time between consecutive wake-ups, ns.
    pub period: DurationHistogram,
    /// Wake-up time minus deadline, ns (periodic loops only).
    pub wake_latency: DurationHistogram,
    /// Time from wake-up to the end of the cycle's work, ns.
    pub compute: DurationHistogram,
    /// Cycles whose start lateness plus compute time exceeded the loop's budget
    /// (`realtime.<loop>.budget_us`, default the period): counted here, never logged one by one.
    pub deadline_misses: u64,
    /// The budget, ns.
    pub budget_ns: u64,
    last_wake_ns: Option<u64>,
}

impl Default for LoopStats {
    fn default() -> Self {
        Self::new()
    }
}

impl LoopStats {
    /// Allocates every histogram.
    pub fn new() -> Self {
        LoopStats {
            period: DurationHistogram::new(),
            wake_latency: DurationHistogram::new(),
            compute: DurationHistogram::new(),
            deadline_misses: 0,
            budget_ns: u64::MAX,
            last_wake_ns: None,
        }
    }

    /// The same with a deadline budget, ns.
    pub fn with_budget(budget_ns: u64) -> Self {
        LoopStats {
            budget_ns,
            ..Self::new()
        }
    }

    /// One cycle: it started `lateness_ns` after its deadline (or its input's publication) and
    /// computed for `compute_ns`. Records both and counts a miss when their sum exceeds the
    /// budget. No allocation.
    pub fn cycle(&mut self, lateness_ns: u64, compute_ns: u64) {
        self.wake_latency.record(lateness_ns);
        self.compute.record(compute_ns);
        if lateness_ns.saturating_add(compute_ns) > self.budget_ns {
            self.deadline_misses += 1;
        }
    }

    /// A wake-up at `woke_ns` (records the period since the previous one).
    pub fn woke(&mut self, woke_ns: u64) {
        if let Some(prev) = self.last_wake_ns {
            self.period.record(woke_ns.saturating_sub(prev));
        }
        self.last_wake_ns = Some(woke_ns);
    }

    /// The report of this loop.
    pub fn report(&self, rate_hz: f64) -> LoopReport {
        LoopReport {
            rate_hz,
            period: self.period.percentiles(),
            wake_latency: self.wake_latency.percentiles(),
            compute: self.compute.percentiles(),
            deadline_misses: self.deadline_misses,
            budget_us: if self.budget_ns == u64::MAX {
                0.0
            } else {
                self.budget_ns as f64 / 1000.0
            },
            wake_histogram_us: self.wake_latency.buckets_us(),
        }
    }
}

/// Timing of one loop, as reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct LoopReport {
    /// Configured rate, Hz.
    pub rate_hz: f64,
    /// Period between wake-ups.
    pub period: Percentiles,
    /// Wake-up latency against the deadline (periodic loops; for the event-driven inner loop:
    /// from the plant's publication of the state to the inner loop running on it).
    pub wake_latency: Percentiles,
    /// Compute time per cycle.
    pub compute: Percentiles,
    /// Deadline misses: cycles whose lateness + compute exceeded the budget.
    pub deadline_misses: u64,
    /// The budget, µs (0: none).
    #[serde(default)]
    pub budget_us: f64,
    /// The wake-up latency distribution, (µs, count) per µs that holds samples.
    #[serde(default)]
    pub wake_histogram_us: Vec<(u64, u64)>,
}

/// What one loop process reports at the end of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProcessReport {
    /// `plant` | `inner_loop` | `outer_loop`.
    pub process: String,
    /// `realtime` | `lockstep`.
    pub clock: String,
    /// Real-time set-up in force.
    pub rt: RtInForce,
    /// Loop timing.
    pub timing: LoopReport,
    /// Cycles run (plant ticks, inner steps, outer steps).
    pub cycles: u64,
    /// Messages received, per topic.
    pub received: BTreeMap<String, u64>,
    /// Messages published, per topic.
    pub published: BTreeMap<String, u64>,
    /// Messages rejected because a field was NaN or infinite, per topic.
    pub rejected_non_finite: BTreeMap<String, u64>,
    /// Plant only: state publication → reception of the torque answering it.
    pub end_to_end: Option<Percentiles>,
    /// Plant: ticks in the safe state (the drive's brake); inner loop: steps with a stale reference;
    /// outer loop: steps held because the velocity loop was not answering.
    pub safety_events: u64,
    /// Inner and outer loop: controller restarts after a gap longer than the plant's torque
    /// timeout.
    #[serde(default)]
    pub restarts: u64,
    /// Outer loop, realtime: steps taken on a `plant/state/outer_tick` wake-up, before its own
    /// deadline, because the plant was a whole period or more late on an outer tick and waited
    /// for this tick's reference. They come on top of the steps of its own period (one per
    /// deadline at most), so `cycles − catch_up_steps` is what its timer drove.
    #[serde(default)]
    pub catch_up_steps: u64,
}

impl ProcessReport {
    /// Writes the report as JSON (atomically: a temporary file, then a rename).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("tmp");
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, path)
    }

    /// Reads a report written by [`ProcessReport::write`].
    pub fn read(path: &Path) -> Result<ProcessReport, ReportReadError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReportReadError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| ReportReadError::Parse {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Why a process report could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReportReadError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It is not a report.
    #[error("{}: {source}", path.display())]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: serde_json::Error,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cycle_misses_when_lateness_plus_compute_exceed_the_budget() {
        let mut s = LoopStats::with_budget(1_000_000);
        s.cycle(400_000, 500_000);
        assert_eq!(s.deadline_misses, 0);
        s.cycle(600_000, 500_000);
        assert_eq!(s.deadline_misses, 1);
        let r = s.report(1000.0);
        assert_eq!(r.budget_us, 1000.0);
        assert_eq!(r.wake_latency.count, 2);
        assert_eq!(r.wake_histogram_us.iter().map(|b| b.1).sum::<u64>(), 2);
        assert_eq!(LoopStats::new().report(1.0).budget_us, 0.0);
    }

    #[test]
    fn buckets_are_per_microsecond() {
        let mut h = DurationHistogram::new();
        for ns in [1_200, 1_900, 5_000, 5_400, 123_456] {
            h.record(ns);
        }
        let b = h.buckets_us();
        assert_eq!(b.iter().map(|x| x.1).sum::<u64>(), 5);
        assert_eq!(b[0], (1, 2));
        assert_eq!(b[1], (5, 2));
        assert_eq!(b[2].0, 123);
    }

    #[test]
    fn percentiles_of_known_values() {
        let mut h = DurationHistogram::new();
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let p = h.percentiles();
        assert_eq!(p.count, 1000);
        assert!((p.p50_us - 500.0).abs() < 1.0);
        assert!((p.max_us - 1000.0).abs() < 1.0);
        assert!((p.min_us - 1.0).abs() < 0.01);
    }
}
