//! What every message is: its [`Header`], its float fields ([`FloatFields`]) and their check
//! ([`Finite`]), and, for a recorded payload, [`Message`]: its protobuf schema and its exact
//! encoding.

use iceoryx2::prelude::ZeroCopySend;
use std::borrow::Cow;

/// Common to every message.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::Header")]
pub struct Header {
    /// Per-publisher sequence number, from 0, +1 per message sent.
    pub seq: u64,
    /// The plant tick (index of the `plant/state` message) this message answers or describes.
    pub state_seq: u64,
    /// Simulated time of that plant tick, s.
    pub sim_time_s: f64,
    /// CLOCK_MONOTONIC at publication, ns (0 in the in-process simulator).
    pub publish_mono_ns: u64,
}

/// A payload whose floating-point fields can be checked.
pub trait Finite {
    /// True when no field is NaN or infinite.
    fn is_finite(&self) -> bool;
}

/// A setter of one float field of a payload.
pub type FieldSetter<T> = fn(&mut T, f64);

/// Every floating-point field of a payload, by name, with a setter: the table the NaN/inf
/// rejection tests and the fault injection walk (each field set to NaN or ±inf must make the
/// payload non-finite). `messages.rs` writes both from one list per payload (`float_fields!`).
pub trait FloatFields: Sized + 'static {
    /// `(field name, setter)` for every f64 in the payload.
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)];
}

impl Finite for Header {
    fn is_finite(&self) -> bool {
        self.sim_time_s.is_finite()
    }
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

/// A payload that travels on a topic and is recorded: a fixed-size `#[repr(C)]` struct with a
/// [`Header`], its float fields listed ([`FloatFields`], which the finite check, [`Finite`],
/// and the NaN injection walk), a protobuf schema, and an exact protobuf encoding (doubles as
/// binary64, so `decode(encode(m)) == m` bit for bit).
pub trait Message: Copy + Default + std::fmt::Debug + ZeroCopySend + Finite + FloatFields {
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
