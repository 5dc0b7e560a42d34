//! The pass criteria of `supervisor faults`, as a pure function of what a case produced.
//!
//! | fault | passes when |
//! |---|---|
//! | none (reference) | the run finishes (exit 0), no divergence |
//! | SIGSTOP of any loop or of all three, ≤ 250 ms | the run finishes, no divergence; tracking mean error (below) within 10 % (or 5 mm) of the reference run's; on every *plant/truth* tick the plant is in its safe state exactly when its torque is older than the timeout (and then applies the drive's brake of the wheel speeds of that tick's *plant/state*, `plant::watchdog::brake_torque`, bit for bit), and it is out of it at the end; a stall longer than the loop's period plus `realtime.gap_event_ms` left a `gap` event for the stalled process |
//! | SIGKILL of a loop | exit 1 with a failure naming the process, detected within [`KILL_DETECT_MS`]; for the velocity loop the plant is in its safe state within [`SAFE_WITHIN_TICKS`] plant ticks, for the position loop within its stale-reference bound (the velocity loop would hold v_d = 0 from then on), applying the brake; no panic |
//! | SIGKILL of the supervisor | every loop process gone within [`SUPERVISOR_KILL_GONE_MS`]; the log recovers; the next run starts without manual clean-up (and removes the dead run's files) |
//! | NaN from a loop | no panic; the NaN messages are rejected and counted by their receivers; the run finishes, or stops with the plant safe |
//! | CPU load | as a stall |
//!
//! Latencies are judged here, on the target machine, never in the test suite.
//!
//! The error judged is `error.tracking_mean_m`: the steady window's mean |D − M| without ±2 s
//! around each cusp of the reference. On a reference without cusps (the oval) it *is* the
//! steady-state mean, to the bit. At the heart's cusps the reference is slower than the lateral
//! slip, so no law can hold M on D there (M moves at least as fast as the slip); the default law
//! spins the robot about P, and which of two paths it leaves a cusp on depends on the state it
//! entered with, so the cusps' ±2 s excursions (130–230 mm in every run) change with any
//! perturbation, a stall of 5 ms as much as one of 250 ms. Judged by the steady mean, which
//! includes them, the emulated campaign on the heart failed 85 of 160 runs by +5.40 mm, none
//! diverging and all tracking within 3–4 mm between the cusps; judged by the tracking mean,
//! which keeps the recovery after each cusp beyond its ±2 s, all 160 pass (+2.62 mm at most).
//! BENCHMARKS.md, "Stall recovery of the position modes".
//!
//! The criteria per fault kind: `stall.rs`, `kill.rs` (a loop, the supervisor), `nan.rs`,
//! `host.rs` (load, memory, noise, soak); those they share in `common.rs`.

mod common;
mod host;
mod kill;
mod nan;
mod stall;

use super::plan::{Case, Fault};
use common::{Ctx, Findings};
use plant::watchdog::{brake_torque, Brake};
use serde::Serialize;

/// A killed loop must be named by the supervisor within this, ms.
pub const KILL_DETECT_MS: f64 = 20.0;
/// After a velocity or position loop is killed, the plant is safe within this many ticks.
pub const SAFE_WITHIN_TICKS: u64 = 3;
/// After the supervisor is killed, every loop is gone within this, ms.
pub const SUPERVISOR_KILL_GONE_MS: f64 = 100.0;
/// Steady-state error tolerance against the reference run: relative part.
pub const STEADY_REL_TOL: f64 = 0.10;
/// Steady-state error tolerance against the reference run: absolute floor, m.
pub const STEADY_ABS_TOL_M: f64 = 0.005;
/// A silence of the plant at least this long that no injection explains is a stall of the
/// host, ms (the VM's own hiccups of up to about 25 ms are common and are not counted).
pub const HOST_STALL_MS: f64 = 50.0;
/// An injection explains a silence that overlaps it widened by this on each side, ms.
pub const INJECTION_MARGIN_MS: f64 = 50.0;

/// One *plant/truth* message, as the judge needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthFact {
    /// Plant tick.
    pub tick: u64,
    /// Publication instant, CLOCK_MONOTONIC ns.
    pub publish_mono_ns: u64,
    /// Safe-state flag.
    pub safe: bool,
    /// Torque age, ticks.
    pub age_ticks: u64,
    /// Applied torque, N·m.
    pub applied: [f64; 2],
    /// Wheel speeds of *plant/state* at this tick, rad/s (None: not in the log).
    pub wheels: Option<[f64; 2]>,
}

impl TruthFact {
    /// A safe tick whose torque is not the drive's brake of its wheel speeds
    /// (`plant::watchdog::brake_torque`, bit for bit), returning what the brake gives. A tick
    /// whose *plant/state* is not in the log is held to zero torque, the brake's torque at any
    /// speed within the safe speed.
    fn brake_mismatch(&self, brake: &Brake) -> Option<[f64; 2]> {
        if !self.safe {
            return None;
        }
        let want = self.wheels.map_or([0.0; 2], |w| brake_torque(brake, w));
        let same = (0..2).all(|i| self.applied[i].to_bits() == want[i].to_bits());
        (!same).then_some(want)
    }
}

/// What happened after a SIGKILL of the supervisor.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct SupervisorKillFacts {
    /// Time from the kill until every loop process was gone, ms (None: some survived 2 s).
    pub children_gone_ms: Option<f64>,
    /// Messages `replay recover` kept from the killed run's log (None: it failed).
    pub recovered_messages: Option<u64>,
    /// Why recovery failed.
    pub recover_error: Option<String>,
    /// The next run's exit code.
    pub next_run_exit: Option<i32>,
    /// The next run reported removing the dead run's files.
    pub next_run_cleaned: bool,
    /// Shared-memory files of the dead run left after the next run.
    pub leftover_files: usize,
}

/// How a process's resident memory moved over a soak.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RssGrowth {
    /// The process.
    pub process: String,
    /// At the start (after the first seconds), bytes.
    pub start_bytes: u64,
    /// At the end, bytes.
    pub end_bytes: u64,
}

/// The most a process's resident memory may grow over the soak, bytes.
pub const SOAK_RSS_GROWTH_BYTES: u64 = 5 << 20;

/// Host-noise cases: the steady mean error may be this factor of the reference run's, plus
/// [`HOST_ABS_TOL_M`].
pub const HOST_REL_FACTOR: f64 = 2.0;
/// See [`HOST_REL_FACTOR`], m.
pub const HOST_ABS_TOL_M: f64 = 0.002;

/// Everything observed of one case.
#[derive(Debug, Clone, Default)]
pub struct Observed {
    /// Exit code of `supervisor run` (None: killed by a signal).
    pub exit_code: Option<i32>,
    /// A panic message appeared on stderr.
    pub panicked: bool,
    /// The run's `--json` summary (None when it printed none).
    pub summary: Option<serde_json::Value>,
    /// Each injection's start and end, CLOCK_MONOTONIC ns.
    pub injections: Vec<(u64, u64)>,
    /// *plant/truth* of the run's log, in tick order.
    pub truths: Vec<TruthFact>,
    /// For a SIGKILL of the supervisor.
    pub supervisor_kill: Option<SupervisorKillFacts>,
    /// Records lost anywhere on the way to the log (the log's `drops`: messages the
    /// supervisor never received, the recorder's queue and event lane); None: unreadable.
    pub lost_records: Option<u64>,
    /// Resident memory per process at the soak's start and end, bytes.
    pub rss: Vec<RssGrowth>,
}

/// Constants of the configuration the judge needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Tracking mean error of the reference run (module doc), m (None: no reference).
    pub clean_tracking_m: Option<f64>,
    /// Steady mean error of the reference run, m (None: no reference).
    pub clean_steady_m: Option<f64>,
    /// Plant torque timeout, ticks.
    pub timeout_ticks: u64,
    /// The velocity loop's stale-reference bound, plant ticks.
    pub stale_ticks: u64,
    /// The plant's safe-state brake.
    pub brake: Brake,
    /// `realtime.gap_event_ms`.
    pub gap_threshold_ms: f64,
    /// Periods of plant, inner_loop, outer_loop, ms.
    pub periods_ms: [f64; 3],
}

/// The judgement of one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Every criterion held.
    pub pass: bool,
    /// What failed, one line each.
    pub reasons: Vec<String>,
    /// What the run did: `finished`, `stopped: …`, `diverged …`, `killed`.
    pub outcome: String,
    /// Time from the injection to its detection, ms.
    pub detected_ms: Option<f64>,
    /// Plant ticks from the tick in progress at the injection to the first safe-state tick.
    pub safe_after_ticks: Option<u64>,
    /// Tracking mean error (`error.tracking_mean_m`, module doc), m.
    pub tracking_mean_m: Option<f64>,
    /// Minus the reference run's, m.
    pub tracking_delta_m: Option<f64>,
    /// Steady mean error of the run, m.
    pub steady_mean_m: Option<f64>,
    /// NaN/inf messages rejected by every receiver.
    pub rejected_non_finite: u64,
}

/// A stall of the whole host seen in a case's log: the plant, which no injection stopped then,
/// published nothing for `ms`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HostStall {
    /// The plant tick published after the silence.
    pub tick: u64,
    /// The silence, ms.
    pub ms: f64,
}

/// The silences of the plant (between consecutive *plant/truth* publications, in tick order)
/// of at least `threshold_ms` that overlap no injection widened by `margin_ms`: stalls of the
/// host, not of the fault under test. Pure.
pub fn host_stalls(
    truths: &[TruthFact],
    injections: &[(u64, u64)],
    threshold_ms: f64,
    margin_ms: f64,
) -> Vec<HostStall> {
    let margin = (margin_ms * 1e6) as u64;
    truths
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0].publish_mono_ns, w[1].publish_mono_ns);
            let ms = b.saturating_sub(a) as f64 / 1e6;
            let explained = injections
                .iter()
                .any(|&(s, e)| a <= e.saturating_add(margin) && b >= s.saturating_sub(margin));
            (ms >= threshold_ms && !explained).then_some(HostStall {
                tick: w[1].tick,
                ms,
            })
        })
        .collect()
}

/// How far a case's tracking mean error (module doc) may be from the reference run's `clean` (m): 10 %
/// of it, or 5 mm if that is more.
pub fn tracking_tolerance_m(clean: f64) -> f64 {
    (STEADY_REL_TOL * clean).max(STEADY_ABS_TOL_M)
}

/// Applies the criteria of the module doc to one case.
pub fn judge(case: &Case, obs: &Observed, lim: &Limits) -> Verdict {
    let c = Ctx::new(obs, lim);
    let mut f = Findings::default();
    if obs.panicked {
        f.reasons.push("a process panicked".into());
    }
    match &case.fault {
        Fault::Clean => c.finished(&mut f.reasons),
        Fault::Stall { targets, ms, .. } => stall::judge(&c, targets, *ms, &mut f),
        Fault::Load { .. } | Fault::Memory { .. } | Fault::Noise { .. } | Fault::Soak => {
            host::judge(&c, &case.fault, &mut f)
        }
        Fault::Kill { target } => kill::judge_kill(&c, target, &mut f),
        Fault::KillSupervisor => kill::judge_supervisor_kill(&c, &mut f),
        Fault::Nan { times, .. } => nan::judge(&c, *times, &mut f),
    }
    Verdict {
        pass: f.reasons.is_empty(),
        reasons: f.reasons,
        steady_mean_m: c.s.and_then(|s| s["error"]["steady_mean_m"].as_f64()),
        outcome: c.outcome,
        detected_ms: f.detected_ms,
        safe_after_ticks: f.safe_after_ticks,
        tracking_mean_m: c.tracking,
        tracking_delta_m: c.tracking_delta,
        rejected_non_finite: c.rejected,
    }
}

#[cfg(test)]
mod tests;
