//! Where `replay play` is in the log, as a pure function of the wall clock: the pacing, the
//! pause, the speed and the seeks the Foxglove app asks for (`--live`).
//!
//! Theory of operation. While playing, log time advances at `speed` × wall time from an
//! anchor (log time `anchor_log` at wall time `anchor_wall`): `now(w) = anchor_log + (w −
//! anchor_wall)·speed`, capped at the end of the window. A message with log time t is due when
//! `now ≥ t`, and the player sleeps `(t − now)/speed` until then. Every change (pause, play,
//! new speed, seek) re-anchors at the current position, so nothing jumps but a seek. A seek is
//! clamped to the window and left for the player to apply ([`Playhead::take_seek`]: it moves
//! its index to the first message at or after the new position). Time is an argument (ns on any
//! monotonic clock); nothing here reads a clock.
//!
//! Without `--live` no request ever arrives, and the schedule is the one `play` always had:
//! message i at `(t_i − t_0)/rate` after the start.

/// Playing, paused or at the end of the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Log time advances with the wall clock.
    Playing,
    /// Log time stands still.
    Paused,
    /// Every message of the window was sent (and the player does not loop).
    Ended,
}

/// A request of the app: play or pause, at a speed, optionally after a seek.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Request {
    /// Play (true) or pause (false).
    pub play: bool,
    /// Speed factor; ignored unless finite and > 0.
    pub speed: f64,
    /// Seek to this log time first, ns.
    pub seek_ns: Option<u64>,
}

/// The slowest and fastest speeds accepted.
pub const SPEED_RANGE: (f64, f64) = (0.01, 100.0);

/// The position of the player in the window `[first_ns, last_ns]` of log time.
#[derive(Debug, Clone, PartialEq)]
pub struct Playhead {
    first_ns: u64,
    last_ns: u64,
    speed: f64,
    status: Status,
    anchor_log: u64,
    anchor_wall: u64,
    seek: Option<u64>,
}

impl Playhead {
    /// Playing from `first_ns` at `speed`, starting at wall time `wall_ns`.
    pub fn new(first_ns: u64, last_ns: u64, speed: f64, wall_ns: u64) -> Playhead {
        Playhead {
            first_ns,
            last_ns: last_ns.max(first_ns),
            speed: clamp_speed(speed).unwrap_or(1.0),
            status: Status::Playing,
            anchor_log: first_ns,
            anchor_wall: wall_ns,
            seek: None,
        }
    }

    /// The status.
    pub fn status(&self) -> Status {
        self.status
    }

    /// The speed factor.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// The log time at wall time `wall_ns`, ns (within the window).
    pub fn now(&self, wall_ns: u64) -> u64 {
        match self.status {
            Status::Playing => {
                let dt = wall_ns.saturating_sub(self.anchor_wall) as f64 * self.speed;
                self.anchor_log
                    .saturating_add(dt as u64)
                    .clamp(self.first_ns, self.last_ns)
            }
            Status::Paused | Status::Ended => self.anchor_log,
        }
    }

    /// How long to wait (wall ns) until the message at `log_ns` is due: 0 when it is, `None`
    /// while paused or ended.
    pub fn wait_ns(&self, log_ns: u64, wall_ns: u64) -> Option<u64> {
        if self.status != Status::Playing {
            return None;
        }
        let now = self.now(wall_ns);
        Some((log_ns.saturating_sub(now) as f64 / self.speed).ceil() as u64)
    }

    fn anchor(&mut self, log_ns: u64, wall_ns: u64) {
        self.anchor_log = log_ns.clamp(self.first_ns, self.last_ns);
        self.anchor_wall = wall_ns;
    }

    /// Applies a request of the app at wall time `wall_ns`; returns whether it seeked.
    pub fn request(&mut self, r: Request, wall_ns: u64) -> bool {
        let here = self.now(wall_ns);
        self.anchor(here, wall_ns);
        if let Some(s) = clamp_speed(r.speed) {
            self.speed = s;
        }
        let mut seeked = false;
        if let Some(t) = r.seek_ns {
            self.anchor(t, wall_ns);
            self.seek = Some(self.anchor_log);
            seeked = true;
        } else if r.play && self.status == Status::Ended {
            // Play at the end starts over.
            self.anchor(self.first_ns, wall_ns);
            self.seek = Some(self.first_ns);
            seeked = true;
        }
        self.status = if r.play {
            Status::Playing
        } else {
            Status::Paused
        };
        seeked
    }

    /// The seek the player has yet to apply (log time, ns), once.
    pub fn take_seek(&mut self) -> Option<u64> {
        self.seek.take()
    }

    /// The player ran out of messages: ended, positioned at the end of the window.
    pub fn end(&mut self, wall_ns: u64) {
        self.anchor(self.last_ns, wall_ns);
        self.status = Status::Ended;
    }

    /// `--loop`: start over from the beginning, playing.
    pub fn restart(&mut self, wall_ns: u64) {
        self.anchor(self.first_ns, wall_ns);
        self.seek = Some(self.first_ns);
        self.status = Status::Playing;
    }
}

fn clamp_speed(s: f64) -> Option<f64> {
    (s.is_finite() && s > 0.0).then(|| s.clamp(SPEED_RANGE.0, SPEED_RANGE.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn plays_at_the_rate_from_the_first_message() {
        let p = Playhead::new(10 * S, 20 * S, 2.0, 1000);
        assert_eq!(p.now(1000), 10 * S);
        assert_eq!(p.now(1000 + S), 12 * S);
        // A message 4 s into the log is due 2 s after the start at rate 2.
        assert_eq!(p.wait_ns(14 * S, 1000), Some(2 * S));
        assert_eq!(p.wait_ns(14 * S, 1000 + 2 * S), Some(0));
        assert_eq!(p.wait_ns(11 * S, 1000 + 2 * S), Some(0));
        // Never beyond the window.
        assert_eq!(p.now(1000 + 100 * S), 20 * S);
    }

    #[test]
    fn pause_stops_time_and_play_resumes_where_it_stood() {
        let mut p = Playhead::new(0, 100 * S, 1.0, 0);
        let pause = Request {
            play: false,
            speed: 1.0,
            seek_ns: None,
        };
        assert!(!p.request(pause, 3 * S));
        assert_eq!(p.status(), Status::Paused);
        assert_eq!(p.now(50 * S), 3 * S);
        assert_eq!(p.wait_ns(4 * S, 50 * S), None);
        p.request(
            Request {
                play: true,
                speed: 1.0,
                seek_ns: None,
            },
            50 * S,
        );
        assert_eq!(p.now(51 * S), 4 * S);
        assert_eq!(p.take_seek(), None);
    }

    #[test]
    fn seeks_are_clamped_and_handed_to_the_player_once() {
        let mut p = Playhead::new(10 * S, 20 * S, 1.0, 0);
        let seek = |t| Request {
            play: true,
            speed: 1.0,
            seek_ns: Some(t),
        };
        assert!(p.request(seek(15 * S), 2 * S));
        assert_eq!(p.take_seek(), Some(15 * S));
        assert_eq!(p.take_seek(), None);
        assert_eq!(p.now(3 * S), 16 * S);
        p.request(seek(0), 4 * S);
        assert_eq!(p.take_seek(), Some(10 * S));
        p.request(seek(99 * S), 4 * S);
        assert_eq!(p.take_seek(), Some(20 * S));
    }

    #[test]
    fn speed_changes_keep_the_position_and_bad_speeds_are_ignored() {
        let mut p = Playhead::new(0, 100 * S, 1.0, 0);
        let speed = |s| Request {
            play: true,
            speed: s,
            seek_ns: None,
        };
        p.request(speed(4.0), 2 * S);
        assert_eq!(p.now(2 * S), 2 * S);
        assert_eq!(p.now(3 * S), 6 * S);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            p.request(speed(bad), 3 * S);
            assert_eq!(p.speed(), 4.0);
        }
        p.request(speed(1e9), 3 * S);
        assert_eq!(p.speed(), SPEED_RANGE.1);
    }

    #[test]
    fn the_end_waits_and_play_or_loop_starts_over() {
        let mut p = Playhead::new(5 * S, 9 * S, 1.0, 0);
        p.end(4 * S);
        assert_eq!(p.status(), Status::Ended);
        assert_eq!(p.wait_ns(9 * S, 10 * S), None);
        let play = Request {
            play: true,
            speed: 1.0,
            seek_ns: None,
        };
        assert!(p.request(play, 10 * S));
        assert_eq!(p.take_seek(), Some(5 * S));
        assert_eq!(p.status(), Status::Playing);
        p.end(20 * S);
        p.restart(21 * S);
        assert_eq!(p.take_seek(), Some(5 * S));
        assert_eq!(p.now(22 * S), 6 * S);
    }
}
