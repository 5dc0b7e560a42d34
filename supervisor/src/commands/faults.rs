//! `supervisor faults`: the fault-injection campaign (see `supervisor::faults`).

use super::Failure;
use crate::ConfigArgs;
use clap::Args;
use std::path::PathBuf;
use supervisor::faults::{plan, CampaignOptions};

#[derive(Args)]
pub struct FaultsArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// A subset: the reference, SIGSTOP of all three for 100 ms, SIGSTOP of the velocity loop
    /// for 250 ms, SIGKILL of the velocity loop, NaN from it, SIGKILL of the supervisor, and
    /// host noise over the whole run; each run 12 s on the oval (about a minute), 30 s on the
    /// heart (its approach is longer). Without it, 28 cases of 25 s runs on the oval (the
    /// host noise 35 s) and a 10-minute soak (about 22 minutes), or 80 s runs on the heart,
    /// unless --duration says otherwise.
    #[arg(long)]
    pub quick: bool,
    /// The seed of the host-noise case's random stalls (in the report, to run it again).
    #[arg(long, value_name = "N", default_value_t = plan::DEFAULT_NOISE_SEED)]
    pub seed: u64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Directory for each case's log, summary and stderr (default: runs/faults-<UTC date-time>/).
    #[arg(long, value_name = "DIR", conflicts_with = "emulate")]
    pub out: Option<PathBuf>,
    /// Run only the cases whose name contains one of these (comma-separated, e.g.
    /// `stall-all,kill`); the reference run always runs.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub only: Vec<String>,
    /// Instead of the real stack: run the campaign's stalls of one loop (inner_loop,
    /// outer_loop) and the host noise's stalls of those two on the in-process simulator (`sim
    /// --stall`), each at --phases stall times --phase-step-ms apart, judged as the real
    /// campaign judges them; a few seconds, no logs, deterministic. Exit 1 if any run fails.
    #[arg(long)]
    pub emulate: bool,
    /// With --emulate: runs per case, the stall times shifted by 0, 1, 2, … steps.
    #[arg(long, value_name = "N", default_value_t = supervisor::faults::emulate::DEFAULT_PHASES,
          requires = "emulate", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub phases: u32,
    /// With --emulate: the step between phases, ms.
    #[arg(long, value_name = "MS", default_value_t = supervisor::faults::emulate::DEFAULT_PHASE_STEP_MS,
          requires = "emulate", value_parser = parse_step)]
    pub phase_step_ms: f64,
}

/// `--phase-step-ms`: a finite number ≥ 0.
fn parse_step(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("expected a number of ms ≥ 0, got `{s}`")),
    }
}

/// Runs `supervisor faults`.
pub fn run(a: &FaultsArgs) -> Result<(), Failure> {
    let mut cfg = a.config.load()?;
    let mut duration = cfg
        .scenario
        .duration_s
        .unwrap_or_else(|| plan::campaign_duration_s(cfg.scenario.paper().unwrap_or_default()));
    if a.quick {
        duration = duration.min(plan::quick_duration_s(
            cfg.scenario.paper().unwrap_or_default(),
        ));
    }
    cfg.scenario.duration_s = Some(duration);
    let mut cases = plan::plan_seeded(duration, a.quick, a.seed);
    if !a.only.is_empty() {
        cases.retain(|c| {
            c.fault == plan::Fault::Clean || a.only.iter().any(|o| c.name.contains(o.as_str()))
        });
        if cases.len() == 1 {
            let names: Vec<String> = plan::plan(duration, a.quick)
                .into_iter()
                .map(|c| c.name)
                .collect();
            return Err(Failure::Usage(format!(
                "--only {}: no such case; the cases are {}",
                a.only.join(","),
                names.join(", ")
            )));
        }
    }
    if a.emulate {
        return emulate(a, &cfg, &cases);
    }
    let opts = CampaignOptions {
        children: super::campaign_children("faults", &a.config, a.out.as_deref())?,
        cfg,
        cases,
    };
    eprintln!(
        "supervisor faults: {} cases of {duration} s each, logs in {}",
        opts.cases.len(),
        opts.children.out_dir.display()
    );
    let campaign = opts
        .run(|i, n, r| {
            eprintln!(
                "[{i}/{n}] {:<30} {} ({:.1} s){}{}",
                r.label,
                if r.verdict.pass { "pass" } else { "FAIL" },
                r.wall_s,
                r.verdict
                    .reasons
                    .first()
                    .map(|w| format!(": {w}"))
                    .unwrap_or_default(),
                r.first_attempt
                    .as_ref()
                    .map(|f| format!(
                        " (second attempt: the host stalled in the first, {})",
                        r.host_stall_text(&f.host_stalls)
                    ))
                    .unwrap_or_default()
            )
        })
        .map_err(|e| Failure::Run(e.to_string()))?;
    super::print_json_or_table(a.json, &campaign, || campaign.table());
    if campaign.failed > 0 {
        return Err(Failure::Run(format!(
            "{} of {} fault cases failed",
            campaign.failed,
            campaign.cases.len()
        )));
    }
    Ok(())
}

/// `supervisor faults --emulate`.
fn emulate(
    a: &FaultsArgs,
    cfg: &msgs::config::Config,
    cases: &[plan::Case],
) -> Result<(), Failure> {
    use indicatif::{ProgressBar, ProgressStyle};
    use std::io::IsTerminal;
    use supervisor::faults::emulate;
    let emulated = cases.iter().filter(|c| emulate::can_emulate(c)).count();
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new((emulated * a.phases as usize) as u64);
        b.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} runs")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let result = emulate::emulate(cfg, cases, a.phases, a.phase_step_ms, || bar.inc(1));
    bar.finish_and_clear();
    let campaign = result.map_err(|e| match e {
        emulate::EmulateError::NothingToEmulate => Failure::Usage(format!("--emulate: {e}")),
        other => Failure::Run(other.to_string()),
    })?;
    super::print_json_or_table(a.json, &campaign, || campaign.table());
    if !campaign.pass() {
        return Err(Failure::Run(format!(
            "{} of {} emulated runs failed",
            campaign.runs_failed,
            campaign.runs_failed + campaign.runs_passed
        )));
    }
    Ok(())
}
