//! `sim`: the in-process simulation of a run and what is computed from it.
//!
//! - the simulator ([`Simulator`], [`simulate`]): the three loops in one thread on the tick
//!   schedule, bit for bit the stack's lockstep;
//! - [`trace`] (one row per plant tick), [`metrics`] (the errors, torques and timings of a run),
//!   [`gaps`] (the rules that decide a loop was silent), [`summary`] (what a run prints);
//! - [`bus`]: the messages of a run as one type, whichever way they were made;
//! - [`suite`] (`supervisor suite`), [`feasibility`] (the path rule of SPEC §8 as a warning),
//!   [`plots`] (every figure), [`config_file`] (loading a config file with its overrides), and
//!   [`wall`] (the date of a run, for names only).

pub mod bus;
pub mod config_file;
pub mod feasibility;
pub mod gaps;
pub mod metrics;
pub mod plots;
mod simulator;
pub mod suite;
pub mod summary;
pub mod trace;
pub mod wall;

pub use config_file::ConfigSource;
pub use simulator::*;
