//! The reproduction report: the paper's four cases with the new controller (outer mode
//! `crab`) beside them, the sweeps of SPEC §6, REPRODUCTION.md and its figures.
//!
//! Theory of operation. [`plan`] (`cases.rs`) turns a base configuration into a list of
//! [`Job`]s, from the cases and sweeps it holds as data (each job a validated [`Config`]
//! derived from the base by dotted-key overrides, exactly as `--set` does). [`execute`]
//! (`run.rs`) runs each job with [`Simulator`] and scores it with [`Metrics::of`] (the tracking
//! figures without the cusps and the torque-saturated fraction need the job's configuration;
//! a diverged run is
//! an [`Outcome`] with `diverged = Some(..)`, not an error); [`run_all`] spreads the jobs over
//! the cores with rayon. [`write_report`] (`markdown.rs`) draws the figures ([`sim::plots`])
//! and writes the markdown, one function per section; the discussion of §5 and the one-line
//! findings under each sweep are `findings.rs`. Every number in the markdown is computed from
//! those runs; the prose around the numbers states conditions ("diverged", "below", "above")
//! that are evaluated from the same runs, never assumed. The physics the report needs beyond
//! the trace comes from the control libraries, not from a copy here: the true d_p of (22) from
//! `outer_loop::disturbance`, the torque step of (19) from `inner_loop::impulse`, the wheel
//! speeds of a motion ((1) inverted), the torque that holds them ((2) with v̇ = 0) and the mass
//! matrix of (2) from `plant::Model`, for the orbits at a cusp (`orbit.rs`).
//!
//! Measures beyond [`Metrics`](sim::metrics::Metrics) (defined in the report too):
//! - `initial_peak_m`: peak initial oscillation. With t_c the first time |e| ≤ 0.1·|e(0)|, the
//!   max of |e| over [t_c, t_c + 20 s] (the paper's "peak initial oscillation" read off its
//!   error plots; 20 s keeps the heart's first cusp at t = 40 s out).
//! - `misalignment_m`: mean over the last half of 2·l·sin(|α|/2), α = θ − ψ_D the heading error
//!   to the reference tangent ψ_D = atan2(ẏ_D, ẋ_D), over samples with |ẋ_D| ≥ v0: the error
//!   that M must keep when the look-ahead point P sits exactly on D' = D + l·u_D (then
//!   M − D = l·(u_D − u_θ), |M − D| = 2 l sin(α/2)).
//! - `tau_peak_early_nm` / `tau_peak_late_nm`: peak |τ| over t < 0.1 s and over t ≥ 1 s.
//! - `impulse_pred_nm`: max over outer ticks in t < 0.1 s of ‖M (L1 + C1) Δv_d‖∞ — the torque
//!   step that (19) makes when v_d steps by Δv_d with z_v held (DOB only).
//! - `cusps` ([`CuspWindows`]): the samples within ±2 s (`metrics::CUSP_MARGIN_S`) of every
//!   cusp of the reference after the start (the heart's t = 20, 40, 60, 80 s) against those
//!   after t = 2 s away from them: max |D − M| near the cusps ("max near cusps"), p99 and max of
//!   |τ| and max wheel speed in each.
//! - `slow_reference` ([`SlowReference`], captured jobs): the fraction of ticks with the
//!   reference speed V = |ẋ_D| below the lateral slip |η̇| the plant applied, and around each
//!   cusp the interval over which V < |η̇| holds without a break.
//!
//! [`Config`]: msgs::config::Config
//! [`Simulator`]: sim::Simulator
//! [`Metrics::of`]: sim::metrics::Metrics::of

mod cases;
mod findings;
mod followed;
mod format;
mod manoeuvre;
mod markdown;
mod orbit;
mod run;

pub use cases::{plan, Group, Job, Sweep, SWEEPS};
pub use cases::{Measure, Variant, PAPER_BASE};
pub use markdown::{suite_section, write_report, ReportFiles};
pub use run::{execute, run_all, CuspWindows, Outcome, SlowReference};

use msgs::config::ConfigError;
use sim::plots::PlotError;

/// Why the report could not be produced. A diverged run is not an error.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A derived configuration (base + a sweep's overrides) is invalid.
    #[error("sweep {job}: {source}")]
    Config {
        /// The job id.
        job: String,
        /// The validation error.
        source: ConfigError,
    },
    /// A file or directory could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A run the report needs is not among the outcomes (a caller passed a partial list).
    #[error("the outcomes lack the run {0}")]
    Missing(String),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}
