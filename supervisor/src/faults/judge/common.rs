//! What every criterion reads of a case ([`Ctx`]), what they find ([`Findings`]), and the
//! criteria several fault kinds share: the run finished, the tracking error held, the safe
//! state was consistent.

use super::{tracking_tolerance_m, Limits, Observed, TruthFact};

/// One case's observation and limits, with the facts of its summary every criterion reads.
pub(super) struct Ctx<'a> {
    pub(super) obs: &'a Observed,
    pub(super) lim: &'a Limits,
    /// The run's `--json` summary.
    pub(super) s: Option<&'a serde_json::Value>,
    /// The summary's `failure`.
    pub(super) failure: Option<String>,
    /// The failure says the state diverged.
    pub(super) diverged: bool,
    /// What the run did: `finished`, `stopped: …`, `diverged …`, `killed`.
    pub(super) outcome: String,
    /// `error.tracking_mean_m`.
    pub(super) tracking: Option<f64>,
    /// Minus the reference run's.
    pub(super) tracking_delta: Option<f64>,
    /// NaN/inf messages rejected by every receiver.
    pub(super) rejected: u64,
    /// The first injection's start and end.
    pub(super) inj: Option<(u64, u64)>,
}

/// What the criteria found: what failed, and what they measured on the way.
#[derive(Default)]
pub(super) struct Findings {
    pub(super) reasons: Vec<String>,
    pub(super) detected_ms: Option<f64>,
    pub(super) safe_after_ticks: Option<u64>,
}

impl<'a> Ctx<'a> {
    pub(super) fn new(obs: &'a Observed, lim: &'a Limits) -> Ctx<'a> {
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
        Ctx {
            obs,
            lim,
            s,
            failure,
            diverged,
            outcome,
            tracking,
            tracking_delta,
            rejected,
            inj,
        }
    }

    /// The run finished (exit 0) and did not diverge.
    pub(super) fn finished(&self, reasons: &mut Vec<String>) {
        if self.obs.exit_code != Some(0) {
            reasons.push(format!("the run did not finish ({})", self.outcome));
        }
        if self.diverged {
            reasons.push("diverged".into());
        }
    }

    /// The tracking mean error is within [`tracking_tolerance_m`] of the reference run's.
    pub(super) fn tracking_ok(&self, reasons: &mut Vec<String>) {
        if let (Some(d), Some(clean)) = (self.tracking_delta, self.lim.clean_tracking_m) {
            let tol = tracking_tolerance_m(clean);
            if d.abs() > tol {
                reasons.push(format!(
                    "tracking mean error {:.2} mm from the reference run's (tolerance {:.2} mm)",
                    d * 1000.0,
                    tol * 1000.0
                ));
            }
        }
    }

    /// Safe state exactly while the torque is older than the timeout, the brake's torque then,
    /// and out of it at the end.
    pub(super) fn consistent(&self, reasons: &mut Vec<String>) {
        let (obs, lim) = (self.obs, self.lim);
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
        self.brake_applied(reasons);
        if obs.truths.last().is_some_and(|t| t.safe) {
            reasons.push("the plant is still in its safe state at the end".into());
        }
        if obs.truths.is_empty() {
            reasons.push("no plant/truth in the log".into());
        }
    }

    /// Every safe tick applies the brake of its wheel speeds (the first that does not is the
    /// reason).
    pub(super) fn brake_applied(&self, reasons: &mut Vec<String>) {
        if let Some((t, want)) = self
            .obs
            .truths
            .iter()
            .find_map(|t| t.brake_mismatch(&self.lim.brake).map(|w| (t, w)))
        {
            reasons.push(format!(
                "plant tick {}: safe state with the torque {:?}, where the brake gives {:?}",
                t.tick, t.applied, want
            ));
        }
    }

    /// The summary's gap events (`gaps.list`), empty without a summary.
    pub(super) fn gap_list(&self) -> Vec<serde_json::Value> {
        self.s
            .map(|s| s["gaps"]["list"].as_array().cloned().unwrap_or_default())
            .unwrap_or_default()
    }
}

/// Whether gap event `g` is a period gap of `process` that started within 20 ms of the
/// injection from `start` to `end` (CLOCK_MONOTONIC ns).
pub(super) fn gap_of(g: &serde_json::Value, process: &str, start: u64, end: u64) -> bool {
    g["process"] == process
        && g["kind"] == "period"
        && g["start_mono_ns"]
            .as_u64()
            .is_some_and(|g0| g0 + 20_000_000 >= start && g0 <= end + 20_000_000)
}

/// Index of a loop process in [`Limits::periods_ms`].
pub(super) fn process_index(p: &str) -> usize {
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
pub(super) fn safe_after(truths: &[TruthFact], at_ns: u64, window: u64) -> Option<u64> {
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
