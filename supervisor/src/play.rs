//! `replay play`: republishes the recorded bus messages onto live iceoryx2 topics, paced by
//! their log times, and with `--live` streams every recorded channel to the Foxglove app.
//!
//! The pacing is [`crate::playhead::Playhead`] (pure): messages go out in log-time order, each
//! when the playhead reaches it, at `--rate`. With `--live ADDR` a Foxglove WebSocket server
//! ([`runlog::live::LiveServer`]) advertises the log's channels as recorded (topic, schema,
//! encoding; all of them, or those of `--topics`) and gets each message as it is played, with its
//! log time; the server offers the app the SDK's playback control over the window's time
//! range, so play, pause, speed and seek in the app move the playhead, and it broadcasts the
//! current log time. At the end of the window a `--live` player stays up, ended (the app can
//! seek back or play again) until Ctrl-C; `--loop` starts over instead.
//!
//! The messages go out as the `msgs` payload types on the same service names as in a run
//! (`plant/state`, …), through [`rt_shell::ipc`] (same QoS as the stack, each send followed by a
//! notify on the paired event service), inside their own namespace: iceoryx2 prefix `<NS>_` and
//! root `$TMPDIR/wmr-replay/<NS>/iox`, so a live stack never sees them. A subscriber joins with
//! `Namespace { prefix: "<NS>_", root: $TMPDIR/wmr-replay/<NS>/iox }`. Only bus topics are
//! republished there (the derived Foxglove topics and the events are not bus messages). A namespace
//! has one player at a time: `play` takes an exclusive lock (`flock`) on
//! `$TMPDIR/wmr-replay/<NS>.lock` before it touches anything, and a second `play` on the same
//! namespace refuses with a message naming the first one's pid. Files it did not create are
//! never removed: at the start only the stale resources of dead nodes (a player that was
//! killed) go, the iceoryx2 way; at the end (or on SIGINT / SIGTERM) its own ports and node are
//! dropped, and the namespace's remaining files only when no live node (a subscriber) is left.

use crate::playhead::{Playhead, Request, Status};
use foxglove::websocket::{
    PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus, ServerListener,
};
use rt_shell::ipc::{Namespace, Tx};
use runlog::live::{ChannelSpec, LiveServer, Playback};
use runlog::record::mono_now_ns;
use runlog::replay::read::{Flow, Item, ScanOutcome};
use runlog::replay::{scan_decoding, ReplayError};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;
use wire::{topics, BusMessage, BusPayload, WithPayload};

/// The player never sleeps longer than this at once, so Ctrl-C and the app's requests act
/// promptly.
const POLL: Duration = Duration::from_millis(10);
/// The current log time goes to the app at most this often (wall time), ns.
const TIME_BROADCAST_NS: u64 = 20_000_000;

/// What to play.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Speed factor: 2 = twice as fast as recorded (> 0).
    pub rate: f64,
    /// Start again from the beginning at the end, until interrupted.
    pub looped: bool,
    /// Only these topics (all bus topics when empty).
    pub topics: Vec<String>,
    /// Skip messages before this many seconds after the first message.
    pub start_s: Option<f64>,
    /// Stop after this many seconds after the first message.
    pub end_s: Option<f64>,
    /// Namespace name (letters, digits, `-`).
    pub namespace: String,
    /// Also stream every recorded channel to Foxglove on this address (`--live`).
    pub live: Option<SocketAddr>,
}

/// What was played.
#[derive(Debug, Clone, Default)]
pub struct Played {
    /// Messages published.
    pub messages: u64,
    /// Passes over the window.
    pub passes: u64,
    /// Span of the window, log time, s.
    pub span_s: f64,
    /// The iceoryx2 prefix used.
    pub prefix: String,
    /// The iceoryx2 root used.
    pub root: PathBuf,
    /// Stopped by a signal.
    pub interrupted: bool,
    /// The live server's address (`--live`).
    pub live: Option<SocketAddr>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// The namespace `play` uses for `name`.
pub fn namespace(name: &str) -> Namespace {
    let root = std::env::temp_dir()
        .join("wmr-replay")
        .join(name)
        .join("iox");
    Namespace {
        prefix: format!("{name}_"),
        root,
    }
}

type Node = iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>;

/// A publisher of one recorded topic, its payload type erased.
trait BusTx {
    /// Publishes `m` (a message of this topic) and notifies.
    fn send(&mut self, m: &BusMessage) -> Result<(), ReplayError>;
}

impl<T: BusPayload> BusTx for Tx<T> {
    fn send(&mut self, m: &BusMessage) -> Result<(), ReplayError> {
        match T::from_bus(m) {
            Some(x) => Tx::send(self, *x).map_err(ipc_err),
            None => Ok(()),
        }
    }
}

/// Opens the publisher of a message's topic.
struct OpenTx<'a>(&'a Node);

impl WithPayload for OpenTx<'_> {
    type Out = Result<Box<dyn BusTx>, ReplayError>;
    fn apply<T: BusPayload>(self, _: &T) -> Self::Out {
        Ok(Box::new(Tx::new(self.0, T::TOPIC).map_err(ipc_err)?))
    }
}

/// The player's publishers, one per topic played, each opened with its first message.
#[derive(Default)]
struct Pubs(HashMap<&'static str, Box<dyn BusTx>>);

fn ipc_err(e: rt_shell::ipc::IpcError) -> ReplayError {
    ReplayError::Other(format!("play: {e}"))
}

impl Pubs {
    fn send(&mut self, node: &Node, m: &BusMessage) -> Result<(), ReplayError> {
        let tx = match self.0.entry(m.topic()) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(m.with_payload(OpenTx(node))?),
        };
        tx.send(m)
    }
}

/// Removes the namespace's shared memory and directory.
pub fn cleanup(ns: &Namespace) {
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(&ns.prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    if let Some(dir) = ns.root.parent() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Why [`validate`] refused the options (a usage error, exit 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlayOptionsError {
    /// `--rate` is not a positive finite number.
    #[error("--rate must be a positive number, got {0}")]
    Rate(f64),
    /// `--namespace` is empty, too long or has a character other than letters, digits, `-`.
    #[error("--namespace must be 1-40 letters, digits or '-', got {0:?}")]
    Namespace(String),
    /// `--namespace` has the form of a run's namespace, whose clean-up could take it.
    #[error(
        "--namespace {0:?} has the form of a `supervisor run` namespace (wmr<pid>x<n>); \
         choose another"
    )]
    RunNamespace(String),
    /// A `--topics` entry that is neither a bus topic nor (with `--live`) a derived one.
    #[error("--topics: `{0}` is not a recorded topic (one of {all}, {derived})",
        all = topics::ALL.join(", "),
        derived = runlog::record::DERIVED_TOPICS.join(", "))]
    NotRecorded(String),
    /// A `--topics` entry that is not a bus topic (without `--live`).
    #[error(
        "--topics: `{0}` is not a bus topic (one of {all}; the Foxglove topics play with --live)",
        all = topics::ALL.join(", ")
    )]
    NotBus(String),
    /// `--end` is not after `--start`.
    #[error("--end ({end}) must be after --start ({start})")]
    EndBeforeStart {
        /// `--start`, s.
        start: f64,
        /// `--end`, s.
        end: f64,
    },
}

/// Checks the options (usage errors).
pub fn validate(o: &PlayOptions) -> Result<(), PlayOptionsError> {
    if !(o.rate.is_finite() && o.rate > 0.0) {
        return Err(PlayOptionsError::Rate(o.rate));
    }
    if o.namespace.is_empty()
        || o.namespace.len() > 40
        || !o
            .namespace
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-')
    {
        return Err(PlayOptionsError::Namespace(o.namespace.clone()));
    }
    if crate::stack::namespace::pid_of(&format!("{}_", o.namespace)).is_some() {
        return Err(PlayOptionsError::RunNamespace(o.namespace.clone()));
    }
    for t in &o.topics {
        let derived = o.live.is_some() && runlog::record::DERIVED_TOPICS.contains(&t.as_str());
        if !topics::ALL.contains(&t.as_str()) && !derived {
            return Err(if o.live.is_some() {
                PlayOptionsError::NotRecorded(t.clone())
            } else {
                PlayOptionsError::NotBus(t.clone())
            });
        }
    }
    if let (Some(start), Some(end)) = (o.start_s, o.end_s) {
        if end <= start {
            return Err(PlayOptionsError::EndBeforeStart { start, end });
        }
    }
    Ok(())
}

/// The exclusive right to one namespace (see the module doc); released on drop or death.
pub struct NamespaceLock {
    lock: Option<crate::stack::namespace::OwnerLock>,
    base: PathBuf,
}

impl NamespaceLock {
    /// Takes the lock of namespace `name`, or says who holds it.
    pub fn acquire(name: &str) -> Result<NamespaceLock, ReplayError> {
        use crate::stack::namespace::{LockError, OwnerLock};
        let base = std::env::temp_dir().join("wmr-replay");
        std::fs::create_dir_all(&base).map_err(|e| ReplayError::Output {
            path: base.clone(),
            detail: e.to_string(),
        })?;
        let path = base.join(format!("{name}.lock"));
        match OwnerLock::try_take(&path) {
            Ok(l) => Ok(NamespaceLock {
                lock: Some(l),
                base,
            }),
            Err(LockError::Held(holder)) => Err(ReplayError::Other(format!(
                "namespace {name:?} is in use by another `supervisor replay play` (pid {holder}); \
                 wait for it to end or choose another with --namespace"
            ))),
            Err(LockError::Io(e)) => Err(ReplayError::Output {
                path,
                detail: e.to_string(),
            }),
        }
    }
}

impl Drop for NamespaceLock {
    fn drop(&mut self) {
        // The lock file first (unlinked while held), then `$TMPDIR/wmr-replay` itself when no
        // other namespace is in it.
        drop(self.lock.take());
        let _ = std::fs::remove_dir(&self.base);
    }
}

/// One message of the window: its log time, the bus message (bus topics) and where its
/// recorded bytes are (`--live`).
struct Entry {
    log_ns: u64,
    bus: Option<BusMessage>,
    live: Option<(u16, usize, usize)>,
}

/// What `play` sends: the messages in log-time order, their bytes, the channels.
struct Window {
    entries: Vec<Entry>,
    payload: Vec<u8>,
    specs: Vec<ChannelSpec>,
    outcome: ScanOutcome,
}

/// Reads the messages `o` selects: bus topics (decoded, for iceoryx2), and with `--live` every
/// channel's raw bytes; then the `--start/--end` window, sorted by log time.
fn load_window(input: &Path, o: &PlayOptions) -> Result<Window, ReplayError> {
    let live = o.live.is_some();
    let keep = |t: &str| {
        if o.topics.is_empty() {
            live || topics::ALL.contains(&t)
        } else {
            o.topics.iter().any(|x| x == t)
        }
    };
    let mut w = Window {
        entries: Vec::new(),
        payload: Vec::new(),
        specs: Vec::new(),
        outcome: ScanOutcome::default(),
    };
    w.outcome = scan_decoding(input, "load", |item| {
        match item {
            Item::Channel(c) if live && keep(&c.topic) => w.specs.push(ChannelSpec {
                id: c.id,
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                schema_name: c.schema_name.clone(),
                schema_encoding: c.schema_encoding.clone(),
                schema_data: c.schema_data.to_vec(),
            }),
            Item::Message {
                channel,
                header,
                data,
            } => {
                if !keep(&channel.topic) {
                    return Ok(Flow::Continue);
                }
                let bus = if topics::find(&channel.topic).is_some() {
                    let m = wire::decode_bus(&channel.schema_name, data)
                        .map_err(|e| (channel.topic.clone(), e.to_string()))?;
                    Some(m)
                } else {
                    None
                };
                let bytes = live.then(|| {
                    let at = w.payload.len();
                    w.payload.extend_from_slice(data);
                    (channel.id, at, data.len())
                });
                if bus.is_some() || bytes.is_some() {
                    w.entries.push(Entry {
                        log_ns: header.log_time,
                        bus,
                        live: bytes,
                    });
                }
            }
            _ => {}
        }
        Ok(Flow::Continue)
    })?;
    let first = w.entries.iter().map(|e| e.log_ns).min().unwrap_or(0);
    let rel = |t: u64| t.saturating_sub(first) as f64 * 1e-9;
    w.entries.retain(|e| {
        let t = rel(e.log_ns);
        o.start_s.is_none_or(|s| t >= s) && o.end_s.is_none_or(|end| t <= end)
    });
    w.entries.sort_by_key(|e| e.log_ns);
    Ok(w)
}

/// The app's playback requests, applied to the shared playhead.
struct AppControl {
    playhead: Arc<Mutex<Playhead>>,
}

fn lock(p: &Mutex<Playhead>) -> MutexGuard<'_, Playhead> {
    p.lock().unwrap_or_else(|e| e.into_inner())
}

fn playback_state(p: &Playhead, wall_ns: u64, did_seek: bool, id: Option<String>) -> PlaybackState {
    PlaybackState {
        status: match p.status() {
            Status::Playing => PlaybackStatus::Playing,
            Status::Paused => PlaybackStatus::Paused,
            Status::Ended => PlaybackStatus::Ended,
        },
        current_time: p.now(wall_ns),
        playback_speed: p.speed() as f32,
        did_seek,
        request_id: id,
    }
}

impl ServerListener for AppControl {
    fn on_playback_control_request(&self, r: PlaybackControlRequest) -> Option<PlaybackState> {
        let wall = mono_now_ns();
        let mut p = lock(&self.playhead);
        let seeked = p.request(
            Request {
                play: r.playback_command == PlaybackCommand::Play,
                speed: f64::from(r.playback_speed),
                seek_ns: r.seek_time,
            },
            wall,
        );
        Some(playback_state(&p, wall, seeked, Some(r.request_id)))
    }
}

/// Plays `input` with `o` (already [`validate`]d); `announce` gets the live server's address
/// before the first message goes out.
pub fn play(
    input: &Path,
    o: &PlayOptions,
    announce: impl FnOnce(SocketAddr),
) -> Result<Played, ReplayError> {
    validate(o).map_err(|e| ReplayError::Other(e.to_string()))?;
    let w = load_window(input, o)?;
    if let Some(p) = w.outcome.problem_line(input) {
        eprintln!("supervisor: warning: {p}; playing what could be read");
    }
    let (Some(first), Some(last)) = (w.entries.first(), w.entries.last()) else {
        return Err(ReplayError::Other(format!(
            "{}: no message in the selected topics and time window",
            input.display()
        )));
    };
    let (t0, t1) = (first.log_ns, last.log_ns);
    let span_s = t1.saturating_sub(t0) as f64 * 1e-9;
    let playhead = Arc::new(Mutex::new(Playhead::new(t0, t1, o.rate, mono_now_ns())));
    let server = start_server(input, o, &w, &playhead, t0, t1)?;
    let ns = namespace(&o.namespace);
    // One player per namespace; what a dead player left goes, a live subscriber's stays.
    let _lock = NamespaceLock::acquire(&o.namespace)?;
    crate::stack::namespace::remove_dead_nodes(&ns);
    std::fs::create_dir_all(&ns.root).map_err(|e| ReplayError::Output {
        path: ns.root.clone(),
        detail: e.to_string(),
    })?;
    STOP.store(false, Ordering::Relaxed);
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    let old_int =
        unsafe { libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t) };
    let old_term =
        unsafe { libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t) };
    if let Some(s) = &server {
        announce(s.addr());
    }
    let result = play_window(&w, o, &playhead, server.as_ref(), &ns, span_s);
    if let Some(s) = server {
        s.stop();
    }
    // SAFETY: restoring the previous dispositions.
    unsafe {
        libc::signal(libc::SIGINT, old_int);
        libc::signal(libc::SIGTERM, old_term);
    }
    // Our ports and node are gone; the rest is ours to remove only if nobody else is there.
    if crate::stack::namespace::live_nodes(&ns) == 0 {
        cleanup(&ns);
    }
    result
}

/// With `--live`, the Foxglove server of the window's channels, its playback control on
/// `playhead` over `t0`..`t1`.
fn start_server(
    input: &Path,
    o: &PlayOptions,
    w: &Window,
    playhead: &Arc<Mutex<Playhead>>,
    t0: u64,
    t1: u64,
) -> Result<Option<LiveServer>, ReplayError> {
    Ok(match o.live {
        Some(addr) => {
            let name = format!("wmr-dob supervisor replay play ({})", input.display());
            let control = Playback {
                listener: Arc::new(AppControl {
                    playhead: playhead.clone(),
                }),
                start_ns: t0,
                end_ns: t1,
            };
            Some(LiveServer::start(addr, &name, &w.specs, Some(control))?)
        }
        None => None,
    })
}

/// The progress bar of `n` messages on stderr when it is a terminal, else hidden.
fn progress_bar(n: usize) -> indicatif::ProgressBar {
    if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(n as u64);
        if let Ok(s) = indicatif::ProgressStyle::with_template(
            "play [{bar:40}] {pos}/{len} messages ({elapsed})",
        ) {
            pb.set_style(s.progress_chars("=> "));
        }
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Plays the window `w` on the namespace `ns` (a node of its own) until its end, or for
/// ever with `--loop` or `--live`, or until SIGINT / SIGTERM.
fn play_window(
    w: &Window,
    o: &PlayOptions,
    playhead: &Mutex<Playhead>,
    server: Option<&LiveServer>,
    ns: &Namespace,
    span_s: f64,
) -> Result<Played, ReplayError> {
    let node = ns.node("replay_play").map_err(ipc_err)?;
    let mut pubs = Pubs::default();
    let mut played = Played {
        span_s,
        prefix: ns.prefix.clone(),
        root: ns.root.clone(),
        live: server.map(|s| s.addr()),
        ..Default::default()
    };
    let n = w.entries.len();
    let pb = progress_bar(n);
    let mut i = 0usize;
    let mut time_sent_wall = 0u64;
    loop {
        if STOP.load(Ordering::Relaxed) {
            played.interrupted = true;
            break;
        }
        let wall = mono_now_ns();
        let (seek, wait, status) = {
            let mut p = lock(playhead);
            let seek = p.take_seek();
            let wait = w.entries.get(i).and_then(|e| p.wait_ns(e.log_ns, wall));
            (seek, wait, p.status())
        };
        if let Some(t) = seek {
            i = w.entries.partition_point(|e| e.log_ns < t);
            if let Some(s) = server {
                s.broadcast_time(t);
            }
            continue;
        }
        if i == n {
            if status == Status::Ended {
                std::thread::sleep(POLL);
                continue;
            }
            played.passes += 1;
            pb.set_position(n as u64);
            let mut p = lock(playhead);
            if o.looped {
                p.restart(wall);
            } else if server.is_some() {
                p.end(wall);
            } else {
                break;
            }
            if let Some(s) = server {
                s.broadcast_playback_state(playback_state(&p, wall, o.looped, None));
            }
            continue;
        }
        match wait {
            None => std::thread::sleep(POLL),
            Some(ns) if ns > 200_000 => {
                std::thread::sleep(Duration::from_nanos(ns).min(POLL));
            }
            Some(_) => {
                let e = &w.entries[i];
                if let Some(m) = &e.bus {
                    pubs.send(&node, m)?;
                }
                if let (Some(s), Some((ch, at, len))) = (server, e.live) {
                    if wall.saturating_sub(time_sent_wall) >= TIME_BROADCAST_NS {
                        s.broadcast_time(e.log_ns);
                        time_sent_wall = wall;
                    }
                    s.log(ch, e.log_ns, &w.payload[at..at + len]);
                }
                played.messages += 1;
                i += 1;
                if i.is_multiple_of(256) {
                    pb.set_position(i as u64);
                }
            }
        }
    }
    pb.finish_and_clear();
    drop(pubs);
    drop(node);
    Ok(played)
}
