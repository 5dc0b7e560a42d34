//! The position loop (`outer_loop`): its process shell.
//!
//! Shell around the pure kinematic controllers of `outer_loop` (lib), equations (21)–(27) for
//! DOB. On a step it uses a plant state k and steps on (t_k = k·dt, pose_k, outer_dt), then
//! publishes `outer/velocity_ref` (answering state k) and `outer/status`.
//!
//! Whether it steps, holds (cascade anti-windup while the velocity loop is silent) or restarts,
//! and the Δt of the step, are decided by the pure task [`outer_loop::task::PositionTask`]
//! (its gate [`outer_loop::gate::OuterGate`]; rules
//! documented and tested there); the shell only feeds it the newest state and the newest torque
//! it has seen, and publishes.
//!
//! - `realtime`: its own period `1/outer_hz`, absolute deadlines from the common start time
//!   shifted by half a plant tick so that the state of the outer tick
//!   has been published when it wakes; it uses the newest state received. It also wakes early
//!   on `plant/state/outer_tick`, which the plant notifies only while it catches up after a
//!   stall (then the plant runs many times faster than real time and waits for this loop on
//!   every outer tick); such a wake-up steps on the newest state and keeps the deadline.
//! - `lockstep`: woken by the plant's `plant/state/outer_tick` event (sent after the state of
//!   every outer tick); takes states in order and steps on outer ticks, as `supervisor sim`
//!   does.

use crate::clock::{mono_ns, DeadlineFd};
use crate::ipc::{wait_readable, Rx, Tx};
use crate::runtime::{
    newest_tick, Coalesce, ConfigRejected, Counters, End, Inbox, LoopTask, Node, Ports, Runtime,
};
use anyhow::Context;
use msgs::config::ClockMode;
use msgs::schedule::Loop;
use outer_loop::gate::OuterGate;
use outer_loop::law::LawEntry;
use outer_loop::task::{PositionTask, PositionTick};
use outer_loop::{Measured, PositionOutput, Trajectory};
use wire::messages::{process_id, Header, OuterStatus, PlantState, VelocityRef, WheelTorque};
use wire::topics;

/// The position loop's process: its task and its ports.
pub struct Position {
    /// The loop: gate, reference (x_D, ẋ_D, ẍ_D at each sample) and law.
    task: PositionTask,
    rx_state: Rx<PlantState>,
    rx_torque: Rx<WheelTorque>,
    tx_ref: Tx<VelocityRef>,
    tx_status: Tx<OuterStatus>,
    /// The states received and not yet offered (realtime: the newest only).
    pending: Inbox<PlantState>,
    /// The tick the newest torque answers (realtime anti-windup: is the velocity loop
    /// answering?).
    newest_torque: Option<u64>,
    cycles: u64,
    /// Steps taken early, on the plant's catch-up notification (realtime).
    catch_up_steps: u64,
}

impl Position {
    /// Offers state `s` to the task (`outer_loop::task`: the gate decides, a restart after a
    /// gap comes first, then the law steps on the reference at the state's time) and publishes
    /// its output on a step. Returns true on a step.
    fn offer(&mut self, rt: &Runtime, s: &PlantState) -> anyhow::Result<bool> {
        let k = s.header.state_seq;
        let t = rt.schedule.time_of(k);
        let m = Measured {
            pose: [s.x, s.y, s.theta],
            wheel_speed: s.wheel_speed,
        };
        let t0 = mono_ns();
        let newest_torque = match rt.clock {
            ClockMode::Realtime => self.newest_torque,
            ClockMode::Lockstep => None,
        };
        let PositionTick::Stepped(step, o) = self.task.offer(k, t, &m, newest_torque) else {
            return Ok(false);
        };
        let compute_ns = mono_ns().saturating_sub(t0);
        self.publish(k, t, &o, compute_ns, step.restart)?;
        Ok(true)
    }

    /// Publishes the output `o` of the step on state `k` (time `t`); `restarted` records that
    /// the law was warm-restarted before it.
    fn publish(
        &mut self,
        k: u64,
        t: f64,
        o: &PositionOutput,
        compute_ns: u64,
        restarted: bool,
    ) -> anyhow::Result<()> {
        // Fault injection (`supervisor faults`): one reference with NaN in every field per
        // SIGUSR1.
        let nan = crate::fault::take_nan_request();
        let header = Header {
            seq: self.cycles,
            state_seq: k,
            sim_time_s: t,
            publish_mono_ns: mono_ns(),
        };
        self.tx_ref.send(crate::fault::poison_fields(
            VelocityRef {
                header,
                v_ref: o.v_d,
            },
            nan,
        ))?;
        self.tx_status.send(OuterStatus {
            header: Header {
                publish_mono_ns: mono_ns(),
                ..header
            },
            desired: o.desired,
            target: o.target,
            e_p: o.e_p,
            d_hat: o.d_hat,
            compute_ns,
            restarted: restarted as u8,
            _pad: [0; 7],
        })?;
        self.cycles += 1;
        Ok(())
    }

    /// Receives the states and torques that arrived: states into the inbox, torques as the
    /// newest tick answered.
    fn take(&mut self) -> anyhow::Result<()> {
        while let Some(s) = self.rx_state.receive()? {
            self.pending.push(s);
        }
        while let Some(t) = self.rx_torque.receive()? {
            self.newest_torque = newest_tick(self.newest_torque, t.header.state_seq);
        }
        Ok(())
    }
}

impl LoopTask for Position {
    type Laws = [LawEntry];
    const NAME: &'static str = "outer_loop";
    const ID: u32 = process_id::OUTER;
    const LOOP: Loop = Loop::Outer;

    fn build(rt: &Runtime, node: &Node, laws: &Self::Laws) -> anyhow::Result<Self> {
        // A law the registry does not hold, or a bad `[controller.<law>]`, is a configuration
        // error (exit code 2), as in the supervisor's own loader.
        let law = outer_loop::law::build_from(laws, &rt.cfg).map_err(ConfigRejected::new)?;
        Ok(Position {
            task: PositionTask::new(
                OuterGate::from_config(&rt.cfg, rt.clock),
                Trajectory::of(&rt.cfg),
                law,
            ),
            // Woken on outer ticks only (lockstep: every one; realtime: while the plant catches
            // up); the states of the ticks between wait in the queue.
            rx_state: Rx::with_wake_event(
                node,
                topics::PLANT_STATE,
                64,
                topics::PLANT_STATE_OUTER_TICK,
            )?,
            // Realtime: is the velocity loop answering? (anti-windup, see `run_realtime`)
            rx_torque: Rx::new(node, topics::INNER_TORQUE, 64, false)?,
            tx_ref: Tx::new(node, topics::OUTER_VELOCITY_REF)?,
            tx_status: Tx::new(node, topics::OUTER_STATUS)?,
            pending: Inbox::new(Coalesce::of(rt.clock), 64),
            newest_torque: None,
            cycles: 0,
            catch_up_steps: 0,
        })
    }

    fn run_realtime(&mut self, rt: &mut Runtime, start_ns: u64) -> anyhow::Result<End> {
        // Half a plant tick after the plant's deadlines, so the state of the outer tick has
        // been published when the loop wakes.
        let mut timer = rt.timer(start_ns, rt.cfg.rates.plant_period_ns() / 2);
        let deadline = DeadlineFd::new().context("timerfd_create")?;
        let catch_up = self.rx_state.fd().context("outer-tick listener")?;
        loop {
            let Some(w) = timer.wait_or(&deadline, &[catch_up]) else {
                // The plant is catching up and asks for this tick's reference now.
                self.rx_state.drain_events()?;
                self.take()?;
                if let Some(s) = self.pending.pop() {
                    if self.offer(rt, &s)? {
                        self.catch_up_steps += 1;
                    }
                }
                continue;
            };
            self.rx_state.drain_events()?;
            rt.stats.woke(w.woke_ns);
            if rt.poll_control()?.stop {
                return Ok(End::Stopped);
            }
            self.take()?;
            if let Some(s) = self.pending.pop() {
                self.offer(rt, &s)?;
            }
            // The deadline model: the timer's lateness plus the step, against the budget.
            rt.cycle(w.latency_ns(), mono_ns().saturating_sub(w.woke_ns));
        }
    }

    fn run_lockstep(&mut self, rt: &mut Runtime) -> anyhow::Result<End> {
        let fds = [
            self.rx_state.fd().context("state listener")?,
            rt.control.fd().context("control listener")?,
        ];
        loop {
            self.rx_state.drain_events()?;
            while let Some(s) = self.rx_state.receive()? {
                let woke = mono_ns();
                if self.offer(rt, &s)? {
                    rt.stats.woke(woke);
                    rt.cycle(0, mono_ns().saturating_sub(woke));
                }
            }
            if rt.poll_control()?.stop {
                return Ok(End::Stopped);
            }
            wait_readable(&fds, Some(100_000_000));
        }
    }

    fn counters(&self) -> Counters {
        Counters {
            cycles: self.cycles,
            safety_events: self.task.held,
            restarts: self.task.restarts,
            catch_up_steps: self.catch_up_steps,
            ..Counters::default()
        }
    }

    fn ports(&self) -> Ports<'_> {
        Ports {
            received: vec![&self.rx_state, &self.rx_torque],
            published: vec![&self.tx_ref, &self.tx_status],
        }
    }
}

/// The process: the runtime ([`crate::runtime::main`]) around this loop, with `args` as the
/// supervisor passed them; the position law is built from `laws` (a registry:
/// [`outer_loop::law::LAWS`], or one extended with a law of the caller's).
pub fn main(args: &crate::args::LoopArgs, laws: &[LawEntry]) -> std::process::ExitCode {
    crate::runtime::main::<Position>(args, laws)
}
