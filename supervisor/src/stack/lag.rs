//! How far the plant has fallen behind real time: the overrun policy of `supervisor run`
//! (OROCOS's `setMaxOverrun`, applied to the whole stack's clock).
//!
//! Theory of operation. In realtime the plant's tick k is due at `start + k·period`; the
//! plant publishes state k when it starts that tick, so `lag_k = publish(k) − (start +
//! k·period)` is how far behind real time the stack runs (a few µs normally, the length of a
//! stall right after one, shrinking again as the plant catches up). A machine that cannot hold
//! the rate makes it grow without bound. When it first exceeds `realtime.max_lag_ms` the
//! supervisor says so in one line, and the run fails unless `realtime.allow_lag`. Pure: the
//! caller passes every instant.

/// The lag rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagMonitor {
    start_ns: u64,
    period_ns: f64,
    bound_ns: u64,
    worst_ns: u64,
    tripped: bool,
}

/// The moment the bound was first exceeded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overrun {
    /// The tick.
    pub tick: u64,
    /// Its lag, ns.
    pub lag_ns: u64,
}

impl LagMonitor {
    /// Ticks due every `period_ns` from `start_ns`; the bound, ns.
    pub fn new(start_ns: u64, period_ns: f64, bound_ns: u64) -> Self {
        LagMonitor {
            start_ns,
            period_ns,
            bound_ns,
            worst_ns: 0,
            tripped: false,
        }
    }

    /// State k published at `publish_ns`: the overrun, the first time the lag exceeds the bound.
    pub fn state(&mut self, k: u64, publish_ns: u64) -> Option<Overrun> {
        let due = self.start_ns as f64 + k as f64 * self.period_ns;
        let lag_ns = (publish_ns as f64 - due).max(0.0) as u64;
        self.worst_ns = self.worst_ns.max(lag_ns);
        if lag_ns > self.bound_ns && !self.tripped {
            self.tripped = true;
            return Some(Overrun { tick: k, lag_ns });
        }
        None
    }

    /// The largest lag seen, ns.
    pub fn worst_ns(&self) -> u64 {
        self.worst_ns
    }
}

/// The one-line message of an overrun, e.g. `plant cannot hold 10000 Hz on this machine: 1.0 s
/// behind real time at tick 23456 (realtime.max_lag_ms = 1000)`.
pub fn overrun_message(plant_hz: u32, o: &Overrun, bound_ms: u32) -> String {
    // Seconds from 1 s on; below, milliseconds (a 2 ms bound would otherwise read "0.0 s").
    let behind = if o.lag_ns >= 1_000_000_000 {
        format!("{:.1} s", o.lag_ns as f64 / 1e9)
    } else {
        format!("{:.1} ms", o.lag_ns as f64 / 1e6)
    };
    format!(
        "plant cannot hold {plant_hz} Hz on this machine: {behind} behind real time at tick {} \
         (realtime.max_lag_ms = {bound_ms})",
        o.tick
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn on_time_and_a_stall_that_catches_up_do_not_trip() {
        let mut m = LagMonitor::new(1000 * MS, 1e6, 500 * MS);
        for k in 0..100 {
            assert_eq!(m.state(k, 1000 * MS + k * MS + 30_000), None);
        }
        // A 250 ms stall at tick 100, then catch-up.
        assert_eq!(m.state(100, 1350 * MS), None);
        assert_eq!(m.worst_ns(), 250 * MS);
    }

    #[test]
    fn a_rate_the_machine_cannot_hold_trips_once() {
        // Each tick takes 1.5 periods: the lag grows by 0.5 ms a tick.
        let mut m = LagMonitor::new(0, 1e6, 100 * MS);
        let mut trips = Vec::new();
        for k in 0..1000u64 {
            if let Some(o) = m.state(k, k * 3 * MS / 2) {
                trips.push(o);
            }
        }
        assert_eq!(trips.len(), 1);
        assert_eq!(trips[0].tick, 201);
        let msg = overrun_message(10_000, &trips[0], 100);
        assert!(
            msg.starts_with("plant cannot hold 10000 Hz on this machine: 100.5 ms behind"),
            "{msg}"
        );
        let late = Overrun {
            lag_ns: 9_100_000_000,
            ..trips[0]
        };
        assert!(overrun_message(10_000, &late, 1000).contains(": 9.1 s behind real time"));
        assert!(m.worst_ns() > 400 * MS);
    }
}
