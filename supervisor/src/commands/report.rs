//! `supervisor report`: the reproduction report (REPRODUCTION.md and figures/*.png).

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use report::{self, ReportError};
use sim::suite;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

/// The laws of REPRODUCTION.md's suite section: the default, and the paper family's two.
const SUITE_LAWS: [&str; 3] = ["slip", "crab", "lookahead"];

#[derive(Args)]
pub struct ReportArgs {
    /// Base configuration: every run of the report starts from it and changes only the keys
    /// the report names (scenario, controller, the swept key).
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output directory: DIR/REPRODUCTION.md and DIR/figures/*.png (created if absent).
    /// The default `.` regenerates the committed report when run at the repository root.
    #[arg(long, value_name = "DIR", default_value = ".")]
    pub out: PathBuf,
    /// Thin the sweeps (a few points each, no rate grid) and skip the manoeuvre searches of
    /// §5.7: a smoke test, not the report.
    #[arg(long)]
    pub quick: bool,
}

/// Runs `supervisor report`.
pub fn run(a: &ReportArgs) -> Result<(), Failure> {
    let base = a.config.load()?;
    let jobs = report::plan(&base, a.quick).map_err(|e| match e {
        ReportError::Config { .. } => Failure::Usage(format!("config error: {e}")),
        other => Failure::Run(other.to_string()),
    })?;
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(jobs.len() as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} runs, eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let outcomes = report::run_all(&jobs, &bar);
    bar.finish_and_clear();
    let wall_s = start.elapsed().as_secs_f64();
    let command = std::iter::once("supervisor".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    // Writing takes a while too (the figures, and the plan search of §5.7 at the cusps): a
    // spinner says so on a terminal.
    let spinner = if std::io::stderr().is_terminal() {
        let s = ProgressBar::new_spinner();
        s.set_message("drawing the figures and searching the cusp plans of §5.7");
        s.enable_steady_tick(std::time::Duration::from_millis(100));
        s
    } else {
        ProgressBar::hidden()
    };
    let written = report::write_report(&a.out, &outcomes, &command, wall_s, a.quick);
    spinner.finish_and_clear();
    let files = written.map_err(|e| Failure::Run(e.to_string()))?;
    // The last section: the path suite (`supervisor suite`), the default law beside the
    // paper family's on paths beyond the paper's two.
    let suite_plan = if a.quick {
        suite::Plan::quick(
            SUITE_LAWS.map(String::from).to_vec(),
            suite::QUICK_LIMITS.to_vec(),
        )
    } else {
        suite::Plan::full(
            SUITE_LAWS.map(String::from).to_vec(),
            suite::DEFAULT_LIMITS.to_vec(),
        )
    };
    let suite_base = suite::Base {
        file: a.config.config.clone(),
        sets: a.config.sets.clone(),
    };
    let suite_start = Instant::now();
    let runs =
        suite::run(&suite_plan, &suite_base, || {}).map_err(|e| Failure::Run(e.to_string()))?;
    let summary = suite::Summary::new(
        command.clone(),
        suite_plan,
        rayon::current_num_threads(),
        suite_start.elapsed().as_secs_f64(),
        runs.iter().map(|r| r.result.clone()).collect(),
    );
    let mut md = std::fs::read_to_string(&files.markdown)
        .map_err(|e| Failure::Run(format!("{}: {e}", files.markdown.display())))?;
    md.push_str(&report::suite_section(&summary));
    std::fs::write(&files.markdown, md)
        .map_err(|e| Failure::Run(format!("{}: {e}", files.markdown.display())))?;
    let diverged = outcomes.iter().filter(|o| !o.ok()).count();
    eprintln!(
        "supervisor: {} runs in {wall_s:.1} s ({diverged} diverged, reported as results); wrote {} and {} figures",
        outcomes.len(),
        files.markdown.display(),
        files.figures.len()
    );
    Ok(())
}
