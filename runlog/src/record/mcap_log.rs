//! [`McapLog`], the synchronous core of the recorder: an open MCAP file, every channel
//! registered, one call per message, event or metadata record. A topic's message is written by
//! [`McapLog::record`], whatever its payload type; a bus message ([`McapLog::bus`]) is recorded
//! on its topic and then feeds the derived Foxglove channels.

use super::{
    path_samples, RecordError, RecordOptions, RecordStats, SeqGaps, TimeBase, CONFIG_ATTACHMENT,
    EVENTS_DROPPED_KEY, FORMAT_VERSION, MAX_GAP_EVENTS, META_DROPS, META_RECORDING,
    PATH_ATTACHMENT, POSE_TOPIC_MAX_HZ, QUEUE_FULL_KEY, SCENE_MAX_HZ,
};
use crate::live::{ChannelSpec, LiveFeed};
use crate::proto::{self, wmr};
use crate::scene::Scene;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use msgs::config::Config;
use prost::Message as _;
use sim::wall::unix_now_ns;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use wire::{BusMessage, BusPayload, Message, Topic, WithPayload};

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

/// Records a bus message on its topic ([`McapLog::record`] of its payload type).
struct RecordOn<'a> {
    log: &'a mut McapLog,
    log_time: u64,
}

impl WithPayload for RecordOn<'_> {
    type Out = Result<u64, RecordError>;
    fn apply<T: BusPayload>(self, m: &T) -> Result<u64, RecordError> {
        self.log.record(T::TOPIC, self.log_time, m)
    }
}

impl McapLog {
    /// Creates `path` and writes the header, the schemas and channels of every recorded topic
    /// ([`wire::topics::RECORDED`]), the `recording` metadata and the configuration attachment.
    pub fn create(path: &Path, cfg: &Config, opts: &RecordOptions) -> Result<McapLog, RecordError> {
        Self::create_with_topics(path, cfg, opts, &[])
    }

    /// [`McapLog::create`] with the channels of `extra` too, after the registry's (a topic
    /// declared outside the registry, e.g. a test's; a name already taken is an error).
    pub fn create_with_topics(
        path: &Path,
        cfg: &Config,
        opts: &RecordOptions,
        extra: &[&'static dyn wire::AnyTopic],
    ) -> Result<McapLog, RecordError> {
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
        let topics: Vec<_> = wire::topics::RECORDED
            .iter()
            .chain(extra)
            .copied()
            .collect();
        let ch = super::channels::register(&mut w, path, &topics)?;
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
            bus_channels: ch.bus,
            events_ch: ch.events,
            tf_ch: ch.tf,
            robot_pose_ch: ch.robot_pose,
            reference_pose_ch: ch.reference_pose,
            scene_ch: ch.scene,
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
            specs: ch.specs,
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

    /// Writes one message `m` of `topic` at `log_time` (a gap in its `Header.seq` first becomes
    /// a `seq_gap` event); returns its publish time.
    pub fn record<T: Message>(
        &mut self,
        topic: &Topic<T>,
        log_time: u64,
        m: &T,
    ) -> Result<u64, RecordError> {
        let name = topic.name;
        let ch = *self
            .bus_channels
            .get(name)
            .ok_or_else(|| RecordError::UnknownTopic(name.into()))?;
        let seq = m.header().seq;
        let gap = self.gaps.see(name, seq);
        if gap > 0 && self.gap_events < MAX_GAP_EVENTS {
            self.gap_events += 1;
            let detail = format!(
                "{name}: {gap} message(s) never received before seq {seq}{}",
                if self.gap_events == MAX_GAP_EVENTS {
                    " (last gap event; the `drops` metadata counts all)"
                } else {
                    ""
                }
            );
            self.event(log_time, "seq_gap", &detail)?;
        }
        let publish_time = self.time_base.publish_time(log_time, m.header());
        self.buf.clear();
        m.encode(&mut self.buf);
        self.put(ch, log_time, publish_time)?;
        Ok(publish_time)
    }

    /// Writes one bus message (and, decimated, its Foxglove pose and scene messages).
    pub fn bus(&mut self, log_time: u64, m: &BusMessage) -> Result<(), RecordError> {
        let publish_time = m.with_payload(RecordOn {
            log: self,
            log_time,
        })?;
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
        let mut drops: BTreeMap<String, String> = self
            .bus_channels
            .keys()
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

#[cfg(test)]
mod tests {
    use super::super::writer::tests::test_recording;
    use super::super::QUEUE_CAPACITY;
    use super::*;

    #[test]
    fn gaps_are_written_as_events_and_drops() {
        let (path, opts) = test_recording("gaps", true, QUEUE_CAPACITY);
        let mut log = McapLog::create(&path, &Config::default(), &opts).unwrap();
        for seq in [0, 1, 5] {
            let mut s = wire::messages::PlantState::default();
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
}
