//! The results as a table: the terminal's and `suite.md`'s.

use super::{
    limit_name, CaseResult, Summary, GAP_MS, RECOVERY_BAND_M, RECOVERY_HOLD_S, START_OFFSET,
};
use std::fmt::Write as _;

impl Summary {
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
