//! The three loop processes, each a `main(args, …)` that a binary calls: [`plant`], the
//! velocity loop [`velocity`] and the position loop [`position`]. The laws of the two control
//! loops are picked from the registry the binary passes, so a binary of the caller's own can
//! run a law the built-in registries do not hold (tests/src/bin/outer_loop_ahead.rs does).

pub mod plant;
pub mod position;
pub mod velocity;
