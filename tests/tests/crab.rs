//! Outer mode `crab` (SPEC §4, beyond the paper): it reduces to `lookahead` without lateral slip,
//! converges without slip, runs in lockstep bit for bit like `sim`, and its logs re-simulate.

use anyhow::{ensure, Result};
use msgs::config::Config;
use sim::metrics::Metrics;
use sim::trace::TraceRow;
use sim::Simulator;
use stack_tests::config;
use stack_tests::sim_support::{metrics, metrics_of, simulate};
use stack_tests::stack_support::{
    json, one_stack_at_a_time, resim_identical, scratch, sim_and_lockstep, supervisor,
};

/// `slip` is the default law; `crab` stays the paper family's default outer mode (issue 8),
/// with the cusp planner on (built only under a torque limit); the shipped heart file says the
/// same.
#[test]
fn crab_is_the_default_outer_mode_and_slip_the_default_law() {
    use msgs::config::OuterMode;
    for c in [config(&[]), Config::default()] {
        assert_eq!(c.controller.outer_mode, OuterMode::Crab);
        assert_eq!(c.controller.law, "slip");
        assert!(c.controller.cusp.enabled);
    }
    let heart = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/heart.toml");
    let text = std::fs::read_to_string(&heart).expect("config/heart.toml");
    let c = Config::from_toml_str(&text, "heart.toml", &[]).expect("heart.toml loads");
    assert_eq!(c.controller.outer_mode, OuterMode::Crab);
    assert_eq!(c.controller.law, "slip");
}

/// `supervisor sim`'s trace of the default configuration with these keys set.
fn trace(sets: &[(&str, &str)]) -> Result<Vec<TraceRow>> {
    simulate(&config(sets))
}

/// The largest distance between two runs' M over the ticks with `t < until` s, m.
fn worst_apart(a: &[TraceRow], b: &[TraceRow], until: f64) -> Result<f64> {
    ensure!(a.len() == b.len());
    Ok(a.iter()
        .zip(b)
        .filter(|(r, _)| r.t < until)
        .map(|(r, q)| (r.x - q.x).hypot(r.y - q.y))
        .fold(0.0, f64::max))
}

/// Without slip the robot never crabs: α̂ stays 0 to rounding, so on the oval `crab` follows
/// `lookahead`'s trajectory within 1e-6 m at every tick (disturbance and +20 % uncertainty
/// kept).
#[test]
fn crab_without_slip_is_lookahead() -> Result<()> {
    let la = trace(&[
        ("plant.slip_scale", "0"),
        ("controller.outer_mode", "lookahead"),
    ])?;
    let cr = trace(&[("plant.slip_scale", "0"), ("controller.outer_mode", "crab")])?;
    let worst = worst_apart(&la, &cr, f64::INFINITY)?;
    ensure!(worst < 1e-6, "crab is {worst} m from lookahead");
    Ok(())
}

/// On the heart without slip `crab` follows `lookahead` within 1e-6 m up to its first cusp
/// (20 s). There `crab` reverses its drive direction, as the reference leaves backwards
/// (`controller.crab.reverse_angle_rad`), where `lookahead` turns the robot round: that is a
/// choice of `crab`, not of its crab angle, and the two paths part (0.143 m at most; `crab`'s
/// steady mean 4.9 mm, `lookahead`'s 7.9 mm). With the reversal off they stay within 1e-4 m
/// (measured 1.7e-5 m: without lateral slip the chord estimate gives α̂ = 0 only up to its
/// O(Δt²) error where speed and yaw rate change, which the hard turns at the cusps amplify),
/// and with α̂ held at 0 as well (`min_speed_mps` above any speed) they are identical to the
/// bit: nothing else in `crab` differs.
#[test]
fn crab_without_slip_on_the_heart_is_lookahead_but_for_the_reversal() -> Result<()> {
    let pi = "3.141592653589793";
    let heart = |extra: &[(&'static str, &'static str)]| {
        let base = [("plant.slip_scale", "0"), ("scenario.name", "heart")];
        trace(&base.iter().chain(extra).copied().collect::<Vec<_>>())
    };
    let la = heart(&[("controller.outer_mode", "lookahead")])?;
    let cr = heart(&[("controller.outer_mode", "crab")])?;
    let before = worst_apart(&la, &cr, 20.0)?;
    ensure!(
        before < 1e-6,
        "crab is {before} m from lookahead before 20 s"
    );
    let all = worst_apart(&la, &cr, f64::INFINITY)?;
    ensure!(
        all > 0.01,
        "crab's reversal at the cusps left it {all} m from lookahead"
    );
    let no_reversal = [
        ("controller.outer_mode", "crab"),
        ("controller.crab.reverse_angle_rad", pi),
        ("controller.crab.flip_angle_rad", pi),
    ];
    let nr = worst_apart(&la, &heart(&no_reversal)?, f64::INFINITY)?;
    ensure!(
        nr < 1e-4,
        "crab without the reversal is {nr} m from lookahead"
    );
    let mut held = no_reversal.to_vec();
    held.push(("controller.crab.min_speed_mps", "100"));
    let h = worst_apart(&la, &heart(&held)?, f64::INFINITY)?;
    ensure!(
        h == 0.0,
        "crab with α̂ held at 0 and no reversal is {h} m from lookahead"
    );
    Ok(())
}

/// Nominal conditions (no slip, no disturbance, no uncertainty): `crab` converges to
/// (numerically) zero on the oval.
#[test]
fn crab_converges_without_slip() -> Result<()> {
    let m = metrics_of(&[
        ("plant.slip_scale", "0"),
        ("plant.disturbance_scale", "0"),
        ("plant.uncertainty", "0"),
        ("controller.outer_mode", "crab"),
    ])?;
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
    let la = config(&[("controller.outer_mode", "lookahead")]);
    let cr = config(&[("controller.outer_mode", "crab")]);
    let (a, b) = (metrics(&la)?, metrics(&cr)?);
    ensure!(
        b.error.steady_mean_m < 0.15 * a.error.steady_mean_m,
        "crab {} m vs lookahead {} m",
        b.error.steady_mean_m,
        a.error.steady_mean_m
    );
    Ok(())
}

/// Issue 8's targets without a torque limit, under all of SPEC §2: the oval's steady mean ≤ 5 mm
/// and max ≤ 10 mm, settled within 2 cm; the heart's tracking mean ≤ 5 mm and max ≤ 20 mm. The
/// oval's mean needs the lead on α̂ (`controller.crab.lead_filter_s`): without it the filter's
/// lag leaves τ·α̇·l ≈ 6 mm.
#[test]
fn crab_meets_the_unlimited_targets_on_both_scenarios() -> Result<()> {
    let oval = metrics_of(&[("controller.outer_mode", "crab")])?;
    let e = &oval.error;
    ensure!(
        e.steady_mean_m <= 0.005 && e.steady_max_m <= 0.010 && oval.settling_s.is_some(),
        "oval {} / {} m, settled {:?}",
        e.steady_mean_m,
        e.steady_max_m,
        oval.settling_s
    );
    let heart = metrics_of(&[
        ("controller.outer_mode", "crab"),
        ("scenario.name", "heart"),
    ])?;
    let e = &heart.error;
    ensure!(
        e.tracking_mean_m <= 0.005 && e.tracking_max_m <= 0.020,
        "heart tracking {} / {} m",
        e.tracking_mean_m,
        e.tracking_max_m
    );
    let lagging = metrics_of(&[
        ("controller.outer_mode", "crab"),
        ("controller.crab.lead_filter_s", "0"),
    ])?;
    ensure!(
        lagging.error.steady_mean_m > 0.005,
        "without the lead {} m",
        lagging.error.steady_mean_m
    );
    Ok(())
}

/// `crab` under a motor's 20 N·m torque limit, with the keys `sets` set after those two.
fn crab_at_twenty_newton_metres(sets: &[(&str, &str)]) -> Config {
    config(
        &[
            &[
                ("controller.outer_mode", "crab"),
                ("robot.torque_limit_nm", "20"),
            ],
            sets,
        ]
        .concat(),
    )
}

/// The oval under all of SPEC §2 with a 20 N·m torque limit: `crab` meets issue 8's limited
/// targets (steady mean ≤ 8 mm, max ≤ 30 mm) because it reverses its drive direction where the
/// crab angle passes ±90° (`flip_angle_rad`). Without reversing (`flip_angle_rad = π`) the same
/// run misses the max target (measured 78 mm): the kink at ±90° asks for more than 20 N·m.
#[test]
fn crab_holds_the_oval_at_twenty_newton_metres_by_reversing() -> Result<()> {
    let m = metrics(&crab_at_twenty_newton_metres(&[]))?;
    ensure!(
        m.error.steady_mean_m <= 0.008 && m.error.steady_max_m <= 0.030,
        "steady {} / {} m",
        m.error.steady_mean_m,
        m.error.steady_max_m
    );
    ensure!(m.settling_s.is_some(), "never settles within the band");
    let pi = std::f64::consts::PI.to_string();
    let fixed = metrics(&crab_at_twenty_newton_metres(&[(
        "controller.crab.flip_angle_rad",
        pi.as_str(),
    )]))?;
    ensure!(
        fixed.error.steady_max_m > 0.030,
        "without reversing the target is met too: {} m",
        fixed.error.steady_max_m
    );
    Ok(())
}

/// The heart under all of SPEC §2 with a 20 N·m torque limit (issue 8): `crab` runs the 80 s
/// without diverging, each cusp's error (±2 s around t = 20, 40, 60, 80 s) stays within
/// 1.2 m (measured 0.92, 1.05, 0.70, 0.33 m), and the tracking max within 0.6 m (measured
/// 0.41 m). Each of the torque-limit measures is needed: without the approach bound
/// (`approach_error_m` = 100 m) the start diverges (measured at 9.96 s), and a governor that
/// budgets the whole limit for B v + C η̇ (`hold_share` = 1) loses the cusp at 60 s (65.7 s).
#[test]
fn crab_finishes_the_heart_at_twenty_newton_metres() -> Result<()> {
    let heart = [
        ("scenario.name", "heart"),
        // `crab` alone: the cusp planner (on by default) is `tests/cusp.rs`'s.
        ("controller.cusp.enabled", "false"),
    ];
    let with = |sets: &[(&str, &str)]| crab_at_twenty_newton_metres(&[&heart[..], sets].concat());
    let c = with(&[]);
    let rows = simulate(&c)?;
    ensure!(rows.len() == 80_000, "{} rows", rows.len());
    let mut all = 0.0_f64;
    for cusp in [20.0, 40.0, 60.0, 80.0] {
        let worst = rows
            .iter()
            .filter(|r| (r.t - cusp).abs() <= 2.0)
            .map(|r| (r.x_d - r.x).hypot(r.y_d - r.y))
            .fold(0.0, f64::max);
        ensure!(worst <= 1.2, "{worst} m around the cusp at {cusp} s");
        all = all.max(worst);
    }
    let m = Metrics::of(&rows, &c);
    // `sim --json`'s error.cusp_max_m is that worst cusp.
    ensure!(
        m.error.cusp_max_m == Some(all),
        "cusp_max_m {:?} against {all}",
        m.error.cusp_max_m
    );
    ensure!(
        m.error.tracking_max_m <= 0.6,
        "tracking max {} m",
        m.error.tracking_max_m
    );
    for (key, value) in [
        ("controller.approach_error_m", "100"),
        ("controller.hold_share", "1"),
    ] {
        ensure!(
            simulate(&with(&[(key, value)])).is_err(),
            "{key} = {value} finishes too"
        );
    }
    Ok(())
}

/// The robot reverses twice a lap on the oval (α = ±90° at t = π/2 + kπ), and between the
/// reversals no torque pulse is left: without a torque limit, after the initial transient, the
/// torque stays below 25 N·m except within 50 ms of a reversal, and below 300 N·m there.
#[test]
fn crab_reverses_twice_a_lap_without_kink_impulses() -> Result<()> {
    let c = config(&[("controller.outer_mode", "crab")]);
    let mut rows = Vec::new();
    Simulator::new(&c)
        .run(|r| rows.push(*r))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    // A reversal puts P on M's other side: the target D' jumps by about 2l.
    let targets: Vec<(f64, [f64; 2])> = rows
        .iter()
        .filter_map(|r| r.outer.map(|o| (r.t, o.target)))
        .collect();
    let jumps: Vec<f64> = targets
        .windows(2)
        .filter(|w| (w[1].1[0] - w[0].1[0]).hypot(w[1].1[1] - w[0].1[1]) > 0.15)
        .map(|w| w[1].0)
        .collect();
    // 20 s: from the first ±90° after the transient (t ≈ 4.7 s), every π s.
    ensure!(jumps.len() >= 5, "reversals at {jumps:?}");
    for w in jumps.windows(2) {
        let gap = w[1] - w[0];
        ensure!(
            (gap - std::f64::consts::PI).abs() < 0.3,
            "reversals {jumps:?} not half a lap apart"
        );
    }
    for r in rows.iter().filter(|r| r.t > 4.0) {
        let near = jumps.iter().any(|j| (r.t - j).abs() < 0.05);
        let peak = r.tau[0].abs().max(r.tau[1].abs());
        ensure!(near || peak < 25.0, "{peak} N·m at t = {}", r.t);
        // At a reversal a short pulse (100–120 N·m measured); 1 000 N·m without the shift of
        // d̂_p2 by the −ω_s·e_p1 change that the reversal makes.
        ensure!(peak < 300.0, "{peak} N·m at the reversal at t = {}", r.t);
    }
    Ok(())
}

/// Lockstep `run` with `crab` is bit-identical to `sim`, and both its log and a realtime crab
/// log (at a 20 N·m torque limit) re-simulate bit for bit.
#[test]
fn crab_runs_in_lockstep_bit_for_bit_and_resims() {
    let _one = one_stack_at_a_time();
    let dir = scratch("crab");
    let (log, rt_log) = (dir.join("lockstep.mcap"), dir.join("realtime.mcap"));
    let opts = ["--set", "controller.outer_mode=crab", "--duration", "4"];
    let (a, b, o) = sim_and_lockstep(&dir, &opts, &["--json", "--out", log.to_str().unwrap()]);
    assert_eq!(json(&o)["outer_mode"], "crab");
    assert_eq!(a.lines().count(), 4001);
    assert!(a == b, "lockstep crab differs from sim");
    // The realtime run under a motor's 20 N·m (the target case, with its governor and
    // rate limit in the log): without a limit, three seconds of a starved host were seen to
    // throw an unlimited `crab` run past the divergence bound (ARCHITECTURE.md, "Emulated
    // stalls"), and this test is about the log re-simulating, not about the host.
    let o = supervisor()
        .args(["run", "--json"])
        .args(opts)
        .args(["--set", "robot.torque_limit_nm=20"])
        .arg("--out")
        .arg(&rt_log)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for l in [&log, &rt_log] {
        resim_identical(l);
    }
}
