//! Injecting a case's fault into its running stack, at the case's simulated times.

use super::child::{gone, rss_bytes, shm_files_with, signal, sleep_until, RunChild};
use super::judge::{RssGrowth, SupervisorKillFacts};
use super::plan::{self, Case, Fault};
use super::{CampaignError, CampaignOptions};
use rt_shell::clock::mono_ns;
use runlog::replay;
use std::path::Path;
use std::time::Duration;

/// What injecting a case's fault left to judge.
#[derive(Default)]
pub(super) struct Injected {
    /// Each injection's start and end, CLOCK_MONOTONIC ns.
    pub(super) injections: Vec<(u64, u64)>,
    /// After a SIGKILL of the supervisor.
    pub(super) sup_kill: Option<SupervisorKillFacts>,
    /// The soak's resident memory per process at its start and end.
    pub(super) rss: Vec<RssGrowth>,
}

impl CampaignOptions {
    /// Injects `case`'s fault into `run` (logging to `log`, `duration_s` long), whose loops
    /// said they were ready at `t_ready`.
    pub(super) fn inject(
        &self,
        case: &Case,
        run: &mut RunChild,
        t_ready: u64,
        duration_s: f64,
        log: &Path,
    ) -> Result<Injected, CampaignError> {
        // START is published 20 ms after this line; simulated time 0 is then.
        let t0 = t_ready + 20_000_000;
        let at = |s: f64| t0 + (s * 1e9) as u64;
        let pids =
            |names: &[&str]| -> Vec<i32> { names.iter().filter_map(|n| run.pid_of(n)).collect() };
        let mut out = Injected::default();
        let injections = &mut out.injections;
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
                        out.rss.push(RssGrowth {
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
                out.sup_kill = Some(self.kill_supervisor(case, run, &loops, log, injections)?);
            }
        }
        Ok(out)
    }

    /// SIGKILL of the run's supervisor (its loops are `loops`): how long they outlive it,
    /// whether its log recovers, and whether the next run starts without manual clean-up.
    fn kill_supervisor(
        &self,
        case: &Case,
        run: &mut RunChild,
        loops: &[i32],
        log: &Path,
        injections: &mut Vec<(u64, u64)>,
    ) -> Result<SupervisorKillFacts, CampaignError> {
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
        let recovered = self.children.file(&format!("{}.recovered.mcap", case.name));
        match replay::recover::recover(log, &recovered) {
            Ok(r) => k.recovered_messages = Some(r.messages),
            Err(e) => k.recover_error = Some(e.to_string()),
        }
        // The next run must start without manual clean-up.
        let next_log = self.children.file(&format!("{}.next.mcap", case.name));
        let c = &self.children;
        let next = RunChild::spawn(
            &c.supervisor,
            &c.run_args(&next_log, 1.0, &["--clock", "lockstep"]),
        )?;
        let (code, _, lines) = next.finish();
        k.next_run_exit = code;
        if let Some(p) = &prefix {
            k.next_run_cleaned = lines
                .iter()
                .any(|l| l.contains(&format!("stale files of dead run {p}")));
            k.leftover_files = shm_files_with(p);
        }
        Ok(k)
    }
}
