//! `outer_loop`: The position loop of the stack (started by `supervisor run`). The process is
//! [`rt_shell::task::position`]; this binary names its laws.

use clap::Parser;
use rt_shell::args::LoopArgs;
use rt_shell::task::position;
use std::process::ExitCode;

/// The position loop of the stack (started by `supervisor run`).
#[derive(Parser)]
#[command(name = "outer_loop", version, about)]
struct Cli {
    #[command(flatten)]
    args: LoopArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    position::main(&cli.args, outer_loop::law::LAWS)
}
