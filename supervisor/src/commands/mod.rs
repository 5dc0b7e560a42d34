//! One module per subcommand: its arguments and what it does. Shared types live here.

pub mod bench;
pub mod bench_stack;
pub mod faults;
pub mod latency;
pub mod replay;
pub mod report;
pub mod run;
pub mod sim;

/// How a command failed, and so which exit code.
pub enum Failure {
    /// Bad usage or configuration: exit 2.
    Usage(String),
    /// The run itself failed: exit 1.
    Run(String),
}
