//! The live view: every recorded channel served to the Foxglove app over the Foxglove WebSocket
//! protocol (the Foxglove SDK's server), while `supervisor run` / `sim` record or while `replay
//! play` streams a log.
//!
//! Theory of operation. [`LiveServer::start`] binds the address (port 0 picks a free one),
//! starts the SDK's server on a tokio runtime of its own (one worker thread, normal priority)
//! and advertises one SDK channel per [`ChannelSpec`]: the same topic, schema (name, encoding,
//! FileDescriptorSet) and message encoding as the MCAP channel, so what the app decodes live is
//! byte for byte what the log holds.
//!
//! The recorder feeds it through [`feed`]: its writer thread, after writing a message to the
//! file, offers the same bytes to a [`LiveFeed`]; the feed copies them into a bounded queue
//! ([`LIVE_QUEUE_CAPACITY`]) only when some viewer is subscribed to that channel, and when the
//! queue is full it drops the message and counts it ([`LiveStats::dropped`]). It never waits,
//! so a slow or dead viewer can neither block the writer nor make the recorder drop a message.
//! A forwarding thread ([`LiveForwarder`]) takes the queue and hands each message to the SDK,
//! whose own per-viewer queue drops the oldest messages of a viewer that does not keep up.
//! Both live threads run at nice [`LIVE_NICE`], below the writer, so on a busy machine the
//! live view is what waits. The real-time loops are separate processes and never see any of
//! this.
//!
//! The server listens behind a front door ([`legacy`]) that relays each viewer to it and also
//! admits clients of the protocol's older name, `foxglove.websocket.v1` (the SDK negotiates
//! only `foxglove.sdk.v1`).
//!
//! `replay play --live` calls [`LiveServer::log`] from its own pacing loop (no recorder there)
//! and passes a [`ServerListener`] so that the app's play, pause, speed and seek controls reach
//! the player (`playback_time_range` + the SDK's PlaybackControl capability).

pub mod addr;
pub mod legacy;

pub use addr::{parse_addr, AddrError, DEFAULT_ADDR};

use crossbeam::channel::{self, Receiver, RecvTimeoutError, Sender, TrySendError};
use foxglove::websocket::{Capability, PlaybackState, ServerListener};
use foxglove::{
    ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer,
    WebSocketServerHandle,
};
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Messages the queue between the recorder's writer thread and the forwarding thread holds.
pub const LIVE_QUEUE_CAPACITY: usize = 1 << 14;
/// Nice value of the live threads (forwarding, WebSocket server): below the recorder.
pub const LIVE_NICE: libc::c_int = 10;
/// How long stopping the server waits for the viewers' connections to close.
const SHUTDOWN_GRACE: Duration = Duration::from_millis(500);
/// How often the forwarding thread counts the viewers.
const VIEWER_POLL: Duration = Duration::from_millis(100);
/// Messages the SDK queues per viewer before it drops that viewer's oldest ones.
pub const VIEWER_BACKLOG: usize = 1 << 13;

/// One channel as it is written to the MCAP file.
#[derive(Debug, Clone)]
pub struct ChannelSpec {
    /// The MCAP channel id (the key messages are offered with).
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding (`protobuf`).
    pub message_encoding: String,
    /// Schema name (`wmr.PlantState`, `foxglove.SceneUpdate`, …).
    pub schema_name: String,
    /// Schema encoding (`protobuf`).
    pub schema_encoding: String,
    /// Schema data (a FileDescriptorSet).
    pub schema_data: Vec<u8>,
}

/// Why the live server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address could not be bound (in use, not an address of this machine, no permission).
    #[error("--live: cannot listen on {addr}: {detail}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// Why.
        detail: String,
    },
    /// The runtime or a thread could not be created, or a channel was refused.
    #[error("--live: {0}")]
    Start(String),
}

/// What the live side did, for the end-of-run line.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LiveStats {
    /// Messages handed to the SDK (each goes to every viewer subscribed to its channel).
    pub forwarded: u64,
    /// Messages the live queue dropped because it was full (never a recorded message).
    pub dropped: u64,
    /// The most viewers connected at once.
    pub max_viewers: usize,
}

/// Playback control for `replay play --live`: the app's requests go to `listener`; the
/// server advertises `[start_ns, end_ns]` as the data's time range.
pub struct Playback {
    /// Answers the app's play/pause/speed/seek requests.
    pub listener: Arc<dyn ServerListener>,
    /// Log time of the first message, ns.
    pub start_ns: u64,
    /// Log time of the last message, ns.
    pub end_ns: u64,
}

/// A running Foxglove WebSocket server with one channel per recorded channel.
pub struct LiveServer {
    handle: Option<WebSocketServerHandle>,
    runtime: Option<tokio::runtime::Runtime>,
    _context: Arc<Context>,
    channels: BTreeMap<u16, Arc<RawChannel>>,
    addr: SocketAddr,
}

impl LiveServer {
    /// Binds `addr` and advertises `channels`. `name` is what the app shows as the server.
    pub fn start(
        addr: SocketAddr,
        name: &str,
        channels: &[ChannelSpec],
        playback: Option<Playback>,
    ) -> Result<LiveServer, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove-ws")
            .on_thread_start(yield_to_the_recorder)
            .enable_all()
            .build()
            .map_err(|e| LiveError::Start(format!("cannot start the server's runtime: {e}")))?;
        // The front door on the user's address (it also admits the legacy subprotocol,
        // `legacy.rs`); the SDK's server behind it on a free loopback port.
        let front = runtime
            .block_on(tokio::net::TcpListener::bind(addr))
            .map_err(|e| LiveError::Bind {
                addr,
                detail: e.to_string(),
            })?;
        let bound = front
            .local_addr()
            .map_err(|e| LiveError::Start(format!("the bound address: {e}")))?;
        let loopback = match addr {
            SocketAddr::V4(_) => std::net::IpAddr::from(std::net::Ipv4Addr::LOCALHOST),
            SocketAddr::V6(_) => std::net::IpAddr::from(std::net::Ipv6Addr::LOCALHOST),
        };
        let context = Context::new();
        let mut server = WebSocketServer::new()
            .name(name)
            .bind(loopback.to_string(), 0)
            .message_backlog_size(VIEWER_BACKLOG)
            .context(&context);
        if let Some(p) = playback {
            server = server
                .capabilities([Capability::Time])
                .playback_time_range(p.start_ns, p.end_ns)
                .listener(p.listener);
        }
        // `start` spawns the server's tasks on the runtime it is awaited in.
        let handle = runtime.block_on(server.start()).map_err(|e| match e {
            foxglove::FoxgloveError::Bind(io) => LiveError::Bind {
                addr,
                detail: io.to_string(),
            },
            other => LiveError::Start(other.to_string()),
        })?;
        let backend = SocketAddr::new(loopback, handle.port());
        runtime.spawn(legacy::serve(front, backend));
        let mut by_id = BTreeMap::new();
        for c in channels {
            // A channel without a schema (schema id 0 in a foreign file) is advertised without.
            let schema = (!c.schema_name.is_empty()).then(|| {
                Schema::new(
                    c.schema_name.clone(),
                    c.schema_encoding.clone(),
                    c.schema_data.clone(),
                )
            });
            let ch = ChannelBuilder::new(c.topic.clone())
                .message_encoding(c.message_encoding.clone())
                .schema(schema)
                .context(&context)
                .build_raw()
                .map_err(|e| LiveError::Start(format!("channel {}: {e}", c.topic)))?;
            by_id.insert(c.id, ch);
        }
        Ok(LiveServer {
            handle: Some(handle),
            runtime: Some(runtime),
            _context: context,
            channels: by_id,
            addr: bound,
        })
    }

    /// The address it listens on (with the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// `ws://ADDR`, what to paste into the app's "Open connection".
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Viewers connected now.
    pub fn viewers(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Whether any viewer is subscribed to channel `id`.
    pub fn wanted(&self, id: u16) -> bool {
        self.channels.get(&id).is_some_and(|c| c.has_sinks())
    }

    /// Sends one message on channel `id` (an MCAP channel id) with its log time. Never blocks:
    /// the SDK queues it per subscribed viewer and drops a slow viewer's oldest messages.
    pub fn log(&self, id: u16, log_time_ns: u64, data: &[u8]) {
        if let Some(c) = self.channels.get(&id) {
            c.log_with_meta(
                data,
                PartialMetadata {
                    log_time: Some(log_time_ns),
                },
            );
        }
    }

    /// Tells the viewers the current log time (playback).
    pub fn broadcast_time(&self, log_time_ns: u64) {
        if let Some(h) = &self.handle {
            h.broadcast_time(log_time_ns);
        }
    }

    /// Tells the viewers the playback state changed (ended, looped).
    pub fn broadcast_playback_state(&self, state: PlaybackState) {
        if let Some(h) = &self.handle {
            h.broadcast_playback_state(state);
        }
    }

    /// Closes the connections and stops the server.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        for c in self.channels.values() {
            c.close();
        }
        if let (Some(h), Some(rt)) = (self.handle.take(), self.runtime.as_ref()) {
            // Viewers get a Close frame; one that does not read would hold the graceful
            // shutdown forever (the frame waits behind a full socket), so it is bounded.
            let done = h.stop();
            rt.block_on(async {
                let _ = tokio::time::timeout(SHUTDOWN_GRACE, done.wait()).await;
            });
        }
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_background();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// One message on its way from the recorder to the server.
struct LiveMsg {
    channel: u16,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The recorder's end of the live queue; see the module doc.
pub struct LiveFeed {
    tx: Sender<LiveMsg>,
    channels: BTreeMap<u16, Arc<RawChannel>>,
    dropped: Arc<AtomicU64>,
}

impl LiveFeed {
    /// Offers a message just written to the log on MCAP channel `id`. Copies it only when a
    /// viewer is subscribed to the channel; drops and counts it when the queue is full. Never
    /// blocks.
    pub fn offer(&self, id: u16, log_time_ns: u64, data: &[u8]) {
        if !self.channels.get(&id).is_some_and(|c| c.has_sinks()) {
            return;
        }
        let m = LiveMsg {
            channel: id,
            log_time_ns,
            data: data.to_vec(),
        };
        match self.tx.try_send(m) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
            // The forwarder is gone (it only ends after the feed): nothing to do.
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

/// The forwarding thread, owner of the server; [`LiveForwarder::finish`] stops both.
pub struct LiveForwarder {
    thread: Option<JoinHandle<LiveStats>>,
    addr: SocketAddr,
}

impl LiveForwarder {
    /// The address the server listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Waits for the feed to be dropped and the queue to drain, stops the server, and returns
    /// what was forwarded.
    pub fn finish(mut self) -> LiveStats {
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_default()
    }
}

impl Drop for LiveForwarder {
    fn drop(&mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Splits `server` into the recorder's [`LiveFeed`] and the [`LiveForwarder`] thread that
/// owns the server. The thread ends when the feed is dropped.
pub fn feed(server: LiveServer) -> Result<(LiveFeed, LiveForwarder), LiveError> {
    let (tx, rx) = channel::bounded(LIVE_QUEUE_CAPACITY);
    let dropped = Arc::new(AtomicU64::new(0));
    let addr = server.addr();
    let channels = server.channels.clone();
    let d = dropped.clone();
    let thread = std::thread::Builder::new()
        .name("live-forward".into())
        .spawn(move || {
            yield_to_the_recorder();
            forward(server, rx, d)
        })
        .map_err(|e| LiveError::Start(format!("cannot start the forwarding thread: {e}")))?;
    Ok((
        LiveFeed {
            tx,
            channels,
            dropped,
        },
        LiveForwarder {
            thread: Some(thread),
            addr,
        },
    ))
}

/// The live threads run at nice [`LIVE_NICE`]: on a loaded machine the recorder's writer
/// (nice 0) gets the CPU first. Lowering one's own priority needs no permission; if the kernel
/// refuses anyway the thread runs on at its priority.
fn yield_to_the_recorder() {
    // SAFETY: gettid has no preconditions; setpriority on the calling thread's id changes
    // only this thread (Linux: nice is per thread).
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, LIVE_NICE);
    }
}

fn forward(server: LiveServer, rx: Receiver<LiveMsg>, dropped: Arc<AtomicU64>) -> LiveStats {
    let mut stats = LiveStats::default();
    let mut next_look = Instant::now();
    loop {
        match rx.recv_timeout(VIEWER_POLL) {
            Ok(m) => {
                server.log(m.channel, m.log_time_ns, &m.data);
                stats.forwarded += 1;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        // client_count takes a lock on the server's side: look now and then only.
        if Instant::now() >= next_look {
            next_look = Instant::now() + VIEWER_POLL;
            stats.max_viewers = stats.max_viewers.max(server.viewers());
        }
    }
    stats.max_viewers = stats.max_viewers.max(server.viewers());
    stats.dropped = dropped.load(Ordering::Relaxed);
    server.stop();
    stats
}
