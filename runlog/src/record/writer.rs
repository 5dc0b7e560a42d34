//! [`Recorder`], the threaded recorder: a bounded queue (and, realtime, an event lane) in
//! front, the [`McapLog`] in the `mcap-writer` thread behind it, which closes a chunk at least
//! every [`FLUSH_PERIOD`].

use super::{
    McapLog, RecordError, RecordOptions, RecordStats, TimeBase, EVENT_LANE_CAPACITY, FLUSH_PERIOD,
};
use crate::live::LiveForwarder;
use crossbeam::channel::{self, Sender, TrySendError};
use msgs::config::Config;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;
use wire::BusMessage;

/// CPU time the calling thread has used, s.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        0.0
    }
}

pub(super) enum Cmd {
    Bus(u64, BusMessage),
    Event(u64, String, String),
    Metadata(String, BTreeMap<String, String>),
    /// Test hook: the writer says it has stopped, then waits until the gate's sender is
    /// dropped.
    Stall(Sender<()>, channel::Receiver<()>),
}

/// The threaded recorder: queue in front, [`McapLog`] in a writer thread behind.
pub struct Recorder {
    tx: Option<Sender<Cmd>>,
    /// Realtime only: events and metadata, apart from the bus messages, so that a full bus
    /// queue never blocks the supervisor's event path.
    ev_tx: Option<Sender<Cmd>>,
    events_dropped: Arc<AtomicU64>,
    thread: Option<JoinHandle<Result<RecordStats, RecordError>>>,
    live: Option<LiveForwarder>,
    queue_full: Arc<AtomicU64>,
    pub(super) time_base: TimeBase,
    lossless: bool,
    path: PathBuf,
}

impl Recorder {
    /// Creates the file (errors here are reported synchronously) and starts the writer thread.
    pub fn create(path: &Path, cfg: &Config, opts: RecordOptions) -> Result<Recorder, RecordError> {
        let mut log = McapLog::create(path, cfg, &opts)?;
        let live = match opts.live {
            Some(addr) => {
                let name = format!("wmr-dob supervisor {} ({})", opts.source, path.display());
                let started =
                    crate::live::LiveServer::start(addr, &name, log.channel_specs(), None)
                        .and_then(crate::live::feed);
                match started {
                    Ok((feed, forwarder)) => {
                        log.set_live(feed);
                        Some(forwarder)
                    }
                    Err(e) => {
                        // Nothing was recorded: leave no half-written file behind.
                        drop(log);
                        let _ = std::fs::remove_file(path);
                        return Err(e.into());
                    }
                }
            }
            None => None,
        };
        let (tx, rx) = channel::bounded::<Cmd>(opts.queue_capacity.max(1));
        // A lossless recorder keeps one lane: the file's order is the producer's, so the same
        // sim writes the same bytes.
        let (ev_tx, ev_rx) = if opts.lossless {
            (None, channel::never())
        } else {
            let (t, r) = channel::bounded::<Cmd>(EVENT_LANE_CAPACITY);
            (Some(t), r)
        };
        let queue_full = Arc::new(AtomicU64::new(0));
        let events_dropped = Arc::new(AtomicU64::new(0));
        let (qf, ed) = (queue_full.clone(), events_dropped.clone());
        let started = Instant::now();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_loop(log, rx, ev_rx, opts.lossless, qf, ed, started))
            .map_err(|source| RecordError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Recorder {
            tx: Some(tx),
            ev_tx,
            events_dropped,
            thread: Some(thread),
            live,
            queue_full,
            time_base: opts.time_base,
            lossless: opts.lossless,
            path: path.to_path_buf(),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The time base of this recording.
    pub fn time_base(&self) -> TimeBase {
        self.time_base
    }

    /// Where the live server listens (`--live`), with the port it was given.
    pub fn live_addr(&self) -> Option<SocketAddr> {
        self.live.as_ref().map(|l| l.addr())
    }

    /// Bus messages dropped so far because the queue was full.
    pub fn queue_full(&self) -> u64 {
        self.queue_full.load(Ordering::Relaxed)
    }

    /// Events and metadata dropped so far because the event lane was full.
    pub fn events_dropped(&self) -> u64 {
        self.events_dropped.load(Ordering::Relaxed)
    }

    pub(super) fn send(&self, cmd: Cmd, may_drop: bool) {
        let Some(tx) = &self.tx else { return };
        if may_drop && !self.lossless {
            if let Err(TrySendError::Full(_)) = tx.try_send(cmd) {
                self.queue_full.fetch_add(1, Ordering::Relaxed);
            }
        } else if let Some(ev) = &self.ev_tx {
            // Realtime: the event lane, never waiting on a full bus queue or a stalled writer.
            if let Err(TrySendError::Full(_)) = ev.try_send(cmd) {
                self.events_dropped.fetch_add(1, Ordering::Relaxed);
            }
        } else {
            // Lossless: wait for room. Disconnected means the writer failed; `finish` says why.
            let _ = tx.send(cmd);
        }
    }

    /// Test hook: stops the writer until the returned sender is dropped, so that a test can
    /// fill the queues.
    #[doc(hidden)]
    pub fn stall_writer(&self) -> Sender<()> {
        let (gate, wait) = channel::bounded(0);
        let (stopped, is_stopped) = channel::bounded(1);
        if let Some(tx) = &self.tx {
            if tx.send(Cmd::Stall(stopped, wait)).is_ok() {
                let _ = is_stopped.recv();
            }
        }
        gate
    }

    /// Queues a bus message received at `receive_mono_ns` (CLOCK_MONOTONIC; ignored by a
    /// [`TimeBase::Sim`] recording). Never blocks a realtime recorder.
    pub fn message(&mut self, receive_mono_ns: u64, m: &BusMessage) {
        let t = self.time_base.log_time(receive_mono_ns, &m.header());
        self.send(Cmd::Bus(t, *m), true);
    }

    /// Queues a supervisor event at log time `log_time_ns`. Never blocks a realtime recorder:
    /// events have their own lane, and a full one is counted ([`EVENTS_DROPPED_KEY`]).
    pub fn event_at(&mut self, log_time_ns: u64, kind: &str, detail: &str) {
        self.send(Cmd::Event(log_time_ns, kind.into(), detail.into()), false);
    }

    /// Queues a metadata record (e.g. [`META_TIMING`]), on the event lane like an event.
    pub fn metadata(&mut self, name: &str, map: BTreeMap<String, String>) {
        self.send(Cmd::Metadata(name.into(), map), false);
    }

    /// Drains the queue, writes `drops`, summary and index, joins the writer, then stops the
    /// live server (after the last message was offered to it).
    pub fn finish(mut self) -> Result<RecordStats, RecordError> {
        self.tx.take();
        self.ev_tx.take();
        let result = match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            _ => Err(RecordError::WriterDied),
        };
        let live = self.live.take().map(LiveForwarder::finish);
        result.map(|stats| RecordStats { live, ..stats })
    }
}

/// The writer thread: takes commands off the bus queue and the event lane, writes them, closes
/// a chunk at least every [`FLUSH_PERIOD`], and at the end (both lanes closed) writes `drops`,
/// summary and index with the loss counters `qf` (queue full) and `ed` (events dropped).
fn write_loop(
    mut log: McapLog,
    rx: channel::Receiver<Cmd>,
    ev_rx: channel::Receiver<Cmd>,
    lossless: bool,
    qf: Arc<AtomicU64>,
    ed: Arc<AtomicU64>,
    started: Instant,
) -> Result<RecordStats, RecordError> {
    let (mut rx, mut ev_rx) = (rx, ev_rx);
    let mut open = if lossless { 1 } else { 2 };
    let mut deadline = Instant::now() + FLUSH_PERIOD;
    while open > 0 {
        let wait = deadline.saturating_duration_since(Instant::now());
        let cmd = channel::select! {
            recv(ev_rx) -> m => m.map_err(|_| {
                ev_rx = channel::never();
                open -= 1;
            }),
            recv(rx) -> m => m.map_err(|_| {
                rx = channel::never();
                open -= 1;
            }),
            default(wait) => Err(()),
        };
        match cmd {
            Ok(Cmd::Bus(t, m)) => log.bus(t, &m)?,
            Ok(Cmd::Event(t, k, d)) => log.event(t, &k, &d)?,
            Ok(Cmd::Metadata(n, map)) => log.metadata(&n, map)?,
            Ok(Cmd::Stall(stopped, gate)) => {
                let _ = stopped.send(());
                let _ = gate.recv();
            }
            Err(()) => {}
        }
        if Instant::now() >= deadline {
            log.flush_chunk()?;
            deadline = Instant::now() + FLUSH_PERIOD;
        }
    }
    let mut stats = log.finish(qf.load(Ordering::Relaxed), ed.load(Ordering::Relaxed))?;
    stats.writer_cpu_s = thread_cpu_s();
    stats.wall_s = started.elapsed().as_secs_f64();
    Ok(stats)
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx.take();
        self.ev_tx.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::{EVENTS_DROPPED_KEY, META_DROPS};
    use super::*;
    use std::time::Duration;

    /// A scratch log `wmr-<name>-<pid>.mcap` in the temporary directory, and the options of a
    /// sim-time recording (`lossless`, a queue of `queue_capacity`) by a test.
    pub(in crate::record) fn test_recording(
        name: &str,
        lossless: bool,
        queue_capacity: usize,
    ) -> (std::path::PathBuf, RecordOptions) {
        let path = std::env::temp_dir().join(format!("wmr-{name}-{}.mcap", std::process::id()));
        let opts = RecordOptions {
            time_base: TimeBase::Sim,
            lossless,
            source: "test".into(),
            extra: BTreeMap::new(),
            queue_capacity,
            live: None,
        };
        (path, opts)
    }

    /// The loss path: a realtime recorder whose queue is full drops instead of blocking, and
    /// every drop is counted, in its statistics (what `supervisor run` prints) and in the log's
    /// `drops` metadata, with written + dropped = offered.
    #[test]
    fn a_full_queue_drops_and_counts_every_message() {
        let (path, opts) = test_recording("drops", false, 2);
        let mut rec = Recorder::create(&path, &Config::default(), opts).unwrap();
        let offered = 200_000u64;
        for seq in 0..offered {
            let mut s = wire::messages::PlantState::default();
            s.header.seq = seq;
            s.header.sim_time_s = seq as f64 * 1e-3;
            rec.message(0, &BusMessage::PlantState(s));
        }
        let dropped_live = rec.queue_full();
        let stats = rec.finish().unwrap();
        let info = crate::replay::info::info(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(
            stats.queue_full > 0,
            "nothing was dropped: the test proves nothing"
        );
        assert_eq!(stats.queue_full, dropped_live);
        let written: u64 = info
            .topics
            .iter()
            .filter(|t| t.topic == "plant/state")
            .map(|t| t.messages)
            .sum();
        assert_eq!(
            written + stats.queue_full,
            offered,
            "a message is unaccounted for"
        );
        assert_eq!(
            info.metadata[META_DROPS]["recorder_queue_full"],
            stats.queue_full.to_string()
        );
    }

    /// The supervisor's event path never waits on the recorder: with the writer stopped and
    /// the bus queue full, events and metadata still return at once, on their own lane; when
    /// that lane is full too, each drop is counted and lands in the log's `drops`.
    #[test]
    fn events_never_block_on_a_full_queue_or_a_stopped_writer() {
        let (path, opts) = test_recording("evlane", false, 4);
        let mut rec = Recorder::create(&path, &Config::default(), opts).unwrap();
        let gate = rec.stall_writer();
        let (done_tx, done_rx) = channel::bounded(1);
        let sender = std::thread::spawn(move || {
            for seq in 0..50u64 {
                let mut s = wire::messages::PlantState::default();
                s.header.seq = seq;
                rec.message(seq, &BusMessage::PlantState(s));
            }
            for i in 0..EVENT_LANE_CAPACITY as u64 + 10 {
                rec.event_at(i, "test", "an event");
            }
            done_tx.send(()).unwrap();
            rec
        });
        // Before the lane, the first event blocked here for as long as the writer was stopped.
        let returned = done_rx.recv_timeout(Duration::from_secs(60));
        drop(gate);
        let rec = sender.join().unwrap();
        assert!(returned.is_ok(), "event_at blocked on a stopped writer");
        assert_eq!(rec.queue_full(), 46, "the bus queue held 4 of 50");
        assert_eq!(
            rec.events_dropped(),
            10,
            "the event lane held {EVENT_LANE_CAPACITY}"
        );
        let st = rec.finish().unwrap();
        assert_eq!(st.events_dropped, 10);
        let info = crate::replay::info::info(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(info.metadata[META_DROPS][EVENTS_DROPPED_KEY], "10");
        assert_eq!(
            info.events.iter().filter(|e| e.kind == "test").count(),
            EVENT_LANE_CAPACITY,
            "every event the lane took is in the log"
        );
    }
}
