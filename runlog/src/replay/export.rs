//! `replay export --csv DIR`: one CSV file per topic, one row per message.
//!
//! Generic over schemas: each channel's protobuf FileDescriptorSet (its MCAP schema) is loaded
//! with prost-reflect, and each message is flattened along its descriptor, so the columns are
//! the field names (`header.seq`, `wheel_speed_r`, `translation.x`, …) after `log_time_ns` and
//! `publish_time_ns`. Doubles are written with Rust's shortest round-trip formatting, so the CSV
//! is lossless. A repeated field is one cell, its elements joined by `;`; a message inside it
//! (the scene's entities, their primitives) is written in the protobuf text format
//! (`id:"robot",cubes:[{pose{…}}]`), which the text-format parsers read back (`protoc
//! --encode`, prost-reflect's `parse_text_format`, as the unit test does). File names are the
//! topics with `/` replaced by `__` (`plant__state.csv`).

use super::read::{self, Flow, Item};
use super::ReplayError;
use prost_reflect::{
    DescriptorPool, DynamicMessage, FieldDescriptor, Kind, MessageDescriptor, Value,
};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What `export` wrote.
#[derive(Debug, Clone, Default)]
pub struct Exported {
    /// (topic, file, rows) per channel.
    pub files: Vec<(String, PathBuf, u64)>,
    /// Messages exported.
    pub messages: u64,
    /// What was wrong with the input, when it could be read only in part.
    pub problem: Option<String>,
}

/// The file name of a topic's CSV.
pub fn csv_name(topic: &str) -> String {
    let t = topic.trim_start_matches('/').replace('/', "__");
    format!("{}.csv", if t.is_empty() { "root" } else { &t })
}

fn columns(md: &MessageDescriptor, prefix: &str, out: &mut Vec<String>) {
    for f in md.fields() {
        let name = format!("{prefix}{}", f.name());
        match f.kind() {
            Kind::Message(sub) if !f.is_list() && !f.is_map() => {
                columns(&sub, &format!("{name}."), out)
            }
            _ => out.push(name),
        }
    }
}

/// One cell: numbers as they are, text, lists, maps and messages quoted (RFC 4180) as needed.
fn scalar(v: &Value, s: &mut String) {
    match v {
        Value::String(_) | Value::Message(_) | Value::List(_) | Value::Map(_) => {
            let mut t = String::new();
            raw(v, &mut t);
            quote(&t, s)
        }
        _ => raw(v, s),
    }
}

/// Appends `x` as `{x}` formats it.
fn push(s: &mut String, x: impl std::fmt::Display) {
    let _ = write!(s, "{x}");
}

/// A value unquoted: a list's elements joined by `;`, a map's entries as `key=value`, a message
/// in the protobuf text format.
fn raw(v: &Value, s: &mut String) {
    match v {
        Value::Bool(b) => s.push_str(if *b { "1" } else { "0" }),
        Value::I32(x) => push(s, x),
        Value::I64(x) => push(s, x),
        Value::U32(x) => push(s, x),
        Value::U64(x) => push(s, x),
        Value::F32(x) => push(s, x),
        Value::F64(x) => push(s, x),
        Value::EnumNumber(x) => push(s, x),
        Value::String(t) => s.push_str(t),
        Value::Bytes(b) => {
            for byte in b.iter() {
                let _ = write!(s, "{byte:02x}");
            }
        }
        Value::Message(m) => s.push_str(&m.to_text_format()),
        Value::List(l) => {
            for (i, x) in l.iter().enumerate() {
                if i > 0 {
                    s.push(';');
                }
                raw(x, s);
            }
        }
        Value::Map(m) => {
            for (i, (k, v)) in m.iter().enumerate() {
                if i > 0 {
                    s.push(';');
                }
                let _ = write!(s, "{k:?}=");
                raw(v, s);
            }
        }
    }
}

/// RFC 4180 quoting, only when needed.
fn quote(t: &str, s: &mut String) {
    if t.contains([',', '"', '\n', '\r']) {
        s.push('"');
        s.push_str(&t.replace('"', "\"\""));
        s.push('"');
    } else {
        s.push_str(t);
    }
}

fn row(msg: &DynamicMessage, fields: &[FieldDescriptor], s: &mut String) {
    for f in fields {
        match f.kind() {
            Kind::Message(sub) if !f.is_list() && !f.is_map() => {
                let sub_fields: Vec<_> = sub.fields().collect();
                if msg.has_field(f) {
                    if let Value::Message(m) = &*msg.get_field(f) {
                        row(m, &sub_fields, s);
                        continue;
                    }
                }
                row(&DynamicMessage::new(sub.clone()), &sub_fields, s);
            }
            _ => {
                s.push(',');
                scalar(&msg.get_field(f), s);
            }
        }
    }
}

struct Sink {
    desc: MessageDescriptor,
    fields: Vec<FieldDescriptor>,
    w: BufWriter<File>,
    path: PathBuf,
    rows: u64,
    topic: String,
}

/// Exports `input` into `dir` (created if needed).
pub fn export_csv(input: &Path, dir: &Path) -> Result<Exported, ReplayError> {
    let out_err = |path: &Path, e: std::io::Error| ReplayError::Output {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| out_err(dir, e))?;
    let mut sinks: HashMap<u16, Option<Sink>> = HashMap::new();
    let mut err: Option<ReplayError> = None;
    let mut line = String::with_capacity(512);
    let mut ex = Exported::default();
    let outcome = read::scan(input, "export", |item| {
        let Item::Message {
            channel,
            header,
            data,
        } = item
        else {
            return Flow::Continue;
        };
        let sink = sinks.entry(channel.id).or_insert_with(|| {
            if channel.schema_encoding != "protobuf" {
                return None;
            }
            let pool = DescriptorPool::decode(channel.schema_data.as_slice()).ok()?;
            let desc = pool.get_message_by_name(&channel.schema_name)?;
            let path = dir.join(csv_name(&channel.topic));
            let mut w = BufWriter::with_capacity(1 << 16, File::create(&path).ok()?);
            let mut cols = vec!["log_time_ns".to_string(), "publish_time_ns".to_string()];
            columns(&desc, "", &mut cols);
            writeln!(w, "{}", cols.join(",")).ok()?;
            Some(Sink {
                fields: desc.fields().collect(),
                desc,
                w,
                path,
                rows: 0,
                topic: channel.topic.clone(),
            })
        });
        let Some(sink) = sink else {
            err = Some(ReplayError::Other(format!(
                "{}: channel `{}` has schema `{}` ({}) that cannot be exported, or {} cannot be created",
                input.display(),
                channel.topic,
                channel.schema_name,
                channel.schema_encoding,
                dir.join(csv_name(&channel.topic)).display()
            )));
            return Flow::Stop;
        };
        let msg = match DynamicMessage::decode(sink.desc.clone(), data) {
            Ok(m) => m,
            Err(e) => {
                err = Some(ReplayError::Decode {
                    path: input.to_path_buf(),
                    topic: channel.topic.clone(),
                    index: ex.messages,
                    detail: e.to_string(),
                });
                return Flow::Stop;
            }
        };
        line.clear();
        let _ = write!(line, "{},{}", header.log_time, header.publish_time);
        row(&msg, &sink.fields, &mut line);
        line.push('\n');
        if let Err(e) = sink.w.write_all(line.as_bytes()) {
            err = Some(out_err(&sink.path, e));
            return Flow::Stop;
        }
        sink.rows += 1;
        ex.messages += 1;
        Flow::Continue
    })?;
    if let Some(e) = err {
        return Err(e);
    }
    let mut files: Vec<_> = sinks.into_values().flatten().collect();
    files.sort_by(|a, b| a.topic.cmp(&b.topic));
    for mut s in files {
        s.w.flush().map_err(|e| out_err(&s.path, e))?;
        ex.files.push((s.topic, s.path, s.rows));
    }
    ex.problem = outcome.problem_line(input);
    Ok(ex)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proto::schema_for;
    use foxglove::Encode as _;

    /// The scene's entities (a repeated message) are one cell in the protobuf text format, which
    /// parses back to the same message: not Rust's debug dump of the descriptors.
    #[test]
    fn a_repeated_message_is_written_in_the_text_format() {
        let schema = schema_for("foxglove.SceneUpdate").unwrap();
        let pool = DescriptorPool::decode(schema.as_slice()).unwrap();
        let desc = pool.get_message_by_name("foxglove.SceneUpdate").unwrap();
        let scene = crate::scene::Scene::new(&msgs::config::Config::default());
        let mut buf = Vec::new();
        scene
            .update(1_000_000_000, [1.0, 2.0, 0.5], [1.1, 2.0], [1.2, 2.1])
            .encode(&mut buf)
            .unwrap();
        let msg = DynamicMessage::decode(desc.clone(), buf.as_slice()).unwrap();
        let entities = desc.get_field_by_name("entities").unwrap();
        let mut cell = String::new();
        scalar(&msg.get_field(&entities), &mut cell);
        assert!(!cell.contains("Descriptor"), "{cell}");
        assert!(cell.contains(r#"id:""robot"""#), "{cell}");
        // Unquote the CSV cell and parse its first entity back.
        let text = cell[1..cell.len() - 1].replace(r#""""#, r#"""#);
        let first = text.split(';').next().unwrap();
        let entity = pool.get_message_by_name("foxglove.SceneEntity").unwrap();
        let back = DynamicMessage::parse_text_format(entity, first).unwrap();
        let Value::List(l) = &*msg.get_field(&entities) else {
            panic!("entities is a list")
        };
        assert_eq!(Value::Message(back), l[0]);
    }
}
