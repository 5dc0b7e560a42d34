//! What the supervisor has seen of a run, in memory bounded by a window of ticks, not by the
//! run's length: a 25-hour run holds what a 10-second one does.
//!
//! A plant tick becomes a trace row once its state and truth have both arrived and the
//! wheel-speed reference in force is known (the `inner/status` of that tick, or else the newest
//! `outer/velocity_ref` up to it, once statuses and references of later ticks have come). Rows leave in tick order, into the streaming [`Accumulator`] of the metrics and, when
//! asked, a CSV trace file; a tick still incomplete [`WINDOW_S`] behind the newest state is
//! given up (a lost or non-finite message leaves no row, as before).

use super::gaps::{self, GapTracker};
use super::{lag, PROCESSES};
use msgs::config::{ClockMode, Config};
use outer_loop::Trajectory;
use sim::metrics::{self, Accumulator, Metrics};
use sim::summary::{GapSummary, SafetySummary};
use sim::trace::{self, TraceRow};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;
use wire::messages::{Header, PlantState, PlantTruth};
use wire::BusMessage;

/// How far behind the newest plant state an incomplete tick waits for its other messages, s.
pub const WINDOW_S: f64 = 2.0;

/// One tick of the window.
#[derive(Debug, Clone, Copy)]
struct Slot {
    tick: u64,
    state: Option<PlantState>,
    truth: Option<PlantTruth>,
    inner_vref: Option<[f64; 2]>,
}

impl Slot {
    const EMPTY: Slot = Slot {
        tick: u64::MAX,
        state: None,
        truth: None,
        inner_vref: None,
    };
}

/// What the supervisor has seen of the run.
pub(super) struct Collector {
    n: u64,
    schedule: msgs::schedule::Schedule,
    trajectory: Trajectory,
    bound_m: f64,
    window: Vec<Slot>,
    /// The next tick to become a row (every tick below it has left the window).
    next_row: u64,
    /// One past the highest tick an `inner/status` was seen for.
    inner_seen: u64,
    /// One past the highest tick a velocity reference was seen for.
    vref_seen: u64,
    /// Velocity references not yet in force at `next_row`, by tick.
    vrefs: VecDeque<(u64, [f64; 2])>,
    v_d: [f64; 2],
    metrics: Accumulator,
    trace: Option<trace::CsvWriter>,
    pub truths_seen: u64,
    pub safety: SafetySummary,
    pub diverged: Option<(u64, String)>,
    pub received: BTreeMap<String, u64>,
    pub lost: BTreeMap<String, u64>,
    next_seq: BTreeMap<&'static str, u64>,
    /// Newest message time per process (plant, inner_loop, outer_loop), ns.
    pub last_seen: [u64; 3],
    /// Realtime only: the overrun rule (from START on), and its first overrun.
    pub lag: Option<lag::LagMonitor>,
    pub overrun: Option<lag::Overrun>,
    /// Realtime only: the gap rules, and the gaps found but not yet emitted as events.
    pub gaps: Option<GapTracker>,
    pub new_gaps: Vec<gaps::Gap>,
    pub gap_summary: GapSummary,
}

impl Collector {
    /// A collector for a run of `cfg`, writing the trace to `trace` when given.
    pub fn new(
        cfg: &Config,
        clock: ClockMode,
        trace: Option<&Path>,
    ) -> Result<Collector, trace::TraceWriteError> {
        let n = cfg.ticks();
        let r = &cfg.rates;
        let window = ((WINDOW_S * r.plant_hz as f64) as usize).max(64);
        Ok(Collector {
            n,
            schedule: msgs::schedule::Schedule::new(&cfg.rates),
            trajectory: Trajectory::of(cfg),
            bound_m: cfg.metrics.divergence_bound_m,
            window: vec![Slot::EMPTY; window],
            next_row: 0,
            inner_seen: 0,
            vref_seen: 0,
            vrefs: VecDeque::new(),
            v_d: [0.0; 2],
            metrics: Accumulator::new(metrics::Context::of(cfg), cfg.metrics, n),
            trace: trace.map(trace::CsvWriter::create).transpose()?,
            truths_seen: 0,
            safety: SafetySummary::default(),
            diverged: None,
            received: BTreeMap::new(),
            lost: BTreeMap::new(),
            next_seq: BTreeMap::new(),
            last_seen: [0; 3],
            gaps: (clock == ClockMode::Realtime).then(|| {
                GapTracker::new(
                    PROCESSES,
                    [
                        r.plant_period_ns(),
                        r.inner_period_ns(),
                        r.outer_period_ns(),
                    ],
                    cfg.realtime.gap_event_ms as u64 * 1_000_000,
                )
            }),
            lag: None,
            overrun: None,
            new_gaps: Vec::new(),
            gap_summary: GapSummary {
                threshold_ms: cfg.realtime.gap_event_ms,
                ..GapSummary::default()
            },
        })
    }

    /// The ticks that can still become rows end here: the run's end, or the diverged tick.
    fn end(&self) -> u64 {
        self.diverged.as_ref().map(|d| d.0).unwrap_or(self.n)
    }

    /// The slot of tick `k` if it is still in the window.
    fn held(&self, k: u64) -> Option<&Slot> {
        let s = &self.window[(k % self.window.len() as u64) as usize];
        (s.tick == k).then_some(s)
    }

    /// The slot of tick `k` to fill, making room for it first; `None` for a tick that has
    /// already left the window or lies beyond the run.
    fn slot(&mut self, k: u64) -> Option<&mut Slot> {
        if k < self.next_row || k >= self.n {
            return None;
        }
        let w = self.window.len() as u64;
        if k >= self.next_row + w {
            self.advance(k + 1 - w);
        }
        let s = &mut self.window[(k % w) as usize];
        if s.tick != k {
            *s = Slot {
                tick: k,
                ..Slot::EMPTY
            };
        }
        Some(s)
    }

    /// Moves complete ticks out of the window in order; every tick below `force` leaves
    /// whether complete or not.
    fn advance(&mut self, force: u64) {
        let end = self.end();
        while self.next_row < end {
            let k = self.next_row;
            let slot = self.held(k).copied();
            let ready = slot.is_some_and(|s| {
                // Without the inner loop's own reference for k, the row takes the newest
                // velocity reference up to k: known once one for a later tick has come.
                s.state.is_some()
                    && s.truth.is_some()
                    && (s.inner_vref.is_some() || (self.inner_seen > k && self.vref_seen > k))
            });
            if !ready && k >= force {
                break;
            }
            if let Some(Slot {
                state: Some(s),
                truth: Some(t),
                inner_vref,
                ..
            }) = slot
            {
                self.row(k, &s, &t, inner_vref);
            }
            self.next_row += 1;
        }
    }

    fn row(&mut self, k: u64, s: &PlantState, t: &PlantTruth, inner_vref: Option<[f64; 2]>) {
        while let Some(&(seq, v)) = self.vrefs.front() {
            if seq > k {
                break;
            }
            self.v_d = v;
            self.vrefs.pop_front();
        }
        let vd = inner_vref.unwrap_or(self.v_d);
        let tk = self.schedule.time_of(k);
        let d = self.trajectory.sample(tk).p;
        let r = TraceRow::of_state(tk, s, t.applied_torque, d, vd);
        self.metrics.push(&r);
        if let Some(f) = self.trace.as_mut() {
            f.row(&r);
        }
    }

    /// Feeds a loop's step (index into [`PROCESSES`]) to the gap rules.
    fn step_of(&mut self, i: usize, h: &Header) {
        let input = (i > 0)
            .then(|| {
                self.held(h.state_seq)
                    .and_then(|s| s.state)
                    .map(|s| s.header.publish_mono_ns)
            })
            .flatten();
        if let Some(g) = self.gaps.as_mut() {
            for gap in g
                .step(i, h.publish_mono_ns, h.state_seq, input)
                .into_iter()
                .flatten()
            {
                self.gap_summary.add(&gap);
                self.new_gaps.push(gap);
            }
        }
    }

    /// Takes one message received at `now` (CLOCK_MONOTONIC, ns).
    pub fn see(&mut self, now: u64, m: &BusMessage) {
        let topic = m.topic();
        let seq = m.header().seq;
        *self.received.entry(topic.to_string()).or_default() += 1;
        let next = self.next_seq.entry(topic).or_insert(0);
        if seq > *next {
            *self.lost.entry(topic.to_string()).or_default() += seq - *next;
        }
        *next = (*next).max(seq + 1);
        match m {
            BusMessage::PlantState(s) => {
                self.last_seen[0] = now;
                let k = s.header.state_seq;
                if let Some(slot) = self.slot(k) {
                    slot.state = Some(*s);
                }
                self.step_of(0, &s.header);
                if let Some(o) = self
                    .lag
                    .as_mut()
                    .and_then(|l| l.state(k, s.header.publish_mono_ns))
                {
                    self.overrun.get_or_insert(o);
                }
                let d = self.trajectory.sample(self.schedule.time_of(k)).p;
                let e = (d[0] - s.x).hypot(d[1] - s.y);
                if e > self.bound_m && self.diverged.is_none() {
                    self.diverged = Some((
                        k,
                        format!(
                            "diverged at t = {:.3} s (tick {k}): |D - M| = {e:.3} m exceeds metrics.divergence_bound_m = {} m",
                            self.schedule.time_of(k),
                            self.bound_m
                        ),
                    ));
                }
            }
            BusMessage::PlantTruth(t) => {
                self.last_seen[0] = now;
                self.truths_seen += 1;
                self.safety.safe_state_ticks += t.safe_state as u64;
                if let Some(slot) = self.slot(t.header.state_seq) {
                    slot.truth = Some(*t);
                }
            }
            BusMessage::WheelTorque(t) => {
                self.last_seen[1] = now;
                self.step_of(1, &t.header);
            }
            BusMessage::InnerStatus(s) => {
                self.safety.ref_stale_steps += s.ref_stale as u64;
                let k = s.header.state_seq;
                if let Some(slot) = self.slot(k) {
                    slot.inner_vref = Some(s.v_ref);
                }
                self.inner_seen = self.inner_seen.max(k.saturating_add(1));
            }
            BusMessage::VelocityRef(r) => {
                self.last_seen[2] = now;
                let k = r.header.state_seq;
                let at = self.vrefs.partition_point(|v| v.0 <= k);
                self.vrefs.insert(at, (k, r.v_ref));
                self.vref_seen = self.vref_seen.max(k.saturating_add(1));
                self.step_of(2, &r.header);
            }
            // The other topics (outer/status, supervisor/control, any added since) carry
            // nothing the trace, the metrics or the heartbeats read.
            _ => {}
        }
        self.advance(0);
    }

    /// Every plant tick has been received.
    pub fn finished(&self) -> bool {
        self.truths_seen >= self.n
    }

    /// Flushes the window: the metrics over every row, how many rows there were, and the trace
    /// file's first error.
    pub fn finish(mut self) -> (Metrics, u64, Result<(), trace::TraceWriteError>) {
        self.advance(u64::MAX);
        let traced = self.trace.take().map_or(Ok(()), trace::CsvWriter::finish);
        (self.metrics.finish(), self.metrics.rows(), traced)
    }

    /// Slots and queued references held now (bounded by the window, whatever the run's length).
    #[cfg(test)]
    fn held_len(&self) -> usize {
        self.window.len() + self.vrefs.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wire::messages::InnerStatus;

    fn msgs_of_tick(k: u64, x: f64) -> [BusMessage; 3] {
        let h = Header {
            seq: k,
            state_seq: k,
            ..Header::default()
        };
        [
            BusMessage::PlantState(PlantState {
                header: h,
                x,
                ..PlantState::default()
            }),
            BusMessage::PlantTruth(PlantTruth {
                header: h,
                applied_torque: [1.0, -1.0],
                ..PlantTruth::default()
            }),
            BusMessage::InnerStatus(InnerStatus {
                header: h,
                v_ref: [k as f64, 0.0],
                ..InnerStatus::default()
            }),
        ]
    }

    /// The rows streamed through the window give the metrics of the whole trace, bit for bit,
    /// and the memory held stays the window's, however long the run.
    #[test]
    fn streamed_rows_give_the_metrics_of_the_whole_trace_in_bounded_memory() {
        let mut cfg = Config::default();
        cfg.scenario.duration_s = Some(20.0);
        let n = cfg.ticks();
        let mut col = Collector::new(&cfg, ClockMode::Lockstep, None).unwrap();
        let schedule = msgs::schedule::Schedule::new(&cfg.rates);
        let traj = Trajectory::of(&cfg);
        let mut rows = Vec::new();
        let mut held = 0;
        for k in 0..n {
            let d = traj.sample(schedule.time_of(k)).p;
            let x = d[0] + 0.01 * (k as f64 * 0.01).sin();
            for m in msgs_of_tick(k, x) {
                col.see(0, &m);
            }
            held = held.max(col.held_len());
            rows.push(TraceRow {
                t: schedule.time_of(k),
                x,
                tau_r: 1.0,
                tau_l: -1.0,
                x_d: d[0],
                y_d: d[1],
                vd_r: k as f64,
                ..TraceRow::default()
            });
        }
        assert_eq!(col.next_row, n, "every complete tick left at once");
        let (m, count, traced) = col.finish();
        traced.unwrap();
        assert_eq!(count, n);
        assert_eq!(format!("{m:?}"), format!("{:?}", Metrics::of(&rows, &cfg)));
        assert!(
            held <= (WINDOW_S * cfg.rates.plant_hz as f64) as usize + 1,
            "held {held}"
        );
    }

    /// A tick whose truth never comes waits at most the window, then leaves without a row;
    /// the ticks after it are not held up beyond that.
    #[test]
    fn an_incomplete_tick_is_given_up_after_the_window() {
        let cfg = Config::default();
        let w = (WINDOW_S * cfg.rates.plant_hz as f64) as u64;
        let mut col = Collector::new(&cfg, ClockMode::Lockstep, None).unwrap();
        for k in 0..w + 10 {
            for (i, m) in msgs_of_tick(k, 0.0).iter().enumerate() {
                if !(k == 5 && i == 1) {
                    col.see(0, m);
                }
            }
            if k < 5 {
                assert_eq!(col.next_row, k + 1, "complete ticks leave at once");
            } else if k < w + 5 {
                assert_eq!(col.next_row, 5, "tick 5 still waits at tick {k}");
            }
        }
        assert_eq!(col.next_row, w + 10);
        let (_, count, _) = col.finish();
        assert_eq!(count, w + 9, "one tick without a row");
    }
}
