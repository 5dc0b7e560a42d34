//! `supervisor bench <what>`: benchmarks that print measured figures with the machine they ran
//! on. Timing is measured, never asserted (STYLE §7).

use super::Failure;
use crate::ConfigArgs;
use clap::{Args, Subcommand};
use sim::Simulator;
use std::time::Instant;

#[derive(Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// What to measure.
#[derive(Subcommand)]
pub enum BenchWhat {
    /// The in-process lockstep simulator (`supervisor sim`'s loop), single-threaded: ticks per
    /// second and real-time factor over repeated runs (default: the 20 s oval with DOB).
    Sim(BenchSimArgs),
    /// The multi-process stack: lockstep real-time factor, and realtime end-to-end latency and
    /// wake-up jitter side by side with a bare iceoryx2 ping-pong between two processes.
    Stack(super::bench_stack::BenchStackArgs),
    /// (Internal) the echo side of `bench stack`'s ping-pong.
    #[command(hide = true)]
    Pong(super::bench_stack::PongArgs),
}

#[derive(Args)]
pub struct BenchSimArgs {
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Measured runs (after the warm-up runs).
    #[arg(long, default_value_t = 20)]
    pub runs: u32,
    /// Warm-up runs, not measured.
    #[arg(long, default_value_t = 3)]
    pub warmup: u32,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Compare position laws in one run: each run steps every law once in turn (so host noise
    /// falls on all alike), and the table gives each law's medians as a ratio to the first's,
    /// e.g. `--compare lookahead,slip`.
    #[arg(long, value_delimiter = ',', value_name = "LAW,LAW,…")]
    pub compare: Vec<String>,
}

/// Runs `supervisor bench …`.
pub fn run(a: &BenchArgs) -> Result<(), Failure> {
    match &a.what {
        BenchWhat::Sim(s) => sim(s),
        BenchWhat::Stack(s) => super::bench_stack::stack(s),
        BenchWhat::Pong(p) => super::bench_stack::pong(p),
    }
}

/// The p-quantile (0..=1) of sorted values, by linear interpolation between closest ranks.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = p * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// One timed run of `cfg` in the simulator, s of wall time.
fn timed_run(cfg: &msgs::Config) -> Result<f64, Failure> {
    let mut s = Simulator::new(cfg);
    let mut checksum = 0.0;
    let start = Instant::now();
    let r = s.run(|rec| checksum += rec.tau[0]);
    let wall = start.elapsed().as_secs_f64();
    std::hint::black_box(checksum);
    r.map_err(|e| Failure::Run(format!("benchmark run diverged: {e}")))?;
    Ok(wall)
}

/// `bench sim --compare a,b,…`: the laws interleaved run by run, medians side by side.
fn compare(a: &BenchSimArgs) -> Result<(), Failure> {
    if a.config.controller.is_some() {
        return Err(Failure::Usage(
            "bench sim: give the laws with --compare, not --controller".into(),
        ));
    }
    let cfgs = a
        .compare
        .iter()
        .map(|law| {
            let mut c = a.config.clone();
            c.controller = Some(law.clone());
            c.load()
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut walls = vec![Vec::with_capacity(a.runs as usize); cfgs.len()];
    for i in 0..(a.warmup + a.runs) {
        for (k, cfg) in cfgs.iter().enumerate() {
            let w = timed_run(cfg)?;
            if i >= a.warmup {
                walls[k].push(w);
            }
        }
    }
    let ticks = cfgs[0].ticks() as f64;
    let sim_s = ticks * cfgs[0].rates.plant_dt();
    let rows: Vec<(String, f64, f64, f64)> = a
        .compare
        .iter()
        .zip(walls.iter_mut())
        .map(|(law, w)| {
            w.sort_by(f64::total_cmp);
            (
                law.clone(),
                quantile(w, 0.1),
                quantile(w, 0.5),
                quantile(w, 0.9),
            )
        })
        .collect();
    let base = rows[0].2;
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    let cpu = supervisor::latency::cpu_model().unwrap_or_else(|| "unknown".into());
    if a.json {
        let laws: Vec<_> = rows
            .iter()
            .map(|(law, p10, p50, p90)| {
                serde_json::json!({
                    "law": law,
                    "wall_s": {"p10": p10, "median": p50, "p90": p90},
                    "realtime_factor_median": sim_s / p50,
                    "cost_vs_first": p50 / base,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "scenario": cfgs[0].scenario.path.as_str(),
                "ticks_per_run": ticks,
                "runs": a.runs,
                "warmup": a.warmup,
                "laws": laws,
                "nproc": nproc,
                "cpu": cpu,
            })
        );
    } else {
        println!(
            "in-process simulator: {}, {ticks} ticks ({sim_s} s simulated) per run, {} runs of each law after {} warm-up, interleaved, 1 thread",
            cfgs[0].scenario.path.as_str(),
            a.runs,
            a.warmup
        );
        println!("machine: {nproc} CPUs, {cpu}");
        println!(
            "  {:<12}{:>14}{:>14}{:>14}{:>16}{:>14}",
            "law", "wall p10 ms", "median ms", "p90 ms", "real-time ×", "vs first"
        );
        for (law, p10, p50, p90) in &rows {
            println!(
                "  {:<12}{:>14.2}{:>14.2}{:>14.2}{:>16.0}{:>14.3}",
                law,
                p10 * 1e3,
                p50 * 1e3,
                p90 * 1e3,
                sim_s / p50,
                p50 / base
            );
        }
    }
    Ok(())
}

fn sim(a: &BenchSimArgs) -> Result<(), Failure> {
    if a.runs == 0 {
        return Err(Failure::Usage("--runs must be at least 1".into()));
    }
    if !a.compare.is_empty() {
        return compare(a);
    }
    let cfg = a.config.load()?;
    let ticks = cfg.ticks();
    let sim_s = ticks as f64 * cfg.rates.plant_dt();
    let mut walls = Vec::with_capacity(a.runs as usize);
    for i in 0..(a.warmup + a.runs) {
        let wall = timed_run(&cfg)?;
        if i >= a.warmup {
            walls.push(wall);
        }
    }
    let mut tps: Vec<f64> = walls.iter().map(|w| ticks as f64 / w).collect();
    tps.sort_by(f64::total_cmp);
    let (p10, p50, p90) = (
        quantile(&tps, 0.1),
        quantile(&tps, 0.5),
        quantile(&tps, 0.9),
    );
    let rtf = |t: f64| t / ticks as f64 * sim_s;
    let nproc = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    let cpu = supervisor::latency::cpu_model().unwrap_or_else(|| "unknown".into());
    if a.json {
        println!(
            "{}",
            serde_json::json!({
                "scenario": cfg.scenario.path.as_str(),
                "law": cfg.controller.law,
                "controller": cfg.controller.kind.name(),
                "ticks_per_run": ticks,
                "simulated_s": sim_s,
                "runs": a.runs,
                "warmup": a.warmup,
                "ticks_per_s": {"p10": p10, "median": p50, "p90": p90},
                "realtime_factor": {"p10": rtf(p10), "median": rtf(p50), "p90": rtf(p90)},
                "threads": 1,
                "nproc": nproc,
                "cpu": cpu,
            })
        );
    } else {
        println!(
            "in-process simulator: {} / {}, {ticks} ticks ({sim_s} s simulated) per run, {} runs after {} warm-up, 1 thread",
            cfg.scenario.path.as_str(),
            cfg.controller.kind.name(),
            a.runs,
            a.warmup
        );
        println!("machine: {nproc} CPUs, {cpu}");
        println!("  {:<18}{:>14}{:>14}{:>14}", "", "p10", "median", "p90");
        println!("  {:<18}{:>14.0}{:>14.0}{:>14.0}", "ticks/s", p10, p50, p90);
        println!(
            "  {:<18}{:>14.0}{:>14.0}{:>14.0}",
            "real-time factor",
            rtf(p10),
            rtf(p50),
            rtf(p90)
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::quantile;

    #[test]
    fn quantiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert!((quantile(&v, 0.1) - 1.4).abs() < 1e-12);
    }
}
