//! The default law `slip` against the oval's and the heart's targets of the previous default
//! (`crab`, docs/CONTROLLERS.md), with and without a motor's 20 N·m, and its stop planner on a
//! path other than the heart: a circle whose reference slows below the slip.

use anyhow::{anyhow, ensure, Result};
use msgs::config::Config;
use sim::metrics::Metrics;
use sim::simulate;
use stack_tests::config;
use stack_tests::stack_support::{describe, supervisor};

/// The metrics of `supervisor sim` with these keys set, and the simulated length, s.
fn run(cfg: &Config) -> Result<(Metrics, f64)> {
    let rows = simulate(cfg).map_err(|e| anyhow!("{e}"))?;
    let end = rows.last().map_or(0.0, |r| r.t);
    Ok((Metrics::of(&rows, cfg), end))
}

fn mm(x: f64) -> f64 {
    x * 1000.0
}

/// The oval, the previous targets: steady mean / max ≤ 5 / 10 mm without a limit and ≤ 8 /
/// 30 mm at 20 N·m. At 20 N·m the drive reverses at every point where the slip is as fast as
/// the path (sin β = |η̂|/|V| → 1); before the heading reference held its rate across the
/// ill-conditioned zone there (and chose the branch there by θ_r, not by those rates), each
/// reversal cost a 0.1 rad heading dip, saturated the yaw torque and left 20 / 69 mm.
#[test]
fn the_oval_meets_its_targets_with_and_without_a_limit() -> Result<()> {
    for (limit, mean, max) in [(None, 5.0, 10.0), (Some("20"), 8.0, 30.0)] {
        let sets: Vec<(&str, &str)> = limit
            .map(|l| vec![("robot.torque_limit_nm", l)])
            .unwrap_or_default();
        let (m, _) = run(&config(&sets))?;
        let (a, b) = (mm(m.error.steady_mean_m), mm(m.error.steady_max_m));
        ensure!(
            a <= mean && b <= max,
            "oval, limit {limit:?}: steady mean / max {a:.2} / {b:.2} mm, target {mean} / {max}"
        );
    }
    Ok(())
}

/// The heart: tracking mean / max (without ±2 s of the cusps) ≤ 5 / 20 mm without a limit;
/// at 20 N·m it finishes its 80 s with the max within ±2 s of the cusps ≤ 0.3 m (the aim), and
/// without the stop planner it does not (measured 1.45 m, and 2.54 m after the cusps).
#[test]
fn the_heart_meets_its_targets_and_the_stop_planner_is_what_holds_the_cusps() -> Result<()> {
    let (m, end) = run(&config(&[("scenario.name", "heart")]))?;
    ensure!(end > 79.9, "the heart stopped at {end} s");
    let (a, b) = (mm(m.error.tracking_mean_m), mm(m.error.tracking_max_m));
    ensure!(a <= 5.0 && b <= 20.0, "heart: tracking {a:.2} / {b:.2} mm");

    let limited = |planner: &str| {
        run(&config(&[
            ("scenario.name", "heart"),
            ("robot.torque_limit_nm", "20"),
            ("controller.slip.stop_planner", planner),
        ]))
    };
    let (with, end) = limited("true")?;
    ensure!(end > 79.9, "the heart at 20 N·m stopped at {end} s");
    let cusp = with
        .error
        .cusp_max_m
        .ok_or_else(|| anyhow!("no cusp max"))?;
    ensure!(cusp <= 0.3, "heart at 20 N·m: {cusp:.3} m near the cusps");
    ensure!(
        with.error.tracking_max_m < 0.1,
        "heart at 20 N·m: {:.3} m after the cusps",
        with.error.tracking_max_m
    );
    let (without, _) = limited("false")?;
    let off = without.error.cusp_max_m.unwrap_or(f64::INFINITY);
    ensure!(
        off > 1.5 * cusp,
        "without the planner {off:.3} m near the cusps, with it {cusp:.3} m: it does nothing"
    );
    Ok(())
}

/// A circle of 3 m whose speed swings between 2.1 and 0.3 m/s (below the slip's 1 m/s for 8 s
/// of 30): not the heart, and no cusp, but a reference the slip outruns. Under 50 and 20 N·m
/// the stop planner takes over there and cuts the largest error (measured 0.71 → 0.32 m at
/// 50 N·m, 1.65 → 0.41 m at 20 N·m); without a limit it is not built, so the runs agree to
/// the bit.
#[test]
fn the_stop_planner_serves_a_path_that_slows_below_the_slip() -> Result<()> {
    let dir = stack_tests::stack_support::scratch("slip-slow-circle");
    let file = dir.join("slow_circle.csv");
    let mut csv = String::from("t,x,y\n");
    for i in 0..=1500 {
        let t = f64::from(i) * 0.02;
        let s =
            1.2 * t + 0.9 * 10.0 / std::f64::consts::TAU * (std::f64::consts::TAU * t / 10.0).sin();
        let a = s / 3.0;
        csv += &format!("{t},{},{}\n", 3.0 * a.cos(), 3.0 * a.sin());
    }
    std::fs::write(&file, csv)?;
    let path = file.to_str().expect("utf-8 path");

    // `path check` calls it infeasible: the speed falls below the slip.
    let o = supervisor().args(["path", "check", path]).output()?;
    let out = String::from_utf8_lossy(&o.stdout);
    ensure!(out.contains("NOT FEASIBLE"), "{}", describe(&o));

    let max = |limit: Option<&str>, planner: &str| -> Result<f64> {
        // As `supervisor sim --path FILE` loads it (the file read into `scenario.path_csv`).
        let mut sets = vec![format!("controller.slip.stop_planner={planner}")];
        if let Some(l) = limit {
            sets.push(format!("robot.torque_limit_nm={l}"));
        }
        let cfg = sim::config_file::ConfigSource {
            scenario: Some(path),
            sets: &sets,
            ..Default::default()
        }
        .load()
        .map_err(|e| anyhow!("{e}"))?;
        let (m, end) = run(&cfg)?;
        ensure!(end > 29.9, "stopped at {end} s");
        Ok(m.error.max_m)
    };
    for limit in ["50", "20"] {
        let (on, off) = (max(Some(limit), "true")?, max(Some(limit), "false")?);
        ensure!(
            on < 0.6 * off,
            "at {limit} N·m: max {on:.3} m with the planner, {off:.3} m without"
        );
    }
    ensure!(max(None, "true")? == max(None, "false")?);
    Ok(())
}

/// The quick fault campaign's hardest case, emulated (`sim --stall`): three 250 ms stalls of
/// the velocity loop during the start-up approach, at 250 phases 1 ms apart from 1.5 s. The
/// wheels coast up under the slip during the gaps and the forward slip can carry the robot
/// 1.5 m off, with 3 s to come back before the judged window. Measured: 249 of 250 pass (the
/// miss +9.8 mm against 5 mm); the law before the held heading rate and the approach bound of
/// 0.7 m/s passed 235, with `approach_mps = 0.6` 224.
#[test]
fn three_start_up_stalls_of_the_velocity_loop_recover_at_almost_every_phase() -> Result<()> {
    let o = supervisor()
        .args([
            "faults",
            "--emulate",
            "--quick",
            "--json",
            "--phases",
            "250",
            "--phase-step-ms",
            "1",
        ])
        .output()?;
    let j = stack_tests::stack_support::json(&o);
    let case = &j["cases"][0];
    ensure!(case["name"] == "stall-inner_loop-250ms", "{j}");
    let passed = case["passed"].as_u64().unwrap_or(0);
    ensure!(
        passed >= 245,
        "{passed} of 250 phases passed: {}",
        describe(&o)
    );
    let worst = case["phases"]
        .as_array()
        .map(|p| {
            p.iter()
                .filter_map(|x| x["tracking_delta_m"].as_f64())
                .fold(0.0, f64::max)
        })
        .unwrap_or(f64::INFINITY);
    ensure!(worst < 0.02, "worst tracking delta {worst} m");
    Ok(())
}
