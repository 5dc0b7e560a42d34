//! `supervisor path check FILE|NAME`: SPEC §8's figures and verdict for a path.

use super::Failure;
use crate::ConfigArgs;
use clap::{Args, Subcommand};
use sim::feasibility;

#[derive(Args)]
pub struct PathArgs {
    #[command(subcommand)]
    pub command: PathCommand,
}

#[derive(Subcommand)]
pub enum PathCommand {
    /// Duration, length, speed, curvature, slip margin and the torque the nominal model needs
    /// to follow the path exactly under the configured slip and disturbance; feasible or not,
    /// and why (SPEC §8: speed ≥ 1.05 × max |η̇| throughout, and that torque ≤ L/2).
    Check(CheckArgs),
}

#[derive(Args)]
pub struct CheckArgs {
    /// The path: a built-in name (parameters from `[scenario.<name>]` of the configuration)
    /// or a CSV file `t,x,y[,vx,vy[,ax,ay]]`.
    #[arg(value_name = "FILE|NAME")]
    pub path: String,
    /// Judge at this wheel-torque limit, N·m (default: `robot.torque_limit_nm`, none =
    /// the speed rule alone).
    #[arg(long, value_name = "NM")]
    pub torque_limit: Option<f64>,
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Print one JSON object (the figures, the torque series and the verdict).
    #[arg(long)]
    pub json: bool,
}

/// Runs `supervisor path …`.
pub fn run(a: &PathArgs) -> Result<(), Failure> {
    match &a.command {
        PathCommand::Check(c) => check(c),
    }
}

fn check(a: &CheckArgs) -> Result<(), Failure> {
    let mut args = a.config.clone();
    if args.path.is_some() || args.scenario.is_some() {
        return Err(Failure::Usage(
            "path check: give the path once, as its argument (not --path or --scenario)".into(),
        ));
    }
    args.path = Some(a.path.clone());
    if let Some(l) = a.torque_limit {
        if !(l.is_finite() && l > 0.0) {
            return Err(Failure::Usage(format!(
                "--torque-limit: expected a number of N·m > 0, got {l}"
            )));
        }
        args.sets.push(format!("robot.torque_limit_nm={l}"));
    }
    let cfg = args.load()?;
    let r = feasibility::report(&cfg);
    let v = feasibility::verdict(&cfg, &r);
    if a.json {
        #[derive(serde::Serialize)]
        struct Out<'a> {
            path: &'a str,
            torque_limit_nm: Option<f64>,
            report: &'a paths::check::PathReport,
            verdict: &'a paths::check::Verdict,
        }
        let out = Out {
            path: &cfg.scenario.path,
            torque_limit_nm: cfg.actuator().torque_limit_nm,
            report: &r,
            verdict: &v,
        };
        println!(
            "{}",
            serde_json::to_string(&out).expect("a path report serialises")
        );
    } else {
        print!("{}", table(&cfg, &r, &v));
    }
    Ok(())
}

fn table(cfg: &msgs::Config, r: &paths::check::PathReport, v: &paths::check::Verdict) -> String {
    let p = cfg.path();
    let kind = match p.spline_kind() {
        Some(k) => format!("file, {}", k.name()),
        None => "built-in".into(),
    };
    let limit = match cfg.actuator().torque_limit_nm {
        Some(l) => format!("{l} N·m"),
        None => "none".into(),
    };
    let mut s = String::new();
    let mut line = |k: &str, v: String| s.push_str(&format!("{k:<22} {v}\n"));
    line("path", format!("{} ({kind})", cfg.scenario.path));
    line("duration", format!("{:.2} s", r.duration_s));
    line("length", format!("{:.2} m", r.length_m));
    line(
        "speed",
        format!(
            "min {:.3} m/s (t = {:.2} s), max {:.3} m/s",
            r.speed_min_mps, r.speed_min_t_s, r.speed_max_mps
        ),
    );
    line("max curvature", format!("{:.3} 1/m", r.curvature_max_per_m));
    line("max lateral slip", format!("{:.3} m/s", r.eta_dot_max_mps));
    line(
        "slip margin",
        format!("{:.3} (min speed / max |η̇|; ≥ 1.05 needed)", r.slip_margin),
    );
    line(
        "exact-tracking torque",
        format!(
            "peak R {:.2} N·m (t = {:.2} s), L {:.2} N·m (t = {:.2} s)",
            r.torque_peak_nm[0],
            r.torque_peak_wheel_t_s[0],
            r.torque_peak_nm[1],
            r.torque_peak_wheel_t_s[1]
        ),
    );
    line("torque limit", limit);
    for l in [None, Some(50.0), Some(20.0)] {
        let w = r.feasible_at(l);
        let at = l.map_or("no limit".to_string(), |l| format!("at {l} N·m"));
        line(
            &format!("feasible {at}"),
            if w.feasible { "yes" } else { "no" }.into(),
        );
    }
    s.push_str(&format!(
        "verdict: {} — {}\n",
        if v.feasible {
            "FEASIBLE"
        } else {
            "NOT FEASIBLE"
        },
        v.reason
    ));
    s
}
