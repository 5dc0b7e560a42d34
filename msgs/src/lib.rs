//! `msgs`: the model and configuration every process shares.
//!
//! What two crates must compute identically lives here: the configuration ([`config`]), the
//! robot's dynamics coefficients that both the plant and the velocity loop need ([`robot`]),
//! the discrete disturbance observer of both loops ([`observer`]) and the tick schedule with
//! the interval a law steps with ([`schedule`]). What travels between the processes (payloads,
//! topics, schemas) is the `wire` crate's. No I/O.

pub mod config;
pub mod observer;
pub mod robot;
pub mod schedule;

pub use config::{Config, ConfigError, Override};
