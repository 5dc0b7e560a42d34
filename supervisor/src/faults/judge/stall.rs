//! The criteria of a SIGSTOP of one loop or of all three ([`Fault::Stall`](super::Fault)).

use super::common::{gap_of, process_index, safe_after, Ctx, Findings};

/// A stall of `targets` for `ms`: the run finishes, the tracking error holds, the safe state is
/// consistent, and each stall long enough left a `gap` event for its process (the first one
/// found sets the detection time); the safe state's first tick is measured.
pub(super) fn judge(c: &Ctx, targets: &[&'static str], ms: u64, f: &mut Findings) {
    let lim = c.lim;
    c.finished(&mut f.reasons);
    c.tracking_ok(&mut f.reasons);
    c.consistent(&mut f.reasons);
    if let (Some((start, end)), Some(_)) = (c.inj, c.s) {
        let gaps = c.gap_list();
        for t in targets {
            let period = lim.periods_ms[process_index(t)];
            let found = gaps.iter().find(|g| gap_of(g, t, start, end));
            match found {
                Some(g) => {
                    let when = g["detected_mono_ns"].as_u64().unwrap_or_else(|| {
                        g["start_mono_ns"].as_u64().unwrap_or(start)
                            + (g["duration_ms"].as_f64().unwrap_or(0.0) * 1e6) as u64
                    });
                    let d = when.saturating_sub(start) as f64 / 1e6;
                    f.detected_ms = Some(f.detected_ms.map_or(d, |x: f64| x.min(d)));
                }
                None if (ms as f64) > period + lim.gap_threshold_ms + 1.0 => {
                    f.reasons
                        .push(format!("no gap event for {t} after a {ms} ms stall"));
                }
                None => {}
            }
        }
        // Ticks of the stall plus the timeout and some slack.
        let window = (end.saturating_sub(start) as f64 / 1e6 / lim.periods_ms[0]) as u64
            + lim.timeout_ticks
            + 20;
        f.safe_after_ticks = safe_after(&c.obs.truths, start, window);
    }
}
