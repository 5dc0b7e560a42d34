//! `replay info`: what a log holds, from one streaming pass (so it also works on a crashed
//! file that has no summary, and says so).

use super::read::{self, Flow, Item};
use super::ReplayError;
use crate::proto::{self, wmr};
use crate::record::{CONFIG_ATTACHMENT, META_DROPS, META_RECORDING};
use prost::Message as _;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One channel's figures.
#[derive(Debug, Clone, Serialize, Default)]
pub struct TopicInfo {
    /// Topic.
    pub topic: String,
    /// Schema name.
    pub schema: String,
    /// Schema and message encoding.
    pub encoding: String,
    /// Messages.
    pub messages: u64,
    /// First and last log time, ns.
    pub first_ns: u64,
    /// Last log time, ns.
    pub last_ns: u64,
    /// Mean rate over the topic's own span, Hz (0 with fewer than 2 messages).
    pub rate_hz: f64,
    /// Messages never received (from the `drops` metadata), if recorded.
    pub drops: Option<u64>,
}

/// One supervisor event.
#[derive(Debug, Clone, Serialize)]
pub struct EventInfo {
    /// Log time, ns.
    pub log_time_ns: u64,
    /// Kind.
    pub kind: String,
    /// Detail.
    pub detail: String,
}

/// Everything `info` reports.
#[derive(Debug, Clone, Serialize, Default)]
pub struct LogInfo {
    /// The file.
    pub file: String,
    /// Its size, bytes.
    pub bytes: u64,
    /// The file ended properly (summary and index present).
    pub complete: bool,
    /// What was wrong if not.
    pub problem: Option<String>,
    /// Messages read.
    pub messages: u64,
    /// First log time, ns.
    pub start_ns: u64,
    /// Last log time, ns.
    pub end_ns: u64,
    /// end − start, s.
    pub duration_s: f64,
    /// Per channel.
    pub topics: Vec<TopicInfo>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Supervisor events.
    pub events: Vec<EventInfo>,
    /// Attachments: name → size in bytes.
    pub attachments: BTreeMap<String, u64>,
    /// The recorded configuration (TOML).
    pub config: Option<String>,
}

/// Reads `path` and gathers its [`LogInfo`].
pub fn info(path: &Path) -> Result<LogInfo, ReplayError> {
    let mut li = LogInfo {
        file: path.display().to_string(),
        start_ns: u64::MAX,
        ..Default::default()
    };
    let mut topics: BTreeMap<u16, TopicInfo> = BTreeMap::new();
    let outcome = read::scan(path, "info", |item| {
        match item {
            Item::Channel(c) => {
                topics.entry(c.id).or_insert_with(|| TopicInfo {
                    topic: c.topic.clone(),
                    schema: c.schema_name.clone(),
                    encoding: format!("{} / {}", c.schema_encoding, c.message_encoding),
                    first_ns: u64::MAX,
                    ..Default::default()
                });
            }
            Item::Message {
                channel,
                header,
                data,
            } => {
                if let Some(t) = topics.get_mut(&channel.id) {
                    t.messages += 1;
                    t.first_ns = t.first_ns.min(header.log_time);
                    t.last_ns = t.last_ns.max(header.log_time);
                }
                li.start_ns = li.start_ns.min(header.log_time);
                li.end_ns = li.end_ns.max(header.log_time);
                if channel.topic == proto::EVENTS_TOPIC {
                    if let Ok(e) = wmr::SupervisorEvent::decode(data) {
                        li.events.push(EventInfo {
                            log_time_ns: header.log_time,
                            kind: e.kind,
                            detail: e.detail,
                        });
                    }
                }
            }
            Item::Attachment { name, data, .. } => {
                li.attachments.insert(name.to_string(), data.len() as u64);
                if name == CONFIG_ATTACHMENT {
                    li.config = Some(String::from_utf8_lossy(data).into_owned());
                }
            }
            Item::Metadata(m) => {
                li.metadata.insert(m.name.clone(), m.metadata.clone());
            }
            Item::Schema { .. } => {}
        }
        Flow::Continue
    })?;
    li.bytes = outcome.file_len;
    li.complete = outcome.complete && outcome.problem.is_none();
    li.problem = outcome.problem_line(path);
    li.messages = outcome.messages;
    if li.messages == 0 {
        li.start_ns = 0;
    }
    li.duration_s = li.end_ns.saturating_sub(li.start_ns) as f64 * 1e-9;
    let drops = li.metadata.get(META_DROPS);
    li.topics = topics
        .into_values()
        .map(|mut t| {
            if t.messages == 0 {
                t.first_ns = 0;
            }
            if t.messages > 1 && t.last_ns > t.first_ns {
                t.rate_hz = (t.messages - 1) as f64 / ((t.last_ns - t.first_ns) as f64 * 1e-9);
            }
            t.drops = drops
                .and_then(|d| d.get(&t.topic))
                .and_then(|v| v.parse().ok());
            t
        })
        .collect();
    Ok(li)
}

impl LogInfo {
    /// The human-readable report.
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "file:      {} ({} bytes)", self.file, self.bytes);
        let state = if self.complete {
            "complete (summary and index present)".to_string()
        } else {
            "INCOMPLETE: no valid summary; everything below comes from the readable part \
             (`supervisor replay recover` rewrites it into a valid file)"
                .to_string()
        };
        let _ = writeln!(s, "status:    {state}");
        if let Some(p) = &self.problem {
            let _ = writeln!(s, "problem:   {p}");
        }
        if let Some(r) = self.metadata.get(META_RECORDING) {
            let g = |k: &str| r.get(k).map(String::as_str).unwrap_or("?");
            let _ = writeln!(
                s,
                "recording: source {}, time base {}, scenario {}, law {} (velocity {})",
                g("source"),
                g("time_base"),
                g("scenario"),
                g("law"),
                g("controller")
            );
        }
        let _ = writeln!(
            s,
            "duration:  {:.3} s (log time {} .. {} ns)",
            self.duration_s, self.start_ns, self.end_ns
        );
        let _ = writeln!(s, "messages:  {}", self.messages);
        let _ = writeln!(
            s,
            "\n{:<22} {:<26} {:>10} {:>11} {:>7}",
            "topic", "schema", "messages", "rate (Hz)", "drops"
        );
        for t in &self.topics {
            let drops = t.drops.map_or("-".to_string(), |d| d.to_string());
            let _ = writeln!(
                s,
                "{:<22} {:<26} {:>10} {:>11.1} {:>7}",
                t.topic, t.schema, t.messages, t.rate_hz, drops
            );
        }
        if let Some(enc) = self.topics.first().map(|t| &t.encoding) {
            let _ = writeln!(s, "(schema / message encoding: {enc})");
        }
        for (name, m) in &self.metadata {
            let _ = writeln!(s, "\nmetadata `{name}`:");
            for (k, v) in m {
                let _ = writeln!(s, "  {k} = {v}");
            }
        }
        if !self.metadata.contains_key(META_DROPS) {
            let _ = writeln!(s, "\n(no `drops` record: the recorder did not finish)");
        }
        let _ = writeln!(s, "\nevents ({}):", self.events.len());
        for e in &self.events {
            let _ = writeln!(
                s,
                "  {:>14.6} s  {:<12} {}",
                e.log_time_ns as f64 * 1e-9,
                e.kind,
                e.detail
            );
        }
        for (name, len) in &self.attachments {
            let _ = writeln!(s, "\nattachment `{name}` ({len} bytes)");
        }
        if let Some(c) = &self.config {
            let _ = writeln!(s, "\nconfig:");
            for line in c.lines() {
                let _ = writeln!(s, "  {line}");
            }
        }
        s
    }
}
