//! `supervisor run`: the multi-process stack (plant, inner_loop, outer_loop over iceoryx2).

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use msgs::config::ClockMode;
use std::path::PathBuf;
use supervisor::stack::{self, RunOptions};

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// `realtime`: every loop on its own period at its SCHED_FIFO priority (timing is real);
    /// `lockstep`: simulated time, every hand-off waited for (bit-identical to `supervisor sim`).
    #[arg(long, value_parser = ["realtime", "lockstep"], default_value = "realtime")]
    pub clock: String,
    #[command(flatten)]
    pub output: super::RunOutput,
    /// Record every topic to this MCAP log (default: runs/<UTC date-time>.mcap, with -2, -3, …
    /// when a run that started in the same second has the name).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: Option<PathBuf>,
    /// Also serve every recorded channel live over the Foxglove WebSocket protocol on ADDR
    /// (default 127.0.0.1:8765; port 0 picks a free one); the address is printed. Open it in
    /// Foxglove with "Open connection" → "Foxglove WebSocket". A slow viewer never costs the
    /// log a message.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = runlog::live::DEFAULT_ADDR)]
    pub live: Option<String>,
}

impl RunArgs {
    /// The clock chosen.
    pub fn clock_mode(&self) -> ClockMode {
        if self.clock == "lockstep" {
            ClockMode::Lockstep
        } else {
            ClockMode::Realtime
        }
    }
}

/// Runs `supervisor run`.
pub fn run(a: &RunArgs) -> Result<(), Failure> {
    let cfg = a.config.load()?;
    super::warn_if_infeasible(&cfg);
    let live = super::live_addr(a.live.as_deref())?;
    let bin_dir = stack::default_bin_dir().map_err(|e| Failure::Run(e.to_string()))?;
    stack::install_stop_signals();
    let opts = RunOptions {
        cfg,
        clock: a.clock_mode(),
        bin_dir,
        trace: a.output.trace.clone(),
    };
    let log = a
        .out
        .clone()
        .unwrap_or_else(runlog::record::claim_default_out_path);
    let mut rec = runlog::record::RunRecording::start(&log, &opts.cfg, opts.clock, live)
        .map_err(super::record_failure)?;
    if let Some(addr) = rec.live_addr() {
        super::print_live(addr);
    }
    let out = stack::run_stack(&opts, Some(&mut rec)).map_err(|e| Failure::Run(e.to_string()))?;
    let st = rec
        .finish()
        .map_err(|e| Failure::Run(format!("recording failed: {e}")))?;
    if let Some(l) = &st.live {
        super::print_live_stats(l);
    }
    eprintln!(
        "recorded {} messages to {} ({} bytes, {:.2} MB/s; {} dropped by the recorder's queue; \
         writer thread {:.2} s CPU = {:.1} % of one core)",
        st.messages,
        log.display(),
        st.bytes,
        st.bytes as f64 / st.wall_s.max(1e-9) / 1e6,
        st.queue_full,
        st.writer_cpu_s,
        100.0 * st.writer_cpu_s / st.wall_s.max(1e-9)
    );
    super::print_json_or_table(a.output.json, &out.summary, || out.summary.table());
    match out.summary.failure {
        Some(f) => Err(Failure::Run(f)),
        None => Ok(()),
    }
}
