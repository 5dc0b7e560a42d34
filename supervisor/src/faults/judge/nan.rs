//! The criteria of NaN from a loop ([`Fault::Nan`](super::Fault)).

use super::common::{Ctx, Findings};

/// `times` NaN messages: the run finishes, or stops with the plant safe (and not diverged), and
/// at least as many non-finite messages were rejected as were sent.
pub(super) fn judge(c: &Ctx, times: u32, f: &mut Findings) {
    let obs = c.obs;
    let safe_stop =
        obs.exit_code == Some(1) && obs.truths.last().is_some_and(|t| t.safe) && !c.diverged;
    if obs.exit_code != Some(0) && !safe_stop {
        f.reasons.push(format!(
            "neither finished nor stopped safely ({})",
            c.outcome
        ));
    }
    if c.rejected < times as u64 {
        f.reasons.push(format!(
            "{} non-finite messages rejected, {times} sent",
            c.rejected
        ));
    }
}
