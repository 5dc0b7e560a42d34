//! The recorded topics as one type: [`crate::BusMessage`], one variant per topic of the
//! registry, made by the [`bus!`] macro from the registry's entries (`topics.rs`), and the
//! traits through which code handles any of them without naming each: [`BusPayload`] (a
//! payload type that is a registered topic's), [`WithPayload`] (something done to one message,
//! whatever its type) and [`ForEachTopic`] (something done for every topic, e.g. opening its
//! subscriber).

use crate::{BusMessage, Header, Message, Topic};

/// The payload of a recorded topic: each type is the payload of exactly one registry entry
/// (the registry implements this once per entry, so a type registered twice does not compile).
pub trait BusPayload: Message {
    /// Its topic.
    const TOPIC: &'static Topic<Self>;
    /// As a bus message.
    fn into_bus(self) -> BusMessage;
    /// The payload of `m` if `m` is of this topic.
    fn from_bus(m: &BusMessage) -> Option<&Self>;
}

/// An operation on one bus message, generic over its payload type
/// ([`BusMessage::with_payload`]).
pub trait WithPayload {
    /// What it gives.
    type Out;
    /// Applies it to `m`, the payload of [`BusPayload::TOPIC`].
    fn apply<T: BusPayload>(self, m: &T) -> Self::Out;
}

/// An operation on every recorded topic, generic over its payload type
/// ([`crate::topics::for_each_topic`]).
pub trait ForEachTopic {
    /// Called once per registry entry, in registry order.
    fn topic<T: BusPayload>(&mut self, topic: &'static Topic<T>);
}

/// Declares the recorded topics: for each entry `CONST: Payload = Topic::new(…);` the
/// constant `CONST: &Topic<Payload>`, the variant `BusMessage::Payload`, its [`BusPayload`]
/// impl, and its place in [`crate::topics::RECORDED`], [`crate::topics::ALL`] and
/// [`crate::topics::for_each_topic`] (registry order: the order of the log's channels).
macro_rules! bus {
    ($( $(#[$doc:meta])* $konst:ident: $payload:ident = $topic:expr; )+) => {
        $( $(#[$doc])* pub const $konst: &$crate::Topic<$payload> = &$topic; )+

        /// Any message of a recorded topic.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum BusMessage {
            $(
                #[doc = concat!("On [`", stringify!($konst), "`].")]
                $payload($payload),
            )+
        }

        impl BusMessage {
            /// Applies `f` to the payload, whatever its type.
            pub fn with_payload<F: $crate::WithPayload>(&self, f: F) -> F::Out {
                match self {
                    $( BusMessage::$payload(m) => f.apply(m), )+
                }
            }
        }

        $(
            impl $crate::BusPayload for $payload {
                const TOPIC: &'static $crate::Topic<Self> = $konst;
                fn into_bus(self) -> BusMessage {
                    BusMessage::$payload(self)
                }
                fn from_bus(m: &BusMessage) -> Option<&Self> {
                    match m {
                        BusMessage::$payload(x) => Some(x),
                        #[allow(unreachable_patterns)]
                        _ => None,
                    }
                }
            }
        )+

        /// Every recorded topic, in registry order.
        pub static RECORDED: &[&dyn $crate::AnyTopic] = &[$( $konst, )+];

        /// The names of [`RECORDED`], in the same order.
        pub const ALL: &[&str] = &[$( $konst.name, )+];

        /// Calls `f` for every recorded topic, in registry order.
        pub fn for_each_topic(f: &mut impl $crate::ForEachTopic) {
            $( f.topic($konst); )+
        }
    };
}
pub(crate) use bus;

struct TopicName;
impl WithPayload for TopicName {
    type Out = &'static str;
    fn apply<T: BusPayload>(self, _: &T) -> &'static str {
        T::TOPIC.name
    }
}

struct HeaderOf;
impl WithPayload for HeaderOf {
    type Out = Header;
    fn apply<T: BusPayload>(self, m: &T) -> Header {
        *m.header()
    }
}

struct IsFinite;
impl WithPayload for IsFinite {
    type Out = bool;
    fn apply<T: BusPayload>(self, m: &T) -> bool {
        m.is_finite()
    }
}

impl BusMessage {
    /// The topic it travels on.
    pub fn topic(&self) -> &'static str {
        self.with_payload(TopicName)
    }

    /// Its header.
    pub fn header(&self) -> Header {
        self.with_payload(HeaderOf)
    }

    /// No NaN or infinity in any field.
    pub fn is_finite(&self) -> bool {
        self.with_payload(IsFinite)
    }
}
