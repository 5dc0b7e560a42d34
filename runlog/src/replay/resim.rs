//! `replay resim`: the recorded controller inputs through the current controller code, compared
//! bit for bit with the recorded outputs (a golden-run regression check, STYLE 8).
//!
//! Inputs are taken exactly as each recorded command answered them, via `Header.state_seq`:
//!
//! - outer step n (the n-th `outer/velocity_ref` / `outer/status`, by `seq`): the pose and wheel
//!   speeds of the `plant/state` with `seq == state_seq`, at its `sim_time_s`, with Δt = the ticks since the
//!   previous step's `state_seq` / plant_hz (SPEC §4 "Time", exactly as the loop computed it,
//!   `msgs::schedule::Schedule::step_dt`);
//! - inner step n (`inner/torque` / `inner/status`): the wheel speeds of `plant/state`
//!   `state_seq`, and the reference the loop used: `InnerStatus.v_ref` (its origin is
//!   `v_ref_state_seq`); when the status is missing, the lockstep schedule of
//!   [`sim`] (the latest `outer/velocity_ref` with `state_seq ≤` the torque's), with Δt
//!   from the tick numbers as for the outer loop.
//!
//! On a lockstep (`sim`) log this is the simulator's own tick schedule, so the comparison is
//! exact; on a realtime log it is exactly the input each command answered. The reference an
//! `inner/status` says it used is also checked against the log: the recorded
//! `outer/velocity_ref` answering its `v_ref_state_seq`, or exactly 0 on a stale step. The loops'
//! tasks ([`VelocityTask`], [`PositionTask`]) are built from the recorded configuration and
//! stepped through `apply`, the step path the processes, `sim` and lockstep share (their `offer`
//! is the gate's decision, then `apply`); here the decisions (restart, Δt, reference) come from
//! the log. Every output field is compared with `f64::to_bits`.

use super::{load, ReplayError};
use inner_loop::gate::{InnerGate, InnerStep};
use inner_loop::task::VelocityTask;
use inner_loop::VelocityController;
use msgs::config::ClockMode;
use msgs::schedule::{Schedule, StepTracker};
use outer_loop::gate::{OuterGate, OuterStep};
use outer_loop::task::PositionTask;
use outer_loop::{Measured, Trajectory};
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::Path;
use wire::messages::{Header, InnerStatus, OuterStatus, PlantState, VelocityRef, WheelTorque};
use wire::topics;
use wire::BusMessage;

/// The first output that differs.
#[derive(Debug, Clone, PartialEq)]
pub struct Divergence {
    /// Topic of the recorded output.
    pub topic: &'static str,
    /// Its `Header.seq`.
    pub seq: u64,
    /// Its `Header.state_seq`.
    pub state_seq: u64,
    /// Field (protobuf name).
    pub field: &'static str,
    /// Recorded value.
    pub recorded: f64,
    /// Recomputed value.
    pub recomputed: f64,
}

impl fmt::Display for Divergence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} seq {} (answering plant/state {}): field {}: recorded {:e} ({:#018x}), recomputed {:e} ({:#018x})",
            self.topic,
            self.seq,
            self.state_seq,
            self.field,
            self.recorded,
            self.recorded.to_bits(),
            self.recomputed,
            self.recomputed.to_bits()
        )
    }
}

/// The comparison's result.
#[derive(Debug, Clone, Default)]
pub struct ResimReport {
    /// Outer steps recomputed.
    pub outer_steps: u64,
    /// Inner steps recomputed.
    pub inner_steps: u64,
    /// Output fields compared.
    pub fields_compared: u64,
    /// Controller restarts the log records (`restarted` in `inner/status`, `outer/status`),
    /// reproduced by rebuilding the controller at the same step.
    pub restarts: u64,
    /// Output messages that differ in at least one field.
    pub divergent_messages: u64,
    /// How many recorded values differ, per `topic.field`.
    pub divergent_fields: BTreeMap<String, u64>,
    /// The earliest divergence (smallest `state_seq`, outer before inner), if any.
    pub first: Option<Divergence>,
}

impl ResimReport {
    /// Compares the recorded output message `h` of `topic` with its recomputation, field by
    /// field in order: `(field, recorded, recomputed)`.
    fn compare(&mut self, topic: &'static str, h: &Header, fields: &[(&'static str, f64, f64)]) {
        let mut divergent = false;
        for &(field, recorded, recomputed) in fields {
            self.fields_compared += 1;
            if recorded.to_bits() == recomputed.to_bits() {
                continue;
            }
            divergent = true;
            *self
                .divergent_fields
                .entry(format!("{topic}.{field}"))
                .or_default() += 1;
            let d = Divergence {
                topic,
                seq: h.seq,
                state_seq: h.state_seq,
                field,
                recorded,
                recomputed,
            };
            let better = match &self.first {
                None => true,
                Some(f) => d.state_seq < f.state_seq,
            };
            if better {
                self.first = Some(d);
            }
        }
        if divergent {
            self.divergent_messages += 1;
        }
    }
}

#[derive(Default)]
struct Step<O, S> {
    out: Option<O>,
    status: Option<S>,
}

/// The recorded steps of both loops, by `Header.seq`, and the states they answered.
struct Recorded {
    states: HashMap<u64, PlantState>,
    outer: BTreeMap<u64, Step<VelocityRef, OuterStatus>>,
    inner: BTreeMap<u64, Step<WheelTorque, InnerStatus>>,
}

impl Recorded {
    fn of(bus: &[(u64, BusMessage)]) -> Recorded {
        let mut states: HashMap<u64, PlantState> = HashMap::new();
        let mut outer: BTreeMap<u64, Step<VelocityRef, OuterStatus>> = BTreeMap::new();
        let mut inner: BTreeMap<u64, Step<WheelTorque, InnerStatus>> = BTreeMap::new();
        for (_, m) in bus {
            match m {
                BusMessage::PlantState(s) => {
                    states.insert(s.header.seq, *s);
                }
                BusMessage::VelocityRef(v) => outer.entry(v.header.seq).or_default().out = Some(*v),
                BusMessage::OuterStatus(v) => {
                    outer.entry(v.header.seq).or_default().status = Some(*v)
                }
                BusMessage::WheelTorque(v) => inner.entry(v.header.seq).or_default().out = Some(*v),
                BusMessage::InnerStatus(v) => {
                    inner.entry(v.header.seq).or_default().status = Some(*v)
                }
                _ => {}
            }
        }
        Recorded {
            states,
            outer,
            inner,
        }
    }

    /// The *plant/state* `state_seq` that `topic` seq `seq` answered.
    fn state(
        &self,
        path: &Path,
        topic: &str,
        seq: u64,
        state_seq: u64,
    ) -> Result<PlantState, ReplayError> {
        self.states.get(&state_seq).copied().ok_or_else(|| {
            ReplayError::Other(format!(
                "{}: {topic} seq {seq} answers plant/state {state_seq}, which is not in the log: \
                 its input is unknown",
                path.display()
            ))
        })
    }
}

/// A loop's status message: whether the loop warm-restarted its law before the step.
trait LoopStatus: wire::Message {
    fn restarted(&self) -> bool;
}

impl LoopStatus for OuterStatus {
    fn restarted(&self) -> bool {
        self.restarted != 0
    }
}

impl LoopStatus for InnerStatus {
    fn restarted(&self) -> bool {
        self.restarted != 0
    }
}

/// What a recorded step of either loop takes alike.
struct Inputs {
    /// The header it answered by (its output's, else its status's).
    h: Header,
    /// The *plant/state* it answered.
    s: PlantState,
    /// The loop warm-restarted its law before this step (realtime scheduling gap).
    restarted: bool,
    /// Its Δt, exactly as the loop computed it.
    dt: f64,
}

/// One loop's recorded steps, taken in `seq` order.
struct Steps<'a> {
    path: &'a Path,
    rec: &'a Recorded,
    schedule: &'a Schedule,
    /// The loop's output topic (named when a step's state is missing).
    topic: &'static str,
    /// The loop's period, plant ticks.
    every: u64,
    tracker: StepTracker,
}

impl<'a> Steps<'a> {
    fn new(
        path: &'a Path,
        rec: &'a Recorded,
        schedule: &'a Schedule,
        topic: &'static str,
        every: u64,
    ) -> Self {
        Steps {
            path,
            rec,
            schedule,
            topic,
            every,
            tracker: StepTracker::new(),
        }
    }

    /// The inputs of step `seq` (its restart counted in `report`); `None` for a step with
    /// neither output nor status.
    fn inputs<O: wire::Message, S: LoopStatus>(
        &mut self,
        seq: u64,
        step: &Step<O, S>,
        report: &mut ResimReport,
    ) -> Result<Option<Inputs>, ReplayError> {
        let h = match (&step.out, &step.status) {
            (Some(o), _) => *o.header(),
            (None, Some(s)) => *s.header(),
            (None, None) => return Ok(None),
        };
        let s = self.rec.state(self.path, self.topic, seq, h.state_seq)?;
        let restarted = step.status.as_ref().is_some_and(LoopStatus::restarted);
        report.restarts += restarted as u64;
        let dt = self
            .schedule
            .step_dt(self.tracker.arrival(h.state_seq), restarted, self.every);
        self.tracker.stepped(h.state_seq);
        Ok(Some(Inputs {
            h,
            s,
            restarted,
            dt,
        }))
    }
}

/// Every step of `topic` from 0 on is in the log (`keys` in order).
fn check_contiguous(path: &Path, topic: &str, keys: Vec<u64>) -> Result<(), ReplayError> {
    for (i, k) in keys.into_iter().enumerate() {
        if k != i as u64 {
            return Err(ReplayError::Other(format!(
                "{}: {topic}: step {i} is missing (next recorded seq is {k}); the \
                 controller's state after it is unknown",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Runs the comparison on `path`.
pub fn resim(path: &Path) -> Result<ResimReport, ReplayError> {
    let wanted = [
        topics::PLANT_STATE.name,
        topics::INNER_TORQUE.name,
        topics::INNER_STATUS.name,
        topics::OUTER_VELOCITY_REF.name,
        topics::OUTER_STATUS.name,
    ];
    let log = load(path, "resim", |t| wanted.contains(&t))?;
    log.require_complete(path)?;
    let cfg = log.config(path)?;
    let rec = Recorded::of(&log.bus);
    if rec.outer.is_empty() && rec.inner.is_empty() {
        return Err(ReplayError::Other(format!(
            "{}: no controller output recorded (no {} or {} messages): nothing to compare",
            path.display(),
            topics::OUTER_VELOCITY_REF.name,
            topics::INNER_TORQUE.name
        )));
    }
    check_contiguous(
        path,
        topics::OUTER_VELOCITY_REF.name,
        rec.outer.keys().copied().collect(),
    )?;
    check_contiguous(
        path,
        topics::INNER_TORQUE.name,
        rec.inner.keys().copied().collect(),
    )?;
    let mut report = ResimReport::default();
    let schedule = Schedule::new(&cfg.rates);
    let v_refs = resim_outer(path, &cfg, &schedule, &rec, &mut report)?;
    resim_inner(path, &cfg, &schedule, &rec, &v_refs, &mut report)?;
    Ok(report)
}

/// The outer loop's steps, recomputed and compared; returns the recorded `v_ref` of each
/// step by the `state_seq` it answered.
fn resim_outer(
    path: &Path,
    cfg: &msgs::config::Config,
    schedule: &Schedule,
    rec: &Recorded,
    report: &mut ResimReport,
) -> Result<BTreeMap<u64, [f64; 2]>, ReplayError> {
    let law = outer_loop::law::build(cfg)
        .map_err(|e| ReplayError::Other(format!("the log's law: {e}")))?;
    // The loop's own task, stepped through its shared step path (`PositionTask::apply`) with
    // the decisions the log records; the gate is not consulted.
    let mut task = PositionTask::new(
        OuterGate::from_config(cfg, ClockMode::Lockstep),
        Trajectory::of(cfg),
        law,
    );
    let mut steps = Steps::new(
        path,
        rec,
        schedule,
        topics::OUTER_VELOCITY_REF.name,
        schedule.outer_every(),
    );
    let mut v_refs: BTreeMap<u64, [f64; 2]> = BTreeMap::new();
    for (seq, step) in &rec.outer {
        let Some(Inputs {
            s, restarted, dt, ..
        }) = steps.inputs(*seq, step, report)?
        else {
            continue;
        };
        let m = Measured {
            pose: [s.x, s.y, s.theta],
            wheel_speed: s.wheel_speed,
        };
        let t = s.header.sim_time_s;
        let o = task.apply(
            &OuterStep {
                restart: restarted,
                dt,
            },
            t,
            &m,
        );
        report.outer_steps += 1;
        if let Some(r) = &step.out {
            v_refs.insert(r.header.state_seq, r.v_ref);
            report.compare(
                topics::OUTER_VELOCITY_REF.name,
                &r.header,
                &[
                    ("v_ref_r", r.v_ref[0], o.v_d[0]),
                    ("v_ref_l", r.v_ref[1], o.v_d[1]),
                ],
            );
        }
        if let Some(r) = &step.status {
            report.compare(
                topics::OUTER_STATUS.name,
                &r.header,
                &[
                    ("desired_x", r.desired[0], o.desired[0]),
                    ("desired_y", r.desired[1], o.desired[1]),
                    ("target_x", r.target[0], o.target[0]),
                    ("target_y", r.target[1], o.target[1]),
                    ("e_p_x", r.e_p[0], o.e_p[0]),
                    ("e_p_y", r.e_p[1], o.e_p[1]),
                    ("d_hat_x", r.d_hat[0], o.d_hat[0]),
                    ("d_hat_y", r.d_hat[1], o.d_hat[1]),
                ],
            );
        }
    }
    Ok(v_refs)
}

/// The inner loop's steps, recomputed and compared; `v_refs` are the outer loop's outputs
/// ([`resim_outer`]).
fn resim_inner(
    path: &Path,
    cfg: &msgs::config::Config,
    schedule: &Schedule,
    rec: &Recorded,
    v_refs: &BTreeMap<u64, [f64; 2]>,
    report: &mut ResimReport,
) -> Result<(), ReplayError> {
    let law = inner_loop::law::build(cfg)
        .map_err(|e| ReplayError::Other(format!("the log's velocity law: {e}")))?;
    // The loop's own task through its shared step path (`VelocityTask::apply`), as above.
    let mut task = VelocityTask::new(
        InnerGate::from_config(cfg, ClockMode::Lockstep),
        VelocityController::with_law(law),
    );
    let mut steps = Steps::new(
        path,
        rec,
        schedule,
        topics::INNER_TORQUE.name,
        schedule.inner_every(),
    );
    for (seq, step) in &rec.inner {
        let Some(Inputs {
            h,
            s,
            restarted,
            dt,
        }) = steps.inputs(*seq, step, report)?
        else {
            continue;
        };
        let v_ref = match &step.status {
            Some(st) => st.v_ref,
            None => v_refs
                .range(..=h.state_seq)
                .next_back()
                .map(|(_, v)| *v)
                .unwrap_or([0.0; 2]),
        };
        let step_taken = InnerStep {
            v_d: v_ref,
            v_ref_state_seq: step.status.map_or(0, |st| st.v_ref_state_seq),
            stale: step.status.is_some_and(|st| st.ref_stale != 0),
            restart: restarted,
            dt,
        };
        let o = task.apply(&step_taken, s.wheel_speed);
        report.inner_steps += 1;
        if let Some(r) = &step.out {
            report.compare(
                topics::INNER_TORQUE.name,
                &r.header,
                &[
                    ("torque_r", r.torque[0], o.tau[0]),
                    ("torque_l", r.torque[1], o.tau[1]),
                ],
            );
        }
        if let Some(r) = &step.status {
            // The reference the loop says it used: the recorded `outer/velocity_ref` answering
            // `v_ref_state_seq`, or exactly 0 on a stale step.
            let expected = if r.ref_stale != 0 {
                Some([0.0; 2])
            } else {
                v_refs.get(&r.v_ref_state_seq).copied()
            };
            let mut fields = Vec::with_capacity(6);
            if let Some(v) = expected {
                fields.extend([("v_ref_r", r.v_ref[0], v[0]), ("v_ref_l", r.v_ref[1], v[1])]);
            }
            fields.extend([
                ("e_v_r", r.e_v[0], o.e_v[0]),
                ("e_v_l", r.e_v[1], o.e_v[1]),
                ("d_hat_r", r.d_hat[0], o.d_hat[0]),
                ("d_hat_l", r.d_hat[1], o.d_hat[1]),
            ]);
            report.compare(topics::INNER_STATUS.name, &r.header, &fields);
        }
    }
    Ok(())
}
