//! `supervisor suite`: the position laws on the path table at several torque limits, judged on
//! the feasible paths (`sim::suite`). Exit 1 iff a feasible path misses a target for
//! the first controller listed.

use super::Failure;
use clap::Args;
use sim::suite::{self, Base, Plan, Summary};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args)]
pub struct SuiteArgs {
    /// Position laws, comma-separated (slip, pid, crab, lookahead, switch, smc). The first is
    /// judged (exit code); the others are run for comparison. Default: the configured law
    /// (`controller.law`, slip).
    #[arg(long, value_name = "LAW[,LAW...]", value_delimiter = ',')]
    pub controller: Vec<String>,
    /// Torque limits, comma-separated: `none` or N·m (default none,50,20; with --quick none,20).
    #[arg(long, value_name = "none|NM[,...]")]
    pub limits: Option<String>,
    /// The CI-sized subset: 4 paths (oval, circle-r2-v1.5, lane_change, random-1), 12 s each,
    /// the gap at 6 s, limits none and 20 N·m.
    #[arg(long)]
    pub quick: bool,
    /// Output folder: suite.md, suite.json and one PNG per limit and path
    /// (`<limit>/<path>.png`, every controller's track over the reference).
    #[arg(long, value_name = "DIR", default_value = "suite-out")]
    pub out: PathBuf,
    /// Worker threads (default: the available cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// TOML configuration file (default: the embedded one, = config/oval.toml); the suite sets
    /// the path, its length, the start offset, the law and the limit of every case.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one key of every case (repeatable), after the suite's own keys, e.g.
    /// `plant.slip_scale=0.5`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

/// Runs `supervisor suite`.
pub fn run(a: &SuiteArgs) -> Result<(), Failure> {
    let base = Base {
        file: a.config.clone(),
        sets: a.sets.clone(),
    };
    let controllers = controllers(a, &base)?;
    let limits = match &a.limits {
        Some(l) => suite::parse_limits(l).map_err(|e| Failure::Usage(e.to_string()))?,
        None if a.quick => suite::QUICK_LIMITS.to_vec(),
        None => suite::DEFAULT_LIMITS.to_vec(),
    };
    let jobs = match a.jobs {
        Some(0) => return Err(Failure::Usage("--jobs must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let plan = if a.quick {
        Plan::quick(controllers, limits)
    } else {
        Plan::full(controllers, limits)
    };
    let n = plan.cases().len() as u64;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(n);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "suite {bar:40} {pos}/{len} cases, {elapsed} (ETA {eta})",
        ) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Failure::Run(format!("cannot start {jobs} worker threads: {e}")))?;
    let start = Instant::now();
    let runs = pool
        .install(|| suite::run(&plan, &base, || bar.inc(1)))
        .map_err(|e| Failure::Usage(e.to_string()))?;
    let wall_s = start.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let summary = Summary::new(
        command,
        plan,
        jobs,
        wall_s,
        runs.iter().map(|r| r.result.clone()).collect(),
    );
    write_out(a, &summary, &pool, &runs)?;
    super::print_json_or_table(a.json, &summary, || summary.table());
    let misses = summary.miss_lines();
    for m in &misses {
        if a.json {
            eprintln!("{m}");
        } else {
            println!("{m}");
        }
    }
    if a.json {
        eprintln!("{}", summary.verdict_line());
    } else {
        println!("{}", summary.verdict_line());
    }
    if summary.passed {
        Ok(())
    } else {
        Err(Failure::Run(format!(
            "a feasible path missed its target for `{}` (MISS lines above)",
            summary.judged()
        )))
    }
}

/// `--controller`, checked against the registry; default: the configured law.
fn controllers(a: &SuiteArgs, base: &Base) -> Result<Vec<String>, Failure> {
    if a.controller.is_empty() {
        let cfg = sim::ConfigSource {
            file: base.file.as_deref(),
            sets: &base.sets,
            ..Default::default()
        }
        .load()
        .map_err(|e| Failure::Usage(format!("config error: {e}")))?;
        return Ok(vec![cfg.controller.law]);
    }
    let mut v: Vec<String> = Vec::new();
    for c in a.controller.iter().map(|c| c.trim()) {
        if outer_loop::law::find(c).is_none() {
            return Err(Failure::Usage(format!(
                "--controller: unknown law `{c}` (known: {})",
                outer_loop::law::known()
            )));
        }
        if v.iter().any(|x| x == c) {
            return Err(Failure::Usage(format!(
                "--controller: `{c}` is given twice"
            )));
        }
        v.push(c.to_string());
    }
    Ok(v)
}

/// `suite.md`, `suite.json` and the figures under `--out`; failures are run failures.
fn write_out(
    a: &SuiteArgs,
    summary: &Summary,
    pool: &rayon::ThreadPool,
    runs: &[suite::CaseRun],
) -> Result<(), Failure> {
    let dir = &a.out;
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Run(format!("cannot create {}: {e}", dir.display())))?;
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text)
            .map_err(|e| Failure::Run(format!("cannot write {}: {e}", p.display())))
    };
    write("suite.md", summary.markdown())?;
    let json = serde_json::to_string_pretty(summary).expect("a summary serialises");
    write("suite.json", json + "\n")?;
    let files = pool
        .install(|| suite::draw_figures(dir, runs))
        .map_err(|e| Failure::Run(e.to_string()))?;
    eprintln!(
        "suite: wrote {}, {} and {} figures under {}",
        dir.join("suite.md").display(),
        dir.join("suite.json").display(),
        files.len(),
        dir.display()
    );
    Ok(())
}
