//! The plant emulator (`plant`): its process shell.
//!
//! Shell around the pure model of `plant` (lib): publishes `plant/state` (what the sensors give)
//! and `plant/truth` (slip, disturbance, applied torque, torque age, safe-state flag), applies
//! `inner/torque`.
//!
//! - `realtime`: tick k starts at the absolute deadline `start + k·dt`. At that deadline the
//!   plant first integrates [t_{k−1}, t_k) with the newest torque received (normally the one
//!   answering state k−1, received during tick k−1), publishes `plant/truth` for k−1, then
//!   publishes state k and waits (ppoll on the torque topic's event, bounded by the next deadline)
//!   for the torque answering k, recording the end-to-end latency from the state's publication.
//!   When all deadlines are met this applies exactly the lockstep torques. After a late wake-up
//!   (the deadline already past) the wait is still granted half a period, so the plant catches up
//!   tick by tick with the loop closed instead of running open-loop. While it is a whole period
//!   or more behind (catching up after a stall of its own), it also closes the position loop
//!   tick by tick: on outer ticks it notifies `plant/state/outer_tick`, which wakes the outer
//!   loop before its own deadline, and waits (bounded the same way) for the reference answering
//!   that tick. Without this the catch-up ran at ~15× real time, the wall-clock-paced outer loop
//!   saw 60–80 ticks between its steps, the velocity loop's reference went stale, and a 250 ms
//!   stall of the plant diverged. The torque applied over a
//!   tick is decided by the pure [`plant::watchdog::TorqueWatchdog`]: the newest torque, or the
//!   drive's brake with `safe_state = 1` when it answers a state older than
//!   `plant.torque_timeout_ms`, or once the supervisor sent SAFE (a loop died): the wheels
//!   coast, exactly zero torque, up to `plant.safe_speed_rad_s`, and what they turn faster is
//!   braked.
//! - `lockstep`: publishes state k and, on inner ticks, waits for the torque answering state k,
//!   then publishes truth k and integrates: the tick schedule of `supervisor sim`. On outer ticks
//!   state k is published without notifying the velocity loop: the position loop's reference
//!   wakes it. It never runs more than [`FLOW_WINDOW`] ticks ahead of the supervisor's
//!   `supervisor/progress`, so the supervisor (never blocked itself) sees every message even
//!   when it is starved of CPU.
//!
//! Exit codes: 0 after STOP, 1 on an IPC failure, 2 on a bad configuration, 3 when the state
//! became NaN or infinite.

use crate::clock::mono_ns;
use crate::ipc::{wait_readable, wait_readable_mask, Rx, Tx, Waker};
use crate::runtime::{newest_tick, Counters, End, LoopTask, Node, Ports, Runtime};
use crate::stats::DurationHistogram;
use anyhow::Context;
use msgs::config::ClockMode;
use msgs::schedule::{Loop, Schedule};
use plant::watchdog::{Applied, TorqueCommand, TorqueWatchdog};
use plant::{Model, State};
use wire::messages::{
    process_id, Control, Header, PlantState, PlantTruth, VelocityRef, WheelTorque,
};
use wire::topics;

/// Length of the ring of state publication times used for end-to-end latency, ticks.
const RING: usize = 4096;

/// Lockstep: how many ticks the plant may run ahead of the supervisor's `PROGRESS`.
const FLOW_WINDOW: u64 = 1024;

/// The plant emulator's process: the model, its torque watchdog and its ports.
pub struct Plant {
    schedule: Schedule,
    /// Plant ticks of the run (`scenario.duration_s · plant_hz`).
    ticks: u64,
    /// RK4 substeps per tick (`plant.substeps`).
    substeps: u32,
    model: Model,
    state: State,
    tx_state: Tx<PlantState>,
    tx_truth: Tx<PlantTruth>,
    rx_torque: Rx<WheelTorque>,
    rx_ref: Rx<VelocityRef>,
    newest_ref: Option<u64>,
    rx_progress: Rx<Control>,
    outer_tick: Waker,
    acked: u64,
    watchdog: TorqueWatchdog,
    published_ns: Vec<(u64, u64)>,
    e2e: DurationHistogram,
    safe_ticks: u64,
    cycles: u64,
}

impl Plant {
    /// Publishes state k; `wake` = false publishes without notifying (see `run_lockstep`).
    fn publish_state(&mut self, k: u64, wake: bool) -> anyhow::Result<()> {
        let s = self.state;
        let now = mono_ns();
        self.published_ns[k as usize % RING] = (k, now);
        // Fault injection (`supervisor faults`): one state with NaN in every field per SIGUSR1.
        let nan = crate::fault::take_nan_request();
        let m = PlantState {
            header: Header {
                seq: k,
                state_seq: k,
                sim_time_s: self.schedule.time_of(k),
                publish_mono_ns: now,
            },
            x: s.x,
            y: s.y,
            theta: s.theta,
            wheel_speed: [s.w_r, s.w_l],
        };
        let m = crate::fault::poison_fields(m, nan);
        if wake {
            self.tx_state.send(m)?;
        } else {
            self.tx_state.send_quiet(m)?;
        }
        Ok(())
    }

    /// Polls the supervisor's commands: SAFE latches the safe state; returns STOP.
    fn poll_control(&mut self, rt: &Runtime) -> anyhow::Result<bool> {
        let c = rt.poll_control()?;
        if c.safe {
            self.watchdog.latch_safe();
        }
        Ok(c.stop)
    }

    /// SAFE and STOP pending, from shared memory only (the listener is drained by the waits).
    fn peek_control(&mut self, rt: &Runtime) -> anyhow::Result<bool> {
        let c = rt.peek_control()?;
        if c.safe {
            self.watchdog.latch_safe();
        }
        Ok(c.stop)
    }

    /// Receives every pending torque; keeps the newest; records end-to-end latencies.
    fn drain_torques(&mut self) -> anyhow::Result<()> {
        self.rx_torque.drain_events()?;
        self.receive_torques()
    }

    /// [`Self::drain_torques`] without draining the listener's events.
    fn receive_torques(&mut self) -> anyhow::Result<()> {
        while let Some(m) = self.rx_torque.receive()? {
            let now = mono_ns();
            let (seq, t) = self.published_ns[m.header.state_seq as usize % RING];
            if seq == m.header.state_seq {
                self.e2e.record(now.saturating_sub(t));
            }
            self.watchdog.offer(TorqueCommand {
                state_seq: m.header.state_seq,
                torque: m.torque,
            });
        }
        Ok(())
    }

    /// Receives every pending velocity reference; keeps the newest tick answered (catch-up).
    fn drain_refs(&mut self) -> anyhow::Result<()> {
        self.rx_ref.drain_events()?;
        while let Some(r) = self.rx_ref.receive()? {
            self.newest_ref = newest_tick(self.newest_ref, r.header.state_seq);
        }
        Ok(())
    }

    /// Publishes truth for tick k with the watchdog's torque over [t_k, t_k+1), then integrates
    /// to k+1. Returns false when the state is no longer finite.
    fn integrate(&mut self, k: u64) -> anyhow::Result<bool> {
        let Applied {
            torque: tau,
            age_ticks: age,
            safe,
        } = self
            .watchdog
            .torque_for(k, [self.state.w_r, self.state.w_l]);
        self.safe_ticks += safe as u64;
        let dt = self.schedule.dt(1);
        let t = self.schedule.time_of(k);
        let slip = self.model.signals.slip(t);
        self.tx_truth.send(PlantTruth {
            header: Header {
                seq: k,
                state_seq: k,
                sim_time_s: t,
                publish_mono_ns: mono_ns(),
            },
            slip_long: slip.gamma_dot,
            slip_lat: slip.eta_dot,
            disturbance: self.model.signals.disturbance(t),
            applied_torque: tau,
            torque_age_ticks: age,
            safe_state: safe as u8,
            _pad: [0; 7],
        })?;
        self.state = self.model.advance(t, &self.state, tau, dt, self.substeps);
        self.cycles += 1;
        Ok(self.state.is_finite())
    }
}

impl LoopTask for Plant {
    type Laws = ();
    const NAME: &'static str = "plant";
    const ID: u32 = process_id::PLANT;
    const LOOP: Loop = Loop::Plant;

    fn build(rt: &Runtime, node: &Node, _: &()) -> anyhow::Result<Self> {
        let cfg = &rt.cfg;
        Ok(Plant {
            schedule: rt.schedule,
            ticks: cfg.ticks(),
            substeps: cfg.plant.substeps,
            watchdog: TorqueWatchdog::from_config(cfg),
            model: Model::from_config(cfg),
            state: State::at_rest(cfg.start_pose()),
            tx_state: Tx::new(node, topics::PLANT_STATE)?,
            tx_truth: Tx::new(node, topics::PLANT_TRUTH)?,
            rx_torque: Rx::new(node, topics::INNER_TORQUE, 64, true)?,
            // Realtime only (catch-up): the references answering the outer ticks.
            rx_ref: Rx::new(
                node,
                topics::OUTER_VELOCITY_REF,
                64,
                rt.clock == ClockMode::Realtime,
            )?,
            newest_ref: None,
            rx_progress: Rx::new(node, topics::SUPERVISOR_PROGRESS, 8, true)?,
            outer_tick: Waker::new(node, topics::PLANT_STATE_OUTER_TICK)?,
            acked: 0,
            published_ns: vec![(u64::MAX, 0); RING],
            e2e: DurationHistogram::new(),
            safe_ticks: 0,
            cycles: 0,
        })
    }

    fn run_realtime(&mut self, rt: &mut Runtime, start_ns: u64) -> anyhow::Result<End> {
        let n = self.ticks;
        let period_ns = rt.period_ns();
        let guard_ns = period_ns / 10;
        let catch_up_ns = period_ns / 2;
        let mut timer = rt.timer(start_ns, 0);
        let fd = self.rx_torque.fd().context("torque listener")?;
        let ref_fd = self.rx_ref.fd().context("reference listener")?;
        for k in 0..=n {
            let w = timer.wait();
            rt.stats.woke(w.woke_ns);
            let stop = self.poll_control(rt)?;
            // Keep the reference listener drained every tick (it is only waited on when
            // catching up), so that its queue and socket never fill.
            self.drain_refs()?;
            if k > 0 {
                self.drain_torques()?;
                if !self.integrate(k - 1)? {
                    return Ok(End::Diverged(k));
                }
            }
            if k == n {
                return Ok(End::Done);
            }
            if stop {
                return Ok(End::Stopped);
            }
            self.publish_state(k, true)?;
            // The deadline model: the tick's lateness plus its work (integration and the
            // publications) against the budget; the wait for the torque is not work.
            rt.cycle(w.latency_ns(), mono_ns().saturating_sub(w.woke_ns));
            // A whole period or more behind: catching up; close the position loop too.
            let catching_up = w.latency_ns() >= period_ns;
            let outer_tick = catching_up && self.schedule.is_outer_tick(k);
            if outer_tick {
                self.outer_tick.notify()?;
            }
            if self.schedule.is_inner_tick(k) || outer_tick {
                // Normally until shortly before the next deadline; when catching up after a
                // late wake-up (deadline already past), still give the inner loop a bounded
                // chance to answer, so the loop catches up in step instead of timing out.
                let until = timer
                    .next_deadline_ns()
                    .saturating_sub(guard_ns)
                    .max(mono_ns() + catch_up_ns);
                loop {
                    self.drain_torques()?;
                    if outer_tick {
                        self.drain_refs()?;
                    }
                    let now = mono_ns();
                    let torque_done = !self.schedule.is_inner_tick(k) || self.watchdog.answered(k);
                    let ref_done = !outer_tick || self.newest_ref.is_some_and(|r| r >= k);
                    if (torque_done && ref_done) || now >= until {
                        break;
                    }
                    wait_readable(&[fd, ref_fd], Some(until - now));
                }
            }
        }
        Ok(End::Stopped)
    }

    fn run_lockstep(&mut self, rt: &mut Runtime) -> anyhow::Result<End> {
        let n = self.ticks;
        let fds = [
            self.rx_torque.fd().context("torque listener")?,
            rt.control.fd().context("control listener")?,
        ];
        let pfds = [
            self.rx_progress.fd().context("progress listener")?,
            rt.control.fd().context("control listener")?,
        ];
        for k in 0..n {
            // Flow control: never run more than FLOW_WINDOW ticks ahead of what the supervisor
            // has received, so its queues (and the recorder) never overflow. Deterministic
            // either way: lockstep only waits.
            while k >= self.acked + FLOW_WINDOW {
                self.rx_progress.drain_events()?;
                while let Some(p) = self.rx_progress.receive()? {
                    self.acked = self.acked.max(p.header.state_seq);
                }
                if k < self.acked + FLOW_WINDOW {
                    break;
                }
                if self.poll_control(rt)? {
                    return Ok(End::Stopped);
                }
                wait_readable(&pfds, Some(100_000_000));
            }
            let woke = mono_ns();
            rt.stats.woke(woke);
            // Lockstep is latency-bound by its sequential hand-offs: per tick, read control
            // and torques from shared memory, and drain a listener (a system call) only when
            // the wait says it was notified.
            if self.peek_control(rt)? {
                return Ok(End::Stopped);
            }
            // On outer ticks only the position loop is woken: the velocity loop waits for its
            // reference anyway, and that reference's event wakes it (one wake-up of the velocity
            // loop, two context switches, saved per outer tick).
            let outer_tick = self.schedule.is_outer_tick(k);
            self.publish_state(k, !outer_tick)?;
            if outer_tick {
                self.outer_tick.notify()?;
            }
            let wait_start = mono_ns();
            if self.schedule.is_inner_tick(k) {
                loop {
                    self.receive_torques()?;
                    if self.watchdog.answered(k) {
                        break;
                    }
                    let woken = wait_readable_mask(&fds, Some(100_000_000));
                    if woken & 1 != 0 {
                        self.rx_torque.drain_events()?;
                    }
                    if woken & 2 != 0 && self.poll_control(rt)? {
                        return Ok(End::Stopped);
                    }
                }
            }
            let waited = mono_ns().saturating_sub(wait_start);
            if !self.integrate(k)? {
                return Ok(End::Diverged(k + 1));
            }
            // Compute: the tick's own work, without the wait for the torque.
            rt.cycle(0, mono_ns().saturating_sub(woke).saturating_sub(waited));
        }
        Ok(End::Done)
    }

    fn counters(&self) -> Counters {
        Counters {
            cycles: self.cycles,
            end_to_end: Some(self.e2e.percentiles()),
            safety_events: self.safe_ticks,
            ..Counters::default()
        }
    }

    fn ports(&self) -> Ports<'_> {
        Ports {
            received: vec![&self.rx_torque, &self.rx_ref],
            published: vec![&self.tx_state, &self.tx_truth],
        }
    }
}

/// The process: the runtime ([`crate::runtime::main`]) around the plant, with `args` as the
/// supervisor passed them.
pub fn main(args: &crate::args::LoopArgs) -> std::process::ExitCode {
    crate::runtime::main::<Plant>(args, &())
}
