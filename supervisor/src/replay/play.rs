//! `replay play`: republishes the recorded bus messages onto live iceoryx2 topics, paced by
//! their log times.
//!
//! The messages go out as the `msgs` payload types on the same service names as in a run
//! (`plant/state`, …), through [`rt_shell::ipc`] (same QoS as the stack, each send followed by a
//! notify on the paired event service), inside their own namespace: iceoryx2 prefix `<NS>_` and
//! root `$TMPDIR/wmr-replay/<NS>/iox`, so a live stack never sees them. A subscriber joins with
//! `Namespace { prefix: "<NS>_", root: $TMPDIR/wmr-replay/<NS>/iox }`. Only bus topics are
//! republished (the derived Foxglove topics and the events are not bus messages). A namespace
//! has one player at a time: `play` takes an exclusive lock (`flock`) on
//! `$TMPDIR/wmr-replay/<NS>.lock` before it touches anything, and a second `play` on the same
//! namespace refuses with a message naming the first one's pid. Files it did not create are
//! never removed: at the start only the stale resources of dead nodes (a player that was
//! killed) go, the iceoryx2 way; at the end (or on SIGINT / SIGTERM) its own ports and node are
//! dropped, and the namespace's remaining files only when no live node (a subscriber) is left.

use super::{load, ReplayError};
use crate::bus::BusMessage;
use msgs::messages::{
    Control, InnerStatus, OuterStatus, PlantState, PlantTruth, VelocityRef, WheelTorque,
};
use msgs::topics;
use rt_shell::ipc::{Namespace, Tx};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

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

#[derive(Default)]
struct Pubs {
    plant_state: Option<Tx<PlantState>>,
    plant_truth: Option<Tx<PlantTruth>>,
    torque: Option<Tx<WheelTorque>>,
    inner_status: Option<Tx<InnerStatus>>,
    velocity_ref: Option<Tx<VelocityRef>>,
    outer_status: Option<Tx<OuterStatus>>,
    control: Option<Tx<Control>>,
}

fn ipc_err(e: rt_shell::ipc::IpcError) -> ReplayError {
    ReplayError::Other(format!("play: {e}"))
}

fn send<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static>(
    slot: &mut Option<Tx<T>>,
    node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    topic: &'static str,
    m: T,
) -> Result<(), ReplayError> {
    if slot.is_none() {
        *slot = Some(Tx::new(node, topic).map_err(ipc_err)?);
    }
    match slot {
        Some(tx) => tx.send(m).map_err(ipc_err),
        None => Ok(()),
    }
}

impl Pubs {
    fn send(
        &mut self,
        node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
        m: &BusMessage,
    ) -> Result<(), ReplayError> {
        let t = m.topic();
        match *m {
            BusMessage::PlantState(x) => send(&mut self.plant_state, node, t, x),
            BusMessage::PlantTruth(x) => send(&mut self.plant_truth, node, t, x),
            BusMessage::WheelTorque(x) => send(&mut self.torque, node, t, x),
            BusMessage::InnerStatus(x) => send(&mut self.inner_status, node, t, x),
            BusMessage::VelocityRef(x) => send(&mut self.velocity_ref, node, t, x),
            BusMessage::OuterStatus(x) => send(&mut self.outer_status, node, t, x),
            BusMessage::Control(x) => send(&mut self.control, node, t, x),
        }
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

/// Checks the options (usage errors).
pub fn validate(o: &PlayOptions) -> Result<(), String> {
    if !(o.rate.is_finite() && o.rate > 0.0) {
        return Err(format!("--rate must be a positive number, got {}", o.rate));
    }
    if o.namespace.is_empty()
        || o.namespace.len() > 40
        || !o
            .namespace
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-')
    {
        return Err(format!(
            "--namespace must be 1-40 letters, digits or '-', got {:?}",
            o.namespace
        ));
    }
    for t in &o.topics {
        if !topics::ALL.contains(&t.as_str()) {
            return Err(format!(
                "--topics: `{t}` is not a bus topic (one of {})",
                topics::ALL.join(", ")
            ));
        }
    }
    if let (Some(s), Some(e)) = (o.start_s, o.end_s) {
        if e <= s {
            return Err(format!("--end ({e}) must be after --start ({s})"));
        }
    }
    Ok(())
}

/// The exclusive right to one namespace (see the module doc); released on drop or death.
pub struct NamespaceLock {
    file: std::fs::File,
    path: PathBuf,
}

impl NamespaceLock {
    /// Takes the lock of namespace `name`, or says who holds it.
    pub fn acquire(name: &str) -> Result<NamespaceLock, ReplayError> {
        use std::io::{Read, Seek, Write};
        use std::os::unix::fs::MetadataExt;
        use std::os::unix::io::AsRawFd;
        let base = std::env::temp_dir().join("wmr-replay");
        std::fs::create_dir_all(&base).map_err(|e| ReplayError::Output {
            path: base.clone(),
            detail: e.to_string(),
        })?;
        let path = base.join(format!("{name}.lock"));
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(|e| ReplayError::Output {
                    path: path.clone(),
                    detail: e.to_string(),
                })?;
            // SAFETY: flock on an fd this function owns.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Err(ReplayError::Other(format!(
                    "namespace {name:?} is in use by another `supervisor replay play` (pid {});                      wait for it to end or choose another with --namespace",
                    holder.trim()
                )));
            }
            // The file may have been removed (and a new one locked) by a player that just ended:
            // then this lock is on a dead inode; start again.
            let same = match (file.metadata(), std::fs::metadata(&path)) {
                (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                _ => false,
            };
            if !same {
                continue;
            }
            let _ = file.set_len(0);
            let _ = file.rewind();
            let _ = write!(file, "{}", std::process::id());
            return Ok(NamespaceLock { file, path });
        }
    }
}

impl Drop for NamespaceLock {
    fn drop(&mut self) {
        // Unlink while still holding the lock (then release it by closing), and
        // `$TMPDIR/wmr-replay` itself when no other namespace is in it.
        let _ = std::fs::remove_file(&self.path);
        if let Some(base) = self.path.parent() {
            let _ = std::fs::remove_dir(base);
        }
        let _ = &self.file;
    }
}

/// Plays `input` with `o` (already [`validate`]d).
pub fn play(input: &Path, o: &PlayOptions) -> Result<Played, ReplayError> {
    validate(o).map_err(ReplayError::Other)?;
    let keep = |t: &str| o.topics.is_empty() || o.topics.iter().any(|x| x == t);
    let log = load(input, "load", keep)?;
    if let Some(p) = log.outcome.problem_line(input) {
        eprintln!("supervisor: warning: {p}; playing what could be read");
    }
    let first = log.bus.iter().map(|(t, _)| *t).min().unwrap_or(0);
    let rel = |t: u64| t.saturating_sub(first) as f64 * 1e-9;
    let window: Vec<(f64, BusMessage)> = log
        .bus
        .iter()
        .map(|(t, m)| (rel(*t), *m))
        .filter(|(t, _)| o.start_s.is_none_or(|s| *t >= s) && o.end_s.is_none_or(|e| *t <= e))
        .collect();
    if window.is_empty() {
        return Err(ReplayError::Other(format!(
            "{}: no bus message in the selected topics and time window",
            input.display()
        )));
    }
    let t0 = window[0].0;
    let span_s = window[window.len() - 1].0 - t0;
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
    let result = (|| {
        let node = ns.node("replay_play").map_err(ipc_err)?;
        let mut pubs = Pubs::default();
        let mut played = Played {
            span_s,
            prefix: ns.prefix.clone(),
            root: ns.root.clone(),
            ..Default::default()
        };
        let pb = if std::io::stderr().is_terminal() {
            let pb = indicatif::ProgressBar::new(window.len() as u64);
            if let Ok(s) = indicatif::ProgressStyle::with_template(
                "play [{bar:40}] {pos}/{len} messages ({elapsed})",
            ) {
                pb.set_style(s.progress_chars("=> "));
            }
            pb
        } else {
            indicatif::ProgressBar::hidden()
        };
        'passes: loop {
            let started = Instant::now();
            pb.set_position(0);
            for (i, (t, m)) in window.iter().enumerate() {
                if STOP.load(Ordering::Relaxed) {
                    played.interrupted = true;
                    break 'passes;
                }
                let due = Duration::from_secs_f64((t - t0) / o.rate);
                let now = started.elapsed();
                if due > now + Duration::from_micros(200) {
                    std::thread::sleep(due - now);
                }
                pubs.send(&node, m)?;
                played.messages += 1;
                if i % 256 == 0 {
                    pb.set_position(i as u64);
                }
            }
            played.passes += 1;
            if !o.looped {
                break;
            }
        }
        pb.finish_and_clear();
        drop(pubs);
        drop(node);
        Ok(played)
    })();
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
