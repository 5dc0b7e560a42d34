//! A velocity-loop binary of a researcher's own: the stack's process
//! (`rt_shell::task::velocity`) with the built-in laws and `wheel_p`
//! (`stack_tests::outside_laws`). Put in a directory as `inner_loop`, the stack runs it.

use rt_shell::args::LoopArgs;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = LoopArgs::parse_for(
        "inner_loop",
        "The velocity loop, with the outside law `wheel_p` in its registry.",
    );
    rt_shell::task::velocity::main(&args, &stack_tests::outside_laws::velocity_registry())
}
