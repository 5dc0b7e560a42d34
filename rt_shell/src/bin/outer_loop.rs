//! `outer_loop`: the position loop of the stack (started by `supervisor run`).
//! The process is [`rt_shell::task::position`]; this binary names its laws.

use rt_shell::args::LoopArgs;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = LoopArgs::parse_for(
        "outer_loop",
        "The position loop of the stack (started by `supervisor run`).",
    );
    rt_shell::task::position::main(&args, outer_loop::law::LAWS)
}
