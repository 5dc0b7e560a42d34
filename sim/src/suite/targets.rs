//! The targets, what a case measures, and the rule that judges it; the gap's figures
//! and the compute-time percentile.

use serde::Serialize;

/// The gap run's stall of the velocity loop, ms.
pub const GAP_MS: f64 = 100.0;
/// Back within this error after the gap, m.
pub const RECOVERY_BAND_M: f64 = 0.010;
/// … and staying within it this long (or to the end of the run), s.
pub const RECOVERY_HOLD_S: f64 = 1.0;
/// The gap peak is taken from the gap's start to this long after its end, s.
pub const GAP_PEAK_WINDOW_S: f64 = 5.0;

/// The targets at one torque limit, for a feasible path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Targets {
    /// Steady mean error, m (≤).
    pub steady_mean_m: f64,
    /// Steady max error, m (≤).
    pub steady_max_m: f64,
    /// Peak error after the gap, m (≤).
    pub gap_peak_m: f64,
    /// Back within [`RECOVERY_BAND_M`] after the gap's end, s (≤).
    pub gap_recovery_s: f64,
}

impl Targets {
    /// Without a limit: 5 mm mean, 20 mm max; with one (the issue names 20 and 50 N·m; any
    /// limit is judged so): 10 mm, 30 mm. The gap: peak ≤ 0.2 m, back within 10 mm in ≤ 3 s.
    pub fn at(limit_nm: Option<f64>) -> Targets {
        let (mean, max) = match limit_nm {
            None => (0.005, 0.020),
            Some(_) => (0.010, 0.030),
        };
        Targets {
            steady_mean_m: mean,
            steady_max_m: max,
            gap_peak_m: 0.2,
            gap_recovery_s: 3.0,
        }
    }
}

/// What a case measured; `None` where the run that gives it diverged (or, for the recovery,
/// where the error never came back).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Measures {
    /// Steady mean |D − M|, m.
    pub steady_mean_m: Option<f64>,
    /// Steady max |D − M|, m.
    pub steady_max_m: Option<f64>,
    /// Settling time, s (None: never, or diverged).
    pub settling_s: Option<f64>,
    /// Peak |τ| over the clean run, N·m.
    pub torque_peak_nm: Option<f64>,
    /// p99 of the position law's step, µs.
    pub compute_p99_us: Option<f64>,
    /// Peak |D − M| after the gap, m.
    pub gap_peak_m: Option<f64>,
    /// From the gap's end until back within 10 mm, s.
    pub gap_recovery_s: Option<f64>,
}

/// A case's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "verdict", content = "misses")]
pub enum Judgement {
    /// Feasible, every target met.
    Pass,
    /// Feasible, these targets missed (one line each).
    Miss(Vec<String>),
    /// Infeasible at this limit: reported, not judged.
    NotJudged,
}

impl Judgement {
    /// PASS, MISS or — (the table's column).
    pub fn label(&self) -> &'static str {
        match self {
            Judgement::Pass => "PASS",
            Judgement::Miss(_) => "MISS",
            Judgement::NotJudged => "—",
        }
    }
}

/// The target rule: on a feasible path, every measure within [`Targets::at`]`(limit)`; a
/// missing measure (a diverged run, no recovery) misses. Infeasible: not judged.
pub fn judge(limit_nm: Option<f64>, feasible: bool, m: &Measures) -> Judgement {
    if !feasible {
        return Judgement::NotJudged;
    }
    let t = Targets::at(limit_nm);
    let mut misses = Vec::new();
    let mut at_most = |what: &str, v: Option<f64>, bound: f64, unit: &str, scale: f64| match v {
        Some(v) if v <= bound => {}
        Some(v) => misses.push(format!(
            "{what} {:.1} {unit} > {:.1} {unit}",
            v * scale,
            bound * scale
        )),
        None => misses.push(format!("{what}: none (diverged or never)")),
    };
    at_most("steady mean", m.steady_mean_m, t.steady_mean_m, "mm", 1e3);
    at_most("steady max", m.steady_max_m, t.steady_max_m, "mm", 1e3);
    at_most("gap peak", m.gap_peak_m, t.gap_peak_m, "mm", 1e3);
    at_most(
        "gap recovery to 10 mm",
        m.gap_recovery_s,
        t.gap_recovery_s,
        "s",
        1.0,
    );
    if misses.is_empty() {
        Judgement::Pass
    } else {
        Judgement::Miss(misses)
    }
}

/// The gap's figures from an error series `(t, |D − M|)` in time order, the gap spanning
/// `[gap_start_s, gap_end_s)`: (peak error from the gap's start to [`GAP_PEAK_WINDOW_S`]
/// after its end, time from its end until the error is within [`RECOVERY_BAND_M`] and stays
/// so for [`RECOVERY_HOLD_S`] or to the series' end). Peak None without samples in the window;
/// recovery None if the error never comes back.
pub fn gap_figures(
    series: impl IntoIterator<Item = (f64, f64)>,
    gap_start_s: f64,
    gap_end_s: f64,
) -> (Option<f64>, Option<f64>) {
    let mut peak: Option<f64> = None;
    let mut within_since: Option<f64> = None;
    let mut recovery = None;
    for (t, e) in series {
        if t >= gap_start_s && t <= gap_end_s + GAP_PEAK_WINDOW_S {
            peak = Some(peak.map_or(e, |p| p.max(e)));
        }
        if t < gap_end_s || recovery.is_some() {
            continue;
        }
        if e <= RECOVERY_BAND_M {
            let since = *within_since.get_or_insert(t);
            if t - since >= RECOVERY_HOLD_S {
                recovery = Some(since - gap_end_s);
            }
        } else {
            within_since = None;
        }
    }
    // Within to the end of the run, though for less than the hold: back all the same.
    let recovery = recovery.or(within_since.map(|s| s - gap_end_s));
    (peak, recovery)
}

/// The p-quantile (0..=1) of `ns` by nearest rank, in µs; None for no samples.
pub fn p99_us(ns: &[u32]) -> Option<f64> {
    if ns.is_empty() {
        return None;
    }
    let mut v = ns.to_vec();
    v.sort_unstable();
    let rank = ((0.99 * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1] as f64 / 1e3)
}
