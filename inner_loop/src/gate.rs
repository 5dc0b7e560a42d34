//! When the velocity loop steps, on which reference, and when it restarts: the rules of SPEC §4
//! "Time" and DESIGN "When time goes wrong", as a pure function of tick numbers.
//!
//! Theory of operation. The shell hands every `plant/state` it receives (tick k) to
//! [`InnerGate::next`] with the newest `outer/velocity_ref` it holds; the gate answers:
//!
//! - [`InnerDecision::Skip`]: not a tick this loop steps on, or a tick it has already passed
//!   (a duplicated or reordered state); drop it.
//! - [`InnerDecision::Wait`]: keep the state and wait for a reference. Lockstep: the reference
//!   this tick needs, that of the last outer tick `k − k % outer_every`
//!   ([`Schedule::reference_tick`]), has not arrived; this is what makes lockstep equal
//!   `supervisor sim`. Realtime: no reference has arrived yet (the start of a run), for at most
//!   the plant's torque timeout: from then on the loop steps on v_d = 0 (`stale`), so that it
//!   answers the plant before the timeout, and the position loop, which holds while the
//!   velocity loop is not answering (`outer_loop::gate`), is not waited for in turn (a
//!   deadlock: measured once in two `faults --quick` when the waiting had no bound). Stepping on
//!   v_d = 0 from the first state made the start a race: the first reference came one, two or
//!   no ticks after the first state, and its arrival stepped e_v by the whole reference, which
//!   (20) reads as a disturbance impulse (339 N·m at the oval's start). Waiting gives
//!   lockstep's start whenever the first reference comes within the first tick.
//! - [`InnerDecision::Step`]: step the controller now, with the reference, the Δt elapsed since the
//!   previous step (`ticks / plant_hz`), and two flags:
//!   - `stale` (realtime): the newest reference answers a state older than
//!     `controller.stale_ref_ms`: v_d = 0 is used instead, so the robot is brought to rest
//!     rather than driven by an old command;
//!   - `restart` (realtime): more than the plant's torque timeout (`plant.torque_timeout_ms`,
//!     `Config::torque_timeout_ticks`) passed since the previous step, so the plant sat in its
//!     safe state (the drive's brake, not this loop's torque) and the change of e_v across the
//!     gap says nothing about the disturbance: the shell warm-restarts the controller
//!     (`VelocityController::resume`: the observer keeps d̂_v and starts its differences again
//!     from this sample) before stepping.
//!
//! In realtime the loop steps on the first state of each new inner period (states that arrive
//! together are coalesced by the shell, so a period's exact tick may be skipped). `supervisor
//! sim` calls the same gate in lockstep mode. Pure: no clock, no I/O, no allocation.

use msgs::config::{ClockMode, Config};
use msgs::schedule::{Arrival, Schedule, StepTracker};

/// A velocity reference as the gate needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    /// The plant tick the reference answers.
    pub state_seq: u64,
    /// v_d = (φ̇R, φ̇L), rad/s.
    pub v_ref: [f64; 2],
}

/// One step the loop must take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerStep {
    /// The reference to use, rad/s (zero when `stale`).
    pub v_d: [f64; 2],
    /// The plant tick of the reference the decision is based on (0 when none arrived).
    pub v_ref_state_seq: u64,
    /// The reference was too old (or missing) and v_d = 0 is held.
    pub stale: bool,
    /// Warm-restart the controller (`resume`) before this step.
    pub restart: bool,
    /// Time since the previous step's sample, s (one inner period on a first step, where the
    /// observer ignores it).
    pub dt: f64,
}

/// What to do with a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InnerDecision {
    /// Drop the state.
    Skip,
    /// Keep the state; the reference it needs is still to come (lockstep), or none has come
    /// yet (realtime).
    Wait,
    /// Step now.
    Step(InnerStep),
}

/// The velocity loop's schedule and safety rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerGate {
    schedule: Schedule,
    clock: ClockMode,
    stale_ticks: u64,
    restart_ticks: u64,
    tracker: StepTracker,
}

impl InnerGate {
    /// The rules of a configuration, for a clock.
    pub fn from_config(cfg: &Config, clock: ClockMode) -> Self {
        let schedule = Schedule::new(&cfg.rates);
        InnerGate {
            schedule,
            clock,
            stale_ticks: cfg.stale_ref_ticks(),
            restart_ticks: cfg.torque_timeout_ticks(),
            tracker: StepTracker::new(),
        }
    }

    /// The decision for the state of tick `k`, given the newest reference held. A `Step` is
    /// recorded as taken.
    pub fn next(&mut self, k: u64, newest_ref: Option<RefSample>) -> InnerDecision {
        let arrival = self.tracker.arrival(k);
        if arrival == Arrival::Old {
            return InnerDecision::Skip;
        }
        let s = &self.schedule;
        let due = match self.clock {
            ClockMode::Lockstep => s.is_inner_tick(k),
            ClockMode::Realtime => self
                .tracker
                .last()
                .is_none_or(|l| s.inner_period_of(k) > s.inner_period_of(l)),
        };
        if !due {
            return InnerDecision::Skip;
        }
        let (v_d, v_ref_state_seq, stale) = match self.clock {
            ClockMode::Lockstep => match newest_ref {
                Some(r) if r.state_seq >= s.reference_tick(k) => (r.v_ref, r.state_seq, false),
                _ => return InnerDecision::Wait,
            },
            ClockMode::Realtime => match newest_ref {
                Some(r) if k.saturating_sub(r.state_seq) <= self.stale_ticks => {
                    (r.v_ref, r.state_seq, false)
                }
                Some(r) => ([0.0; 2], r.state_seq, true),
                None if k < self.restart_ticks => return InnerDecision::Wait,
                None => ([0.0; 2], 0, true),
            },
        };
        let restart = self.clock == ClockMode::Realtime
            && matches!(arrival, Arrival::After { ticks } if ticks > self.restart_ticks);
        let dt = s.step_dt(arrival, restart, s.inner_every());
        self.tracker.stepped(k);
        InnerDecision::Step(InnerStep {
            v_d,
            v_ref_state_seq,
            stale,
            restart,
            dt,
        })
    }

    /// The last tick stepped on.
    pub fn last_step(&self) -> Option<u64> {
        self.tracker.last()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::config::Rates;

    fn cfg(plant_hz: u32, inner_hz: u32, outer_hz: u32) -> Config {
        Config {
            rates: Rates {
                plant_hz,
                inner_hz,
                outer_hz,
            },
            ..Config::default()
        }
    }

    fn r(state_seq: u64) -> Option<RefSample> {
        Some(RefSample {
            state_seq,
            v_ref: [1.0 + state_seq as f64, -2.0],
        })
    }

    fn step(d: InnerDecision) -> InnerStep {
        match d {
            InnerDecision::Step(s) => s,
            other => panic!("expected a step, got {other:?}"),
        }
    }

    #[test]
    fn lockstep_steps_on_inner_ticks_with_the_last_outer_reference() {
        let mut g = InnerGate::from_config(&cfg(1000, 500, 250), ClockMode::Lockstep);
        let s0 = step(g.next(0, r(0)));
        assert_eq!((s0.v_d, s0.stale, s0.restart), ([1.0, -2.0], false, false));
        assert_eq!(g.next(1, r(0)), InnerDecision::Skip, "not an inner tick");
        let s2 = step(g.next(2, r(0)));
        assert_eq!(s2.dt, 2.0 / 1000.0);
        assert_eq!(s2.v_ref_state_seq, 0);
        // Tick 4 is an outer tick: the reference of tick 0 is not the one in force.
        assert_eq!(g.next(4, r(0)), InnerDecision::Wait);
        assert_eq!(step(g.next(4, r(4))).v_ref_state_seq, 4);
        assert_eq!(g.next(4, r(4)), InnerDecision::Skip, "duplicated state");
        assert_eq!(g.next(2, r(4)), InnerDecision::Skip, "reordered state");
        assert_eq!(g.last_step(), Some(4));
    }

    #[test]
    fn lockstep_never_goes_stale_or_restarts() {
        let mut g = InnerGate::from_config(&cfg(1000, 1000, 250), ClockMode::Lockstep);
        step(g.next(0, r(0)));
        // Even a long silence is waited for, never replaced by v_d = 0.
        let s = step(g.next(400, r(400)));
        assert!(!s.stale && !s.restart);
        assert_eq!(s.dt, 0.4);
    }

    #[test]
    fn realtime_waits_for_the_first_reference_and_holds_zero_on_a_stale_one() {
        let c = cfg(1000, 1000, 250); // stale after 50 ms = 50 ticks

        // No reference for the torque timeout (2 ticks): it steps on v_d = 0 to answer the plant.
        let mut late = InnerGate::from_config(&c, ClockMode::Realtime);
        assert_eq!(late.next(0, None), InnerDecision::Wait, "no reference yet");
        assert_eq!(late.next(1, None), InnerDecision::Wait, "still none");
        let s = step(late.next(2, None));
        assert!(s.stale);
        assert_eq!(s.v_d, [0.0; 2]);
        let mut g = InnerGate::from_config(&c, ClockMode::Realtime);
        assert_eq!(g.next(0, None), InnerDecision::Wait, "no reference yet");
        let s = step(g.next(1, r(0)));
        assert_eq!(s.dt, 0.001, "the first step");
        assert!(!s.stale);
        assert_eq!(s.v_d, [1.0, -2.0]);
        let s = step(g.next(50, r(0)));
        assert!(!s.stale, "50 ticks old is still fresh");
        let s = step(g.next(51, r(0)));
        assert!(s.stale, "51 ticks old is stale");
        assert_eq!((s.v_d, s.v_ref_state_seq), ([0.0; 2], 0));
        // A reference newer than the state (the outer loop read a newer state) is fresh.
        let s = step(g.next(52, r(60)));
        assert!(!s.stale);
    }

    #[test]
    fn realtime_coalesces_within_a_period_and_steps_late_states() {
        let mut g = InnerGate::from_config(&cfg(1000, 500, 250), ClockMode::Realtime);
        step(g.next(0, r(0)));
        assert_eq!(g.next(1, r(0)), InnerDecision::Skip, "same inner period");
        // Tick 2 was missed (the state of tick 3 is the newest when the loop runs): it steps
        // on 3, with the interval actually elapsed.
        let s = step(g.next(3, r(0)));
        assert_eq!(s.dt, 3.0 / 1000.0);
        let s = step(g.next(4, r(4)));
        assert_eq!(s.dt, 1.0 / 1000.0);
    }

    #[test]
    fn realtime_restarts_after_a_gap_longer_than_the_torque_timeout() {
        // Default torque timeout at 1 kHz: 2 ms = 2 ticks.
        let mut g = InnerGate::from_config(&cfg(1000, 1000, 250), ClockMode::Realtime);
        step(g.next(100, r(100)));
        let s = step(g.next(102, r(100)));
        assert!(!s.restart, "2 ms = the timeout is not a gap");
        assert_eq!(s.dt, 0.002);
        let s = step(g.next(105, r(104)));
        assert!(
            s.restart,
            "3 ms is: the plant was in its safe state meanwhile"
        );
        assert_eq!(s.dt, 0.001, "a first step after a restart");
        let s = step(g.next(106, r(104)));
        assert!(!s.restart);
    }

    #[test]
    fn timeouts_are_milliseconds_at_every_plant_rate() {
        // 10 kHz: the default 2 ms torque timeout is 20 ticks, the 50 ms stale limit 500.
        let mut g = InnerGate::from_config(&cfg(10_000, 10_000, 1000), ClockMode::Realtime);
        step(g.next(0, r(0)));
        assert!(!step(g.next(20, r(0))).restart);
        assert!(step(g.next(41, r(0))).restart);
        assert!(!step(g.next(500, r(0))).stale);
        assert!(step(g.next(501, r(0))).stale);
    }
}
