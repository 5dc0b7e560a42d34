//! The velocity loop (`inner_loop`): its process shell.
//!
//! Shell around the pure velocity controllers of `inner_loop` (lib), equations (19)–(20) for DOB.
//! Woken by every new `plant/state` through its paired iceoryx2 event (one `ppoll` on the
//! listeners of `plant/state`, `outer/velocity_ref` and `supervisor/control`; only the listeners
//! that were notified are drained). No polling, no timed sleep.
//!
//! Every state received goes through the pure task [`inner_loop::task::VelocityTask`], whose
//! gate ([`inner_loop::gate::InnerGate`]) decides
//! whether the loop steps, with which reference and Δt, and whether it restarts first (the
//! rules are documented and tested there); on a step the shell publishes `inner/torque`
//! (answering state k) then `inner/status` (the reference used, `ref_stale`, `restarted`).
//!
//! - `realtime`: states that arrive together are coalesced: only the newest is used; v_d is
//!   the newest `outer/velocity_ref`, or 0 when it is older than `controller.stale_ref_ms`.
//! - `lockstep`: states are taken in order; on state k the loop waits for the reference of the
//!   last outer tick, exactly the v_d in force in `supervisor sim` (on outer ticks the plant does
//!   not notify the state: that reference's event wakes the loop).

use crate::args::{run_process, LoopArgs, Started};
use crate::clock::mono_ns;
use crate::ipc::{wait_readable_mask, Rx, Tx, READY};
use crate::process::{self, Go};
use crate::rt::{self, RtRequest};
use crate::stats::{LoopStats, ProcessReport};
use anyhow::Context;
use inner_loop::gate::{InnerGate, RefSample};
use inner_loop::law::VelocityLawEntry;
use inner_loop::task::{VelocityTask, VelocityTick};
use inner_loop::VelocityController;
use msgs::config::{ClockMode, Config};
use msgs::messages::{
    process_id, Control, Header, InnerStatus, PlantState, VelocityRef, WheelTorque,
};
use std::collections::VecDeque;
use std::process::ExitCode;
use wire::topics;

struct Inner {
    cfg: Config,
    clock: ClockMode,
    task: VelocityTask,
    tx_torque: Tx<WheelTorque>,
    tx_status: Tx<InnerStatus>,
    newest_ref: Option<VelocityRef>,
    pending: VecDeque<PlantState>,
    stats: LoopStats,
    cycles: u64,
    seq: u64,
}

impl Inner {
    fn take_refs(&mut self, rx: &Rx<VelocityRef>) -> anyhow::Result<()> {
        while let Some(r) = rx.receive()? {
            if self
                .newest_ref
                .is_none_or(|n| r.header.state_seq >= n.header.state_seq)
            {
                self.newest_ref = Some(r);
            }
        }
        Ok(())
    }

    fn take_states(&mut self, rx: &Rx<PlantState>) -> anyhow::Result<()> {
        while let Some(s) = rx.receive()? {
            if self.clock == ClockMode::Realtime {
                self.pending.clear();
            }
            if self.pending.len() == self.pending.capacity() {
                self.pending.pop_front();
            }
            self.pending.push_back(s);
        }
        Ok(())
    }

    /// Steps on every pending state it can; returns when it must wait.
    fn process(&mut self, woke_ns: u64) -> anyhow::Result<()> {
        while let Some(s) = self.pending.front().copied() {
            let k = s.header.state_seq;
            let newest_ref = self.newest_ref.map(|r| RefSample {
                state_seq: r.header.state_seq,
                v_ref: r.v_ref,
            });
            // The task's rule (`inner_loop::task`): the gate decides, a restart after a gap
            // longer than the torque timeout comes first, then the law steps.
            let t0 = mono_ns();
            let (step, out) = match self.task.offer(k, s.wheel_speed, newest_ref) {
                VelocityTick::Skip => {
                    self.pending.pop_front();
                    continue;
                }
                VelocityTick::Wait => return Ok(()),
                VelocityTick::Stepped(step, out) => (step, out),
            };
            let compute_ns = mono_ns().saturating_sub(t0);
            self.pending.pop_front();
            self.stats.woke(woke_ns);
            let header = Header {
                seq: self.seq,
                state_seq: k,
                sim_time_s: s.header.sim_time_s,
                publish_mono_ns: mono_ns(),
            };
            // Fault injection (`supervisor faults`): one torque with NaN in every field per
            // SIGUSR1.
            let nan = crate::fault::take_nan_request();
            self.tx_torque.send(crate::fault::poison_fields(
                WheelTorque {
                    header,
                    torque: out.tau,
                },
                nan,
            ))?;
            self.tx_status.send(InnerStatus {
                header: Header {
                    publish_mono_ns: mono_ns(),
                    ..header
                },
                v_ref: step.v_d,
                v_ref_state_seq: step.v_ref_state_seq,
                e_v: out.e_v,
                d_hat: out.d_hat,
                compute_ns,
                ref_stale: step.stale as u8,
                restarted: step.restart as u8,
                _pad: [0; 6],
            })?;
            self.seq += 1;
            self.cycles += 1;
            // The deadline model: lateness = the state's age when the loop ran on it, then the
            // work (law and publications), against the budget (default one inner period).
            let done = mono_ns();
            let lateness = woke_ns.saturating_sub(s.header.publish_mono_ns);
            let work = done.saturating_sub(woke_ns);
            if self.clock == ClockMode::Realtime {
                self.stats.cycle(lateness, work);
            } else {
                self.stats.compute.record(work);
            }
        }
        Ok(())
    }
}

fn run(a: &LoopArgs, started: Started, laws: &[VelocityLawEntry]) -> anyhow::Result<ExitCode> {
    let Started { cfg, clock, node } = started;
    // A law the registry does not hold is a configuration error (exit code 2).
    let law = match inner_loop::law::build_from(laws, &cfg) {
        Ok(law) => law,
        Err(e) => return Ok(crate::args::config_error("inner_loop", &e)),
    };
    let rx_state = Rx::<PlantState>::new(&node, topics::PLANT_STATE, 64, true)?;
    let rx_ref = Rx::<VelocityRef>::new(&node, topics::OUTER_VELOCITY_REF, 64, true)?;
    let rx_control = Rx::<Control>::new(&node, topics::SUPERVISOR_CONTROL, 8, true)?;
    let mut tx_ready = Tx::new(&node, READY)?;
    crate::fault::install();
    let budget_ns = cfg.budgets_ns()[1];
    let mut inner = Inner {
        task: VelocityTask::new(
            InnerGate::from_config(&cfg, clock),
            VelocityController::with_law(law),
        ),
        tx_torque: Tx::new(&node, topics::INNER_TORQUE)?,
        tx_status: Tx::new(&node, topics::INNER_STATUS)?,
        cfg,
        clock,
        newest_ref: None,
        pending: VecDeque::with_capacity(64),
        stats: LoopStats::with_budget(budget_ns),
        cycles: 0,
        seq: 0,
    };
    let in_force = rt::apply(
        "inner_loop",
        RtRequest::of(&inner.cfg.realtime.inner, inner.cfg.realtime.mlockall),
    );
    let go = process::announce_and_wait(&mut tx_ready, &rx_control, process_id::INNER, &in_force)?;
    if go != Go::Stop {
        // Wait on the three listeners with one ppoll and drain only those that were notified
        // (one system call each): a WaitSet adds an epoll_wait and an fcntl per wake-up.
        let fds = [
            rx_state.fd().context("state listener")?,
            rx_ref.fd().context("ref listener")?,
            rx_control.fd().context("control listener")?,
        ];
        let mut stop = false;
        while !stop {
            let woken = wait_readable_mask(&fds, None);
            if woken & 1 != 0 {
                rx_state.drain_events()?;
            }
            if woken & 2 != 0 {
                rx_ref.drain_events()?;
            }
            if woken & 4 != 0 {
                rx_control.drain_events()?;
            }
            let woke = mono_ns();
            inner.take_refs(&rx_ref)?;
            inner.take_states(&rx_state)?;
            inner.process(woke)?;
            while let Some(c) = rx_control.receive()? {
                stop |= c.kind == msgs::messages::control_kind::STOP;
            }
        }
    }
    let timing = inner.stats.report(inner.cfg.rates.inner_hz as f64);
    ProcessReport {
        cycles: inner.cycles,
        safety_events: inner.task.stale_steps,
        restarts: inner.task.restarts,
        ..ProcessReport::new("inner_loop", clock, in_force, timing)
    }
    .with_ports(
        &[&rx_state, &rx_ref, &rx_control],
        &[&inner.tx_torque, &inner.tx_status],
    )
    .write_if_asked(a.report.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

/// The process: [`run_process`] around this loop, with `args` as the supervisor passed them;
/// the velocity law is built from `laws` (a registry: [`inner_loop::law::VELOCITY_LAWS`], or
/// one extended with a law of the caller's).
pub fn main(args: &LoopArgs, laws: &[VelocityLawEntry]) -> ExitCode {
    run_process("inner_loop", args, |started| run(args, started, laws))
}
