//! `msgs`: the contract between the processes of the stack.
//!
//! Everything that two crates must agree on lives here and nowhere else: the configuration
//! ([`config`]), the robot's dynamics coefficients that both the plant and the velocity loop
//! need ([`robot`]), the message payloads ([`messages`]) and the topic names ([`topics`]); and
//! the two pieces of arithmetic that every process must do identically: the discrete
//! disturbance observer of both loops ([`observer`]) and the tick schedule with the interval a
//! law steps with ([`schedule`]). No I/O.

pub mod config;
pub mod messages;
pub mod observer;
pub mod robot;
pub mod schedule;
pub mod topics;

pub use config::{Config, ConfigError, Override};
