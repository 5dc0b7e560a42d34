//! `supervisor sim`: the in-process lockstep simulator.

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use sim::metrics::Accumulator;
use sim::summary::SimSummary;
use sim::trace;
use sim::Simulator;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    #[command(flatten)]
    pub output: super::RunOutput,
    /// Record every topic to an MCAP log (the same topics and schemas as `supervisor run`).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// With --out: slow the simulation to X times real time (e.g. 1 = real time).
    #[arg(long, value_name = "X", requires = "out", value_parser = parse_pace)]
    pub pace: Option<f64>,
    /// With --out: also serve every recorded channel live over the Foxglove WebSocket protocol
    /// on ADDR (default 127.0.0.1:8765; port 0 picks a free one); the address is printed.
    /// Without --pace the simulation is then paced at 1 (real time).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, requires = "out", default_missing_value = runlog::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Emulate a stall of a loop process (repeatable): LOOP (inner_loop or outer_loop) does not
    /// step for MS ms from each time T (s), as after a SIGSTOP of the real stack; the gates then
    /// run their realtime rules. E.g. `--stall inner_loop:250@1.5,2.1,2.7 --duration 12`
    /// is the velocity-loop case of `faults --quick`. Deterministic, no jitter (ARCHITECTURE.md,
    /// "Emulated stalls").
    #[arg(long, value_name = "LOOP:MS@T[,T...]", value_parser = sim::parse_stalls)]
    pub stall: Vec<Vec<sim::EmulatedStall>>,
}

/// `--pace`: a finite factor > 0.
fn parse_pace(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("expected a number > 0, got `{s}`")),
    }
}

/// Runs `supervisor sim`.
pub fn run(a: &SimArgs) -> Result<(), Failure> {
    let cfg = a.config.load()?;
    super::warn_if_infeasible(&cfg);
    let live = super::live_addr(a.live.as_deref())?;
    // Watching live: real time unless asked otherwise.
    let pace = a.pace.or(live.map(|_| 1.0));
    // Streamed: the metrics and the trace take each row as it comes, so a run's memory does
    // not grow with its length.
    let mut metrics = Accumulator::new(sim::metrics::Context::of(&cfg), cfg.metrics, cfg.ticks());
    let mut trace = match &a.output.trace {
        Some(p) => Some(trace::CsvWriter::create(p).map_err(|e| Failure::Run(e.to_string()))?),
        None => None,
    };
    let stalls: Vec<_> = a.stall.iter().flatten().copied().collect();
    let end = cfg.duration_s();
    if let Some(s) = stalls.iter().find(|s| s.at_s >= end) {
        return Err(Failure::Usage(format!(
            "--stall: a stall at {} s starts after the run's end ({end} s)",
            s.at_s
        )));
    }
    let mut sim = Simulator::with_stalls(&cfg, &stalls);
    let mut rec = match &a.out {
        Some(p) => {
            let rec = runlog::record::SimRecording::start(p, &cfg, pace, live)
                .map_err(super::record_failure)?;
            if let Some(addr) = rec.live_addr() {
                super::print_live(addr);
            }
            Some(rec)
        }
        None => None,
    };
    let start = Instant::now();
    let result = sim.run(|r| {
        let row = r.row();
        metrics.push(&row);
        if let Some(t) = &mut trace {
            t.row(&row);
        }
        if let Some(rec) = &mut rec {
            rec.tick(r);
        }
    });
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(rec) = rec {
        let outcome = result.clone().map_err(|e| e.to_string());
        let st = rec
            .finish(outcome, wall_s)
            .map_err(|e| Failure::Run(format!("recording failed: {e}")))?;
        if let Some(l) = &st.live {
            super::print_live_stats(l);
        }
    }
    if let Some(t) = trace {
        t.finish().map_err(|e| Failure::Run(e.to_string()))?;
    }
    let ticks = result.map_err(|e| {
        Failure::Run(format!(
            "{} / {}: {e}; no metrics reported",
            cfg.scenario.path.as_str(),
            cfg.controller.kind.name()
        ))
    })?;
    let mut summary = SimSummary::new(&cfg, ticks, wall_s, metrics.finish());
    summary.emulated_stalls = stalls;
    super::print_json_or_table(a.output.json, &summary, || summary.table());
    Ok(())
}
