//! `supervisor latency`: timing and jitter of the real stack, side by side with cyclictest, idle
//! and under load — how LinuxCNC's latency-test, cyclictest and rtla timerlat qualify a machine.
//!
//! Theory of operation. For each load (none, cpu, io, vm: stress-ng at normal priority, started
//! before and stopped after), in one invocation: cyclictest at the plant's SCHED_FIFO priority
//! and period for the duration, then the realtime stack (`supervisor run`, its own child
//! process) for the same duration under the same load. Each loop's report carries its wake-up
//! latency histogram (rt_shell::stats), so both sides are the same measurement: the time from a
//! deadline (cyclictest, plant, outer loop) or from the plant's publication of a state (inner
//! loop: one iceoryx2 wake-up on top of the plant's) to the thread running. Per series:
//! min/p50/p99/p99.9/max, the spread p99 − min (jitter), deadline misses (cyclictest: wake-ups
//! a whole period late; the loops: their budget model, lateness + compute > budget), compute
//! time, and the ratio of its p99 to cyclictest's. After the stack, still under the load, the
//! bare iceoryx2 one-way wake-up of `bench stack`'s ping-pong (same priority, rate and
//! duration), and the inner loop's p99 over its p99. Outputs: a table, `--json`, and in DIR one
//! histogram PNG per load (log counts over µs, one series per loop plus cyclictest) and the
//! raw histograms as CSV.
//!
//! `--max-rate` then searches the highest plant/inner rate this machine holds: short realtime
//! runs at increasing rates, each judged by its deadline misses and its lag behind real time,
//! and names what limits the first rate that fails (the IPC round trip, a loop's compute, or
//! its wake-up latency, as a fraction of the period).

pub mod cyclictest;
pub mod plot;

use crate::campaign::Children;
use crate::load::{Load, LoadKind};
use msgs::config::Config;
use rt_shell::stats::{Percentiles, ProcessReport};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;

/// How to run the measurement.
#[derive(Debug, Clone)]
pub struct LatencyOptions {
    /// The stack runs (`supervisor run`), and where they, the PNG and the CSV go.
    pub children: Children,
    /// The resolved configuration (rates, priorities).
    pub cfg: Config,
    /// Seconds per series.
    pub duration_s: f64,
    /// The loads, in order.
    pub loads: Vec<LoadKind>,
    /// cyclictest's interval, µs (default: the plant's period).
    pub interval_us: Option<u64>,
}

/// Five-number summary, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Wake {
    /// Minimum.
    pub min_us: f64,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Maximum.
    pub max_us: f64,
}

impl From<&Percentiles> for Wake {
    fn from(p: &Percentiles) -> Self {
        Wake {
            min_us: p.min_us,
            p50_us: p.p50_us,
            p99_us: p.p99_us,
            p999_us: p.p999_us,
            max_us: p.max_us,
        }
    }
}

/// One measured series (cyclictest, or a loop of the stack).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    /// `cyclictest`, `plant`, `inner_loop`, `outer_loop`.
    pub name: String,
    /// What is measured.
    pub measures: String,
    /// Samples.
    pub samples: u64,
    /// Wake-up latency.
    pub wake: Wake,
    /// p99 − min of the wake-up latency, µs.
    pub jitter_us: f64,
    /// Period between wake-ups p50/p99/max, µs (loops only).
    pub period_us: Option<[f64; 3]>,
    /// Compute time p50/p99/max, µs (loops only).
    pub compute_us: Option<[f64; 3]>,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// The loop's budget, µs (loops only).
    pub budget_us: Option<f64>,
    /// Its wake p99 over cyclictest's (when cyclictest ran).
    pub p99_ratio_to_cyclictest: Option<f64>,
    /// (µs, count).
    #[serde(skip)]
    pub histogram: Vec<(u64, u64)>,
}

/// The result for one load.
#[derive(Debug, Clone, Serialize)]
pub struct LoadResult {
    /// `none`, `cpu`, `io`, `vm`.
    pub load: String,
    /// What generated it.
    pub load_tool: String,
    /// cyclictest, when it ran.
    pub cyclictest: Option<Series>,
    /// Why cyclictest is absent.
    pub cyclictest_absent: Option<String>,
    /// plant, inner_loop, outer_loop.
    pub stack: Vec<Series>,
    /// The plant's end-to-end latency, state k published → torque answering k received.
    pub end_to_end: Option<Wake>,
    /// The stack run's failure, if any.
    pub stack_failure: Option<String>,
    /// The bare iceoryx2 one-way wake-up (`bench stack`'s ping-pong, published → the other
    /// process running), measured right after the stack under the same load, at the plant's
    /// priority and rate for the same duration.
    pub ipc_one_way: Option<Wake>,
    /// Why `ipc_one_way` is absent.
    pub ipc_one_way_absent: Option<String>,
    /// The inner loop's wake p99 over the bare one-way wake-up p99 (issue 9's target ≤ 1.2×: the
    /// inner loop adds one iceoryx2 wake-up to the plant's, nothing more).
    pub inner_p99_over_ipc_one_way_p99: Option<f64>,
    /// How far the plant fell behind real time at most, ms.
    pub plant_lag_max_ms: Option<f64>,
    /// The histogram picture.
    pub png: Option<PathBuf>,
    /// The raw histograms.
    pub csv: Option<PathBuf>,
}

/// One rate tried by `--max-rate`.
#[derive(Debug, Clone, Serialize)]
pub struct RateTrial {
    /// Plant and inner rate, Hz.
    pub hz: u32,
    /// Held: finished, plant misses ≤ 1 % of its ticks, lag ≤ 10 periods + 5 ms.
    pub held: bool,
    /// Why not.
    pub why: Option<String>,
    /// Plant deadline misses / ticks.
    pub plant_miss_fraction: f64,
    /// Largest lag behind real time, ms.
    pub plant_lag_max_ms: f64,
    /// End-to-end p99 (IPC round trip + the inner loop), µs.
    pub end_to_end_p99_us: f64,
    /// Plant compute p99, µs.
    pub plant_compute_p99_us: f64,
    /// Plant wake p99, µs.
    pub plant_wake_p99_us: f64,
    /// Inner loop wake p99 (state published → running), µs.
    pub inner_wake_p99_us: f64,
    /// Attempt at this rate (1, or 2 for the retry of a failed first run).
    pub attempt: u32,
}

/// `--max-rate`'s answer.
#[derive(Debug, Clone, Serialize)]
pub struct MaxRate {
    /// The highest rate held, Hz, with every lower rate tried held too (None: not even the
    /// lowest).
    pub highest_held_hz: Option<u32>,
    /// Rates above `highest_held_hz` that held anyway (after a failure below them): not to be
    /// relied on.
    pub held_above: Vec<u32>,
    /// What limits the first rate that failed, one line.
    pub limit: Option<String>,
    /// Every rate tried.
    pub trials: Vec<RateTrial>,
}

/// The rate held (the highest up to which every rate's last attempt held) and the rates above
/// it that held anyway. Pure, over the trials in the order run.
pub fn judge_rates(trials: &[RateTrial]) -> (Option<u32>, Vec<u32>) {
    // The last attempt at each rate decides it.
    let mut last: Vec<&RateTrial> = Vec::new();
    for t in trials {
        match last.last_mut() {
            Some(l) if l.hz == t.hz => *l = t,
            _ => last.push(t),
        }
    }
    let held = last.iter().take_while(|t| t.held).last().map(|t| t.hz);
    let above = last
        .iter()
        .skip_while(|t| t.held)
        .filter(|t| t.held)
        .map(|t| t.hz)
        .collect();
    (held, above)
}

/// Everything.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyReport {
    /// Seconds per series.
    pub duration_s: f64,
    /// Plant rate, Hz.
    pub plant_hz: u32,
    /// cyclictest's interval, µs.
    pub interval_us: u64,
    /// SCHED_FIFO priority of cyclictest (the plant's).
    pub priority: u8,
    /// Machine: `nproc`, kernel, CPU model.
    pub machine: String,
    /// Per load.
    pub loads: Vec<LoadResult>,
    /// `--max-rate`.
    pub max_rate: Option<MaxRate>,
}

/// Why the measurement could not run.
#[derive(Debug, thiserror::Error)]
pub enum LatencyError {
    /// The output directory could not be created.
    #[error("cannot create {dir}: {source}")]
    OutDir {
        /// The directory.
        dir: String,
        /// Why.
        source: std::io::Error,
    },
}

/// `nproc`, the kernel release and the CPU model, one line.
pub fn machine() -> String {
    let cpus = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .unwrap_or_default()
        .trim()
        .to_string();
    let model = cpu_model().unwrap_or_else(|| "unknown CPU".into());
    format!("{cpus} CPUs, {model}, Linux {kernel}")
}

/// The CPU model of /proc/cpuinfo (Linux), if it names one.
pub fn cpu_model() -> Option<String> {
    std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|t| {
        t.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, m)| m.trim().to_string())
    })
}

fn loop_series(name: &str, r: &ProcessReport, measures: &str) -> Series {
    let t = &r.timing;
    let w = Wake::from(&t.wake_latency);
    Series {
        name: name.into(),
        measures: measures.into(),
        samples: t.wake_latency.count,
        wake: w,
        jitter_us: w.p99_us - w.min_us,
        period_us: Some([t.period.p50_us, t.period.p99_us, t.period.max_us]),
        compute_us: Some([t.compute.p50_us, t.compute.p99_us, t.compute.max_us]),
        deadline_misses: t.deadline_misses,
        budget_us: (t.budget_us > 0.0).then_some(t.budget_us),
        p99_ratio_to_cyclictest: None,
        histogram: t.wake_histogram_us.clone(),
    }
}

fn cyclic_series(h: &cyclictest::CyclicHistogram, interval_us: u64) -> Series {
    let q = |p| h.quantile_us(p) as f64;
    let wake = Wake {
        min_us: h.min_us as f64,
        p50_us: q(0.5),
        p99_us: q(0.99),
        p999_us: q(0.999),
        max_us: h.max_us as f64,
    };
    Series {
        name: "cyclictest".into(),
        measures: "timer wake-up vs deadline (clock_nanosleep, absolute)".into(),
        samples: h.total,
        wake,
        jitter_us: wake.p99_us - wake.min_us,
        period_us: None,
        compute_us: None,
        deadline_misses: h.at_least(interval_us),
        budget_us: None,
        p99_ratio_to_cyclictest: None,
        histogram: h.buckets.clone(),
    }
}

/// Why a `supervisor run --json` gave no summary.
#[derive(Debug, thiserror::Error)]
pub enum StackRunError {
    /// The supervisor binary could not be started.
    #[error("cannot start {exe}: {source}")]
    Start {
        /// The binary.
        exe: String,
        /// Why.
        source: std::io::Error,
    },
    /// It ran but printed no JSON summary; the last line of its standard error.
    #[error("the stack printed no summary: {0}")]
    NoSummary(String),
}

/// The summary of a `supervisor run --json`, or why there is none.
fn run_stack(
    o: &LatencyOptions,
    extra: &[&str],
    log: &Path,
) -> Result<serde_json::Value, StackRunError> {
    let c = &o.children;
    let out = Command::new(&c.supervisor)
        .args(c.run_args(log, o.duration_s, extra))
        .output()
        .map_err(|source| StackRunError::Start {
            exe: c.supervisor.display().to_string(),
            source,
        })?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .ok_or_else(|| {
            StackRunError::NoSummary(
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
                    .to_string(),
            )
        })
}

fn report_of(j: &serde_json::Value, name: &str) -> Option<ProcessReport> {
    serde_json::from_value(j["timing"][name].clone()).ok()
}

impl LatencyOptions {
    fn interval(&self) -> u64 {
        self.interval_us
            .unwrap_or(self.cfg.rates.plant_period_ns() / 1000)
    }

    fn measure_load(&self, kind: LoadKind) -> LoadResult {
        let secs = (self.duration_s * 2.0).ceil() as u64 + 10;
        let (load, tool) = Load::start(kind, secs);
        std::thread::sleep(std::time::Duration::from_millis(300));
        let interval = self.interval();
        let loops = ((self.duration_s * 1e6) / interval as f64).ceil().max(1.0) as u64;
        let prio = self.cfg.realtime.plant.priority;
        let (cyc, absent) = match cyclictest::run(prio, interval, loops) {
            Ok(h) => (Some(cyclic_series(&h, interval)), None),
            Err(e) => (None, Some(e.to_string())),
        };
        let log = self.children.file(&format!("stack-{}.mcap", kind.name()));
        let stack = run_stack(self, &[], &log);
        // The bare hand-off the inner loop's wake-up is judged against, under the same load.
        let hz = self.cfg.rates.plant_hz as f64;
        let rounds = ((self.duration_s * hz).ceil() as u64).max(100);
        let one_way = crate::stack::pingpong::ping_pong(
            &self.children.supervisor,
            prio,
            hz,
            rounds,
            (rounds / 10).min(200),
        )
        .map(|pp| Wake::from(&pp.one_way))
        .map_err(|e| format!("the bare iceoryx2 ping-pong failed: {e}"));
        drop(load);
        let mut r = LoadResult {
            load: kind.name().into(),
            load_tool: tool,
            cyclictest: cyc,
            cyclictest_absent: absent,
            stack: Vec::new(),
            end_to_end: None,
            stack_failure: None,
            ipc_one_way: None,
            ipc_one_way_absent: None,
            inner_p99_over_ipc_one_way_p99: None,
            plant_lag_max_ms: None,
            png: None,
            csv: None,
        };
        match one_way {
            Ok(w) => r.ipc_one_way = Some(w),
            Err(e) => r.ipc_one_way_absent = Some(e),
        }
        match stack {
            Err(e) => r.stack_failure = Some(e.to_string()),
            Ok(j) => {
                r.stack_failure = j["failure"].as_str().map(str::to_string);
                r.plant_lag_max_ms = j["timing"]["plant_lag_max_ms"].as_f64();
                r.end_to_end =
                    serde_json::from_value::<Percentiles>(j["timing"]["end_to_end"].clone())
                        .ok()
                        .map(|p| Wake::from(&p));
                for (name, what) in [
                    ("plant", "timer wake-up vs deadline"),
                    ("inner_loop", "plant/state published → inner loop running"),
                    ("outer_loop", "timer wake-up vs deadline"),
                ] {
                    if let Some(rep) = report_of(&j, name) {
                        r.stack.push(loop_series(name, &rep, what));
                    }
                }
            }
        }
        if let (Some(w), Some(inner)) = (
            &r.ipc_one_way,
            r.stack.iter().find(|s| s.name == "inner_loop"),
        ) {
            r.inner_p99_over_ipc_one_way_p99 =
                (w.p99_us > 0.0).then(|| inner.wake.p99_us / w.p99_us);
        }
        if let Some(c) = &r.cyclictest {
            let base = c.wake.p99_us;
            for s in &mut r.stack {
                s.p99_ratio_to_cyclictest = (base > 0.0).then(|| s.wake.p99_us / base);
            }
        }
        let png = self.children.file(&format!("latency-{}.png", kind.name()));
        let csv = self.children.file(&format!("latency-{}.csv", kind.name()));
        let all: Vec<&Series> = r.cyclictest.iter().chain(r.stack.iter()).collect();
        match plot::histogram_png(
            &png,
            &format!("wake-up latency, load: {}", kind.name()),
            &all,
        ) {
            Ok(()) => r.png = Some(png),
            Err(e) => eprintln!("supervisor latency: {}: {e}", png.display()),
        }
        match plot::histogram_csv(&csv, &all) {
            Ok(()) => r.csv = Some(csv),
            Err(e) => eprintln!("supervisor latency: {}: {e}", csv.display()),
        }
        r
    }

    fn trial(&self, hz: u32) -> RateTrial {
        let sets = [
            format!("rates.plant_hz={hz}"),
            format!("rates.inner_hz={hz}"),
            "rates.outer_hz=250".to_string(),
            "realtime.allow_lag=true".to_string(),
        ];
        let mut extra = Vec::new();
        for s in &sets {
            extra.push("--set");
            extra.push(s.as_str());
        }
        let log = self.children.file(&format!("max-rate-{hz}.mcap"));
        let mut t = RateTrial {
            hz,
            held: false,
            why: None,
            plant_miss_fraction: 1.0,
            plant_lag_max_ms: f64::INFINITY,
            end_to_end_p99_us: 0.0,
            plant_compute_p99_us: 0.0,
            plant_wake_p99_us: 0.0,
            inner_wake_p99_us: 0.0,
            attempt: 1,
        };
        let j = match run_stack(self, &extra, &log) {
            Ok(j) => j,
            Err(e) => {
                t.why = Some(e.to_string());
                return t;
            }
        };
        let _ = std::fs::remove_file(&log);
        let plant = report_of(&j, "plant");
        let inner = report_of(&j, "inner_loop");
        if let Some(p) = &plant {
            t.plant_miss_fraction = p.timing.deadline_misses as f64 / p.cycles.max(1) as f64;
            t.plant_compute_p99_us = p.timing.compute.p99_us;
            t.plant_wake_p99_us = p.timing.wake_latency.p99_us;
            t.end_to_end_p99_us = p.end_to_end.map(|e| e.p99_us).unwrap_or(0.0);
        }
        if let Some(i) = &inner {
            t.inner_wake_p99_us = i.timing.wake_latency.p99_us;
        }
        t.plant_lag_max_ms = j["timing"]["plant_lag_max_ms"]
            .as_f64()
            .unwrap_or(f64::INFINITY);
        let period_ms = msgs::schedule::Rates::period_ns(hz) as f64 / 1e6;
        let lag_bound_ms = 10.0 * period_ms + 5.0;
        t.why = if let Some(f) = j["failure"].as_str() {
            Some(f.to_string())
        } else if t.plant_miss_fraction > 0.01 {
            Some(format!(
                "{:.1} % of the plant's ticks missed their deadline",
                100.0 * t.plant_miss_fraction
            ))
        } else if t.plant_lag_max_ms > lag_bound_ms {
            Some(format!(
                "the plant fell {:.1} ms behind real time (bound {lag_bound_ms:.1} ms)",
                t.plant_lag_max_ms
            ))
        } else {
            None
        };
        t.held = t.why.is_none();
        t
    }

    /// `--max-rate`: tries increasing rates until two in a row fail. A rate that fails is
    /// tried once more (a shared VM stalls now and then: one stall is not the rate's limit);
    /// the rate held is the highest one up to which every rate held.
    pub fn max_rate(&self, rates: &[u32], mut progress: impl FnMut(&RateTrial)) -> MaxRate {
        let mut trials: Vec<RateTrial> = Vec::new();
        let mut fails = 0;
        for &hz in rates {
            let mut t = self.trial(hz);
            progress(&t);
            if !t.held {
                trials.push(t);
                t = self.trial(hz);
                t.attempt = 2;
                progress(&t);
            }
            fails = if t.held { 0 } else { fails + 1 };
            trials.push(t);
            if fails >= 2 {
                break;
            }
        }
        let (highest_held_hz, held_above) = judge_rates(&trials);
        let limit = trials
            .iter()
            .find(|t| !t.held && t.attempt == 2 && highest_held_hz.is_none_or(|h| t.hz > h))
            .map(|t| {
                let period_us = msgs::schedule::Rates::period_ns(t.hz) as f64 / 1e3;
                let figs = [
                    ("IPC round trip (end-to-end p99)", t.end_to_end_p99_us),
                    ("plant compute p99", t.plant_compute_p99_us),
                    ("plant wake-up p99", t.plant_wake_p99_us),
                    ("inner-loop wake-up p99", t.inner_wake_p99_us),
                ];
                let (what, us) =
                    figs.iter()
                        .copied()
                        .fold(("", 0.0), |a, b| if b.1 > a.1 { b } else { a });
                format!(
                    "at {} Hz: {what} {us:.0} µs = {:.2} periods of {period_us:.0} µs ({})",
                    t.hz,
                    us / period_us,
                    t.why.as_deref().unwrap_or("")
                )
            });
        MaxRate {
            highest_held_hz,
            held_above,
            limit,
            trials,
        }
    }

    /// Measures every load in order.
    pub fn run(
        &self,
        mut progress: impl FnMut(&LoadResult),
    ) -> Result<LatencyReport, LatencyError> {
        self.children
            .create_out_dir()
            .map_err(|source| LatencyError::OutDir {
                dir: self.children.out_dir.display().to_string(),
                source,
            })?;
        let mut loads = Vec::new();
        for &k in &self.loads {
            let r = self.measure_load(k);
            progress(&r);
            loads.push(r);
        }
        Ok(LatencyReport {
            duration_s: self.duration_s,
            plant_hz: self.cfg.rates.plant_hz,
            interval_us: self.interval(),
            priority: self.cfg.realtime.plant.priority,
            machine: machine(),
            loads,
            max_rate: None,
        })
    }
}

fn ratio(r: Option<f64>) -> String {
    r.map(|x| format!("{x:.2}×")).unwrap_or_else(|| "—".into())
}

impl LatencyReport {
    /// The readable table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "latency: {} s per series, plant {} Hz, cyclictest every {} µs at SCHED_FIFO {}; {}",
            self.duration_s, self.plant_hz, self.interval_us, self.priority, self.machine
        );
        for l in &self.loads {
            let _ = writeln!(s, "\nload {}: {}", l.load, l.load_tool);
            let _ = writeln!(
                s,
                "  {:<12}{:>8} {:>33} {:>9} {:>20} {:>7} {:>9}",
                "wake µs",
                "samples",
                "min / p50 / p99 / p99.9 / max",
                "jitter",
                "compute p50/p99/max",
                "misses",
                "p99/cyc"
            );
            if let Some(why) = &l.cyclictest_absent {
                let _ = writeln!(s, "  cyclictest  absent: {why}");
            }
            for x in l.cyclictest.iter().chain(l.stack.iter()) {
                let w = &x.wake;
                let comp = x
                    .compute_us
                    .map(|c| format!("{:.1}/{:.1}/{:.1}", c[0], c[1], c[2]))
                    .unwrap_or_else(|| "—".into());
                let _ = writeln!(
                    s,
                    "  {:<12}{:>8} {:>33} {:>9.1} {:>20} {:>7} {:>9}",
                    x.name,
                    x.samples,
                    format!(
                        "{:.1} / {:.1} / {:.1} / {:.1} / {:.1}",
                        w.min_us, w.p50_us, w.p99_us, w.p999_us, w.max_us
                    ),
                    x.jitter_us,
                    comp,
                    x.deadline_misses,
                    ratio(x.p99_ratio_to_cyclictest)
                );
            }
            if let Some(e) = &l.end_to_end {
                let _ = writeln!(
                    s,
                    "  end-to-end state → torque p50/p99/max: {:.1}/{:.1}/{:.1} µs; plant lag max {:.3} ms",
                    e.p50_us,
                    e.p99_us,
                    e.max_us,
                    l.plant_lag_max_ms.unwrap_or(0.0)
                );
            }
            match (&l.ipc_one_way, &l.ipc_one_way_absent) {
                (Some(w), _) => {
                    let _ = writeln!(
                        s,
                        "  bare iceoryx2 one-way wake-up p50/p99/max: {:.1}/{:.1}/{:.1} µs; inner_loop wake p99 = {} of its p99",
                        w.p50_us,
                        w.p99_us,
                        w.max_us,
                        ratio(l.inner_p99_over_ipc_one_way_p99)
                    );
                }
                (None, Some(why)) => {
                    let _ = writeln!(s, "  bare iceoryx2 one-way wake-up: {why}");
                }
                (None, None) => {}
            }
            if let Some(f) = &l.stack_failure {
                let _ = writeln!(s, "  the stack run failed: {f}");
            }
            if let Some(p) = &l.png {
                let _ = writeln!(s, "  histogram: {}", p.display());
            }
        }
        if let Some(m) = &self.max_rate {
            let _ = writeln!(s, "\nmax rate (plant = inner, outer 250 Hz):");
            for t in &m.trials {
                let _ = writeln!(
                    s,
                    "  {:>6} Hz{}  {}  misses {:.2} %, lag {:.1} ms, e2e p99 {:.0} µs, plant compute p99 {:.0} µs, wake p99 plant {:.0} / inner {:.0} µs{}",
                    t.hz,
                    if t.attempt > 1 { " (retry)" } else { "        " },
                    if t.held { "held  " } else { "FAILED" },
                    100.0 * t.plant_miss_fraction,
                    t.plant_lag_max_ms,
                    t.end_to_end_p99_us,
                    t.plant_compute_p99_us,
                    t.plant_wake_p99_us,
                    t.inner_wake_p99_us,
                    t.why.as_ref().map(|w| format!(": {w}")).unwrap_or_default()
                );
            }
            let _ = writeln!(
                s,
                "  highest rate held: {}",
                m.highest_held_hz
                    .map(|h| format!("{h} Hz"))
                    .unwrap_or_else(|| "none".into())
            );
            if !m.held_above.is_empty() {
                let _ = writeln!(
                    s,
                    "  held as well, above a rate that failed (not to be relied on): {:?} Hz",
                    m.held_above
                );
            }
            if let Some(l) = &m.limit {
                let _ = writeln!(s, "  limit: {l}");
            }
        }
        s
    }
}

#[cfg(test)]
mod rate_tests {
    use super::*;

    fn t(hz: u32, held: bool, attempt: u32) -> RateTrial {
        RateTrial {
            hz,
            held,
            why: (!held).then(|| "missed".to_string()),
            plant_miss_fraction: 0.0,
            plant_lag_max_ms: 0.0,
            end_to_end_p99_us: 0.0,
            plant_compute_p99_us: 0.0,
            plant_wake_p99_us: 0.0,
            inner_wake_p99_us: 0.0,
            attempt,
        }
    }

    #[test]
    fn the_rate_held_is_the_top_of_the_run_of_held_rates() {
        // 8 kHz failed twice, 10 kHz held once after it: 5 kHz is what the machine holds.
        let trials = [
            t(1000, true, 1),
            t(5000, true, 1),
            t(8000, false, 1),
            t(8000, false, 2),
            t(10000, true, 1),
            t(20000, false, 1),
            t(20000, false, 2),
        ];
        assert_eq!(judge_rates(&trials), (Some(5000), vec![10000]));
    }

    #[test]
    fn a_retry_that_holds_decides_the_rate() {
        let trials = [t(1000, true, 1), t(2000, false, 1), t(2000, true, 2)];
        assert_eq!(judge_rates(&trials), (Some(2000), vec![]));
        assert_eq!(
            judge_rates(&[t(1000, false, 1), t(1000, false, 2)]),
            (None, vec![])
        );
        assert_eq!(judge_rates(&[]), (None, vec![]));
    }
}
