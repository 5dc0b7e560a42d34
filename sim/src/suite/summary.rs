//! The whole suite's outcome: the summary `--json` prints, its misses and its closing line.

use super::{limit_name, CaseResult, Judgement, Plan, Targets, GAP_MS, START_OFFSET};
use serde::Serialize;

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
