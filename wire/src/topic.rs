//! A topic's declaration: [`Topic`] (name, payload type, origin, QoS), the process it comes from
//! ([`Origin`]), the iceoryx2 QoS every opener of its services uses ([`Qos`]), event-only
//! services ([`EventTopic`]), and [`AnyTopic`], a topic with its payload type erased, which is
//! what the recorder's channel table takes.

use crate::Message;
use std::borrow::Cow;
use std::marker::PhantomData;

/// Which process publishes a topic. Declared in the order the processes publish within one
/// plant tick: the plant's state and truth, then the position loop's step (on outer ticks), then
/// the velocity loop's (on inner ticks). The supervisor drains its subscribers in this order,
/// so a lockstep log holds each tick's messages as the in-process simulator writes them. A
/// topic's rate is its origin's: the plant's rate, the velocity loop's, the position loop's; the
/// supervisor's and the loops' own topics are sporadic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Origin {
    /// The plant emulator, once per plant tick.
    Plant,
    /// The position loop, once per outer step.
    PositionLoop,
    /// The velocity loop, once per inner step.
    VelocityLoop,
    /// Each of the three loop processes (start-up messages).
    EachLoop,
    /// The supervisor (its main thread, and its watchdog thread for SAFE).
    Supervisor,
}

/// The iceoryx2 QoS of a topic's services. Every process opens every service with the same
/// values (an opener's QoS is a minimum requirement in iceoryx2), so they are part of the
/// contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Publishers the publish-subscribe service admits.
    pub max_publishers: usize,
    /// Subscribers it admits.
    pub max_subscribers: usize,
    /// Messages a late subscriber is handed on connecting.
    pub history_size: usize,
    /// Largest subscriber queue, messages (see [`MAX_BUFFER`]).
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once.
    pub subscriber_max_borrowed_samples: usize,
    /// Nodes that may open the service.
    pub max_nodes: usize,
    /// Notifiers of the paired event service.
    pub max_notifiers: usize,
    /// Listeners of the paired event service.
    pub max_listeners: usize,
}

/// Depth of every subscriber queue at the service level (the supervisor's queues use all of it:
/// it drains them every millisecond, so at lockstep speed this bounds how long it may be late).
/// Twice the lockstep plant's flow window (1024 ticks ahead of the supervisor at most), 2 s at
/// 1 kHz in realtime. Every publisher's data segment is sized for it (4 subscribers × this), and
/// each loop maps and locks the segments of its topics: 4096 locked 23.6 MB per loop, 2048
/// 17.0 MB, and a SIGKILLed loop's teardown before its pidfd fires (the first part of the
/// 3-tick safe-state budget) went from 2.55 to 2.16 ms median (ARCHITECTURE.md).
pub const MAX_BUFFER: usize = 2048;

impl Qos {
    /// The stack's QoS: one publisher, four subscribers (the loop that reads it, the
    /// supervisor, a player's subscriber, a spare), no history, queues up to [`MAX_BUFFER`], a
    /// full queue overwrites its oldest sample.
    pub const STACK: Qos = Qos {
        max_publishers: 1,
        max_subscribers: 4,
        history_size: 0,
        subscriber_max_buffer_size: MAX_BUFFER,
        subscriber_max_borrowed_samples: 2,
        max_nodes: 8,
        max_notifiers: 4,
        max_listeners: 4,
    };
}

/// A topic: a publish-subscribe service of payload `T` named `name`, paired with an event
/// service of the same name (a send notifies it, so a receiver can wait on it).
#[derive(Debug)]
pub struct Topic<T> {
    /// The service name, also the MCAP channel's topic, e.g. `plant/state`.
    pub name: &'static str,
    /// The process that publishes it.
    pub origin: Origin,
    /// The QoS of its services.
    pub qos: Qos,
    payload: PhantomData<fn() -> T>,
}

impl<T> Topic<T> {
    /// Topic `name` from `origin`, with the stack's QoS ([`Qos::STACK`]).
    pub const fn new(name: &'static str, origin: Origin) -> Topic<T> {
        Topic {
            name,
            origin,
            qos: Qos::STACK,
            payload: PhantomData,
        }
    }

    /// The same topic admitting `n` publishers.
    pub const fn publishers(mut self, n: usize) -> Topic<T> {
        self.qos.max_publishers = n;
        self
    }
}

/// An event service with no payload of its own (a wake-up for a subset of a topic's messages).
#[derive(Debug)]
pub struct EventTopic {
    /// The service name.
    pub name: &'static str,
    /// Its QoS (the event fields are used).
    pub qos: Qos,
}

/// A topic with its payload type erased: what the recorder's channel table and the
/// supervisor's event services iterate.
pub trait AnyTopic: Sync {
    /// The topic's name.
    fn name(&self) -> &'static str;
    /// Its origin.
    fn origin(&self) -> Origin;
    /// Its QoS.
    fn qos(&self) -> &Qos;
    /// The protobuf full name of its payload's schema.
    fn schema_name(&self) -> &'static str;
    /// The MCAP schema data of its payload.
    fn schema_data(&self) -> Cow<'static, [u8]>;
}

impl<T: Message> AnyTopic for Topic<T> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn origin(&self) -> Origin {
        self.origin
    }
    fn qos(&self) -> &Qos {
        &self.qos
    }
    fn schema_name(&self) -> &'static str {
        T::SCHEMA
    }
    fn schema_data(&self) -> Cow<'static, [u8]> {
        T::schema_data()
    }
}
