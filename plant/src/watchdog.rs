//! The plant's torque watchdog: which torque is applied over a tick, and when the plant is in its
//! safe state. Pure, unit-tested, and the same code in the emulator process (both clocks) and in
//! `supervisor sim`.
//!
//! Theory of operation. Torques arrive tagged with the plant tick they answer (`state_seq`).
//! The watchdog keeps the newest by tag (an older or duplicated one never replaces it: messages
//! may arrive late or reordered). Over tick j the plant applies the newest torque, unless its age
//! `j − state_seq` (simulated time, counted in ticks, so the same at every rate when the limit is
//! given in ms) exceeds `plant.torque_timeout_ms`: then the drive takes over and flags
//! `safe_state`. The supervisor can also latch the safe state ([`TorqueWatchdog::latch_safe`])
//! when it sees a loop die, so the plant does not wait for the timeout; a latched watchdog never
//! releases. No clock, no I/O, no allocation.
//!
//! The safe state's torque ([`brake_torque`]). Zero torque is not safe on this plant: the slip
//! terms of (2) (C η̇ and G η̈, with the yaw rate in C) drive unpowered wheels, and a robot whose
//! loops had spun its wheels up keeps them spinning. Measured with `supervisor faults --emulate
//! --scenario heart` before this rule: a 250 ms stall of the velocity loop that began with the
//! wheels at 80–155 rad/s let the robot coast away at 20 m/s, and the loop resumed 5 m off and
//! diverged. So the drive limits the wheels' speed, as an industrial drive's SLS (safely
//! limited speed, IEC 61800-5-2) does, from its own encoder: per wheel
//! `τ = −k·(φ̇ − sat(φ̇, ±v_s))`, k = `plant.brake_gain`, v_s = `plant.safe_speed_rad_s`, capped
//! at `robot.torque_limit_nm` when set (the motor gives no more). Below v_s the wheels
//! coast at exactly zero torque: a robot that tracks at normal speed keeps going, and the loops
//! resume where the robot is (braking to a stop, v_s = 0, was measured to slow the recovery:
//! `faults --emulate --quick` 4 of 20 with the default law instead of 20 of 20). A latched SAFE
//! (a loop is dead) applies the same rule. Like any torque the brake's is held over the tick
//! (ZOH); it stays stable while k·Δt is below twice the wheels' smallest inertia (about
//! 0.36 kg·m² with the plant's masses: Δt < 36 ms at k = 20).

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
    /// Torque over the tick, N·m (the brake's, [`brake_torque`], in the safe state).
    pub torque: [f64; 2],
    /// Age of the newest torque: this tick minus the tick it answers (tick + 1 when none has
    /// arrived yet), ticks.
    pub age_ticks: u64,
    /// True in the safe state.
    pub safe: bool,
}

/// The safe state's brake (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Brake {
    /// `plant.brake_gain`, N·m·s/rad (0: coast).
    pub gain: f64,
    /// `plant.safe_speed_rad_s`, rad/s.
    pub safe_speed: f64,
    /// `robot.torque_limit_nm`, N·m (infinite when absent).
    pub limit: f64,
}

impl Brake {
    /// A drive that coasts: exactly zero torque in the safe state.
    pub const COAST: Brake = Brake {
        gain: 0.0,
        safe_speed: 0.0,
        limit: f64::INFINITY,
    };

    /// The brake of a configuration.
    pub fn from_config(cfg: &Config) -> Self {
        Brake {
            gain: cfg.plant.brake_gain,
            safe_speed: cfg.plant.safe_speed_rad_s,
            limit: cfg.actuator().max_torque_nm(),
        }
    }
}

/// The safe state's torque for wheel speeds `w` (rad/s): per wheel `−k·(φ̇ − sat(φ̇, ±v_s))`,
/// capped at the limit. Exactly zero (+0.0) for a wheel within the safe speed, and with k = 0.
pub fn brake_torque(b: &Brake, w: [f64; 2]) -> [f64; 2] {
    let vs = b.safe_speed;
    let one = |x: f64| {
        if b.gain == 0.0 || x.abs() <= vs {
            return 0.0;
        }
        (-b.gain * (x - x.clamp(-vs, vs))).clamp(-b.limit, b.limit)
    };
    [one(w[0]), one(w[1])]
}

/// The newest torque, the timeout rule and the safe state's brake.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueWatchdog {
    timeout_ticks: u64,
    newest: Option<TorqueCommand>,
    latched: bool,
    brake: Brake,
}

impl TorqueWatchdog {
    /// A watchdog whose torque expires after `timeout_ticks` plant ticks, and whose safe state
    /// coasts (exactly zero torque).
    pub fn new(timeout_ticks: u64) -> Self {
        Self::with_brake(timeout_ticks, Brake::COAST)
    }

    /// The same with the safe state's brake `brake`.
    pub fn with_brake(timeout_ticks: u64, brake: Brake) -> Self {
        TorqueWatchdog {
            timeout_ticks,
            newest: None,
            latched: false,
            brake,
        }
    }

    /// The watchdog of a configuration ([`Config::torque_timeout_ticks`], [`Brake::from_config`]).
    pub fn from_config(cfg: &Config) -> Self {
        Self::with_brake(cfg.torque_timeout_ticks(), Brake::from_config(cfg))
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

    /// Latches the safe state: the brake's torque from now on, whatever arrives.
    pub fn latch_safe(&mut self) {
        self.latched = true;
    }

    /// True once [`Self::latch_safe`] was called.
    pub fn is_latched(&self) -> bool {
        self.latched
    }

    /// The torque applied over [t_j, t_j+1), with the wheel speeds `w` (rad/s) at t_j (the
    /// brake's input in the safe state).
    pub fn torque_for(&self, j: u64, w: [f64; 2]) -> Applied {
        let (torque, age_ticks) = match self.newest {
            Some(n) => (n.torque, j.saturating_sub(n.state_seq)),
            None => ([0.0; 2], j + 1),
        };
        let safe = self.latched || age_ticks > self.timeout_ticks;
        Applied {
            torque: if safe {
                brake_torque(&self.brake, w)
            } else {
                // The motor gives no more than `robot.torque_limit_nm`, whatever is asked.
                let l = self.brake.limit;
                [torque[0].clamp(-l, l), torque[1].clamp(-l, l)]
            },
            age_ticks,
            safe,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STILL: [f64; 2] = [0.0; 2];

    fn cmd(state_seq: u64, t: f64) -> TorqueCommand {
        TorqueCommand {
            state_seq,
            torque: [t, -t],
        }
    }

    /// The plant applies at most the motors' limit, whatever the velocity loop commands.
    #[test]
    fn the_applied_torque_is_clamped_to_the_motor_limit() {
        let mut cfg = msgs::Config::default();
        cfg.robot.torque_limit_nm = Some(20.0);
        let mut w = TorqueWatchdog::from_config(&cfg);
        assert!(w.offer(TorqueCommand {
            state_seq: 0,
            torque: [35.0, -19.5],
        }));
        assert_eq!(w.torque_for(0, STILL).torque, [20.0, -19.5]);
        assert!(w.offer(TorqueCommand {
            state_seq: 1,
            torque: [-1e9, 1e9],
        }));
        assert_eq!(w.torque_for(1, STILL).torque, [-20.0, 20.0]);
        let mut free = TorqueWatchdog::from_config(&msgs::Config::default());
        assert!(free.offer(TorqueCommand {
            state_seq: 0,
            torque: [1e9, -1e9],
        }));
        assert_eq!(free.torque_for(0, STILL).torque, [1e9, -1e9]);
    }

    #[test]
    fn applies_the_newest_torque_until_it_is_older_than_the_timeout() {
        let mut w = TorqueWatchdog::new(20);
        let a = w.torque_for(0, STILL);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([0.0; 2], 1, false));
        assert!(w.offer(cmd(0, 3.0)));
        assert!(w.answered(0) && !w.answered(1));
        let a = w.torque_for(0, STILL);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([3.0, -3.0], 0, false));
        let a = w.torque_for(20, STILL);
        assert_eq!(
            (a.torque, a.safe),
            ([3.0, -3.0], false),
            "20 ticks old: still applied"
        );
        let a = w.torque_for(21, STILL);
        assert_eq!((a.torque, a.age_ticks, a.safe), ([0.0; 2], 21, true));
        // A fresh torque ends the safe state.
        w.offer(cmd(21, 1.0));
        assert_eq!(w.torque_for(21, STILL).torque, [1.0, -1.0]);
        assert!(!w.torque_for(22, STILL).safe);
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
        assert_eq!(w.torque_for(6, STILL).torque, [6.0, -6.0]);
        assert!(w.offer(cmd(9, 9.0)), "missing ticks in between are fine");
        assert_eq!(w.torque_for(9, STILL).age_ticks, 0);
    }

    #[test]
    fn without_any_torque_the_plant_goes_safe_after_the_timeout() {
        let w = TorqueWatchdog::new(2);
        assert!(!w.torque_for(1, STILL).safe);
        assert!(w.torque_for(2, STILL).safe, "age 3 > 2");
    }

    #[test]
    fn a_latched_safe_state_never_releases() {
        let mut w = TorqueWatchdog::with_brake(20, brake());
        w.offer(cmd(10, 2.0));
        assert!(!w.is_latched());
        w.latch_safe();
        assert!(w.is_latched());
        w.offer(cmd(11, 2.0));
        let a = w.torque_for(11, STILL);
        assert_eq!((a.torque, a.safe, a.age_ticks), ([0.0; 2], true, 0));
        assert_eq!(
            w.torque_for(11, [40.0, 1.0]).torque,
            [-200.0, 0.0],
            "the brake's rule"
        );
    }

    fn brake() -> Brake {
        Brake {
            gain: 20.0,
            safe_speed: 30.0,
            limit: f64::INFINITY,
        }
    }

    /// The brake by itself: zero within the safe speed, −k times the excess beyond it, against
    /// the wheel's motion, capped at the limit; k = 0 coasts.
    #[test]
    fn the_brake_takes_the_excess_over_the_safe_speed() {
        let b = brake();
        assert_eq!(brake_torque(&b, [29.0, -30.0]), [0.0, 0.0]);
        assert_eq!(brake_torque(&b, [40.0, -35.0]), [-200.0, 100.0]);
        let capped = Brake { limit: 20.0, ..b };
        assert_eq!(brake_torque(&capped, [40.0, -100.0]), [-20.0, 20.0]);
        assert_eq!(brake_torque(&Brake::COAST, [150.0, -150.0]), [0.0, 0.0]);
        // Zero is +0.0, bit for bit (the logs and the campaign's judge compare bits): at the
        // safe speed itself, and coasting.
        let bits = |t: [f64; 2]| t.map(f64::to_bits);
        assert_eq!(bits(brake_torque(&b, [30.0, -30.0])), [0, 0]);
        assert_eq!(bits(brake_torque(&Brake::COAST, [5.0, -5.0])), [0, 0]);
        let c = Config::default();
        assert_eq!(Brake::from_config(&c), b);
        let mut limited = c;
        limited.robot.torque_limit_nm = Some(20.0);
        assert_eq!(Brake::from_config(&limited).limit, 20.0);
    }

    /// The watchdog applies the brake exactly while it is safe, from the wheel speeds it is
    /// given.
    #[test]
    fn the_safe_state_applies_the_brake_of_the_wheel_speeds() {
        let mut w = TorqueWatchdog::with_brake(2, brake());
        w.offer(cmd(0, 3.0));
        let fast = [50.0, -10.0];
        let a = w.torque_for(2, fast);
        assert_eq!((a.torque, a.safe), ([3.0, -3.0], false));
        let a = w.torque_for(3, fast);
        assert_eq!((a.torque, a.safe), ([-400.0, 0.0], true));
        assert_eq!(w.torque_for(3, STILL).torque, [0.0, 0.0]);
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
            let first_safe = (100..110).find(|&j| w.torque_for(j, STILL).safe).unwrap();
            assert!(first_safe - 100 <= 3, "safe at tick {first_safe}");
        }
    }
}
