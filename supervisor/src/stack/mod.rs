//! `supervisor run`: launching, watching and stopping the multi-process stack.
//!
//! Theory of operation (DESIGN "Supervisor"):
//!
//! 1. Remove the resources of dead runs ([`namespace::clean_stale_runs`]); make a fresh run
//!    namespace (unique iceoryx2 prefix + run directory) and write the resolved config there.
//! 2. Open every service first (identical QoS everywhere, no creation race between children), with
//!    a subscriber on every topic, then spawn `plant`, `inner_loop`, `outer_loop` from the
//!    directory of the supervisor's own executable, each in its own process group (a terminal's
//!    Ctrl-C reaches only the supervisor) and with PR_SET_PDEATHSIG = SIGKILL.
//! 3. Wait for the three `process/ready` messages (`realtime.startup_timeout_ms`), publish START
//!    with a common start time, then loop every millisecond without ever blocking on a child:
//!    drain every topic (each message goes to the metrics, the trace and the [`RunRecorder`]),
//!    reap children (a child that exits unexpectedly is a failure naming it), check the age of
//!    each child's newest message against `realtime.heartbeat_timeout_ms`, check divergence.
//! 4. Stop when the plant has published its last tick, on SIGINT/SIGTERM, or on failure. On a
//!    failure in realtime, first wait (bounded) until `plant/truth` shows the safe
//!    state. Publish STOP, reap every child (SIGKILL after a grace period), read their timing
//!    reports, remove the run's shared memory and directory, and return the summary.

//!
//! The parts: `run.rs` the run itself (steps 2–4), `bus.rs` the supervisor's ports,
//! `procs.rs` spawning and reaping the loops, `emit.rs` where events and messages go.

mod bus;
mod collect;
mod emit;
pub use sim::gaps;
pub mod lag;
pub mod namespace;
pub mod pingpong;
mod procs;
mod run;
pub mod watchdog;

pub use runlog::events::{self, EventKind, RunRecorder, SupervisorEvent};

use emit::Emitter;
use msgs::config::{ClockMode, Config};
use namespace::RunDir;
use procs::die_with_supervisor;
use rt_shell::ipc::IpcError;
use sim::summary::RunSummary;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The loop processes, in spawn order.
pub const PROCESSES: [&str; 3] = ["plant", "inner_loop", "outer_loop"];

/// Why a run could not be carried out at all (a failed run still returns a summary).
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The run directory, the config file or a child could not be set up.
    #[error("cannot set up the run: {0}")]
    Setup(String),
    /// iceoryx2 refused a service or port.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

/// What to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The resolved configuration.
    pub cfg: Config,
    /// `realtime` | `lockstep`.
    pub clock: ClockMode,
    /// Directory holding the `plant`, `inner_loop`, `outer_loop` binaries.
    pub bin_dir: PathBuf,
    /// Where to write the per-tick trace CSV, streamed as the run goes (`--trace`).
    pub trace: Option<PathBuf>,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// The summary (with `failure` set when the run failed).
    pub summary: RunSummary,
}

/// How long a failed realtime run waits for the plant to show its safe state: two torque
/// timeouts plus 300 ms, in u128 so that no configuration overflows it (the config bounds the
/// timeout to [`msgs::config::MAX_TIMEOUT_MS`] anyway).
fn safe_state_wait_ns(cfg: &Config) -> u64 {
    let ns = cfg.torque_timeout_ticks() as u128 * 2 * 1_000_000_000
        / cfg.rates.plant_hz.max(1) as u128
        + 300_000_000;
    u64::try_from(ns).unwrap_or(u64::MAX)
}

/// The directory of the running executable (where the loop binaries are built next to it).
pub fn default_bin_dir() -> Result<PathBuf, LaunchError> {
    let exe =
        std::env::current_exe().map_err(|e| LaunchError::Setup(format!("current_exe: {e}")))?;
    exe.parent()
        .map(Path::to_path_buf)
        .ok_or_else(|| LaunchError::Setup(format!("{} has no directory", exe.display())))
}

static STOP_SIGNAL: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_: libc::c_int) {
    STOP_SIGNAL.store(true, Ordering::SeqCst);
}

/// Installs SIGINT and SIGTERM handlers that ask the running stack to stop cleanly.
pub fn install_stop_signals() {
    // SAFETY: the handler only stores to an atomic (async-signal-safe); `sa` is zeroed and
    // filled before use.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_stop_signal as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        for sig in [libc::SIGINT, libc::SIGTERM] {
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

fn verbose_gaps() -> bool {
    std::env::var_os("WMR_VERBOSE").is_some()
}

fn sleep_ms(ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
}

/// Runs the stack once. A run that fails after start-up still returns `Ok` with the summary's
/// `failure` set; `Err` means the run could not be set up.
pub fn run_stack(
    opts: &RunOptions,
    recorder: Option<&mut dyn RunRecorder>,
) -> Result<RunOutcome, LaunchError> {
    let mut em = Emitter {
        rec: recorder,
        verbose: std::env::var_os("WMR_VERBOSE").is_some(),
    };
    for e in namespace::clean_stale_runs() {
        em.event(e);
    }
    let run = RunDir::create().map_err(|e| {
        LaunchError::Setup(format!(
            "cannot create {}: {e}",
            namespace::runs_base().display()
        ))
    })?;
    let result = run::run_in(&run, opts, &mut em);
    // Children are gone (reaped) and the ports dropped; remove everything of the run.
    run.remove();
    result
}

/// Where the loops run in lockstep. Its hand-offs are strictly sequential (state → position
/// loop → velocity loop → torque → plant, one process at a time), so three processes sharing
/// one CPU hand off by local context switches instead of cross-CPU wake-ups; measured on a
/// 2-vCPU VM: 27× real time spread over both CPUs, 46–56× on one (BENCHMARKS.md). Every loop
/// without an explicit `realtime.<loop>.cpu` is put on the last of the `ncpu` CPUs; explicit
/// settings win. Realtime placement is left as configured.
///
/// The three loops also get one SCHED_FIFO priority, the highest of the three configured. In
/// lockstep their relative priorities order nothing (one of them runs at a time), but two
/// lockstep stacks on the same CPU need one: with the realtime priorities (80/79/70) the stack
/// that started first kept the CPU at 79–80 for its whole run, the other's position loop at 70
/// ran only in its gaps, and its plant fell silent past `realtime.heartbeat_timeout_ms`
/// (measured: 5 of 6 simultaneous starts failed, stalls of 1.1–1.3 s). At one priority each
/// hand-off queues behind the other stack's, and both run.
pub fn lockstep_placement(cfg: &Config, ncpu: usize) -> Config {
    let mut placed = cfg.clone();
    let cpu = ncpu.saturating_sub(1);
    let r = &placed.realtime;
    let priority = r.plant.priority.max(r.inner.priority).max(r.outer.priority);
    for l in [
        &mut placed.realtime.plant,
        &mut placed.realtime.inner,
        &mut placed.realtime.outer,
    ] {
        l.cpu.get_or_insert(cpu);
        l.priority = priority;
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Before: `ticks * 2 * 1e9` in u64 wrapped (silently, in release) for a long timeout at a
    /// fast plant rate, and the supervisor gave up on the safe state at once.
    #[test]
    fn the_safe_state_wait_does_not_overflow() {
        let mut cfg = Config::default();
        cfg.plant.torque_timeout_ms = Some(20);
        assert_eq!(safe_state_wait_ns(&cfg), 340_000_000);
        cfg.rates.plant_hz = msgs::config::MAX_RATE_HZ;
        cfg.plant.torque_timeout_ms = Some(u32::MAX);
        let w = safe_state_wait_ns(&cfg);
        assert!(w >= 2 * u32::MAX as u64 * 1_000_000, "{w}");
    }

    #[test]
    fn lockstep_puts_unplaced_loops_on_the_last_cpu_at_one_priority_and_keeps_explicit_cpus() {
        let mut cfg = Config::default();
        cfg.realtime.outer.cpu = Some(0);
        cfg.realtime.inner.priority = 85;
        let placed = lockstep_placement(&cfg, 4);
        assert_eq!(placed.realtime.plant.cpu, Some(3));
        assert_eq!(placed.realtime.inner.cpu, Some(3));
        assert_eq!(placed.realtime.outer.cpu, Some(0), "an explicit CPU wins");
        assert_eq!(placed.realtime.supervisor.cpu, None, "only the loops");
        for l in [
            placed.realtime.plant,
            placed.realtime.inner,
            placed.realtime.outer,
        ] {
            assert_eq!(l.priority, 85, "the highest of the three");
        }
        assert_eq!(
            placed.realtime.supervisor.priority, cfg.realtime.supervisor.priority,
            "only the loops"
        );
        let one = lockstep_placement(&Config::default(), 1);
        assert_eq!(one.realtime.plant.cpu, Some(0));
        assert_eq!(one.realtime.outer.priority, 80, "the default plant's");
        let mut back = placed.clone();
        back.realtime.plant = cfg.realtime.plant;
        back.realtime.inner = cfg.realtime.inner;
        back.realtime.outer.priority = cfg.realtime.outer.priority;
        assert_eq!(back, cfg, "nothing else changes");
    }
}
