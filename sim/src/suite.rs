//! `supervisor suite`: every position law on a fixed table of paths, at several torque limits,
//! judged against the targets on the paths that are feasible (SPEC §8).
//!
//! Theory of operation. A suite is a list of [`Case`]s, one per (controller, limit, path): the
//! controllers and limits come from the command line, the paths from the table [`PATHS`] (or
//! its CI-sized subset, [`Plan::quick`]). Each case is two in-process lockstep runs of the same
//! configuration ([`run_case`]):
//!
//! - the *clean* run ([`Simulator`], every position-law step timed) gives the steady mean and
//!   max error, the settling time, the peak |τ| over the whole run (start-up included) and the
//!   99th percentile of the law's compute time per step;
//! - the *gap* run ([`Simulator::with_stalls`]) stalls the velocity loop for [`GAP_MS`] at the
//!   path's gap time, so the plant's watchdog applies its safe torque (zero up to the safe
//!   speed), and gives the peak error after the gap and the time it takes to come back within
//!   [`RECOVERY_BAND_M`] ([`gap_figures`]).
//!
//! Every case's configuration is the base one (the embedded default or `--config`, under all of
//! SPEC §2 unless it says otherwise) with, in this order: `scenario.path`, `controller.law`, the
//! path's own parameters from [`PATHS`], `scenario.duration_s`, `scenario.start_offset =
//! [0, 0.3, 0]` ([`START_OFFSET`]), the user's `--set`s, and last the case's torque limit
//! (`robot.torque_limit_nm`, none = no limit). The start offset is the same for every path: a
//! path without its own start pose (all but the paper's oval and heart, which keep theirs)
//! starts on its tangent at t = 0, 0.3 m to its left, heading along it.
//!
//! Measures (all from the project's metrics, `crate::metrics`):
//! - steady mean and max error: `tracking_mean_m`, `tracking_max_m`, the last half of the run
//!   without ±2 s around the reference's cusps (the heart's; on paths without cusps they are
//!   the plain steady figures);
//! - settling time: `settling_s` (|D − M| stays within `metrics.settle_band_m` to the end);
//! - peak τ: `torque_peak_nm`, max |τ| over both wheels and the whole clean run;
//! - compute p99: the 99th percentile (nearest rank) of the wall time of `PositionLaw::step`
//!   over the clean run, µs, measured on the machine the suite ran on while the other cases
//!   ran beside it: a figure to compare laws with, never a target (STYLE §7);
//! - gap peak: max |D − M| from the gap's start to [`GAP_PEAK_WINDOW_S`] after its end;
//! - gap recovery: from the gap's end to the first instant after which |D − M| stays within
//!   [`RECOVERY_BAND_M`] for [`RECOVERY_HOLD_S`] (or to the end of the run, if that is
//!   sooner); `None` if it never does.
//!
//! Targets ([`Targets::at`], judged by [`judge`]) hold on a path feasible at the case's limit
//! (SPEC §8, `feasibility::report(..).feasible_at(limit)`); an infeasible path is reported
//! and not judged. A run that diverges on a feasible path misses.

use crate::feasibility;
use crate::metrics::Metrics;
use crate::plots;
use crate::trace::TraceRow;
use crate::ConfigSource;
use crate::{EmulatedStall, SimError, Simulator, StalledLoop};
use msgs::config::Config;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One path of the suite: an id, a built-in and its `--set`-style parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathEntry {
    /// Short id, e.g. `circle-r2-v1.5` (the table's `path` column and the PNG's name).
    pub id: &'static str,
    /// The built-in (`scenario.path`).
    pub path: &'static str,
    /// Its parameters, as `(dotted key, TOML value)`.
    pub sets: &'static [(&'static str, &'static str)],
    /// Run length, s.
    pub duration_s: f64,
    /// Start of the gap run's stall of the velocity loop, s.
    pub gap_at_s: f64,
}

const fn entry(
    id: &'static str,
    path: &'static str,
    sets: &'static [(&'static str, &'static str)],
) -> PathEntry {
    PathEntry {
        id,
        path,
        sets,
        duration_s: 30.0,
        gap_at_s: 15.0,
    }
}

/// The suite's paths (one table; adding a path: one line). All 30 s with the gap at 15 s,
/// except the heart: 80 s (two laps) with the gap at 30 s.
pub const PATHS: &[PathEntry] = &[
    entry("oval", "oval", &[]),
    PathEntry {
        duration_s: 80.0,
        gap_at_s: 30.0,
        ..entry("heart", "heart", &[])
    },
    entry(
        "circle-r0.6-v0.8",
        "circle",
        &[
            ("scenario.circle.radius_m", "0.6"),
            ("scenario.circle.speed_mps", "0.8"),
        ],
    ),
    entry(
        "circle-r2-v1.5",
        "circle",
        &[
            ("scenario.circle.radius_m", "2.0"),
            ("scenario.circle.speed_mps", "1.5"),
        ],
    ),
    entry(
        "circle-r4-v1.5",
        "circle",
        &[
            ("scenario.circle.radius_m", "4.0"),
            ("scenario.circle.speed_mps", "1.5"),
        ],
    ),
    entry(
        "circle-r5-v2-cw",
        "circle",
        &[
            ("scenario.circle.radius_m", "5.0"),
            ("scenario.circle.speed_mps", "2.0"),
            ("scenario.circle.clockwise", "true"),
        ],
    ),
    entry(
        "figure8-a4-t12",
        "figure8",
        &[
            ("scenario.figure8.size_m", "4.0"),
            ("scenario.figure8.period_s", "12.0"),
        ],
    ),
    entry("lane_change", "lane_change", &[]),
    entry("sine_lane", "sine_lane", &[]),
    entry("rounded_rect", "rounded_rect", &[]),
    entry("random-1", "random", &[("scenario.random.seed", "1")]),
    entry("random-2", "random", &[("scenario.random.seed", "2")]),
    entry("random-3", "random", &[("scenario.random.seed", "3")]),
    entry("random-4", "random", &[("scenario.random.seed", "4")]),
];

/// `--quick`'s paths (ids of [`PATHS`]).
pub const QUICK_PATHS: [&str; 4] = ["oval", "circle-r2-v1.5", "lane_change", "random-1"];
/// `--quick`'s run length, s.
pub const QUICK_DURATION_S: f64 = 12.0;
/// `--quick`'s gap start, s.
pub const QUICK_GAP_AT_S: f64 = 6.0;
/// `--quick`'s limits, N·m (None = no limit).
pub const QUICK_LIMITS: [Option<f64>; 2] = [None, Some(20.0)];
/// The default limits, N·m (None = no limit).
pub const DEFAULT_LIMITS: [Option<f64>; 3] = [None, Some(50.0), Some(20.0)];

/// `scenario.start_offset` of every path without its own start pose: [along m, left m,
/// heading rad]: on the tangent at t = 0, 0.3 m to the left.
pub const START_OFFSET: [f64; 3] = [0.0, 0.3, 0.0];
/// The gap run's stall of the velocity loop, ms.
pub const GAP_MS: f64 = 100.0;
/// Back within this error after the gap, m.
pub const RECOVERY_BAND_M: f64 = 0.010;
/// … and staying within it this long (or to the end of the run), s.
pub const RECOVERY_HOLD_S: f64 = 1.0;
/// The gap peak is taken from the gap's start to this long after its end, s.
pub const GAP_PEAK_WINDOW_S: f64 = 5.0;
/// Every how many plant ticks the clean run's track is kept for its figure.
const PLOT_DECIMATION: usize = 10;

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

/// One path as a suite runs it (its length and gap time, from the table or `--quick`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PathRun {
    /// The table's entry.
    pub entry: PathEntry,
    /// Run length, s.
    pub duration_s: f64,
    /// Gap start, s.
    pub gap_at_s: f64,
}

/// What a suite runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Position laws, the first judged for the exit code.
    pub controllers: Vec<String>,
    /// Torque limits, N·m (None = no limit).
    pub limits: Vec<Option<f64>>,
    /// Paths.
    pub paths: Vec<PathRun>,
}

impl Plan {
    /// Every path of [`PATHS`] at its own length.
    pub fn full(controllers: Vec<String>, limits: Vec<Option<f64>>) -> Plan {
        let paths = PATHS
            .iter()
            .map(|&entry| PathRun {
                entry,
                duration_s: entry.duration_s,
                gap_at_s: entry.gap_at_s,
            })
            .collect();
        Plan {
            controllers,
            limits,
            paths,
        }
    }

    /// `--quick`: [`QUICK_PATHS`], [`QUICK_DURATION_S`] each, the gap at [`QUICK_GAP_AT_S`].
    pub fn quick(controllers: Vec<String>, limits: Vec<Option<f64>>) -> Plan {
        let paths = QUICK_PATHS
            .iter()
            .filter_map(|id| PATHS.iter().find(|p| p.id == *id))
            .map(|&entry| PathRun {
                entry,
                duration_s: QUICK_DURATION_S,
                gap_at_s: QUICK_GAP_AT_S,
            })
            .collect();
        Plan {
            controllers,
            limits,
            paths,
        }
    }

    /// Every (controller, limit, path), in that order.
    pub fn cases(&self) -> Vec<Case> {
        let mut v = Vec::new();
        for c in &self.controllers {
            for &limit_nm in &self.limits {
                for &path in &self.paths {
                    v.push(Case {
                        controller: c.clone(),
                        limit_nm,
                        path,
                    });
                }
            }
        }
        v
    }
}

/// One (controller, limit, path).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// The position law.
    pub controller: String,
    /// The torque limit, N·m (None = no limit).
    pub limit_nm: Option<f64>,
    /// The path.
    pub path: PathRun,
}

/// `none` or the limit in N·m, as the table, `--limits` and the figures' folders spell it.
pub fn limit_name(limit_nm: Option<f64>) -> String {
    match limit_nm {
        None => "none".into(),
        Some(l) => format!("{l}"),
    }
}

/// Parses `--limits`: comma-separated `none` or numbers of N·m > 0, at least one, none twice.
pub fn parse_limits(text: &str) -> Result<Vec<Option<f64>>, String> {
    let mut v = Vec::new();
    for part in text.split(',').map(str::trim) {
        let l = match part {
            "none" => None,
            p => match p.parse::<f64>() {
                Ok(x) if x.is_finite() && x > 0.0 => Some(x),
                _ => {
                    return Err(format!(
                        "--limits: `{p}` is neither `none` nor a number of N·m > 0 \
                         (e.g. --limits none,50,20)"
                    ))
                }
            },
        };
        if v.contains(&l) {
            return Err(format!("--limits: `{part}` is given twice"));
        }
        v.push(l);
    }
    Ok(v)
}

/// Why a suite could not run (the command makes these usage errors, exit 2).
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// A case's configuration does not load.
    #[error("{case}: config error: {message}")]
    Config {
        /// `controller / limit / path`.
        case: String,
        /// The loader's one line.
        message: String,
    },
    /// The gap does not fall inside the run.
    #[error("{case}: the gap at {gap_at_s} s is not inside the run ({duration_s} s)")]
    GapOutsideRun {
        /// `controller / limit / path`.
        case: String,
        /// Gap start, s.
        gap_at_s: f64,
        /// Run length, s.
        duration_s: f64,
    },
}

/// The base configuration: `--config` and the user's `--set`s.
#[derive(Debug, Clone, Default)]
pub struct Base {
    /// `--config FILE`; None = the embedded default.
    pub file: Option<PathBuf>,
    /// Every `--set KEY=VALUE`, applied after the suite's own keys.
    pub sets: Vec<String>,
}

impl Case {
    /// `controller / limit / path`, for messages.
    pub fn label(&self) -> String {
        format!(
            "{} / {} / {}",
            self.controller,
            limit_name(self.limit_nm),
            self.path.entry.id
        )
    }

    /// The case's configuration (module doc for the order of the keys).
    pub fn config(&self, base: &Base) -> Result<Config, SuiteError> {
        let config_error = |message: String| SuiteError::Config {
            case: self.label(),
            message,
        };
        let mut extra: Vec<(String, String)> = self
            .path
            .entry
            .sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        extra.push((
            "scenario.duration_s".into(),
            format!("{:?}", self.path.duration_s),
        ));
        extra.push(("scenario.start_offset".into(), format!("{START_OFFSET:?}")));
        let mut cfg = ConfigSource {
            file: base.file.as_deref(),
            scenario: Some(self.path.entry.path),
            controller: Some(&self.controller),
            extra,
            sets: &base.sets,
        }
        .load()
        .map_err(|e| config_error(e.to_string()))?;
        cfg.robot.torque_limit_nm = self.limit_nm;
        outer_loop::law::check(&cfg).map_err(|e| config_error(e.to_string()))?;
        let duration_s = cfg.duration_s();
        let gap_at_s = self.path.gap_at_s;
        if gap_at_s + GAP_MS / 1e3 >= duration_s {
            return Err(SuiteError::GapOutsideRun {
                case: self.label(),
                gap_at_s,
                duration_s,
            });
        }
        Ok(cfg)
    }
}

/// One case's outcome: what it is, whether its path is feasible, what it measured, its
/// verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// The position law.
    pub controller: String,
    /// The torque limit, N·m (null = none).
    pub limit_nm: Option<f64>,
    /// The path's id.
    pub path: String,
    /// Run length, s.
    pub duration_s: f64,
    /// Gap start, s.
    pub gap_at_s: f64,
    /// SPEC §8 at this limit.
    pub feasible: bool,
    /// Why (the figure that decides).
    pub feasibility: String,
    /// The measures.
    pub measures: Measures,
    /// The clean run's divergence, if it diverged.
    pub clean_error: Option<String>,
    /// The gap run's divergence, if it diverged.
    pub gap_error: Option<String>,
    /// The verdict.
    pub judgement: Judgement,
}

/// A case's result and its clean run's track (every [`PLOT_DECIMATION`]th row) for the figure.
pub struct CaseRun {
    /// The result.
    pub result: CaseResult,
    /// The clean run's rows, thinned (up to where it stopped, if it diverged).
    pub track: Vec<TraceRow>,
}

/// Runs a case's clean and gap runs on `cfg` (its [`Case::config`]) and judges it.
pub fn run_case(case: &Case, cfg: &Config) -> CaseRun {
    let verdict = feasibility::report(cfg).feasible_at(case.limit_nm);
    let mut rows = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    let mut sim = Simulator::new(cfg).timing_outer_steps();
    let clean = sim.run(|r| rows.push(r.row()));
    let compute_p99_us = p99_us(sim.outer_step_ns());
    drop(sim);
    let track: Vec<TraceRow> = rows.iter().step_by(PLOT_DECIMATION).copied().collect();
    let mut measures = Measures {
        compute_p99_us,
        ..Measures::default()
    };
    if clean.is_ok() {
        let m = Metrics::of(&rows, cfg);
        measures.steady_mean_m = Some(m.error.tracking_mean_m);
        measures.steady_max_m = Some(m.error.tracking_max_m);
        measures.settling_s = m.settling_s;
        measures.torque_peak_nm = Some(m.torque_peak_nm);
    }
    drop(rows);
    let stall = EmulatedStall {
        process: StalledLoop::InnerLoop,
        at_s: case.path.gap_at_s,
        ms: GAP_MS,
    };
    let mut errors = Vec::with_capacity(cfg.ticks().min(1 << 20) as usize);
    let gap = Simulator::with_stalls(cfg, &[stall]).run(|r| errors.push((r.t, r.row().error_m())));
    if gap.is_ok() {
        let end = stall.at_s + stall.ms / 1e3;
        let (peak, recovery) = gap_figures(errors, stall.at_s, end);
        measures.gap_peak_m = peak;
        measures.gap_recovery_s = recovery;
    }
    let describe = |r: Result<u64, SimError>| r.err().map(|e| e.to_string());
    let judgement = judge(case.limit_nm, verdict.feasible, &measures);
    CaseRun {
        result: CaseResult {
            controller: case.controller.clone(),
            limit_nm: case.limit_nm,
            path: case.path.entry.id.to_string(),
            duration_s: cfg.duration_s(),
            gap_at_s: case.path.gap_at_s,
            feasible: verdict.feasible,
            feasibility: verdict.reason,
            measures,
            clean_error: describe(clean),
            gap_error: describe(gap),
            judgement,
        },
        track,
    }
}

/// Loads every case's configuration (so that a bad one fails before anything runs), then runs
/// them on the current rayon pool, calling `progress` after each; results in plan order.
pub fn run(
    plan: &Plan,
    base: &Base,
    progress: impl Fn() + Sync,
) -> Result<Vec<CaseRun>, SuiteError> {
    let cases = plan.cases();
    let cfgs = cases
        .iter()
        .map(|c| c.config(base))
        .collect::<Result<Vec<_>, _>>()?;
    // The longest runs first, so that they do not end the suite alone on one core.
    let mut order: Vec<usize> = (0..cases.len()).collect();
    order.sort_by(|&a, &b| cfgs[b].duration_s().total_cmp(&cfgs[a].duration_s()));
    let mut done: Vec<(usize, CaseRun)> = order
        .into_par_iter()
        .with_max_len(1)
        .map(|i| {
            let r = run_case(&cases[i], &cfgs[i]);
            progress();
            (i, r)
        })
        .collect();
    done.sort_by_key(|(i, _)| *i);
    Ok(done.into_iter().map(|(_, r)| r).collect())
}

/// The whole suite's outcome, as `--json` prints it and `suite.json` holds it.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The command line.
    pub command: String,
    /// UTC date and time, ISO 8601.
    pub date: String,
    /// The plan.
    pub plan: Plan,
    /// [`START_OFFSET`].
    pub start_offset: [f64; 3],
    /// [`GAP_MS`].
    pub gap_ms: f64,
    /// Targets without a limit and with one.
    pub targets: TargetTable,
    /// Worker threads.
    pub jobs: usize,
    /// Wall time of the runs, s.
    pub wall_s: f64,
    /// Every case, sorted by controller (as given), limit (as given), path (table order).
    pub results: Vec<CaseResult>,
    /// Whether every feasible case of the first controller met its targets (exit code 0).
    pub passed: bool,
}

/// [`Targets`] without and with a limit.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TargetTable {
    /// No limit.
    pub no_limit: Targets,
    /// Any limit (20, 50 N·m).
    pub with_limit: Targets,
}

impl Summary {
    /// A summary of `results` (in plan order).
    pub fn new(
        command: String,
        plan: Plan,
        jobs: usize,
        wall_s: f64,
        results: Vec<CaseResult>,
    ) -> Summary {
        let judged = plan.controllers.first().cloned().unwrap_or_default();
        let passed = !results
            .iter()
            .any(|r| r.controller == judged && matches!(r.judgement, Judgement::Miss(_)));
        Summary {
            command,
            date: utc_now(),
            plan,
            start_offset: START_OFFSET,
            gap_ms: GAP_MS,
            targets: TargetTable {
                no_limit: Targets::at(None),
                with_limit: Targets::at(Some(20.0)),
            },
            jobs,
            wall_s,
            results,
            passed,
        }
    }

    /// The judged controller (the first).
    pub fn judged(&self) -> &str {
        self.plan.controllers.first().map_or("", String::as_str)
    }

    /// One line per missed target: `MISS slip / 20 / random-3: steady max 41.2 mm > 30.0 mm`,
    /// the other controllers' marked `(comparison)`.
    pub fn miss_lines(&self) -> Vec<String> {
        let mut v = Vec::new();
        for r in &self.results {
            if let Judgement::Miss(m) = &r.judgement {
                let note = if r.controller == self.judged() {
                    ""
                } else {
                    " (comparison)"
                };
                v.push(format!(
                    "MISS{note} {} / {} / {}: {}",
                    r.controller,
                    limit_name(r.limit_nm),
                    r.path,
                    m.join("; ")
                ));
            }
        }
        v
    }

    /// The closing line: cases, judged, missed.
    pub fn verdict_line(&self) -> String {
        let judged = self.judged();
        let count = |f: &dyn Fn(&CaseResult) -> bool| self.results.iter().filter(|r| f(r)).count();
        format!(
            "suite: {} cases ({} feasible); `{judged}`: {} judged, {} missed; comparison laws: {} missed; {:.1} s on {} threads: {}",
            self.results.len(),
            count(&|r| r.feasible),
            count(&|r| r.controller == judged && r.judgement != Judgement::NotJudged),
            count(&|r| r.controller == judged && matches!(r.judgement, Judgement::Miss(_))),
            count(&|r| r.controller != judged && matches!(r.judgement, Judgement::Miss(_))),
            self.wall_s,
            self.jobs,
            if self.passed { "PASS" } else { "MISS" }
        )
    }

    /// The terminal table.
    pub fn table(&self) -> String {
        let rows: Vec<[String; 12]> = self.results.iter().map(cells).collect();
        let mut width = HEADER.map(|h| h.chars().count());
        for r in &rows {
            for (w, c) in width.iter_mut().zip(r) {
                *w = (*w).max(c.chars().count());
            }
        }
        let line = |cells: &[String]| {
            let mut s = String::new();
            for (i, (c, w)) in cells.iter().zip(width).enumerate() {
                let pad = w - c.chars().count();
                // Names left, figures right.
                if i < 3 {
                    s += c;
                    s += &" ".repeat(pad);
                } else {
                    s += &" ".repeat(pad);
                    s += c;
                }
                s += "  ";
            }
            s.trim_end().to_string() + "\n"
        };
        let mut out = line(&HEADER.map(String::from));
        for r in &rows {
            out += &line(r);
        }
        out
    }

    /// `suite.md`: the command, the date, the targets, the table, the misses.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Path suite\n");
        let _ = writeln!(s, "Command: `{}`  ", self.command);
        let _ = writeln!(s, "Date: {}  ", self.date);
        let _ = writeln!(
            s,
            "Machine: {} CPUs, {} worker threads; runs took {:.1} s (wall)\n",
            std::thread::available_parallelism().map_or(0, |n| n.get()),
            self.jobs,
            self.wall_s
        );
        let (a, b) = (self.targets.no_limit, self.targets.with_limit);
        let _ = writeln!(
            s,
            "Targets on feasible paths (SPEC §8): steady mean ≤ {:.0} mm and max ≤ {:.0} mm \
             without a limit, ≤ {:.0} mm and ≤ {:.0} mm with one; after a {GAP_MS:.0} ms stall \
             of the velocity loop: peak ≤ {:.2} m and back within {:.0} mm (held {RECOVERY_HOLD_S} s) \
             in ≤ {:.0} s. Every path without its own start pose starts on its tangent, \
             {} m to its left. Judged: `{}` (the first controller); the others for comparison.\n",
            a.steady_mean_m * 1e3,
            a.steady_max_m * 1e3,
            b.steady_mean_m * 1e3,
            b.steady_max_m * 1e3,
            a.gap_peak_m,
            RECOVERY_BAND_M * 1e3,
            a.gap_recovery_s,
            START_OFFSET[1],
            self.judged()
        );
        let _ = writeln!(s, "| {} |", HEADER.join(" | "));
        let _ = writeln!(
            s,
            "|{}",
            HEADER
                .iter()
                .enumerate()
                .map(|(i, _)| if i < 3 { " --- |" } else { " ---: |" })
                .collect::<String>()
        );
        for r in &self.results {
            let _ = writeln!(s, "| {} |", cells(r).join(" | "));
        }
        let misses = self.miss_lines();
        let notes: Vec<String> = self
            .results
            .iter()
            .flat_map(|r| {
                let l = format!("{} / {} / {}", r.controller, limit_name(r.limit_nm), r.path);
                let mut v = Vec::new();
                if let Some(e) = &r.clean_error {
                    v.push(format!("{l}: clean run {e}"));
                }
                if let Some(e) = &r.gap_error {
                    v.push(format!("{l}: gap run {e}"));
                }
                v
            })
            .collect();
        if !misses.is_empty() || !notes.is_empty() {
            let _ = writeln!(s);
        }
        for m in misses.iter().chain(&notes) {
            let _ = writeln!(s, "- {m}");
        }
        let _ = writeln!(s, "\n{}", self.verdict_line());
        s
    }
}

/// The table's columns.
pub const HEADER: [&str; 12] = [
    "controller",
    "limit",
    "path",
    "feasible",
    "steady mean mm",
    "max mm",
    "settling s",
    "peak τ N·m",
    "p99 compute µs",
    "gap peak m",
    "gap recovery s",
    "verdict",
];

fn cells(r: &CaseResult) -> [String; 12] {
    let m = &r.measures;
    let f = |v: Option<f64>, scale: f64, digits: usize, none: &str| {
        v.map_or(none.to_string(), |v| format!("{:.*}", digits, v * scale))
    };
    let diverged = |e: &Option<String>| if e.is_some() { "diverged" } else { "never" };
    [
        r.controller.clone(),
        limit_name(r.limit_nm),
        r.path.clone(),
        if r.feasible { "yes" } else { "no" }.into(),
        f(m.steady_mean_m, 1e3, 1, "diverged"),
        f(m.steady_max_m, 1e3, 1, "—"),
        f(m.settling_s, 1.0, 2, diverged(&r.clean_error)),
        f(m.torque_peak_nm, 1.0, 1, "—"),
        f(m.compute_p99_us, 1.0, 1, "—"),
        f(m.gap_peak_m, 1.0, 3, "diverged"),
        f(m.gap_recovery_s, 1.0, 2, diverged(&r.gap_error)),
        r.judgement.label().into(),
    ]
}

/// UTC now as `2026-12-13T11:02:03Z`.
fn utc_now() -> String {
    let secs = crate::wall::unix_now_ns() / 1_000_000_000;
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, mo, d) = crate::wall::civil_from_days(days as i64);
    format!(
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The figures: one PNG per (limit, path), `dir/<limit>/<path>.png`, the reference and each
/// controller's clean track. Drawn on the current rayon pool; returns the files written.
pub fn draw_figures(dir: &Path, runs: &[CaseRun]) -> Result<Vec<PathBuf>, plots::PlotError> {
    // (limit, path) and the runs of every controller there.
    type Group<'a> = ((Option<f64>, &'a str), Vec<&'a CaseRun>);
    let mut groups: Vec<Group<'_>> = Vec::new();
    for r in runs {
        let key = (r.result.limit_nm, r.result.path.as_str());
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    groups
        .par_iter()
        .map(|((limit, path), group)| {
            let folder = dir.join(limit_name(*limit));
            std::fs::create_dir_all(&folder).map_err(|e| plots::PlotError::Draw {
                path: folder.display().to_string(),
                message: e.to_string(),
            })?;
            let file = folder.join(format!("{path}.png"));
            let labels: Vec<String> = group
                .iter()
                .map(|r| match &r.result.clean_error {
                    None => r.result.controller.clone(),
                    Some(_) => format!("{} (diverged)", r.result.controller),
                })
                .collect();
            let plotted: Vec<plots::Run<'_>> = group
                .iter()
                .zip(&labels)
                .filter(|(r, _)| !r.track.is_empty())
                .map(|(r, label)| plots::Run {
                    label,
                    rows: &r.track,
                })
                .collect();
            let limit_text = match limit {
                None => "no torque limit".to_string(),
                Some(l) => format!("torque limit {l} N·m"),
            };
            let fig = plots::trajectory_figure(
                &format!("{path}, {limit_text}: reference D and M's track"),
                &plotted,
            );
            plots::draw(&file, &fig)?;
            Ok(file)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measures(mean_mm: f64, max_mm: f64, peak_m: f64, rec_s: Option<f64>) -> Measures {
        Measures {
            steady_mean_m: Some(mean_mm / 1e3),
            steady_max_m: Some(max_mm / 1e3),
            settling_s: Some(1.0),
            torque_peak_nm: Some(10.0),
            compute_p99_us: Some(1.0),
            gap_peak_m: Some(peak_m),
            gap_recovery_s: rec_s,
        }
    }

    /// The target rule: 5/20 mm without a limit, 10/30 mm with one; the gap's 0.2 m and 3 s;
    /// bounds inclusive; a missing measure misses; infeasible paths are not judged.
    #[test]
    fn suite_targets_depend_on_the_limit_and_only_feasible_paths_are_judged() {
        let ok = measures(4.0, 19.0, 0.1, Some(2.0));
        assert_eq!(judge(None, true, &ok), Judgement::Pass);
        assert_eq!(judge(Some(20.0), true, &ok), Judgement::Pass);
        let edge = measures(5.0, 20.0, 0.2, Some(3.0));
        assert_eq!(judge(None, true, &edge), Judgement::Pass);
        // 8 mm mean, 25 mm max: a miss without a limit, a pass at 20 and at 50 N·m.
        let mid = measures(8.0, 25.0, 0.1, Some(1.0));
        let Judgement::Miss(m) = judge(None, true, &mid) else {
            panic!("8 mm passed without a limit")
        };
        assert_eq!(m.len(), 2, "{m:?}");
        assert!(m[0].contains("steady mean 8.0 mm > 5.0 mm"), "{m:?}");
        assert_eq!(judge(Some(20.0), true, &mid), Judgement::Pass);
        assert_eq!(judge(Some(50.0), true, &mid), Judgement::Pass);
        assert!(matches!(
            judge(Some(20.0), true, &measures(11.0, 25.0, 0.1, Some(1.0))),
            Judgement::Miss(_)
        ));
        assert!(matches!(
            judge(Some(20.0), true, &measures(9.0, 31.0, 0.1, Some(1.0))),
            Judgement::Miss(_)
        ));
        // The gap.
        let Judgement::Miss(m) = judge(None, true, &measures(1.0, 2.0, 0.25, Some(3.5))) else {
            panic!("a bad gap passed")
        };
        assert_eq!(m.len(), 2, "{m:?}");
        let Judgement::Miss(m) = judge(None, true, &measures(1.0, 2.0, 0.1, None)) else {
            panic!("no recovery passed")
        };
        assert!(m[0].contains("recovery"), "{m:?}");
        // A diverged clean run misses; infeasible is never judged.
        let diverged = Measures {
            steady_mean_m: None,
            steady_max_m: None,
            ..ok
        };
        assert!(matches!(
            judge(None, true, &diverged),
            Judgement::Miss(m) if m.len() == 2
        ));
        assert_eq!(judge(None, false, &diverged), Judgement::NotJudged);
        assert_eq!(judge(Some(20.0), false, &mid), Judgement::NotJudged);
    }

    /// 1 kHz synthetic error: 5 mm until the gap (10–10.1 s), then a bump to 80 mm that decays,
    /// dips under 10 mm for 0.5 s, comes back over it, and settles at 11.4 s.
    fn series(end_s: f64, tail_mm: f64) -> Vec<(f64, f64)> {
        (0..(end_s * 1000.0) as usize)
            .map(|k| {
                let t = k as f64 / 1000.0;
                let e = if t < 10.0 {
                    0.005
                } else if t < 10.3 {
                    0.005 + 0.075 * (t - 10.0) / 0.3
                } else if t < 10.6 {
                    0.08 - 0.07 * (t - 10.3) / 0.3
                } else if t < 10.8 {
                    0.009
                } else if t < 11.4 {
                    0.015
                } else {
                    tail_mm / 1e3
                };
                (t, e)
            })
            .collect()
    }

    #[test]
    fn suite_gap_recovery_needs_the_error_to_stay_within_10_mm() {
        let (peak, rec) = gap_figures(series(20.0, 4.0), 10.0, 10.1);
        assert!((peak.unwrap() - 0.08).abs() < 1e-3, "{peak:?}");
        // The dip at 10.6–10.8 s does not count: back for good at 11.4 s, 1.3 s after the end.
        assert!((rec.unwrap() - 1.3).abs() < 1e-9, "{rec:?}");
        // Never back: None.
        assert_eq!(gap_figures(series(20.0, 12.0), 10.0, 10.1).1, None);
        // Back within but the run ends before the hold: back all the same.
        let (_, rec) = gap_figures(series(11.8, 4.0), 10.0, 10.1);
        assert!((rec.unwrap() - 1.3).abs() < 1e-9, "{rec:?}");
        // Within at the gap's end and staying so: 0; the error before the gap is not the peak.
        let flat: Vec<(f64, f64)> = (0..3000)
            .map(|k| (k as f64 / 1000.0, if k < 500 { 0.5 } else { 0.002 }))
            .collect();
        assert_eq!(
            gap_figures(flat.clone(), 1.0, 1.1),
            (Some(0.002), Some(0.0))
        );
        // Nothing after the gap: no figures.
        assert_eq!(gap_figures(flat, 5.0, 5.1), (None, None));
    }

    #[test]
    fn suite_limits_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_limits("none,50,20").unwrap(),
            vec![None, Some(50.0), Some(20.0)]
        );
        assert_eq!(parse_limits("12.5").unwrap(), vec![Some(12.5)]);
        for (bad, names) in [
            ("abc", "`abc`"),
            ("0", "`0`"),
            ("-5", "`-5`"),
            ("nan", "`nan`"),
            ("", "``"),
            ("none,none", "twice"),
        ] {
            let e = parse_limits(bad).unwrap_err();
            assert!(e.contains(names), "{bad}: {e}");
        }
        assert_eq!(limit_name(Some(20.0)), "20");
        assert_eq!(limit_name(None), "none");
    }

    #[test]
    fn suite_table_has_unique_ids_and_enough_paths() {
        assert!(PATHS.len() >= 13);
        let mut ids: Vec<&str> = PATHS.iter().map(|p| p.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), PATHS.len());
        assert_eq!(Plan::quick(vec!["slip".into()], vec![None]).paths.len(), 4);
        // Every entry loads, and the gap is inside its run.
        let plan = Plan::full(vec!["slip".into()], vec![None, Some(20.0)]);
        for c in plan.cases() {
            let cfg = c.config(&Base::default()).unwrap();
            assert_eq!(cfg.scenario.start_offset, START_OFFSET);
            assert_eq!(cfg.robot.torque_limit_nm, c.limit_nm);
        }
        assert_eq!(p99_us(&[]), None);
        let ns: Vec<u32> = (1..=1000).collect();
        assert_eq!(p99_us(&ns), Some(0.99));
    }
}
