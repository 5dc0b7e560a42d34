//! `wire`: the contract between the processes of the stack, as it travels.
//!
//! A topic is one entry in the registry ([`topics`]): its name, its payload type, the process it
//! comes from ([`Origin`]) and its iceoryx2 QoS ([`Qos`]), as a [`Topic`]. The payload type is a
//! `#[repr(C)]` struct ([`messages`]) that implements [`Message`]: its protobuf schema (name and
//! FileDescriptorSet), its exact protobuf encoding and decoding, its header and its finite check.
//! From that one entry the rest follows, each by iterating the registry or taking a topic:
//!
//! | what | where | how |
//! | --- | --- | --- |
//! | its iceoryx2 publish-subscribe + paired event services | `rt_shell::ipc` | `Tx::new(node, topic)`, `Rx::new(node, topic, …)` open them with the topic's QoS |
//! | the supervisor's subscription | `supervisor::stack::bus` | one subscriber per recorded topic not its own, drained in [`Origin`] order |
//! | its MCAP channel and schema | `runlog::record` | a channel per [`topics::RECORDED`] entry, schema from [`Message`] |
//! | the live Foxglove view | `runlog::live` | advertises the recorder's channels |
//! | replay | `runlog::replay`, `supervisor::play` | decoded by [`proto::decode_bus`]; republished by its topic |
//!
//! Adding a recorded topic touches three files: its payload and `impl Message` in
//! `messages.rs`, its protobuf mirror in `proto/wmr/messages.proto`, its entry in `topics.rs`.
//! A topic declared outside the registry (a test's, a benchmark's) gets the same ports, and the
//! recorder takes it beside the registry's (`runlog::record::McapLog::create_with_topics`).
//!
//! No I/O; the model and configuration types the payloads are computed from live in `msgs`.

pub mod bus;
pub mod messages;
pub mod proto;
pub mod topic;
pub mod topics;

pub use bus::{BusPayload, ForEachTopic, WithPayload};
pub use messages::{Finite, FloatFields, Header};
pub use proto::DecodeError;
pub use topic::{AnyTopic, EventTopic, Origin, Qos, Topic};
pub use topics::BusMessage;

use std::borrow::Cow;

/// A payload that travels on a topic and is recorded: a fixed-size `#[repr(C)]` struct with a
/// [`Header`], its float fields listed ([`FloatFields`], which the finite check, [`Finite`],
/// and the NaN injection walk), a protobuf schema, and an exact protobuf encoding (doubles as
/// binary64, so `decode(encode(m)) == m` bit for bit).
pub trait Message:
    Copy + Default + std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Finite + FloatFields
{
    /// The protobuf full name of its schema, e.g. `wmr.PlantState`: the MCAP schema name.
    const SCHEMA: &'static str;

    /// The MCAP schema data: a serialized FileDescriptorSet holding the file that defines
    /// [`Message::SCHEMA`] and every file it imports, dependencies first.
    fn schema_data() -> Cow<'static, [u8]>;

    /// Its header.
    fn header(&self) -> &Header;

    /// Appends its protobuf encoding to `buf` (which the caller clears).
    fn encode(&self, buf: &mut Vec<u8>);

    /// The payload whose protobuf encoding `data` is.
    fn decode(data: &[u8]) -> Result<Self, DecodeError>;
}
