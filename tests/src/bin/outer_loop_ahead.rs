//! A position-loop binary of a researcher's own: the stack's process
//! (`rt_shell::task::position`) with the built-in laws and `ahead_p`
//! (`stack_tests::outside_laws`). Put in a directory as `outer_loop`, the stack runs it.

use clap::Parser;
use rt_shell::args::LoopArgs;
use std::process::ExitCode;

/// The position loop, with the outside law `ahead_p` in its registry.
#[derive(Parser)]
#[command(name = "outer_loop", about)]
struct Cli {
    #[command(flatten)]
    args: LoopArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    rt_shell::task::position::main(&cli.args, &stack_tests::outside_laws::position_registry())
}
