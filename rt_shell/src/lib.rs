//! `rt_shell`: the loop processes (`plant`, `inner_loop`, `outer_loop`), the shell around their
//! pure libraries. No control law is written here: the loops build theirs from a registry.
//!
//! - [`rt`]: real-time set-up of the calling thread (SCHED_FIFO, mlockall, CPU affinity, 1 ns
//!   timer slack, death with the parent) and a record of what was actually in force.
//! - [`clock`]: CLOCK_MONOTONIC reads and the absolute-deadline periodic timer.
//! - [`ipc`]: the run's iceoryx2 namespace (prefix + root), the topics' shared QoS, and the
//!   paired publish-subscribe + event ports.
//! - [`stats`]: per-loop timing histograms (allocated at start, never in the hot path) and the
//!   end-of-run report each process writes for the supervisor.
//! - [`process`]: readiness, the common start, the stop, the per-topic counters.
//! - [`args`]: the command line every loop process accepts.
//! - [`fault`]: the SIGUSR1 hook with which `supervisor faults` makes a loop publish NaN.
//! - [`task`]: the three loop processes around their pure libraries (`plant`, `inner_loop`,
//!   `outer_loop`); the binaries `plant`, `inner_loop` and `outer_loop` (src/bin/) call them.

pub mod args;
pub mod clock;
pub mod fault;
pub mod ipc;
pub mod process;
pub mod rt;
pub mod runtime;
pub mod stats;
pub mod task;
