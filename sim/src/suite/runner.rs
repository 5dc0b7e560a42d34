//! Running the cases: a case's clean and gap runs and their measures, and the whole plan on the
//! rayon pool.

use super::{
    gap_figures, judge, p99_us, Base, Case, Judgement, Measures, Plan, SuiteError, GAP_MS,
};
use crate::feasibility;
use crate::metrics::Metrics;
use crate::trace::TraceRow;
use crate::{EmulatedStall, SimError, Simulator, StalledLoop};
use msgs::config::Config;
use rayon::prelude::*;
use serde::Serialize;

/// Every how many plant ticks the clean run's track is kept for its figure.
const PLOT_DECIMATION: usize = 10;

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
