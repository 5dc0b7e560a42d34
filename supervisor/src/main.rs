//! `supervisor`: the user's entry point to the stack.
//!
//! Exit codes: 0 success, 1 the run failed (diverged, a child died, a check failed),
//! 2 bad usage or bad configuration (one line naming the file and the key).

mod commands;

use ::sim::ConfigSource;
use clap::{Args, CommandFactory, Parser, Subcommand};
use commands::Failure;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "supervisor",
    version,
    about = "Real-time control stack for a slipping differential-drive robot: simulate, run, record, replay, report",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run plant + outer + inner loop in one process, in lockstep (deterministic, fast).
    Sim(commands::sim::SimArgs),
    /// Run the multi-process stack (plant, inner_loop, outer_loop over iceoryx2), realtime or lockstep.
    Run(commands::run::RunArgs),
    /// Tools on recorded MCAP logs: info, export, plot, play, resim, recover.
    Replay(commands::replay::ReplayArgs),
    /// Run the paper's four cases and the sweeps; write REPRODUCTION.md and figures/*.png.
    Report(commands::report::ReportArgs),
    /// Benchmarks: `bench sim` measures the in-process simulator, `bench stack` the multi-process
    /// stack beside a bare iceoryx2 ping-pong.
    Bench(commands::bench::BenchArgs),
    /// Fault-injection campaign on the real stack: stalls, kills, NaN, CPU load; a table of
    /// what was detected, how fast the plant was safe, and whether each case passed.
    Faults(commands::faults::FaultsArgs),
    /// Timing and jitter: the stack's wake-up latency beside cyclictest, idle and under load,
    /// as histograms (PNG, CSV) and percentiles; `--max-rate` finds the highest rate it holds.
    Latency(commands::latency::LatencyArgs),
    /// Paths: `path check FILE|NAME` says whether the robot can follow one (SPEC §8).
    Path(commands::path::PathArgs),
    /// Every position law on a table of 14 paths at several torque limits, with a 100 ms stall
    /// of the velocity loop in each: a table judged against the targets on the feasible paths
    /// (exit 1 iff the first law misses one), suite.md, suite.json and a figure per path.
    Suite(commands::suite::SuiteArgs),
    /// Print a reference generated from what it describes: `docs cli` (docs/CLI.md, every
    /// command and option), `docs config` (docs/CONFIG.md, every configuration key).
    Docs(commands::docs::DocsArgs),
}

/// Options that choose and adjust the configuration; shared by every command that runs.
#[derive(Args, Clone)]
pub struct ConfigArgs {
    /// TOML configuration file (default: the embedded oval scenario, = config/oval.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The paper's scenario: shorthand for `--set scenario.path=…` (oval = the default).
    #[arg(long, value_parser = ["oval", "heart"], conflicts_with = "path")]
    pub scenario: Option<String>,
    /// The reference path: a built-in (oval, heart, circle, figure8, lane_change, sine_lane,
    /// rounded_rect, random; parameters under `[scenario.<name>]`) or a CSV file with header
    /// `t,x,y[,vx,vy[,ax,ay]]`. Shorthand for `--set scenario.path=…`; `supervisor path check`
    /// says whether the robot can follow it.
    #[arg(long, value_name = "FILE|NAME")]
    pub path: Option<String>,
    /// The position law: shorthand for `--set controller.law=…` (slip = the default, pid,
    /// crab, lookahead, switch, smc; `dob` = the paper's DOB family). Its keys go in
    /// `[controller.<law>]`.
    #[arg(long, value_name = "LAW")]
    pub controller: Option<String>,
    /// Run length in s: shorthand for `--set scenario.duration_s=…`.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Override one key, applied before validation (repeatable), e.g. `plant.slip_scale=0`.
    /// Every key is listed in config/oval.toml and docs/CONFIG.md.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    /// The options that choose the configuration (`--config`, `--scenario`, `--path`,
    /// `--controller`, `--set`), as arguments for a child `supervisor run`; `--duration` is
    /// left to the caller, which sets each run's length.
    pub fn pass_through(&self) -> Vec<String> {
        let mut a = Vec::new();
        let mut push = |flag: &str, v: String| {
            a.push(flag.to_string());
            a.push(v);
        };
        if let Some(f) = &self.config {
            push("--config", f.display().to_string());
        }
        if let Some(s) = &self.scenario {
            push("--scenario", s.clone());
        }
        if let Some(p) = &self.path {
            push("--path", p.clone());
        }
        if let Some(k) = &self.controller {
            push("--controller", k.clone());
        }
        for s in &self.sets {
            push("--set", s.clone());
        }
        a
    }

    /// Loads and validates; a bad configuration is a usage failure (exit 2).
    pub fn load(&self) -> Result<msgs::Config, Failure> {
        let mut extra = Vec::new();
        if let Some(d) = self.duration {
            extra.push(("scenario.duration_s".to_string(), d.to_string()));
        }
        ConfigSource {
            file: self.config.as_deref(),
            scenario: self.scenario.as_deref().or(self.path.as_deref()),
            controller: self.controller.as_deref(),
            extra,
            sets: &self.sets,
        }
        .load()
        .map_err(|e| Failure::Usage(format!("config error: {e}")))
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Sim(a) => commands::sim::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::Replay(a) => commands::replay::run(a),
        Command::Report(a) => commands::report::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Faults(a) => commands::faults::run(a),
        Command::Latency(a) => commands::latency::run(a),
        Command::Path(a) => commands::path::run(a),
        Command::Suite(a) => commands::suite::run(a),
        Command::Docs(a) => commands::docs::run(a, Cli::command()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(m)) => {
            eprintln!("supervisor: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Run(m)) => {
            eprintln!("supervisor: {m}");
            ExitCode::from(1)
        }
    }
}
