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
//!
//! The parts: `child.rs` the `supervisor run` child and the signals, `inject.rs` each fault's
//! injection, `observe.rs` what is read back of a case, [`judge`] the criteria, `table.rs` the
//! readable table.

mod child;
pub mod emulate;
mod inject;
pub mod judge;
mod observe;
pub mod plan;
mod table;

pub use child::rss_bytes;

use crate::campaign::Children;
use child::{become_subreaper, RunChild};
use inject::Injected;
use judge::{
    host_stalls, judge, HostStall, Limits, Observed, RssGrowth, SupervisorKillFacts, Verdict,
    HOST_STALL_MS, INJECTION_MARGIN_MS,
};
use msgs::config::Config;
use plan::{Case, Fault};
use rt_shell::clock::mono_ns;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// How to run the campaign.
#[derive(Debug, Clone)]
pub struct CampaignOptions {
    /// Each case's `supervisor run`, and where its log and summary go (a run's duration comes
    /// from `cfg`, or from its case).
    pub children: Children,
    /// The resolved configuration (for the limits and the duration).
    pub cfg: Config,
    /// The cases.
    pub cases: Vec<Case>,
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

/// What a campaign ran (the head of its report, real or emulated).
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSetup {
    /// `scenario.path`.
    pub scenario: String,
    /// Controller kind.
    pub controller: String,
    /// `controller.outer_mode` (`crab` by default).
    pub outer_mode: String,
    /// `controller.law`: the position law that ran.
    pub law: String,
    /// The torque limit ([`msgs::config::Actuator`]), N·m; None: unlimited.
    pub torque_limit_nm: Option<f64>,
    /// Run length of each case, s.
    pub duration_s: f64,
}

impl CampaignSetup {
    /// The setup of runs of `cfg` that last `duration_s`.
    pub fn of(cfg: &Config, duration_s: f64) -> CampaignSetup {
        CampaignSetup {
            scenario: cfg.scenario.path.as_str().into(),
            controller: cfg.controller.kind.name().into(),
            outer_mode: cfg.controller.outer_mode.name().into(),
            law: cfg.controller.law.clone(),
            torque_limit_nm: cfg.actuator().torque_limit_nm,
            duration_s,
        }
    }

    /// `PATH / law LAW / velocity KIND, LIMIT, DURATION s`, the tables' first line.
    pub fn describe(&self) -> String {
        format!(
            "{} / law {} / velocity {}, {}, {} s",
            self.scenario,
            self.law,
            self.controller,
            match self.torque_limit_nm {
                Some(t) => format!("torque limit {t} N·m"),
                None => "no torque limit".into(),
            },
            self.duration_s,
        )
    }
}

/// The whole campaign.
#[derive(Debug, Clone, Serialize)]
pub struct Campaign {
    /// What ran.
    #[serde(flatten)]
    pub setup: CampaignSetup,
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

/// What the reference run measured, m.
#[derive(Debug, Clone, Copy, Default)]
struct Reference {
    tracking_m: Option<f64>,
    steady_m: Option<f64>,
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

impl CampaignOptions {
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
                r.plant_period_ns() as f64 / 1e6,
                r.inner_period_ns() as f64 / 1e6,
                r.outer_period_ns() as f64 / 1e6,
            ],
        }
    }

    /// Runs one case.
    fn run_case(&self, case: &Case, clean: Reference) -> Result<CaseResult, CampaignError> {
        let t_case = mono_ns();
        let log = self.children.file(&format!("{}.mcap", case.name));
        let duration_s = case.duration_s.unwrap_or(self.cfg.duration_s());
        let c = &self.children;
        let mut run = RunChild::spawn(&c.supervisor, &c.run_args(&log, duration_s, &[]))?;
        let ready = run.wait_for("): plant, inner_loop, outer_loop ready");
        let Injected {
            injections,
            sup_kill,
            rss,
        } = match ready {
            Some(t_ready) => self.inject(case, &mut run, t_ready, duration_s, &log)?,
            None => Injected::default(),
        };
        let (exit_code, stdout, lines) = run.finish();
        let _ = std::fs::write(
            self.children.file(&format!("{}.stderr.txt", case.name)),
            lines.join("\n"),
        );
        let summary = observe::summary_of(&stdout);
        if let Some(s) = &summary {
            let _ = std::fs::write(
                self.children.file(&format!("{}.json", case.name)),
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
                observe::truths_of(&log)
            } else {
                Vec::new()
            },
            supervisor_kill: sup_kill.clone(),
            lost_records: observe::lost_records(&log),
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
        if let Ok(dir) = std::fs::read_dir(&self.children.out_dir) {
            for e in dir.filter_map(Result::ok) {
                let name = e.file_name().to_string_lossy().into_owned();
                if let Some(rest) = name.strip_prefix(&prefix) {
                    if !rest.starts_with("attempt1.") {
                        let to = self.children.file(&format!("{prefix}attempt1.{rest}"));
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
        self.children.file(&format!("{prefix}attempt1.{rest}"))
    }

    /// Runs every case in order (the reference first), reporting progress through `progress`.
    pub fn run(
        &self,
        mut progress: impl FnMut(usize, usize, &CaseResult),
    ) -> Result<Campaign, CampaignError> {
        become_subreaper();
        self.children.create_out_dir().map_err(|e| {
            CampaignError::Setup(format!(
                "cannot create {}: {e}",
                self.children.out_dir.display()
            ))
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
            setup: CampaignSetup::of(&self.cfg, self.cfg.duration_s()),
            load_tool: load_tool(),
            failed: results.len() - passed,
            passed,
            cases: results,
        })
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
            children: Children {
                supervisor: PathBuf::from("supervisor"),
                config_args: vec![],
                out_dir: dir.clone(),
            },
            cfg: Config::default(),
            cases: vec![],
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
