//! The campaign's readable table.

use super::plan::Fault;
use super::Campaign;

impl Campaign {
    /// The readable table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "fault campaign: {} per run, load by {}",
            self.setup.describe(),
            self.load_tool
        );
        let _ = writeln!(
            s,
            "{:<28}{:>8}  {:>12}  {:>11}  {:<34}{:>12}  result",
            "fault", "when s", "detected ms", "safe after", "outcome", "tracking Δ mm"
        );
        for r in &self.cases {
            let v = &r.verdict;
            let when = if r.case.fault == Fault::Clean {
                "—".to_string()
            } else {
                format!("{:.1}", r.case.at_s)
            };
            let det = v
                .detected_ms
                .map(|d| format!("{d:.1}"))
                .unwrap_or_else(|| "—".into());
            let safe = v
                .safe_after_ticks
                .map(|n| format!("{n} ticks"))
                .unwrap_or_else(|| "—".into());
            let judged = matches!(r.case.fault, Fault::Stall { .. } | Fault::Nan { .. });
            let host = matches!(
                r.case.fault,
                Fault::Load { .. } | Fault::Memory { .. } | Fault::Noise { .. } | Fault::Soak
            );
            let steady = match (
                r.case.fault == Fault::Clean,
                v.tracking_mean_m,
                v.tracking_delta_m,
            ) {
                (true, Some(m), _) => format!(
                    "{:.2} (ref; steady {:.2})",
                    m * 1000.0,
                    v.steady_mean_m.unwrap_or(f64::NAN) * 1000.0
                ),
                (false, _, _) if host => {
                    format!("steady {:.2}", v.steady_mean_m.unwrap_or(f64::NAN) * 1000.0)
                }
                (false, _, Some(d)) if judged => format!("{:+.2}", d * 1000.0),
                _ => "—".into(),
            };
            let mut outcome = v.outcome.clone();
            if outcome.chars().count() > 33 {
                outcome = outcome.chars().take(32).collect::<String>() + "…";
            }
            let _ = writeln!(
                s,
                "{:<28}{:>8}  {:>12}  {:>11}  {:<34}{:>12}  {}",
                r.label,
                when,
                det,
                safe,
                outcome,
                steady,
                if v.pass { "pass" } else { "FAIL" }
            );
            for m in &r.rss {
                let _ = writeln!(
                    s,
                    "    - {}: {:.1} MB → {:.1} MB resident ({:+.2} MB)",
                    m.process,
                    m.start_bytes as f64 / 1048576.0,
                    m.end_bytes as f64 / 1048576.0,
                    (m.end_bytes as f64 - m.start_bytes as f64) / 1048576.0
                );
            }
            for why in &v.reasons {
                let _ = writeln!(s, "    - {why}");
            }
            if let Some(f) = &r.first_attempt {
                let _ = writeln!(
                    s,
                    "    - run twice: the host stalled in the first attempt ({}; no fault injected then){}",
                    r.host_stall_text(&f.host_stalls),
                    f.verdict
                        .reasons
                        .first()
                        .map(|w| format!(", which failed: {w}"))
                        .unwrap_or_default()
                );
            }
            if !r.host_stalls.is_empty() {
                let _ = writeln!(
                    s,
                    "    - the host stalled: {}",
                    r.host_stall_text(&r.host_stalls)
                );
            }
        }
        let _ = writeln!(
            s,
            "{} of {} cases passed{}",
            self.passed,
            self.cases.len(),
            if self.failed > 0 { "" } else { "." }
        );
        s
    }
}
