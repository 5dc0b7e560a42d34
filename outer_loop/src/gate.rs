//! When the position loop steps, holds or restarts: the rules of SPEC §4 "Time" and DESIGN
//! "When time goes wrong", as a pure function of tick numbers.
//!
//! Theory of operation. The shell hands the newest `plant/state` it has (tick k) to
//! [`OuterGate::next`], with the `state_seq` of the newest `inner/torque` it has seen; the gate
//! answers:
//!
//! - [`OuterDecision::Skip`]: not an outer tick (lockstep), or a tick already used (no new state
//!   since the last step, a duplicated or a reordered one).
//! - [`OuterDecision::Hold`] (realtime): cascade anti-windup. The velocity loop is not answering
//!   (its newest torque answers a state older than the plant's torque timeout,
//!   `Config::torque_timeout_ticks`, so the plant is in its safe state): the position
//!   observer would integrate an error the wheels cannot follow, so the loop does not step at
//!   all. Holds are counted by the shell; they change no state of the controller.
//! - [`OuterDecision::Step`]: step with Δt = ticks since the previous step / plant_hz, and
//!   `restart` (realtime) when the velocity loop has just come back after a hold, or when more
//!   than `controller.stale_ref_ms` passed since the previous step (this loop was not
//!   scheduled, so the velocity loop held v_d = 0 meanwhile and the wheels did not follow its
//!   command): the shell warm-restarts the controller first (`PositionController::resume`: the
//!   observer keeps d̂_p, the slip estimate, and starts its differences again from this sample;
//!   a cold restart to d̂ = 0 was measured to kick the robot into the singular region of h and
//!   diverge). A shorter gap needs no restart: the velocity loop kept tracking the last v_d,
//!   which is what the observer's drift assumed.
//!
//! `supervisor sim` calls the same gate in lockstep mode. Pure: no clock, no I/O, no allocation.

use msgs::config::{ClockMode, Config};
use msgs::schedule::{Arrival, Schedule, StepTracker};

/// One step the loop must take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterStep {
    /// Warm-restart the controller (`resume`) before this step.
    pub restart: bool,
    /// Time since the previous step's sample, s (one outer period on a first step, where the
    /// observer ignores it).
    pub dt: f64,
}

/// What to do with the newest state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OuterDecision {
    /// Nothing to do with it.
    Skip,
    /// Anti-windup: the velocity loop is silent; do not step.
    Hold,
    /// Step now.
    Step(OuterStep),
}

/// The position loop's schedule and safety rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterGate {
    schedule: Schedule,
    clock: ClockMode,
    timeout_ticks: u64,
    restart_ticks: u64,
    tracker: StepTracker,
    inner_lost: bool,
}

impl OuterGate {
    /// The rules of a configuration, for a clock.
    pub fn from_config(cfg: &Config, clock: ClockMode) -> Self {
        let schedule = Schedule::new(&cfg.rates);
        OuterGate {
            schedule,
            clock,
            timeout_ticks: cfg.torque_timeout_ticks(),
            restart_ticks: cfg.stale_ref_ticks(),
            tracker: StepTracker::new(),
            inner_lost: false,
        }
    }

    /// The decision for the newest state, tick `k`, with `newest_torque` the `state_seq` of the
    /// newest velocity-loop torque seen (None: none yet). A `Step` is recorded as taken.
    pub fn next(&mut self, k: u64, newest_torque: Option<u64>) -> OuterDecision {
        let arrival = self.tracker.arrival(k);
        if arrival == Arrival::Old {
            return OuterDecision::Skip;
        }
        let s = &self.schedule;
        let restart = match self.clock {
            ClockMode::Lockstep => {
                if !s.is_outer_tick(k) {
                    return OuterDecision::Skip;
                }
                false
            }
            ClockMode::Realtime => {
                // Before the first torque, the velocity loop has the timeout to answer.
                let answering = match newest_torque {
                    Some(n) => k.saturating_sub(n) <= self.timeout_ticks,
                    None => k <= self.timeout_ticks,
                };
                if !answering {
                    self.inner_lost = true;
                    return OuterDecision::Hold;
                }
                let gap = matches!(arrival, Arrival::After { ticks } if ticks > self.restart_ticks);
                let restart = self.inner_lost || gap;
                self.inner_lost = false;
                restart
            }
        };
        let dt = s.step_dt(arrival, restart, s.outer_every());
        self.tracker.stepped(k);
        OuterDecision::Step(OuterStep { restart, dt })
    }

    /// The last tick stepped on.
    pub fn last_step(&self) -> Option<u64> {
        self.tracker.last()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(d: OuterDecision) -> OuterStep {
        match d {
            OuterDecision::Step(s) => s,
            other => panic!("expected a step, got {other:?}"),
        }
    }

    #[test]
    fn lockstep_steps_on_outer_ticks_only() {
        let mut g = OuterGate::from_config(&Config::default(), ClockMode::Lockstep);
        let s = step(g.next(0, None));
        assert!(!s.restart);
        for k in 1..4 {
            assert_eq!(g.next(k, None), OuterDecision::Skip);
        }
        let s = step(g.next(4, None));
        assert_eq!(s.dt, 0.004);
        assert_eq!(g.next(4, Some(4)), OuterDecision::Skip, "duplicated");
        assert_eq!(g.next(0, Some(4)), OuterDecision::Skip, "reordered");
        // Lockstep never holds, even without any torque.
        assert!(matches!(g.next(400, None), OuterDecision::Step(_)));
    }

    #[test]
    fn realtime_steps_on_every_new_state_with_the_elapsed_interval() {
        let mut g = OuterGate::from_config(&Config::default(), ClockMode::Realtime);
        step(g.next(0, None));
        let s = step(g.next(4, Some(3)));
        assert_eq!(s.dt, 0.004);
        // Late: the newest state is 9 ticks after the previous step.
        let s = step(g.next(13, Some(12)));
        assert_eq!(s.dt, 0.009);
        assert!(!s.restart);
        assert_eq!(g.next(13, Some(13)), OuterDecision::Skip, "no new state");
        assert_eq!(g.last_step(), Some(13));
    }

    #[test]
    fn holds_while_the_velocity_loop_is_silent_then_restarts() {
        // Default torque timeout at 1 kHz: 2 ticks.
        let mut g = OuterGate::from_config(&Config::default(), ClockMode::Realtime);
        step(g.next(0, Some(0)));
        step(g.next(4, Some(4)));
        // Newest torque answers tick 6; at tick 8 it is 2 ticks old: still answering.
        assert_eq!(
            g.next(8, Some(6)),
            OuterDecision::Step(OuterStep {
                restart: false,
                dt: 0.004
            })
        );
        assert_eq!(g.next(12, Some(9)), OuterDecision::Hold, "3 ticks old");
        assert_eq!(g.next(16, Some(9)), OuterDecision::Hold);
        assert_eq!(g.last_step(), Some(8), "holds do not count as steps");
        let s = step(g.next(20, Some(20)));
        assert!(s.restart, "back after a hold: restart");
        let s = step(g.next(24, Some(23)));
        assert!(!s.restart);
    }

    #[test]
    fn restarts_after_its_own_gap_longer_than_the_stale_limit() {
        let mut g = OuterGate::from_config(&Config::default(), ClockMode::Realtime);
        assert!(matches!(g.next(2, None), OuterDecision::Step(_)));
        assert_eq!(g.next(3, None), OuterDecision::Hold, "no torque after 2 ms");
        let mut g = OuterGate::from_config(&Config::default(), ClockMode::Realtime);
        step(g.next(0, Some(0)));
        let s = step(g.next(50, Some(50)));
        assert!(
            !s.restart,
            "50 ms: the velocity loop still tracked the last v_d"
        );
        assert_eq!(s.dt, 0.05);
        let s = step(g.next(101, Some(100)));
        assert!(s.restart, "51 ms: it held v_d = 0 meanwhile");
        assert_eq!(s.dt, 0.004);
    }
}
