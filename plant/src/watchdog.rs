//! The plant's torque watchdog: which torque is applied over a tick, and when the plant is in its
//! zero-torque safe state. Pure, unit-tested, and the same code in the emulator process (both
//! clocks) and in `supervisor sim`.
//!
//! Theory of operation. Torques arrive tagged with the plant tick they answer (`state_seq`).
//! The watchdog keeps the newest by tag (an older or duplicated one never replaces it: messages
//! may arrive late or reordered). Over tick j the plant applies the newest torque, unless its age
//! `j − state_seq` (simulated time, counted in ticks, so the same at every rate when the limit is
//! given in ms) exceeds `plant.torque_timeout_ms`: then it applies exactly zero and flags
//! `safe_state` (ros2_control's diff_drive_controller does the same after a command timeout).
//! The supervisor can also latch the safe state ([`TorqueWatchdog::latch_safe`]) when it sees a
//! loop die, so the plant does not wait for the timeout; a latched watchdog never releases.
//! No clock, no I/O, no allocation.

use msgs::config::Config;

/// A torque command as the watchdog needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueCommand {
    /// The plant tick it answers.
    pub state_seq: u64,
    /// (τR, τL), N·m.
    pub torque: [f64; 2],
}

/// What the plant applies over one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// Torque over the tick, N·m (exactly zero in the safe state).
    pub torque: [f64; 2],
    /// Age of the newest torque: this tick minus the tick it answers (tick + 1 when none has
    /// arrived yet), ticks.
    pub age_ticks: u64,
    /// True in the zero-torque safe state.
    pub safe: bool,
}

/// The newest torque and the timeout rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueWatchdog {
    timeout_ticks: u64,
    newest: Option<TorqueCommand>,
    latched: bool,
}

impl TorqueWatchdog {
    /// A watchdog whose torque expires after `timeout_ticks` plant ticks.
    pub fn new(timeout_ticks: u64) -> Self {
        TorqueWatchdog {
            timeout_ticks,
            newest: None,
            latched: false,
        }
    }

    /// The watchdog of a configuration ([`Config::torque_timeout_ticks`]).
    pub fn from_config(cfg: &Config) -> Self {
        Self::new(cfg.torque_timeout_ticks())
    }

    /// The timeout, plant ticks.
    pub fn timeout_ticks(&self) -> u64 {
        self.timeout_ticks
    }

    /// Offers a received torque; it becomes the newest unless an older tick is tagged on it.
    /// Returns true when it did.
    pub fn offer(&mut self, c: TorqueCommand) -> bool {
        if self.newest.is_none_or(|n| c.state_seq >= n.state_seq) {
            self.newest = Some(c);
            true
        } else {
            false
        }
    }

    /// The newest torque.
    pub fn newest(&self) -> Option<TorqueCommand> {
        self.newest
    }

    /// True when the newest torque answers tick k or a later one.
    pub fn answered(&self, k: u64) -> bool {
        self.newest.is_some_and(|n| n.state_seq >= k)
    }

    /// Latches the safe state: zero torque from now on, whatever arrives.
    pub fn latch_safe(&mut self) {
        self.latched = true;
    }

    /// True once [`Self::latch_safe`] was called.
    pub fn is_latched(&self) -> bool {
        self.latched
    }

    /// The torque applied over [t_j, t_j+1).
    pub fn torque_for(&self, j: u64) -> Applied {
        let (torque, age_ticks) = match self.newest {
            Some(n) => (n.torque, j.saturating_sub(n.state_seq)),
            None => ([0.0; 2], j + 1),
        };
        let safe = self.latched || age_ticks > self.timeout_ticks;
        Applied {
            torque: if safe { [0.0; 2] } else { torque },
            age_ticks,
            safe,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(state_seq: u64, t: f64) -> TorqueCommand {
        TorqueCommand {
            state_seq,
            torque: [t, -t],
        }
    }

    #[test]
    fn applies_the_newest_torque_until_it_is_older_than_the_timeout() {
        let mut w = TorqueWatchdog::new(20);
        let a = w.torque_for(0);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([0.0; 2], 1, false));
        assert!(w.offer(cmd(0, 3.0)));
        assert!(w.answered(0) && !w.answered(1));
        let a = w.torque_for(0);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([3.0, -3.0], 0, false));
        let a = w.torque_for(20);
        assert_eq!(
            (a.torque, a.safe),
            ([3.0, -3.0], false),
            "20 ticks old: still applied"
        );
        let a = w.torque_for(21);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([0.0; 2], 21, true));
        // A fresh torque ends the safe state.
        w.offer(cmd(21, 1.0));
        assert_eq!(w.torque_for(21).torque, [1.0, -1.0]);
        assert!(!w.torque_for(22).safe);
    }

    #[test]
    fn late_duplicated_and_reordered_torques_never_replace_a_newer_one() {
        let mut w = TorqueWatchdog::new(20);
        assert!(w.offer(cmd(5, 5.0)));
        assert!(!w.offer(cmd(3, 3.0)), "reordered");
        assert_eq!(w.newest().unwrap().state_seq, 5);
        assert!(
            w.offer(cmd(5, 6.0)),
            "a repeated tick replaces (same answer, newer message)"
        );
        assert_eq!(w.torque_for(6).torque, [6.0, -6.0]);
        assert!(w.offer(cmd(9, 9.0)), "missing ticks in between are fine");
        assert_eq!(w.torque_for(9).age_ticks, 0);
    }

    #[test]
    fn without_any_torque_the_plant_goes_safe_after_the_timeout() {
        let w = TorqueWatchdog::new(2);
        assert!(!w.torque_for(1).safe);
        assert!(w.torque_for(2).safe, "age 3 > 2");
    }

    #[test]
    fn a_latched_safe_state_never_releases() {
        let mut w = TorqueWatchdog::new(20);
        w.offer(cmd(10, 2.0));
        assert!(!w.is_latched());
        w.latch_safe();
        assert!(w.is_latched());
        w.offer(cmd(11, 2.0));
        let a = w.torque_for(11);
        assert_eq!((a.torque, a.safe, a.age_ticks), ([0.0; 2], true, 0));
    }

    #[test]
    fn the_timeout_is_milliseconds() {
        let mut c = Config::default();
        assert_eq!(TorqueWatchdog::from_config(&c).timeout_ticks(), 2);
        c.plant.torque_timeout_ms = Some(20);
        assert_eq!(TorqueWatchdog::from_config(&c).timeout_ticks(), 20);
        c.rates.plant_hz = 10_000;
        c.rates.inner_hz = 10_000;
        c.rates.outer_hz = 1000;
        assert_eq!(TorqueWatchdog::from_config(&c).timeout_ticks(), 200);
    }

    /// A velocity loop killed at any point of tick k0 leaves the plant on its last torque for
    /// at most 2 more ticks with the default timeout (2 ms at 1 kHz): safe within 3 ticks.
    #[test]
    fn a_dead_velocity_loop_makes_the_plant_safe_within_three_ticks() {
        let w0 = TorqueWatchdog::from_config(&Config::default());
        for answered in [0u64, 1] {
            // Killed after answering k0 = 100 (answered = 0), or before (newest answers 99).
            let mut w = w0;
            w.offer(cmd(100 - answered, 1.0));
            let first_safe = (100..110).find(|&j| w.torque_for(j).safe).unwrap();
            assert!(first_safe - 100 <= 3, "safe at tick {first_safe}");
        }
    }
}
