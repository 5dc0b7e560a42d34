//! §5.4 of the discussion: the SMC baseline with its fast and its slow inner loop.

use crate::cases::{EXTRA_SMC_SLOW_INNER, SCENARIOS, V_SMC};
use crate::format::{m4, status};
use crate::run::{extra, paper, Outcome};
use std::fmt::Write as _;

/// §5.4: the SMC baseline, with its fast and its slow inner loop.
pub(super) fn smc_baseline(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "### 5.4 The SMC baseline\n");
    for sc in SCENARIOS {
        if let (Some(s), Some(slow)) = (
            paper(outcomes, sc, &V_SMC),
            extra(outcomes, sc, EXTRA_SMC_SLOW_INNER),
        ) {
            let _ = writeln!(
                w,
                "- {}: with c_v = 50, steady mean {} m ({}); with c_v = 2: {}.",
                sc.name(),
                m4(s.metrics.error.steady_mean_m),
                status(s),
                match slow.diverged_t {
                    Some(t) => format!("diverged at t = {t:.2} s"),
                    None => format!("steady mean {} m", m4(slow.metrics.error.steady_mean_m)),
                }
            );
        }
    }
    let _ = writeln!(
        w,
        "\nThe paper's SMC is unspecified; ours is a reconstruction, so its numbers can be \
         compared with the paper's only in kind (residual error of the order of 0.1 m, \
         chattering), not digit for digit. Its steady error is larger than the DOB's for the \
         same l because its switching terms bound, rather than cancel, d_p and d_v.\n"
    );
}
