//! The protobuf form of the payloads, for MCAP logs.
//!
//! `proto/wmr/messages.proto` mirrors [`crate::messages`] field by field (two-element arrays
//! split into `_r`/`_l` or `_x`/`_y`); build.rs compiles it with protox (no system `protoc`)
//! and prost-build into [`wmr`]. Each payload's [`crate::Message`] impl converts to and from its
//! mirror with the helpers here; [`schema_of`] gives the MCAP schema data of a message of this
//! file. The conversions are exact: doubles travel as binary64 and are declared `optional`, so
//! `decode(encode(m)) == m` bit for bit, `-0.0` included.

use crate::message::{DecodeError, Header};
use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};
use std::collections::{HashMap, HashSet};

/// Generated from `proto/wmr/messages.proto` and `proto/wmr/events.proto` (the supervisor's
/// events, recorded beside the payloads).
#[allow(missing_docs, clippy::all)]
pub mod wmr {
    include!(concat!(env!("OUT_DIR"), "/wmr.rs"));
}

/// Serialized FileDescriptorSet of `wmr/messages.proto`, `wmr/events.proto` and their
/// dependencies.
pub const DESCRIPTORS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/descriptors.bin"));

/// The MCAP schema data of message `full_name` (e.g. `"wmr.PlantState"`) of `descriptors` (a
/// serialized FileDescriptorSet): the file that defines it and all of that file's
/// dependencies, dependencies first; `None` when no file of the set defines it.
pub fn schema_in(descriptors: &[u8], full_name: &str) -> Option<Vec<u8>> {
    let all = FileDescriptorSet::decode(descriptors).ok()?;
    let by_name: HashMap<&str, &FileDescriptorProto> =
        all.file.iter().map(|f| (f.name(), f)).collect();
    let root = all.file.iter().find(|f| {
        f.message_type
            .iter()
            .any(|msg| format!("{}.{}", f.package(), msg.name()) == full_name)
    })?;
    fn visit<'a>(
        f: &'a FileDescriptorProto,
        by_name: &HashMap<&str, &'a FileDescriptorProto>,
        seen: &mut HashSet<String>,
        out: &mut Vec<FileDescriptorProto>,
    ) -> Option<()> {
        if !seen.insert(f.name().to_string()) {
            return Some(());
        }
        for dep in &f.dependency {
            visit(by_name.get(dep.as_str())?, by_name, seen, out)?;
        }
        out.push(f.clone());
        Some(())
    }
    let mut out = Vec::new();
    visit(root, &by_name, &mut HashSet::new(), &mut out)?;
    Some(FileDescriptorSet { file: out }.encode_to_vec())
}

/// The MCAP schema data of a message of the `wmr` package ([`schema_in`] of [`DESCRIPTORS`]).
pub fn schema_of(full_name: &str) -> Option<Vec<u8>> {
    schema_in(DESCRIPTORS, full_name)
}

/// Decodes `data` as the protobuf message `P`, the mirror of the payload whose schema is
/// `schema`.
pub fn decode_as<P: prost::Message + Default>(schema: &str, data: &[u8]) -> Result<P, DecodeError> {
    P::decode(data).map_err(|source| DecodeError::Invalid {
        schema: schema.to_string(),
        source,
    })
}

/// Appends the encoding of `p` to `buf`.
pub fn encode_into(p: &impl prost::Message, buf: &mut Vec<u8>) {
    // Encoding into a Vec cannot run out of capacity, so `encode` cannot fail.
    let _ = p.encode(buf);
}

/// The mirror of a header.
pub fn hdr(h: &Header) -> Option<wmr::Header> {
    Some(wmr::Header {
        seq: h.seq,
        state_seq: h.state_seq,
        sim_time_s: Some(h.sim_time_s),
        publish_mono_ns: h.publish_mono_ns,
    })
}

/// The header of a mirror (absent: all zero).
pub fn unhdr(h: Option<wmr::Header>) -> Header {
    let h = h.unwrap_or_default();
    Header {
        seq: h.seq,
        state_seq: h.state_seq,
        sim_time_s: d(h.sim_time_s),
        publish_mono_ns: h.publish_mono_ns,
    }
}

/// An absent double decodes as 0.0.
pub fn d(v: Option<f64>) -> f64 {
    v.unwrap_or(0.0)
}

/// A flag carried as `uint32` back into its `u8` (out of range: `u8::MAX`).
pub fn narrow_u8(v: u32) -> u8 {
    u8::try_from(v).unwrap_or(u8::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_of_the_file_has_its_schema() {
        let all = FileDescriptorSet::decode(DESCRIPTORS).unwrap();
        let file = all
            .file
            .iter()
            .find(|f| f.name() == "wmr/messages.proto")
            .unwrap();
        for msg in &file.message_type {
            let name = format!("wmr.{}", msg.name());
            let fds = FileDescriptorSet::decode(&schema_of(&name).unwrap()[..]).unwrap();
            assert_eq!(fds.file.len(), 1, "{name}");
            assert_eq!(fds.file[0].name(), "wmr/messages.proto");
            assert!(fds.file[0].source_code_info.is_none());
        }
        assert!(schema_of("wmr.Nope").is_none());
    }
}
