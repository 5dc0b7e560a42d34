//! The command line every loop process accepts (the supervisor fills it in).

use crate::ipc::Namespace;
use clap::{Args, FromArgMatches};
use msgs::config::{ClockMode, Config, EMBEDDED};
use std::path::PathBuf;

/// Options of `plant`, `inner_loop` and `outer_loop`.
#[derive(Args, Debug, Clone)]
pub struct LoopArgs {
    /// The resolved configuration (TOML), as written by `supervisor run` into the run directory.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// iceoryx2 prefix of the run (every shared-memory file of the run starts with it).
    #[arg(long, value_name = "PREFIX")]
    pub namespace: String,
    /// iceoryx2 root directory of the run.
    #[arg(long, value_name = "DIR")]
    pub root: PathBuf,
    /// `realtime` (own periods, wall clock) or `lockstep` (simulated time, every hand-off waited for).
    #[arg(long, value_parser = ["realtime", "lockstep"], default_value = "realtime")]
    pub clock: String,
    /// Where to write the end-of-run timing report (JSON).
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Exit at once if the parent is not this pid (set by the supervisor; closes the race of
    /// PR_SET_PDEATHSIG with a parent that died first).
    #[arg(long, value_name = "PID")]
    pub parent_pid: Option<u32>,
}

impl LoopArgs {
    /// The command line of the loop binary `name` (`about`: its one-line description), parsed
    /// by clap: `--help`, `--version` and usage errors (exit code 2) as every command has them.
    pub fn parse_for(name: &'static str, about: &'static str) -> LoopArgs {
        let cmd = clap::Command::new(name)
            .about(about)
            .version(env!("CARGO_PKG_VERSION"));
        let m = LoopArgs::augment_args(cmd).get_matches();
        LoopArgs::from_arg_matches(&m).unwrap_or_else(|e| e.exit())
    }

    /// The configuration: the file, or the embedded default when none is given.
    pub fn load_config(&self) -> Result<Config, LoadError> {
        match &self.config {
            None => Ok(Config::from_toml_str("", EMBEDDED, &[])?),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| LoadError::Read {
                    path: p.clone(),
                    source,
                })?;
                Ok(Config::from_toml_str(&text, &p.display().to_string(), &[])?)
            }
        }
    }

    /// The clock.
    pub fn clock_mode(&self) -> ClockMode {
        if self.clock == "lockstep" {
            ClockMode::Lockstep
        } else {
            ClockMode::Realtime
        }
    }

    /// The namespace of the run.
    pub fn namespace(&self) -> Namespace {
        Namespace {
            prefix: self.namespace.clone(),
            root: self.root.clone(),
        }
    }
}

/// Why a loop process could not load its configuration.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("{}: cannot read the file: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It does not validate.
    #[error(transparent)]
    Config(#[from] msgs::config::ConfigError),
}

/// Prints `NAME: config error: …` and gives exit code 2, the code of a bad configuration.
pub fn config_error(name: &str, e: &dyn std::fmt::Display) -> std::process::ExitCode {
    eprintln!("{name}: config error: {e}");
    std::process::ExitCode::from(2)
}

/// What a loop process has once it has started (see [`run_process`]).
pub struct Started {
    /// The validated configuration of the run.
    pub cfg: Config,
    /// Its clock.
    pub clock: ClockMode,
    /// Its iceoryx2 node in the run's namespace.
    pub node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
}

/// The `main` of `plant`, `inner_loop` and `outer_loop`: die with the supervisor
/// (PR_SET_PDEATHSIG), load the configuration (a bad one: `NAME: config error: …`, exit code 2),
/// open the node `name`, then run `body`; an error from either is printed as `NAME: error` with
/// exit code 1.
pub fn run_process<E: std::fmt::Display>(
    name: &str,
    args: &LoopArgs,
    body: impl FnOnce(Started) -> Result<std::process::ExitCode, E>,
) -> std::process::ExitCode {
    crate::rt::die_with_parent(args.parent_pid);
    let cfg = match args.load_config() {
        Ok(c) => c,
        Err(e) => return config_error(name, &e),
    };
    let started = args.namespace().node(name).map(|node| Started {
        cfg,
        clock: args.clock_mode(),
        node,
    });
    let result = match started {
        Ok(s) => body(s).map_err(|e| format!("{e:#}")),
        Err(e) => Err(e.to_string()),
    };
    result.unwrap_or_else(|e| {
        eprintln!("{name}: {e}");
        std::process::ExitCode::from(1)
    })
}
