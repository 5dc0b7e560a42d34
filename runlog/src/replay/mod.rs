//! Tools on recorded MCAP logs (`supervisor replay …`): the logic of every verb, on plain data.
//!
//! | module | verb |
//! |---|---|
//! | [`read`] | streaming, crash-tolerant reader shared by every verb |
//! | [`info`] | `info`: duration, topics, rates, schemas, drops, config, events |
//! | [`export`] | `export --csv DIR`: one CSV per topic, columns named after the protobuf fields |
//! | [`plot`] | `plot --out DIR`: the paper-style figures |
//! | [`resim`] | `resim`: recorded inputs through the current controllers, bit-for-bit diff |
//! | [`recover`] | `recover OUT`: rewrite a crashed file into a valid one |

pub mod export;
pub mod info;
pub mod plot;
pub mod read;
pub mod recover;
pub mod resim;

use crate::proto::{self, wmr};
use crate::record::{CONFIG_ATTACHMENT, META_RECORDING};
use mcap::records::Metadata;
use msgs::config::{Config, ConfigError};
use prost::Message as _;
use read::{Flow, Item, ReadError, ScanOutcome};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use wire::BusMessage;

/// Why a replay verb failed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file could not be read at all.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A message does not decode with its schema.
    #[error("{path}: message {index} on `{topic}` does not decode: {detail}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Topic.
        topic: String,
        /// Index of the message in the file.
        index: u64,
        /// Why.
        detail: String,
    },
    /// The log has no configuration attachment.
    #[error("{0}: no `config.toml` attachment: this log was not written by `supervisor`")]
    NoConfig(PathBuf),
    /// The recorded configuration does not load with this build.
    #[error("{path}: the recorded configuration does not load: {source}")]
    BadConfig {
        /// The file.
        path: PathBuf,
        /// Why.
        source: ConfigError,
    },
    /// The log was read only in part (truncated or corrupt).
    #[error("{0}")]
    Incomplete(String),
    /// Writing an output failed.
    #[error("cannot write {path}: {detail}")]
    Output {
        /// The output.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// The live server (`play --live`) could not start.
    #[error(transparent)]
    Live(#[from] crate::live::LiveError),
    /// Anything else, one line.
    #[error("{0}")]
    Other(String),
}

/// A whole log, decoded.
#[derive(Debug, Default)]
pub struct Loaded {
    /// The recorded configuration, if attached.
    pub config_toml: Option<String>,
    /// The `recording` metadata.
    pub recording: BTreeMap<String, String>,
    /// Every metadata record, in file order.
    pub metadata: Vec<Metadata>,
    /// Supervisor events with their log times.
    pub events: Vec<(u64, wmr::SupervisorEvent)>,
    /// Bus messages with their log times, in file order.
    pub bus: Vec<(u64, BusMessage)>,
    /// How the walk ended.
    pub outcome: ScanOutcome,
}

impl Loaded {
    /// The recorded configuration, loaded and validated by this build.
    pub fn config(&self, path: &Path) -> Result<Config, ReplayError> {
        let text = self
            .config_toml
            .as_deref()
            .ok_or_else(|| ReplayError::NoConfig(path.to_path_buf()))?;
        Config::from_toml_str(
            text,
            &format!("{}:{CONFIG_ATTACHMENT}", path.display()),
            &[],
        )
        .map_err(|source| ReplayError::BadConfig {
            path: path.to_path_buf(),
            source,
        })
    }

    /// `Err(Incomplete)` when the file could only be read in part.
    pub fn require_complete(&self, path: &Path) -> Result<(), ReplayError> {
        match self.outcome.problem_line(path) {
            Some(l) => Err(ReplayError::Incomplete(l)),
            None => Ok(()),
        }
    }
}

/// A message that does not decode: its topic and why (the error a [`scan_decoding`] visitor
/// returns).
pub type Undecodable = (String, String);

/// [`read::scan`] for the readers that decode messages: counts the messages and stops at the
/// first one `visit` cannot decode, which is then [`ReplayError::Decode`] with its index in the
/// file (from 1). A file that cannot be read is the scan's own error.
pub fn scan_decoding(
    path: &Path,
    what: &str,
    mut visit: impl FnMut(Item<'_>) -> Result<Flow, Undecodable>,
) -> Result<ScanOutcome, ReplayError> {
    let mut err = None;
    let mut index = 0u64;
    let outcome = read::scan(path, what, |item| {
        if matches!(item, Item::Message { .. }) {
            index += 1;
        }
        visit(item).unwrap_or_else(|e| {
            err = Some(e);
            Flow::Stop
        })
    })?;
    match err {
        Some((topic, detail)) => Err(ReplayError::Decode {
            path: path.to_path_buf(),
            topic,
            index,
            detail,
        }),
        None => Ok(outcome),
    }
}

/// Reads and decodes a whole log; `keep(topic)` selects the bus topics kept in memory.
pub fn load(path: &Path, what: &str, keep: impl Fn(&str) -> bool) -> Result<Loaded, ReplayError> {
    let mut l = Loaded::default();
    l.outcome = scan_decoding(path, what, |item| {
        match item {
            Item::Message {
                channel,
                header,
                data,
            } => {
                let undecodable = |e: String| (channel.topic.clone(), e);
                if channel.topic == proto::EVENTS_TOPIC {
                    let e = wmr::SupervisorEvent::decode(data)
                        .map_err(|e| undecodable(e.to_string()))?;
                    l.events.push((header.log_time, e));
                } else if keep(&channel.topic) && wire::topics::find(&channel.topic).is_some() {
                    let m = wire::decode_bus(&channel.schema_name, data)
                        .map_err(|e| undecodable(e.to_string()))?;
                    l.bus.push((header.log_time, m));
                }
            }
            Item::Attachment { name, data, .. } if name == CONFIG_ATTACHMENT => {
                l.config_toml = Some(String::from_utf8_lossy(data).into_owned());
            }
            Item::Metadata(m) => {
                if m.name == META_RECORDING {
                    l.recording = m.metadata.clone();
                }
                l.metadata.push(m.clone());
            }
            _ => {}
        }
        Ok(Flow::Continue)
    })?;
    Ok(l)
}

/// Every message of `topic` in the log at `path`, with its log time, in file order, decoded as
/// its payload type; the topic's channel must carry `T`'s schema. The typed reader of one topic,
/// for a topic declared outside the registry as for one of it.
pub fn read_topic<T: wire::Message>(
    path: &Path,
    topic: &wire::Topic<T>,
) -> Result<(Vec<(u64, T)>, ScanOutcome), ReplayError> {
    let mut out = Vec::new();
    let outcome = scan_decoding(path, "read", |item| {
        if let Item::Message {
            channel,
            header,
            data,
        } = item
        {
            if channel.topic != topic.name {
                return Ok(Flow::Continue);
            }
            let decoded = if channel.schema_name == T::SCHEMA {
                T::decode(data).map_err(|e| e.to_string())
            } else {
                Err(format!(
                    "its schema is `{}`, not `{}`",
                    channel.schema_name,
                    T::SCHEMA
                ))
            };
            let m = decoded.map_err(|e| (channel.topic.clone(), e))?;
            out.push((header.log_time, m));
        }
        Ok(Flow::Continue)
    })?;
    Ok((out, outcome))
}
