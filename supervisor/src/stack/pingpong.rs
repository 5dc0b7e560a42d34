//! The bare iceoryx2 round trip the stack's end-to-end latency is compared with: one process
//! publishes + notifies, the other wakes on the event (ppoll, like `inner_loop`), receives and
//! answers the same way; the first wakes (ppoll on the listener, like `plant`) and receives.
//! Paced at a fixed period with absolute deadlines, as the plant is, both sides at the same
//! SCHED_FIFO priority. Payload: a [`PlantState`] (the size of the stack's state message).

use super::namespace::RunDir;
use super::LaunchError;
use rt_shell::clock::{mono_ns, PeriodicTimer};
use rt_shell::ipc::{wait_readable, IpcError, Namespace, Rx, Tx};
use rt_shell::rt::{self, RtInForce, RtRequest};
use rt_shell::stats::{DurationHistogram, Percentiles};
use serde::Serialize;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use wire::messages::{Header, PlantState};
use wire::{Origin, Topic};

/// Topic of the ping (a benchmark's, outside the registry).
pub const PING: &Topic<PlantState> = &Topic::new("bench/ping", Origin::Supervisor);
/// Topic of the pong.
pub const PONG: &Topic<PlantState> = &Topic::new("bench/pong", Origin::Supervisor);

/// What the ping-pong measured.
#[derive(Debug, Clone, Serialize)]
pub struct PingPongReport {
    /// Round trips measured (after the warm-up).
    pub rounds: u64,
    /// Pace, Hz.
    pub rate_hz: f64,
    /// Round-trip time.
    pub rtt: Percentiles,
    /// One way: from the ping's publication to the pong side running on it (woken by its
    /// listener, as `inner_loop` is by *plant/state*), stamped by the pong side on the same
    /// CLOCK_MONOTONIC. What the inner loop's wake-up latency is compared with.
    pub one_way: Percentiles,
    /// Priority in force on the ping side.
    pub rt: RtInForce,
    /// Round trips that got no answer within one period.
    pub timeouts: u64,
}

fn ipc(e: IpcError) -> LaunchError {
    LaunchError::Ipc(e)
}

/// The echo side (run in its own process by `supervisor bench pong`): answers every ping until
/// a ping with `state_seq == u64::MAX`.
pub fn pong(ns: &Namespace, priority: u8) -> Result<(), IpcError> {
    let node = ns.node("pong")?;
    let rx = Rx::<PlantState>::new(&node, PING, 16, true)?;
    let mut tx = Tx::<PlantState>::new(&node, PONG)?;
    rt::apply(
        "pong",
        RtRequest {
            priority,
            cpu: None,
            mlockall: true,
        },
    );
    let fd = rx.fd().expect("created with a listener");
    let mut done = false;
    while !done {
        // As `inner_loop` waits: one ppoll, then drain the listener that was notified.
        if wait_readable(&[fd], None) {
            rx.drain_events()?;
        }
        let woke = mono_ns();
        while let Some(mut m) = rx.receive()? {
            if m.header.state_seq == u64::MAX {
                done = true;
            } else {
                // The answer carries when this side ran on the ping.
                m.header.publish_mono_ns = woke;
                tx.send(m)?;
            }
        }
    }
    Ok(())
}

/// Runs `rounds` paced round trips against a `pong` child spawned from `exe` (the supervisor
/// binary, `bench pong`), both at SCHED_FIFO `priority`, in a thread of this process.
pub fn ping_pong(
    exe: &Path,
    priority: u8,
    rate_hz: f64,
    rounds: u64,
    warmup: u64,
) -> Result<PingPongReport, LaunchError> {
    for e in super::namespace::clean_stale_runs() {
        eprintln!("supervisor: {e:?}");
    }
    let run = RunDir::create().map_err(|e| LaunchError::Setup(e.to_string()))?;
    // The ping side runs in its own thread (ports are not Send, so they are made there) so that
    // only that thread gets the real-time priority.
    let result = std::thread::scope(|s| {
        s.spawn(|| ping_pong_in(&run, exe, priority, rate_hz, rounds, warmup))
            .join()
            .unwrap_or_else(|_| Err(LaunchError::Setup("the ping thread panicked".into())))
    });
    run.remove();
    result
}

fn ping_pong_in(
    run: &RunDir,
    exe: &Path,
    priority: u8,
    rate_hz: f64,
    rounds: u64,
    warmup: u64,
) -> Result<PingPongReport, LaunchError> {
    let ns = run.ns.clone();
    let node = ns.node("ping").map_err(ipc)?;
    // Create both services before the child opens them.
    let mut tx = Tx::<PlantState>::new(&node, PING).map_err(ipc)?;
    let rx = Rx::<PlantState>::new(&node, PONG, 16, true).map_err(ipc)?;
    let mut cmd = Command::new(exe);
    cmd.args(["bench", "pong", "--namespace", &ns.prefix, "--root"])
        .arg(&ns.root)
        .args(["--priority", &priority.to_string()])
        .stdin(Stdio::null())
        .process_group(0);
    super::die_with_supervisor(&mut cmd);
    let mut child = cmd.spawn().map_err(|e| {
        LaunchError::Setup(format!("cannot start {} bench pong: {e}", exe.display()))
    })?;
    let report = (|| -> Result<PingPongReport, LaunchError> {
        let in_force = rt::apply(
            "ping",
            RtRequest {
                priority,
                cpu: None,
                mlockall: false,
            },
        );
        let fd = rx.fd().expect("created with a listener");
        // Wait until the pong side is connected (its subscriber receives our pings).
        let t_end = mono_ns() + 5_000_000_000;
        loop {
            tx.send(PlantState::default()).map_err(ipc)?;
            wait_readable(&[fd], Some(10_000_000));
            rx.drain_events().map_err(ipc)?;
            let mut got = false;
            while rx.receive().map_err(ipc)?.is_some() {
                got = true;
            }
            if got {
                break;
            }
            if mono_ns() > t_end {
                return Err(LaunchError::Setup("the pong process never answered".into()));
            }
        }
        let period_ns = (1e9 / rate_hz).round() as u64;
        let mut timer = PeriodicTimer::new(mono_ns() + 10_000_000, period_ns);
        let mut rtt = DurationHistogram::new();
        let mut one_way = DurationHistogram::new();
        let mut timeouts = 0;
        for i in 0..(warmup + rounds) {
            timer.wait();
            let t0 = mono_ns();
            tx.send(PlantState {
                header: Header {
                    seq: i,
                    state_seq: i,
                    publish_mono_ns: t0,
                    ..Header::default()
                },
                ..PlantState::default()
            })
            .map_err(ipc)?;
            let until = timer.next_deadline_ns().saturating_sub(period_ns / 10);
            let mut answered = false;
            while !answered {
                rx.drain_events().map_err(ipc)?;
                while let Some(m) = rx.receive().map_err(ipc)? {
                    if m.header.state_seq == i {
                        answered = true;
                        if i >= warmup {
                            rtt.record(mono_ns() - t0);
                            one_way.record(m.header.publish_mono_ns.saturating_sub(t0));
                        }
                    }
                }
                let now = mono_ns();
                if answered || now >= until {
                    break;
                }
                wait_readable(&[fd], Some(until - now));
            }
            if !answered && i >= warmup {
                timeouts += 1;
            }
        }
        let mut stop = PlantState::default();
        stop.header.state_seq = u64::MAX;
        tx.send(stop).map_err(ipc)?;
        Ok(PingPongReport {
            rounds,
            rate_hz,
            rtt: rtt.percentiles(),
            one_way: one_way.percentiles(),
            rt: in_force,
            timeouts,
        })
    })();
    let t_end = mono_ns() + 3_000_000_000;
    loop {
        if let Ok(Some(_)) = child.try_wait() {
            break;
        }
        if mono_ns() > t_end {
            let _ = child.kill();
            let _ = child.wait();
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    drop(rx);
    drop(tx);
    drop(node);
    report
}
