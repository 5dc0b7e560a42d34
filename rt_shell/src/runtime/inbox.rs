//! Coalescing: which of the samples that arrived since a loop last ran it still works on.
//! Pure: no clock, no I/O; the queue is allocated once, at start.

use msgs::config::ClockMode;
use std::collections::VecDeque;

/// What a loop keeps of the samples that arrive faster than it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coalesce {
    /// Realtime: only the newest; an older one still waiting is dropped (a late loop steps on
    /// the freshest state, with the Δt of its tick number, never on a backlog).
    Newest,
    /// Lockstep: every one, in order (the tick schedule of `supervisor sim`).
    InOrder,
}

impl Coalesce {
    /// The policy of a clock: realtime coalesces, lockstep takes every sample.
    pub fn of(clock: ClockMode) -> Coalesce {
        match clock {
            ClockMode::Realtime => Coalesce::Newest,
            ClockMode::Lockstep => Coalesce::InOrder,
        }
    }
}

/// The samples a loop has received and not yet used, under a [`Coalesce`] policy, bounded
/// (when full the oldest is dropped: a loop never blocks its publisher).
#[derive(Debug, Clone)]
pub struct Inbox<T> {
    queue: VecDeque<T>,
    capacity: usize,
    policy: Coalesce,
    /// Samples dropped unused (coalesced away, or the inbox was full).
    pub dropped: u64,
}

impl<T: Copy> Inbox<T> {
    /// An empty inbox for at most `capacity` (≥ 1) samples.
    pub fn new(policy: Coalesce, capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Inbox {
            queue: VecDeque::with_capacity(capacity),
            capacity,
            policy,
            dropped: 0,
        }
    }

    /// A sample arrived.
    pub fn push(&mut self, m: T) {
        if self.policy == Coalesce::Newest {
            self.dropped += self.queue.len() as u64;
            self.queue.clear();
        }
        if self.queue.len() == self.capacity {
            self.queue.pop_front();
            self.dropped += 1;
        }
        self.queue.push_back(m);
    }

    /// The oldest sample kept (the next to use).
    pub fn front(&self) -> Option<T> {
        self.queue.front().copied()
    }

    /// Takes the oldest sample kept.
    pub fn pop(&mut self) -> Option<T> {
        self.queue.pop_front()
    }

    /// Samples kept.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// True when nothing is kept.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

/// The newer of a tick number held and one that arrived (ticks only move forward; a late
/// message answering an older tick does not move it back).
pub fn newest_tick(held: Option<u64>, arrived: u64) -> Option<u64> {
    Some(held.map_or(arrived, |h| h.max(arrived)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realtime_keeps_only_the_newest() {
        let mut b = Inbox::new(Coalesce::of(ClockMode::Realtime), 4);
        for k in 0..3 {
            b.push(k);
        }
        assert_eq!((b.len(), b.front(), b.dropped), (1, Some(2), 2));
        assert_eq!(b.pop(), Some(2));
        assert!(b.is_empty());
        assert_eq!(b.pop(), None);
    }

    #[test]
    fn lockstep_keeps_every_sample_in_order_within_the_bound() {
        let mut b = Inbox::new(Coalesce::of(ClockMode::Lockstep), 3);
        for k in 0..3 {
            b.push(k);
        }
        assert_eq!((b.len(), b.front(), b.dropped), (3, Some(0), 0));
        b.push(3);
        assert_eq!(
            (b.len(), b.front(), b.dropped),
            (3, Some(1), 1),
            "full: oldest out"
        );
        assert_eq!(
            [b.pop(), b.pop(), b.pop(), b.pop()],
            [Some(1), Some(2), Some(3), None]
        );
        let mut one = Inbox::new(Coalesce::InOrder, 0);
        one.push(7);
        one.push(8);
        assert_eq!(
            (one.len(), one.front()),
            (1, Some(8)),
            "capacity at least 1"
        );
    }

    #[test]
    fn the_newest_tick_never_moves_back() {
        assert_eq!(newest_tick(None, 5), Some(5));
        assert_eq!(newest_tick(Some(5), 9), Some(9));
        assert_eq!(newest_tick(Some(9), 5), Some(9));
    }
}
