//! The loop runtime: what every loop process does around its task, written once.
//!
//! A loop process is a [`LoopTask`]: it builds its ports and its pure task (the plant's model
//! and torque watchdog, the velocity or position loop's gate and law), then runs its schedule
//! on the [`Runtime`] the driver hands it. The driver ([`main`]) owns the life cycle:
//!
//! 1. die with the supervisor, load the resolved configuration, open the node
//!    ([`crate::args::run_process`]); a rejected configuration is `NAME: config error: …`,
//!    exit code 2, an IPC failure `NAME: …`, exit code 1;
//! 2. the control port, the deadline budget (`realtime.<loop>.budget_us`, default the
//!    period) and the loop's timing statistics;
//! 3. the fault hook (`supervisor faults`' SIGUSR1), the real-time set-up of
//!    `realtime.<loop>` (SCHED_FIFO, mlockall, affinity), readiness and the common start
//!    ([`crate::process::announce_and_wait`]);
//! 4. the task's schedule until STOP, the end of the run, or divergence (exit code 3);
//! 5. the end-of-run report (timing, real-time set-up in force, the task's counters, every
//!    port's counters) for the supervisor's summary.
//!
//! What the runtime gives a task's schedule: the loop's period in ns (one rounding,
//! [`msgs::schedule::Rates::period_ns`]), its absolute-deadline timer with a phase, the
//! supervisor's commands, the deadline model ([`Runtime::cycle`]) and the coalescing rules
//! ([`Inbox`], pure and tested). The supervisor's side of the same contract (ready barrier,
//! heartbeat from the recorded messages, pidfd watchdog, failure policy SAFE → STOP) is
//! `supervisor::stack`.

pub mod inbox;

pub use inbox::{newest_tick, Coalesce, Inbox};

use crate::args::{config_error, run_process, LoopArgs, Started};
use crate::clock::PeriodicTimer;
use crate::ipc::{IpcError, Rx, Tx, READY};
use crate::process::{self, Commands, Go, PortCounts};
use crate::rt::{self, RtInForce, RtRequest};
use crate::stats::{LoopStats, Percentiles, ProcessReport};
use msgs::config::{ClockMode, Config};
use msgs::schedule::{Loop, Schedule};
use std::process::ExitCode;
use wire::messages::Control;
use wire::topics;

/// The iceoryx2 node a task opens its ports on.
pub type Node = iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>;

/// How a task's schedule ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// STOP received.
    Stopped,
    /// Every tick of the run was done; the process waits for STOP, then exits 0.
    Done,
    /// The state stopped being finite at this tick (exit code 3).
    Diverged(u64),
}

/// A configuration the task rejects where it builds (a law its registry does not hold, a bad
/// `[controller.<law>]`): exit code 2, as in the supervisor's own loader.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct ConfigRejected(pub Box<dyn std::error::Error + Send + Sync>);

impl ConfigRejected {
    /// Wraps the builder's error.
    pub fn new(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        ConfigRejected(Box::new(e))
    }
}

/// A task's own counters in the end-of-run report (see [`ProcessReport`]'s fields).
#[derive(Debug, Clone, Copy, Default)]
pub struct Counters {
    /// Cycles run (plant ticks, inner steps, outer steps).
    pub cycles: u64,
    /// Safe-state ticks, stale-reference steps or held steps.
    pub safety_events: u64,
    /// Warm restarts of the law.
    pub restarts: u64,
    /// Outer loop: steps taken on the plant's catch-up wake-up.
    pub catch_up_steps: u64,
    /// Plant: state publication → torque reception.
    pub end_to_end: Option<Percentiles>,
}

/// The ports a task received on and published to (the control port is the runtime's).
pub struct Ports<'a> {
    /// Received on.
    pub received: Vec<&'a dyn PortCounts>,
    /// Published to.
    pub published: Vec<&'a dyn PortCounts>,
}

/// A loop process's task, as the runtime drives it.
pub trait LoopTask: Sized {
    /// What the binary's `main` passes to [`LoopTask::build`]: the law registry (`[()]` for
    /// the plant, which has none).
    type Laws: ?Sized;
    /// The process name (`plant`, `inner_loop`, `outer_loop`).
    const NAME: &'static str;
    /// Its id in `Ready` ([`wire::messages::process_id`]).
    const ID: u32;
    /// Which loop it is: its rate, period, budget and `realtime.<loop>` section.
    const LOOP: Loop;

    /// Opens the task's ports on `node` and builds its state from the run's configuration
    /// (`rt.cfg`). A rejected configuration is an error holding [`ConfigRejected`].
    fn build(rt: &Runtime, node: &Node, laws: &Self::Laws) -> anyhow::Result<Self>;

    /// Runs the wall-clock schedule from the common start `start_ns` (CLOCK_MONOTONIC) until
    /// it ends.
    fn run_realtime(&mut self, rt: &mut Runtime, start_ns: u64) -> anyhow::Result<End>;

    /// Runs the lockstep schedule (every tick paced by the plant's state) until it ends.
    fn run_lockstep(&mut self, rt: &mut Runtime) -> anyhow::Result<End>;

    /// Its counters, for the end-of-run report.
    fn counters(&self) -> Counters;

    /// Its ports, for the end-of-run report.
    fn ports(&self) -> Ports<'_>;
}

/// What the runtime holds for a task while it runs.
pub struct Runtime {
    /// The resolved configuration of the run.
    pub cfg: Config,
    /// Its clock.
    pub clock: ClockMode,
    /// The tick schedule of the rates.
    pub schedule: Schedule,
    /// The supervisor's START / SAFE / STOP.
    pub control: Rx<Control>,
    /// The loop's timing (allocated here, before the loop).
    pub stats: LoopStats,
    which: Loop,
}

impl Runtime {
    /// The loop's wall-clock period, ns.
    pub fn period_ns(&self) -> u64 {
        self.cfg.rates.period_ns_of(self.which)
    }

    /// The loop's absolute-deadline timer: deadlines at `start_ns + phase_ns + i·period`.
    pub fn timer(&self, start_ns: u64, phase_ns: u64) -> PeriodicTimer {
        PeriodicTimer::new(start_ns + phase_ns, self.period_ns())
    }

    /// The supervisor's pending commands (drains the control listener's events).
    pub fn poll_control(&self) -> Result<Commands, IpcError> {
        process::poll_control(&self.control)
    }

    /// The pending commands from shared memory only (no system call; the caller drains the
    /// listener when its fd wakes a wait).
    pub fn peek_control(&self) -> Result<Commands, IpcError> {
        process::peek_control(&self.control)
    }

    /// The deadline model of one cycle: it started `lateness_ns` late (against its deadline,
    /// or its input's publication) and worked `work_ns`. Realtime records both and counts a
    /// miss when their sum exceeds the budget; lockstep has no deadlines and records the work
    /// only.
    pub fn cycle(&mut self, lateness_ns: u64, work_ns: u64) {
        match self.clock {
            ClockMode::Realtime => self.stats.cycle(lateness_ns, work_ns),
            ClockMode::Lockstep => self.stats.compute.record(work_ns),
        }
    }

    /// The end-of-run report of task `t`.
    fn report<T: LoopTask>(&self, t: &T, in_force: RtInForce) -> ProcessReport {
        let c = t.counters();
        let mut ports = t.ports();
        ports.received.push(&self.control);
        let timing = self.stats.report(self.cfg.rates.hz(self.which) as f64);
        ProcessReport {
            cycles: c.cycles,
            safety_events: c.safety_events,
            restarts: c.restarts,
            catch_up_steps: c.catch_up_steps,
            end_to_end: c.end_to_end,
            ..ProcessReport::new(T::NAME, self.clock, in_force, timing)
        }
        .with_ports(&ports.received, &ports.published)
    }
}

/// The `main` of a loop binary: the life cycle of the module docs around task `T`, with its
/// laws from `laws`.
pub fn main<T: LoopTask>(args: &LoopArgs, laws: &T::Laws) -> ExitCode {
    run_process(T::NAME, args, |started| drive::<T>(args, started, laws))
}

fn drive<T: LoopTask>(
    args: &LoopArgs,
    started: Started,
    laws: &T::Laws,
) -> anyhow::Result<ExitCode> {
    let Started { cfg, clock, node } = started;
    let budget_ns = cfg.budgets_ns()[T::LOOP.index()];
    let mut rt = Runtime {
        control: Rx::new(&node, topics::SUPERVISOR_CONTROL, 8, true)?,
        stats: LoopStats::with_budget(budget_ns),
        schedule: Schedule::new(&cfg.rates),
        cfg,
        clock,
        which: T::LOOP,
    };
    let mut task = match T::build(&rt, &node, laws) {
        Ok(t) => t,
        Err(e) => {
            return match e.downcast::<ConfigRejected>() {
                Ok(rejected) => Ok(config_error(T::NAME, &rejected)),
                Err(e) => Err(e),
            }
        }
    };
    let mut ready = Tx::new(&node, READY)?;
    crate::fault::install();
    let section = match T::LOOP {
        Loop::Plant => &rt.cfg.realtime.plant,
        Loop::Inner => &rt.cfg.realtime.inner,
        Loop::Outer => &rt.cfg.realtime.outer,
    };
    let in_force = rt::apply(T::NAME, RtRequest::of(section, rt.cfg.realtime.mlockall));
    let end = match process::announce_and_wait(&mut ready, &rt.control, T::ID, &in_force)? {
        Go::Stop => End::Stopped,
        Go::Start(start_ns) => match rt.clock {
            ClockMode::Realtime => task.run_realtime(&mut rt, start_ns)?,
            ClockMode::Lockstep => task.run_lockstep(&mut rt)?,
        },
    };
    if let End::Diverged(k) = end {
        eprintln!("{}: diverged at tick {k}: the state is not finite", T::NAME);
    }
    rt.report(&task, in_force)
        .write_if_asked(args.report.as_deref())?;
    match end {
        End::Diverged(_) => Ok(ExitCode::from(3)),
        End::Done => {
            process::wait_for_stop(&rt.control)?;
            Ok(ExitCode::SUCCESS)
        }
        End::Stopped => Ok(ExitCode::SUCCESS),
    }
}
