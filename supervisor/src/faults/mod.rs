//! `supervisor faults`: a fault-injection campaign on the real binaries, judged on the target
//! machine (DESIGN "When time goes wrong"; STYLE 14: a fault is a test case).
//!
//! Theory of operation. The campaign runs the configured scenario once without a fault (the
//! reference), then once per case of [`plan::plan`]: each case is its own `supervisor run
//! --json --out DIR/<case>.mcap` child process (so that a SIGKILL of that supervisor does not
//! end the campaign), started with `WMR_VERBOSE=1` so that it prints its children's pids. The
//! campaign waits for the stack's START, injects the fault at its simulated time (SIGSTOP /
//! SIGCONT, SIGKILL, SIGUSR1 for NaN, a CPU load), waits for the run to end, reads its summary
//! and its log (*plant/truth*), and hands everything to [`judge::judge`], whose criteria are the
//! issue's pass criteria. The campaign process is a child subreaper (PR_SET_CHILD_SUBREAPER), so
//! the loops of a killed supervisor are re-parented to it and it can tell when they are gone.
//! Latencies are measured here with CLOCK_MONOTONIC, the clock every message is stamped with.
//!
//! Stalls of the host. On a shared VM the whole machine sometimes stops for 50–150 ms (measured:
//! every process of a run silent for 110 ms at the same instant, 10 s after the fault injected).
//! That is a fault of its own, not the one under test, and it can fail a case whose fault the
//! stack recovered from. [`judge::host_stalls`] finds them in the log: silences of the plant of
//! at least [`judge::HOST_STALL_MS`] that overlap no injection. A case spoilt by one (the
//! reference whenever it holds one, another case when it also failed) is run once more and judged
//! on its second attempt; the first is kept beside it ([`FirstAttempt`]) and the table says so.
//! A real failure fails twice.

pub mod emulate;
pub mod judge;
pub mod plan;

use judge::{
    host_stalls, judge, HostStall, Limits, Observed, RssGrowth, SupervisorKillFacts, TruthFact,
    Verdict, HOST_STALL_MS, INJECTION_MARGIN_MS,
};
use msgs::config::Config;
use msgs::topics;
use plan::{Case, Fault};
use rt_shell::clock::mono_ns;
use runlog::replay;
use serde::Serialize;
use sim::bus::BusMessage;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// How to run the campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    /// The `supervisor` executable to run each case with.
    pub supervisor: PathBuf,
    /// Configuration arguments passed to every `supervisor run` (`--config`, `--set`, …; not
    /// `--duration`, which comes from `cfg`).
    pub config_args: Vec<String>,
    /// The resolved configuration (for the limits and the duration).
    pub cfg: Config,
    /// The cases.
    pub cases: Vec<Case>,
    /// Where the logs and summaries go.
    pub out_dir: PathBuf,
}

/// The result of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// The case.
    pub case: Case,
    /// Its one-line label.
    pub label: String,
    /// The judgement.
    pub verdict: Verdict,
    /// Exit code of its `supervisor run` (None: killed).
    pub exit_code: Option<i32>,
    /// Its log.
    pub log: PathBuf,
    /// Wall time of the case, s.
    pub wall_s: f64,
    /// After a SIGKILL of the supervisor.
    pub supervisor_kill: Option<SupervisorKillFacts>,
    /// Stalls of the host in this attempt ([`judge::host_stalls`]).
    pub host_stalls: Vec<HostStall>,
    /// The plant's rate, Hz (to place a host stall's tick in time).
    pub plant_hz: u32,
    /// When this is a re-run: the first attempt, which a host stall spoilt.
    pub first_attempt: Option<FirstAttempt>,
    /// The soak's resident memory per process at its start and end.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rss: Vec<RssGrowth>,
}

/// A case's first attempt, kept when a stall of the host made the campaign run it again.
#[derive(Debug, Clone, Serialize)]
pub struct FirstAttempt {
    /// Its judgement.
    pub verdict: Verdict,
    /// The host's stalls in it.
    pub host_stalls: Vec<HostStall>,
    /// Its log (renamed `<case>.attempt1.mcap`; its summary and stderr likewise).
    pub log: PathBuf,
}

impl CaseResult {
    /// The host stalls of this attempt, one phrase: "plant silent 110.2 ms at t = 15.05 s, …".
    pub fn host_stall_text(&self, stalls: &[HostStall]) -> String {
        stalls
            .iter()
            .map(|h| {
                format!(
                    "plant silent {:.1} ms at t = {:.2} s",
                    h.ms,
                    h.tick as f64 / self.plant_hz.max(1) as f64
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Whether a stall of the host spoilt this attempt, so that the campaign runs the case once
    /// more: the reference run whenever the host stalled (every case is compared with it), any
    /// other case when it failed and the host stalled.
    pub fn spoilt_by_host(&self) -> bool {
        !self.host_stalls.is_empty() && (self.case.fault == Fault::Clean || !self.verdict.pass)
    }
}

/// The whole campaign.
#[derive(Debug, Clone, Serialize)]
pub struct Campaign {
    /// Scenario, controller, duration.
    pub scenario: String,
    /// Controller kind.
    pub controller: String,
    /// `controller.outer_mode` (`crab` by default).
    pub outer_mode: String,
    /// `controller.law`: the position law that ran.
    pub law: String,
    /// `robot.torque_limit_nm`, if any.
    pub torque_limit_nm: Option<f64>,
    /// Run length of each case, s.
    pub duration_s: f64,
    /// The load generator used by the load case.
    pub load_tool: String,
    /// Every case, in order.
    pub cases: Vec<CaseResult>,
    /// Cases that passed.
    pub passed: usize,
    /// Cases that failed.
    pub failed: usize,
}

/// Why the campaign could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// A case could not be started.
    #[error("{0}")]
    Setup(String),
}

fn become_subreaper() {
    // SAFETY: prctl with PR_SET_CHILD_SUBREAPER and an integer flag has no memory effects.
    unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) };
}

fn signal(pid: i32, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid and a signal number; a stale pid only gives ESRCH.
    unsafe { libc::kill(pid, sig) };
}

/// True when `pid` no longer runs (reaped, gone, or a zombie, which this subreaper then reaps).
fn gone(pid: i32) -> bool {
    let mut status = 0;
    // SAFETY: waitpid on a specific pid with WNOHANG; `status` is a valid out-pointer.
    let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
    if r == pid {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(s) => s
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|st| st == "Z" || st == "X"),
    }
}

/// What the reference run measured, m.
#[derive(Debug, Clone, Copy, Default)]
struct Reference {
    tracking_m: Option<f64>,
    steady_m: Option<f64>,
}

/// Resident memory of `pid` (`VmRSS` in /proc/PID/status), bytes; None when it is gone.
pub fn rss_bytes(pid: i32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: u64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

fn sleep_until(t_ns: u64) {
    let now = mono_ns();
    if t_ns > now {
        std::thread::sleep(Duration::from_nanos(t_ns - now));
    }
}

/// A running `supervisor run` child with its stderr read line by line.
struct RunChild {
    child: std::process::Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl RunChild {
    fn spawn(exe: &Path, args: &[String]) -> Result<RunChild, CampaignError> {
        let mut child = Command::new(exe)
            .args(args)
            .env("WMR_VERBOSE", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| CampaignError::Setup(format!("cannot start {}: {e}", exe.display())))?;
        let err = child.stderr.take().expect("stderr is piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Ok(RunChild {
            child,
            lines,
            seen: Vec::new(),
        })
    }

    /// Waits (≤ 60 s) for a stderr line containing `what`; returns when it was seen.
    fn wait_for(&mut self, what: &str) -> Option<u64> {
        let until = mono_ns() + 60_000_000_000;
        while mono_ns() < until {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    let hit = l.contains(what);
                    self.seen.push(l);
                    if hit {
                        return Some(mono_ns());
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Ok(Some(_)) = self.child.try_wait() {
                        return None;
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return None,
            }
        }
        None
    }

    fn pid_of(&self, process: &str) -> Option<i32> {
        let key = format!("{process} spawned (pid ");
        self.seen.iter().find_map(|l| {
            l.split_once(&key)
                .and_then(|(_, r)| r.trim_end_matches(')').parse().ok())
        })
    }

    /// The run's iceoryx2 prefix, from its "run PREFIX (… clock)" line.
    fn prefix(&self) -> Option<String> {
        self.seen.iter().find_map(|l| {
            l.strip_prefix("supervisor: run ")
                .and_then(|r| r.split_whitespace().next())
                .map(str::to_string)
        })
    }

    /// Waits for the exit; returns (exit code, stdout, all stderr lines).
    fn finish(mut self) -> (Option<i32>, String, Vec<String>) {
        let mut out = String::new();
        if let Some(mut o) = self.child.stdout.take() {
            use std::io::Read;
            let _ = o.read_to_string(&mut out);
        }
        let status = self.child.wait().ok();
        while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
            self.seen.push(l);
        }
        (status.and_then(|s| s.code()), out, self.seen)
    }
}

/// The name of the load generator the load case will use.
pub fn load_tool() -> String {
    if crate::load::stress_ng_available() {
        "stress-ng --cpu 2 (normal priority)".into()
    } else {
        "in-process burner threads ×2 (normal priority; stress-ng is not installed: \
         apt-get install stress-ng)"
            .into()
    }
}

/// *plant/truth* of a log, in tick order, each with the wheel speeds of its *plant/state* (an
/// unreadable log gives what could be read).
fn truths_of(log: &Path) -> Vec<TruthFact> {
    let Ok(l) = replay::load(log, "faults", |t| {
        t == topics::PLANT_TRUTH || t == topics::PLANT_STATE
    }) else {
        return Vec::new();
    };
    let wheels: std::collections::HashMap<u64, [f64; 2]> = l
        .bus
        .iter()
        .filter_map(|(_, m)| match m {
            BusMessage::PlantState(s) => Some((s.header.state_seq, s.wheel_speed)),
            _ => None,
        })
        .collect();
    let mut v: Vec<TruthFact> = l
        .bus
        .iter()
        .filter_map(|(_, m)| match m {
            BusMessage::PlantTruth(t) => Some(TruthFact {
                tick: t.header.state_seq,
                publish_mono_ns: t.header.publish_mono_ns,
                safe: t.safe_state != 0,
                age_ticks: t.torque_age_ticks,
                applied: t.applied_torque,
                wheels: wheels.get(&t.header.state_seq).copied(),
            }),
            _ => None,
        })
        .collect();
    v.sort_by_key(|t| t.tick);
    v
}

fn shm_files_with(prefix: &str) -> usize {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
                .count()
        })
        .unwrap_or(0)
}

impl CampaignOptions {
    /// `supervisor run --json --out LOG` with the campaign's configuration, for `duration_s`.
    fn run_args(&self, log: &Path, duration_s: f64, extra: &[&str]) -> Vec<String> {
        let mut a = vec!["run".to_string(), "--json".into(), "--out".into()];
        a.push(log.display().to_string());
        a.extend(self.config_args.iter().cloned());
        a.push("--duration".into());
        a.push(duration_s.to_string());
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    }

    fn limits(&self, clean: Reference) -> Limits {
        let r = &self.cfg.rates;
        Limits {
            clean_tracking_m: clean.tracking_m,
            clean_steady_m: clean.steady_m,
            timeout_ticks: self.cfg.torque_timeout_ticks(),
            stale_ticks: self.cfg.stale_ref_ticks(),
            brake: plant::watchdog::Brake::from_config(&self.cfg),
            gap_threshold_ms: self.cfg.realtime.gap_event_ms as f64,
            periods_ms: [
                1000.0 / r.plant_hz as f64,
                1000.0 / r.inner_hz as f64,
                1000.0 / r.outer_hz as f64,
            ],
        }
    }

    /// Runs one case.
    fn run_case(&self, case: &Case, clean: Reference) -> Result<CaseResult, CampaignError> {
        let t_case = mono_ns();
        let log = self.out_dir.join(format!("{}.mcap", case.name));
        let duration_s = case.duration_s.unwrap_or(self.cfg.duration_s());
        let mut run = RunChild::spawn(&self.supervisor, &self.run_args(&log, duration_s, &[]))?;
        let mut injections = Vec::new();
        let mut sup_kill = None;
        let mut rss = Vec::new();
        let ready = run.wait_for("): plant, inner_loop, outer_loop ready");
        if let Some(t_ready) = ready {
            // START is published 20 ms after this line; simulated time 0 is then.
            let t0 = t_ready + 20_000_000;
            let at = |s: f64| t0 + (s * 1e9) as u64;
            let pids = |names: &[&str]| -> Vec<i32> {
                names.iter().filter_map(|n| run.pid_of(n)).collect()
            };
            match &case.fault {
                Fault::Clean => {}
                Fault::Stall { targets, ms, times } => {
                    let p = pids(targets);
                    for i in 0..*times {
                        sleep_until(at(case.at_s + i as f64 * case.every_s));
                        let start = mono_ns();
                        for &pid in &p {
                            signal(pid, libc::SIGSTOP);
                        }
                        std::thread::sleep(Duration::from_millis(*ms));
                        for &pid in &p {
                            signal(pid, libc::SIGCONT);
                        }
                        injections.push((start, mono_ns()));
                    }
                }
                Fault::Kill { target } => {
                    sleep_until(at(case.at_s));
                    let start = mono_ns();
                    for pid in pids(&[target]) {
                        signal(pid, libc::SIGKILL);
                    }
                    injections.push((start, start));
                }
                Fault::Nan { target, times } => {
                    for i in 0..*times {
                        sleep_until(at(case.at_s + i as f64 * case.every_s));
                        let start = mono_ns();
                        for pid in pids(&[target]) {
                            signal(pid, libc::SIGUSR1);
                        }
                        injections.push((start, start));
                    }
                }
                Fault::Load { ms } | Fault::Memory { ms } => {
                    let kind = if matches!(case.fault, Fault::Load { .. }) {
                        crate::load::LoadKind::Cpu
                    } else {
                        crate::load::LoadKind::Vm
                    };
                    sleep_until(at(case.at_s));
                    let start = mono_ns();
                    let (l, _) = crate::load::Load::start(kind, ms.div_ceil(1000));
                    sleep_until(start + ms * 1_000_000);
                    drop(l);
                    injections.push((start, mono_ns()));
                }
                Fault::Noise { stalls, .. } => {
                    let sup = run.child.id() as i32;
                    for st in stalls {
                        sleep_until(at(st.at_s));
                        let pid = match st.target {
                            "supervisor" => Some(sup),
                            t => run.pid_of(t),
                        };
                        let start = mono_ns();
                        if let Some(pid) = pid {
                            signal(pid, libc::SIGSTOP);
                            std::thread::sleep(Duration::from_millis(st.ms));
                            signal(pid, libc::SIGCONT);
                        }
                        injections.push((start, mono_ns()));
                    }
                }
                Fault::Soak => {
                    let mut pids: Vec<(String, i32)> = plan::LOOPS
                        .iter()
                        .filter_map(|n| run.pid_of(n).map(|p| (n.to_string(), p)))
                        .collect();
                    pids.push(("supervisor".into(), run.child.id() as i32));
                    // After the first seconds (allocations of the start), and near the end.
                    sleep_until(at(10.0_f64.min(duration_s / 4.0)));
                    let first: Vec<Option<u64>> = pids.iter().map(|p| rss_bytes(p.1)).collect();
                    sleep_until(at(duration_s - 2.0));
                    for ((name, pid), a) in pids.iter().zip(first) {
                        if let (Some(a), Some(b)) = (a, rss_bytes(*pid)) {
                            rss.push(RssGrowth {
                                process: name.clone(),
                                start_bytes: a,
                                end_bytes: b,
                            });
                        }
                    }
                }
                Fault::KillSupervisor => {
                    sleep_until(at(case.at_s));
                    let loops = pids(&plan::LOOPS);
                    let prefix = run.prefix();
                    let start = mono_ns();
                    signal(run.child.id() as i32, libc::SIGKILL);
                    injections.push((start, start));
                    let _ = run.child.wait();
                    let until = start + 2_000_000_000;
                    let mut gone_at = None;
                    while mono_ns() < until {
                        if loops.iter().all(|&p| gone(p)) {
                            gone_at = Some(mono_ns());
                            break;
                        }
                        std::thread::sleep(Duration::from_micros(200));
                    }
                    let mut k = SupervisorKillFacts {
                        children_gone_ms: gone_at.map(|g| (g - start) as f64 / 1e6),
                        ..SupervisorKillFacts::default()
                    };
                    let recovered = self.out_dir.join(format!("{}.recovered.mcap", case.name));
                    match replay::recover::recover(&log, &recovered) {
                        Ok(r) => k.recovered_messages = Some(r.messages),
                        Err(e) => k.recover_error = Some(e.to_string()),
                    }
                    // The next run must start without manual clean-up.
                    let next_log = self.out_dir.join(format!("{}.next.mcap", case.name));
                    let next = RunChild::spawn(
                        &self.supervisor,
                        &self.run_args(&next_log, 1.0, &["--clock", "lockstep"]),
                    )?;
                    let (code, _, lines) = next.finish();
                    k.next_run_exit = code;
                    if let Some(p) = &prefix {
                        k.next_run_cleaned = lines
                            .iter()
                            .any(|l| l.contains(&format!("stale files of dead run {p}")));
                        k.leftover_files = shm_files_with(p);
                    }
                    sup_kill = Some(k);
                }
            }
        }
        let (exit_code, stdout, lines) = run.finish();
        let _ = std::fs::write(
            self.out_dir.join(format!("{}.stderr.txt", case.name)),
            lines.join("\n"),
        );
        let summary: Option<serde_json::Value> = stdout
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str(l).ok());
        if let Some(s) = &summary {
            let _ = std::fs::write(
                self.out_dir.join(format!("{}.json", case.name)),
                s.to_string(),
            );
        }
        let panicked = lines.iter().any(|l| l.contains("panicked"));
        let obs = Observed {
            exit_code,
            panicked,
            summary,
            injections,
            truths: if ready.is_some() {
                truths_of(&log)
            } else {
                Vec::new()
            },
            supervisor_kill: sup_kill.clone(),
            lost_records: replay::info::info(&log).ok().map(|i| {
                i.metadata
                    .get(runlog::record::META_DROPS)
                    .map(|d| d.values().filter_map(|v| v.parse::<u64>().ok()).sum())
                    .unwrap_or(0)
            }),
            rss: rss.clone(),
        };
        let stalls = host_stalls(
            &obs.truths,
            &obs.injections,
            HOST_STALL_MS,
            INJECTION_MARGIN_MS,
        );
        let mut verdict = judge(case, &obs, &self.limits(clean));
        if ready.is_none() {
            verdict.pass = false;
            verdict.reasons.insert(
                0,
                format!(
                    "the stack never became ready: {}",
                    lines.last().cloned().unwrap_or_default()
                ),
            );
        }
        Ok(CaseResult {
            label: case.label(),
            case: case.clone(),
            verdict,
            exit_code,
            log,
            wall_s: (mono_ns() - t_case) as f64 / 1e9,
            supervisor_kill: sup_kill,
            host_stalls: stalls,
            plant_hz: self.cfg.rates.plant_hz,
            first_attempt: None,
            rss,
        })
    }

    /// Renames the files of a case's attempt, `<case>.*` → `<case>.attempt1.*`; returns the
    /// new name of `log`.
    fn keep_first_attempt(&self, case: &Case, log: &Path) -> PathBuf {
        let prefix = format!("{}.", case.name);
        if let Ok(dir) = std::fs::read_dir(&self.out_dir) {
            for e in dir.filter_map(Result::ok) {
                let name = e.file_name().to_string_lossy().into_owned();
                if let Some(rest) = name.strip_prefix(&prefix) {
                    if !rest.starts_with("attempt1.") {
                        let to = self.out_dir.join(format!("{prefix}attempt1.{rest}"));
                        let _ = std::fs::rename(e.path(), to);
                    }
                }
            }
        }
        let file = log.file_name().map(|f| f.to_string_lossy().into_owned());
        let rest = file
            .as_deref()
            .and_then(|f| f.strip_prefix(&prefix))
            .unwrap_or("mcap");
        self.out_dir.join(format!("{prefix}attempt1.{rest}"))
    }

    /// Runs every case in order (the reference first), reporting progress through `progress`.
    pub fn run(
        &self,
        mut progress: impl FnMut(usize, usize, &CaseResult),
    ) -> Result<Campaign, CampaignError> {
        become_subreaper();
        std::fs::create_dir_all(&self.out_dir).map_err(|e| {
            CampaignError::Setup(format!("cannot create {}: {e}", self.out_dir.display()))
        })?;
        let mut results = Vec::new();
        let mut clean = Reference::default();
        for (i, case) in self.cases.iter().enumerate() {
            let mut r = self.run_case(case, clean)?;
            if r.spoilt_by_host() {
                // Once: a case spoilt again is judged on its second attempt, host stall and all.
                let first = FirstAttempt {
                    log: self.keep_first_attempt(case, &r.log),
                    verdict: r.verdict.clone(),
                    host_stalls: r.host_stalls.clone(),
                };
                r = self.run_case(case, clean)?;
                r.first_attempt = Some(first);
            }
            if case.fault == Fault::Clean {
                clean = Reference {
                    tracking_m: r.verdict.tracking_mean_m,
                    steady_m: r.verdict.steady_mean_m,
                };
            }
            progress(i + 1, self.cases.len(), &r);
            results.push(r);
        }
        let passed = results.iter().filter(|r| r.verdict.pass).count();
        Ok(Campaign {
            scenario: self.cfg.scenario.path.as_str().into(),
            controller: self.cfg.controller.kind.name().into(),
            outer_mode: self.cfg.controller.outer_mode.name().into(),
            law: self.cfg.controller.law.clone(),
            torque_limit_nm: self.cfg.robot.torque_limit_nm,
            duration_s: self.cfg.duration_s(),
            load_tool: load_tool(),
            failed: results.len() - passed,
            passed,
            cases: results,
        })
    }
}

impl Campaign {
    /// The readable table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "fault campaign: {} / law {} / velocity {}, {}, {} s per run, load by {}",
            self.scenario,
            self.law,
            self.controller,
            match self.torque_limit_nm {
                Some(t) => format!("torque limit {t} N·m"),
                None => "no torque limit".into(),
            },
            self.duration_s,
            self.load_tool
        );
        let _ = writeln!(
            s,
            "{:<28}{:>8}  {:>12}  {:>11}  {:<34}{:>12}  result",
            "fault", "when s", "detected ms", "safe after", "outcome", "tracking Δ mm"
        );
        for r in &self.cases {
            let v = &r.verdict;
            let when = if r.case.fault == Fault::Clean {
                "—".to_string()
            } else {
                format!("{:.1}", r.case.at_s)
            };
            let det = v
                .detected_ms
                .map(|d| format!("{d:.1}"))
                .unwrap_or_else(|| "—".into());
            let safe = v
                .safe_after_ticks
                .map(|n| format!("{n} ticks"))
                .unwrap_or_else(|| "—".into());
            let judged = matches!(r.case.fault, Fault::Stall { .. } | Fault::Nan { .. });
            let host = matches!(
                r.case.fault,
                Fault::Load { .. } | Fault::Memory { .. } | Fault::Noise { .. } | Fault::Soak
            );
            let steady = match (
                r.case.fault == Fault::Clean,
                v.tracking_mean_m,
                v.tracking_delta_m,
            ) {
                (true, Some(m), _) => format!(
                    "{:.2} (ref; steady {:.2})",
                    m * 1000.0,
                    v.steady_mean_m.unwrap_or(f64::NAN) * 1000.0
                ),
                (false, _, _) if host => {
                    format!("steady {:.2}", v.steady_mean_m.unwrap_or(f64::NAN) * 1000.0)
                }
                (false, _, Some(d)) if judged => format!("{:+.2}", d * 1000.0),
                _ => "—".into(),
            };
            let mut outcome = v.outcome.clone();
            if outcome.chars().count() > 33 {
                outcome = outcome.chars().take(32).collect::<String>() + "…";
            }
            let _ = writeln!(
                s,
                "{:<28}{:>8}  {:>12}  {:>11}  {:<34}{:>12}  {}",
                r.label,
                when,
                det,
                safe,
                outcome,
                steady,
                if v.pass { "pass" } else { "FAIL" }
            );
            for m in &r.rss {
                let _ = writeln!(
                    s,
                    "    - {}: {:.1} MB → {:.1} MB resident ({:+.2} MB)",
                    m.process,
                    m.start_bytes as f64 / 1048576.0,
                    m.end_bytes as f64 / 1048576.0,
                    (m.end_bytes as f64 - m.start_bytes as f64) / 1048576.0
                );
            }
            for why in &v.reasons {
                let _ = writeln!(s, "    - {why}");
            }
            if let Some(f) = &r.first_attempt {
                let _ = writeln!(
                    s,
                    "    - run twice: the host stalled in the first attempt ({}; no fault injected then){}",
                    r.host_stall_text(&f.host_stalls),
                    f.verdict
                        .reasons
                        .first()
                        .map(|w| format!(", which failed: {w}"))
                        .unwrap_or_default()
                );
            }
            if !r.host_stalls.is_empty() {
                let _ = writeln!(
                    s,
                    "    - the host stalled: {}",
                    r.host_stall_text(&r.host_stalls)
                );
            }
        }
        let _ = writeln!(
            s,
            "{} of {} cases passed{}",
            self.passed,
            self.cases.len(),
            if self.failed > 0 { "" } else { "." }
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(name: &str, pass: bool, stalls: &[(u64, f64)]) -> CaseResult {
        let case = plan::plan(20.0, false)
            .into_iter()
            .find(|c| c.name == name)
            .unwrap();
        CaseResult {
            label: case.label(),
            case,
            verdict: Verdict {
                pass,
                reasons: if pass { vec![] } else { vec!["why".into()] },
                outcome: "finished".into(),
                detected_ms: None,
                safe_after_ticks: None,
                tracking_mean_m: None,
                tracking_delta_m: None,
                steady_mean_m: None,
                rejected_non_finite: 0,
            },
            exit_code: Some(0),
            log: PathBuf::from("x.mcap"),
            wall_s: 1.0,
            supervisor_kill: None,
            host_stalls: stalls
                .iter()
                .map(|&(tick, ms)| HostStall { tick, ms })
                .collect(),
            plant_hz: 1000,
            first_attempt: None,
            rss: Vec::new(),
        }
    }

    /// The reference is run again whenever the host stalled in it, another case only when it
    /// also failed; and the stall reads in simulated time.
    #[test]
    fn a_case_is_run_again_only_when_a_host_stall_may_have_spoilt_it() {
        assert!(!result("clean", true, &[]).spoilt_by_host());
        assert!(result("clean", true, &[(15046, 110.2)]).spoilt_by_host());
        let stall = "stall-inner_loop-5ms";
        assert!(!result(stall, false, &[]).spoilt_by_host());
        assert!(!result(stall, true, &[(15046, 110.2)]).spoilt_by_host());
        let r = result(stall, false, &[(15046, 110.2), (15795, 62.7)]);
        assert!(r.spoilt_by_host());
        assert_eq!(
            r.host_stall_text(&r.host_stalls),
            "plant silent 110.2 ms at t = 15.05 s, plant silent 62.7 ms at t = 15.79 s"
        );
    }

    /// The first attempt's files move aside under `<case>.attempt1.*`, and only that case's.
    #[test]
    fn the_first_attempt_is_kept_beside_the_second() {
        let dir = std::env::temp_dir().join(format!("wmr-faults-attempt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in [
            "stall-all-5ms.mcap",
            "stall-all-5ms.json",
            "stall-all-5ms.stderr.txt",
            "stall-all-50ms.mcap",
        ] {
            std::fs::write(dir.join(f), f).unwrap();
        }
        let opts = CampaignOptions {
            supervisor: PathBuf::from("supervisor"),
            config_args: vec![],
            cfg: Config::default(),
            cases: vec![],
            out_dir: dir.clone(),
        };
        let case = plan::plan(20.0, false)
            .into_iter()
            .find(|c| c.name == "stall-all-5ms")
            .unwrap();
        let log = opts.keep_first_attempt(&case, &dir.join("stall-all-5ms.mcap"));
        assert_eq!(log, dir.join("stall-all-5ms.attempt1.mcap"));
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "stall-all-50ms.mcap",
                "stall-all-5ms.attempt1.json",
                "stall-all-5ms.attempt1.mcap",
                "stall-all-5ms.attempt1.stderr.txt"
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
