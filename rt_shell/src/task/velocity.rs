//! The velocity loop (`inner_loop`): its process shell.
//!
//! Shell around the pure velocity controllers of `inner_loop` (lib), equations (19)–(20) for DOB.
//! Woken by every new `plant/state` through its paired iceoryx2 event (one `ppoll` on the
//! listeners of `plant/state`, `outer/velocity_ref` and `supervisor/control`; only the listeners
//! that were notified are drained). No polling, no timed sleep.
//!
//! A [`LoopTask`] of the loop runtime ([`crate::runtime`]), which owns its life cycle and
//! report. Every state received goes through the pure task [`inner_loop::task::VelocityTask`], whose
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

use crate::clock::mono_ns;
use crate::ipc::{wait_readable_mask, Rx, Tx};
use crate::runtime::{
    Coalesce, ConfigRejected, Counters, End, Inbox, LoopTask, Node, Ports, Runtime,
};
use anyhow::Context;
use inner_loop::gate::{InnerGate, RefSample};
use inner_loop::law::VelocityLawEntry;
use inner_loop::task::{VelocityTask, VelocityTick};
use inner_loop::VelocityController;
use msgs::schedule::Loop;
use wire::messages::{process_id, Header, InnerStatus, PlantState, VelocityRef, WheelTorque};
use wire::topics;

/// The velocity loop's process: its task and its ports.
pub struct Velocity {
    task: VelocityTask,
    rx_state: Rx<PlantState>,
    rx_ref: Rx<VelocityRef>,
    tx_torque: Tx<WheelTorque>,
    tx_status: Tx<InnerStatus>,
    newest_ref: Option<VelocityRef>,
    pending: Inbox<PlantState>,
    /// Steps published (the `Header.seq` of the next one).
    cycles: u64,
}

impl Velocity {
    fn take_refs(&mut self) -> anyhow::Result<()> {
        while let Some(r) = self.rx_ref.receive()? {
            if self
                .newest_ref
                .is_none_or(|n| r.header.state_seq >= n.header.state_seq)
            {
                self.newest_ref = Some(r);
            }
        }
        Ok(())
    }

    fn take_states(&mut self) -> anyhow::Result<()> {
        while let Some(s) = self.rx_state.receive()? {
            self.pending.push(s);
        }
        Ok(())
    }

    /// Steps on every pending state it can; returns when it must wait.
    fn process(&mut self, rt: &mut Runtime, woke_ns: u64) -> anyhow::Result<()> {
        while let Some(s) = self.pending.front() {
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
                    self.pending.pop();
                    continue;
                }
                VelocityTick::Wait => return Ok(()),
                VelocityTick::Stepped(step, out) => (step, out),
            };
            let compute_ns = mono_ns().saturating_sub(t0);
            self.pending.pop();
            rt.stats.woke(woke_ns);
            let header = Header {
                seq: self.cycles,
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
            self.cycles += 1;
            // The deadline model: lateness = the state's age when the loop ran on it, then the
            // work (law and publications), against the budget (default one inner period).
            let lateness = woke_ns.saturating_sub(s.header.publish_mono_ns);
            rt.cycle(lateness, mono_ns().saturating_sub(woke_ns));
        }
        Ok(())
    }
}

impl LoopTask for Velocity {
    type Laws = [VelocityLawEntry];
    const NAME: &'static str = "inner_loop";
    const ID: u32 = process_id::INNER;
    const LOOP: Loop = Loop::Inner;

    fn build(rt: &Runtime, node: &Node, laws: &Self::Laws) -> anyhow::Result<Self> {
        // A law the registry does not hold is a configuration error (exit code 2).
        let law = inner_loop::law::build_from(laws, &rt.cfg).map_err(ConfigRejected::new)?;
        Ok(Velocity {
            task: VelocityTask::new(
                InnerGate::from_config(&rt.cfg, rt.clock),
                VelocityController::with_law(law),
            ),
            rx_state: Rx::new(node, topics::PLANT_STATE, 64, true)?,
            rx_ref: Rx::new(node, topics::OUTER_VELOCITY_REF, 64, true)?,
            tx_torque: Tx::new(node, topics::INNER_TORQUE)?,
            tx_status: Tx::new(node, topics::INNER_STATUS)?,
            newest_ref: None,
            pending: Inbox::new(Coalesce::of(rt.clock), 64),
            cycles: 0,
        })
    }

    /// Woken by its listeners only: no timer, so the same loop as in lockstep.
    fn run_realtime(&mut self, rt: &mut Runtime, _start_ns: u64) -> anyhow::Result<End> {
        self.run_lockstep(rt)
    }

    /// Woken by its listeners only: each state (and reference) it is sent.
    fn run_lockstep(&mut self, rt: &mut Runtime) -> anyhow::Result<End> {
        // Wait on the three listeners with one ppoll and drain only those that were notified
        // (one system call each): a WaitSet adds an epoll_wait and an fcntl per wake-up.
        let fds = [
            self.rx_state.fd().context("state listener")?,
            self.rx_ref.fd().context("ref listener")?,
            rt.control.fd().context("control listener")?,
        ];
        loop {
            let woken = wait_readable_mask(&fds, None);
            if woken & 1 != 0 {
                self.rx_state.drain_events()?;
            }
            if woken & 2 != 0 {
                self.rx_ref.drain_events()?;
            }
            if woken & 4 != 0 {
                rt.control.drain_events()?;
            }
            let woke = mono_ns();
            self.take_refs()?;
            self.take_states()?;
            self.process(rt, woke)?;
            if rt.peek_control()?.stop {
                return Ok(End::Stopped);
            }
        }
    }

    fn counters(&self) -> Counters {
        Counters {
            cycles: self.cycles,
            safety_events: self.task.stale_steps,
            restarts: self.task.restarts,
            ..Counters::default()
        }
    }

    fn ports(&self) -> Ports<'_> {
        Ports {
            received: vec![&self.rx_state, &self.rx_ref],
            published: vec![&self.tx_torque, &self.tx_status],
        }
    }
}

/// The process: the runtime ([`crate::runtime::main`]) around this loop, with `args` as the
/// supervisor passed them; the velocity law is built from `laws` (a registry:
/// [`inner_loop::law::VELOCITY_LAWS`], or one extended with a law of the caller's).
pub fn main(args: &crate::args::LoopArgs, laws: &[VelocityLawEntry]) -> std::process::ExitCode {
    crate::runtime::main::<Velocity>(args, laws)
}
