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

/// The old path of `wire::messages`, until the import move (removed by its script).
pub use wire::messages;

/// The old topic names, until the import move (removed by its script, which rewrites each use
/// to `wire::topics::NAME.name`).
pub mod topics {
    /// `wire::topics::PLANT_STATE`.
    pub const PLANT_STATE: &str = wire::topics::PLANT_STATE.name;
    /// `wire::topics::PLANT_TRUTH`.
    pub const PLANT_TRUTH: &str = wire::topics::PLANT_TRUTH.name;
    /// `wire::topics::INNER_TORQUE`.
    pub const INNER_TORQUE: &str = wire::topics::INNER_TORQUE.name;
    /// `wire::topics::INNER_STATUS`.
    pub const INNER_STATUS: &str = wire::topics::INNER_STATUS.name;
    /// `wire::topics::OUTER_VELOCITY_REF`.
    pub const OUTER_VELOCITY_REF: &str = wire::topics::OUTER_VELOCITY_REF.name;
    /// `wire::topics::OUTER_STATUS`.
    pub const OUTER_STATUS: &str = wire::topics::OUTER_STATUS.name;
}
