//! `supervisor latency`: wake-up latency of the real stack beside cyclictest, idle and under
//! load (see `supervisor::latency`).

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use std::path::PathBuf;
use supervisor::latency::LatencyOptions;
use supervisor::load::LoadKind;

#[derive(Args)]
pub struct LatencyArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Load during each measurement: none, cpu, io, vm, a comma-separated list, or all
    /// (= none,cpu,io,vm). stress-ng at normal priority when installed.
    #[arg(long, default_value = "none", value_name = "LOADS")]
    pub load: String,
    /// cyclictest's wake-up interval, µs (default: the plant's period).
    #[arg(long, value_name = "N")]
    pub interval_us: Option<u64>,
    /// Where the histogram PNG and CSV per load and the stack logs go (default:
    /// runs/latency-<UTC date-time>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also search the highest plant/inner rate this machine holds (short runs at 1, 2, 4, 5,
    /// 8, 10, 20 kHz, each --duration long, judged by deadline misses and lag).
    #[arg(long)]
    pub max_rate: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `supervisor latency`.
pub fn run(a: &LatencyArgs) -> Result<(), Failure> {
    let cfg = a.config.load()?;
    let loads: Vec<LoadKind> = if a.load == "all" {
        vec![LoadKind::None, LoadKind::Cpu, LoadKind::Io, LoadKind::Vm]
    } else {
        a.load
            .split(',')
            .map(|s| {
                LoadKind::parse(s.trim()).ok_or_else(|| {
                    Failure::Usage(format!(
                        "--load {}: unknown load {s:?}; use none, cpu, io, vm, a list of them, or all",
                        a.load
                    ))
                })
            })
            .collect::<Result<_, _>>()?
    };
    if a.interval_us == Some(0) {
        return Err(Failure::Usage("--interval-us must be positive".into()));
    }
    // `--duration` sets the run length of each series (default 10 s, not the scenario's).
    let duration_s = a.config.duration.unwrap_or(10.0);
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        return Err(Failure::Usage(format!(
            "--duration {duration_s}: must be positive"
        )));
    }
    let opts = LatencyOptions {
        children: super::campaign_children("latency", &a.config, a.out.as_deref())?,
        cfg,
        duration_s,
        loads,
        interval_us: a.interval_us,
    };
    eprintln!(
        "supervisor latency: {} load(s) × (cyclictest + stack) of {duration_s} s each{}; output in {}",
        opts.loads.len(),
        if a.max_rate { ", then the rate search" } else { "" },
        opts.children.out_dir.display()
    );
    let mut report = opts
        .run(|r| {
            eprintln!(
                "  load {}: cyclictest {}, stack {}",
                r.load,
                r.cyclictest
                    .as_ref()
                    .map(|c| format!("p99 {:.1} µs", c.wake.p99_us))
                    .unwrap_or_else(|| "absent".into()),
                r.stack_failure
                    .as_deref()
                    .map(|f| format!("failed: {f}"))
                    .unwrap_or_else(|| "done".into())
            )
        })
        .map_err(|e| Failure::Run(e.to_string()))?;
    if a.max_rate {
        let rates = [1000, 2000, 4000, 5000, 8000, 10_000, 20_000];
        report.max_rate = Some(opts.max_rate(&rates, |t| {
            eprintln!(
                "  {} Hz{}: {}",
                t.hz,
                if t.attempt > 1 { " (retry)" } else { "" },
                if t.held {
                    "held".to_string()
                } else {
                    format!("failed: {}", t.why.as_deref().unwrap_or(""))
                }
            )
        }));
    }
    super::print_json_or_table(a.json, &report, || report.table());
    Ok(())
}
