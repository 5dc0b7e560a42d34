//! The summary of a run: what `--json` prints and the readable table.

use crate::metrics::Metrics;
use msgs::config::Config;
use serde::Serialize;
use std::fmt::Write;

/// Summary of a `supervisor sim` run.
#[derive(Debug, Clone, Serialize)]
pub struct SimSummary {
    /// `oval` | `heart`.
    pub scenario: String,
    /// `dob` | `smc`.
    pub controller: &'static str,
    /// `lookahead` | `switch`.
    pub outer_mode: &'static str,
    /// `controller.law`: the position law that ran.
    pub law: String,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Plant ticks run.
    pub ticks: u64,
    /// Wall-clock time of the simulation loop, s.
    pub wall_s: f64,
    /// duration_s / wall_s.
    pub realtime_factor: f64,
    /// Tracking metrics.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// The loop stalls emulated (`--stall`); absent when none.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub emulated_stalls: Vec<crate::EmulatedStall>,
}

impl SimSummary {
    /// Assembles the summary of a finished run.
    pub fn new(cfg: &Config, ticks: u64, wall_s: f64, metrics: Metrics) -> Self {
        let duration_s = ticks as f64 * cfg.rates.plant_dt();
        SimSummary {
            scenario: cfg.scenario.path.clone(),
            controller: cfg.controller.kind.name(),
            outer_mode: cfg.controller.outer_mode.name(),
            law: cfg.controller.law.clone(),
            duration_s,
            ticks,
            wall_s,
            realtime_factor: duration_s / wall_s.max(1e-12),
            metrics,
            emulated_stalls: Vec::new(),
        }
    }

    /// The readable table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} / {} (velocity {}): {:.1} s simulated in {} ticks, {:.3} s wall ({:.0}x real time)",
            self.scenario,
            self.law,
            self.controller,
            self.duration_s,
            self.ticks,
            self.wall_s,
            self.realtime_factor
        );
        for st in &self.emulated_stalls {
            let _ = writeln!(
                s,
                "emulated stall: {} for {} ms from t = {} s",
                st.process.name(),
                st.ms,
                st.at_s
            );
        }
        s.push_str(&metrics_table(&self.metrics));
        s
    }
}

/// The tracking metrics as an aligned two-column table.
pub fn metrics_table(m: &Metrics) -> String {
    let settle = m
        .settling_s
        .map(|t| format!("{t:.3} s"))
        .unwrap_or_else(|| "not settled".into());
    let cusps = m.error.cusp_max_m.map(|e| {
        (
            "max near cusps",
            format!("{e:.4} m (within ±2 s of the cusps after the start)"),
        )
    });
    let errors = [
        ("error max", format!("{:.4} m", m.error.max_m)),
        ("error rms", format!("{:.4} m", m.error.rms_m)),
        (
            "steady-state mean error",
            format!("{:.5} m", m.error.steady_mean_m),
        ),
        (
            "steady-state max error",
            format!("{:.5} m", m.error.steady_max_m),
        ),
        (
            "tracking mean / max",
            format!(
                "{:.5} m / {:.5} m (steady state without ±2 s at cusps)",
                m.error.tracking_mean_m, m.error.tracking_max_m
            ),
        ),
    ];
    let rest = [
        (
            "overshoot x / y",
            format!("{:.1} % / {:.1} %", m.overshoot_pct.x, m.overshoot_pct.y),
        ),
        ("settling time", settle),
        (
            "zero crossings",
            format!(
                "{} (from t = {:.2} s)",
                m.oscillation.zero_crossings, m.oscillation.window_start_s
            ),
        ),
        (
            "torque total variation",
            format!("{:.1} N·m", m.oscillation.torque_total_variation),
        ),
        ("torque peak", format!("{:.3} N·m", m.torque_peak_nm)),
        ("effort", format!("{:.2} N²·m²·s", m.effort)),
        (
            "torque saturated",
            format!("{:.1} % of ticks", 100.0 * m.torque_saturated_fraction),
        ),
    ];
    let mut s = String::new();
    // The cusps' line goes after the tracking figures it complements.
    for (k, v) in errors.iter().chain(cusps.iter()).chain(rest.iter()) {
        let _ = writeln!(s, "  {k:<26}{v}");
    }
    s
}

/// Timing of a multi-process run: each loop's own report plus what the supervisor saw.
#[derive(Debug, Clone, Serialize, Default)]
pub struct TimingSummary {
    /// The plant's report (`None` if it died before reporting).
    pub plant: Option<rt_shell::stats::ProcessReport>,
    /// The velocity loop's report.
    pub inner_loop: Option<rt_shell::stats::ProcessReport>,
    /// The position loop's report.
    pub outer_loop: Option<rt_shell::stats::ProcessReport>,
    /// Plant state publication → reception of the torque answering it (from the plant).
    pub end_to_end: Option<rt_shell::stats::Percentiles>,
    /// Messages the supervisor received, per topic.
    pub supervisor_received: std::collections::BTreeMap<String, u64>,
    /// Messages the supervisor missed (sequence gaps), per topic.
    pub supervisor_lost: std::collections::BTreeMap<String, u64>,
    /// Messages the supervisor rejected as non-finite, per topic.
    pub supervisor_rejected_non_finite: std::collections::BTreeMap<String, u64>,
    /// Realtime: the largest lag of the plant behind real time, ms (see `stack::lag`).
    pub plant_lag_max_ms: Option<f64>,
}

/// Safety counters of a multi-process run.
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq, Eq)]
pub struct SafetySummary {
    /// Plant ticks in the safe state, the drive's brake (from `plant/truth`).
    pub safe_state_ticks: u64,
    /// Inner steps that held v_d = 0 because the reference was stale (from `inner/status`).
    pub ref_stale_steps: u64,
    /// The watchdog thread sent SAFE to the plant (a loop died).
    pub safe_sent: bool,
}

/// The gaps the loops lived through (realtime; see `crate::gaps`).
#[derive(Debug, Clone, Serialize, Default)]
pub struct GapSummary {
    /// `realtime.gap_event_ms`.
    pub threshold_ms: u32,
    /// Gaps per process (both kinds).
    pub count: std::collections::BTreeMap<String, u64>,
    /// Longest gap per process, ms.
    pub longest_ms: std::collections::BTreeMap<String, f64>,
    /// The first [`MAX_LISTED_GAPS`] gaps.
    pub list: Vec<crate::gaps::Gap>,
}

/// How many gaps [`GapSummary::list`] keeps (all are counted, and all are events in the log).
pub const MAX_LISTED_GAPS: usize = 1000;

impl GapSummary {
    /// Counts one gap (and lists it while there is room).
    pub fn add(&mut self, g: &crate::gaps::Gap) {
        *self.count.entry(g.process.to_string()).or_default() += 1;
        let l = self.longest_ms.entry(g.process.to_string()).or_default();
        *l = l.max(g.duration_ms);
        if self.list.len() < MAX_LISTED_GAPS {
            self.list.push(*g);
        }
    }

    /// Total number of gaps.
    pub fn total(&self) -> u64 {
        self.count.values().sum()
    }
}

/// Summary of a `supervisor run`: the fields of `sim` plus clock, safety, timing, failure.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The `sim` fields (wall_s and realtime_factor from START to the last plant tick).
    #[serde(flatten)]
    pub sim: SimSummary,
    /// `realtime` | `lockstep`.
    pub clock: &'static str,
    /// Safety counters.
    pub safety: SafetySummary,
    /// Gaps the loops lived through.
    pub gaps: GapSummary,
    /// Per-loop timing.
    pub timing: TimingSummary,
    /// Why the run failed, naming the process; `None` on success.
    pub failure: Option<String>,
    /// When the supervisor detected the failure, CLOCK_MONOTONIC ns.
    pub failure_mono_ns: Option<u64>,
    /// The loops' common time zero (START), CLOCK_MONOTONIC ns.
    pub start_mono_ns: u64,
}

fn pct3(p: &rt_shell::stats::Percentiles) -> String {
    format!("{:.1}/{:.1}/{:.1}", p.p50_us, p.p99_us, p.max_us)
}

impl RunSummary {
    /// The readable table: the tracking metrics, then one timing line per loop.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} / {} ({}), {} clock: {:.1} s in {} plant ticks, {:.3} s wall ({:.1}x real time)",
            self.sim.scenario,
            self.sim.controller,
            self.sim.outer_mode,
            self.clock,
            self.sim.duration_s,
            self.sim.ticks,
            self.sim.wall_s,
            self.sim.realtime_factor
        );
        s.push_str(&metrics_table(&self.sim.metrics));
        let _ = writeln!(
            s,
            "  {:<26}{} safe-state ticks, {} stale-reference steps{}",
            "safety",
            self.safety.safe_state_ticks,
            self.safety.ref_stale_steps,
            if self.safety.safe_sent {
                ", SAFE sent by the watchdog"
            } else {
                ""
            }
        );
        if self.clock == "realtime" {
            let per: Vec<String> = ["plant", "inner_loop", "outer_loop"]
                .iter()
                .map(|p| {
                    let n = self.gaps.count.get(*p).copied().unwrap_or(0);
                    match self.gaps.longest_ms.get(*p) {
                        Some(l) if n > 0 => format!("{p} {n} (longest {l:.1} ms)"),
                        _ => format!("{p} 0"),
                    }
                })
                .collect();
            let _ = writeln!(
                s,
                "  {:<26}{} (over {} ms): {}",
                "gaps",
                self.gaps.total(),
                self.gaps.threshold_ms,
                per.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "timing (µs)  {:<16}{:>7}{:>9}  {:<24}{:<34}{:<22}{:>6}{:>5}",
            "priority",
            "cycles",
            "rate Hz",
            "period p50/p99/max",
            "wake min/p50/p99/p99.9/max",
            "compute p50/p99/max",
            "miss",
            "NaN"
        );
        for (name, r) in [
            ("plant", &self.timing.plant),
            ("inner_loop", &self.timing.inner_loop),
            ("outer_loop", &self.timing.outer_loop),
        ] {
            match r {
                None => {
                    let _ = writeln!(s, "  {name:<11}no report (the process did not finish)");
                }
                Some(r) => {
                    let t = &r.timing;
                    let w = &t.wake_latency;
                    let rate = if self.sim.wall_s > 0.0 {
                        r.cycles as f64 / self.sim.wall_s
                    } else {
                        0.0
                    };
                    let prio = if r.rt.priority > 0 {
                        format!(
                            "{} {}",
                            r.rt.policy.trim_start_matches("SCHED_"),
                            r.rt.priority
                        )
                    } else {
                        "normal".to_string()
                    };
                    let _ = writeln!(
                        s,
                        "  {name:<11}{prio:<16}{:>7}{:>9.1}  {:<24}{:<34}{:<22}{:>6}{:>5}",
                        r.cycles,
                        rate,
                        pct3(&t.period),
                        format!(
                            "{:.1}/{:.1}/{:.1}/{:.1}/{:.1}",
                            w.min_us, w.p50_us, w.p99_us, w.p999_us, w.max_us
                        ),
                        pct3(&t.compute),
                        t.deadline_misses,
                        r.rejected_non_finite.values().sum::<u64>()
                    );
                }
            }
        }
        if let Some(l) = self.timing.plant_lag_max_ms {
            let _ = writeln!(s, "  plant lag behind real time, max: {l:.3} ms");
        }
        if let Some(e) = &self.timing.end_to_end {
            let _ = writeln!(
                s,
                "  end-to-end state → torque p50/p99/max: {} µs ({} samples)",
                pct3(e),
                e.count
            );
        }
        let lost: u64 = self.timing.supervisor_lost.values().sum();
        if lost > 0 {
            let _ = writeln!(s, "  supervisor missed {lost} messages (queue overflow)");
        }
        if let Some(f) = &self.failure {
            let _ = writeln!(s, "FAILED: {f}");
        }
        s
    }
}
