//! `replay recover OUT`: rewrites a crashed or truncated log into a valid one.
//!
//! Every complete record the streaming reader can reach (schemas, channels, the messages of
//! every chunk whose CRC checks, attachments, metadata) is copied with its original ids into a
//! new file, which then gets a fresh summary and index. A `recovered` metadata record says what
//! happened.

use super::read::{self, Channel, Flow, Item, ScanOutcome};
use super::ReplayError;
use mcap::records::Metadata;
use mcap::{Attachment, WriteOptions};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// What `recover` did.
#[derive(Debug, Clone)]
pub struct Recovered {
    /// Messages kept.
    pub messages: u64,
    /// The input was already complete.
    pub input_complete: bool,
    /// What was wrong with the input.
    pub problem: Option<String>,
}

/// A message's payload replacement, for [`rewrite`]: given the message's channel and payload,
/// `Some(bytes)` replaces the payload, `None` keeps it.
pub type Edit<'e> = dyn FnMut(&Channel, &[u8]) -> Option<Vec<u8>> + 'e;

type LogWriter = mcap::Writer<BufWriter<File>>;

/// Copies every record the streaming reader reaches in `input` (original ids kept) into a new
/// writer on `output`, passing each message through `edit`. Returns the unfinished writer, the
/// messages copied and what the reader saw.
fn copy(
    input: &Path,
    output: &Path,
    what: &str,
    edit: &mut Edit<'_>,
) -> Result<(LogWriter, u64, ScanOutcome), ReplayError> {
    let out_err = |detail: String| ReplayError::Output {
        path: output.to_path_buf(),
        detail,
    };
    if input.canonicalize().ok().is_some()
        && input.canonicalize().ok() == output.canonicalize().ok()
    {
        return Err(ReplayError::Other(format!(
            "{what}: OUT must differ from the input file"
        )));
    }
    let f = File::create(output).map_err(|e| out_err(e.to_string()))?;
    let mut w = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .create(BufWriter::new(f))
        .map_err(|e| out_err(e.to_string()))?;
    let mut werr: Option<String> = None;
    let mut kept = 0u64;
    let outcome = read::scan(input, what, |item| {
        let r = match item {
            Item::Schema {
                id,
                name,
                encoding,
                data,
            } => w.add_schema_with_id(id, name, encoding, data).map(|_| ()),
            Item::Channel(c) => w
                .add_channel_with_id(
                    c.id,
                    c.schema_id,
                    &c.topic,
                    &c.message_encoding,
                    &c.metadata,
                )
                .map(|_| ()),
            Item::Message {
                channel,
                header,
                data,
            } => {
                kept += 1;
                match edit(channel, data) {
                    Some(replaced) => w.write_to_known_channel(&header, &replaced),
                    None => w.write_to_known_channel(&header, data),
                }
            }
            Item::Attachment {
                name,
                media_type,
                log_time,
                create_time,
                data,
            } => w.attach(&Attachment {
                log_time,
                create_time,
                name: name.into(),
                media_type: media_type.into(),
                data: Cow::Borrowed(data),
            }),
            Item::Metadata(m) => w.write_metadata(m),
        };
        match r {
            Ok(()) => Flow::Continue,
            Err(e) => {
                werr = Some(e.to_string());
                Flow::Stop
            }
        }
    });
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            drop(w);
            let _ = std::fs::remove_file(output);
            return Err(e.into());
        }
    };
    if let Some(e) = werr {
        return Err(out_err(e));
    }
    Ok((w, kept, outcome))
}

/// Copies `input` into a valid `output`, replacing the payloads `edit` returns (the tests use it
/// to alter one recorded value). Returns the messages copied and what the reader saw.
pub fn rewrite(
    input: &Path,
    output: &Path,
    edit: &mut Edit<'_>,
) -> Result<(u64, ScanOutcome), ReplayError> {
    let (mut w, kept, outcome) = copy(input, output, "rewrite", edit)?;
    w.finish().map_err(|e| ReplayError::Output {
        path: output.to_path_buf(),
        detail: e.to_string(),
    })?;
    Ok((kept, outcome))
}

/// Copies the readable part of `input` into a valid `output`.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, ReplayError> {
    let out_err = |detail: String| ReplayError::Output {
        path: output.to_path_buf(),
        detail,
    };
    let (mut w, kept, outcome) = copy(input, output, "recover", &mut |_, _| None)?;
    let problem = outcome.problem_line(input);
    let mut meta = BTreeMap::from([
        ("from".to_string(), input.display().to_string()),
        ("messages_kept".to_string(), kept.to_string()),
        ("input_bytes".to_string(), outcome.file_len.to_string()),
        (
            "input_bytes_read".to_string(),
            outcome.bytes_read.to_string(),
        ),
    ]);
    if let Some(p) = &problem {
        meta.insert("input_problem".into(), p.clone());
    }
    w.write_metadata(&Metadata {
        name: "recovered".into(),
        metadata: meta,
    })
    .map_err(|e| out_err(e.to_string()))?;
    w.finish().map_err(|e| out_err(e.to_string()))?;
    Ok(Recovered {
        messages: kept,
        input_complete: outcome.complete && outcome.problem.is_none(),
        problem,
    })
}
