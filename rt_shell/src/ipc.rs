//! The run's iceoryx2 namespace and the ports of the topics.
//!
//! A run is a namespace: an iceoryx2 prefix (every shared-memory file and socket of the run starts
//! with it) and a root directory (service, node and socket files). Two runs with different
//! prefixes never see each other's services. Every port is made from a topic's declaration
//! ([`wire::Topic`]: name, payload type, QoS), and every process opens every service through
//! [`pubsub`] / [`event`] with that QoS, so that it is identical on every side (an opener's QoS
//! is a minimum requirement in iceoryx2).
//!
//! Publish-subscribe does not wake anyone: each topic is paired with an event service of the same
//! name; [`Tx::send`] publishes and then notifies, and a waiting process drains the listener of
//! [`Rx`] (otherwise its fd stays readable and the wait spins) before receiving.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::{DegradationAction, DegradationCause, DegradationInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::cell::Cell;
use std::fmt::Debug;
use std::path::PathBuf;
use wire::{EventTopic, Finite, Qos, Topic};

/// Depth of every subscriber queue at the service level ([`wire::topic::MAX_BUFFER`]).
pub use wire::topic::MAX_BUFFER;

/// An iceoryx2 failure, with what was being done.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("iceoryx2: {what}: {detail}")]
pub struct IpcError {
    /// What was being done, e.g. `open service plant/state`.
    pub what: String,
    /// The iceoryx2 error.
    pub detail: String,
}

fn err(what: impl Into<String>) -> impl FnOnce(&dyn Debug) -> IpcError {
    let what = what.into();
    move |e| IpcError {
        what,
        detail: format!("{e:?}"),
    }
}

/// Topic of the one-time readiness message of each child ([`wire::messages::Ready`]).
pub const READY: &Topic<wire::messages::Ready> = wire::topics::PROCESS_READY;

/// The namespace of one run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Namespace {
    /// iceoryx2 prefix, e.g. `wmr1234x567_` (a valid file name: no `/`).
    pub prefix: String,
    /// iceoryx2 root directory (ends without `/`; one is appended for iceoryx2).
    pub root: PathBuf,
}

impl Namespace {
    /// The iceoryx2 configuration of this namespace (no config-file lookup).
    pub fn iox_config(&self) -> Result<iceoryx2::config::Config, IpcError> {
        let mut cfg = iceoryx2::config::Config::default();
        cfg.global.prefix = FileName::new(self.prefix.as_bytes())
            .map_err(|e| err(format!("prefix {:?}", self.prefix))(&e))?;
        let root = format!("{}/", self.root.display());
        let path = Path::new(root.as_bytes()).map_err(|e| err(format!("root {root}"))(&e))?;
        cfg.global.set_root_path(&path);
        Ok(cfg)
    }

    /// A node named `name` in this namespace, with iceoryx2's signal handling disabled (each
    /// process installs its own).
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, IpcError> {
        // iceoryx2 logs at Info to stderr by default; keep errors only unless IOX2_LOG_LEVEL says.
        set_log_level_from_env_or(LogLevel::Error);
        let cfg = self.iox_config()?;
        let node_name = NodeName::new(name).map_err(|e| err(format!("node name {name}"))(&e))?;
        NodeBuilder::new()
            .name(&node_name)
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| err(format!("create node {name}"))(&e))
    }
}

fn service_name(topic: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(topic).map_err(|e| err(format!("service name {topic}"))(&e))
}

/// Opens (or creates) the publish-subscribe service of `topic` with its QoS (a full queue
/// overwrites its oldest sample).
pub fn pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    topic: &Topic<T>,
) -> Result<publish_subscribe::PortFactory<ipc::Service, T, ()>, IpcError> {
    let (name, q) = (topic.name, &topic.qos);
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .history_size(q.history_size)
        .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
        .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
        .enable_safe_overflow(true)
        .max_nodes(q.max_nodes)
        .open_or_create()
        .map_err(|e| err(format!("open service {name}"))(&e))
}

/// Opens (or creates) the event service `name` (a topic's paired one, or an [`EventTopic`])
/// with the event part of `qos`.
pub fn event(
    node: &Node<ipc::Service>,
    name: &str,
    qos: &Qos,
) -> Result<event::PortFactory<ipc::Service>, IpcError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(qos.max_notifiers)
        .max_listeners(qos.max_listeners)
        .max_nodes(qos.max_nodes)
        .open_or_create()
        .map_err(|e| err(format!("open event {name}"))(&e))
}

/// The degradation handler of every port: iceoryx2 calls it when a connection to a peer port
/// cannot be made or is corrupted. Its default only logs at Warn, and the stack keeps iceoryx2 at
/// Error, so such a failure was silent (a publisher that never reaches one subscriber looks like
/// a hung peer). This prints the first one of each port to stderr, one line naming the process,
/// port and topic, and then keeps iceoryx2's default action (carry on without that connection):
/// a dead peer must not take the plant down with it.
fn degradation_reporter(
    port: &'static str,
    topic: &'static str,
) -> impl Fn(DegradationCause, &DegradationInfo) -> DegradationAction + Send + 'static {
    let said = std::sync::atomic::AtomicBool::new(false);
    move |cause, info| {
        if !said.swap(true, std::sync::atomic::Ordering::Relaxed) {
            let what = match cause {
                DegradationCause::FailedToEstablishConnection => "cannot connect",
                DegradationCause::ConnectionCorrupted => "connection corrupted",
            };
            eprintln!(
                "{}: iceoryx2 {port} on {topic}: {what} (sender port {:#x}, receiver port {:#x}); \
                 running on without it",
                std::env::args()
                    .next()
                    .as_deref()
                    .map(|a| a.rsplit('/').next().unwrap_or(a).to_string())
                    .unwrap_or_default(),
                info.sender_port_id,
                info.receiver_port_id
            );
        }
        DegradationAction::Warn
    }
}

/// Publisher + notifier of one topic.
pub struct Tx<T: Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    topic: &'static str,
    /// Messages sent.
    pub sent: u64,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Tx<T> {
    /// Creates both ports on `topic`.
    pub fn new(node: &Node<ipc::Service>, topic: &Topic<T>) -> Result<Self, IpcError> {
        let (decl, topic) = (topic, topic.name);
        let publisher = pubsub::<T>(node, decl)?
            .publisher_builder()
            .max_loaned_samples(2)
            .set_degradation_handler(degradation_reporter("publisher", topic))
            .create()
            .map_err(|e| err(format!("publisher {topic}"))(&e))?;
        let notifier = event(node, topic, &decl.qos)?
            .notifier_builder()
            .create()
            .map_err(|e| err(format!("notifier {topic}"))(&e))?;
        Ok(Tx {
            publisher,
            notifier,
            topic,
            sent: 0,
        })
    }

    /// Publishes `m`, then wakes the topic's listeners.
    pub fn send(&mut self, m: T) -> Result<(), IpcError> {
        self.send_quiet(m)?;
        let topic = self.topic;
        self.notifier
            .notify()
            .map_err(|e| err(format!("notify on {topic}"))(&e))?;
        Ok(())
    }

    /// Publishes `m` without waking anyone: for a receiver that another event wakes (lockstep:
    /// the velocity loop on outer ticks, woken by the position loop's reference).
    pub fn send_quiet(&mut self, m: T) -> Result<(), IpcError> {
        let topic = self.topic;
        self.publisher
            .send_copy(m)
            .map_err(|e| err(format!("send on {topic}"))(&e))?;
        self.sent += 1;
        Ok(())
    }

    /// The topic.
    pub fn topic(&self) -> &'static str {
        self.topic
    }
}

/// Subscriber (+ listener, for processes that wait on the topic) of one topic.
pub struct Rx<T: Debug + ZeroCopySend + Copy + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Option<Listener<ipc::Service>>,
    topic: &'static str,
    received: Cell<u64>,
    rejected: Cell<u64>,
}

impl<T: Debug + ZeroCopySend + Copy + Finite + 'static> Rx<T> {
    /// Creates a subscriber with a queue of `buffer` messages (≤ [`MAX_BUFFER`]), and a listener
    /// when `wake` is true.
    pub fn new(
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
        buffer: usize,
        wake: bool,
    ) -> Result<Self, IpcError> {
        let (decl, topic) = (topic, topic.name);
        let subscriber = pubsub::<T>(node, decl)?
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, MAX_BUFFER))
            .set_degradation_handler(degradation_reporter("subscriber", topic))
            .create()
            .map_err(|e| err(format!("subscriber {topic}"))(&e))?;
        let listener = if wake {
            Some(
                event(node, topic, &decl.qos)?
                    .listener_builder()
                    .create()
                    .map_err(|e| err(format!("listener {topic}"))(&e))?,
            )
        } else {
            None
        };
        Ok(Rx {
            subscriber,
            listener,
            topic,
            received: Cell::new(0),
            rejected: Cell::new(0),
        })
    }

    /// Like [`Rx::new`], but the listener wakes on the event service `event_topic` instead of the
    /// topic's own (e.g. a subset of the topic's messages that the publisher signals apart).
    pub fn with_wake_event(
        node: &Node<ipc::Service>,
        topic: &Topic<T>,
        buffer: usize,
        event_topic: &EventTopic,
    ) -> Result<Self, IpcError> {
        let mut rx = Self::new(node, topic, buffer, false)?;
        rx.listener = Some(
            event(node, event_topic.name, &event_topic.qos)?
                .listener_builder()
                .create()
                .map_err(|e| err(format!("listener {}", event_topic.name))(&e))?,
        );
        Ok(rx)
    }

    /// Consumes pending wake-ups (call before receiving, or the fd stays readable).
    pub fn drain_events(&self) -> Result<(), IpcError> {
        if let Some(l) = &self.listener {
            l.try_wait(|_| {})
                .map_err(|e| err(format!("listener {}", self.topic))(&e))?;
        }
        Ok(())
    }

    /// The next finite message, if any; non-finite ones are counted and skipped.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| err(format!("receive on {}", self.topic))(&e))?;
            match sample {
                None => return Ok(None),
                Some(s) => {
                    let m = *s.payload();
                    drop(s);
                    if m.is_finite() {
                        self.received.set(self.received.get() + 1);
                        return Ok(Some(m));
                    }
                    self.rejected.set(self.rejected.get() + 1);
                }
            }
        }
    }

    /// Messages accepted.
    pub fn received(&self) -> u64 {
        self.received.get()
    }

    /// Messages rejected because a field was NaN or infinite.
    pub fn rejected(&self) -> u64 {
        self.rejected.get()
    }

    /// The listener's file descriptor, if any (for `ppoll`).
    pub fn fd(&self) -> Option<i32> {
        // SAFETY: the fd is only used for polling while `self` (and so the listener) lives.
        self.listener
            .as_ref()
            .map(|l| unsafe { l.file_descriptor().native_handle() })
    }

    /// The topic.
    pub fn topic(&self) -> &'static str {
        self.topic
    }
}

/// A notifier on an event service of its own (no payload).
pub struct Waker {
    notifier: Notifier<ipc::Service>,
    name: &'static str,
}

impl Waker {
    /// Creates the notifier of event service `service`.
    pub fn new(node: &Node<ipc::Service>, service: &EventTopic) -> Result<Self, IpcError> {
        let name = service.name;
        let notifier = event(node, name, &service.qos)?
            .notifier_builder()
            .create()
            .map_err(|e| err(format!("notifier {name}"))(&e))?;
        Ok(Waker { notifier, name })
    }

    /// Wakes the listeners of the event service.
    pub fn notify(&self) -> Result<(), IpcError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| err(format!("notify on {}", self.name))(&e))
    }
}

/// The waits on file descriptors live with the clock's (they take its deadlines).
pub use crate::clock::{wait_readable, wait_readable_mask};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_degraded_connection_is_reported_and_the_port_runs_on() {
        let report = degradation_reporter("subscriber", "plant/state");
        let info = || DegradationInfo {
            service_id: 1,
            sender_port_id: 2,
            receiver_port_id: 3,
        };
        // iceoryx2's default action, whatever the cause, and on every call (the line is
        // printed once): a dead peer must never fail the port.
        for _ in 0..2 {
            assert!(matches!(
                report(DegradationCause::FailedToEstablishConnection, &info()),
                DegradationAction::Warn
            ));
            assert!(matches!(
                report(DegradationCause::ConnectionCorrupted, &info()),
                DegradationAction::Warn
            ));
        }
    }
}
