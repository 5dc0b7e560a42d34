//! `supervisor bench stack`: the multi-process stack's figures, side by side in one invocation:
//! lockstep real-time factor (as configured, and with all three loops on CPU 0), a bare iceoryx2
//! ping-pong at the plant's rate and priority, and a realtime run's end-to-end latency and
//! wake-up jitter. Measures and reports; asserts nothing.

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use msgs::config::{ClockMode, Config};
use serde::Serialize;
use supervisor::stack::pingpong::{self, PingPongReport};
use supervisor::stack::{self, RunOptions};

#[derive(Args)]
pub struct BenchStackArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Lockstep runs per variant (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    /// Length of the realtime run, s.
    #[arg(long, default_value_t = 5.0)]
    pub realtime_s: f64,
    /// Round trips of the bare ping-pong (at the plant's rate).
    #[arg(long, default_value_t = 5000)]
    pub rounds: u64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args)]
pub struct PongArgs {
    /// iceoryx2 prefix of the ping-pong run.
    #[arg(long)]
    pub namespace: String,
    /// iceoryx2 root directory.
    #[arg(long)]
    pub root: std::path::PathBuf,
    /// SCHED_FIFO priority (0 = normal).
    #[arg(long, default_value_t = 80)]
    pub priority: u8,
}

#[derive(Serialize)]
struct Lockstep {
    variant: &'static str,
    realtime_factor: Vec<f64>,
    median: f64,
}

#[derive(Serialize)]
struct Report {
    machine: String,
    lockstep: Vec<Lockstep>,
    ping_pong: PingPongReport,
    realtime: serde_json::Value,
    e2e_p50_over_ping_pong_p50: f64,
    /// The inner loop's wake-up p99 (state published → loop running) over the bare one-way
    /// wake-up p99 of the ping-pong.
    inner_wake_p99_over_one_way_p99: Option<f64>,
}

fn run_once(cfg: &Config, clock: ClockMode) -> Result<sim::summary::RunSummary, Failure> {
    let opts = RunOptions {
        cfg: cfg.clone(),
        clock,
        bin_dir: stack::default_bin_dir().map_err(|e| Failure::Run(e.to_string()))?,
        trace: None,
    };
    let out = stack::run_stack(&opts, None).map_err(|e| Failure::Run(e.to_string()))?;
    match &out.summary.failure {
        Some(f) => Err(Failure::Run(format!("{} run failed: {f}", clock.name()))),
        None => Ok(out.summary),
    }
}

/// Runs `supervisor bench stack`.
pub fn stack(a: &BenchStackArgs) -> Result<(), Failure> {
    if a.runs == 0 {
        return Err(Failure::Usage("--runs must be at least 1".into()));
    }
    let cfg = a.config.load()?;
    stack::install_stop_signals();
    let mut pinned = cfg.clone();
    for l in [
        &mut pinned.realtime.plant,
        &mut pinned.realtime.inner,
        &mut pinned.realtime.outer,
    ] {
        l.cpu = Some(0);
    }
    // The placement lockstep had before the loops were co-located by default: the plant on
    // one CPU, both controllers on the other (only on a machine with two CPUs or more).
    let mut spread = cfg.clone();
    let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get());
    spread.realtime.plant.cpu.get_or_insert(0);
    spread.realtime.inner.cpu.get_or_insert(1.min(ncpu - 1));
    spread.realtime.outer.cpu.get_or_insert(1.min(ncpu - 1));
    let mut lockstep = Vec::new();
    for (variant, c) in [
        (
            "as configured (loops without a cpu share the last CPU)",
            &cfg,
        ),
        ("all loops on CPU 0", &pinned),
        ("spread: plant on CPU 0, loops on CPU 1", &spread),
    ] {
        let mut f = Vec::new();
        for _ in 0..a.runs {
            f.push(run_once(c, ClockMode::Lockstep)?.sim.realtime_factor);
        }
        let mut s = f.clone();
        s.sort_by(f64::total_cmp);
        lockstep.push(Lockstep {
            variant,
            median: s[s.len() / 2],
            realtime_factor: f,
        });
    }
    let exe = std::env::current_exe().map_err(|e| Failure::Run(e.to_string()))?;
    let pp = pingpong::ping_pong(
        &exe,
        cfg.realtime.plant.priority,
        cfg.rates.plant_hz as f64,
        a.rounds,
        200,
    )
    .map_err(|e| Failure::Run(e.to_string()))?;
    let mut rt_cfg = cfg.clone();
    rt_cfg.scenario.duration_s = Some(a.realtime_s);
    let rt = run_once(&rt_cfg, ClockMode::Realtime)?;
    let e2e = rt.timing.end_to_end.unwrap_or_default();
    let ratio = e2e.p50_us / pp.rtt.p50_us.max(1e-9);
    let inner_wake = rt.timing.inner_loop.as_ref().map(|r| r.timing.wake_latency);
    let inner_p99_over_one_way_p99 = inner_wake.map(|w| w.p99_us / pp.one_way.p99_us.max(1e-9));
    let realtime = serde_json::json!({
        "duration_s": a.realtime_s,
        "end_to_end": e2e,
        "inner_wake_latency": inner_wake,
        "plant_wake_latency": rt.timing.plant.as_ref().map(|r| r.timing.wake_latency),
        "outer_wake_latency": rt.timing.outer_loop.as_ref().map(|r| r.timing.wake_latency),
        "safe_state_ticks": rt.safety.safe_state_ticks,
        "rms_m": rt.sim.metrics.error.rms_m,
    });
    let report = Report {
        machine: supervisor::latency::machine(),
        lockstep,
        ping_pong: pp,
        realtime,
        e2e_p50_over_ping_pong_p50: ratio,
        inner_wake_p99_over_one_way_p99: inner_p99_over_one_way_p99,
    };
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&report).expect("report serialises")
        );
        return Ok(());
    }
    println!("machine: {}", report.machine);
    for l in &report.lockstep {
        println!(
            "lockstep {} ({}): real-time factor median {:.1}x  (runs: {})",
            cfg.scenario.path.as_str(),
            l.variant,
            l.median,
            l.realtime_factor
                .iter()
                .map(|f| format!("{f:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let p = &report.ping_pong.rtt;
    println!(
        "bare iceoryx2 ping-pong ({} round trips at {:.0} Hz, SCHED_FIFO {}): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        report.ping_pong.rounds, report.ping_pong.rate_hz, report.ping_pong.rt.priority, p.p50_us, p.p99_us, p.max_us
    );
    let o = &report.ping_pong.one_way;
    println!(
        "bare iceoryx2 one-way wake-up (published → the other side running): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        o.p50_us, o.p99_us, o.max_us
    );
    println!(
        "stack end-to-end state → torque ({} samples): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs  ({:.2}x the bare round trip)",
        e2e.count, e2e.p50_us, e2e.p99_us, e2e.max_us, ratio
    );
    for (name, r) in [
        ("plant", &rt.timing.plant),
        ("inner_loop", &rt.timing.inner_loop),
        ("outer_loop", &rt.timing.outer_loop),
    ] {
        if let Some(r) = r {
            let w = &r.timing.wake_latency;
            println!(
                "{name:<11} wake-up latency min/p50/p99/p99.9/max: {:.1}/{:.1}/{:.1}/{:.1}/{:.1} µs",
                w.min_us, w.p50_us, w.p99_us, w.p999_us, w.max_us
            );
            if name == "inner_loop" {
                println!(
                    "            p99 = {:.2}x the bare one-way wake-up p99",
                    w.p99_us / o.p99_us.max(1e-9)
                );
            }
        }
    }
    Ok(())
}

/// Runs the hidden `supervisor bench pong` (the echo side of the ping-pong).
pub fn pong(a: &PongArgs) -> Result<(), Failure> {
    let ns = rt_shell::ipc::Namespace {
        prefix: a.namespace.clone(),
        root: a.root.clone(),
    };
    rt_shell::rt::die_with_parent(None);
    pingpong::pong(&ns, a.priority).map_err(|e| Failure::Run(e.to_string()))
}
