//! A velocity-loop binary of a researcher's own: the stack's process
//! (`rt_shell::task::velocity`) with the built-in laws and `wheel_p`
//! (`stack_tests::outside_laws`). Put in a directory as `inner_loop`, the stack runs it.

use clap::Parser;
use rt_shell::args::LoopArgs;
use std::process::ExitCode;

/// The velocity loop, with the outside law `wheel_p` in its registry.
#[derive(Parser)]
#[command(name = "inner_loop", about)]
struct Cli {
    #[command(flatten)]
    args: LoopArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    rt_shell::task::velocity::main(&cli.args, &stack_tests::outside_laws::velocity_registry())
}
