//! `wire`: the contract between the processes of the stack, as it travels.
//!
//! A topic is one entry in the registry ([`topics`]): its name, its payload type, the process it
//! comes from ([`Origin`]) and its iceoryx2 QoS ([`Qos`]), as a [`Topic`]. The payload type is a
//! `#[repr(C)]` struct ([`messages`]) that implements [`Message`] ([`message`]): its protobuf
//! schema (name and FileDescriptorSet), its exact protobuf encoding and decoding, its header and
//! its finite check. The registry's entries go through the `bus!` macro (`bus.rs`), which makes
//! [`BusMessage`], one variant per recorded topic, and the traits that handle any of them.
//! From that one entry the rest follows, each by iterating the registry or taking a topic:
//!
//! | what | where | how |
//! | --- | --- | --- |
//! | its iceoryx2 publish-subscribe + paired event services | `rt_shell::ipc` | `Tx::new(node, topic)`, `Rx::new(node, topic, …)` open them with the topic's QoS |
//! | the supervisor's subscription | `supervisor::stack::bus` | one subscriber per recorded topic not its own, drained in [`Origin`] order |
//! | its MCAP channel and schema | `runlog::record` | a channel per [`topics::RECORDED`] entry, schema from [`Message`] |
//! | the live Foxglove view | `runlog::live` | advertises the recorder's channels |
//! | replay | `runlog::replay`, `supervisor::play` | decoded by [`decode_bus`]; republished by its topic |
//!
//! Adding a recorded topic touches three files: its payload and `impl Message` in
//! `messages.rs`, its protobuf mirror in `proto/wmr/messages.proto`, its entry in `topics.rs`.
//! A topic declared outside the registry (a test's, a benchmark's) gets the same ports, and the
//! recorder takes it beside the registry's (`runlog::record::McapLog::create_with_topics`).
//!
//! No I/O; the model and configuration types the payloads are computed from live in `msgs`.

mod bus;
pub mod message;
pub mod messages;
pub mod proto;
pub mod topic;
pub mod topics;

pub use message::{DecodeError, Finite, FloatFields, Header, Message};
pub use topic::{AnyTopic, EventTopic, Origin, Qos, Topic};
pub use topics::{decode_bus, encode_bus, BusMessage, BusPayload, ForEachTopic, WithPayload};
