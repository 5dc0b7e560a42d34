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

use crate::live::{ChannelSpec, LiveFeed, LiveForwarder};
use crate::proto::{self, fg, wmr};
use crate::scene::{Scene, SCENE_TOPIC};
use crossbeam::channel::{self, Sender, TrySendError};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use msgs::config::Config;
use msgs::topics;
use prost::{Message as _, Name as _};
use sim::bus::BusMessage;
use sim::wall::civil_from_days;
pub use sim::wall::unix_now_ns;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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

    /// The log time of `m` received at `receive_mono_ns` (ignored for [`TimeBase::Sim`]).
    pub fn log_time(&self, receive_mono_ns: u64, m: &BusMessage) -> u64 {
        match self {
            TimeBase::Sim => sim_ns(m.header().sim_time_s),
            TimeBase::Realtime { .. } => self.shift(receive_mono_ns),
        }
    }

    /// The publish time of `m` (its `publish_mono_ns` on this base, or `log_time` if unset).
    pub fn publish_time(&self, log_time: u64, m: &BusMessage) -> u64 {
        match self {
            TimeBase::Sim => log_time,
            TimeBase::Realtime { .. } => match m.header().publish_mono_ns {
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

/// CPU time the calling thread has used, s.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        0.0
    }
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

/// The synchronous core: an open MCAP file with every channel registered.
pub struct McapLog {
    path: PathBuf,
    w: Writer<BufWriter<File>>,
    bus_channels: BTreeMap<&'static str, u16>,
    events_ch: u16,
    tf_ch: u16,
    robot_pose_ch: u16,
    reference_pose_ch: u16,
    scene_ch: u16,
    seq: BTreeMap<u16, u32>,
    gaps: SeqGaps,
    tf_every: u64,
    reference_every: u64,
    scene_every: u64,
    scene: Scene,
    last_pose: [f64; 3],
    time_base: TimeBase,
    buf: Vec<u8>,
    messages: u64,
    dirty: bool,
    gap_events: u32,
    specs: Vec<ChannelSpec>,
    live: Option<LiveFeed>,
}

impl McapLog {
    /// Creates `path` and writes the header, the schemas and channels of every topic, the
    /// `recording` metadata and the configuration attachment.
    pub fn create(path: &Path, cfg: &Config, opts: &RecordOptions) -> Result<McapLog, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let werr = |source| RecordError::Write {
            path: path.to_path_buf(),
            source,
        };
        let mut w = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(1 << 20))
            // Message indexes only seek within a chunk (≤ FLUSH_PERIOD of data); the writer
            // would keep ~500 bytes of them per chunk for the whole run.
            .emit_message_indexes(false)
            .library(concat!("supervisor ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 16, file))
            .map_err(werr)?;
        // Every channel, registered once, with its spec kept for the live server.
        let mut specs = Vec::new();
        let mut channel = |w: &mut Writer<_>, topic: &str, schema_name: &str| {
            let data = proto::schema_for(schema_name)
                .ok_or_else(|| RecordError::Schema(schema_name.into()))?;
            let sid = w.add_schema(schema_name, "protobuf", &data).map_err(werr)?;
            let id = w
                .add_channel(sid, topic, "protobuf", &BTreeMap::new())
                .map_err(werr)?;
            specs.push(ChannelSpec {
                id,
                topic: topic.into(),
                message_encoding: "protobuf".into(),
                schema_name: schema_name.into(),
                schema_encoding: "protobuf".into(),
                schema_data: data,
            });
            Ok::<u16, RecordError>(id)
        };
        let mut bus_channels = BTreeMap::new();
        for topic in topics::ALL {
            let name = proto::schema_name_of_topic(topic)
                .ok_or_else(|| RecordError::Schema(topic.into()))?;
            bus_channels.insert(topic, channel(&mut w, topic, name)?);
        }
        let events_ch = channel(
            &mut w,
            proto::EVENTS_TOPIC,
            &wmr::SupervisorEvent::full_name(),
        )?;
        let tf_ch = channel(
            &mut w,
            proto::TF_TOPIC,
            &proto::well_known_name::<fg::FrameTransform>(),
        )?;
        let pose = proto::well_known_name::<fg::PoseInFrame>();
        let robot_pose_ch = channel(&mut w, proto::ROBOT_POSE_TOPIC, &pose)?;
        let reference_pose_ch = channel(&mut w, proto::REFERENCE_POSE_TOPIC, &pose)?;
        let scene_ch = channel(
            &mut w,
            SCENE_TOPIC,
            &proto::well_known_name::<fg::SceneUpdate>(),
        )?;
        let tf_every = cfg.rates.plant_hz.div_ceil(POSE_TOPIC_MAX_HZ).max(1) as u64;
        let reference_every = cfg.rates.outer_hz.div_ceil(POSE_TOPIC_MAX_HZ).max(1) as u64;
        let scene_every = cfg.rates.outer_hz.div_ceil(SCENE_MAX_HZ).max(1) as u64;
        let mut meta: BTreeMap<String, String> = BTreeMap::from([
            ("format_version".into(), FORMAT_VERSION.into()),
            ("source".into(), opts.source.clone()),
            ("time_base".into(), opts.time_base.name().into()),
            (
                "supervisor_version".into(),
                env!("CARGO_PKG_VERSION").into(),
            ),
            ("created_unix_ns".into(), unix_now_ns().to_string()),
            ("scenario".into(), cfg.scenario.path.as_str().into()),
            ("controller".into(), cfg.controller.kind.name().into()),
            ("law".into(), cfg.controller.law.clone()),
            ("pose_topics_every_plant_ticks".into(), tf_every.to_string()),
            (
                "reference_pose_every_outer_steps".into(),
                reference_every.to_string(),
            ),
            ("scene_every_outer_steps".into(), scene_every.to_string()),
        ]);
        if let TimeBase::Realtime { offset_ns } = opts.time_base {
            meta.insert("realtime_minus_monotonic_ns".into(), offset_ns.to_string());
        }
        meta.extend(opts.extra.clone());
        w.write_metadata(&Metadata {
            name: META_RECORDING.into(),
            metadata: meta,
        })
        .map_err(werr)?;
        let now = unix_now_ns();
        w.attach(&Attachment {
            log_time: 0,
            create_time: now,
            name: CONFIG_ATTACHMENT.into(),
            media_type: "application/toml".into(),
            data: Cow::Owned(cfg.to_toml().into_bytes()),
        })
        .map_err(werr)?;
        w.attach(&Attachment {
            log_time: 0,
            create_time: now,
            name: PATH_ATTACHMENT.into(),
            media_type: "text/csv".into(),
            data: Cow::Owned(path_samples(cfg).into_bytes()),
        })
        .map_err(werr)?;
        Ok(McapLog {
            path: path.to_path_buf(),
            w,
            bus_channels,
            events_ch,
            tf_ch,
            robot_pose_ch,
            reference_pose_ch,
            scene_ch,
            seq: BTreeMap::new(),
            gaps: SeqGaps::default(),
            tf_every,
            reference_every,
            scene_every,
            scene: Scene::new(cfg),
            last_pose: [0.0; 3],
            time_base: opts.time_base,
            buf: Vec::with_capacity(256),
            messages: 0,
            dirty: false,
            gap_events: 0,
            specs,
            live: None,
        })
    }

    /// Every channel of the file, as the live server advertises them.
    pub fn channel_specs(&self) -> &[ChannelSpec] {
        &self.specs
    }

    /// From now on, offers every message written to `feed` as well (never blocking).
    pub fn set_live(&mut self, feed: LiveFeed) {
        self.live = Some(feed);
    }

    fn werr(&self, source: mcap::McapError) -> RecordError {
        RecordError::Write {
            path: self.path.clone(),
            source,
        }
    }

    fn put(
        &mut self,
        channel_id: u16,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), RecordError> {
        let s = self.seq.entry(channel_id).or_insert(0);
        let header = MessageHeader {
            channel_id,
            sequence: *s,
            log_time,
            publish_time,
        };
        *s = s.wrapping_add(1);
        self.w
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| RecordError::Write {
                path: self.path.clone(),
                source: e,
            })?;
        self.messages += 1;
        self.dirty = true;
        if let Some(live) = &self.live {
            live.offer(channel_id, log_time, &self.buf);
        }
        Ok(())
    }

    /// Writes one bus message (and, decimated, its Foxglove pose and scene messages).
    pub fn bus(&mut self, log_time: u64, m: &BusMessage) -> Result<(), RecordError> {
        let topic = m.topic();
        let gap = self.gaps.see(topic, m.header().seq);
        if gap > 0 && self.gap_events < MAX_GAP_EVENTS {
            self.gap_events += 1;
            let detail = format!(
                "{topic}: {gap} message(s) never received before seq {}{}",
                m.header().seq,
                if self.gap_events == MAX_GAP_EVENTS {
                    " (last gap event; the `drops` metadata counts all)"
                } else {
                    ""
                }
            );
            self.event(log_time, "seq_gap", &detail)?;
        }
        let publish_time = self.time_base.publish_time(log_time, m);
        proto::encode_bus(m, &mut self.buf);
        let ch = self.bus_channels[topic];
        self.put(ch, log_time, publish_time)?;
        if let BusMessage::PlantState(s) = m {
            self.last_pose = [s.x, s.y, s.theta];
        }
        match m {
            BusMessage::PlantState(s) if s.header.seq % self.tf_every == 0 => {
                self.buf.clear();
                proto::frame_transform(log_time, s.x, s.y, s.theta)
                    .encode(&mut self.buf)
                    .ok();
                self.put(self.tf_ch, log_time, publish_time)?;
                self.buf.clear();
                proto::pose_in_world(log_time, s.x, s.y, s.theta)
                    .encode(&mut self.buf)
                    .ok();
                self.put(self.robot_pose_ch, log_time, publish_time)?;
            }
            BusMessage::OuterStatus(s) if s.header.seq % self.reference_every == 0 => {
                self.buf.clear();
                proto::pose_in_world(log_time, s.desired[0], s.desired[1], 0.0)
                    .encode(&mut self.buf)
                    .ok();
                self.put(self.reference_pose_ch, log_time, publish_time)?;
            }
            _ => {}
        }
        // The scene: the newest pose, D and D' of this outer step.
        if let BusMessage::OuterStatus(s) = m {
            if s.header.seq % self.scene_every == 0 {
                self.buf.clear();
                self.scene
                    .update(log_time, self.last_pose, s.desired, s.target)
                    .encode(&mut self.buf)
                    .ok();
                self.put(self.scene_ch, log_time, publish_time)?;
            }
        }
        Ok(())
    }

    /// Writes one supervisor event on [`proto::EVENTS_TOPIC`].
    pub fn event(&mut self, log_time: u64, kind: &str, detail: &str) -> Result<(), RecordError> {
        self.buf.clear();
        wmr::SupervisorEvent {
            timestamp: Some(proto::timestamp(log_time)),
            kind: kind.into(),
            detail: detail.into(),
        }
        .encode(&mut self.buf)
        .ok();
        self.put(self.events_ch, log_time, log_time)
    }

    /// Writes a metadata record (closes the current chunk).
    pub fn metadata(
        &mut self,
        name: &str,
        map: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.w
            .write_metadata(&Metadata {
                name: name.into(),
                metadata: map,
            })
            .map_err(|e| self.werr(e))
    }

    /// Closes the current chunk (if anything was written since the last one) and flushes it to
    /// the OS, so it survives a SIGKILL.
    pub fn flush_chunk(&mut self) -> Result<(), RecordError> {
        if self.dirty {
            self.w.flush().map_err(|e| self.werr(e))?;
            self.dirty = false;
        }
        Ok(())
    }

    /// Writes the `drops` metadata, the summary and the index; returns what was recorded.
    pub fn finish(
        mut self,
        queue_full: u64,
        events_dropped: u64,
    ) -> Result<RecordStats, RecordError> {
        let mut drops: BTreeMap<String, String> = topics::ALL
            .iter()
            .map(|t| {
                let n = self.gaps.missing.get(t).copied().unwrap_or(0);
                (t.to_string(), n.to_string())
            })
            .collect();
        drops.insert(QUEUE_FULL_KEY.into(), queue_full.to_string());
        drops.insert(EVENTS_DROPPED_KEY.into(), events_dropped.to_string());
        for (t, n) in &self.gaps.backwards {
            drops.insert(format!("{t} (seq went backwards)"), n.to_string());
        }
        self.metadata(META_DROPS, drops)?;
        self.w.finish().map_err(|e| self.werr(e))?;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(RecordStats {
            messages: self.messages,
            queue_full,
            events_dropped,
            missing: self
                .gaps
                .missing
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect(),
            bytes,
            writer_cpu_s: 0.0,
            wall_s: 0.0,
            live: None,
        })
    }
}

enum Cmd {
    Bus(u64, BusMessage),
    Event(u64, String, String),
    Metadata(String, BTreeMap<String, String>),
    /// Test hook: the writer says it has stopped, then waits until the gate's sender is
    /// dropped.
    Stall(Sender<()>, channel::Receiver<()>),
}

/// The threaded recorder: queue in front, [`McapLog`] in a writer thread behind.
pub struct Recorder {
    tx: Option<Sender<Cmd>>,
    /// Realtime only: events and metadata, apart from the bus messages, so that a full bus
    /// queue never blocks the supervisor's event path.
    ev_tx: Option<Sender<Cmd>>,
    events_dropped: Arc<AtomicU64>,
    thread: Option<JoinHandle<Result<RecordStats, RecordError>>>,
    live: Option<LiveForwarder>,
    queue_full: Arc<AtomicU64>,
    time_base: TimeBase,
    lossless: bool,
    path: PathBuf,
}

impl Recorder {
    /// Creates the file (errors here are reported synchronously) and starts the writer thread.
    pub fn create(path: &Path, cfg: &Config, opts: RecordOptions) -> Result<Recorder, RecordError> {
        let mut log = McapLog::create(path, cfg, &opts)?;
        let live = match opts.live {
            Some(addr) => {
                let name = format!("wmr-dob supervisor {} ({})", opts.source, path.display());
                let started =
                    crate::live::LiveServer::start(addr, &name, log.channel_specs(), None)
                        .and_then(crate::live::feed);
                match started {
                    Ok((feed, forwarder)) => {
                        log.set_live(feed);
                        Some(forwarder)
                    }
                    Err(e) => {
                        // Nothing was recorded: leave no half-written file behind.
                        drop(log);
                        let _ = std::fs::remove_file(path);
                        return Err(e.into());
                    }
                }
            }
            None => None,
        };
        let (tx, rx) = channel::bounded::<Cmd>(opts.queue_capacity.max(1));
        // A lossless recorder keeps one lane: the file's order is the producer's, so the same
        // sim writes the same bytes.
        let (ev_tx, ev_rx) = if opts.lossless {
            (None, channel::never())
        } else {
            let (t, r) = channel::bounded::<Cmd>(EVENT_LANE_CAPACITY);
            (Some(t), r)
        };
        let queue_full = Arc::new(AtomicU64::new(0));
        let events_dropped = Arc::new(AtomicU64::new(0));
        let (qf, ed) = (queue_full.clone(), events_dropped.clone());
        let started = Instant::now();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || {
                let (mut rx, mut ev_rx) = (rx, ev_rx);
                let mut open = if opts.lossless { 1 } else { 2 };
                let mut deadline = Instant::now() + FLUSH_PERIOD;
                while open > 0 {
                    let wait = deadline.saturating_duration_since(Instant::now());
                    let cmd = channel::select! {
                        recv(ev_rx) -> m => m.map_err(|_| {
                            ev_rx = channel::never();
                            open -= 1;
                        }),
                        recv(rx) -> m => m.map_err(|_| {
                            rx = channel::never();
                            open -= 1;
                        }),
                        default(wait) => Err(()),
                    };
                    match cmd {
                        Ok(Cmd::Bus(t, m)) => log.bus(t, &m)?,
                        Ok(Cmd::Event(t, k, d)) => log.event(t, &k, &d)?,
                        Ok(Cmd::Metadata(n, map)) => log.metadata(&n, map)?,
                        Ok(Cmd::Stall(stopped, gate)) => {
                            let _ = stopped.send(());
                            let _ = gate.recv();
                        }
                        Err(()) => {}
                    }
                    if Instant::now() >= deadline {
                        log.flush_chunk()?;
                        deadline = Instant::now() + FLUSH_PERIOD;
                    }
                }
                let mut stats =
                    log.finish(qf.load(Ordering::Relaxed), ed.load(Ordering::Relaxed))?;
                stats.writer_cpu_s = thread_cpu_s();
                stats.wall_s = started.elapsed().as_secs_f64();
                Ok(stats)
            })
            .map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Recorder {
            tx: Some(tx),
            ev_tx,
            events_dropped,
            thread: Some(thread),
            live,
            queue_full,
            time_base: opts.time_base,
            lossless: opts.lossless,
            path: path.to_path_buf(),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The time base of this recording.
    pub fn time_base(&self) -> TimeBase {
        self.time_base
    }

    /// Where the live server listens (`--live`), with the port it was given.
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.live.as_ref().map(|l| l.addr())
    }

    /// Bus messages dropped so far because the queue was full.
    pub fn queue_full(&self) -> u64 {
        self.queue_full.load(Ordering::Relaxed)
    }

    /// Events and metadata dropped so far because the event lane was full.
    pub fn events_dropped(&self) -> u64 {
        self.events_dropped.load(Ordering::Relaxed)
    }

    fn send(&self, cmd: Cmd, may_drop: bool) {
        let Some(tx) = &self.tx else { return };
        if may_drop && !self.lossless {
            if let Err(TrySendError::Full(_)) = tx.try_send(cmd) {
                self.queue_full.fetch_add(1, Ordering::Relaxed);
            }
        } else if let Some(ev) = &self.ev_tx {
            // Realtime: the event lane, never waiting on a full bus queue or a stalled writer.
            if let Err(TrySendError::Full(_)) = ev.try_send(cmd) {
                self.events_dropped.fetch_add(1, Ordering::Relaxed);
            }
        } else {
            // Lossless: wait for room. Disconnected means the writer failed; `finish` says why.
            let _ = tx.send(cmd);
        }
    }

    /// Test hook: stops the writer until the returned sender is dropped, so that a test can
    /// fill the queues.
    #[doc(hidden)]
    pub fn stall_writer(&self) -> Sender<()> {
        let (gate, wait) = channel::bounded(0);
        let (stopped, is_stopped) = channel::bounded(1);
        if let Some(tx) = &self.tx {
            if tx.send(Cmd::Stall(stopped, wait)).is_ok() {
                let _ = is_stopped.recv();
            }
        }
        gate
    }

    /// Queues a bus message received at `receive_mono_ns` (CLOCK_MONOTONIC; ignored by a
    /// [`TimeBase::Sim`] recording). Never blocks a realtime recorder.
    pub fn message(&mut self, receive_mono_ns: u64, m: &BusMessage) {
        let t = self.time_base.log_time(receive_mono_ns, m);
        self.send(Cmd::Bus(t, *m), true);
    }

    /// Queues a supervisor event at log time `log_time_ns`. Never blocks a realtime recorder:
    /// events have their own lane, and a full one is counted ([`EVENTS_DROPPED_KEY`]).
    pub fn event_at(&mut self, log_time_ns: u64, kind: &str, detail: &str) {
        self.send(Cmd::Event(log_time_ns, kind.into(), detail.into()), false);
    }

    /// Queues a metadata record (e.g. [`META_TIMING`]), on the event lane like an event.
    pub fn metadata(&mut self, name: &str, map: BTreeMap<String, String>) {
        self.send(Cmd::Metadata(name.into(), map), false);
    }

    /// Drains the queue, writes `drops`, summary and index, joins the writer, then stops the
    /// live server (after the last message was offered to it).
    pub fn finish(mut self) -> Result<RecordStats, RecordError> {
        self.tx.take();
        self.ev_tx.take();
        let result = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            _ => Err(RecordError::WriterDied),
        };
        let live = self.live.take().map(LiveForwarder::finish);
        result.map(|stats| RecordStats { live, ..stats })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx.take();
        self.ev_tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// `supervisor sim --out`: the simulator's ticks, as the bus messages the multi-process stack
/// would publish ([`sim::bus::SimPublishers`]), into a lossless [`Recorder`] on the sim time
/// base, optionally paced to a multiple of real time.
pub struct SimRecording {
    rec: Recorder,
    pubs: sim::bus::SimPublishers,
    pace: Option<f64>,
    started: Instant,
    last_ns: u64,
}

impl SimRecording {
    /// Creates `path`; `pace = Some(x)` slows the simulation to x × real time (x > 0);
    /// `live = Some(addr)` also serves every channel to Foxglove there.
    pub fn start(
        path: &Path,
        cfg: &Config,
        pace: Option<f64>,
        live: Option<SocketAddr>,
    ) -> Result<SimRecording, RecordError> {
        let mut extra = BTreeMap::from([("clock".to_string(), "lockstep".to_string())]);
        if let Some(p) = pace {
            extra.insert("pace".into(), p.to_string());
        }
        let mut rec = Recorder::create(
            path,
            cfg,
            RecordOptions {
                time_base: TimeBase::Sim,
                lossless: true,
                source: "sim".into(),
                extra,
                queue_capacity: QUEUE_CAPACITY,
                live,
            },
        )?;
        rec.event_at(0, "start", "supervisor sim: in-process lockstep simulation");
        Ok(SimRecording {
            rec,
            pubs: sim::bus::SimPublishers::default(),
            pace: pace.filter(|p| *p > 0.0 && p.is_finite()),
            started: Instant::now(),
            last_ns: 0,
        })
    }

    /// Where the live server listens (`--live`).
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.rec.live_addr()
    }

    /// Records one tick (and waits, when paced, until its time has come).
    pub fn tick(&mut self, r: &sim::TickRecord) {
        if let Some(p) = self.pace {
            let due = Duration::from_secs_f64(r.t / p);
            let now = self.started.elapsed();
            if due > now + Duration::from_millis(1) {
                std::thread::sleep(due - now);
            }
        }
        let rec = &mut self.rec;
        self.pubs.messages(r, |m| rec.message(0, &m));
        self.last_ns = sim_ns(r.t);
    }

    /// Records the outcome (`stop` or `diverged` event, `timing` metadata) and finishes.
    pub fn finish(
        mut self,
        outcome: Result<u64, String>,
        wall_s: f64,
    ) -> Result<RecordStats, RecordError> {
        let (kind, detail, ticks) = match &outcome {
            Ok(n) => ("stop", format!("finished after {n} ticks"), *n),
            Err(e) => ("diverged", e.clone(), 0),
        };
        self.rec.event_at(self.last_ns, kind, &detail);
        self.rec.metadata(
            META_TIMING,
            BTreeMap::from([
                ("wall_s".to_string(), wall_s.to_string()),
                ("ticks".to_string(), ticks.to_string()),
                (
                    "sim_s".to_string(),
                    (self.last_ns as f64 * 1e-9).to_string(),
                ),
            ]),
        );
        self.rec.finish()
    }
}

/// `supervisor run`: the [`crate::events::RunRecorder`] that records a multi-process run.
///
/// Realtime runs use the [`TimeBase::Realtime`] base (receive instant); lockstep runs the
/// [`TimeBase::Sim`] base, like `supervisor sim`, and their events take the log time of the
/// latest message. A realtime recording never blocks (the supervisor's loop must not wait for
/// the disk: a full queue drops and counts). A lockstep recording is lossless: when the writer
/// falls behind, the supervisor's loop waits for it, holds back its *supervisor/progress*, and
/// the plant's flow control makes the whole stack wait too, so simulated time loses nothing.
pub struct RunRecording {
    rec: Recorder,
    last_log_time: u64,
}

impl RunRecording {
    /// Creates `path` (and its directory); `live = Some(addr)` also serves every channel to
    /// Foxglove there.
    pub fn start(
        path: &Path,
        cfg: &Config,
        clock: msgs::config::ClockMode,
        live: Option<SocketAddr>,
    ) -> Result<RunRecording, RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        }
        let time_base = match clock {
            msgs::config::ClockMode::Lockstep => TimeBase::Sim,
            msgs::config::ClockMode::Realtime => TimeBase::realtime_now(),
        };
        let rec = Recorder::create(
            path,
            cfg,
            RecordOptions {
                time_base,
                lossless: clock == msgs::config::ClockMode::Lockstep,
                source: "run".into(),
                extra: BTreeMap::from([("clock".to_string(), clock.name().to_string())]),
                queue_capacity: queue_capacity_from_env(),
                live,
            },
        )?;
        Ok(RunRecording {
            rec,
            last_log_time: 0,
        })
    }

    /// Bus messages the recorder had to drop so far (queue full).
    pub fn queue_full(&self) -> u64 {
        self.rec.queue_full()
    }

    /// Where the live server listens (`--live`).
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.rec.live_addr()
    }

    /// Writes `drops`, summary and index.
    pub fn finish(self) -> Result<RecordStats, RecordError> {
        self.rec.finish()
    }
}

/// The run recorder's queue capacity: [`QUEUE_CAPACITY`], or the positive integer in the
/// environment variable `WMR_RECORDER_QUEUE` (a test hook: a tiny queue makes the loss path of
/// a realtime recording, and the back-pressure of a lockstep one, happen on any machine).
fn queue_capacity_from_env() -> usize {
    std::env::var("WMR_RECORDER_QUEUE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|n| *n > 0)
        .unwrap_or(QUEUE_CAPACITY)
}

/// Flattens a JSON value into dotted keys (`plant.period.p99_ns = …`).
fn flatten_json(prefix: &str, v: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten_json(&key, x, out);
            }
        }
        serde_json::Value::Null => {}
        serde_json::Value::String(t) => {
            out.insert(prefix.to_string(), t.clone());
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

impl crate::events::RunRecorder for RunRecording {
    fn message(&mut self, receive_mono_ns: u64, m: &BusMessage) {
        self.last_log_time = self.rec.time_base.log_time(receive_mono_ns, m);
        self.rec.send(Cmd::Bus(self.last_log_time, *m), true);
    }

    fn event(&mut self, e: &crate::events::SupervisorEvent) {
        let t = match self.rec.time_base {
            TimeBase::Sim => self.last_log_time,
            tb => tb.shift(e.mono_ns),
        };
        self.rec.event_at(t, e.name(), &e.to_string());
    }

    fn timing(&mut self, t: &sim::summary::TimingSummary) {
        let mut map = BTreeMap::new();
        if let Ok(v) = serde_json::to_value(t) {
            flatten_json("", &v, &mut map);
        }
        self.rec.metadata(META_TIMING, map);
    }
}

/// The default output of a run: `runs/<UTC date-time>.mcap`, as `runs/20261213T110203Z.mcap`.
pub fn default_out_path() -> PathBuf {
    let secs = unix_now_ns() / 1_000_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, mo, d) = civil_from_days(days as i64);
    PathBuf::from(format!(
        "runs/{y:04}{mo:02}{d:02}T{:02}{:02}{:02}Z.mcap",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    ))
}

/// [`default_out_path`], claimed for this run: the file is created empty and exclusively
/// (`O_EXCL`), and if a run that started in the same second already has the name, the next free
/// one of `<stamp>-2.mcap`, `<stamp>-3.mcap`, … is taken. Two runs at once must not write one
/// file: each would truncate the other's log. Where `runs/` cannot be created or written, the
/// plain name comes back and the recorder reports the error as it would have.
pub fn claim_default_out_path() -> PathBuf {
    claim_unique(&default_out_path())
}

/// `base` or the first free `<stem>-N.<ext>` beside it (N = 2, 3, …), created empty (see
/// [`claim_default_out_path`]).
fn claim_unique(base: &std::path::Path) -> PathBuf {
    if let Some(dir) = base.parent().filter(|d| !d.as_os_str().is_empty()) {
        let _ = std::fs::create_dir_all(dir);
    }
    let stem = base.file_stem().map(|s| s.to_string_lossy().into_owned());
    let ext = base.extension().map(|s| s.to_string_lossy().into_owned());
    for n in 1..1000 {
        let candidate = match (n, &stem) {
            (1, _) | (_, None) => base.to_path_buf(),
            (n, Some(stem)) => base.with_file_name(match &ext {
                Some(ext) => format!("{stem}-{n}.{ext}"),
                None => format!("{stem}-{n}"),
            }),
        };
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&candidate)
        {
            Ok(_) => return candidate,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(_) => break,
        }
    }
    base.to_path_buf()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two claims of one name get two files: the name, then `-2`, then `-3`.
    #[test]
    fn claimed_names_never_collide() {
        let dir = std::env::temp_dir().join(format!("wmr-claim-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let base = dir.join("20261217T152745Z.mcap");
        let a = claim_unique(&base);
        let b = claim_unique(&base);
        let c = claim_unique(&base);
        assert_eq!(a, base);
        assert_eq!(b, dir.join("20261217T152745Z-2.mcap"));
        assert_eq!(c, dir.join("20261217T152745Z-3.mcap"));
        assert!(a.exists() && b.exists() && c.exists(), "each is created");
        let _ = std::fs::remove_dir_all(&dir);
    }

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

    #[test]
    fn gaps_are_written_as_events_and_drops() {
        let path = std::env::temp_dir().join(format!("wmr-gaps-{}.mcap", std::process::id()));
        let opts = RecordOptions {
            time_base: TimeBase::Sim,
            lossless: true,
            source: "test".into(),
            extra: BTreeMap::new(),
            queue_capacity: QUEUE_CAPACITY,
            live: None,
        };
        let mut log = McapLog::create(&path, &Config::default(), &opts).unwrap();
        for seq in [0, 1, 5] {
            let mut s = msgs::messages::PlantState::default();
            s.header.seq = seq;
            log.bus(seq * 1000, &BusMessage::PlantState(s)).unwrap();
        }
        log.finish(0, 0).unwrap();
        let info = crate::replay::info::info(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(info.complete);
        assert_eq!(info.metadata[META_DROPS]["plant/state"], "3");
        assert_eq!(info.events.len(), 1);
        assert_eq!(info.events[0].kind, "seq_gap");
        assert!(info.events[0]
            .detail
            .contains("3 message(s) never received before seq 5"));
    }

    /// The loss path: a realtime recorder whose queue is full drops instead of blocking, and
    /// every drop is counted, in its statistics (what `supervisor run` prints) and in the log's
    /// `drops` metadata, with written + dropped = offered.
    #[test]
    fn a_full_queue_drops_and_counts_every_message() {
        let path = std::env::temp_dir().join(format!("wmr-drops-{}.mcap", std::process::id()));
        let opts = RecordOptions {
            time_base: TimeBase::Sim,
            lossless: false,
            source: "test".into(),
            extra: BTreeMap::new(),
            queue_capacity: 2,
            live: None,
        };
        let mut rec = Recorder::create(&path, &Config::default(), opts).unwrap();
        let offered = 200_000u64;
        for seq in 0..offered {
            let mut s = msgs::messages::PlantState::default();
            s.header.seq = seq;
            s.header.sim_time_s = seq as f64 * 1e-3;
            rec.message(0, &BusMessage::PlantState(s));
        }
        let dropped_live = rec.queue_full();
        let stats = rec.finish().unwrap();
        let info = crate::replay::info::info(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(
            stats.queue_full > 0,
            "nothing was dropped: the test proves nothing"
        );
        assert_eq!(stats.queue_full, dropped_live);
        let written: u64 = info
            .topics
            .iter()
            .filter(|t| t.topic == "plant/state")
            .map(|t| t.messages)
            .sum();
        assert_eq!(
            written + stats.queue_full,
            offered,
            "a message is unaccounted for"
        );
        assert_eq!(
            info.metadata[META_DROPS]["recorder_queue_full"],
            stats.queue_full.to_string()
        );
    }

    #[test]
    fn civil_dates() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(20_800), (2026, 12, 13));
    }

    /// The supervisor's event path never waits on the recorder: with the writer stopped and
    /// the bus queue full, events and metadata still return at once, on their own lane; when
    /// that lane is full too, each drop is counted and lands in the log's `drops`.
    #[test]
    fn events_never_block_on_a_full_queue_or_a_stopped_writer() {
        let path = std::env::temp_dir().join(format!("wmr-evlane-{}.mcap", std::process::id()));
        let opts = RecordOptions {
            time_base: TimeBase::Sim,
            lossless: false,
            source: "test".into(),
            extra: BTreeMap::new(),
            queue_capacity: 4,
            live: None,
        };
        let mut rec = Recorder::create(&path, &Config::default(), opts).unwrap();
        let gate = rec.stall_writer();
        let (done_tx, done_rx) = channel::bounded(1);
        let sender = std::thread::spawn(move || {
            for seq in 0..50u64 {
                let mut s = msgs::messages::PlantState::default();
                s.header.seq = seq;
                rec.message(seq, &BusMessage::PlantState(s));
            }
            for i in 0..EVENT_LANE_CAPACITY as u64 + 10 {
                rec.event_at(i, "test", "an event");
            }
            done_tx.send(()).unwrap();
            rec
        });
        // Before the lane, the first event blocked here for as long as the writer was stopped.
        let returned = done_rx.recv_timeout(Duration::from_secs(60));
        drop(gate);
        let rec = sender.join().unwrap();
        assert!(returned.is_ok(), "event_at blocked on a stopped writer");
        assert_eq!(rec.queue_full(), 46, "the bus queue held 4 of 50");
        assert_eq!(
            rec.events_dropped(),
            10,
            "the event lane held {EVENT_LANE_CAPACITY}"
        );
        let st = rec.finish().unwrap();
        assert_eq!(st.events_dropped, 10);
        let info = crate::replay::info::info(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(info.metadata[META_DROPS][EVENTS_DROPPED_KEY], "10");
        assert_eq!(
            info.events.iter().filter(|e| e.kind == "test").count(),
            EVENT_LANE_CAPACITY,
            "every event the lane took is in the log"
        );
    }
}
