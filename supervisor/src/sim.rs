//! The in-process lockstep simulator: plant, outer and inner loop in one thread.
//!
//! The tick schedule is the contract that the multi-process lockstep stack reproduces bit for
//! bit. At plant tick k, `t_k = k / plant_hz` (computed from k, never accumulated):
//!
//! 1. the plant's state s_k is measured (pose and wheel speeds, exactly as published);
//! 2. if `k % outer_every == 0`, the outer loop steps on (t_k, pose_k) and its v_d is held;
//! 3. if `k % inner_every == 0`, the inner loop steps on (wheel speeds_k, v_d) and its τ is held;
//! 4. the plant integrates [t_k, t_k+1) with the torque its watchdog gives for tick k: s_{k+1}.
//!
//! Steps 2–4 are decided by the same pure rules the processes use (`outer_loop::gate`,
//! `inner_loop::gate`, `plant::watchdog`, all in lockstep mode), and every law steps with the
//! interval between the ticks it used (`msgs::schedule`), exactly as the processes compute it.

use inner_loop::gate::{InnerDecision, InnerGate, RefSample};
use inner_loop::{VelocityController, VelocityOutput};
use msgs::config::{ClockMode, Config};
use msgs::schedule::Schedule;
use outer_loop::gate::{OuterDecision, OuterGate};
use outer_loop::{Measured, PositionController, PositionOutput, Trajectory};
use plant::watchdog::{Applied, TorqueCommand, TorqueWatchdog};
use plant::{Model, Slip, State};

use crate::trace::TraceRow;

/// Everything known at one plant tick; what the recorder and the trace are made of.
#[derive(Debug, Clone, Copy)]
pub struct TickRecord {
    /// Plant tick index k.
    pub k: u64,
    /// Simulated time t_k, s.
    pub t: f64,
    /// Plant state at t_k.
    pub state: State,
    /// The outer loop's output, on outer ticks.
    pub outer: Option<PositionOutput>,
    /// The inner loop's output, on inner ticks.
    pub inner: Option<VelocityOutput>,
    /// Wheel-speed reference in force (held between outer ticks), rad/s.
    pub v_d: [f64; 2],
    /// The plant tick whose state that reference answered.
    pub v_d_state_seq: u64,
    /// Torque applied over [t_k, t_k+1), N·m.
    pub tau: [f64; 2],
    /// Age of the torque in force (ticks) and the safe-state flag, from the plant's watchdog.
    pub applied: Applied,
    /// D(t_k), m.
    pub desired: [f64; 2],
    /// Slip at t_k (truth; controllers never see it).
    pub slip: Slip,
    /// τ_d(t_k), N·m (truth).
    pub disturbance: [f64; 2],
}

impl TickRecord {
    /// The trace row of this tick.
    pub fn row(&self) -> TraceRow {
        TraceRow {
            t: self.t,
            x: self.state.x,
            y: self.state.y,
            theta: self.state.theta,
            w_r: self.state.w_r,
            w_l: self.state.w_l,
            tau_r: self.tau[0],
            tau_l: self.tau[1],
            x_d: self.desired[0],
            y_d: self.desired[1],
            vd_r: self.v_d[0],
            vd_l: self.v_d[1],
        }
    }
}

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The state became NaN or infinite.
    #[error("diverged at t = {t:.3} s (tick {k}): the plant state is not finite")]
    NonFinite {
        /// Tick.
        k: u64,
        /// Time, s.
        t: f64,
    },
    /// The tracking error exceeded `metrics.divergence_bound_m`.
    #[error(
        "diverged at t = {t:.3} s (tick {k}): |D - M| = {error_m:.3} m exceeds metrics.divergence_bound_m = {bound_m} m"
    )]
    ErrorBound {
        /// Tick.
        k: u64,
        /// Time, s.
        t: f64,
        /// Error, m.
        error_m: f64,
        /// Bound, m.
        bound_m: f64,
    },
}

/// The three components in one process, stepping in lockstep.
pub struct Simulator {
    cfg: Config,
    schedule: Schedule,
    model: Model,
    trajectory: Trajectory,
    outer: PositionController,
    inner: VelocityController,
    outer_gate: OuterGate,
    inner_gate: InnerGate,
    watchdog: TorqueWatchdog,
    state: State,
    newest_ref: Option<RefSample>,
    v_d: [f64; 2],
    v_d_state_seq: u64,
    k: u64,
}

impl Simulator {
    /// A simulator at tick 0, robot at rest at the scenario's start pose.
    pub fn new(cfg: &Config) -> Simulator {
        Simulator {
            cfg: cfg.clone(),
            schedule: Schedule::new(&cfg.rates),
            model: Model::from_config(cfg),
            trajectory: Trajectory::of(cfg.scenario.name),
            outer: PositionController::from_config(cfg),
            inner: VelocityController::from_config(cfg),
            outer_gate: OuterGate::from_config(cfg, ClockMode::Lockstep),
            inner_gate: InnerGate::from_config(cfg, ClockMode::Lockstep),
            watchdog: TorqueWatchdog::from_config(cfg),
            state: State::at_rest(cfg.start_pose()),
            newest_ref: None,
            v_d: [0.0; 2],
            v_d_state_seq: 0,
            k: 0,
        }
    }

    /// Performs tick k (steps 1–4 of the module doc) and returns its record.
    pub fn tick(&mut self) -> Result<TickRecord, SimError> {
        let k = self.k;
        let dt = self.schedule.dt(1);
        let t = self.schedule.time_of(k);
        let s = self.state;
        let newest_torque = self.watchdog.newest().map(|n| n.state_seq);
        let outer = match self.outer_gate.next(k, newest_torque) {
            OuterDecision::Step(step) => {
                if step.restart {
                    self.outer.resume();
                }
                let m = Measured {
                    pose: [s.x, s.y, s.theta],
                    wheel_speed: [s.w_r, s.w_l],
                };
                let o = self.outer.step(t, &m, step.dt);
                self.newest_ref = Some(RefSample {
                    state_seq: k,
                    v_ref: o.v_d,
                });
                Some(o)
            }
            OuterDecision::Skip | OuterDecision::Hold => None,
        };
        let inner = match self.inner_gate.next(k, self.newest_ref) {
            InnerDecision::Step(step) => {
                if step.restart {
                    self.inner.resume();
                }
                self.v_d = step.v_d;
                self.v_d_state_seq = step.v_ref_state_seq;
                let i = self.inner.step([s.w_r, s.w_l], step.v_d, step.dt);
                self.watchdog.offer(TorqueCommand {
                    state_seq: k,
                    torque: i.tau,
                });
                Some(i)
            }
            // The outer loop steps first at every tick, so the reference an inner tick needs
            // is always there.
            InnerDecision::Wait | InnerDecision::Skip => None,
        };
        let applied = self.watchdog.torque_for(k);
        let desired = self.trajectory.sample(t).p;
        let rec = TickRecord {
            k,
            t,
            state: s,
            outer,
            inner,
            v_d: self.v_d,
            v_d_state_seq: self.v_d_state_seq,
            tau: applied.torque,
            applied,
            desired,
            slip: self.model.signals.slip(t),
            disturbance: self.model.signals.disturbance(t),
        };
        self.state = self
            .model
            .advance(t, &s, applied.torque, dt, self.cfg.plant.substeps);
        self.k += 1;
        let next = &self.state;
        let t_next = self.schedule.time_of(k + 1);
        if !next.is_finite() {
            return Err(SimError::NonFinite {
                k: k + 1,
                t: t_next,
            });
        }
        let d = self.trajectory.sample(t_next).p;
        let error_m = (d[0] - next.x).hypot(d[1] - next.y);
        let bound_m = self.cfg.metrics.divergence_bound_m;
        if error_m > bound_m {
            return Err(SimError::ErrorBound {
                k: k + 1,
                t: t_next,
                error_m,
                bound_m,
            });
        }
        Ok(rec)
    }

    /// Runs the configured number of ticks, handing each record to `sink`.
    pub fn run(&mut self, mut sink: impl FnMut(&TickRecord)) -> Result<u64, SimError> {
        let n = self.cfg.ticks();
        while self.k < n {
            let rec = self.tick()?;
            sink(&rec);
        }
        Ok(n)
    }
}

/// Runs a whole configuration and returns its trace rows (for metrics and comparisons).
pub fn simulate(cfg: &Config) -> Result<Vec<TraceRow>, SimError> {
    let mut rows = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    Simulator::new(cfg).run(|r| rows.push(r.row()))?;
    Ok(rows)
}
