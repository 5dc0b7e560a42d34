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

mod collect;
pub use sim::gaps;
pub mod lag;
pub mod namespace;
pub mod pingpong;
pub mod watchdog;

pub use runlog::events::{self, EventKind, RunRecorder, SupervisorEvent};

use msgs::config::{ClockMode, Config};
use msgs::messages::{
    control_kind, process_id, Control, Header, InnerStatus, OuterStatus, PlantState, PlantTruth,
    Ready, VelocityRef, WheelTorque,
};
use msgs::topics;
use namespace::RunDir;
use rt_shell::clock::mono_ns;
use rt_shell::ipc::{self, IpcError, Rx, Tx, MAX_BUFFER, READY};
use rt_shell::stats::ProcessReport;
use sim::bus::BusMessage;
use sim::summary::{RunSummary, SimSummary, TimingSummary};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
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

fn status_text(s: &ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(3), _) => "exit code 3: the state diverged".into(),
        (Some(2), _) => "exit code 2: configuration error".into(),
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".into(),
    }
}

struct Proc {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
}

struct Emitter<'a> {
    rec: Option<&'a mut dyn RunRecorder>,
    verbose: bool,
}

impl Emitter<'_> {
    fn event(&mut self, kind: EventKind) {
        let e = SupervisorEvent {
            mono_ns: mono_ns(),
            kind,
        };
        let loud = matches!(
            e.kind,
            EventKind::Warning { .. }
                | EventKind::Failure { .. }
                | EventKind::StaleCleaned { .. }
                | EventKind::SafeState
                | EventKind::ChildExit {
                    expected: false,
                    ..
                }
        );
        if loud || self.verbose {
            eprintln!("supervisor: {e}");
        }
        if let Some(r) = self.rec.as_deref_mut() {
            r.event(&e);
        }
    }

    fn message(&mut self, t: u64, m: &BusMessage) {
        if let Some(r) = self.rec.as_deref_mut() {
            r.message(t, m);
        }
    }
}

/// The supervisor's ports.
struct Bus {
    _node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    _events:
        Vec<iceoryx2::service::port_factory::event::PortFactory<iceoryx2::prelude::ipc::Service>>,
    state: Rx<PlantState>,
    truth: Rx<PlantTruth>,
    torque: Rx<WheelTorque>,
    inner_status: Rx<InnerStatus>,
    vref: Rx<VelocityRef>,
    outer_status: Rx<OuterStatus>,
    ready: Rx<Ready>,
    control: Tx<Control>,
    progress: Tx<Control>,
}

impl Bus {
    fn open(run: &RunDir) -> Result<Bus, IpcError> {
        let node = run.ns.node("supervisor")?;
        let mut events = Vec::new();
        for t in topics::ALL.iter().chain([
            &READY,
            &topics::SUPERVISOR_PROGRESS,
            &topics::PLANT_STATE_OUTER_TICK,
        ]) {
            events.push(ipc::event(&node, t)?);
        }
        Ok(Bus {
            state: Rx::new(&node, topics::PLANT_STATE, MAX_BUFFER, false)?,
            truth: Rx::new(&node, topics::PLANT_TRUTH, MAX_BUFFER, false)?,
            torque: Rx::new(&node, topics::INNER_TORQUE, MAX_BUFFER, false)?,
            inner_status: Rx::new(&node, topics::INNER_STATUS, MAX_BUFFER, false)?,
            vref: Rx::new(&node, topics::OUTER_VELOCITY_REF, MAX_BUFFER, false)?,
            outer_status: Rx::new(&node, topics::OUTER_STATUS, MAX_BUFFER, false)?,
            ready: Rx::new(&node, READY, 16, false)?,
            control: Tx::new(&node, topics::SUPERVISOR_CONTROL)?,
            progress: Tx::new(&node, topics::SUPERVISOR_PROGRESS)?,
            _events: events,
            _node: node,
        })
    }

    /// Lockstep flow control: every tick below `ticks` has been received.
    fn progress(&mut self, ticks: u64) -> Result<(), IpcError> {
        self.progress.send(Control {
            header: Header {
                seq: self.progress.sent,
                state_seq: ticks,
                publish_mono_ns: mono_ns(),
                ..Header::default()
            },
            kind: control_kind::PROGRESS,
            _pad: 0,
            start_mono_ns: 0,
        })
    }

    /// Publishes START or STOP and returns the message, so that the supervisor's own topic is
    /// recorded like every other.
    fn control(&mut self, kind: u32, start_mono_ns: u64) -> Result<BusMessage, IpcError> {
        let c = Control {
            header: Header {
                seq: self.control.sent,
                publish_mono_ns: mono_ns(),
                ..Header::default()
            },
            kind,
            _pad: 0,
            start_mono_ns,
        };
        self.control.send(c)?;
        Ok(BusMessage::Control(c))
    }
}

fn drain_all(bus: &Bus, col: &mut collect::Collector, em: &mut Emitter) -> Result<(), IpcError> {
    macro_rules! drain {
        ($rx:expr, $variant:ident) => {
            while let Some(m) = $rx.receive()? {
                let now = mono_ns();
                let b = BusMessage::$variant(m);
                col.see(now, &b);
                em.message(now, &b);
                for g in col.new_gaps.drain(..) {
                    em.event(EventKind::of_gap(&g));
                }
            }
        };
    }
    drain!(bus.state, PlantState);
    drain!(bus.truth, PlantTruth);
    drain!(bus.vref, VelocityRef);
    drain!(bus.outer_status, OuterStatus);
    drain!(bus.torque, WheelTorque);
    drain!(bus.inner_status, InnerStatus);
    Ok(())
}

fn spawn(run: &RunDir, opts: &RunOptions, name: &'static str) -> Result<Child, LaunchError> {
    let bin = opts.bin_dir.join(name);
    let mut cmd = Command::new(&bin);
    cmd.arg("--config")
        .arg(run.config_file())
        .arg("--namespace")
        .arg(&run.ns.prefix)
        .arg("--root")
        .arg(&run.ns.root)
        .arg("--clock")
        .arg(opts.clock.name())
        .arg("--report")
        .arg(run.report_file(name))
        .arg("--parent-pid")
        .arg(std::process::id().to_string())
        .stdin(Stdio::null())
        .process_group(0);
    die_with_supervisor(&mut cmd);
    cmd.spawn().map_err(|e| {
        LaunchError::Setup(format!(
            "cannot start {name} ({}): {e}; build the loops with `cargo build --release --workspace`",
            bin.display()
        ))
    })
}

/// Records what the watchdog thread saw: the SAFE it sent (as a *supervisor/control* message and
/// an event) and when the first loop died.
fn take_deaths(
    dog: Option<&watchdog::Watchdog>,
    first_death: &mut Option<u64>,
    col: &mut collect::Collector,
    em: &mut Emitter,
) {
    let Some(d) = dog else { return };
    for death in d.deaths() {
        first_death.get_or_insert(death.mono_ns);
        if let Some(c) = death.safe {
            col.safety.safe_sent = true;
            em.message(death.mono_ns, &BusMessage::Control(c));
            em.event(EventKind::SafeSent {
                process: death.process,
            });
        }
    }
}

fn verbose_gaps() -> bool {
    std::env::var_os("WMR_VERBOSE").is_some()
}

fn sleep_ms(ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
}

/// Reaps children that exited; returns the first unexpected exit as a failure message.
fn reap(procs: &mut [Proc], em: &mut Emitter, expected: bool) -> Option<String> {
    let mut failure = None;
    for p in procs.iter_mut() {
        if p.status.is_some() {
            continue;
        }
        if let Ok(Some(s)) = p.child.try_wait() {
            p.status = Some(s);
            let status = status_text(&s);
            let ok = expected && s.success();
            em.event(EventKind::ChildExit {
                process: p.name,
                status: status.clone(),
                expected: ok || expected,
            });
            if !expected && failure.is_none() {
                failure = Some(format!("{} exited ({status})", p.name));
            } else if expected && !s.success() {
                em.event(EventKind::Warning {
                    message: format!("{} exited after STOP with {status}", p.name),
                });
            }
        }
    }
    failure
}

/// Makes the child started by `cmd` receive SIGKILL when the supervisor dies
/// (PR_SET_PDEATHSIG, set between fork and exec), so no loop outlives it.
fn die_with_supervisor(cmd: &mut Command) {
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGKILL as libc::c_ulong,
                0,
                0,
                0,
            );
            Ok(())
        });
    }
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
    let result = run_in(&run, opts, &mut em);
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

fn run_in(run: &RunDir, opts: &RunOptions, em: &mut Emitter) -> Result<RunOutcome, LaunchError> {
    let cfg = &opts.cfg;
    let for_children = if opts.clock == ClockMode::Lockstep {
        let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get());
        lockstep_placement(cfg, ncpu)
    } else {
        cfg.clone()
    };
    std::fs::write(run.config_file(), for_children.to_toml()).map_err(|e| {
        LaunchError::Setup(format!("cannot write {}: {e}", run.config_file().display()))
    })?;
    em.event(EventKind::Launch {
        prefix: run.ns.prefix.clone(),
        clock: opts.clock.name().into(),
    });
    let mut bus = Bus::open(run)?;
    let mut procs: Vec<Proc> = Vec::new();
    let mut failure: Option<String> = None;
    for name in PROCESSES {
        match spawn(run, opts, name) {
            Ok(child) => {
                em.event(EventKind::Spawned {
                    process: name,
                    pid: child.id(),
                });
                procs.push(Proc {
                    name,
                    child,
                    status: None,
                });
            }
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
    }
    let mut col = collect::Collector::new(cfg, opts.clock, opts.trace.as_deref())
        .map_err(LaunchError::Setup)?;
    // The watchdog thread: SAFE to the plant the moment a loop dies.
    let dog = if failure.is_none() {
        let children: Vec<(&'static str, u32)> =
            procs.iter().map(|p| (p.name, p.child.id())).collect();
        match watchdog::Watchdog::start(&run.ns, &children, cfg.realtime.supervisor) {
            Ok(d) => Some(d),
            Err(e) => {
                failure = Some(e.to_string());
                None
            }
        }
    } else {
        None
    };
    let mut failure_mono_ns: Option<u64> = None;
    let mut first_death: Option<u64> = None;
    // Readiness.
    let mut ready = [false; 3];
    let deadline = mono_ns() + cfg.realtime.startup_timeout_ms as u64 * 1_000_000;
    while failure.is_none() && !ready.iter().all(|r| *r) {
        while let Some(r) = bus.ready.receive()? {
            let i = match r.process {
                process_id::PLANT => 0,
                process_id::INNER => 1,
                process_id::OUTER => 2,
                _ => continue,
            };
            if !ready[i] {
                ready[i] = true;
                em.event(EventKind::Ready {
                    process: PROCESSES[i],
                    priority: r.priority,
                    mlocked: r.mlocked != 0,
                });
            }
        }
        if let Some(f) = reap(&mut procs, em, false) {
            failure = Some(format!("{f} before it was ready"));
        } else if STOP_SIGNAL.load(Ordering::SeqCst) {
            failure = Some("interrupted before start".into());
        } else if mono_ns() > deadline {
            let missing: Vec<&str> = (0..3)
                .filter(|&i| !ready[i])
                .map(|i| PROCESSES[i])
                .collect();
            failure = Some(format!(
                "{} not ready after realtime.startup_timeout_ms = {} ms",
                missing.join(", "),
                cfg.realtime.startup_timeout_ms
            ));
        } else {
            sleep_ms(1);
        }
    }
    let mut start_ns = mono_ns();
    let mut end_ns = start_ns;
    if failure.is_none() {
        eprintln!(
            "supervisor: run {} ({} clock): plant, inner_loop, outer_loop ready",
            run.ns.prefix,
            opts.clock.name()
        );
        start_ns = mono_ns() + 20_000_000;
        let sent = bus.control(control_kind::START, start_ns)?;
        em.message(mono_ns(), &sent);
        em.event(EventKind::Start {
            start_mono_ns: start_ns,
        });
        col.last_seen = [start_ns; 3];
        if opts.clock == ClockMode::Realtime {
            col.lag = Some(lag::LagMonitor::new(
                start_ns,
                1e9 / cfg.rates.plant_hz as f64,
                cfg.realtime.max_lag_ms as u64 * 1_000_000,
            ));
        }
        let mut overrun_said = false;
        let timeout_ns = cfg.realtime.heartbeat_timeout_ms as u64 * 1_000_000;
        let mut reason = String::from("the plant ran its last tick");
        let mut acked = 0;
        let mut prev_iter = mono_ns();
        // The supervisor's own loop turns every millisecond: a longer turn (it was stopped or
        // starved) is a gap of its own, an event like the loops' ones.
        let self_gap_ns = (cfg.realtime.gap_event_ms as u64 + 1) * 1_000_000;
        loop {
            let iter_start = mono_ns();
            let turn = iter_start.saturating_sub(prev_iter);
            if opts.clock == ClockMode::Realtime && turn > self_gap_ns {
                let g = gaps::Gap {
                    process: "supervisor",
                    kind: gaps::GapKind::Period,
                    start_mono_ns: prev_iter,
                    duration_ms: turn as f64 / 1e6,
                    state_seq: col.truths_seen,
                    detected_mono_ns: Some(iter_start),
                };
                col.gap_summary.add(&g);
                em.event(EventKind::of_gap(&g));
            }
            take_deaths(dog.as_ref(), &mut first_death, &mut col, em);
            drain_all(&bus, &mut col, em)?;
            if let Some(g) = col.gaps.as_mut() {
                if iter_start.saturating_sub(prev_iter) < timeout_ns / 4 {
                    for i in g.silent(iter_start).collect::<Vec<_>>() {
                        if verbose_gaps() {
                            eprintln!("supervisor: {} silent", PROCESSES[i]);
                        }
                    }
                }
            }
            if opts.clock == ClockMode::Lockstep && col.truths_seen > acked {
                acked = col.truths_seen;
                bus.progress(acked)?;
            }
            let now = mono_ns();
            if col.finished() {
                end_ns = now;
                break;
            }
            if let (Some(o), false) = (col.overrun, overrun_said) {
                overrun_said = true;
                let msg = lag::overrun_message(cfg.rates.plant_hz, &o, cfg.realtime.max_lag_ms);
                if cfg.realtime.allow_lag {
                    em.event(EventKind::Warning {
                        message: format!("{msg}; running on (realtime.allow_lag)"),
                    });
                } else {
                    failure = Some(msg);
                }
            }
            let check = if failure.is_some() {
                None
            } else if let Some(f) = reap(&mut procs, em, false) {
                Some(f)
            } else if let Some((_, d)) = &col.diverged {
                Some(d.clone())
            } else if STOP_SIGNAL.load(Ordering::SeqCst) {
                reason = "interrupted".into();
                Some("interrupted by a signal".into())
            } else if now > start_ns && now.saturating_sub(prev_iter) < timeout_ns / 4 {
                // (An iteration that comes late means the supervisor itself was starved of CPU;
                // ages measured across it say nothing about the children.)
                let age = |i: usize| now.saturating_sub(col.last_seen[i].max(start_ns));
                let oldest = (0..3).min_by_key(|&i| col.last_seen[i]).unwrap_or(0);
                // The silence is blamed on the first process of the chain plant → velocity
                // loop → position loop that has been silent for half the bound: a loop waits
                // for the one before it (the position loop holds while the velocity loop is
                // silent, both wait for the plant), so a stopped velocity loop silences the
                // position loop a few ms before its own last message is that old.
                (age(oldest) > timeout_ns).then(|| {
                    let culprit = (0..3).find(|&i| age(i) > timeout_ns / 2).unwrap_or(oldest);
                    format!(
                        "{} stopped sending: no message for {} ms (realtime.heartbeat_timeout_ms = {})",
                        PROCESSES[culprit],
                        age(culprit) / 1_000_000,
                        cfg.realtime.heartbeat_timeout_ms
                    )
                })
            } else {
                None
            };
            if check.is_some() {
                failure = check;
            }
            if failure.is_some() {
                end_ns = now;
                take_deaths(dog.as_ref(), &mut first_death, &mut col, em);
                failure_mono_ns = Some(first_death.map_or(now, |d| d.min(now)));
                break;
            }
            prev_iter = iter_start;
            sleep_ms(1);
        }
        if let Some(f) = &failure {
            em.event(EventKind::Failure { message: f.clone() });
            reason = f.clone();
            // Realtime: show that the plant went to its safe state (it does so by itself when the
            // torque stops) before stopping it; bounded wait.
            let plant_alive = procs
                .iter()
                .any(|p| p.name == "plant" && p.status.is_none());
            if opts.clock == ClockMode::Realtime && plant_alive && col.diverged.is_none() {
                let wait_ns = safe_state_wait_ns(cfg);
                let until = mono_ns() + wait_ns;
                let before = col.safety.safe_state_ticks;
                while mono_ns() < until && !col.finished() {
                    drain_all(&bus, &mut col, em)?;
                    if col.safety.safe_state_ticks > before {
                        em.event(EventKind::SafeState);
                        break;
                    }
                    sleep_ms(1);
                }
            }
        }
        em.event(EventKind::Stop { reason });
    }
    // Stop and reap: the exits that follow are expected, the watchdog must not act on them.
    if let Some(d) = &dog {
        d.disarm();
    }
    let sent = bus.control(control_kind::STOP, 0)?;
    em.message(mono_ns(), &sent);
    let until = mono_ns() + 3_000_000_000;
    while procs.iter().any(|p| p.status.is_none()) && mono_ns() < until {
        drain_all(&bus, &mut col, em)?;
        reap(&mut procs, em, true);
        sleep_ms(1);
    }
    for p in procs.iter_mut().filter(|p| p.status.is_none()) {
        em.event(EventKind::Warning {
            message: format!("{} did not stop within 3 s; killed", p.name),
        });
        let _ = p.child.kill();
        if let Ok(s) = p.child.wait() {
            p.status = Some(s);
        }
    }
    drain_all(&bus, &mut col, em)?;
    let mut timing = TimingSummary::default();
    for (name, slot) in [
        ("plant", &mut timing.plant),
        ("inner_loop", &mut timing.inner_loop),
        ("outer_loop", &mut timing.outer_loop),
    ] {
        let path = run.report_file(name);
        if path.exists() {
            match ProcessReport::read(&path) {
                Ok(r) => *slot = Some(r),
                Err(e) => em.event(EventKind::Warning {
                    message: e.to_string(),
                }),
            }
        }
    }
    timing.end_to_end = timing.plant.as_ref().and_then(|p| p.end_to_end);
    timing.supervisor_received = col.received.clone();
    timing.plant_lag_max_ms = col.lag.map(|l| l.worst_ns() as f64 / 1e6);
    timing.supervisor_lost = col.lost.clone();
    for (t, n) in [
        (bus.state.topic(), bus.state.rejected()),
        (bus.truth.topic(), bus.truth.rejected()),
        (bus.torque.topic(), bus.torque.rejected()),
        (bus.inner_status.topic(), bus.inner_status.rejected()),
        (bus.vref.topic(), bus.vref.rejected()),
        (bus.outer_status.topic(), bus.outer_status.rejected()),
    ] {
        timing
            .supervisor_rejected_non_finite
            .insert(t.to_string(), n);
    }
    let lost: u64 = col.lost.values().sum();
    if lost > 0 {
        em.event(EventKind::Warning {
            message: format!("the supervisor missed {lost} messages (its queues overflowed)"),
        });
    }
    if let Some(r) = em.rec.as_deref_mut() {
        r.timing(&timing);
    }
    drop(bus);
    take_deaths(dog.as_ref(), &mut first_death, &mut col, em);
    drop(dog);
    let safety = col.safety;
    let gap_summary = col.gap_summary.clone();
    let (metrics, rows, traced) = col.finish();
    if let Err(e) = traced {
        em.event(EventKind::Warning { message: e });
    }
    let wall_s = end_ns.saturating_sub(start_ns) as f64 / 1e9;
    let summary = RunSummary {
        sim: SimSummary::new(cfg, rows, wall_s, metrics),
        clock: opts.clock.name(),
        safety,
        gaps: gap_summary,
        timing,
        failure,
        failure_mono_ns,
        start_mono_ns: start_ns,
    };
    Ok(RunOutcome { summary })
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
