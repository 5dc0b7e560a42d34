//! §3 of REPRODUCTION.md: the extra single cases.

use crate::cases::Group;
use crate::format::{m4, nm, status};
use crate::run::Outcome;
use std::fmt::Write as _;

/// §3: one row per extra job, in plan order.
pub(super) fn extras(w: &mut String, outcomes: &[Outcome]) {
    let _ = writeln!(w, "## 3. Extra cases\n");
    let _ = writeln!(
        w,
        "| scenario | case | status | steady mean (m) | steady max (m) | max (m) | peak τ (N·m) | torque TV (N·m) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|");
    for o in outcomes.iter().filter(|o| o.job.group == Group::Extra) {
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} | {} | {} | {} | {:.0} |",
            o.job.cfg.scenario.path.as_str(),
            o.job.label,
            status(o),
            m4(m.error.steady_mean_m),
            m4(m.error.steady_max_m),
            m4(m.error.max_m),
            nm(m.torque_peak_nm),
            m.oscillation.torque_total_variation
        );
    }
    let _ = writeln!(
        w,
        "\nFor a diverged run the metrics are those of the samples before the divergence, \
         shown for information only.\n"
    );
}
