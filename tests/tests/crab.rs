//! Outer mode `crab` (SPEC §4, beyond the paper): it reduces to `lookahead` without lateral slip,
//! converges without slip, runs in lockstep bit for bit like `sim`, and its logs re-simulate.

use anyhow::{ensure, Result};
use msgs::config::{Config, Override, EMBEDDED};
use stack_tests::stack_support::{json, one_stack_at_a_time, scratch, supervisor};
use supervisor::metrics::Metrics;
use supervisor::sim::simulate;

fn config(sets: &[(&str, &str)]) -> Config {
    let o: Vec<Override> = sets
        .iter()
        .map(|(k, v)| Override {
            key: k.to_string(),
            value: v.to_string(),
        })
        .collect();
    Config::from_toml_str("", EMBEDDED, &o).expect("valid test configuration")
}

/// Without slip the robot never crabs: α̂ stays 0 to rounding, so `crab` follows `lookahead`'s
/// trajectory within 1e-6 m at every tick (disturbance and +20 % uncertainty kept).
#[test]
fn crab_without_slip_is_lookahead() -> Result<()> {
    let noslip = [("plant.slip_scale", "0")];
    let la = simulate(&config(&noslip)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let cr = simulate(&config(&[
        ("plant.slip_scale", "0"),
        ("controller.outer_mode", "crab"),
    ]))
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    ensure!(la.len() == cr.len());
    let worst = la
        .iter()
        .zip(&cr)
        .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
        .fold(0.0, f64::max);
    ensure!(worst < 1e-6, "crab is {worst} m from lookahead");
    Ok(())
}

/// Nominal conditions (no slip, no disturbance, no uncertainty): `crab` converges to
/// (numerically) zero on the oval.
#[test]
fn crab_converges_without_slip() -> Result<()> {
    let cfg = config(&[
        ("plant.slip_scale", "0"),
        ("plant.disturbance_scale", "0"),
        ("plant.uncertainty", "0"),
        ("controller.outer_mode", "crab"),
    ]);
    let rows = simulate(&cfg).map_err(|e| anyhow::anyhow!("{e}"))?;
    let m = Metrics::of(&rows, &cfg);
    ensure!(
        m.error.steady_max_m < 1e-5,
        "steady max {} m",
        m.error.steady_max_m
    );
    Ok(())
}

/// Under all of SPEC §2 `crab` removes most of `lookahead`'s crab-angle offset on the oval (a
/// regression bound, not the target: the figures are in REPRODUCTION.md).
#[test]
fn crab_beats_lookahead_under_slip() -> Result<()> {
    let la = config(&[]);
    let cr = config(&[("controller.outer_mode", "crab")]);
    let m = |c: &Config| -> Result<Metrics> {
        let rows = simulate(c).map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(Metrics::of(&rows, c))
    };
    let (a, b) = (m(&la)?, m(&cr)?);
    ensure!(
        b.error.steady_mean_m < 0.15 * a.error.steady_mean_m,
        "crab {} m vs lookahead {} m",
        b.error.steady_mean_m,
        a.error.steady_mean_m
    );
    Ok(())
}

/// Lockstep `run` with `crab` is bit-identical to `sim`, and both its log and a realtime crab
/// log re-simulate bit for bit.
#[test]
fn crab_runs_in_lockstep_bit_for_bit_and_resims() {
    let _one = one_stack_at_a_time();
    let dir = scratch("crab");
    let (sim_csv, run_csv, log, rt_log) = (
        dir.join("sim.csv"),
        dir.join("run.csv"),
        dir.join("lockstep.mcap"),
        dir.join("realtime.mcap"),
    );
    let opts = ["--set", "controller.outer_mode=crab", "--duration", "4"];
    let o = supervisor()
        .arg("sim")
        .args(opts)
        .arg("--trace")
        .arg(&sim_csv)
        .output()
        .expect("sim");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = supervisor()
        .args(["run", "--clock", "lockstep", "--json"])
        .args(opts)
        .arg("--trace")
        .arg(&run_csv)
        .arg("--out")
        .arg(&log)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(json(&o)["outer_mode"], "crab");
    let (a, b) = (
        std::fs::read_to_string(&sim_csv).unwrap(),
        std::fs::read_to_string(&run_csv).unwrap(),
    );
    assert_eq!(a.lines().count(), 4001);
    assert!(a == b, "lockstep crab differs from sim");
    let o = supervisor()
        .args(["run", "--json"])
        .args(opts)
        .arg("--out")
        .arg(&rt_log)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for l in [&log, &rt_log] {
        let r = supervisor()
            .args(["replay", "resim"])
            .arg(l)
            .output()
            .expect("resim");
        assert!(
            r.status.success(),
            "resim of {}: {}{}",
            l.display(),
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        );
    }
}
