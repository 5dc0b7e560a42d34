//! `plant`: the plant emulator of the stack (started by `supervisor run`).
//! The process is [`rt_shell::task::plant`].

use rt_shell::args::LoopArgs;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = LoopArgs::parse_for(
        "plant",
        "The plant emulator of the stack (started by `supervisor run`).",
    );
    rt_shell::task::plant::main(&args)
}
