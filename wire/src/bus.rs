//! The [`bus!`] macro: what the registry (`topics.rs`) makes of its entries. For each entry
//! `CONST: Payload = Topic::new(…);` it declares the constant `CONST: &Topic<Payload>`, the
//! variant `BusMessage::Payload`, the payload's `BusPayload` impl (a type registered twice
//! does not compile), and its place in `RECORDED`, `ALL` and `for_each_topic` (registry order:
//! the order of the log's channels); once, the traits through which code handles any recorded
//! message without naming each (`BusPayload`, `WithPayload`, `ForEachTopic`), `BusMessage`'s
//! methods, and the bus's protobuf encoding, `encode_bus` and `decode_bus`.

/// Declares the recorded topics (see the module).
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

        /// The payload of a recorded topic: each type is the payload of exactly one entry.
        pub trait BusPayload: $crate::Message {
            /// Its topic.
            const TOPIC: &'static $crate::Topic<Self>;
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
        /// ([`for_each_topic`]).
        pub trait ForEachTopic {
            /// Called once per registry entry, in registry order.
            fn topic<T: BusPayload>(&mut self, topic: &'static $crate::Topic<T>);
        }

        $(
            impl BusPayload for $payload {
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
        pub fn for_each_topic(f: &mut impl ForEachTopic) {
            $( f.topic($konst); )+
        }

        impl BusMessage {
            /// Applies `f` to the payload, whatever its type.
            pub fn with_payload<F: WithPayload>(&self, f: F) -> F::Out {
                match self {
                    $( BusMessage::$payload(m) => f.apply(m), )+
                }
            }

            /// The topic it travels on.
            pub fn topic(&self) -> &'static str {
                match self {
                    $( BusMessage::$payload(_) => $konst.name, )+
                }
            }

            /// Its header.
            pub fn header(&self) -> $crate::Header {
                match self {
                    $( BusMessage::$payload(m) => *$crate::Message::header(m), )+
                }
            }

            /// No NaN or infinity in any field.
            pub fn is_finite(&self) -> bool {
                match self {
                    $( BusMessage::$payload(m) => $crate::Finite::is_finite(m), )+
                }
            }
        }

        /// Encodes a bus message as its protobuf mirror into `buf` (cleared first).
        pub fn encode_bus(msg: &BusMessage, buf: &mut Vec<u8>) {
            buf.clear();
            match msg {
                $( BusMessage::$payload(m) => $crate::Message::encode(m, buf), )+
            }
        }

        /// Decodes a recorded bus message from its schema name and protobuf bytes.
        pub fn decode_bus(
            schema: &str,
            data: &[u8],
        ) -> Result<BusMessage, $crate::DecodeError> {
            $(
                if schema == <$payload as $crate::Message>::SCHEMA {
                    return <$payload as $crate::Message>::decode(data).map(BusMessage::$payload);
                }
            )+
            Err($crate::DecodeError::NotBus(schema.to_string()))
        }
    };
}
pub(crate) use bus;
