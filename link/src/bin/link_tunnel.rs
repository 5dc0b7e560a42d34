//! `link_tunnel`: runs one [`link::Link`] for a run namespace until SIGTERM or SIGINT.

use anyhow::Context;
use clap::Parser;
use link::{Link, LinkOptions, ZenohOptions};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Carry a run namespace's iceoryx2 topics (publish-subscribe and events) to the other hosts
/// over Zenoh, through iceoryx2's own tunnel, until SIGTERM or SIGINT.
#[derive(Debug, Parser)]
#[command(name = "link_tunnel", version)]
struct Cli {
    /// iceoryx2 prefix of the run namespace, e.g. `wmr1234x567_`.
    #[arg(long)]
    prefix: String,
    /// iceoryx2 root directory of the run namespace (the run directory's `iox`).
    #[arg(long)]
    root: PathBuf,
    /// A Zenoh configuration file (JSON5) to start from; the options below override it.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// A Zenoh endpoint to listen on, e.g. `tcp/10.0.0.1:7447` (repeatable; none given: the
    /// file's or Zenoh's default, every interface at a random port).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// A Zenoh endpoint to connect to (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Multicast scouting on or off (unset: the file's or Zenoh's default, on).
    #[arg(long, value_name = "on|off", value_parser = parse_on_off)]
    multicast_scouting: Option<bool>,
    /// Bridge only this service (exact name; repeatable; none: every service).
    #[arg(long, value_name = "SERVICE")]
    only: Vec<String>,
    /// Discovery period, in ms (a new service is bridged within about this).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    discover_ms: u64,
    /// Least time between two cycles of the link's thread, in µs (bounds its rate).
    #[arg(long, default_value_t = 50)]
    min_cycle_us: u64,
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("expected on or off, got {s:?}")),
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("link_tunnel: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGTERM, handler);
        libc::signal(libc::SIGINT, handler);
    }
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let zenoh = ZenohOptions {
        config_file: cli.zenoh_config,
        listen: (!cli.listen.is_empty()).then_some(cli.listen),
        connect: (!cli.connect.is_empty()).then_some(cli.connect),
        multicast_scouting: cli.multicast_scouting,
    };
    let options = LinkOptions {
        discover_period: Duration::from_millis(cli.discover_ms),
        min_cycle: Duration::from_micros(cli.min_cycle_us),
        only: cli.only,
        ..LinkOptions::default()
    };
    let link = Link::open(&cli.prefix, &cli.root, &zenoh, &options).with_context(|| {
        format!(
            "opening the link of {} in {}",
            cli.prefix,
            cli.root.display()
        )
    })?;
    println!(
        "link_tunnel: ready ({} in {})",
        cli.prefix,
        cli.root.display()
    );
    while !STOP.load(Ordering::Relaxed) {
        if !link.is_running() {
            anyhow::bail!("the link's thread ended");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let s = link.stats();
    eprintln!(
        "link_tunnel: stopping after {} cycles, {} discoveries ({} failed), {} propagations with \
         a failed bridge, {} throttled, {} changes of the bridged set",
        s.cycles.load(Ordering::Relaxed),
        s.discoveries.load(Ordering::Relaxed),
        s.discover_errors.load(Ordering::Relaxed),
        s.propagate_errors.load(Ordering::Relaxed),
        s.throttled.load(Ordering::Relaxed),
        s.bridged_changes.load(Ordering::Relaxed),
    );
    link.stop();
    Ok(())
}
