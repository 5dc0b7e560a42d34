//! The tick schedule, and the interval each law steps with (SPEC §4 "Time").
//!
//! Theory of operation. Everything is counted in plant ticks k (`t_k = k / plant_hz`). In
//! lockstep and in `supervisor sim` the outer loop steps on ticks with `k % outer_every == 0`,
//! the inner loop on `k % inner_every == 0`, and the inner loop uses the reference of the last
//! outer tick at or before k ([`Schedule::reference_tick`]). In realtime a loop may be woken
//! late, or the plant may fall behind and catch up, so the sample a loop uses may be 0, 1 or many
//! ticks newer than the previous one: [`StepTracker`] says whether a sample is new and how many
//! ticks have passed since the last one the loop stepped on, and [`Schedule::dt`] turns that into
//! the Δt the law steps with. The same code serves `sim`, the lockstep shells and the realtime
//! shells, so that `sim` and lockstep stay bit-identical: Δt is always `ticks / plant_hz`.
//! Pure: no clock, no I/O, no allocation.

use serde::{Deserialize, Serialize};

/// `[rates]`: loop rates in Hz. The plant rate is the tick of the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Rates {
    /// `rates.plant_hz`: plant tick rate (integration and state publication), Hz.
    pub plant_hz: u32,
    /// `rates.inner_hz`: velocity-loop rate, Hz; must divide `plant_hz`.
    pub inner_hz: u32,
    /// `rates.outer_hz`: position-loop rate, Hz; must divide `plant_hz` and be ≤ `inner_hz`.
    pub outer_hz: u32,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            plant_hz: 1000,
            inner_hz: 1000,
            outer_hz: 250,
        }
    }
}

impl Rates {
    /// Plant tick, s.
    pub fn plant_dt(&self) -> f64 {
        1.0 / self.plant_hz as f64
    }
    /// Inner-loop period, s.
    pub fn inner_dt(&self) -> f64 {
        1.0 / self.inner_hz as f64
    }
    /// Outer-loop period, s.
    pub fn outer_dt(&self) -> f64 {
        1.0 / self.outer_hz as f64
    }
    /// The wall-clock period of the plant's tick, ns (the realtime shell's timer).
    /// [`Rates::period_ns`]'s rounding.
    pub fn plant_period_ns(&self) -> u64 {
        Rates::period_ns(self.plant_hz)
    }
    /// The wall-clock period of the velocity loop, ns. [`Rates::period_ns`]'s rounding.
    pub fn inner_period_ns(&self) -> u64 {
        Rates::period_ns(self.inner_hz)
    }
    /// The wall-clock period of the position loop, ns (the realtime shell's timer).
    /// [`Rates::period_ns`]'s rounding.
    pub fn outer_period_ns(&self) -> u64 {
        Rates::period_ns(self.outer_hz)
    }
    /// The period of a loop at `hz`, ns: `1e9 / hz` in f64 (correctly rounded), then rounded
    /// to the nearest nanosecond, halves away from zero (`f64::round`); exact when `hz`
    /// divides 10⁹. The one rounding of a period: the timers, the default deadline budgets
    /// ([`crate::config::Config::budgets_ns`]) and the reports all use it (not the floor of
    /// the integer division, which differs by 1 ns where the fraction is ≥ ½: 7 Hz gives
    /// 142 857 143, not 142 857 142).
    pub fn period_ns(hz: u32) -> u64 {
        (1e9 / hz as f64).round() as u64
    }
    /// The inner loop runs on plant ticks k with `k % inner_every() == 0`.
    pub fn inner_every(&self) -> u64 {
        (self.plant_hz / self.inner_hz) as u64
    }
    /// The outer loop runs on plant ticks k with `k % outer_every() == 0`.
    pub fn outer_every(&self) -> u64 {
        (self.plant_hz / self.outer_hz) as u64
    }
}

/// One of the three loops of a run (the plant counts as one: it ticks on its own period).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loop {
    /// The plant emulator, at `plant_hz`.
    Plant,
    /// The velocity loop, at `inner_hz`.
    Inner,
    /// The position loop, at `outer_hz`.
    Outer,
}

impl Loop {
    /// Its index in per-loop arrays (`[plant, inner, outer]`, e.g. `Config::budgets_ns`).
    pub fn index(self) -> usize {
        self as usize
    }
}

impl Rates {
    /// The rate of loop `l`, Hz.
    pub fn hz(&self, l: Loop) -> u32 {
        match l {
            Loop::Plant => self.plant_hz,
            Loop::Inner => self.inner_hz,
            Loop::Outer => self.outer_hz,
        }
    }

    /// The wall-clock period of loop `l`, ns ([`Rates::period_ns`]'s rounding).
    pub fn period_ns_of(&self, l: Loop) -> u64 {
        Rates::period_ns(self.hz(l))
    }
}

/// Which plant ticks are inner or outer ticks, and how long a number of ticks lasts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    plant_hz: u32,
    inner_every: u64,
    outer_every: u64,
}

impl Schedule {
    /// The schedule of validated rates (`inner_hz` and `outer_hz` divide `plant_hz`).
    pub fn new(rates: &Rates) -> Self {
        Schedule {
            plant_hz: rates.plant_hz.max(1),
            inner_every: rates.inner_every().max(1),
            outer_every: rates.outer_every().max(1),
        }
    }

    /// Plant ticks per second.
    pub fn plant_hz(&self) -> u32 {
        self.plant_hz
    }

    /// Plant ticks per inner period.
    pub fn inner_every(&self) -> u64 {
        self.inner_every
    }

    /// Plant ticks per outer period.
    pub fn outer_every(&self) -> u64 {
        self.outer_every
    }

    /// True on the plant ticks where the inner loop steps (lockstep, sim).
    pub fn is_inner_tick(&self, k: u64) -> bool {
        k.is_multiple_of(self.inner_every)
    }

    /// True on the plant ticks where the outer loop steps (lockstep, sim).
    pub fn is_outer_tick(&self, k: u64) -> bool {
        k.is_multiple_of(self.outer_every)
    }

    /// The outer tick whose reference is in force at tick k: the last one at or before k.
    pub fn reference_tick(&self, k: u64) -> u64 {
        k - k % self.outer_every
    }

    /// Index of the inner period that tick k falls in.
    pub fn inner_period_of(&self, k: u64) -> u64 {
        k / self.inner_every
    }

    /// Duration of `ticks` plant ticks, s: `ticks / plant_hz`, rounded once (so every process
    /// computes the same bits).
    pub fn dt(&self, ticks: u64) -> f64 {
        ticks as f64 / self.plant_hz as f64
    }

    /// The Δt a law steps with on a sample that arrived as `arrival`: the ticks elapsed since
    /// the previous step, or `period_ticks` (the loop's nominal period, which the observer
    /// ignores) on a first step or right after a restart. Shared by the gates and `replay
    /// resim`, so that a replayed step uses the same bits.
    pub fn step_dt(&self, arrival: Arrival, restart: bool, period_ticks: u64) -> f64 {
        match arrival {
            Arrival::After { ticks } if !restart => self.dt(ticks),
            _ => self.dt(period_ticks),
        }
    }

    /// The simulated time of tick k, s.
    pub fn time_of(&self, k: u64) -> f64 {
        k as f64 / self.plant_hz as f64
    }

    /// The number of whole plant ticks in `ms` milliseconds (at least 1).
    pub fn ms_to_ticks(&self, ms: u32) -> u64 {
        (ms as u64 * self.plant_hz as u64 / 1000).max(1)
    }

    /// Simulated duration of `ticks` plant ticks, ms.
    pub fn ticks_to_ms(&self, ticks: u64) -> f64 {
        ticks as f64 * 1000.0 / self.plant_hz as f64
    }
}

/// How a sample's tick relates to the last one a loop stepped on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrival {
    /// The loop has not stepped yet (or restarted): no interval is known.
    First,
    /// A newer sample, `ticks` plant ticks after the last one used (≥ 1).
    After {
        /// Plant ticks since the last sample used.
        ticks: u64,
    },
    /// The same tick again, or an older one (duplicated or reordered): never step on it.
    Old,
}

/// Remembers the last tick a loop stepped on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepTracker {
    last: Option<u64>,
}

impl StepTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        StepTracker { last: None }
    }

    /// The last tick stepped on.
    pub fn last(&self) -> Option<u64> {
        self.last
    }

    /// How tick `k` relates to the last one stepped on.
    pub fn arrival(&self, k: u64) -> Arrival {
        match self.last {
            None => Arrival::First,
            Some(l) if k > l => Arrival::After { ticks: k - l },
            Some(_) => Arrival::Old,
        }
    }

    /// Records that the loop stepped on tick k.
    pub fn stepped(&mut self, k: u64) {
        self.last = Some(k);
    }

    /// Forgets the last tick (after a controller restart the next sample is a first one).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sched(plant: u32, inner: u32, outer: u32) -> Schedule {
        Schedule::new(&Rates {
            plant_hz: plant,
            inner_hz: inner,
            outer_hz: outer,
        })
    }

    #[test]
    fn ticks_of_each_loop_and_the_reference_in_force() {
        let s = sched(1000, 500, 250);
        assert_eq!((s.inner_every(), s.outer_every()), (2, 4));
        assert_eq!(s.plant_hz(), 1000);
        let inner: Vec<u64> = (0..9).filter(|&k| s.is_inner_tick(k)).collect();
        let outer: Vec<u64> = (0..9).filter(|&k| s.is_outer_tick(k)).collect();
        assert_eq!(inner, [0, 2, 4, 6, 8]);
        assert_eq!(outer, [0, 4, 8]);
        let refs: Vec<u64> = (0..9).map(|k| s.reference_tick(k)).collect();
        assert_eq!(refs, [0, 0, 0, 0, 4, 4, 4, 4, 8]);
        assert_eq!(s.inner_period_of(5), 2);
    }

    /// The wall-clock periods: rounded to the nearest ns, bit for bit the expression the
    /// realtime shells used, at every rate `validate` accepts.
    #[test]
    fn periods_in_ns_are_rounded_to_the_nearest() {
        let r = Rates {
            plant_hz: 1000,
            inner_hz: 500,
            outer_hz: 250,
        };
        assert_eq!(
            (
                r.plant_period_ns(),
                r.inner_period_ns(),
                r.outer_period_ns()
            ),
            (1_000_000, 2_000_000, 4_000_000)
        );
        assert_eq!(
            [Loop::Plant, Loop::Inner, Loop::Outer].map(|l| (
                r.hz(l),
                r.period_ns_of(l),
                l.index()
            )),
            [
                (1000, 1_000_000, 0),
                (500, 2_000_000, 1),
                (250, 4_000_000, 2)
            ]
        );
        assert_eq!(Rates::period_ns(3), 333_333_333);
        assert_eq!(Rates::period_ns(7), 142_857_143, "rounded, not truncated");
        assert_eq!(Rates::period_ns(100_000), 10_000);
        for hz in 1..=100_000u32 {
            assert_eq!(Rates::period_ns(hz), (1e9 / hz as f64).round() as u64);
            let ns = Rates::period_ns(hz) as f64;
            assert!((ns - 1e9 / hz as f64).abs() <= 0.5, "{hz} Hz");
        }
    }

    #[test]
    fn durations_come_from_tick_counts() {
        let s = sched(1000, 1000, 250);
        assert_eq!(s.dt(4), 4.0 / 1000.0);
        assert_eq!(s.dt(4).to_bits(), (4.0f64 / 1000.0).to_bits());
        assert_eq!(s.time_of(1500), 1.5);
        assert_eq!(s.ms_to_ticks(20), 20);
        assert_eq!(sched(10_000, 10_000, 1000).ms_to_ticks(20), 200);
        assert_eq!(sched(100, 100, 50).ms_to_ticks(5), 1, "at least one tick");
        assert_eq!(sched(2000, 2000, 250).ticks_to_ms(3), 1.5);
    }

    #[test]
    fn step_dt_is_the_elapsed_interval_except_after_a_restart() {
        let s = sched(1000, 1000, 250);
        assert_eq!(s.step_dt(Arrival::After { ticks: 9 }, false, 4), 0.009);
        assert_eq!(s.step_dt(Arrival::After { ticks: 9 }, true, 4), 0.004);
        assert_eq!(s.step_dt(Arrival::First, false, 4), 0.004);
    }

    #[test]
    fn tracker_classifies_late_missing_duplicated_and_reordered_ticks() {
        let mut t = StepTracker::new();
        assert_eq!(t.arrival(7), Arrival::First);
        t.stepped(7);
        assert_eq!(t.arrival(8), Arrival::After { ticks: 1 }, "next tick");
        assert_eq!(
            t.arrival(27),
            Arrival::After { ticks: 20 },
            "late: 19 missing"
        );
        assert_eq!(t.arrival(7), Arrival::Old, "duplicated");
        assert_eq!(t.arrival(3), Arrival::Old, "reordered");
        t.stepped(27);
        assert_eq!(t.last(), Some(27));
        t.reset();
        assert_eq!(t.arrival(28), Arrival::First);
    }
}
