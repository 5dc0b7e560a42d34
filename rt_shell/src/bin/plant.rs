//! `plant`: The plant emulator of the stack (started by `supervisor run`). The process is
//! [`rt_shell::task::plant`]; it has no law to choose.

use clap::Parser;
use rt_shell::args::LoopArgs;
use rt_shell::task::plant;
use std::process::ExitCode;

/// The plant emulator of the stack (started by `supervisor run`).
#[derive(Parser)]
#[command(name = "plant", version, about)]
struct Cli {
    #[command(flatten)]
    args: LoopArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    plant::main(&cli.args)
}
