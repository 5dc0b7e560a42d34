//! `inner_loop`: The velocity loop of the stack (started by `supervisor run`). The process is
//! [`rt_shell::task::velocity`]; this binary names its laws.

use clap::Parser;
use rt_shell::args::LoopArgs;
use rt_shell::task::velocity;
use std::process::ExitCode;

/// The velocity loop of the stack (started by `supervisor run`).
#[derive(Parser)]
#[command(name = "inner_loop", version, about)]
struct Cli {
    #[command(flatten)]
    args: LoopArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    velocity::main(&cli.args, inner_loop::law::VELOCITY_LAWS)
}
