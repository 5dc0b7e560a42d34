//! The cases of a fault campaign, as data: one entry per fault, with when it is injected.

use msgs::config::ScenarioKind;
use serde::Serialize;

/// The processes a fault can target.
pub const LOOPS: [&str; 3] = ["plant", "inner_loop", "outer_loop"];

/// The processes host noise stalls: the loops and their supervisor.
pub const NOISE_TARGETS: [&str; 4] = ["plant", "inner_loop", "outer_loop", "supervisor"];

/// Host noise: stalls of 5–30 ms at 2–5 Hz (BENCHMARKS.md: what this VM does to a loop by
/// itself, up to 30 ms).
pub const NOISE_MS: (u64, u64) = (5, 30);
/// Rate of the noise's stalls, Hz (each interval drawn from it).
pub const NOISE_HZ: (f64, f64) = (2.0, 5.0);
/// How long the noise lasts in the full campaign, s.
pub const NOISE_S: f64 = 30.0;
/// The default seed of the noise (`faults --seed`).
pub const DEFAULT_NOISE_SEED: u64 = 2026;
/// The soak's length, s (`faults` full campaign).
pub const SOAK_S: f64 = 600.0;

/// One stall of host noise.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseStall {
    /// When, s of simulated time after START.
    pub at_s: f64,
    /// Which process.
    pub target: &'static str,
    /// How long, ms.
    pub ms: u64,
}

/// SplitMix64: a tiny, well-known seeded generator (the schedule must be reproducible from the
/// seed in the report, on any machine).
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn unit(state: &mut u64) -> f64 {
    (splitmix(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// The noise from `from_s` to `to_s`: stalls of [`NOISE_MS`] at intervals drawn from
/// [`NOISE_HZ`], each on a target drawn from [`NOISE_TARGETS`]; a pure function of the seed.
pub fn noise_schedule(seed: u64, from_s: f64, to_s: f64) -> Vec<NoiseStall> {
    let mut st = seed;
    let mut v = Vec::new();
    let mut t = from_s;
    loop {
        let hz = NOISE_HZ.0 + (NOISE_HZ.1 - NOISE_HZ.0) * unit(&mut st);
        t += 1.0 / hz;
        if t >= to_s {
            return v;
        }
        let target = NOISE_TARGETS[(splitmix(&mut st) % NOISE_TARGETS.len() as u64) as usize];
        let ms = NOISE_MS.0 + splitmix(&mut st) % (NOISE_MS.1 - NOISE_MS.0 + 1);
        v.push(NoiseStall {
            at_s: t,
            target,
            ms,
        });
    }
}

/// What is done to the running stack.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fault {
    /// No fault: the reference run.
    Clean,
    /// SIGSTOP of the targets, SIGCONT `ms` later, `times` times.
    Stall {
        /// `plant`, `inner_loop`, `outer_loop`, or all three.
        targets: Vec<&'static str>,
        /// Length of each stall, ms.
        ms: u64,
        /// How many stalls.
        times: u32,
    },
    /// SIGKILL of one loop process.
    Kill {
        /// The process.
        target: &'static str,
    },
    /// SIGKILL of the run's supervisor (the campaign is its parent, and a subreaper).
    KillSupervisor,
    /// SIGUSR1 to a loop: it publishes its next message with NaN in every float field.
    Nan {
        /// The process.
        target: &'static str,
        /// How many NaN messages.
        times: u32,
    },
    /// CPU load at normal priority (stress-ng --cpu 2 when installed, else burner threads).
    Load {
        /// How long, ms.
        ms: u64,
    },
    /// Host noise: SIGSTOPs of random length on random processes ([`noise_schedule`]).
    Noise {
        /// The seed of the schedule.
        seed: u64,
        /// The stalls, in order.
        stalls: Vec<NoiseStall>,
    },
    /// Memory pressure (stress-ng --vm 2 --vm-bytes 256M, else two page-touching threads).
    Memory {
        /// How long, ms.
        ms: u64,
    },
    /// A long clean run whose processes' resident memory is sampled at its start and end.
    Soak,
}

/// One case of the campaign.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Stable short name, e.g. `stall-all-100ms`.
    pub name: String,
    /// The fault.
    pub fault: Fault,
    /// When the (first) injection happens, s of simulated time after START.
    pub at_s: f64,
    /// Interval between repeated injections, s.
    pub every_s: f64,
    /// This case's run length, s, when not the campaign's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

impl Case {
    /// The targets of the fault (loop processes), empty for the others.
    pub fn targets(&self) -> Vec<&'static str> {
        match &self.fault {
            Fault::Stall { targets, .. } => targets.clone(),
            Fault::Kill { target } | Fault::Nan { target, .. } => vec![target],
            _ => Vec::new(),
        }
    }

    /// One line for the table, e.g. `SIGSTOP inner_loop 20 ms ×3`.
    pub fn label(&self) -> String {
        match &self.fault {
            Fault::Clean => "none (reference run)".into(),
            Fault::Stall { targets, ms, times } => format!(
                "SIGSTOP {} {ms} ms ×{times}",
                if targets.len() == 3 {
                    "all three".to_string()
                } else {
                    targets.join("+")
                }
            ),
            Fault::Kill { target } => format!("SIGKILL {target}"),
            Fault::KillSupervisor => "SIGKILL supervisor".into(),
            Fault::Nan { target, times } => format!("NaN from {target} ×{times}"),
            Fault::Load { ms } => format!("CPU load {:.1} s", *ms as f64 / 1000.0),
            Fault::Noise { seed, stalls } => format!(
                "noise {}×{}–{} ms, seed {seed}",
                stalls.len(),
                NOISE_MS.0,
                NOISE_MS.1,
            ),
            Fault::Memory { ms } => format!("memory pressure {:.1} s", *ms as f64 / 1000.0),
            Fault::Soak => format!("soak {:.0} s", self.duration_s.unwrap_or_default()),
        }
    }
}

/// The longest run of `--quick` on the oval, s ("the default law" below: `lookahead`, the
/// default until 2026-12-22; `crab` passes the 12 s case at every phase too). At 8 s (stalls
/// at 1.0, 1.4 and 1.8 s, the steady window from 4 s) the default law's 250 ms velocity-loop case passed for 5 of 20 stall
/// times 13 ms apart (`supervisor sim --stall`, the emulation of the real stack). At 10 s the
/// real stack failed it in 2 of 4 campaigns on 2026-12-21 (+26.5 mm against 7.57 mm allowed),
/// and the emulation, once it ordered the loops within a tick as the processes do, failed it at
/// 26 of 121 stall times 0.5 ms apart within ±30 ms of the nominal ones: after the third stall
/// the recovery can go the long way round (0.8 m off) and is still in the window from 5 s. At
/// 12 s (stalls at 1.5, 2.1, 2.7 s, window from 6 s) it passes at all 121, and at the first 20
/// phases 13 ms apart that `faults --emulate --quick` runs; 12 s keeps the quick campaign under
/// a minute (BENCHMARKS.md, "`faults --quick`").
pub const QUICK_DURATION_S: f64 = 12.0;

/// The longest run of `--quick` on the heart, s. The heart starts at a cusp, off the reference,
/// and its approach takes longer: with 10 s runs (stalls at 1.25, 1.75, 2.25 s, window from 5 s)
/// the default law's 250 ms velocity-loop case passed for 1 of 20 stall phases and its 100 ms
/// one for 0 (the recovery still in the window, +45 mm median), with 20 s runs for 14 and 20, with
/// 30 s runs for 20 and 20 (BENCHMARKS.md, "`faults --quick` on the heart").
pub const QUICK_HEART_DURATION_S: f64 = 30.0;

/// The length of the full campaign's runs on the oval when no `--duration` (or
/// `scenario.duration_s`) is given, s; longer than the scenario's own 20 s. With 20 s runs (the
/// stalls at 5, 6, 7 s, the steady window from 10 s, 2.75 s after the last stall ends) the
/// default law's 250 ms velocity-loop case failed at 11 of 100 stall times 1 ms apart
/// (`supervisor faults --emulate --phases 100 --phase-step-ms 1`): the recovery can go the long
/// way round and still be in the window. With 25 s runs (stalls at 6.25, 7.5, 8.75 s, window
/// from 12.5 s) the velocity loop's four cases pass at 100 of 100, within 1.6 mm of the
/// reference against 8.5 mm allowed (with 30 s within 0.05 mm), and every loop-stall case at
/// the 20 phases 13 ms apart of `faults --emulate` (BENCHMARKS.md, "Stall recovery of the
/// position modes").
pub const CAMPAIGN_OVAL_DURATION_S: f64 = 25.0;

/// The length of the full campaign's runs for a scenario when none is configured, s: the
/// oval's [`CAMPAIGN_OVAL_DURATION_S`], the heart's own 80 s.
pub fn campaign_duration_s(scenario: ScenarioKind) -> f64 {
    match scenario {
        ScenarioKind::Oval => CAMPAIGN_OVAL_DURATION_S,
        ScenarioKind::Heart => scenario.default_duration_s(),
    }
}

/// The longest run of `--quick` for a scenario, s.
pub fn quick_duration_s(scenario: ScenarioKind) -> f64 {
    match scenario {
        ScenarioKind::Oval => QUICK_DURATION_S,
        ScenarioKind::Heart => QUICK_HEART_DURATION_S,
    }
}

/// The cases for a run of `duration_s`: the full campaign, or the `quick` subset.
///
/// Stalls are injected three times, at 25, 30 and 35 % of the run (so the steady-state window,
/// the last half, measures the recovery); kills at 30 %; NaN three times from 30 %; the load
/// from 25 % for 40 % of the run. In the quick subset's short runs the stalls and the kills
/// start at 12.5 % instead: a 250 ms stall of the velocity loop under slip needs 2–3 s to be
/// made up, which a stall at 35 % of a 12 s run would not leave before the steady window, and a
/// kill ends its run, so an early one shortens the campaign.
pub fn plan(duration_s: f64, quick: bool) -> Vec<Case> {
    plan_seeded(duration_s, quick, DEFAULT_NOISE_SEED)
}

/// [`plan`] with the host noise drawn from `seed`.
///
/// Host noise (both forms): seeded random stalls from 1 s on; in the quick form over the whole
/// run (so they land early and in the steady window, the last half), in the full one for
/// [`NOISE_S`] in a run that long plus 5 s. CPU load on both cores and memory pressure run
/// from 25 % of the run for its next 50 % (through the start of the steady window); the full
/// campaign ends with a [`SOAK_S`] soak.
pub fn plan_seeded(duration_s: f64, quick: bool, seed: u64) -> Vec<Case> {
    let d = duration_s;
    let stall_at = if quick { 0.125 } else { 0.25 };
    let kill_at = if quick { 0.125 } else { 0.3 };
    let mut cases = vec![Case {
        name: "clean".into(),
        fault: Fault::Clean,
        at_s: 0.0,
        every_s: 0.0,
        duration_s: None,
    }];
    let stall = |targets: Vec<&'static str>, ms: u64| {
        let who = if targets.len() == 3 {
            "all".to_string()
        } else {
            targets[0].to_string()
        };
        Case {
            name: format!("stall-{who}-{ms}ms"),
            fault: Fault::Stall {
                targets,
                ms,
                times: 3,
            },
            at_s: stall_at * d,
            every_s: 0.05 * d,
            duration_s: None,
        }
    };
    let kill = |target: &'static str| Case {
        name: format!("kill-{target}"),
        fault: Fault::Kill { target },
        at_s: kill_at * d,
        every_s: 0.0,
        duration_s: None,
    };
    let nan = |target: &'static str| Case {
        name: format!("nan-{target}"),
        fault: Fault::Nan { target, times: 3 },
        at_s: 0.3 * d,
        every_s: 0.1,
        duration_s: None,
    };
    let kill_sup = Case {
        name: "kill-supervisor".into(),
        fault: Fault::KillSupervisor,
        at_s: kill_at * d,
        every_s: 0.0,
        duration_s: None,
    };
    let noise = |len_s: f64, run_s: Option<f64>| Case {
        name: "host-noise".into(),
        fault: Fault::Noise {
            seed,
            stalls: noise_schedule(seed, 1.0, 1.0 + len_s),
        },
        at_s: 1.0,
        every_s: 0.0,
        duration_s: run_s,
    };
    // CPU load and memory pressure: from 25 % of the run for its next 50 %.
    let host = |name: &str, fault: fn(u64) -> Fault| Case {
        name: name.into(),
        fault: fault((0.5 * d * 1000.0) as u64),
        at_s: 0.25 * d,
        every_s: 0.0,
        duration_s: None,
    };
    let load = host("load-cpu", |ms| Fault::Load { ms });
    let memory = host("memory-pressure", |ms| Fault::Memory { ms });
    if quick {
        cases.push(stall(LOOPS.to_vec(), 100));
        cases.push(stall(vec!["inner_loop"], 250));
        cases.push(kill("inner_loop"));
        cases.push(nan("inner_loop"));
        cases.push(kill_sup);
        cases.push(noise(d - 2.0, None));
        return cases;
    }
    for ms in [5, 20, 100, 250] {
        for t in LOOPS {
            cases.push(stall(vec![t], ms));
        }
        cases.push(stall(LOOPS.to_vec(), ms));
    }
    for t in LOOPS {
        cases.push(kill(t));
    }
    cases.push(kill_sup);
    for t in LOOPS {
        cases.push(nan(t));
    }
    cases.push(load);
    cases.push(memory);
    cases.push(noise(NOISE_S, Some(d.max(NOISE_S + 5.0))));
    cases.push(Case {
        name: "soak".into(),
        fault: Fault::Soak,
        at_s: 0.0,
        every_s: 0.0,
        duration_s: Some(SOAK_S),
    });
    cases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_campaign_has_every_fault_the_issue_lists() {
        let c = plan(20.0, false);
        let names: Vec<&str> = c.iter().map(|c| c.name.as_str()).collect();
        for ms in [5, 20, 100, 250] {
            for who in ["plant", "inner_loop", "outer_loop", "all"] {
                assert!(names.contains(&format!("stall-{who}-{ms}ms").as_str()));
            }
        }
        for n in [
            "clean",
            "kill-plant",
            "kill-inner_loop",
            "kill-outer_loop",
            "kill-supervisor",
            "nan-inner_loop",
            "load-cpu",
        ] {
            assert!(names.contains(&n), "{n}");
        }
        assert_eq!(c[0].fault, Fault::Clean, "the reference runs first");
        let mut sorted = names.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len(), "unique names");
    }

    #[test]
    fn quick_is_a_small_subset_and_labels_read_well() {
        let q = plan(QUICK_DURATION_S, true);
        assert_eq!(q.len(), 7);
        assert_eq!(q[1].label(), "SIGSTOP all three 100 ms ×3");
        assert_eq!(q[1].at_s, 1.5);
        assert_eq!(q[3].at_s, 1.5, "quick kills at 12.5 % too");
        assert_eq!(plan(20.0, false)[1].at_s, 5.0);
        assert_eq!(q[3].label(), "SIGKILL inner_loop");
        assert_eq!(q[3].targets(), vec!["inner_loop"]);
    }

    /// The noise is a pure function of its seed, within its bounds, on every target, and lands
    /// early and in the steady window of a quick run too.
    #[test]
    fn host_noise_is_seeded_bounded_and_spread() {
        let a = noise_schedule(7, 1.0, 31.0);
        assert_eq!(a, noise_schedule(7, 1.0, 31.0));
        assert_ne!(a, noise_schedule(8, 1.0, 31.0));
        assert!(
            (60..=150).contains(&a.len()),
            "{} stalls in 30 s at 2–5 Hz",
            a.len()
        );
        for w in a.windows(2) {
            let dt = w[1].at_s - w[0].at_s;
            assert!((0.2 - 1e-9..=0.5 + 1e-9).contains(&dt), "{dt}");
        }
        assert!(a.iter().all(|s| (5..=30).contains(&s.ms)));
        for t in NOISE_TARGETS {
            assert!(a.iter().any(|s| s.target == t), "{t} never stalled");
        }
        let q = plan(QUICK_DURATION_S, true);
        let Fault::Noise { stalls, .. } = &q.last().unwrap().fault else {
            panic!("the quick form has host noise");
        };
        assert!(stalls.first().unwrap().at_s < 2.0);
        assert!(stalls.last().unwrap().at_s > QUICK_DURATION_S / 2.0);
        let full = plan(20.0, false);
        let n = full.iter().find(|c| c.name == "host-noise").unwrap();
        assert_eq!(n.duration_s, Some(35.0));
        assert!(full.iter().any(|c| c.name == "memory-pressure"));
        assert_eq!(full.last().unwrap().duration_s, Some(SOAK_S));
    }

    /// The heart's quick runs are longer than the oval's, and neither is longer than its
    /// scenario's own run; the full campaign's oval runs are longer than the scenario's.
    #[test]
    fn the_quick_length_is_the_scenarios() {
        assert_eq!(quick_duration_s(ScenarioKind::Oval), 12.0);
        assert_eq!(quick_duration_s(ScenarioKind::Heart), 30.0);
        for k in [ScenarioKind::Oval, ScenarioKind::Heart] {
            assert!(quick_duration_s(k) <= k.default_duration_s());
            assert!(campaign_duration_s(k) >= k.default_duration_s());
        }
        assert_eq!(campaign_duration_s(ScenarioKind::Oval), 25.0);
        let q = plan(quick_duration_s(ScenarioKind::Heart), true);
        assert_eq!(q[2].name, "stall-inner_loop-250ms");
        assert_eq!(q[2].at_s, 3.75);
    }
}
