//! Gaps the loops live through, found from the messages' own timestamps (realtime only).
//!
//! Theory of operation. Each loop publishes once per step: the plant *plant/state*, the velocity
//! loop *inner/torque*, the position loop *outer/velocity_ref*, every message stamped with its
//! CLOCK_MONOTONIC publication instant and the plant tick it answers. A loop has lived through a
//! **gap** when
//!
//! - **period**: the interval between two of its steps exceeds its period by more than
//!   `realtime.gap_event_ms` (it was not scheduled, was stopped, or waited for an input that did
//!   not come), or
//! - **input age**: it stepped on a plant state published more than `realtime.gap_event_ms`
//!   before (it acted on old data).
//!
//! Both are computed from publication instants, not from when the supervisor received the
//! messages, so a supervisor that is itself late does not invent gaps. While a loop is silent
//! for longer than its period plus the threshold, [`GapTracker::silent`] reports it once (when the
//! supervisor first noticed: "detected after"). Every gap becomes a `gap` event in the log with
//! its process, kind, start and duration, and the summary counts them. Pure: the caller passes
//! every instant.

use serde::Serialize;

/// Which rule a gap broke.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapKind {
    /// Too long between two steps of the loop.
    Period,
    /// The loop stepped on a state older than the threshold.
    InputAge,
}

impl GapKind {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            GapKind::Period => "period",
            GapKind::InputAge => "input_age",
        }
    }
}

/// One gap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// `plant` | `inner_loop` | `outer_loop`.
    pub process: &'static str,
    /// The rule.
    pub kind: GapKind,
    /// When it began (the previous step, or the input's publication), CLOCK_MONOTONIC ns.
    pub start_mono_ns: u64,
    /// Its length: the interval between the two steps, or the input's age, ms.
    pub duration_ms: f64,
    /// The plant tick of the step that ended it.
    pub state_seq: u64,
    /// When the supervisor first noticed the loop's silence (period gaps it saw while they
    /// lasted), CLOCK_MONOTONIC ns.
    pub detected_mono_ns: Option<u64>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Track {
    period_ns: u64,
    last_ns: Option<u64>,
    silent_since: Option<u64>,
}

/// The gap rules for the three loops (index 0 plant, 1 inner_loop, 2 outer_loop).
#[derive(Debug, Clone)]
pub struct GapTracker {
    threshold_ns: u64,
    names: [&'static str; 3],
    tracks: [Track; 3],
}

impl GapTracker {
    /// Loops with these names and periods (ns), and the threshold (ns).
    pub fn new(names: [&'static str; 3], periods_ns: [u64; 3], threshold_ns: u64) -> Self {
        let mut tracks = [Track::default(); 3];
        for (t, p) in tracks.iter_mut().zip(periods_ns) {
            t.period_ns = p;
        }
        GapTracker {
            threshold_ns,
            names,
            tracks,
        }
    }

    /// A step of loop `i`, published at `publish_ns`, answering tick `state_seq` whose state was
    /// published at `input_ns` (None for the plant, or when that state is unknown). Returns the
    /// gaps it ends (at most one of each kind).
    pub fn step(
        &mut self,
        i: usize,
        publish_ns: u64,
        state_seq: u64,
        input_ns: Option<u64>,
    ) -> [Option<Gap>; 2] {
        let threshold = self.threshold_ns;
        let process = self.names[i];
        let t = &mut self.tracks[i];
        let gap = |kind, start_mono_ns, length_ns: u64, detected_mono_ns| Gap {
            process,
            kind,
            start_mono_ns,
            duration_ms: length_ns as f64 / 1e6,
            state_seq,
            detected_mono_ns,
        };
        let mut out = [None, None];
        if let Some(last) = t.last_ns {
            let interval = publish_ns.saturating_sub(last);
            if interval > t.period_ns + threshold {
                out[0] = Some(gap(GapKind::Period, last, interval, t.silent_since));
            }
        }
        if let Some(input) = input_ns {
            let age = publish_ns.saturating_sub(input);
            if age > threshold {
                out[1] = Some(gap(GapKind::InputAge, input, age, None));
            }
        }
        // Publication instants of one loop only increase; an older one is ignored.
        if t.last_ns.is_none_or(|l| publish_ns >= l) {
            t.last_ns = Some(publish_ns);
        }
        t.silent_since = None;
        out
    }

    /// Loops that have just become silent for longer than their period plus the threshold at
    /// `now_ns` (each reported once per silence): `(index, now_ns)`.
    pub fn silent(&mut self, now_ns: u64) -> impl Iterator<Item = usize> + '_ {
        let threshold = self.threshold_ns;
        self.tracks
            .iter_mut()
            .enumerate()
            .filter_map(move |(i, t)| {
                let last = t.last_ns?;
                if t.silent_since.is_none() && now_ns.saturating_sub(last) > t.period_ns + threshold
                {
                    t.silent_since = Some(now_ns);
                    Some(i)
                } else {
                    None
                }
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn tracker() -> GapTracker {
        GapTracker::new(
            ["plant", "inner_loop", "outer_loop"],
            [MS, MS, 4 * MS],
            5 * MS,
        )
    }

    #[test]
    fn regular_steps_make_no_gap() {
        let mut g = tracker();
        for k in 0..100u64 {
            let t = k * MS + (k % 3) * 100_000;
            assert_eq!(g.step(0, t, k, None), [None, None]);
            assert_eq!(g.step(1, t + 50_000, k, Some(t)), [None, None]);
        }
        // 4 ms period + 5 ms threshold: 8.9 ms between outer steps is still no gap.
        g.step(2, 0, 0, Some(0));
        assert_eq!(g.step(2, 8_900_000, 8, Some(8_800_000)), [None, None]);
    }

    #[test]
    fn a_stall_is_one_period_gap_with_its_duration_and_detection() {
        let mut g = tracker();
        g.step(0, 10 * MS, 10, None);
        assert_eq!(g.silent(12 * MS).count(), 0);
        assert_eq!(g.silent(17 * MS).collect::<Vec<_>>(), vec![0]);
        assert_eq!(g.silent(50 * MS).count(), 0, "reported once");
        let [p, a] = g.step(0, 110 * MS, 11, None);
        let p = p.expect("period gap");
        assert_eq!(a, None);
        assert_eq!(p.process, "plant");
        assert_eq!(p.kind, GapKind::Period);
        assert_eq!(p.start_mono_ns, 10 * MS);
        assert_eq!(p.duration_ms, 100.0);
        assert_eq!(p.detected_mono_ns, Some(17 * MS));
        assert_eq!(p.state_seq, 11);
        // After it, regular again.
        assert_eq!(g.step(0, 111 * MS, 12, None), [None, None]);
    }

    #[test]
    fn an_old_input_is_an_input_age_gap() {
        let mut g = tracker();
        g.step(1, 9 * MS, 9, Some(9 * MS));
        let [p, a] = g.step(1, 10 * MS, 4, Some(4 * MS));
        assert!(p.is_none());
        let a = a.expect("input-age gap");
        assert_eq!((a.process, a.kind), ("inner_loop", GapKind::InputAge));
        assert_eq!((a.duration_ms, a.start_mono_ns), (6.0, 4 * MS));
    }

    #[test]
    fn out_of_order_publication_instants_do_not_move_the_clock_back() {
        let mut g = tracker();
        g.step(0, 100 * MS, 100, None);
        g.step(0, 90 * MS, 90, None);
        assert_eq!(g.step(0, 101 * MS, 101, None), [None, None]);
    }
}
