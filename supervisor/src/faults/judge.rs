//! The pass criteria of `supervisor faults`, as a pure function of what a case produced.
//!
//! | fault | passes when |
//! |---|---|
//! | none (reference) | the run finishes (exit 0), no divergence |
//! | SIGSTOP of any loop or of all three, ≤ 250 ms | the run finishes, no divergence; tracking mean error (below) within 10 % (or 5 mm) of the reference run's; on every *plant/truth* tick the plant is in its safe state exactly when its torque is older than the timeout (and then applies the drive's brake of the wheel speeds of that tick's *plant/state*, `plant::watchdog::brake_torque`, bit for bit), and it is out of it at the end; a stall longer than the loop's period plus `realtime.gap_event_ms` left a `gap` event for the stalled process |
//! | SIGKILL of a loop | exit 1 with a failure naming the process, detected within [`KILL_DETECT_MS`]; for the velocity loop the plant is in its safe state within [`SAFE_WITHIN_TICKS`] plant ticks, for the position loop within its stale-reference bound (the velocity loop would hold v_d = 0 from then on), applying the brake; no panic |
//! | SIGKILL of the supervisor | every loop process gone within [`SUPERVISOR_KILL_GONE_MS`]; the log recovers; the next run starts without manual clean-up (and removes the dead run's files) |
//! | NaN from a loop | no panic; the NaN messages are rejected and counted by their receivers; the run finishes, or stops with the plant safe |
//! | CPU load | as a stall |
//!
//! Latencies are judged here, on the target machine, never in the test suite.
//!
//! The error judged is `error.tracking_mean_m`: the steady window's mean |D − M| without ±2 s
//! around each cusp of the reference. On a reference without cusps (the oval) it *is* the
//! steady-state mean, to the bit. At the heart's cusps the reference is slower than the lateral
//! slip, so no law can hold M on D there (M moves at least as fast as the slip); the default law
//! spins the robot about P, and which of two paths it leaves a cusp on depends on the state it
//! entered with, so the cusps' ±2 s excursions (130–230 mm in every run) change with any
//! perturbation, a stall of 5 ms as much as one of 250 ms. Judged by the steady mean, which
//! includes them, the emulated campaign on the heart failed 85 of 160 runs by +5.40 mm, none
//! diverging and all tracking within 3–4 mm between the cusps; judged by the tracking mean,
//! which keeps the recovery after each cusp beyond its ±2 s, all 160 pass (+2.62 mm at most).
//! BENCHMARKS.md, "Stall recovery of the position modes".

use super::plan::{Case, Fault};
use plant::watchdog::{brake_torque, Brake};
use serde::Serialize;

/// A killed loop must be named by the supervisor within this, ms.
pub const KILL_DETECT_MS: f64 = 20.0;
/// After a velocity or position loop is killed, the plant is safe within this many ticks.
pub const SAFE_WITHIN_TICKS: u64 = 3;
/// After the supervisor is killed, every loop is gone within this, ms.
pub const SUPERVISOR_KILL_GONE_MS: f64 = 100.0;
/// Steady-state error tolerance against the reference run: relative part.
pub const STEADY_REL_TOL: f64 = 0.10;
/// Steady-state error tolerance against the reference run: absolute floor, m.
pub const STEADY_ABS_TOL_M: f64 = 0.005;
/// A silence of the plant at least this long that no injection explains is a stall of the
/// host, ms (the VM's own hiccups of up to about 25 ms are common and are not counted).
pub const HOST_STALL_MS: f64 = 50.0;
/// An injection explains a silence that overlaps it widened by this on each side, ms.
pub const INJECTION_MARGIN_MS: f64 = 50.0;

/// One *plant/truth* message, as the judge needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthFact {
    /// Plant tick.
    pub tick: u64,
    /// Publication instant, CLOCK_MONOTONIC ns.
    pub publish_mono_ns: u64,
    /// Safe-state flag.
    pub safe: bool,
    /// Torque age, ticks.
    pub age_ticks: u64,
    /// Applied torque, N·m.
    pub applied: [f64; 2],
    /// Wheel speeds of *plant/state* at this tick, rad/s (None: not in the log).
    pub wheels: Option<[f64; 2]>,
}

impl TruthFact {
    /// A safe tick whose torque is not the drive's brake of its wheel speeds
    /// (`plant::watchdog::brake_torque`, bit for bit), returning what the brake gives. A tick
    /// whose *plant/state* is not in the log is held to zero torque, the brake's torque at any
    /// speed within the safe speed.
    fn brake_mismatch(&self, brake: &Brake) -> Option<[f64; 2]> {
        if !self.safe {
            return None;
        }
        let want = self.wheels.map_or([0.0; 2], |w| brake_torque(brake, w));
        let same = (0..2).all(|i| self.applied[i].to_bits() == want[i].to_bits());
        (!same).then_some(want)
    }
}

/// What happened after a SIGKILL of the supervisor.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct SupervisorKillFacts {
    /// Time from the kill until every loop process was gone, ms (None: some survived 2 s).
    pub children_gone_ms: Option<f64>,
    /// Messages `replay recover` kept from the killed run's log (None: it failed).
    pub recovered_messages: Option<u64>,
    /// Why recovery failed.
    pub recover_error: Option<String>,
    /// The next run's exit code.
    pub next_run_exit: Option<i32>,
    /// The next run reported removing the dead run's files.
    pub next_run_cleaned: bool,
    /// Shared-memory files of the dead run left after the next run.
    pub leftover_files: usize,
}

/// How a process's resident memory moved over a soak.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RssGrowth {
    /// The process.
    pub process: String,
    /// At the start (after the first seconds), bytes.
    pub start_bytes: u64,
    /// At the end, bytes.
    pub end_bytes: u64,
}

/// The most a process's resident memory may grow over the soak, bytes.
pub const SOAK_RSS_GROWTH_BYTES: u64 = 5 << 20;

/// Host-noise cases: the steady mean error may be this factor of the reference run's, plus
/// [`HOST_ABS_TOL_M`].
pub const HOST_REL_FACTOR: f64 = 2.0;
/// See [`HOST_REL_FACTOR`], m.
pub const HOST_ABS_TOL_M: f64 = 0.002;

/// Everything observed of one case.
#[derive(Debug, Clone, Default)]
pub struct Observed {
    /// Exit code of `supervisor run` (None: killed by a signal).
    pub exit_code: Option<i32>,
    /// A panic message appeared on stderr.
    pub panicked: bool,
    /// The run's `--json` summary (None when it printed none).
    pub summary: Option<serde_json::Value>,
    /// Each injection's start and end, CLOCK_MONOTONIC ns.
    pub injections: Vec<(u64, u64)>,
    /// *plant/truth* of the run's log, in tick order.
    pub truths: Vec<TruthFact>,
    /// For a SIGKILL of the supervisor.
    pub supervisor_kill: Option<SupervisorKillFacts>,
    /// Records lost anywhere on the way to the log (the log's `drops`: messages the
    /// supervisor never received, the recorder's queue and event lane); None: unreadable.
    pub lost_records: Option<u64>,
    /// Resident memory per process at the soak's start and end, bytes.
    pub rss: Vec<RssGrowth>,
}

/// Constants of the configuration the judge needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Tracking mean error of the reference run (module doc), m (None: no reference).
    pub clean_tracking_m: Option<f64>,
    /// Steady mean error of the reference run, m (None: no reference).
    pub clean_steady_m: Option<f64>,
    /// Plant torque timeout, ticks.
    pub timeout_ticks: u64,
    /// The velocity loop's stale-reference bound, plant ticks.
    pub stale_ticks: u64,
    /// The plant's safe-state brake.
    pub brake: Brake,
    /// `realtime.gap_event_ms`.
    pub gap_threshold_ms: f64,
    /// Periods of plant, inner_loop, outer_loop, ms.
    pub periods_ms: [f64; 3],
}

/// The judgement of one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Every criterion held.
    pub pass: bool,
    /// What failed, one line each.
    pub reasons: Vec<String>,
    /// What the run did: `finished`, `stopped: …`, `diverged …`, `killed`.
    pub outcome: String,
    /// Time from the injection to its detection, ms.
    pub detected_ms: Option<f64>,
    /// Plant ticks from the tick in progress at the injection to the first safe-state tick.
    pub safe_after_ticks: Option<u64>,
    /// Tracking mean error (`error.tracking_mean_m`, module doc), m.
    pub tracking_mean_m: Option<f64>,
    /// Minus the reference run's, m.
    pub tracking_delta_m: Option<f64>,
    /// Steady mean error of the run, m.
    pub steady_mean_m: Option<f64>,
    /// NaN/inf messages rejected by every receiver.
    pub rejected_non_finite: u64,
}

/// A stall of the whole host seen in a case's log: the plant, which no injection stopped then,
/// published nothing for `ms`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HostStall {
    /// The plant tick published after the silence.
    pub tick: u64,
    /// The silence, ms.
    pub ms: f64,
}

/// The silences of the plant (between consecutive *plant/truth* publications, in tick order)
/// of at least `threshold_ms` that overlap no injection widened by `margin_ms`: stalls of the
/// host, not of the fault under test. Pure.
pub fn host_stalls(
    truths: &[TruthFact],
    injections: &[(u64, u64)],
    threshold_ms: f64,
    margin_ms: f64,
) -> Vec<HostStall> {
    let margin = (margin_ms * 1e6) as u64;
    truths
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0].publish_mono_ns, w[1].publish_mono_ns);
            let ms = b.saturating_sub(a) as f64 / 1e6;
            let explained = injections
                .iter()
                .any(|&(s, e)| a <= e.saturating_add(margin) && b >= s.saturating_sub(margin));
            (ms >= threshold_ms && !explained).then_some(HostStall {
                tick: w[1].tick,
                ms,
            })
        })
        .collect()
}

fn process_index(p: &str) -> usize {
    match p {
        "plant" => 0,
        "inner_loop" => 1,
        _ => 2,
    }
}

fn rejected_total(summary: &serde_json::Value) -> u64 {
    let sum_map = |v: &serde_json::Value| -> u64 {
        v.as_object()
            .map(|m| m.values().filter_map(|x| x.as_u64()).sum())
            .unwrap_or(0)
    };
    let t = &summary["timing"];
    let mut n = sum_map(&t["supervisor_rejected_non_finite"]);
    for p in ["plant", "inner_loop", "outer_loop"] {
        n += sum_map(&t[p]["rejected_non_finite"]);
    }
    n
}

/// First safe-state tick within `window` ticks of the injection at `at_ns`, counted from the tick
/// in progress then (a safe tick much later is another event).
fn safe_after(truths: &[TruthFact], at_ns: u64, window: u64) -> Option<u64> {
    let in_progress = truths
        .iter()
        .rev()
        .find(|t| t.publish_mono_ns < at_ns)
        .map_or(0, |t| t.tick + 1);
    truths
        .iter()
        .find(|t| t.tick >= in_progress && t.safe)
        .map(|t| t.tick - in_progress)
        .filter(|&n| n <= window)
}

/// How far a case's tracking mean error (module doc) may be from the reference run's `clean` (m): 10 %
/// of it, or 5 mm if that is more.
pub fn tracking_tolerance_m(clean: f64) -> f64 {
    (STEADY_REL_TOL * clean).max(STEADY_ABS_TOL_M)
}

/// Applies the criteria of the module doc to one case.
pub fn judge(case: &Case, obs: &Observed, lim: &Limits) -> Verdict {
    let mut reasons = Vec::new();
    let s = obs.summary.as_ref();
    let failure = s.and_then(|s| s["failure"].as_str()).map(str::to_string);
    let diverged = failure.as_deref().is_some_and(|f| f.contains("diverged"));
    let outcome = match (&obs.exit_code, &failure) {
        (None, _) => "killed".to_string(),
        (Some(0), _) => "finished".to_string(),
        (Some(_), Some(f)) if diverged => f.clone(),
        (Some(_), Some(f)) => format!("stopped: {f}"),
        (Some(c), None) => format!("exit {c}"),
    };
    let tracking = s.and_then(|s| s["error"]["tracking_mean_m"].as_f64());
    let tracking_delta = match (tracking, lim.clean_tracking_m) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    let rejected = s.map(rejected_total).unwrap_or(0);
    let inj = obs.injections.first().copied();
    let mut detected_ms = None;
    let mut safe_after_ticks = None;
    if obs.panicked {
        reasons.push("a process panicked".into());
    }
    let finished = |reasons: &mut Vec<String>| {
        if obs.exit_code != Some(0) {
            reasons.push(format!("the run did not finish ({outcome})"));
        }
        if diverged {
            reasons.push("diverged".into());
        }
    };
    let tracking_ok = |reasons: &mut Vec<String>| {
        if let (Some(d), Some(clean)) = (tracking_delta, lim.clean_tracking_m) {
            let tol = tracking_tolerance_m(clean);
            if d.abs() > tol {
                reasons.push(format!(
                    "tracking mean error {:.2} mm from the reference run's (tolerance {:.2} mm)",
                    d * 1000.0,
                    tol * 1000.0
                ));
            }
        }
    };
    // Safe state exactly while the torque is older than the timeout, the brake's torque then, and
    // out of it at the end.
    let consistent = |reasons: &mut Vec<String>| {
        let bad = obs
            .truths
            .iter()
            .find(|t| t.safe != (t.age_ticks > lim.timeout_ticks));
        if let Some(t) = bad {
            reasons.push(format!(
                "plant tick {}: safe_state = {} with a torque {} ticks old (timeout {})",
                t.tick, t.safe as u8, t.age_ticks, lim.timeout_ticks
            ));
        }
        if let Some((t, want)) = obs
            .truths
            .iter()
            .find_map(|t| t.brake_mismatch(&lim.brake).map(|w| (t, w)))
        {
            reasons.push(format!(
                "plant tick {}: safe state with the torque {:?}, where the brake gives {:?}",
                t.tick, t.applied, want
            ));
        }
        if obs.truths.last().is_some_and(|t| t.safe) {
            reasons.push("the plant is still in its safe state at the end".into());
        }
        if obs.truths.is_empty() {
            reasons.push("no plant/truth in the log".into());
        }
    };
    match &case.fault {
        Fault::Clean => finished(&mut reasons),
        Fault::Stall { targets, ms, .. } => {
            finished(&mut reasons);
            tracking_ok(&mut reasons);
            consistent(&mut reasons);
            if let (Some((start, end)), Some(s)) = (inj, s) {
                let gaps = s["gaps"]["list"].as_array().cloned().unwrap_or_default();
                for t in targets {
                    let period = lim.periods_ms[process_index(t)];
                    let found = gaps.iter().find(|g| {
                        g["process"] == *t
                            && g["kind"] == "period"
                            && g["start_mono_ns"].as_u64().is_some_and(|g0| {
                                g0 + 20_000_000 >= start && g0 <= end + 20_000_000
                            })
                    });
                    match found {
                        Some(g) => {
                            let when = g["detected_mono_ns"].as_u64().unwrap_or_else(|| {
                                g["start_mono_ns"].as_u64().unwrap_or(start)
                                    + (g["duration_ms"].as_f64().unwrap_or(0.0) * 1e6) as u64
                            });
                            let d = when.saturating_sub(start) as f64 / 1e6;
                            detected_ms = Some(detected_ms.map_or(d, |x: f64| x.min(d)));
                        }
                        None if (*ms as f64) > period + lim.gap_threshold_ms + 1.0 => {
                            reasons.push(format!("no gap event for {t} after a {ms} ms stall"));
                        }
                        None => {}
                    }
                }
                // Ticks of the stall plus the timeout and some slack.
                let window = (end.saturating_sub(start) as f64 / 1e6 / lim.periods_ms[0]) as u64
                    + lim.timeout_ticks
                    + 20;
                safe_after_ticks = safe_after(&obs.truths, start, window);
            }
        }
        Fault::Load { .. } | Fault::Memory { .. } | Fault::Noise { .. } | Fault::Soak => {
            // Host noise: judged against the reference run with its own, looser rule.
            finished(&mut reasons);
            consistent(&mut reasons);
            let steady = s.and_then(|s| s["error"]["steady_mean_m"].as_f64());
            if let (Some(e), Some(clean)) = (steady, lim.clean_steady_m) {
                let bound = HOST_REL_FACTOR * clean + HOST_ABS_TOL_M;
                if e > bound {
                    reasons.push(format!(
                        "steady mean error {:.2} mm above {HOST_REL_FACTOR} × the reference \
                         run's {:.2} mm + {:.0} mm",
                        e * 1e3,
                        clean * 1e3,
                        HOST_ABS_TOL_M * 1e3
                    ));
                }
            } else if lim.clean_steady_m.is_some() {
                reasons.push("no steady mean error in the summary".into());
            }
            match obs.lost_records {
                Some(0) => {}
                Some(n) => reasons.push(format!("{n} records lost on the way to the log")),
                None => reasons.push("the log's drops could not be read".into()),
            }
            if let Fault::Noise { stalls, .. } = &case.fault {
                let gaps = s
                    .map(|s| s["gaps"]["list"].as_array().cloned().unwrap_or_default())
                    .unwrap_or_default();
                let mut missed = 0;
                for (st, &(start, end)) in stalls.iter().zip(&obs.injections) {
                    let period = match st.target {
                        "supervisor" => 1.0,
                        t => lim.periods_ms[process_index(t)],
                    };
                    if (st.ms as f64) <= period + lim.gap_threshold_ms + 1.0 {
                        continue;
                    }
                    let seen = gaps.iter().any(|g| {
                        g["process"] == st.target
                            && g["kind"] == "period"
                            && g["start_mono_ns"].as_u64().is_some_and(|g0| {
                                g0 + 20_000_000 >= start && g0 <= end + 20_000_000
                            })
                    });
                    missed += !seen as usize;
                }
                if missed > 0 {
                    reasons.push(format!("{missed} stalls left no gap event in the log"));
                }
            }
            for r in &obs.rss {
                let grown = r.end_bytes.saturating_sub(r.start_bytes);
                if grown > SOAK_RSS_GROWTH_BYTES {
                    reasons.push(format!(
                        "{} grew {:.1} MB over the soak (limit {} MB)",
                        r.process,
                        grown as f64 / 1048576.0,
                        SOAK_RSS_GROWTH_BYTES >> 20
                    ));
                }
            }
            if matches!(case.fault, Fault::Soak) && obs.rss.is_empty() {
                reasons.push("no memory samples of the soak".into());
            }
        }
        Fault::Kill { target } => {
            if obs.exit_code != Some(1) {
                reasons.push(format!("exit code {:?}, expected 1", obs.exit_code));
            }
            if !failure.as_deref().is_some_and(|f| f.contains(target)) {
                reasons.push(format!("the failure does not name {target}: {failure:?}"));
            }
            if let (Some((start, _)), Some(f_ns)) =
                (inj, s.and_then(|s| s["failure_mono_ns"].as_u64()))
            {
                let d = f_ns.saturating_sub(start) as f64 / 1e6;
                detected_ms = Some(d);
                if d > KILL_DETECT_MS {
                    reasons.push(format!("named after {d:.1} ms (limit {KILL_DETECT_MS} ms)"));
                }
            } else {
                reasons.push("no failure time in the summary".into());
            }
            if *target != "plant" {
                // The velocity loop's death: the torque timeout and the SAFE latch, whichever
                // comes first. The position loop's: the SAFE latch, which waits for the kernel
                // to finish the process (its teardown took 3.5 ms once, 4 plant ticks), and at
                // the latest the velocity loop's stale-reference stop.
                let limit = if *target == "outer_loop" {
                    lim.stale_ticks
                } else {
                    SAFE_WITHIN_TICKS
                };
                safe_after_ticks = inj.and_then(|(start, _)| safe_after(&obs.truths, start, 1000));
                match safe_after_ticks {
                    Some(n) if n <= limit => {}
                    Some(n) => reasons.push(format!("plant safe after {n} ticks (limit {limit})")),
                    None => reasons.push("the plant never entered its safe state".into()),
                }
                if let Some((t, want)) = obs
                    .truths
                    .iter()
                    .find_map(|t| t.brake_mismatch(&lim.brake).map(|w| (t, w)))
                {
                    reasons.push(format!(
                        "plant tick {}: safe state with the torque {:?}, where the brake gives {:?}",
                        t.tick, t.applied, want
                    ));
                }
            }
        }
        Fault::KillSupervisor => match &obs.supervisor_kill {
            None => reasons.push("nothing observed after the kill".into()),
            Some(k) => {
                detected_ms = k.children_gone_ms;
                match k.children_gone_ms {
                    Some(ms) if ms <= SUPERVISOR_KILL_GONE_MS => {}
                    Some(ms) => reasons.push(format!(
                        "loops gone after {ms:.1} ms (limit {SUPERVISOR_KILL_GONE_MS} ms)"
                    )),
                    None => reasons.push("a loop process survived its supervisor".into()),
                }
                match k.recovered_messages {
                    Some(n) if n > 0 => {}
                    Some(_) => reasons.push("the recovered log holds no message".into()),
                    None => reasons.push(format!(
                        "the log does not recover: {}",
                        k.recover_error.as_deref().unwrap_or("?")
                    )),
                }
                if k.next_run_exit != Some(0) {
                    reasons.push(format!("the next run exited {:?}", k.next_run_exit));
                }
                if !k.next_run_cleaned || k.leftover_files > 0 {
                    reasons.push(format!(
                        "the dead run's files were not removed by the next run ({} left)",
                        k.leftover_files
                    ));
                }
            }
        },
        Fault::Nan { times, .. } => {
            let safe_stop =
                obs.exit_code == Some(1) && obs.truths.last().is_some_and(|t| t.safe) && !diverged;
            if obs.exit_code != Some(0) && !safe_stop {
                reasons.push(format!("neither finished nor stopped safely ({outcome})"));
            }
            if rejected < *times as u64 {
                reasons.push(format!(
                    "{rejected} non-finite messages rejected, {times} sent"
                ));
            }
        }
    }
    Verdict {
        pass: reasons.is_empty(),
        reasons,
        outcome,
        detected_ms,
        safe_after_ticks,
        tracking_mean_m: tracking,
        tracking_delta_m: tracking_delta,
        steady_mean_m: s.and_then(|s| s["error"]["steady_mean_m"].as_f64()),
        rejected_non_finite: rejected,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::faults::plan::plan;
    use serde_json::json;

    const MS: u64 = 1_000_000;

    fn limits() -> Limits {
        Limits {
            clean_tracking_m: Some(0.08),
            clean_steady_m: Some(0.08),
            stale_ticks: 50,
            timeout_ticks: 2,
            brake: Brake::from_config(&msgs::config::Config::default()),
            gap_threshold_ms: 5.0,
            periods_ms: [1.0, 1.0, 4.0],
        }
    }

    fn case(name: &str) -> Case {
        plan(20.0, false)
            .into_iter()
            .find(|c| c.name == name)
            .unwrap()
    }

    fn truths(safe_from: Option<u64>, until: u64) -> Vec<TruthFact> {
        (0..until)
            .map(|k| {
                let safe = safe_from.is_some_and(|s| k >= s && k < s + 5);
                TruthFact {
                    tick: k,
                    publish_mono_ns: k * MS,
                    safe,
                    age_ticks: if safe { 3 } else { 0 },
                    applied: if safe { [0.0; 2] } else { [1.0, 2.0] },
                    wheels: Some([5.0, -5.0]),
                }
            })
            .collect()
    }

    /// A stall case's summary with the tracking mean `tracking`; its steady mean, which the
    /// judge does not read (module doc), is 50 mm more, as if the cusps had moved.
    fn stall_summary(tracking: f64) -> serde_json::Value {
        json!({
            "failure": null,
            "error": {"tracking_mean_m": tracking, "steady_mean_m": tracking + 0.05},
            "gaps": {"list": [{"process": "inner_loop", "kind": "period",
                "start_mono_ns": 100 * MS, "duration_ms": 101.0,
                "detected_mono_ns": 107 * MS}]},
            "timing": {}
        })
    }

    /// A silence of the plant is the host's only where no injection (widened by the margin)
    /// overlaps it, and only from the threshold up.
    #[test]
    fn host_stalls_are_silences_no_injection_explains() {
        let mut t = truths(None, 1000);
        // Silences (the period of 1 ms plus a delay): 61 ms before tick 200, 49 ms before 400,
        // 121 ms before 700 (every tick from there on is published that much later).
        for (from, ms) in [(200, 60), (400, 48), (700, 120)] {
            for x in t.iter_mut().filter(|x| x.tick >= from) {
                x.publish_mono_ns += ms * MS;
            }
        }
        let all = host_stalls(&t, &[], HOST_STALL_MS, INJECTION_MARGIN_MS);
        let ticks: Vec<u64> = all.iter().map(|h| h.tick).collect();
        assert_eq!(ticks, vec![200, 700], "{all:?}");
        assert!((all[0].ms - 61.0).abs() < 1e-9 && (all[1].ms - 121.0).abs() < 1e-9);
        // An injection ending 40 ms before the silence at 700 explains it; one ending 60 ms
        // before does not.
        let silence_start = t[699].publish_mono_ns;
        let near = [(silence_start - 100 * MS, silence_start - 40 * MS)];
        let far = [(silence_start - 100 * MS, silence_start - 60 * MS)];
        let ticks = |inj: &[(u64, u64)]| -> Vec<u64> {
            host_stalls(&t, inj, HOST_STALL_MS, INJECTION_MARGIN_MS)
                .iter()
                .map(|h| h.tick)
                .collect()
        };
        assert_eq!(ticks(&near), vec![200]);
        assert_eq!(ticks(&far), vec![200, 700]);
        // A SIGSTOP of the plant itself is the injection.
        let own = [(t[199].publish_mono_ns + MS, t[200].publish_mono_ns - MS)];
        assert_eq!(ticks(&own), vec![700]);
        assert!(host_stalls(&[], &[], HOST_STALL_MS, INJECTION_MARGIN_MS).is_empty());
    }

    #[test]
    fn a_recovered_stall_passes_with_its_detection_and_safe_ticks() {
        let obs = Observed {
            exit_code: Some(0),
            summary: Some(stall_summary(0.081)),
            injections: vec![(100 * MS + 300_000, 200 * MS)],
            truths: truths(Some(103), 1000),
            ..Observed::default()
        };
        let v = judge(&case("stall-inner_loop-100ms"), &obs, &limits());
        assert!(v.pass, "{:?}", v.reasons);
        assert_eq!(v.outcome, "finished");
        assert!((v.detected_ms.unwrap() - 6.7).abs() < 1e-9);
        assert_eq!(v.safe_after_ticks, Some(2));
        assert!((v.tracking_delta_m.unwrap() - 0.001).abs() < 1e-12);
    }

    #[test]
    fn a_stall_fails_on_error_inconsistent_safety_or_a_missing_trace() {
        let mut obs = Observed {
            exit_code: Some(0),
            summary: Some(stall_summary(0.095)),
            injections: vec![(100 * MS, 200 * MS)],
            truths: truths(None, 1000),
            ..Observed::default()
        };
        obs.truths[500].age_ticks = 9; // old torque but not safe
        obs.truths[999].safe = true; // and safe at the end, with a torque
        obs.truths[999].age_ticks = 9;
        let v = judge(&case("stall-plant-100ms"), &obs, &limits());
        assert!(!v.pass);
        let all = v.reasons.join("\n");
        assert!(all.contains("tracking mean error 15.00 mm"), "{all}");
        assert!(all.contains("plant tick 500: safe_state = 0"), "{all}");
        assert!(
            all.contains("plant tick 999: safe state with the torque [1.0, 2.0], where the brake gives [0.0, 0.0]"),
            "{all}"
        );
        assert!(all.contains("still in its safe state"), "{all}");
        assert!(all.contains("no gap event for plant"), "{all}");
    }

    /// The safe state's torque is judged against the brake of the logged wheel speeds: zero
    /// within the safe speed, the excess braked beyond it; a tick without its state is held to
    /// zero.
    #[test]
    fn a_safe_tick_must_apply_the_brake_of_its_wheel_speeds() {
        let b = limits().brake;
        let mut t = truths(Some(10), 20)[10];
        assert_eq!(t.brake_mismatch(&b), None, "within the safe speed: zero");
        t.wheels = Some([40.0, -3.0]);
        assert_eq!(t.brake_mismatch(&b), Some([-200.0, 0.0]), "coasting");
        t.applied = [-200.0, 0.0];
        assert_eq!(t.brake_mismatch(&b), None);
        t.wheels = None;
        assert_eq!(
            t.brake_mismatch(&b),
            Some([0.0, 0.0]),
            "no state: zero expected"
        );
        t.applied = [0.0, 0.0];
        assert_eq!(t.brake_mismatch(&b), None);
        let mut running = truths(None, 1)[0];
        running.wheels = Some([100.0, 100.0]);
        assert_eq!(
            running.brake_mismatch(&b),
            None,
            "not safe: the loop's torque"
        );
    }

    #[test]
    fn a_divergence_fails_every_case() {
        let obs = Observed {
            exit_code: Some(1),
            summary: Some(json!({"failure": "diverged at t = 7.0 s", "error": {}, "timing": {}})),
            truths: truths(None, 10),
            ..Observed::default()
        };
        for name in ["clean", "stall-all-20ms", "load-cpu", "nan-plant"] {
            let v = judge(&case(name), &obs, &limits());
            assert!(!v.pass, "{name}");
            assert!(v.outcome.contains("diverged"));
        }
    }

    #[test]
    fn a_kill_must_be_named_fast_and_make_the_plant_safe() {
        let mut obs = Observed {
            exit_code: Some(1),
            summary: Some(json!({"failure": "inner_loop exited (signal 9)",
                "failure_mono_ns": 102 * MS + 500_000, "error": {}, "timing": {}})),
            injections: vec![(100 * MS + 100_000, 100 * MS + 100_000)],
            truths: truths(Some(103), 110),
            ..Observed::default()
        };
        let v = judge(&case("kill-inner_loop"), &obs, &limits());
        assert!(v.pass, "{:?}", v.reasons);
        assert_eq!(v.safe_after_ticks, Some(2));
        assert!((v.detected_ms.unwrap() - 2.4).abs() < 1e-9);
        obs.truths = truths(Some(105), 110);
        obs.summary.as_mut().unwrap()["failure_mono_ns"] = json!(150 * MS);
        let v = judge(&case("kill-inner_loop"), &obs, &limits());
        let all = v.reasons.join("\n");
        assert!(all.contains("plant safe after 4 ticks"), "{all}");
        assert!(all.contains("named after 49.9 ms"), "{all}");
        let v = judge(&case("kill-outer_loop"), &obs, &limits());
        assert!(v
            .reasons
            .iter()
            .any(|r| r.contains("does not name outer_loop")));
    }

    #[test]
    fn nan_must_be_rejected_and_counted() {
        let mut obs = Observed {
            exit_code: Some(0),
            summary: Some(json!({"failure": null, "error": {},
                "timing": {"plant": {"rejected_non_finite": {"inner/torque": 3}},
                           "supervisor_rejected_non_finite": {"inner/torque": 3}}})),
            truths: truths(None, 10),
            ..Observed::default()
        };
        let v = judge(&case("nan-inner_loop"), &obs, &limits());
        assert!(v.pass, "{:?}", v.reasons);
        assert_eq!(v.rejected_non_finite, 6);
        obs.summary = Some(json!({"failure": null, "error": {}, "timing": {}}));
        obs.panicked = true;
        let v = judge(&case("nan-inner_loop"), &obs, &limits());
        assert_eq!(v.reasons.len(), 2, "{:?}", v.reasons);
    }

    #[test]
    fn a_supervisor_kill_needs_dead_children_a_recoverable_log_and_a_clean_next_run() {
        let mut obs = Observed {
            exit_code: None,
            supervisor_kill: Some(SupervisorKillFacts {
                children_gone_ms: Some(31.0),
                recovered_messages: Some(5000),
                recover_error: None,
                next_run_exit: Some(0),
                next_run_cleaned: true,
                leftover_files: 0,
            }),
            ..Observed::default()
        };
        let v = judge(&case("kill-supervisor"), &obs, &limits());
        assert!(v.pass, "{:?}", v.reasons);
        assert_eq!(v.outcome, "killed");
        obs.supervisor_kill = Some(SupervisorKillFacts {
            children_gone_ms: None,
            ..SupervisorKillFacts::default()
        });
        let v = judge(&case("kill-supervisor"), &obs, &limits());
        assert_eq!(v.reasons.len(), 4, "{:?}", v.reasons);
    }

    /// The host-noise rule: a steady mean within 2 × the reference's + 2 mm, nothing lost, a
    /// gap event for each stall long enough to leave one, and for the soak at most 5 MB of
    /// growth; each breach is its own reason.
    #[test]
    fn host_noise_is_judged_by_steady_mean_losses_gaps_and_memory() {
        use crate::faults::plan::{Fault, NoiseStall};
        let noise = Case {
            name: "host-noise".into(),
            fault: Fault::Noise {
                seed: 1,
                stalls: vec![
                    NoiseStall {
                        at_s: 1.0,
                        target: "inner_loop",
                        ms: 20,
                    },
                    NoiseStall {
                        at_s: 1.3,
                        target: "outer_loop",
                        ms: 6,
                    },
                ],
            },
            at_s: 1.0,
            every_s: 0.0,
            duration_s: None,
        };
        let summary = |steady: f64, gap: bool| {
            json!({
                "failure": null,
                "error": {"tracking_mean_m": steady, "steady_mean_m": steady},
                "gaps": {"list": if gap { json!([{"process": "inner_loop", "kind": "period",
                    "start_mono_ns": 100 * MS, "duration_ms": 21.0}]) } else { json!([]) }},
                "timing": {}
            })
        };
        let obs = |steady: f64, gap: bool, lost: u64| Observed {
            exit_code: Some(0),
            summary: Some(summary(steady, gap)),
            // The second stall (6 ms on a 4 ms loop) is too short for a gap event.
            injections: vec![(100 * MS, 120 * MS), (400 * MS, 406 * MS)],
            truths: truths(None, 1000),
            lost_records: Some(lost),
            ..Observed::default()
        };
        let lim = limits(); // reference 80 mm: the bound is 162 mm
        assert!(judge(&noise, &obs(0.161, true, 0), &lim).pass);
        let v = judge(&noise, &obs(0.163, true, 0), &lim);
        assert!(
            !v.pass && v.reasons[0].contains("steady mean error 163.00 mm"),
            "{:?}",
            v.reasons
        );
        let v = judge(&noise, &obs(0.1, false, 0), &lim);
        assert_eq!(
            v.reasons,
            vec!["1 stalls left no gap event in the log".to_string()]
        );
        let v = judge(&noise, &obs(0.1, true, 3), &lim);
        assert_eq!(
            v.reasons,
            vec!["3 records lost on the way to the log".to_string()]
        );
        let soak = Case {
            name: "soak".into(),
            fault: Fault::Soak,
            at_s: 0.0,
            every_s: 0.0,
            duration_s: Some(600.0),
        };
        let grow = |by: u64| Observed {
            rss: vec![RssGrowth {
                process: "supervisor".into(),
                start_bytes: 30 << 20,
                end_bytes: (30 << 20) + by,
            }],
            ..obs(0.1, true, 0)
        };
        assert!(judge(&soak, &grow(SOAK_RSS_GROWTH_BYTES), &lim).pass);
        let v = judge(&soak, &grow(SOAK_RSS_GROWTH_BYTES + 1), &lim);
        assert!(
            v.reasons[0].starts_with("supervisor grew 5.0 MB"),
            "{:?}",
            v.reasons
        );
        let v = judge(
            &soak,
            &Observed {
                rss: vec![],
                ..grow(0)
            },
            &lim,
        );
        assert_eq!(v.reasons, vec!["no memory samples of the soak".to_string()]);
    }
}
