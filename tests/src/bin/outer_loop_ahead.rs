//! A position-loop binary of a researcher's own: the stack's process
//! (`rt_shell::task::position`) with the built-in laws and `ahead_p`
//! (`stack_tests::outside_laws`). Put in a directory as `outer_loop`, the stack runs it.

use rt_shell::args::LoopArgs;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = LoopArgs::parse_for(
        "outer_loop",
        "The position loop, with the outside law `ahead_p` in its registry.",
    );
    rt_shell::task::position::main(&args, &stack_tests::outside_laws::position_registry())
}
