//! `supervisor suite`: every position law on a fixed table of paths, at several torque limits,
//! judged against the targets on the paths that are feasible (SPEC §8).
//!
//! Theory of operation. A suite is a list of [`Case`]s, one per (controller, limit, path): the
//! controllers and limits come from the command line, the paths from the table [`PATHS`] (or
//! its CI-sized subset, [`Plan::quick`]). Each case is two in-process lockstep runs of the same
//! configuration ([`run_case`]):
//!
//! - the *clean* run ([`Simulator`](crate::Simulator), every position-law step timed) gives the steady mean and
//!   max error, the settling time, the peak |τ| over the whole run (start-up included) and the
//!   99th percentile of the law's compute time per step;
//! - the *gap* run ([`Simulator::with_stalls`](crate::Simulator::with_stalls)) stalls the velocity loop for [`GAP_MS`] at the
//!   path's gap time, so the plant's watchdog applies its safe torque (zero up to the safe
//!   speed), and gives the peak error after the gap and the time it takes to come back within
//!   [`RECOVERY_BAND_M`] ([`gap_figures`]).
//!
//! Every case's configuration is the base one (the embedded default or `--config`, under all of
//! SPEC §2 unless it says otherwise) with, in this order: `scenario.path`, `controller.law`, the
//! path's own parameters from [`PATHS`], `scenario.duration_s`, `scenario.start_offset =
//! [0, 0.3, 0]` ([`START_OFFSET`]), the user's `--set`s, and last the case's torque limit
//! (`robot.torque_limit_nm`, none = no limit). The start offset is the same for every path: a
//! path without its own start pose (all but the paper's oval and heart, which keep theirs)
//! starts on its tangent at t = 0, 0.3 m to its left, heading along it.
//!
//! Measures (all from the project's metrics, `crate::metrics`):
//! - steady mean and max error: `tracking_mean_m`, `tracking_max_m`, the last half of the run
//!   without ±2 s around the reference's cusps (the heart's; on paths without cusps they are
//!   the plain steady figures);
//! - settling time: `settling_s` (|D − M| stays within `metrics.settle_band_m` to the end);
//! - peak τ: `torque_peak_nm`, max |τ| over both wheels and the whole clean run;
//! - compute p99: the 99th percentile (nearest rank) of the wall time of `PositionLaw::step`
//!   over the clean run, µs, measured on the machine the suite ran on while the other cases
//!   ran beside it: a figure to compare laws with, never a target (STYLE §7);
//! - gap peak: max |D − M| from the gap's start to [`GAP_PEAK_WINDOW_S`] after its end;
//! - gap recovery: from the gap's end to the first instant after which |D − M| stays within
//!   [`RECOVERY_BAND_M`] for [`RECOVERY_HOLD_S`] (or to the end of the run, if that is
//!   sooner); `None` if it never does.
//!
//! Targets ([`Targets::at`], judged by [`judge`]) hold on a path feasible at the case's limit
//! (SPEC §8, `feasibility::report(..).feasible_at(limit)`); an infeasible path is reported
//! and not judged. A run that diverges on a feasible path misses.

mod figures;
mod path_list;
mod plan;
mod runner;
mod summary;
mod table;
mod targets;

pub use figures::*;
pub use path_list::*;
pub use plan::*;
pub use runner::*;
pub use summary::*;
pub use table::*;
pub use targets::*;

#[cfg(test)]
mod tests;
