//! Streaming, crash-tolerant reading of an MCAP log, front to back.
//!
//! [`scan`] needs no summary or index: it walks the data section with mcap's sans-io
//! `LinearReader`, validating each chunk's CRC before yielding any of its messages, so a chunk
//! that was only partly written when the recorder died yields nothing. Whatever goes wrong
//! after a valid start (truncation, a killed writer, corruption) ends the walk with a
//! [`ScanOutcome::problem`] that says what was wrong and how much could be read; the caller
//! decides whether that is fatal. A missing, empty or non-MCAP file is a [`ReadError`].

use indicatif::{ProgressBar, ProgressStyle};
use mcap::records::{MessageHeader, Metadata, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::HashMap;
use std::fs::File;
use std::io::{IsTerminal, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The largest record (or decompressed chunk) accepted, bytes; anything larger is corruption.
pub const RECORD_LIMIT: usize = 256 << 20;

/// A channel and its schema.
#[derive(Debug, Clone)]
pub struct Channel {
    /// Channel id in the file.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`protobuf`).
    pub message_encoding: String,
    /// Channel metadata.
    pub metadata: std::collections::BTreeMap<String, String>,
    /// Schema id (0 = none).
    pub schema_id: u16,
    /// Schema name (protobuf full name), empty when none.
    pub schema_name: String,
    /// Schema encoding (`protobuf`).
    pub schema_encoding: String,
    /// Schema data (a FileDescriptorSet for protobuf).
    pub schema_data: Arc<Vec<u8>>,
}

/// One thing found in the file.
pub enum Item<'a> {
    /// A schema record (also registered internally).
    Schema {
        /// Id.
        id: u16,
        /// Name.
        name: &'a str,
        /// Encoding.
        encoding: &'a str,
        /// Data.
        data: &'a [u8],
    },
    /// A channel record (also registered internally).
    Channel(&'a Channel),
    /// A message.
    Message {
        /// Its channel.
        channel: &'a Channel,
        /// Channel id, sequence, log and publish time.
        header: MessageHeader,
        /// Payload.
        data: &'a [u8],
    },
    /// An attachment.
    Attachment {
        /// Name.
        name: &'a str,
        /// Media type.
        media_type: &'a str,
        /// Log time, ns.
        log_time: u64,
        /// Create time, ns.
        create_time: u64,
        /// Content.
        data: &'a [u8],
    },
    /// A metadata record.
    Metadata(&'a Metadata),
}

/// How a walk through the file ended.
#[derive(Debug, Clone, Default)]
pub struct ScanOutcome {
    /// Messages yielded.
    pub messages: u64,
    /// Bytes of the file fetched into the reader (the good records end somewhere before).
    pub bytes_read: u64,
    /// Smallest and largest log time of the messages yielded, ns.
    pub log_time_ns: Option<(u64, u64)>,
    /// Size of the file.
    pub file_len: u64,
    /// The data section ended properly (DataEnd, summary and footer follow).
    pub complete: bool,
    /// What was wrong, when the walk stopped early (truncated, unfinished, corrupt).
    pub problem: Option<String>,
}

impl ScanOutcome {
    /// Seconds of log time the messages yielded cover (0 without any).
    pub fn log_span_s(&self) -> f64 {
        self.log_time_ns
            .map_or(0.0, |(a, b)| b.saturating_sub(a) as f64 * 1e-9)
    }

    /// One line: what was wrong and how much could be read: the messages and the log time
    /// they cover (a byte offset would say little: the reader fetches ahead of the last good
    /// record, and a chunk is only good once its CRC checks out).
    pub fn problem_line(&self, path: &Path) -> Option<String> {
        self.problem.as_ref().map(|p| {
            format!(
                "{}: {p}; read {} messages covering {:.3} s of log time from the first one, in a \
                 file of {} bytes",
                path.display(),
                self.messages,
                self.log_span_s(),
                self.file_len
            )
        })
    }
}

/// Why a file could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Missing or unreadable.
    #[error("{path}: cannot open: {source}")]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Zero bytes.
    #[error("{path}: the file is empty (0 bytes), not an MCAP log")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// Does not start with the MCAP magic or header.
    #[error("{path}: not an MCAP file ({what}; {len} bytes)")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What was found.
        what: String,
        /// Its size.
        len: u64,
    },
    /// An I/O error while reading.
    #[error("{path}: read error after {offset} bytes: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Where.
        offset: u64,
        /// Why.
        source: std::io::Error,
    },
}

/// What the visitor wants next.
pub enum Flow {
    /// Keep going.
    Continue,
    /// Stop here (the outcome is then not `complete`, with no problem).
    Stop,
}

/// A byte-progress bar on stderr when it is a terminal, else hidden.
pub fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() || len < (8 << 20) {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg} [{bar:40}] {bytes}/{total_bytes} ({bytes_per_sec}, {eta})",
    ) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(what.to_string());
    pb
}

/// Walks the file front to back, handing every schema, channel, message, attachment and
/// metadata record to `visit`. `what` labels the progress bar.
pub fn scan(
    path: &Path,
    what: &str,
    mut visit: impl FnMut(Item<'_>) -> Flow,
) -> Result<ScanOutcome, ReadError> {
    let mut file = File::open(path).map_err(|source| ReadError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let file_len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if file_len == 0 {
        return Err(ReadError::Empty {
            path: path.to_path_buf(),
        });
    }
    let pb = progress_bar(file_len, what);
    let opts = LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = LinearReader::new_with_options(opts);
    let mut reg = Registry::default();
    let mut out = ScanOutcome {
        file_len,
        ..Default::default()
    };
    let mut saw_header = false;
    let not_mcap = |what: String| ReadError::NotMcap {
        path: path.to_path_buf(),
        what,
        len: file_len,
    };
    while let Some(event) = reader.next_event() {
        let event = match event {
            Ok(e) => e,
            Err(e) => {
                if !saw_header {
                    return Err(not_mcap(match e {
                        mcap::McapError::BadMagic => "it does not start with the MCAP magic".into(),
                        mcap::McapError::UnexpectedEof => "it ends before the MCAP header".into(),
                        other => format!("bad start: {other}"),
                    }));
                }
                out.problem = Some(describe(&e, out.complete));
                break;
            }
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need.max(1 << 16));
                let n = file.read(buf).map_err(|source| ReadError::Io {
                    path: path.to_path_buf(),
                    offset: out.bytes_read,
                    source,
                })?;
                reader.notify_read(n);
                out.bytes_read += n as u64;
                pb.set_position(out.bytes_read);
            }
            LinearReadEvent::Record { opcode, data } => {
                let rec = match mcap::parse_record(opcode, data) {
                    Ok(r) => r,
                    Err(e) => {
                        if !saw_header {
                            return Err(not_mcap(format!("bad header record: {e}")));
                        }
                        out.problem = Some(format!("corrupt record (opcode {opcode:#04x}): {e}"));
                        break;
                    }
                };
                let Some(flow) = dispatch(rec, &mut reg, &mut out, &mut saw_header, &mut visit)
                else {
                    break;
                };
                if let Flow::Stop = flow {
                    out.complete = false;
                    break;
                }
            }
        }
    }
    pb.finish_and_clear();
    Ok(out)
}

/// The schemas and channels seen so far, by id.
#[derive(Default)]
struct Registry {
    schemas: HashMap<u16, (String, String, Arc<Vec<u8>>)>,
    channels: HashMap<u16, Channel>,
}

/// Hands one parsed record to `visit` (registering schemas and channels, counting messages);
/// returns what the visitor wants next, or `None` when the record ends the walk as corrupt
/// (`out.problem` says why).
fn dispatch(
    rec: Record<'_>,
    reg: &mut Registry,
    out: &mut ScanOutcome,
    saw_header: &mut bool,
    visit: &mut impl FnMut(Item<'_>) -> Flow,
) -> Option<Flow> {
    let flow = match rec {
        Record::Header(_) => {
            *saw_header = true;
            Flow::Continue
        }
        Record::Schema { header, data } => {
            let data = Arc::new(data.into_owned());
            let flow = visit(Item::Schema {
                id: header.id,
                name: &header.name,
                encoding: &header.encoding,
                data: &data,
            });
            reg.schemas
                .insert(header.id, (header.name, header.encoding, data));
            flow
        }
        Record::Channel(c) => {
            let (name, enc, data) = match reg.schemas.get(&c.schema_id) {
                Some((n, e, d)) => (n.clone(), e.clone(), d.clone()),
                None => (String::new(), String::new(), Arc::new(Vec::new())),
            };
            let ch = Channel {
                id: c.id,
                topic: c.topic,
                message_encoding: c.message_encoding,
                metadata: c.metadata,
                schema_id: c.schema_id,
                schema_name: name,
                schema_encoding: enc,
                schema_data: data,
            };
            let flow = visit(Item::Channel(&ch));
            reg.channels.insert(ch.id, ch);
            flow
        }
        Record::Message { header, data } => match reg.channels.get(&header.channel_id) {
            Some(ch) => {
                out.messages += 1;
                let t = header.log_time;
                out.log_time_ns = Some(
                    out.log_time_ns
                        .map_or((t, t), |(a, b)| (a.min(t), b.max(t))),
                );
                visit(Item::Message {
                    channel: ch,
                    header,
                    data: &data,
                })
            }
            None => {
                out.problem = Some(format!(
                    "corrupt: a message refers to channel {} which was never defined",
                    header.channel_id
                ));
                return None;
            }
        },
        Record::Attachment { header, data, .. } => visit(Item::Attachment {
            name: &header.name,
            media_type: &header.media_type,
            log_time: header.log_time,
            create_time: header.create_time,
            data: &data,
        }),
        Record::Metadata(m) => visit(Item::Metadata(&m)),
        Record::DataEnd(_) => {
            out.complete = true;
            Flow::Continue
        }
        _ => Flow::Continue,
    };
    Some(flow)
}

fn describe(e: &mcap::McapError, data_complete: bool) -> String {
    use mcap::McapError as E;
    if data_complete {
        return format!("the data section is complete but the summary or footer is damaged ({e})");
    }
    match e {
        E::UnexpectedEof => {
            "truncated: the file ends without a summary (the recorder was killed or the file was cut)".into()
        }
        E::UnexpectedEoc | E::RecordTooLarge { .. } | E::ChunkTooLarge(_) => format!(
            "truncated: the file ends in an unfinished or damaged chunk (the recorder was killed, or the file is corrupt: {e})"
        ),
        E::BadChunkCrc { .. } => format!("corrupt: {e}"),
        other => format!("corrupt: {other}"),
    }
}
