//! The MCAP recorder: every bus message, the supervisor's events, the resolved configuration,
//! per-loop timing and per-topic sequence gaps, in one file that standard tools open.
//!
//! Theory of operation. The caller (the receive loop of `supervisor run`, or `supervisor sim`)
//! never touches the disk: [`Recorder::message`] puts the message on a bounded crossbeam channel
//! (capacity [`QUEUE_CAPACITY`]) and returns. A writer thread owns the [`mcap::Writer`], encodes
//! each message as protobuf ([`crate::proto`]) and closes the current zstd chunk at least every
//! [`FLUSH_PERIOD`] (500 ms), driven by `recv_timeout`, so after a SIGKILL the file is readable
//! up to at most ~500 ms before the kill. The writer keeps one chunk index per chunk until the
//! summary (about 130 bytes: no message indexes, which only seek inside a chunk), so a 25-hour
//! run holds about 25 MB of them: the period trades durability against that growth. A clean [`Recorder::finish`] writes the `drops` and
//! `timing` metadata, then the summary and index.
//!
//! - Realtime recorder (`lossless = false`): a full queue drops the message and counts it
//!   (`recorder_queue_full` in `drops`); the receive loop never waits.
//! - Lossless recorder (`lossless = true`, for `supervisor sim`): a full queue blocks the
//!   producer, which is only the simulator itself.
//!
//! Losses upstream of the recorder are data too: per topic, a jump in `Header.seq` counts the
//! messages that were never received ([`SeqGaps`]); each gap is written as it happens as a
//! `seq_gap` event (the first [`MAX_GAP_EVENTS`]), and the totals as the `drops` metadata.
//!
//! Time bases ([`TimeBase`]): `sim` logs use `log_time = round(sim_time_s · 1e9)` ns (the epoch
//! is the start of the simulation); `realtime` logs use the receive instant on CLOCK_MONOTONIC
//! shifted to the Unix epoch by an offset measured once when the recorder starts.
//!
//! The parts: [`McapLog`] (`mcap_log.rs`, the synchronous core, with the channels and schemas
//! of `channels.rs`), [`Recorder`] (`writer.rs`, the queue and the writer thread),
//! [`SimRecording`] (`sim_recording.rs`), [`RunRecording`] (`run_recording.rs`) and the default
//! output name (`out_path.rs`).

mod channels;
mod mcap_log;
mod out_path;
mod run_recording;
mod sim_recording;
mod writer;

pub use mcap_log::McapLog;
pub use out_path::{claim_default_out_path, default_out_path};
pub use run_recording::RunRecording;
pub use sim_recording::SimRecording;
pub use writer::Recorder;

use crate::proto;
use crate::scene::SCENE_TOPIC;
use msgs::config::Config;
pub use sim::wall::unix_now_ns;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;
use wire::Header;

/// The writer closes a chunk at least this often (when anything was written), ms.
pub const FLUSH_PERIOD: Duration = Duration::from_millis(500);
/// Messages the queue between the receive loop and the writer thread holds.
pub const QUEUE_CAPACITY: usize = 1 << 16;
/// The derived Foxglove pose topics are written at most at this rate, Hz.
pub const POSE_TOPIC_MAX_HZ: u32 = 100;
/// The scene ([`crate::scene::SCENE_TOPIC`]) is written at most at this rate, Hz.
pub const SCENE_MAX_HZ: u32 = crate::scene::SCENE_MAX_HZ;
/// At most this many `seq_gap` events are written on `/supervisor/events` as gaps happen.
pub const MAX_GAP_EVENTS: u32 = 1000;
/// The channels the recorder derives from the bus (and its events), besides the bus topics.
pub const DERIVED_TOPICS: [&str; 5] = [
    proto::EVENTS_TOPIC,
    proto::TF_TOPIC,
    proto::ROBOT_POSE_TOPIC,
    proto::REFERENCE_POSE_TOPIC,
    SCENE_TOPIC,
];
/// Version of the log layout described in ARCHITECTURE.md "Log format".
pub const FORMAT_VERSION: &str = "1";

/// Name of the metadata record describing the recording.
pub const META_RECORDING: &str = "recording";
/// Name of the metadata record of per-topic losses (written at the end).
pub const META_DROPS: &str = "drops";
/// Name of the metadata record of per-loop timing statistics (written at the end).
pub const META_TIMING: &str = "timing";
/// Name of the attachment holding the reference path's samples: a file's text as given, or a
/// built-in sampled at [`PATH_SAMPLE_HZ`] over one period (closed paths) or the run (open ones,
/// at most [`PATH_SAMPLE_MAX_S`]), `t,x,y,vx,vy,ax,ay`, itself a valid path file. (The
/// configuration attachment holds a file's text too, so `replay resim` needs nothing else.)
pub const PATH_ATTACHMENT: &str = "path.csv";
/// Sample rate of a built-in's [`PATH_ATTACHMENT`], Hz.
pub const PATH_SAMPLE_HZ: f64 = 100.0;
/// Longest span of a built-in's [`PATH_ATTACHMENT`], s (an hour: 8 MB at most).
pub const PATH_SAMPLE_MAX_S: f64 = 3600.0;

/// The text of [`PATH_ATTACHMENT`] for `cfg`.
pub fn path_samples(cfg: &Config) -> String {
    let p = cfg.path();
    match p.source_text() {
        Some(text) => text.to_string(),
        None => {
            let span = p.period_s().unwrap_or_else(|| cfg.duration_s());
            p.to_csv(span.min(PATH_SAMPLE_MAX_S), PATH_SAMPLE_HZ)
        }
    }
}

/// Name of the attachment holding the resolved configuration (`Config::to_toml`).
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// Key of the `drops` record counting messages the recorder itself had to drop.
pub const QUEUE_FULL_KEY: &str = "recorder_queue_full";

/// `drops` key: supervisor events and metadata the realtime recorder's event lane had no room
/// for (its own queue of [`EVENT_LANE_CAPACITY`], beside the bus queue; never blocks).
pub const EVENTS_DROPPED_KEY: &str = "recorder_events_dropped";

/// Capacity of the realtime recorder's event lane. Events come a few per second; this many
/// queued means the writer has stopped.
pub const EVENT_LANE_CAPACITY: usize = 4096;

/// How log times are derived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeBase {
    /// `log_time = round(Header.sim_time_s · 1e9)`; the in-process simulator.
    Sim,
    /// `log_time = receive CLOCK_MONOTONIC ns + offset`, offset = realtime − monotonic.
    Realtime {
        /// CLOCK_REALTIME − CLOCK_MONOTONIC when the recorder started, ns.
        offset_ns: i128,
    },
}

impl TimeBase {
    /// Realtime base, offset measured now.
    pub fn realtime_now() -> TimeBase {
        TimeBase::Realtime {
            offset_ns: unix_now_ns() as i128 - mono_now_ns() as i128,
        }
    }

    /// Its name in the `recording` metadata.
    pub fn name(&self) -> &'static str {
        match self {
            TimeBase::Sim => "sim",
            TimeBase::Realtime { .. } => "realtime",
        }
    }

    fn shift(&self, mono_ns: u64) -> u64 {
        match self {
            TimeBase::Sim => mono_ns,
            TimeBase::Realtime { offset_ns } => {
                (mono_ns as i128 + offset_ns).clamp(0, u64::MAX as i128) as u64
            }
        }
    }

    /// The log time of a message with header `h` received at `receive_mono_ns` (ignored for
    /// [`TimeBase::Sim`]).
    pub fn log_time(&self, receive_mono_ns: u64, h: &Header) -> u64 {
        match self {
            TimeBase::Sim => sim_ns(h.sim_time_s),
            TimeBase::Realtime { .. } => self.shift(receive_mono_ns),
        }
    }

    /// The publish time of a message with header `h` (its `publish_mono_ns` on this base, or
    /// `log_time` if unset).
    pub fn publish_time(&self, log_time: u64, h: &Header) -> u64 {
        match self {
            TimeBase::Sim => log_time,
            TimeBase::Realtime { .. } => match h.publish_mono_ns {
                0 => log_time,
                p => self.shift(p),
            },
        }
    }
}

/// Simulated seconds → ns (saturating; negative or NaN → 0).
pub fn sim_ns(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// CLOCK_MONOTONIC now, ns.
pub fn mono_now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The output file could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Writing the MCAP file failed (disk full, I/O error, ...).
    #[error("writing {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: mcap::McapError,
    },
    /// A compiled-in schema is missing (a build problem).
    #[error("schema {0} is not compiled in")]
    Schema(String),
    /// Two channels of the log were given one topic name.
    #[error("topic {0} is declared twice")]
    DuplicateTopic(String),
    /// A message was given for a topic the log has no channel of.
    #[error("topic {0} is not a channel of this log")]
    UnknownTopic(String),
    /// The writer thread panicked or vanished.
    #[error("the recorder's writer thread died")]
    WriterDied,
    /// The live server (`--live`) could not start.
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
}

/// Per-topic sequence-gap counter: messages a publisher sent that were never received.
#[derive(Debug, Clone, Default)]
pub struct SeqGaps {
    next: BTreeMap<&'static str, u64>,
    /// Messages never received, per topic.
    pub missing: BTreeMap<&'static str, u64>,
    /// Messages whose seq went backwards (a restarted publisher or reordering), per topic.
    pub backwards: BTreeMap<&'static str, u64>,
}

impl SeqGaps {
    /// Accounts for one received message; returns how many were missing just before it.
    pub fn see(&mut self, topic: &'static str, seq: u64) -> u64 {
        let next = self.next.entry(topic).or_insert(0);
        let mut gap = 0;
        if seq > *next {
            gap = seq - *next;
            *self.missing.entry(topic).or_insert(0) += gap;
        } else if seq < *next {
            *self.backwards.entry(topic).or_insert(0) += 1;
        }
        *next = seq.saturating_add(1);
        gap
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RecordStats {
    /// Messages written (all channels).
    pub messages: u64,
    /// Bus messages dropped because the queue was full.
    pub queue_full: u64,
    /// Events and metadata the realtime event lane dropped because it was full.
    pub events_dropped: u64,
    /// Sequence gaps per topic.
    pub missing: BTreeMap<String, u64>,
    /// Bytes in the file.
    pub bytes: u64,
    /// CPU time of the threaded recorder's writer thread, s (0 for an unthreaded [`McapLog`]).
    pub writer_cpu_s: f64,
    /// Wall time from the threaded recorder's creation to its end, s.
    pub wall_s: f64,
    /// What the live server (`--live`) forwarded and dropped; `None` without one.
    pub live: Option<crate::live::LiveStats>,
}

/// Options of a recording.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// Where log times come from.
    pub time_base: TimeBase,
    /// Block the producer instead of dropping when the queue is full.
    pub lossless: bool,
    /// What produced the log (`sim` or `run`), stored in the `recording` metadata.
    pub source: String,
    /// Further `recording` metadata entries (e.g. clock mode, command line).
    pub extra: BTreeMap<String, String>,
    /// Capacity of the queue in front of the writer thread ([`QUEUE_CAPACITY`]; the tests of
    /// the loss path use a tiny one).
    pub queue_capacity: usize,
    /// Also serve every channel live to Foxglove on this address (`--live`).
    pub live: Option<SocketAddr>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_count_missing_messages() {
        let mut g = SeqGaps::default();
        for s in [0, 1, 2, 5, 6, 9] {
            g.see("a", s);
        }
        g.see("b", 3);
        assert_eq!(g.missing["a"], 4);
        assert_eq!(g.missing["b"], 3);
        g.see("a", 1);
        assert_eq!(g.backwards["a"], 1);
    }
}
