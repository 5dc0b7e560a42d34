//! The protobuf form of the payloads, for MCAP logs.
//!
//! `proto/wmr/messages.proto` mirrors [`crate::messages`] field by field (two-element arrays
//! split into `_r`/`_l` or `_x`/`_y`); build.rs compiles it with protox (no system `protoc`)
//! and prost-build into [`wmr`]. Each payload's [`crate::Message`] impl converts to and from its
//! mirror with the helpers here; [`schema_of`] gives the MCAP schema data of a message of this
//! file. The conversions are exact: doubles travel as binary64 and are declared `optional`, so
//! `decode(encode(m)) == m` bit for bit, `-0.0` included.

use crate::bus::WithPayload;
use crate::messages::Header;
use crate::{BusMessage, BusPayload};
use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};
use std::collections::{HashMap, HashSet};

/// Generated from `proto/wmr/messages.proto`.
#[allow(missing_docs, clippy::all)]
pub mod wmr {
    include!(concat!(env!("OUT_DIR"), "/wmr.rs"));
}

/// Serialized FileDescriptorSet of `wmr/messages.proto` and its dependencies.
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

/// The MCAP schema data of a message of `wmr/messages.proto` ([`schema_in`] of
/// [`DESCRIPTORS`]).
pub fn schema_of(full_name: &str) -> Option<Vec<u8>> {
    schema_in(DESCRIPTORS, full_name)
}

/// Why recorded bytes could not be turned back into a payload.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The schema is not one of the bus's.
    #[error("schema `{0}` is not a bus message")]
    NotBus(String),
    /// The bytes are not a valid protobuf message of the schema.
    #[error("invalid `{schema}` payload: {source}")]
    Invalid {
        /// Schema name.
        schema: String,
        /// What prost said.
        source: prost::DecodeError,
    },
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

struct Encode<'a>(&'a mut Vec<u8>);
impl WithPayload for Encode<'_> {
    type Out = ();
    fn apply<T: BusPayload>(self, m: &T) {
        m.encode(self.0)
    }
}

/// Encodes a bus message as its protobuf mirror into `buf` (cleared first).
pub fn encode_bus(msg: &BusMessage, buf: &mut Vec<u8>) {
    buf.clear();
    msg.with_payload(Encode(buf));
}

/// Decodes a recorded bus message from its schema name and protobuf bytes.
pub fn decode_bus(schema: &str, data: &[u8]) -> Result<BusMessage, DecodeError> {
    struct Decode<'a> {
        schema: &'a str,
        data: &'a [u8],
        out: Option<Result<BusMessage, DecodeError>>,
    }
    impl crate::ForEachTopic for Decode<'_> {
        fn topic<T: BusPayload>(&mut self, _: &'static crate::Topic<T>) {
            if self.out.is_none() && self.schema == T::SCHEMA {
                self.out = Some(T::decode(self.data).map(T::into_bus));
            }
        }
    }
    let mut d = Decode {
        schema,
        data,
        out: None,
    };
    crate::topics::for_each_topic(&mut d);
    d.out
        .unwrap_or_else(|| Err(DecodeError::NotBus(schema.to_string())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages as m;

    #[test]
    fn every_payload_has_its_schema() {
        for t in crate::topics::RECORDED {
            let data = t.schema_data();
            let fds = FileDescriptorSet::decode(&data[..]).unwrap();
            assert_eq!(fds.file.len(), 1, "{}", t.schema_name());
            let f = &fds.file[0];
            assert_eq!(f.name(), "wmr/messages.proto");
            assert!(f.source_code_info.is_none());
            assert!(f
                .message_type
                .iter()
                .any(|msg| format!("wmr.{}", msg.name()) == t.schema_name()));
        }
        assert!(schema_of("wmr.Nope").is_none());
    }

    #[test]
    fn bus_round_trip_is_exact() {
        let msg = BusMessage::InnerStatus(m::InnerStatus {
            header: m::Header {
                seq: 7,
                state_seq: 70,
                sim_time_s: 0.1 + 0.2,
                publish_mono_ns: 5,
            },
            v_ref: [1.0 / 3.0, -0.0],
            v_ref_state_seq: 60,
            e_v: [f64::MIN_POSITIVE, 2.5],
            d_hat: [1e-300, -7.0],
            compute_ns: 9,
            ref_stale: 1,
            restarted: 1,
            _pad: [0; 6],
        });
        let mut buf = Vec::new();
        encode_bus(&msg, &mut buf);
        let back = decode_bus("wmr.InnerStatus", &buf).unwrap();
        assert_eq!(format!("{msg:?}"), format!("{back:?}"));
        assert!(decode_bus("wmr.InnerStatus", &[0xff, 0xff]).is_err());
        assert!(matches!(
            decode_bus("wmr.Nope", &buf),
            Err(DecodeError::NotBus(_))
        ));
    }

    /// Every payload of the registry round-trips bit for bit, and its schema name is the
    /// generated mirror's.
    #[test]
    fn every_payload_round_trips() {
        struct Check;
        impl crate::ForEachTopic for Check {
            fn topic<T: BusPayload>(&mut self, _: &'static crate::Topic<T>) {
                let mut x = T::default();
                for (i, (_, set)) in <T as m::FloatFields>::FLOAT_FIELDS.iter().enumerate() {
                    set(
                        &mut x,
                        if i % 2 == 0 {
                            -0.0
                        } else {
                            1.0 / (i as f64 + 3.0)
                        },
                    );
                }
                let mut buf = Vec::new();
                x.encode(&mut buf);
                let back = T::decode(&buf).unwrap();
                assert_eq!(format!("{x:?}"), format!("{back:?}"), "{}", T::SCHEMA);
            }
        }
        crate::topics::for_each_topic(&mut Check);
    }
}
