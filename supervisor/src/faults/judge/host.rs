//! The criteria of host noise: a CPU load, memory pressure, random stalls, the soak
//! ([`Fault::Load`], [`Fault::Memory`], [`Fault::Noise`], [`Fault::Soak`]).

use super::common::{gap_of, process_index, Ctx, Findings};
use super::{Fault, HOST_ABS_TOL_M, HOST_REL_FACTOR, SOAK_RSS_GROWTH_BYTES};

/// Host noise: judged against the reference run with its own, looser rule: the run finishes,
/// the safe state is consistent, the steady mean error is within [`HOST_REL_FACTOR`] × the
/// reference's + [`HOST_ABS_TOL_M`], nothing was lost on the way to the log, every stall of
/// the noise long enough left a gap event, and no process grew more than
/// [`SOAK_RSS_GROWTH_BYTES`].
pub(super) fn judge(c: &Ctx, fault: &Fault, f: &mut Findings) {
    let reasons = &mut f.reasons;
    c.finished(reasons);
    c.consistent(reasons);
    steady_within_bound(c, reasons);
    match c.obs.lost_records {
        Some(0) => {}
        Some(n) => reasons.push(format!("{n} records lost on the way to the log")),
        None => reasons.push("the log's drops could not be read".into()),
    }
    if let Fault::Noise { stalls, .. } = fault {
        let gaps = c.gap_list();
        let mut missed = 0;
        for (st, &(start, end)) in stalls.iter().zip(&c.obs.injections) {
            let period = match st.target {
                "supervisor" => 1.0,
                t => c.lim.periods_ms[process_index(t)],
            };
            if (st.ms as f64) <= period + c.lim.gap_threshold_ms + 1.0 {
                continue;
            }
            let seen = gaps.iter().any(|g| gap_of(g, st.target, start, end));
            missed += !seen as usize;
        }
        if missed > 0 {
            reasons.push(format!("{missed} stalls left no gap event in the log"));
        }
    }
    for r in &c.obs.rss {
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
    if matches!(fault, Fault::Soak) && c.obs.rss.is_empty() {
        reasons.push("no memory samples of the soak".into());
    }
}

/// The steady mean error against [`HOST_REL_FACTOR`] × the reference run's + [`HOST_ABS_TOL_M`].
fn steady_within_bound(c: &Ctx, reasons: &mut Vec<String>) {
    let steady = c.s.and_then(|s| s["error"]["steady_mean_m"].as_f64());
    if let (Some(e), Some(clean)) = (steady, c.lim.clean_steady_m) {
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
    } else if c.lim.clean_steady_m.is_some() {
        reasons.push("no steady mean error in the summary".into());
    }
}
