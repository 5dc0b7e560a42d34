//! The cusp planner (`controller.cusp`, `outer_loop::cusp`; issue 8, beyond the paper): under a
//! 20 N·m torque limit it holds the heart's cusps within the aim of 0.3 m where `crab` alone
//! does not; it changes nothing where it never takes over; it runs in lockstep bit for bit like
//! `sim`, and its logs re-simulate.

use anyhow::{anyhow, ensure, Result};
use sim::metrics::Metrics;
use sim::simulate;
use stack_tests::config;
use stack_tests::stack_support::{
    one_stack_at_a_time, resim_identical, scratch, sim_and_lockstep, supervisor,
};

const HEART_20: [(&str, &str); 3] = [
    ("scenario.name", "heart"),
    ("controller.outer_mode", "crab"),
    ("robot.torque_limit_nm", "20"),
];

/// The heart under all of SPEC §2 at 20 N·m: with the planner the run finishes and the max
/// error within ±2 s of every cusp is at most 0.3 m (measured 0.296 m); without it the same run
/// leaves 1.05 m (REPRODUCTION.md §5.7).
#[test]
fn the_planner_holds_the_hearts_cusps_within_the_aim_at_twenty_newton_metres() -> Result<()> {
    let run = |planner: &str| -> Result<Metrics> {
        let mut sets = HEART_20.to_vec();
        sets.push(("controller.cusp.enabled", planner));
        let c = config(&sets);
        let rows = simulate(&c).map_err(|e| anyhow!("planner {planner}: {e}"))?;
        ensure!(rows.len() == 80_000, "{} rows", rows.len());
        Ok(Metrics::of(&rows, &c))
    };
    let with = run("true")?.error.cusp_max_m.expect("the heart has cusps");
    let without = run("false")?.error.cusp_max_m.expect("the heart has cusps");
    ensure!(with <= 0.3, "with the planner {with} m at the cusps");
    ensure!(
        without > 0.9,
        "without the planner {without} m at the cusps"
    );
    Ok(())
}

/// Without a torque limit the planner is not built, and on the oval (never slower than 1 m/s)
/// it never takes over: both runs are the runs without it, bit for bit.
#[test]
fn the_planner_changes_nothing_where_it_never_takes_over() -> Result<()> {
    for base in [
        vec![
            ("scenario.name", "heart"),
            ("controller.outer_mode", "crab"),
        ],
        vec![
            ("controller.outer_mode", "crab"),
            ("robot.torque_limit_nm", "20"),
        ],
    ] {
        let rows = |planner: &str| {
            let mut sets = base.clone();
            sets.push(("controller.cusp.enabled", planner));
            simulate(&config(&sets)).map_err(|e| anyhow!("{e}"))
        };
        let (a, b) = (rows("true")?, rows("false")?);
        ensure!(a.len() == b.len(), "{base:?}: lengths differ");
        for (x, y) in a.iter().zip(&b) {
            ensure!(
                x.x.to_bits() == y.x.to_bits()
                    && x.y.to_bits() == y.y.to_bits()
                    && x.tau_r.to_bits() == y.tau_r.to_bits(),
                "{base:?}: differs at t = {}",
                x.t
            );
        }
    }
    Ok(())
}

/// Started on the heart's reference at its cusp (t = 0), the planner is in command from the
/// start: lockstep `run` is bit-identical to `sim`, and its log re-simulates bit for bit.
#[test]
fn the_planner_runs_in_lockstep_bit_for_bit_and_resims() {
    let _one = one_stack_at_a_time();
    let dir = scratch("cusp");
    let log = dir.join("lockstep.mcap");
    let opts = [
        "--scenario",
        "heart",
        "--set",
        "controller.outer_mode=crab",
        "--set",
        "robot.torque_limit_nm=20",
        "--set",
        "controller.cusp.enabled=true",
        "--set",
        "scenario.start_pose=[0.0, 5.0, 1.5707963267948966]",
        "--duration",
        "3",
    ];
    let (a, b, _) = sim_and_lockstep(&dir, &opts, &["--out", log.to_str().unwrap()]);
    assert_eq!(a.lines().count(), 3001);
    assert!(a == b, "lockstep with the planner differs from sim");
    // The planner was in command: without it the run is another.
    let off = dir.join("off.csv");
    let o = supervisor()
        .arg("sim")
        .args(opts)
        .args(["--set", "controller.cusp.enabled=false", "--trace"])
        .arg(&off)
        .output()
        .expect("sim");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&off).unwrap() != a,
        "the planner changed nothing"
    );
    resim_identical(&log);
}
