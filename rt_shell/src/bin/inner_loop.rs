//! `inner_loop`: the velocity loop of the stack (started by `supervisor run`).
//! The process is [`rt_shell::task::velocity`]; this binary names its laws.

use rt_shell::args::LoopArgs;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = LoopArgs::parse_for(
        "inner_loop",
        "The velocity loop of the stack (started by `supervisor run`).",
    );
    rt_shell::task::velocity::main(&args, inner_loop::law::VELOCITY_LAWS)
}
