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
//!
//! Emulated stalls (`supervisor sim --stall`, [`Simulator::with_stalls`]). A stall of a loop
//! process (a SIGSTOP of the real stack, as `supervisor faults` injects) is emulated by not
//! stepping that loop over its window of plant ticks. The gates are then in realtime mode, as
//! in the processes: the velocity loop steps on a stale reference (and on v_ref = 0 once it is
//! older than `controller.stale_ref_ms`), the position loop holds while the velocity loop is
//! silent, the plant's watchdog zeroes a torque older than its timeout, and each loop restarts
//! after its gap by its gate's rule. A reference reaches the velocity loop one plant tick after
//! the state it answers (the processes' hand-off; in lockstep it is the same tick), and within
//! a tick the velocity loop steps before the position loop, as their priorities order them
//! ([`Simulator::tick`]). There is no
//! jitter: it is the real stack's schedule on an ideal machine, deterministic, milliseconds a
//! run. Without stalls nothing of this is used and the run is the lockstep one, bit for bit.

use inner_loop::gate::{InnerGate, RefSample};
use inner_loop::task::{VelocityTask, VelocityTick};
use inner_loop::{VelocityController, VelocityOutput};
use msgs::config::{ClockMode, Config};
use msgs::schedule::Schedule;
use outer_loop::gate::OuterGate;
use outer_loop::plan::PlanFollower;
use outer_loop::task::{PositionTask, PositionTick};
use outer_loop::{Measured, PositionLaw, PositionOutput, Trajectory};
use plant::watchdog::{Applied, TorqueCommand, TorqueWatchdog};
use plant::{Model, Slip, State};

use crate::trace::TraceRow;
use serde::Serialize;

/// The loop process an emulated stall stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StalledLoop {
    /// The velocity loop.
    InnerLoop,
    /// The position loop.
    OuterLoop,
}

impl StalledLoop {
    /// Both, in the order `--stall` lists them.
    pub const ALL: [StalledLoop; 2] = [StalledLoop::InnerLoop, StalledLoop::OuterLoop];

    /// The process name (`inner_loop`, `outer_loop`), as `--stall` and the JSON spell it.
    pub fn name(self) -> &'static str {
        match self {
            StalledLoop::InnerLoop => "inner_loop",
            StalledLoop::OuterLoop => "outer_loop",
        }
    }
}

/// One emulated stall: `process` does not step for `ms` from `at_s` (simulated time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EmulatedStall {
    /// The loop stopped.
    pub process: StalledLoop,
    /// Start, s of simulated time.
    pub at_s: f64,
    /// Length, ms.
    pub ms: f64,
}

/// Parses `LOOP:MS@T[,T…]` (e.g. `inner_loop:250@1,1.4,1.8`): one stall of MS ms per start
/// time T (s). The message names what is wrong.
pub fn parse_stalls(spec: &str) -> Result<Vec<EmulatedStall>, String> {
    let form = "expected LOOP:MS@T[,T…], e.g. inner_loop:250@1,1.4,1.8";
    let (process, rest) = spec.split_once(':').ok_or(form)?;
    let Some(process) = StalledLoop::ALL.into_iter().find(|l| l.name() == process) else {
        return Err(format!(
            "`{process}`: the loop is inner_loop or outer_loop ({form})"
        ));
    };
    let (ms, times) = rest.split_once('@').ok_or(form)?;
    let ms: f64 = match ms.parse() {
        Ok(x) if f64::is_finite(x) && x > 0.0 => x,
        _ => return Err(format!("`{ms}`: the length is a number of ms > 0 ({form})")),
    };
    times
        .split(',')
        .map(|t| match t.parse::<f64>() {
            Ok(at_s) if at_s.is_finite() && at_s >= 0.0 => Ok(EmulatedStall { process, at_s, ms }),
            _ => Err(format!("`{t}`: a start time is a number of s ≥ 0 ({form})")),
        })
        .collect()
}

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

impl SimError {
    /// When the run stopped, s of simulated time.
    pub fn t_s(&self) -> f64 {
        match self {
            SimError::NonFinite { t, .. } | SimError::ErrorBound { t, .. } => *t,
        }
    }
}

/// The three components in one process, stepping in lockstep.
pub struct Simulator {
    cfg: Config,
    schedule: Schedule,
    model: Model,
    /// The position loop (gate, reference, law), as the process steps it.
    outer: PositionTask,
    /// The velocity loop (gate, law), as the process steps it.
    inner: VelocityTask,
    watchdog: TorqueWatchdog,
    state: State,
    newest_ref: Option<RefSample>,
    v_d: [f64; 2],
    v_d_state_seq: u64,
    k: u64,
    /// Emulated stalls as (loop, first plant tick, first tick after); empty: lockstep.
    stalls: Vec<(StalledLoop, u64, u64)>,
    /// With stalls: the reference of this tick, handed to the velocity loop at the next.
    pending_ref: Option<RefSample>,
    /// Plans whose v_d replaces the position law's where they span ([`Simulator::with_plans`]).
    plans: Option<PlanFollower>,
    /// With [`Simulator::timing_outer_steps`]: the wall time of every position-law step, ns.
    outer_step_ns: Option<Vec<u32>>,
}

impl Simulator {
    /// A simulator at tick 0, robot at rest at the scenario's start pose.
    ///
    /// # Panics
    /// When `controller.law` does not build: the loaders check it first
    /// (`outer_loop::law::check`), so only a configuration made in code can get here.
    pub fn new(cfg: &Config) -> Simulator {
        let law = outer_loop::law::build(cfg)
            .unwrap_or_else(|e| panic!("a configuration the loader did not check: {e}"));
        Simulator::with_law(cfg, law)
    }

    /// A simulator that steps `law` as its position law (one outside the registry, say).
    pub fn with_law(cfg: &Config, law: Box<dyn PositionLaw>) -> Simulator {
        Simulator::with_laws(cfg, law, VelocityController::from_config(cfg))
    }

    /// A simulator that steps `outer` as its position law and `inner` as its velocity law (a
    /// pair outside the registries, say).
    pub fn with_laws(
        cfg: &Config,
        outer: Box<dyn PositionLaw>,
        inner: VelocityController,
    ) -> Simulator {
        Simulator::assemble(cfg, outer, inner, ClockMode::Lockstep)
    }

    /// The simulator with the loops' gates in `clock`'s mode (lockstep; realtime when
    /// emulating stalls).
    fn assemble(
        cfg: &Config,
        outer: Box<dyn PositionLaw>,
        inner: VelocityController,
        clock: ClockMode,
    ) -> Simulator {
        Simulator {
            cfg: cfg.clone(),
            schedule: Schedule::new(&cfg.rates),
            model: Model::from_config(cfg),
            outer: PositionTask::new(
                OuterGate::from_config(cfg, clock),
                Trajectory::of(cfg),
                outer,
            ),
            inner: VelocityTask::new(InnerGate::from_config(cfg, clock), inner),
            watchdog: TorqueWatchdog::from_config(cfg),
            state: State::at_rest(cfg.start_pose()),
            newest_ref: None,
            v_d: [0.0; 2],
            v_d_state_seq: 0,
            k: 0,
            stalls: Vec::new(),
            pending_ref: None,
            plans: None,
            outer_step_ns: None,
        }
    }

    /// The same run, measuring the wall time of every position-loop step (the task's
    /// `PositionTask::offer`: gate, reference sample and law, with `std::time::Instant`; read by [`Simulator::outer_step_ns`]). For `supervisor
    /// suite`'s compute column: the simulated run is the same bit for bit, only slower.
    pub fn timing_outer_steps(mut self) -> Simulator {
        self.outer_step_ns = Some(Vec::with_capacity(self.cfg.ticks().min(1 << 20) as usize));
        self
    }

    /// The wall times of the position-law steps so far, ns, in step order (empty unless
    /// [`Simulator::timing_outer_steps`]); a step longer than `u32::MAX` ns is saturated.
    pub fn outer_step_ns(&self) -> &[u32] {
        self.outer_step_ns.as_deref().unwrap_or(&[])
    }

    /// The same run with the position law's v_d replaced, wherever one of `plans` spans the
    /// time, by the plan's (`outer_loop::plan`; the law still steps, so it keeps its state, and
    /// takes over again after the plan). For the report's cusp manoeuvres, which know the slip
    /// ahead: an oracle's, not the stack's.
    pub fn with_plans(mut self, plans: PlanFollower) -> Simulator {
        self.plans = Some(plans);
        self
    }

    /// A simulator that emulates `stalls` of the loop processes (module doc). Without stalls it
    /// is [`Simulator::new`].
    pub fn with_stalls(cfg: &Config, stalls: &[EmulatedStall]) -> Simulator {
        if stalls.is_empty() {
            return Simulator::new(cfg);
        }
        let law = outer_loop::law::build(cfg)
            .unwrap_or_else(|e| panic!("a configuration the loader did not check: {e}"));
        let mut sim = Simulator::assemble(
            cfg,
            law,
            VelocityController::from_config(cfg),
            ClockMode::Realtime,
        );
        let hz = cfg.rates.plant_hz as f64;
        let tick = |s: f64| (s * hz).round().max(0.0) as u64;
        sim.stalls = stalls
            .iter()
            .map(|s| (s.process, tick(s.at_s), tick(s.at_s + s.ms / 1000.0)))
            .collect();
        sim
    }

    /// Whether `process` is stalled at plant tick `k`.
    fn stalled(&self, process: StalledLoop, k: u64) -> bool {
        self.stalls
            .iter()
            .any(|&(p, from, to)| p == process && (from..to).contains(&k))
    }

    /// The position loop's part of tick k: its gate's decision on state `s`, seeing the
    /// velocity loop's newest torque so far, then the law (and a plan) if it steps.
    fn outer_part(&mut self, k: u64, t: f64, s: &State) -> Option<PositionOutput> {
        let emulating = !self.stalls.is_empty();
        let newest_torque = self.watchdog.newest().map(|n| n.state_seq);
        // Realtime gates step on every new state they are given: the processes' timers call
        // them at their own rate, so the emulation does too.
        if emulating && (!self.schedule.is_outer_tick(k) || self.stalled(StalledLoop::OuterLoop, k))
        {
            return None;
        }
        let m = Measured {
            pose: [s.x, s.y, s.theta],
            wheel_speed: [s.w_r, s.w_l],
        };
        let start = self.outer_step_ns.is_some().then(std::time::Instant::now);
        let PositionTick::Stepped(_, mut o) = self.outer.offer(k, t, &m, newest_torque) else {
            return None;
        };
        if let (Some(ns), Some(start)) = (&mut self.outer_step_ns, start) {
            ns.push(u32::try_from(start.elapsed().as_nanos()).unwrap_or(u32::MAX));
        }
        if let Some(v) = self.plans.as_ref().and_then(|p| p.v_d(t, m.pose)) {
            o.v_d = v;
        }
        let r = Some(RefSample {
            state_seq: k,
            v_ref: o.v_d,
        });
        if emulating {
            self.pending_ref = r;
        } else {
            self.newest_ref = r;
        }
        Some(o)
    }

    /// The velocity loop's part of tick k: its gate's decision on the newest reference, then
    /// the law if it steps, its torque offered to the plant's watchdog.
    fn inner_part(&mut self, k: u64, s: &State) -> Option<VelocityOutput> {
        if !self.stalls.is_empty()
            && (!self.schedule.is_inner_tick(k) || self.stalled(StalledLoop::InnerLoop, k))
        {
            return None;
        }
        // Lockstep: the outer loop steps first at every tick, so the reference an inner tick
        // needs is always there (no Wait).
        let VelocityTick::Stepped(step, i) = self.inner.offer(k, [s.w_r, s.w_l], self.newest_ref)
        else {
            return None;
        };
        self.v_d = step.v_d;
        self.v_d_state_seq = step.v_ref_state_seq;
        self.watchdog.offer(TorqueCommand {
            state_seq: k,
            torque: i.tau,
        });
        Some(i)
    }

    /// Performs tick k (steps 1–4 of the module doc) and returns its record.
    ///
    /// Lockstep: the position loop steps first and the velocity loop uses its reference of the
    /// same tick. Emulating stalls: the processes' order, the velocity loop first (it runs at
    /// the higher priority, on the reference of an earlier tick, as `pending_ref` hands them
    /// over), then the position loop, whose gate sees the torque just answered to this state:
    /// after a stall of the velocity loop the position loop restarts at the tick where it
    /// comes back, as the real stack's logs show (`inner/status` and `outer/status`
    /// `restarted` at the same `state_seq`), not one outer period later. Until the first
    /// reference the velocity loop waits for it (`inner_loop::gate`), so at that tick the
    /// position loop steps first and its reference is taken at once, as the waiting process
    /// takes it.
    pub fn tick(&mut self) -> Result<TickRecord, SimError> {
        let k = self.k;
        let dt = self.schedule.dt(1);
        let t = self.schedule.time_of(k);
        let s = self.state;
        let (outer, inner) = if self.stalls.is_empty() || self.newest_ref.is_none() {
            let outer = self.outer_part(k, t, &s);
            if self.newest_ref.is_none() {
                self.newest_ref = self.pending_ref.take();
            }
            (outer, self.inner_part(k, &s))
        } else {
            let inner = self.inner_part(k, &s);
            (self.outer_part(k, t, &s), inner)
        };
        if let Some(r) = self.pending_ref.take() {
            self.newest_ref = Some(r);
        }
        let applied = self
            .watchdog
            .torque_for(k, [self.state.w_r, self.state.w_l]);
        let desired = self.outer.path().sample(t).p;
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
        let d = self.outer.path().sample(t_next).p;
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
    simulate_with_stalls(cfg, &[])
}

/// The same with emulated stalls ([`Simulator::with_stalls`]; none: [`simulate`]).
pub fn simulate_with_stalls(
    cfg: &Config,
    stalls: &[EmulatedStall],
) -> Result<Vec<TraceRow>, SimError> {
    let mut rows = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    Simulator::with_stalls(cfg, stalls).run(|r| rows.push(r.row()))?;
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inner_loop::gate::InnerDecision;
    use outer_loop::gate::OuterDecision;

    fn cfg(duration_s: f64) -> Config {
        let mut c = Config::default();
        c.scenario.duration_s = Some(duration_s);
        c
    }

    fn records(sim: &mut Simulator) -> Vec<TickRecord> {
        let mut v = Vec::new();
        sim.run(|r| v.push(*r)).expect("finishes");
        v
    }

    /// A plan made of a run's own motion (its poses and the wheel speeds it achieved), fed back
    /// over 4–6 s of the oval, keeps the robot on that motion; a plan moved 5 cm sideways pulls
    /// it over, to within a centimetre by the plan's end; outside the plan the law is in charge
    /// (before it, the run is the plain one bit for bit).
    #[test]
    fn a_plan_replaces_the_position_law_over_its_span() {
        use outer_loop::plan::{PlanKnot, TRACKING_GAINS};
        let c = cfg(7.0);
        let plain = records(&mut Simulator::new(&c));
        let plan = |shift: f64| {
            let knots: Vec<PlanKnot> = plain
                .iter()
                .filter(|r| (4.0..=6.0).contains(&r.t))
                .map(|r| PlanKnot {
                    t: r.t,
                    m: [r.state.x + shift, r.state.y],
                    theta: r.state.theta,
                    v_d: [r.state.w_r, r.state.w_l],
                })
                .collect();
            PlanFollower::new(vec![knots], TRACKING_GAINS, c.robot.r, c.robot.b)
        };
        let gap = |a: &TickRecord, m: [f64; 2]| (a.state.x - m[0]).hypot(a.state.y - m[1]);
        for (shift, within) in [(0.0, 0.005), (0.05, 0.01)] {
            let follower = plan(shift);
            let run = records(&mut Simulator::new(&c).with_plans(follower.clone()));
            let before = run.iter().zip(&plain).take_while(|(r, _)| r.t < 4.0);
            assert!(before.clone().count() > 3000);
            assert!(before.into_iter().all(|(r, p)| r.state == p.state));
            let end = run
                .iter()
                .rfind(|r| r.t <= 6.0)
                .expect("a tick in the plan");
            let k = follower.at(end.t).expect("spanned");
            assert!(
                gap(end, k.m) < within,
                "{shift}: {} m off the plan",
                gap(end, k.m)
            );
            if shift > 0.0 {
                // Pulled away from the plain run's path towards the shifted plan.
                let p = plain.iter().find(|p| p.t == end.t).expect("same ticks");
                assert!(gap(end, [p.state.x, p.state.y]) > 0.04);
            }
        }
    }

    #[test]
    fn stall_specs_parse_or_say_what_is_wrong() {
        let s = parse_stalls("inner_loop:250@1,1.4").unwrap();
        assert_eq!(
            s,
            vec![
                EmulatedStall {
                    process: StalledLoop::InnerLoop,
                    at_s: 1.0,
                    ms: 250.0
                },
                EmulatedStall {
                    process: StalledLoop::InnerLoop,
                    at_s: 1.4,
                    ms: 250.0
                }
            ]
        );
        assert_eq!(
            parse_stalls("outer_loop:5@0").unwrap()[0].process,
            StalledLoop::OuterLoop
        );
        for (bad, names) in [
            ("plant:250@1", "`plant`"),
            ("inner_loop:0@1", "`0`"),
            ("inner_loop:nan@1", "`nan`"),
            ("inner_loop:250@-1", "`-1`"),
            ("inner_loop:250@1,", "``"),
            ("inner_loop:250", "expected"),
            ("inner_loop", "expected"),
        ] {
            let e = parse_stalls(bad).unwrap_err();
            assert!(e.contains(names), "{bad}: {e}");
        }
    }

    /// The start of a realtime run cannot deadlock. The position loop holds while the velocity
    /// loop has not answered within the torque timeout, and the velocity loop waits for the
    /// first reference: with the position loop's first state late (tick 5), the velocity loop
    /// still answers by the timeout (on v_d = 0), and the position loop then steps. Without the
    /// bound on the wait, both waited and the run stopped (`faults --quick`, once in two).
    #[test]
    fn a_late_position_loop_at_the_start_does_not_deadlock_the_gates() {
        let c = Config::default();
        let mut inner = InnerGate::from_config(&c, ClockMode::Realtime);
        let mut outer = OuterGate::from_config(&c, ClockMode::Realtime);
        let mut newest_torque = None;
        for k in 0..5 {
            if let InnerDecision::Step(s) = inner.next(k, None) {
                assert!(s.stale && s.v_d == [0.0; 2]);
                newest_torque = Some(k);
            }
        }
        assert_eq!(newest_torque, Some(4));
        assert!(matches!(
            outer.next(5, newest_torque),
            OuterDecision::Step(_)
        ));
    }

    /// Without stalls the emulating simulator is the lockstep one, bit for bit.
    #[test]
    fn no_stall_is_the_lockstep_run() {
        let c = cfg(2.0);
        let a: Vec<TraceRow> = records(&mut Simulator::new(&c))
            .iter()
            .map(|r| r.row())
            .collect();
        let b: Vec<TraceRow> = records(&mut Simulator::with_stalls(&c, &[]))
            .iter()
            .map(|r| r.row())
            .collect();
        assert_eq!(a, b);
    }

    /// A 250 ms stall of the velocity loop from t = 1 s, by its effect: no inner step inside
    /// the window and steps again after it; the plant's watchdog hands the torque to its brake
    /// once it is older than the timeout, exactly until the loop answers again; the position
    /// loop holds (no step) while the velocity loop is silent and restarts after; the run is
    /// deterministic.
    #[test]
    fn an_inner_stall_makes_the_plant_safe_and_the_loops_restart() {
        let c = cfg(3.0);
        let stall = parse_stalls("inner_loop:250@1").unwrap();
        let run = || records(&mut Simulator::with_stalls(&c, &stall));
        let recs = run();
        let (from, to) = (1000, 1250);
        assert!(recs[from..to].iter().all(|r| r.inner.is_none()));
        assert!(recs[to..to + 4].iter().any(|r| r.inner.is_some()));
        let timeout = c.torque_timeout_ticks();
        for r in &recs[from..to] {
            let age = r.k - (from as u64 - 1);
            assert_eq!(r.applied.safe, age > timeout, "tick {}", r.k);
            if r.applied.safe {
                let w = [r.state.w_r, r.state.w_l];
                let brake = plant::watchdog::Brake::from_config(&c);
                assert_eq!(
                    r.tau,
                    plant::watchdog::brake_torque(&brake, w),
                    "tick {}",
                    r.k
                );
            }
        }
        assert!(recs[to + 5..].iter().all(|r| !r.applied.safe));
        let outer_in = recs[from + timeout as usize + 1..to]
            .iter()
            .filter(|r| r.outer.is_some())
            .count();
        assert_eq!(
            outer_in, 0,
            "the position loop stepped while the wheels were safe"
        );
        assert!(recs[to..to + 8].iter().any(|r| r.outer.is_some()));
        let again = run();
        let rows = |v: &[TickRecord]| v.iter().map(|r| r.row()).collect::<Vec<_>>();
        assert_eq!(rows(&recs), rows(&again));
    }

    /// A 200 ms stall of the position loop: the velocity loop steps on, with v_ref = 0 once
    /// the reference is older than `controller.stale_ref_ms`, and the torque never times out.
    #[test]
    fn an_outer_stall_leaves_the_velocity_loop_on_a_zero_reference() {
        let c = cfg(2.0);
        let stall = parse_stalls("outer_loop:200@1").unwrap();
        let recs = records(&mut Simulator::with_stalls(&c, &stall));
        let (from, to) = (1000usize, 1200usize);
        assert!(recs[from..to].iter().all(|r| r.outer.is_none()));
        assert!(recs[from..to].iter().all(|r| !r.applied.safe));
        let stale = c.stale_ref_ticks() as usize;
        let late = &recs[from + stale + 8..to];
        assert!(late.iter().all(|r| r.v_d == [0.0, 0.0]), "v_d held");
        assert!(recs[from..from + 4].iter().all(|r| r.v_d != [0.0, 0.0]));
    }
}
