//! The supervisor's watchdog thread: it puts the plant in its safe state the moment a loop dies.
//!
//! Theory of operation. After spawning the loops, the supervisor opens a pidfd on each
//! (`pidfd_open(2)`: readable when the process has exited, no polling, no signal handler) and
//! hands them to this thread, which runs at its own SCHED_FIFO priority
//! (`realtime.supervisor.priority`, default 60: below the loops, above everything else) and
//! blocks in `ppoll` on them. When one becomes readable while the watchdog is armed, the thread
//! publishes SAFE on *supervisor/control* (its own iceoryx2 node and publisher: the topic has two
//! publishers, this one and the supervisor's main thread), which the plant reads at its next tick
//! and latches (`plant::watchdog::TorqueWatchdog::latch_safe`): its safe state without waiting for
//! the torque timeout. It then reports the death to the main thread, which names the process and
//! stops the run. The main thread disarms it before it publishes STOP, so the normal exits at the
//! end of a run send nothing. The thread never spins: one `ppoll` with a 20 ms timeout per turn
//! (to notice [`Watchdog`] being dropped), and a pidfd that has fired is no longer polled.

use crate::stack::LaunchError;
use crossbeam::channel::{bounded, unbounded, Receiver};
use msgs::config::LoopRt;
use rt_shell::clock::mono_ns;
use rt_shell::ipc::{wait_readable, Namespace, Tx};
use rt_shell::rt::{self, RtInForce, RtRequest};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use wire::messages::{control_kind, Control, Header};
use wire::topics;

/// A loop that died while the watchdog was armed (or not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Death {
    /// Process name.
    pub process: &'static str,
    /// When the watchdog saw it, CLOCK_MONOTONIC ns.
    pub mono_ns: u64,
    /// The SAFE message sent to the plant because of it (None: disarmed, or already sent).
    pub safe: Option<Control>,
}

/// The running watchdog thread.
pub struct Watchdog {
    armed: Arc<AtomicBool>,
    quit: Arc<AtomicBool>,
    deaths: Receiver<Death>,
    handle: Option<JoinHandle<()>>,
    /// The real-time set-up the thread got.
    pub rt: RtInForce,
}

/// A pidfd, closed when dropped: on every path, including the errors of [`Watchdog::start`].
fn pidfd_open(pid: u32) -> Option<OwnedFd> {
    // SAFETY: pidfd_open takes a pid and flags and returns a new fd or −1; no memory is passed.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    // SAFETY: a non-negative return is a new descriptor that nothing else owns.
    (fd >= 0).then(|| unsafe { OwnedFd::from_raw_fd(fd as i32) })
}

impl Watchdog {
    /// Starts the thread on the children `(name, pid)` (at most 4), in namespace `ns`, armed.
    pub fn start(
        ns: &Namespace,
        children: &[(&'static str, u32)],
        rt_req: LoopRt,
    ) -> Result<Watchdog, LaunchError> {
        let mut watched = Vec::new();
        for &(name, pid) in children.iter().take(4) {
            let fd = pidfd_open(pid).ok_or_else(|| {
                LaunchError::Setup(format!(
                    "pidfd_open({pid}) for {name}: {}",
                    std::io::Error::last_os_error()
                ))
            })?;
            watched.push((name, fd));
        }
        let armed = Arc::new(AtomicBool::new(true));
        let quit = Arc::new(AtomicBool::new(false));
        let (death_tx, deaths) = unbounded();
        let (ready_tx, ready_rx) = bounded::<Result<RtInForce, String>>(1);
        let ns = ns.clone();
        let (a, q) = (armed.clone(), quit.clone());
        let handle = std::thread::Builder::new()
            .name("watchdog".into())
            .spawn(move || {
                let in_force = rt::apply("supervisor watchdog", RtRequest::of(&rt_req, false));
                let ports = ns.node("supervisor_watchdog").and_then(|node| {
                    Tx::<Control>::new(&node, topics::SUPERVISOR_CONTROL).map(|tx| (node, tx))
                });
                let (_node, mut tx) = match ports {
                    Ok(p) => {
                        let _ = ready_tx.send(Ok(in_force));
                        p
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e.to_string()));
                        return;
                    }
                };
                let (names, mut owned): (Vec<&'static str>, Vec<Option<OwnedFd>>) =
                    watched.into_iter().map(|(n, fd)| (n, Some(fd))).unzip();
                let mut sent = false;
                while !q.load(Ordering::SeqCst) {
                    // poll ignores fd −1: a fired pidfd is closed and no longer polled.
                    let fds: Vec<i32> = owned
                        .iter()
                        .map(|f| f.as_ref().map_or(-1, |f| f.as_raw_fd()))
                        .collect();
                    if !wait_readable(&fds, Some(20_000_000)) {
                        continue;
                    }
                    for (i, &fd) in fds.iter().enumerate() {
                        if fd < 0 || !wait_readable(&[fd], Some(0)) {
                            continue;
                        }
                        let now = mono_ns();
                        // A fired pidfd stays readable: close it.
                        owned[i] = None;
                        let mut safe = None;
                        if a.load(Ordering::SeqCst) && !sent {
                            let c = Control {
                                header: Header {
                                    seq: tx.sent,
                                    publish_mono_ns: mono_ns(),
                                    ..Header::default()
                                },
                                kind: control_kind::SAFE,
                                _pad: 0,
                                start_mono_ns: 0,
                            };
                            if tx.send(c).is_ok() {
                                sent = true;
                                safe = Some(c);
                            }
                        }
                        let _ = death_tx.send(Death {
                            process: names[i],
                            mono_ns: now,
                            safe,
                        });
                    }
                }
            })
            .map_err(|e| LaunchError::Setup(format!("cannot start the watchdog thread: {e}")))?;
        let rt = match ready_rx.recv() {
            Ok(Ok(rt)) => rt,
            Ok(Err(e)) => {
                let _ = handle.join();
                return Err(LaunchError::Setup(format!("watchdog thread: {e}")));
            }
            Err(_) => {
                let _ = handle.join();
                return Err(LaunchError::Setup(
                    "the watchdog thread died at start".into(),
                ));
            }
        };
        Ok(Watchdog {
            armed,
            quit,
            deaths,
            handle: Some(handle),
            rt,
        })
    }

    /// From now on a death sends nothing to the plant (the run is stopping by itself).
    pub fn disarm(&self) {
        self.armed.store(false, Ordering::SeqCst);
    }

    /// The deaths seen since the last call.
    pub fn deaths(&self) -> Vec<Death> {
        self.deaths.try_iter().collect()
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.quit.store(true, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pidfds this process holds now.
    fn pidfds() -> usize {
        std::fs::read_dir("/proc/self/fd")
            .unwrap()
            .flatten()
            .filter(|e| {
                std::fs::read_link(e.path()).is_ok_and(|l| l.to_string_lossy().contains("pidfd"))
            })
            .count()
    }

    /// Before: the pidfds opened before a failing `pidfd_open` were never closed.
    #[test]
    fn a_failed_start_closes_every_pidfd_it_opened() {
        let ns = Namespace {
            prefix: "wmr_watchdog_test_".into(),
            root: std::env::temp_dir(),
        };
        let me = std::process::id();
        let before = pidfds();
        for _ in 0..3 {
            // Three good pids, then one that cannot exist (above the kernel's pid_max).
            let e = Watchdog::start(
                &ns,
                &[("a", me), ("b", me), ("c", me), ("gone", 1 << 30)],
                LoopRt::default(),
            );
            assert!(matches!(e, Err(LaunchError::Setup(ref m)) if m.contains("gone")));
        }
        assert_eq!(pidfds(), before, "pidfds leaked");
    }
}
