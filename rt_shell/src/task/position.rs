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
//!   shifted by half a plant tick ([`PHASE_PLANT_TICKS`]) so that the state of the outer tick
//!   has been published when it wakes; it uses the newest state received. It also wakes early
//!   on `plant/state/outer_tick`, which the plant notifies only while it catches up after a
//!   stall (then the plant runs many times faster than real time and waits for this loop on
//!   every outer tick); such a wake-up steps on the newest state and keeps the deadline.
//! - `lockstep`: woken by the plant's `plant/state/outer_tick` event (sent after the state of
//!   every outer tick); takes states in order and steps on outer ticks, as `supervisor sim`
//!   does.

use crate::args::{run_process, LoopArgs, Started};
use crate::clock::{mono_ns, DeadlineFd, PeriodicTimer};
use crate::ipc::{wait_readable, Rx, Tx, READY};
use crate::process::{self, Go};
use crate::rt::{self, RtRequest};
use crate::stats::{LoopStats, ProcessReport};
use anyhow::Context;
use msgs::config::{ClockMode, Config};
use msgs::messages::{
    process_id, Control, Header, OuterStatus, PlantState, VelocityRef, WheelTorque,
};
use msgs::schedule::Schedule;
use outer_loop::gate::OuterGate;
use outer_loop::law::LawEntry;
use outer_loop::task::{PositionTask, PositionTick};
use outer_loop::{Measured, PositionOutput, Trajectory};
use std::process::ExitCode;
use wire::topics;

/// Offset of the realtime outer schedule from the plant's, in plant ticks.
pub const PHASE_PLANT_TICKS: f64 = 0.5;

struct Outer {
    cfg: Config,
    schedule: Schedule,
    /// The loop: gate, reference (x_D, ẋ_D, ẍ_D at each sample) and law.
    task: PositionTask,
    tx_ref: Tx<VelocityRef>,
    tx_status: Tx<OuterStatus>,
    stats: LoopStats,
    cycles: u64,
    /// Steps taken early, on the plant's catch-up notification (realtime).
    catch_up_steps: u64,
}

impl Outer {
    /// Offers state `s` to the task (`outer_loop::task`: the gate decides, a restart after a
    /// gap comes first, then the law steps on the reference at the state's time) and publishes
    /// its output on a step. Returns true on a step.
    fn offer(&mut self, s: &PlantState, newest_torque: Option<u64>) -> anyhow::Result<bool> {
        let k = s.header.state_seq;
        let t = self.schedule.time_of(k);
        let m = Measured {
            pose: [s.x, s.y, s.theta],
            wheel_speed: s.wheel_speed,
        };
        let t0 = mono_ns();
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

    fn run_realtime(
        &mut self,
        start_ns: u64,
        rx_state: &Rx<PlantState>,
        rx_torque: &Rx<WheelTorque>,
        rx_control: &Rx<Control>,
    ) -> anyhow::Result<()> {
        let r = self.cfg.rates;
        let mut newest_torque: Option<u64> = None;
        let period_ns = r.outer_period_ns();
        let phase_ns = (PHASE_PLANT_TICKS * 1e9 / r.plant_hz as f64).round() as u64;
        let mut timer = PeriodicTimer::new(start_ns + phase_ns, period_ns);
        let deadline = DeadlineFd::new().context("timerfd_create")?;
        let catch_up = rx_state.fd().context("outer-tick listener")?;
        loop {
            let Some(w) = timer.wait_or(&deadline, &[catch_up]) else {
                // The plant is catching up and asks for this tick's reference now.
                rx_state.drain_events()?;
                let mut newest = None;
                while let Some(s) = rx_state.receive()? {
                    newest = Some(s);
                }
                while let Some(t) = rx_torque.receive()? {
                    newest_torque = Some(
                        newest_torque.map_or(t.header.state_seq, |n| n.max(t.header.state_seq)),
                    );
                }
                if let Some(s) = newest {
                    if self.offer(&s, newest_torque)? {
                        self.catch_up_steps += 1;
                    }
                }
                continue;
            };
            rx_state.drain_events()?;
            self.stats.woke(w.woke_ns);
            if process::stop_requested(rx_control)? {
                return Ok(());
            }
            let mut newest = None;
            while let Some(s) = rx_state.receive()? {
                newest = Some(s);
            }
            while let Some(t) = rx_torque.receive()? {
                newest_torque =
                    Some(newest_torque.map_or(t.header.state_seq, |n| n.max(t.header.state_seq)));
            }
            if let Some(s) = newest {
                self.offer(&s, newest_torque)?;
            }
            // The deadline model: the timer's lateness plus the step, against the budget.
            self.stats
                .cycle(w.latency_ns(), mono_ns().saturating_sub(w.woke_ns));
        }
    }

    fn run_lockstep(
        &mut self,
        rx_state: &Rx<PlantState>,
        rx_control: &Rx<Control>,
    ) -> anyhow::Result<()> {
        let fds = [
            rx_state.fd().context("state listener")?,
            rx_control.fd().context("control listener")?,
        ];
        loop {
            rx_state.drain_events()?;
            while let Some(s) = rx_state.receive()? {
                let woke = mono_ns();
                if self.offer(&s, None)? {
                    self.stats.woke(woke);
                    self.stats.compute.record(mono_ns().saturating_sub(woke));
                }
            }
            if process::stop_requested(rx_control)? {
                return Ok(());
            }
            wait_readable(&fds, Some(100_000_000));
        }
    }
}

fn run(a: &LoopArgs, started: Started, laws: &[LawEntry]) -> anyhow::Result<ExitCode> {
    let Started { cfg, clock, node } = started;
    // A law the registry does not hold, or a bad `[controller.<law>]`, is a configuration
    // error (exit code 2), as in the supervisor's own loader.
    let law = match outer_loop::law::build_from(laws, &cfg) {
        Ok(law) => law,
        Err(e) => return Ok(crate::args::config_error("outer_loop", &e)),
    };
    // Woken on outer ticks only (lockstep: every one; realtime: while the plant catches up);
    // the states of the ticks between wait in the queue.
    let rx_state = Rx::<PlantState>::with_wake_event(
        &node,
        topics::PLANT_STATE,
        64,
        topics::PLANT_STATE_OUTER_TICK,
    )?;
    let rx_control = Rx::<Control>::new(&node, topics::SUPERVISOR_CONTROL, 8, true)?;
    // Realtime: is the velocity loop answering? (anti-windup, see `run_realtime`)
    let rx_torque = Rx::<WheelTorque>::new(&node, topics::INNER_TORQUE, 64, false)?;
    let mut tx_ready = Tx::new(&node, READY)?;
    crate::fault::install();
    let budget_ns = cfg.budgets_ns()[2];
    let mut outer = Outer {
        schedule: Schedule::new(&cfg.rates),
        task: PositionTask::new(
            OuterGate::from_config(&cfg, clock),
            Trajectory::of(&cfg),
            law,
        ),
        tx_ref: Tx::new(&node, topics::OUTER_VELOCITY_REF)?,
        tx_status: Tx::new(&node, topics::OUTER_STATUS)?,
        cfg,
        stats: LoopStats::with_budget(budget_ns),
        cycles: 0,
        catch_up_steps: 0,
    };
    let in_force = rt::apply(
        "outer_loop",
        RtRequest::of(&outer.cfg.realtime.outer, outer.cfg.realtime.mlockall),
    );
    match process::announce_and_wait(&mut tx_ready, &rx_control, process_id::OUTER, &in_force)? {
        Go::Stop => {}
        Go::Start(start_ns) => match clock {
            ClockMode::Realtime => {
                outer.run_realtime(start_ns, &rx_state, &rx_torque, &rx_control)?
            }
            ClockMode::Lockstep => outer.run_lockstep(&rx_state, &rx_control)?,
        },
    }
    let timing = outer.stats.report(outer.cfg.rates.outer_hz as f64);
    ProcessReport {
        cycles: outer.cycles,
        safety_events: outer.task.held,
        restarts: outer.task.restarts,
        catch_up_steps: outer.catch_up_steps,
        ..ProcessReport::new("outer_loop", clock, in_force, timing)
    }
    .with_ports(
        &[&rx_state, &rx_torque, &rx_control],
        &[&outer.tx_ref, &outer.tx_status],
    )
    .write_if_asked(a.report.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

/// The process: [`run_process`] around this loop, with `args` as the supervisor passed them;
/// the position law is built from `laws` (a registry: [`outer_loop::law::LAWS`], or one
/// extended with a law of the caller's).
pub fn main(args: &LoopArgs, laws: &[LawEntry]) -> ExitCode {
    run_process("outer_loop", args, |started| run(args, started, laws))
}
