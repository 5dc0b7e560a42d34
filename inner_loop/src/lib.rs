//! `inner_loop`: the velocity controllers, as pure `step` functions.
//!
//! Theory of operation (SPEC §3). The wheel-speed error `e_v = v − v_d` obeys
//! `ė_v = −M⁻¹B e_v + M⁻¹τ + d_v`, where M and B are computed from the *nominal* parameters and
//! the measured wheel speeds (ω without slip), and `d_v` lumps everything unknown: `−v̇_d`,
//! `−M⁻¹B v_d`, slip, the input disturbance and the model error.
//!
//! - [`DobVelocity`] cancels the known part and the observer's estimate of `d_v`, (19)–(20).
//! - [`SmcVelocity`] is the sliding-mode baseline of SPEC §5: it cancels the known part and
//!   dominates `d_v` with a switching term.
//! - [`recovery`]: after a gap of the loop, the error the gap left decays faster than C1 lets
//!   it (beyond the paper; nothing changes without a gap).
//! - [`law`]: the `VelocityLaw` trait both implement and the registry that names them
//!   (`controller.velocity_law`), for a law of one's own.
//!
//! Every `step` takes the measured speeds, the reference and the interval Δt actually elapsed
//! since the previous step (SPEC §4 "Time": from the tick numbers, never the nominal period) and
//! returns the torque. [`gate`] holds the rules that decide when the loop steps and with which
//! reference (stale reference, restart after a gap). No clock, no I/O, no allocation.

pub mod gate;
pub mod impulse;
pub mod law;
pub mod recovery;
pub mod task;
pub mod velocity;

pub use law::VelocityController;
pub use velocity::{saturate, DobVelocity, SmcVelocity, VelocityOutput};
