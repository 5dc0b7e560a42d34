//! The iceoryx2 tunnel over Zenoh that carries one run namespace's topics between hosts.
//!
//! A [`Link`] joins the iceoryx2 system of one run namespace (prefix + root directory, the same
//! pair `rt_shell::ipc::Namespace` opens) to every other link its Zenoh session reaches. It is a
//! thin shell around iceoryx2's own link (`iceoryx2-link` 0.10: `Link::discover`,
//! `Link::propagate`), with the tunnel backend (`iceoryx2-link-tunnel`: `Tunnel::new(carrier,
//! &config)`) over the Zenoh carrier (`iceoryx2-integrations-zenoh-link-carrier`:
//! `ZenohCarrier::create(zenoh::Config)`); no transport of its own.
//!
//! What crosses the link: publish-subscribe samples and event notifications, nothing else (no
//! request-response, no blackboard; iceoryx2 0.10's tunnel relays only those two patterns). A
//! local service is exported as soon as a node other than the link's holds a port on it; it is
//! announced on Zenoh as a liveliness token `iox2/v1/offer/<service hash>/<fingerprint>/<peer>`
//! and its frames cross on `iox2/v1/channel/<service hash>/<fingerprint>`, reliably, where the
//! fingerprint is the SHA-1 of the service's name and types (type name, size, alignment) and not
//! of its QoS. A service a peer offers and nobody holds here is mirrored, created with the QoS of
//! [`MirrorQos`] (iceoryx2's tunnel takes the local config's defaults; a stack process that
//! opens the mirror then finds at least what it asks for). Each sample crosses as its bytes,
//! unvalidated (the tunnel trusts its peers), so a receiver's `Finite` check is still the one
//! gate before a control law. Inside each host the path stays zero-copy; only the link copies.
//!
//! Order: iceoryx2's link moves samples before notifications within one propagation, but on
//! the receiving side a sample and its notification that reach the carrier during one pass,
//! after its sample step and before its event step, come out notification first, and the sample
//! follows one cycle later with no notification of its own. A receiver woken with nothing to
//! read must look again shortly rather than sleep until the next notification (`link_pingpong`
//! looks again after 200 µs; it met 16–55 such wake-ups per 1000 round trips).
//!
//! What each bridged service costs its owner: the link opens one publisher and one subscriber
//! on every bridged publish-subscribe service, one notifier and one listener on every bridged
//! event service, and (to wake on local traffic) one more listener on every event service some
//! other node uses, all on one more node ([`LINK_PORTS`]). A service created with no room for
//! them is not bridged (iceoryx2 logs `Failed to bridge …` at error level and retries each
//! discovery).
//!
//! Threading: [`Link::open`] starts one thread that owns the iceoryx2 node, the link and the
//! Zenoh carrier (Zenoh's own runtime adds its threads). The thread blocks in one `ppoll` on the
//! carrier's wake listener (signalled by Zenoh's callback threads when data or an offer arrives)
//! and on a listener of every local event service in use, bounded by the discovery period; on a
//! wake it propagates, and every discovery period it also discovers (listing the namespace's
//! services is a directory scan, too dear to run per sample). Cycles are at least
//! [`LinkOptions::min_cycle`] apart, so a flood of notifications cannot turn it into a spin.
//! [`Link::stop`] (or drop) ends it within one discovery period.

use iceoryx2::config::Config;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::service::messaging_pattern::MessagingPattern;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link_tunnel::Tunnel;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use wire::Qos;

/// iceoryx2's link over the tunnel over Zenoh, for inter-process services.
type ZenohLink = iceoryx2_link::Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// How this side's Zenoh session reaches the others. Everything Zenoh offers beyond these is
/// reached through [`ZenohOptions::config_file`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohOptions {
    /// A Zenoh configuration file (JSON5) to start from; `None`: Zenoh's defaults (peer mode,
    /// listening on every interface at a random TCP port, multicast scouting on).
    pub config_file: Option<PathBuf>,
    /// Endpoints to listen on, e.g. `tcp/10.0.0.1:7447`; `None` keeps the file's or Zenoh's.
    pub listen: Option<Vec<String>>,
    /// Endpoints to connect to; `None` keeps the file's or Zenoh's (none).
    pub connect: Option<Vec<String>>,
    /// Multicast scouting (UDP 224.0.0.224:7446); `None` keeps the file's or Zenoh's (on).
    /// Off, peers are found only through `connect` (and gossip over those connections).
    pub multicast_scouting: Option<bool>,
}

impl ZenohOptions {
    /// The Zenoh configuration these options give.
    pub fn config(&self) -> Result<zenoh::Config, OpenError> {
        let zerr = |what: String| {
            move |e: Box<dyn std::error::Error + Send + Sync>| {
                OpenError::Zenoh(format!("{what}: {e}"))
            }
        };
        let mut cfg = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(zerr(format!("config file {}", path.display())))?,
            None => zenoh::Config::default(),
        };
        let list = |v: &[String]| {
            let quoted: Vec<String> = v.iter().map(|e| format!("{e:?}")).collect();
            format!("[{}]", quoted.join(","))
        };
        if let Some(listen) = &self.listen {
            cfg.insert_json5("listen/endpoints", &list(listen))
                .map_err(zerr(format!("listen/endpoints {listen:?}")))?;
        }
        if let Some(connect) = &self.connect {
            cfg.insert_json5("connect/endpoints", &list(connect))
                .map_err(zerr(format!("connect/endpoints {connect:?}")))?;
        }
        if let Some(on) = self.multicast_scouting {
            cfg.insert_json5(
                "scouting/multicast/enabled",
                if on { "true" } else { "false" },
            )
            .map_err(zerr("scouting/multicast/enabled".into()))?;
        }
        Ok(cfg)
    }
}

/// The ports the link itself opens on a service it bridges: one publisher and one subscriber
/// on the publish-subscribe service, one notifier and two listeners (its bridge and its wake-up)
/// on the event service, all on one more node.
pub const LINK_PORTS: Qos = Qos {
    max_publishers: 1,
    max_subscribers: 1,
    history_size: 0,
    subscriber_max_buffer_size: 0,
    subscriber_max_borrowed_samples: 0,
    max_nodes: 1,
    max_notifiers: 1,
    max_listeners: 2,
};

/// `qos` (a topic's, `wire::Topic::qos`) with room left for the link's own ports
/// ([`LINK_PORTS`]): what a service must be created with to be bridged while every port the
/// stack opens on it is open. The stack's own declarations leave no such room today
/// (`tests/stack_qos.rs`).
pub const fn with_room_for_link(qos: &Qos) -> Qos {
    Qos {
        max_publishers: qos.max_publishers + LINK_PORTS.max_publishers,
        max_subscribers: qos.max_subscribers + LINK_PORTS.max_subscribers,
        max_nodes: qos.max_nodes + LINK_PORTS.max_nodes,
        max_notifiers: qos.max_notifiers + LINK_PORTS.max_notifiers,
        max_listeners: qos.max_listeners + LINK_PORTS.max_listeners,
        ..*qos
    }
}

/// The QoS of every service of the stack, from its declarations in `wire::topics`: the
/// recorded topics ([`wire::topics::RECORDED`]) and those that travel unrecorded
/// (*process/ready*, *supervisor/progress*, the event *plant/state/outer_tick*). A topic
/// declared in `wire::topics` outside the registry must be added here.
pub fn stack_qos() -> Vec<(&'static str, Qos)> {
    use wire::topics::{PLANT_STATE_OUTER_TICK, PROCESS_READY, RECORDED, SUPERVISOR_PROGRESS};
    RECORDED
        .iter()
        .map(|t| (t.name(), *t.qos()))
        .chain([
            (PROCESS_READY.name, PROCESS_READY.qos),
            (SUPERVISOR_PROGRESS.name, SUPERVISOR_PROGRESS.qos),
            (PLANT_STATE_OUTER_TICK.name, PLANT_STATE_OUTER_TICK.qos),
        ])
        .collect()
}

/// The QoS a mirrored service is created with (the iceoryx2 config's `defaults`, which the
/// tunnel's resolver applies). A stack process opening a mirror asks for its own QoS as a
/// minimum, so each bound here is the largest of the stack's declarations ([`stack_qos`]) plus
/// the link's own ports ([`with_room_for_link`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MirrorQos {
    /// Publishers per publish-subscribe service (today 4, *process/ready*, + 1).
    pub max_publishers: usize,
    /// Subscribers per service (today 4 + 1).
    pub max_subscribers: usize,
    /// Nodes per service (today 8 + 1).
    pub max_nodes: usize,
    /// Queue depth a subscriber may ask for (today `wire::topic::MAX_BUFFER`, 2048 samples).
    pub subscriber_max_buffer_size: usize,
    /// Samples a subscriber may hold at once (today 2).
    pub subscriber_max_borrowed_samples: usize,
    /// Notifiers per event service (today 4 + 1).
    pub max_notifiers: usize,
    /// Listeners per event service (today 4 + 2: the link's bridge and its wake-up).
    pub max_listeners: usize,
}

impl Default for MirrorQos {
    /// The largest of every field over the stack's services, with room for the link.
    fn default() -> Self {
        let mut m = MirrorQos {
            max_publishers: 0,
            max_subscribers: 0,
            max_nodes: 0,
            subscriber_max_buffer_size: 0,
            subscriber_max_borrowed_samples: 0,
            max_notifiers: 0,
            max_listeners: 0,
        };
        for (_, q) in stack_qos() {
            let q = with_room_for_link(&q);
            m.max_publishers = m.max_publishers.max(q.max_publishers);
            m.max_subscribers = m.max_subscribers.max(q.max_subscribers);
            m.max_nodes = m.max_nodes.max(q.max_nodes);
            m.subscriber_max_buffer_size = m
                .subscriber_max_buffer_size
                .max(q.subscriber_max_buffer_size);
            m.subscriber_max_borrowed_samples = m
                .subscriber_max_borrowed_samples
                .max(q.subscriber_max_borrowed_samples);
            m.max_notifiers = m.max_notifiers.max(q.max_notifiers);
            m.max_listeners = m.max_listeners.max(q.max_listeners);
        }
        m
    }
}

/// How the link's thread runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkOptions {
    /// Period of discovery (local listing + the peers' offers) and the longest wait of the
    /// thread: a new service is bridged within about this. 100 ms, iceoryx2's CLI default.
    pub discover_period: Duration,
    /// Least time between the starts of two cycles: bounds the thread at 1/`min_cycle` cycles
    /// per second however fast notifications come. 50 µs (at most 20 000 cycles/s).
    pub min_cycle: Duration,
    /// Bridge only the services of these exact names; empty: every service.
    pub only: Vec<String>,
    /// The QoS of mirrored services.
    pub mirror: MirrorQos,
}

impl Default for LinkOptions {
    fn default() -> Self {
        LinkOptions {
            discover_period: Duration::from_millis(100),
            min_cycle: Duration::from_micros(50),
            only: Vec::new(),
            mirror: MirrorQos::default(),
        }
    }
}

/// Why a link could not be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OpenError {
    /// The prefix or root is not a valid iceoryx2 file name / path.
    #[error("iceoryx2 namespace: {0}")]
    Namespace(String),
    /// The options are impossible (zero periods).
    #[error("link options: {0}")]
    Options(String),
    /// The Zenoh configuration was refused, or the session could not be opened.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The iceoryx2 node or the link's wake service could not be created.
    #[error("iceoryx2: {0}")]
    Iceoryx2(String),
    /// The thread could not be started or died before it was ready.
    #[error("link thread: {0}")]
    Thread(String),
}

/// What the link's thread has done so far (read at any time).
#[derive(Debug, Default)]
pub struct LinkStats {
    /// Cycles run (each a propagation).
    pub cycles: AtomicU64,
    /// Discoveries run.
    pub discoveries: AtomicU64,
    /// Discoveries that failed (the link stays usable).
    pub discover_errors: AtomicU64,
    /// Propagations with at least one failed bridge.
    pub propagate_errors: AtomicU64,
    /// Cycles delayed by [`LinkOptions::min_cycle`].
    pub throttled: AtomicU64,
    /// Discoveries after which the set of bridged services differed from the one before (a
    /// bridge reopened loses what was in flight on it).
    pub bridged_changes: AtomicU64,
    bridged: Mutex<Vec<(String, MessagingPattern)>>,
}

impl LinkStats {
    /// The local services (by name and pattern) bridged at the last discovery, exported or
    /// mirrored, sorted.
    pub fn bridged(&self) -> Vec<(String, MessagingPattern)> {
        self.bridged.lock().map(|b| b.clone()).unwrap_or_default()
    }

    /// Whether both the publish-subscribe and the event service of `topic` are bridged.
    pub fn carries(&self, topic: &str) -> bool {
        let b = self.bridged();
        [MessagingPattern::PublishSubscribe, MessagingPattern::Event]
            .iter()
            .all(|p| b.iter().any(|(n, q)| n == topic && q == p))
    }
}

/// A running link (see the module documentation). Dropping it stops it.
pub struct Link {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    stats: Arc<LinkStats>,
}

impl Link {
    /// Opens the link of the namespace `prefix` + `root` (as `rt_shell::ipc::Namespace`) over a
    /// Zenoh session configured by `zenoh`, and starts its thread. Returns once the session is
    /// open and the first discovery ran.
    pub fn open(
        prefix: &str,
        root: &std::path::Path,
        zenoh: &ZenohOptions,
        options: &LinkOptions,
    ) -> Result<Link, OpenError> {
        if options.discover_period.is_zero() {
            return Err(OpenError::Options("discover_period must be > 0".into()));
        }
        let config = iox_config(prefix, root, &options.mirror)?;
        let zcfg = zenoh.config()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(LinkStats::default());
        let (ready_tx, ready_rx) = mpsc::channel();
        let thread = {
            let (stop, stats, options) = (stop.clone(), stats.clone(), options.clone());
            std::thread::Builder::new()
                .name("link".into())
                .spawn(move || run(config, zcfg, options, stop, stats, ready_tx))
                .map_err(|e| OpenError::Thread(e.to_string()))?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Link {
                stop,
                thread: Some(thread),
                stats,
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => {
                let _ = thread.join();
                Err(OpenError::Thread("ended before it was ready".into()))
            }
        }
    }

    /// What the thread has done so far.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Whether the thread is still running (false after a panic in it).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the thread (within one discovery period) and closes the session: the peers see
    /// this side's offers withdrawn.
    pub fn stop(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.halt();
    }
}

/// The iceoryx2 configuration of the namespace, with `mirror` as the service defaults.
pub fn iox_config(
    prefix: &str,
    root: &std::path::Path,
    mirror: &MirrorQos,
) -> Result<Config, OpenError> {
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes())
        .map_err(|e| OpenError::Namespace(format!("prefix {prefix:?}: {e:?}")))?;
    let root = format!("{}/", root.display());
    let path = iceoryx2::prelude::Path::new(root.as_bytes())
        .map_err(|e| OpenError::Namespace(format!("root {root:?}: {e:?}")))?;
    cfg.global.set_root_path(&path);
    let ps = &mut cfg.defaults.publish_subscribe;
    ps.max_publishers = mirror.max_publishers;
    ps.max_subscribers = mirror.max_subscribers;
    ps.max_nodes = mirror.max_nodes;
    ps.subscriber_max_buffer_size = mirror.subscriber_max_buffer_size;
    ps.subscriber_max_borrowed_samples = mirror.subscriber_max_borrowed_samples;
    ps.publisher_history_size = 0;
    ps.enable_safe_overflow = true;
    let ev = &mut cfg.defaults.event;
    ev.max_notifiers = mirror.max_notifiers;
    ev.max_listeners = mirror.max_listeners;
    ev.max_nodes = mirror.max_nodes;
    Ok(cfg)
}

/// The thread: create everything (the node and the link are not `Send`), say ready, loop.
fn run(
    config: Config,
    zcfg: zenoh::Config,
    options: LinkOptions,
    stop: Arc<AtomicBool>,
    stats: Arc<LinkStats>,
    ready: mpsc::Sender<Result<(), OpenError>>,
) {
    let mut link = match build(&config, zcfg, &options) {
        Ok(l) => l,
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    let wake = match link.listener() {
        Ok(l) => l,
        Err(e) => {
            let _ = ready.send(Err(OpenError::Iceoryx2(format!("wake listener: {e}"))));
            return;
        }
    };
    let mut locals = LocalWakes::default();
    discover(&mut link, &config, &mut locals, &stats);
    let _ = ready.send(Ok(()));
    drop(ready);

    let mut next_discovery = Instant::now() + options.discover_period;
    let mut last_cycle = Instant::now();
    let mut fds = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        fds.clear();
        fds.push(fd_of(&wake));
        fds.extend(locals.listeners.values().map(fd_of));
        let timeout = next_discovery.saturating_duration_since(Instant::now());
        let readable = wait_readable(&mut fds, timeout);
        // Drain what woke us (else its fd stays readable and the next wait returns at once).
        if readable > 0 {
            let _ = wake.try_wait(|_| {});
            for l in locals.listeners.values() {
                let _ = l.try_wait(|_| {});
            }
        }
        let since = last_cycle.elapsed();
        if since < options.min_cycle {
            stats.throttled.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(options.min_cycle - since);
        }
        last_cycle = Instant::now();
        if last_cycle >= next_discovery {
            discover(&mut link, &config, &mut locals, &stats);
            next_discovery = last_cycle + options.discover_period;
        }
        if link.propagate().is_err() {
            stats.propagate_errors.fetch_add(1, Ordering::Relaxed);
        }
        stats.cycles.fetch_add(1, Ordering::Relaxed);
    }
    // What reached the link before the stop still leaves (the session closes after this).
    let _ = link.propagate();
}

fn build(
    config: &Config,
    zcfg: zenoh::Config,
    options: &LinkOptions,
) -> Result<ZenohLink, OpenError> {
    let node = NodeBuilder::new()
        .name(&NodeName::new("link").map_err(|e| OpenError::Iceoryx2(format!("{e:?}")))?)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| OpenError::Iceoryx2(format!("create node: {e:?}")))?;
    let carrier =
        ZenohCarrier::create(zcfg).map_err(|e| OpenError::Zenoh(format!("open session: {e}")))?;
    let link = iceoryx2_link::Link::new(node, Tunnel::new(carrier, config));
    Ok(if options.only.is_empty() {
        link
    } else {
        let only = options.only.clone();
        link.with_filter(move |name: &ServiceName| only.iter().any(|o| o == name.as_str()))
    })
}

/// The extra listeners the thread wakes on: one per local event service another node uses.
#[derive(Default)]
struct LocalWakes {
    listeners: BTreeMap<String, Listener<ipc::Service>>,
    /// Services a listener could not be made on (no slot): not retried, said once.
    refused: BTreeSet<String>,
}

/// One discovery: iceoryx2's, then the bridged list and the local wake listeners.
fn discover(link: &mut ZenohLink, config: &Config, locals: &mut LocalWakes, stats: &LinkStats) {
    stats.discoveries.fetch_add(1, Ordering::Relaxed);
    if link.discover().is_err() {
        stats.discover_errors.fetch_add(1, Ordering::Relaxed);
    }
    let own = *link.node().id();
    let mut bridged = Vec::new();
    let mut used_events = Vec::new();
    let listed = ipc::Service::list(config, |details| {
        let s = &details.static_details;
        let name = s.name().as_str().to_string();
        use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Static;
        let pattern = match s.messaging_pattern() {
            Static::PublishSubscribe(_) => MessagingPattern::PublishSubscribe,
            Static::Event(_) => MessagingPattern::Event,
            // Neither crosses the tunnel (iceoryx2 0.10).
            _ => return CallbackProgression::Continue,
        };
        if link.bridges().contains(s.service_hash()) {
            bridged.push((name.clone(), pattern));
        }
        let used_by_others = details.dynamic_details.as_ref().is_some_and(|d| {
            d.nodes.iter().any(|n| match n {
                NodeState::Alive(v) => v.id() != &own,
                NodeState::Inaccessible(id) | NodeState::Undefined(id) => id != &own,
                NodeState::Dead(_) => false,
            })
        });
        if used_by_others && matches!(pattern, MessagingPattern::Event) {
            used_events.push(name);
        }
        CallbackProgression::Continue
    });
    if listed.is_err() {
        stats.discover_errors.fetch_add(1, Ordering::Relaxed);
        return;
    }
    bridged.sort();
    if let Ok(mut b) = stats.bridged.lock() {
        if *b != bridged {
            stats.bridged_changes.fetch_add(1, Ordering::Relaxed);
        }
        *b = bridged;
    }
    locals.listeners.retain(|n, _| used_events.contains(n));
    for name in used_events {
        if locals.listeners.contains_key(&name) || locals.refused.contains(&name) {
            continue;
        }
        let made = ServiceName::new(&name)
            .map_err(|e| format!("{e:?}"))
            .and_then(|sn| {
                link.node()
                    .service_builder(&sn)
                    .event()
                    .open()
                    .map_err(|e| format!("{e:?}"))
            })
            .and_then(|svc| {
                svc.listener_builder()
                    .create()
                    .map_err(|e| format!("{e:?}"))
            });
        match made {
            Ok(l) => {
                locals.listeners.insert(name, l);
            }
            Err(e) => {
                eprintln!(
                    "link: no wake-up listener on event {name} ({e}): its local notifications \
                     cross only every discovery period"
                );
                locals.refused.insert(name);
            }
        }
    }
}

fn fd_of<S: iceoryx2::service::Service>(l: &Listener<S>) -> i32
where
    Listener<S>: FileDescriptorBased,
{
    // SAFETY: the fd is only polled, never closed, and the listener outlives the poll.
    unsafe { l.file_descriptor().native_handle() }
}

/// `ppoll` on `fds` for at most `timeout`: the number readable (0 on timeout or EINTR).
fn wait_readable(fds: &mut [i32], timeout: Duration) -> usize {
    let mut pfds: Vec<libc::pollfd> = fds
        .iter()
        .map(|&fd| libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        })
        .collect();
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `pfds` holds `pfds.len()` valid entries and `ts` outlives the call.
    let rc = unsafe {
        libc::ppoll(
            pfds.as_mut_ptr(),
            pfds.len() as libc::nfds_t,
            &ts,
            std::ptr::null(),
        )
    };
    rc.max(0) as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mirrors admit every stack opener plus the link, on every service of `wire::topics`.
    #[test]
    fn the_mirror_qos_covers_every_stack_topic_and_the_link() {
        let m = MirrorQos::default();
        let all = stack_qos();
        assert!(all.iter().any(|(n, _)| *n == "plant/state"));
        assert!(all.iter().any(|(n, _)| *n == "process/ready"));
        for (name, q) in all {
            let q = with_room_for_link(&q);
            assert!(m.max_publishers >= q.max_publishers, "{name}");
            assert!(m.max_subscribers >= q.max_subscribers, "{name}");
            assert!(m.max_nodes >= q.max_nodes, "{name}");
            assert!(
                m.subscriber_max_buffer_size >= q.subscriber_max_buffer_size,
                "{name}"
            );
            assert!(
                m.subscriber_max_borrowed_samples >= q.subscriber_max_borrowed_samples,
                "{name}"
            );
            assert!(m.max_notifiers >= q.max_notifiers, "{name}");
            assert!(m.max_listeners >= q.max_listeners, "{name}");
        }
        // Today's figures (the branch's hand-copied values, now derived).
        assert_eq!(
            m,
            MirrorQos {
                max_publishers: 5,
                max_subscribers: 5,
                max_nodes: 9,
                subscriber_max_buffer_size: wire::topic::MAX_BUFFER,
                subscriber_max_borrowed_samples: 2,
                max_notifiers: 5,
                max_listeners: 6,
            }
        );
    }
}
