//! One module per subcommand: its arguments and what it does. Shared types live here.

pub mod bench;
pub mod bench_stack;
pub mod config_docs;
pub mod docs;
pub mod faults;
pub mod latency;
pub mod path;
pub mod replay;
pub mod report;
pub mod run;
pub mod sim;
pub mod suite;

/// Prints SPEC §8's warning for a path that is not feasible at the configured limit (the run
/// goes ahead). The paper's oval and heart are left out: they sit at the slip's edge by design
/// (speed 1 m/s against |η̇| up to 1 m/s; the heart stops at its cusps), REPRODUCTION.md says so.
pub fn warn_if_infeasible(cfg: &msgs::Config) {
    if cfg.scenario.paper().is_some() {
        return;
    }
    if let Some(w) = ::sim::feasibility::warning(cfg) {
        eprintln!("supervisor: {w}");
    }
}

/// What a run (`run`, `sim`) prints, and the trace it writes.
#[derive(clap::Args)]
pub struct RunOutput {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write one CSV row per plant tick (t,x,y,theta,w_r,w_l,tau_r,tau_l,x_d,y_d,vd_r,vd_l).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<std::path::PathBuf>,
}

/// How a command failed, and so which exit code.
pub enum Failure {
    /// Bad usage or configuration: exit 2.
    Usage(String),
    /// The run itself failed: exit 1.
    Run(String),
}

/// `runs/<KIND>-<UTC date-time>`: where a campaign (`faults`, `latency`) writes by default.
fn default_out_dir(kind: &str) -> std::path::PathBuf {
    let p = runlog::record::default_out_path();
    let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
    std::path::PathBuf::from("runs").join(format!("{kind}-{}", stem.unwrap_or_default()))
}

/// The children of a campaign (`faults`, `latency`): this binary, as `supervisor run`s with the
/// configuration options of `config`, writing to `out` (default: [`default_out_dir`] of
/// `kind`).
pub fn campaign_children(
    kind: &str,
    config: &crate::ConfigArgs,
    out: Option<&std::path::Path>,
) -> Result<supervisor::campaign::Children, Failure> {
    let out_dir = out.map_or_else(|| default_out_dir(kind), |o| o.to_path_buf());
    let supervisor =
        std::env::current_exe().map_err(|e| Failure::Run(format!("current_exe: {e}")))?;
    Ok(supervisor::campaign::Children {
        supervisor,
        config_args: config.pass_through(),
        out_dir,
    })
}

/// Prints `value` as one line of JSON (`--json`), or else `table()` for the terminal.
pub fn print_json_or_table(
    json: bool,
    value: &impl serde::Serialize,
    table: impl FnOnce() -> String,
) {
    if json {
        println!(
            "{}",
            serde_json::to_string(value).expect("a summary serialises")
        );
    } else {
        print!("{}", table());
    }
}

/// The `--live [ADDR]` of a command, checked (a bad address is a usage error, exit 2).
pub fn live_addr(arg: Option<&str>) -> Result<Option<std::net::SocketAddr>, Failure> {
    arg.map(runlog::live::parse_addr)
        .transpose()
        .map_err(|e| Failure::Usage(e.to_string()))
}

/// A recorder that did not start: an address the live server cannot listen on is a usage
/// error (exit 2), anything else a run failure.
pub fn record_failure(e: runlog::record::RecordError) -> Failure {
    match e {
        runlog::record::RecordError::Live(l) => Failure::Usage(l.to_string()),
        other => Failure::Run(other.to_string()),
    }
}

/// The line a viewer (or a test) reads the address from.
pub fn print_live(addr: std::net::SocketAddr) {
    eprintln!(
        "live: Foxglove WebSocket server on ws://{addr} (Foxglove: Open connection → Foxglove \
         WebSocket; layout: foxglove/layout.json)"
    );
}

/// What the live side did, one line at the end.
pub fn print_live_stats(l: &runlog::live::LiveStats) {
    eprintln!(
        "live: {} messages forwarded to viewers ({} at most at once), {} dropped by the live \
         queue (the log is not affected)",
        l.forwarded, l.max_viewers, l.dropped
    );
}
