//! What the supervisor tells a recorder: every bus message, its own events, the timing.

use serde::Serialize;
use sim::summary::TimingSummary;
use std::fmt;
use wire::BusMessage;

/// One event of the supervisor, with the CLOCK_MONOTONIC time it happened at.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SupervisorEvent {
    /// CLOCK_MONOTONIC, ns.
    pub mono_ns: u64,
    /// What happened.
    pub kind: EventKind,
}

/// The kinds of [`SupervisorEvent`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EventKind {
    /// Resources of a dead run (its supervisor pid is gone) were removed.
    StaleCleaned {
        /// iceoryx2 prefix of the dead run.
        prefix: String,
        /// Files and directories removed.
        removed: usize,
    },
    /// The run's namespace exists and the children are about to be spawned.
    Launch {
        /// iceoryx2 prefix of this run.
        prefix: String,
        /// `realtime` | `lockstep`.
        clock: String,
    },
    /// A child process was spawned.
    Spawned {
        /// `plant` | `inner_loop` | `outer_loop`.
        process: &'static str,
        /// OS pid.
        pid: u32,
    },
    /// A child announced readiness.
    Ready {
        /// Process name.
        process: &'static str,
        /// SCHED_FIFO priority in force (0 = normal).
        priority: u32,
        /// mlockall in force.
        mlocked: bool,
    },
    /// START published.
    Start {
        /// The loops' common time zero, CLOCK_MONOTONIC ns.
        start_mono_ns: u64,
    },
    /// The plant reported its safe state after a failure.
    SafeState,
    /// The watchdog thread saw a loop die and sent SAFE to the plant.
    SafeSent {
        /// The process that died.
        process: &'static str,
    },
    /// A loop lived through a gap (see `stack::gaps`).
    Gap {
        /// Process name.
        process: &'static str,
        /// `period` | `input_age`.
        gap: &'static str,
        /// Length, ms.
        duration_ms: f64,
        /// When it began, CLOCK_MONOTONIC ns.
        start_mono_ns: u64,
        /// Plant tick of the step that ended it.
        state_seq: u64,
    },
    /// STOP published.
    Stop {
        /// Why.
        reason: String,
    },
    /// A child exited.
    ChildExit {
        /// Process name.
        process: &'static str,
        /// `exit code N` | `signal N`.
        status: String,
        /// False when it exited before being told to stop.
        expected: bool,
    },
    /// Something worth reporting that did not stop the run.
    Warning {
        /// The warning.
        message: String,
    },
    /// The run failed; the stack is being stopped.
    Failure {
        /// The message that names the process.
        message: String,
    },
}

impl EventKind {
    /// The event of a gap.
    pub fn of_gap(g: &sim::gaps::Gap) -> EventKind {
        EventKind::Gap {
            process: g.process,
            gap: g.kind.name(),
            duration_ms: g.duration_ms,
            start_mono_ns: g.start_mono_ns,
            state_seq: g.state_seq,
        }
    }
}

impl SupervisorEvent {
    /// Short stable name of the kind, e.g. `child_exit`.
    pub fn name(&self) -> &'static str {
        match &self.kind {
            EventKind::StaleCleaned { .. } => "stale_cleaned",
            EventKind::Launch { .. } => "launch",
            EventKind::Spawned { .. } => "spawned",
            EventKind::Ready { .. } => "ready",
            EventKind::Start { .. } => "start",
            EventKind::SafeState => "safe_state",
            EventKind::SafeSent { .. } => "safe_sent",
            EventKind::Gap { .. } => "gap",
            EventKind::Stop { .. } => "stop",
            EventKind::ChildExit { .. } => "child_exit",
            EventKind::Warning { .. } => "warning",
            EventKind::Failure { .. } => "failure",
        }
    }
}

impl fmt::Display for SupervisorEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            EventKind::StaleCleaned { prefix, removed } => {
                write!(f, "removed {removed} stale files of dead run {prefix}")
            }
            EventKind::Launch { prefix, clock } => write!(f, "launching run {prefix} ({clock})"),
            EventKind::Spawned { process, pid } => write!(f, "{process} spawned (pid {pid})"),
            EventKind::Ready {
                process,
                priority,
                mlocked,
            } => write!(
                f,
                "{process} ready ({}, mlockall {})",
                if *priority > 0 {
                    format!("SCHED_FIFO {priority}")
                } else {
                    "normal priority".into()
                },
                if *mlocked { "on" } else { "off" }
            ),
            EventKind::Start { start_mono_ns } => write!(f, "start at {start_mono_ns} ns"),
            EventKind::SafeState => write!(f, "plant in its safe state"),
            EventKind::SafeSent { process } => write!(
                f,
                "{process} died: SAFE sent, the plant latches its safe state"
            ),
            EventKind::Gap {
                process,
                gap,
                duration_ms,
                start_mono_ns,
                state_seq,
            } => write!(
                f,
                "{process}: {gap} gap of {duration_ms:.1} ms from {start_mono_ns} ns (ended at plant tick {state_seq})"
            ),
            EventKind::Stop { reason } => write!(f, "stop: {reason}"),
            EventKind::ChildExit {
                process,
                status,
                expected,
            } => write!(
                f,
                "{process} exited ({status}){}",
                if *expected { "" } else { " unexpectedly" }
            ),
            EventKind::Warning { message } => write!(f, "warning: {message}"),
            EventKind::Failure { message } => write!(f, "failure: {message}"),
        }
    }
}

/// A sink for everything a run produces (e.g. an MCAP recorder). Called from the supervisor's
/// loop: an implementation must not block (queue to a writer thread).
pub trait RunRecorder {
    /// One bus message, received at `receive_mono_ns` (CLOCK_MONOTONIC).
    fn message(&mut self, receive_mono_ns: u64, m: &BusMessage);
    /// One supervisor event.
    fn event(&mut self, e: &SupervisorEvent);
    /// The per-loop timing, once at the end of the run.
    fn timing(&mut self, t: &TimingSummary);
}
