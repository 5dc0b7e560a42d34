//! The life cycle every loop process shares: announce readiness, wait for the common start
//! time, watch for the supervisor's stop, and report.

use crate::clock::mono_ns;
use crate::ipc::{wait_readable, IpcError, Rx, Tx};
use crate::rt::RtInForce;
use crate::stats::{LoopReport, ProcessReport};
use anyhow::Context;
use msgs::config::ClockMode;
use std::path::Path;
use wire::messages::{control_kind, Control, Header, Ready};

/// What the supervisor said after readiness.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Go {
    /// Start; the loops' time zero is this CLOCK_MONOTONIC instant, ns.
    Start(u64),
    /// Stop before starting.
    Stop,
}

/// Sends `Ready` for `process` and waits (blocking on the control topic's event) for START or
/// STOP.
pub fn announce_and_wait(
    ready: &mut Tx<Ready>,
    control: &Rx<Control>,
    process: u32,
    rt: &RtInForce,
) -> Result<Go, IpcError> {
    ready.send(Ready {
        header: Header {
            publish_mono_ns: mono_ns(),
            ..Header::default()
        },
        process,
        pid: std::process::id(),
        priority: rt.priority as u32,
        mlocked: rt.mlocked as u8,
        _pad: [0; 3],
    })?;
    let fd = control.fd();
    loop {
        control.drain_events()?;
        while let Some(c) = control.receive()? {
            match c.kind {
                control_kind::START => return Ok(Go::Start(c.start_mono_ns)),
                control_kind::STOP => return Ok(Go::Stop),
                _ => {}
            }
        }
        if let Some(fd) = fd {
            wait_readable(&[fd], Some(100_000_000));
        }
    }
}

/// What the supervisor asked for since the last look.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Commands {
    /// STOP: finish, report, exit.
    pub stop: bool,
    /// SAFE: a loop died; the plant latches its safe state.
    pub safe: bool,
}

/// The commands pending on the control topic (non-blocking; drains its events).
pub fn poll_control(control: &Rx<Control>) -> Result<Commands, IpcError> {
    control.drain_events()?;
    peek_control(control)
}

/// The commands pending on the control topic, read from shared memory only: no system call,
/// and its listener's events are left for the caller to drain when its fd wakes a wait.
pub fn peek_control(control: &Rx<Control>) -> Result<Commands, IpcError> {
    let mut c = Commands::default();
    while let Some(m) = control.receive()? {
        c.stop |= m.kind == control_kind::STOP;
        c.safe |= m.kind == control_kind::SAFE;
    }
    Ok(c)
}

/// True when a STOP is pending on the control topic (non-blocking; drains its events).
pub fn stop_requested(control: &Rx<Control>) -> Result<bool, IpcError> {
    Ok(poll_control(control)?.stop)
}

/// Blocks (on the control topic's event) until STOP.
pub fn wait_for_stop(control: &Rx<Control>) -> Result<(), IpcError> {
    let fd = control.fd();
    loop {
        if stop_requested(control)? {
            return Ok(());
        }
        if let Some(fd) = fd {
            wait_readable(&[fd], Some(100_000_000));
        }
    }
}

/// Counters of a port, for the report.
pub trait PortCounts {
    /// The topic.
    fn name(&self) -> &'static str;
    /// Messages received or sent.
    fn count(&self) -> u64;
    /// Messages rejected (receivers only).
    fn rejected_count(&self) -> u64 {
        0
    }
}

impl<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static> PortCounts for Tx<T> {
    fn name(&self) -> &'static str {
        self.topic()
    }
    fn count(&self) -> u64 {
        self.sent
    }
}

impl<
        T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + wire::messages::Finite + 'static,
    > PortCounts for Rx<T>
{
    fn name(&self) -> &'static str {
        self.topic()
    }
    fn count(&self) -> u64 {
        self.received()
    }
    fn rejected_count(&self) -> u64 {
        self.rejected()
    }
}

impl ProcessReport {
    /// The end-of-run report of `process`: its clock, the real-time set-up in force and its loop
    /// timing; the caller sets its counters (`cycles`, `safety_events`, …) and its ports
    /// ([`ProcessReport::with_ports`]).
    pub fn new(process: &str, clock: ClockMode, rt: RtInForce, timing: LoopReport) -> Self {
        ProcessReport {
            process: process.into(),
            clock: clock.name().into(),
            rt,
            timing,
            ..ProcessReport::default()
        }
    }

    /// The per-topic counters of the ports the loop received on and published to.
    pub fn with_ports(
        mut self,
        received: &[&dyn PortCounts],
        published: &[&dyn PortCounts],
    ) -> Self {
        for p in received {
            self.received.insert(p.name().to_string(), p.count());
            self.rejected_non_finite
                .insert(p.name().to_string(), p.rejected_count());
        }
        for p in published {
            self.published.insert(p.name().to_string(), p.count());
        }
        self
    }

    /// Writes the report where `--report` asked for it (nothing when it did not).
    pub fn write_if_asked(&self, path: Option<&Path>) -> anyhow::Result<()> {
        match path {
            None => Ok(()),
            Some(path) => self
                .write(path)
                .with_context(|| format!("cannot write {}", path.display())),
        }
    }
}
