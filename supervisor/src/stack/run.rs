//! One run of the stack in its run directory, in the order of the module doc: the config, the
//! ports, the children and the watchdog ([`run_in`]); readiness and START; the supervisor's
//! loop ([`Stack::watch`]); the wait for the safe state after a failure; STOP and reaping;
//! the timing reports and the summary.

use super::bus::{drain_all, Bus};
use super::emit::Emitter;
use super::namespace::RunDir;
use super::procs::{reap, spawn, Proc};
use super::{
    collect, gaps, lag, lockstep_placement, safe_state_wait_ns, sleep_ms, verbose_gaps, watchdog,
    EventKind, LaunchError, RunOptions, RunOutcome, PROCESSES, STOP_SIGNAL,
};
use msgs::config::{ClockMode, Config};
use rt_shell::clock::mono_ns;
use rt_shell::ipc::IpcError;
use rt_shell::stats::ProcessReport;
use sim::summary::{RunSummary, SimSummary, TimingSummary};
use std::sync::atomic::Ordering;
use wire::messages::{control_kind, process_id};
use wire::BusMessage;

/// A launched stack: the watchdog, what the supervisor collects, the children and the ports
/// (in this order, the order they are dropped in), and when the first loop died.
struct Stack {
    dog: Option<watchdog::Watchdog>,
    col: collect::Collector,
    procs: Vec<Proc>,
    bus: Bus,
    first_death: Option<u64>,
}

/// How the supervisor's loop ended.
struct Watched {
    end_ns: u64,
    failure: Option<String>,
    failure_mono_ns: Option<u64>,
    /// The reason the STOP event gives.
    reason: String,
}

/// The clock of one turn of the supervisor's loop.
#[derive(Clone, Copy)]
struct Turn {
    now: u64,
    prev_iter: u64,
    start_ns: u64,
    timeout_ns: u64,
}

/// Writes the configuration the children read (for lockstep, [`lockstep_placement`]'s).
fn write_config(run: &RunDir, opts: &RunOptions) -> Result<(), LaunchError> {
    let cfg = &opts.cfg;
    let for_children = if opts.clock == ClockMode::Lockstep {
        let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get());
        lockstep_placement(cfg, ncpu)
    } else {
        cfg.clone()
    };
    std::fs::write(run.config_file(), for_children.to_toml()).map_err(|e| {
        LaunchError::Setup(format!("cannot write {}: {e}", run.config_file().display()))
    })
}

/// Spawns the loops in [`PROCESSES`] order; the first that cannot start is the failure, and no
/// later one is spawned.
fn spawn_all(run: &RunDir, opts: &RunOptions, em: &mut Emitter) -> (Vec<Proc>, Option<String>) {
    let mut procs: Vec<Proc> = Vec::new();
    let mut failure: Option<String> = None;
    for name in PROCESSES {
        match spawn(run, opts, name) {
            Ok(child) => {
                em.event(EventKind::Spawned {
                    process: name,
                    pid: child.id(),
                });
                procs.push(Proc {
                    name,
                    child,
                    status: None,
                });
            }
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
    }
    (procs, failure)
}

/// Records what the watchdog thread saw: the SAFE it sent (as a *supervisor/control* message and
/// an event) and when the first loop died.
fn take_deaths(
    dog: Option<&watchdog::Watchdog>,
    first_death: &mut Option<u64>,
    col: &mut collect::Collector,
    em: &mut Emitter,
) {
    let Some(d) = dog else { return };
    for death in d.deaths() {
        first_death.get_or_insert(death.mono_ns);
        if let Some(c) = death.safe {
            col.safety.safe_sent = true;
            em.message(death.mono_ns, &BusMessage::Control(c));
            em.event(EventKind::SafeSent {
                process: death.process,
            });
        }
    }
}

pub(super) fn run_in(
    run: &RunDir,
    opts: &RunOptions,
    em: &mut Emitter,
) -> Result<RunOutcome, LaunchError> {
    let cfg = &opts.cfg;
    write_config(run, opts)?;
    em.event(EventKind::Launch {
        prefix: run.ns.prefix.clone(),
        clock: opts.clock.name().into(),
    });
    let bus = Bus::open(run)?;
    let (procs, mut failure) = spawn_all(run, opts, em);
    let col = collect::Collector::new(cfg, opts.clock, opts.trace.as_deref())
        .map_err(|e| LaunchError::Setup(e.to_string()))?;
    // The watchdog thread: SAFE to the plant the moment a loop dies.
    let dog = if failure.is_none() {
        let children: Vec<(&'static str, u32)> =
            procs.iter().map(|p| (p.name, p.child.id())).collect();
        match watchdog::Watchdog::start(&run.ns, &children, cfg.realtime.supervisor) {
            Ok(d) => Some(d),
            Err(e) => {
                failure = Some(e.to_string());
                None
            }
        }
    } else {
        None
    };
    let mut st = Stack {
        dog,
        col,
        procs,
        bus,
        first_death: None,
    };
    let mut failure_mono_ns: Option<u64> = None;
    if failure.is_none() {
        failure = st.wait_ready(cfg, em)?;
    }
    let mut start_ns = mono_ns();
    let mut end_ns = start_ns;
    if failure.is_none() {
        eprintln!(
            "supervisor: run {} ({} clock): plant, inner_loop, outer_loop ready",
            run.ns.prefix,
            opts.clock.name()
        );
        start_ns = st.start(opts, em)?;
        let w = st.watch(opts, start_ns, em)?;
        end_ns = w.end_ns;
        failure = w.failure;
        failure_mono_ns = w.failure_mono_ns;
        let mut reason = w.reason;
        if let Some(f) = &failure {
            em.event(EventKind::Failure { message: f.clone() });
            reason = f.clone();
            st.await_safe_state(opts, em)?;
        }
        em.event(EventKind::Stop { reason });
    }
    st.stop(em)?;
    let timing = st.timing(run, em);
    if let Some(r) = em.rec.as_deref_mut() {
        r.timing(&timing);
    }
    let Stack {
        dog,
        mut col,
        procs: _procs,
        bus,
        mut first_death,
    } = st;
    drop(bus);
    take_deaths(dog.as_ref(), &mut first_death, &mut col, em);
    drop(dog);
    let safety = col.safety;
    let gap_summary = col.gap_summary.clone();
    let (metrics, rows, traced) = col.finish();
    if let Err(e) = traced {
        em.event(EventKind::Warning {
            message: e.to_string(),
        });
    }
    let wall_s = end_ns.saturating_sub(start_ns) as f64 / 1e9;
    let summary = RunSummary {
        sim: SimSummary::new(cfg, rows, wall_s, metrics),
        clock: opts.clock.name(),
        safety,
        gaps: gap_summary,
        timing,
        failure,
        failure_mono_ns,
        start_mono_ns: start_ns,
    };
    Ok(RunOutcome { summary })
}

impl Stack {
    /// Readiness: waits for the three `process/ready` messages; returns the failure (a child
    /// exited, a signal, `realtime.startup_timeout_ms`), if any.
    fn wait_ready(&mut self, cfg: &Config, em: &mut Emitter) -> Result<Option<String>, IpcError> {
        let mut failure: Option<String> = None;
        let mut ready = [false; 3];
        let deadline = mono_ns() + cfg.realtime.startup_timeout_ms as u64 * 1_000_000;
        while failure.is_none() && !ready.iter().all(|r| *r) {
            while let Some(r) = self.bus.ready.receive()? {
                let i = match r.process {
                    process_id::PLANT => 0,
                    process_id::INNER => 1,
                    process_id::OUTER => 2,
                    _ => continue,
                };
                if !ready[i] {
                    ready[i] = true;
                    em.event(EventKind::Ready {
                        process: PROCESSES[i],
                        priority: r.priority,
                        mlocked: r.mlocked != 0,
                    });
                }
            }
            if let Some(f) = reap(&mut self.procs, em, false) {
                failure = Some(format!("{f} before it was ready"));
            } else if STOP_SIGNAL.load(Ordering::SeqCst) {
                failure = Some("interrupted before start".into());
            } else if mono_ns() > deadline {
                let missing: Vec<&str> = (0..3)
                    .filter(|&i| !ready[i])
                    .map(|i| PROCESSES[i])
                    .collect();
                failure = Some(format!(
                    "{} not ready after realtime.startup_timeout_ms = {} ms",
                    missing.join(", "),
                    cfg.realtime.startup_timeout_ms
                ));
            } else {
                sleep_ms(1);
            }
        }
        Ok(failure)
    }

    /// Publishes START with the common start time, 20 ms from now, and returns it.
    fn start(&mut self, opts: &RunOptions, em: &mut Emitter) -> Result<u64, IpcError> {
        let cfg = &opts.cfg;
        let start_ns = mono_ns() + 20_000_000;
        let sent = self.bus.control(control_kind::START, start_ns)?;
        em.message(mono_ns(), &sent);
        em.event(EventKind::Start {
            start_mono_ns: start_ns,
        });
        self.col.last_seen = [start_ns; 3];
        if opts.clock == ClockMode::Realtime {
            self.col.lag = Some(lag::LagMonitor::new(
                start_ns,
                cfg.rates.plant_period_ns() as f64,
                cfg.realtime.max_lag_ms as u64 * 1_000_000,
            ));
        }
        Ok(start_ns)
    }

    /// The supervisor's loop, every millisecond until the plant's last tick or a failure.
    fn watch(
        &mut self,
        opts: &RunOptions,
        start_ns: u64,
        em: &mut Emitter,
    ) -> Result<Watched, IpcError> {
        let cfg = &opts.cfg;
        let mut failure: Option<String> = None;
        let mut overrun_said = false;
        let timeout_ns = cfg.realtime.heartbeat_timeout_ms as u64 * 1_000_000;
        let mut reason = String::from("the plant ran its last tick");
        let mut acked = 0;
        let mut prev_iter = mono_ns();
        // The supervisor's own loop turns every millisecond: a longer turn (it was stopped or
        // starved) is a gap of its own, an event like the loops' ones.
        let self_gap_ns = (cfg.realtime.gap_event_ms as u64 + 1) * 1_000_000;
        loop {
            let iter_start = mono_ns();
            let turn = iter_start.saturating_sub(prev_iter);
            if opts.clock == ClockMode::Realtime && turn > self_gap_ns {
                self.own_gap(prev_iter, iter_start, turn, em);
            }
            take_deaths(self.dog.as_ref(), &mut self.first_death, &mut self.col, em);
            drain_all(&self.bus, &mut self.col, em)?;
            if let Some(g) = self.col.gaps.as_mut() {
                if iter_start.saturating_sub(prev_iter) < timeout_ns / 4 {
                    for i in g.silent(iter_start).collect::<Vec<_>>() {
                        if verbose_gaps() {
                            eprintln!("supervisor: {} silent", PROCESSES[i]);
                        }
                    }
                }
            }
            if opts.clock == ClockMode::Lockstep && self.col.truths_seen > acked {
                acked = self.col.truths_seen;
                self.bus.progress(acked)?;
            }
            let now = mono_ns();
            if self.col.finished() {
                return Ok(Watched {
                    end_ns: now,
                    failure,
                    failure_mono_ns: None,
                    reason,
                });
            }
            if let (Some(o), false) = (self.col.overrun, overrun_said) {
                overrun_said = true;
                let msg = lag::overrun_message(cfg.rates.plant_hz, &o, cfg.realtime.max_lag_ms);
                if cfg.realtime.allow_lag {
                    em.event(EventKind::Warning {
                        message: format!("{msg}; running on (realtime.allow_lag)"),
                    });
                } else {
                    failure = Some(msg);
                }
            }
            let t = Turn {
                now,
                prev_iter,
                start_ns,
                timeout_ns,
            };
            let check = if failure.is_some() {
                None
            } else {
                self.health(cfg, t, &mut reason, em)
            };
            if check.is_some() {
                failure = check;
            }
            if failure.is_some() {
                take_deaths(self.dog.as_ref(), &mut self.first_death, &mut self.col, em);
                let failure_mono_ns = Some(self.first_death.map_or(now, |d| d.min(now)));
                return Ok(Watched {
                    end_ns: now,
                    failure,
                    failure_mono_ns,
                    reason,
                });
            }
            prev_iter = iter_start;
            sleep_ms(1);
        }
    }

    /// A turn of the supervisor's loop of `turn` ns, from `prev_iter` to `iter_start`: a gap
    /// of process `supervisor`.
    fn own_gap(&mut self, prev_iter: u64, iter_start: u64, turn: u64, em: &mut Emitter) {
        let g = gaps::Gap {
            process: "supervisor",
            kind: gaps::GapKind::Period,
            start_mono_ns: prev_iter,
            duration_ms: turn as f64 / 1e6,
            state_seq: self.col.truths_seen,
            detected_mono_ns: Some(iter_start),
        };
        self.col.gap_summary.add(&g);
        em.event(EventKind::of_gap(&g));
    }

    /// The checks of one turn, in order: a child exited, the state diverged, a signal (then
    /// `reason` is "interrupted"), a silent child; the first that fails is the failure.
    fn health(
        &mut self,
        cfg: &Config,
        t: Turn,
        reason: &mut String,
        em: &mut Emitter,
    ) -> Option<String> {
        if let Some(f) = reap(&mut self.procs, em, false) {
            Some(f)
        } else if let Some((_, d)) = &self.col.diverged {
            Some(d.clone())
        } else if STOP_SIGNAL.load(Ordering::SeqCst) {
            *reason = "interrupted".into();
            Some("interrupted by a signal".into())
        } else if t.now > t.start_ns && t.now.saturating_sub(t.prev_iter) < t.timeout_ns / 4 {
            // (An iteration that comes late means the supervisor itself was starved of CPU;
            // ages measured across it say nothing about the children.)
            self.silence(cfg, t)
        } else {
            None
        }
    }

    /// The heartbeat check: a child whose newest message is older than
    /// `realtime.heartbeat_timeout_ms`.
    fn silence(&self, cfg: &Config, t: Turn) -> Option<String> {
        let (now, start_ns, timeout_ns) = (t.now, t.start_ns, t.timeout_ns);
        let col = &self.col;
        let age = |i: usize| now.saturating_sub(col.last_seen[i].max(start_ns));
        let oldest = (0..3).min_by_key(|&i| col.last_seen[i]).unwrap_or(0);
        // The silence is blamed on the first process of the chain plant → velocity
        // loop → position loop that has been silent for half the bound: a loop waits
        // for the one before it (the position loop holds while the velocity loop is
        // silent, both wait for the plant), so a stopped velocity loop silences the
        // position loop a few ms before its own last message is that old.
        (age(oldest) > timeout_ns).then(|| {
            let culprit = (0..3).find(|&i| age(i) > timeout_ns / 2).unwrap_or(oldest);
            format!(
                "{} stopped sending: no message for {} ms (realtime.heartbeat_timeout_ms = {})",
                PROCESSES[culprit],
                age(culprit) / 1_000_000,
                cfg.realtime.heartbeat_timeout_ms
            )
        })
    }

    /// Realtime: show that the plant went to its safe state (it does so by itself when the
    /// torque stops) before stopping it; bounded wait.
    fn await_safe_state(&mut self, opts: &RunOptions, em: &mut Emitter) -> Result<(), IpcError> {
        let plant_alive = self
            .procs
            .iter()
            .any(|p| p.name == "plant" && p.status.is_none());
        if opts.clock == ClockMode::Realtime && plant_alive && self.col.diverged.is_none() {
            let wait_ns = safe_state_wait_ns(&opts.cfg);
            let until = mono_ns() + wait_ns;
            let before = self.col.safety.safe_state_ticks;
            while mono_ns() < until && !self.col.finished() {
                drain_all(&self.bus, &mut self.col, em)?;
                if self.col.safety.safe_state_ticks > before {
                    em.event(EventKind::SafeState);
                    break;
                }
                sleep_ms(1);
            }
        }
        Ok(())
    }

    /// Stop and reap: the exits that follow are expected, the watchdog must not act on them.
    /// STOP, then every child reaped (SIGKILL after 3 s), then the last messages drained.
    fn stop(&mut self, em: &mut Emitter) -> Result<(), IpcError> {
        if let Some(d) = &self.dog {
            d.disarm();
        }
        let sent = self.bus.control(control_kind::STOP, 0)?;
        em.message(mono_ns(), &sent);
        let until = mono_ns() + 3_000_000_000;
        while self.procs.iter().any(|p| p.status.is_none()) && mono_ns() < until {
            drain_all(&self.bus, &mut self.col, em)?;
            reap(&mut self.procs, em, true);
            sleep_ms(1);
        }
        for p in self.procs.iter_mut().filter(|p| p.status.is_none()) {
            em.event(EventKind::Warning {
                message: format!("{} did not stop within 3 s; killed", p.name),
            });
            let _ = p.child.kill();
            if let Ok(s) = p.child.wait() {
                p.status = Some(s);
            }
        }
        drain_all(&self.bus, &mut self.col, em)
    }

    /// The loops' timing reports and what the supervisor itself received, lost and rejected.
    fn timing(&self, run: &RunDir, em: &mut Emitter) -> TimingSummary {
        let (bus, col) = (&self.bus, &self.col);
        let mut timing = TimingSummary::default();
        for (name, slot) in [
            ("plant", &mut timing.plant),
            ("inner_loop", &mut timing.inner_loop),
            ("outer_loop", &mut timing.outer_loop),
        ] {
            let path = run.report_file(name);
            if path.exists() {
                match ProcessReport::read(&path) {
                    Ok(r) => *slot = Some(r),
                    Err(e) => em.event(EventKind::Warning {
                        message: e.to_string(),
                    }),
                }
            }
        }
        timing.end_to_end = timing.plant.as_ref().and_then(|p| p.end_to_end);
        timing.supervisor_received = col.received.clone();
        timing.plant_lag_max_ms = col.lag.map(|l| l.worst_ns() as f64 / 1e6);
        timing.supervisor_lost = col.lost.clone();
        for rx in &bus.recorded {
            timing
                .supervisor_rejected_non_finite
                .insert(rx.topic().to_string(), rx.rejected());
        }
        let lost: u64 = col.lost.values().sum();
        if lost > 0 {
            em.event(EventKind::Warning {
                message: format!("the supervisor missed {lost} messages (its queues overflowed)"),
            });
        }
        timing
    }
}
