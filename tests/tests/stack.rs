//! The multi-process stack (`supervisor run`): lockstep equivalence with `supervisor sim`,
//! a realtime run, two stacks at once, recovery after SIGKILL, and the loss of the inner loop.
//! No test asserts a maximum time.

use runlog::replay;
use stack_tests::stack_support::{
    describe, first_difference, json, kill, one_stack_at_a_time, scratch, shm_with_prefix,
    stalled_run, supervisor, supervisor_ok, Background,
};
use std::time::Duration;
use wire::BusMessage;

/// `supervisor sim --trace` and `supervisor run --clock lockstep --trace` with the same
/// options; returns both CSV texts.
fn sim_and_lockstep(controller: &str, tag: &str) -> (String, String) {
    sim_and_lockstep_with(&["--controller", controller], tag)
}

/// The same with any options.
fn sim_and_lockstep_with(options: &[&str], tag: &str) -> (String, String) {
    let (sim, run, o) =
        stack_tests::stack_support::sim_and_lockstep(&scratch(tag), options, &["--json"]);
    let j = json(&o);
    assert_eq!(j["clock"], "lockstep");
    assert!(j["failure"].is_null(), "{}", describe(&o));
    (sim, run)
}

fn assert_identical(sim: &str, run: &str) {
    assert_eq!(sim.lines().count(), 20_001, "20 s at 1 kHz plus the header");
    assert_same(sim, run);
}

fn assert_same(sim: &str, run: &str) {
    if let Some((line, a, b)) = first_difference(sim, run) {
        panic!("traces differ at line {line}:\n  sim: {a}\n  run: {b}");
    }
}

#[test]
fn lockstep_dob_is_bit_identical_to_sim() {
    let _one = one_stack_at_a_time();
    let (sim, run) = sim_and_lockstep("dob", "ls-dob");
    assert_identical(&sim, &run);
}

/// Lockstep equals sim also off the default schedule: an inner loop slower than the plant
/// (the plant then waits for a torque on inner ticks only), a faster plant, RK4 substeps, and a
/// torque limit (saturated torques fed back to the observer).
#[test]
fn lockstep_is_bit_identical_to_sim_at_other_rates_with_substeps_and_a_torque_limit() {
    let _one = one_stack_at_a_time();
    let cases: [(&str, &[&str], usize); 4] = [
        (
            "inner 500 Hz, plant 1 kHz",
            &["--set", "rates.inner_hz=500"],
            4000,
        ),
        (
            "plant 2 kHz",
            &[
                "--set",
                "rates.plant_hz=2000",
                "--set",
                "rates.inner_hz=2000",
            ],
            8000,
        ),
        ("3 RK4 substeps", &["--set", "plant.substeps=3"], 4000),
        (
            "torque limit 20 N·m",
            &["--set", "robot.torque_limit_nm=20"],
            4000,
        ),
    ];
    for (i, (what, options, ticks)) in cases.into_iter().enumerate() {
        let mut o = vec!["--duration", "4"];
        o.extend_from_slice(options);
        let (sim, run) = sim_and_lockstep_with(&o, &format!("ls-rates-{i}"));
        assert_eq!(sim.lines().count(), ticks + 1, "{what}");
        assert_same(&sim, &run);
    }
}

#[test]
fn lockstep_smc_is_bit_identical_to_sim() {
    let _one = one_stack_at_a_time();
    let (sim, run) = sim_and_lockstep("smc", "ls-smc");
    assert_identical(&sim, &run);
}

fn cycles(j: &serde_json::Value, p: &str) -> f64 {
    j["timing"][p]["cycles"]
        .as_f64()
        .unwrap_or_else(|| panic!("timing.{p}.cycles missing in {j}"))
}

#[test]
fn realtime_run_keeps_its_rates_and_tracks_like_lockstep() {
    let _one = one_stack_at_a_time();
    // 10 s: the steady window (the last half) starts after the transient (below).
    let rt = supervisor_ok(&["run", "--duration", "10", "--json"], "realtime run");
    let ls = supervisor_ok(
        &["run", "--clock", "lockstep", "--duration", "10", "--json"],
        "lockstep run",
    );
    let (rt, ls) = (json(&rt), json(&ls));
    assert_eq!(rt["clock"], "realtime");
    assert_eq!(rt["ticks"], 10_000);
    // Rates. The plant runs exactly its ticks. The position loop's timer fires once per
    // deadline (late deadlines are served back to back, never merged), so the steps it drove,
    // `cycles − catch_up_steps`, are its 250 Hz; the catch-up steps come on top, taken whenever
    // the plant woke a whole period late on an outer tick and waited for that tick's reference
    // (on this VM 1–390 in idle 6 s runs; a CI run once had ~190). The velocity loop steps
    // once per state it sees; states that queued up while it was not scheduled are merged into
    // one step on the newest (on this VM 40–120 of 6000 in an idle 6 s run), so its bound is a
    // floor. The bounds are fixed: a run that lived through gaps (this VM's vCPUs are
    // sometimes not scheduled for ~100 ms) must still meet them, since surviving them is what
    // the gates are for. How late the loops run is measured by `supervisor latency`, not here.
    assert_eq!(cycles(&rt, "plant"), 10_000.0);
    let outer = &rt["timing"]["outer_loop"];
    let catch_up = outer["catch_up_steps"].as_f64().expect("catch_up_steps");
    let timer_steps = cycles(&rt, "outer_loop") - catch_up;
    assert!(
        (timer_steps - 2500.0).abs() <= 0.05 * 2500.0,
        "outer_loop: {timer_steps} steps on its own deadlines, expected 2500 ± 5 %"
    );
    assert!(catch_up <= 2500.0, "outer_loop: {catch_up} catch-up steps");
    let inner = cycles(&rt, "inner_loop");
    assert!(
        (0.9 * 10_000.0..=10_000.0).contains(&inner),
        "inner_loop: {inner} steps, expected 9000–10000 (one per state, a few merged)"
    );
    assert_eq!(
        rt["timing"]["inner_loop"]["received"]["plant/state"], 10_000,
        "the velocity loop lost states"
    );
    assert_eq!(rt["timing"]["plant"]["published"]["plant/state"], 10_000);
    assert!(rt["timing"]["end_to_end"]["count"].as_u64().unwrap_or(0) > 9000);
    // Tracking as in lockstep once the transient is over. The transients differ: in realtime
    // the velocity loop's first steps can come before the first reference (the position loop
    // starts up to a few ticks after the plant), hold v_d = 0, and the reference's arrival is
    // a step that (20)'s L1·e_v feed-through turns into a torque kick; lockstep has the
    // reference from tick 0. Under the full slip the default law's transient (crab) is
    // sensitive to that start: a CI run whose position loop first stepped on the plant's tick
    // 4 settled 0.6 s earlier than lockstep, and its 6 s run's steady mean, over 3–6 s where
    // the transient ends, was 2.78 mm against lockstep's 4.81 mm. Over 5–10 s the transient
    // is over: lockstep 1.83 mm, realtime 1.91–2.09 mm in 11 runs on this VM (idle and with
    // two CPU hogs, 0–10 gaps; the late start among them: 1.91 mm). The bound, 10 % or 1 mm,
    // catches a broken clock or Δt, which is off by far more (or diverges).
    let steady = |j: &serde_json::Value| j["error"]["steady_mean_m"].as_f64().expect("steady");
    let (a, b) = (steady(&rt), steady(&ls));
    assert!(
        (a - b).abs() <= (0.1 * b).max(0.001),
        "realtime steady mean {a} m vs lockstep {b} m (more than 10 % or 1 mm apart); gaps: {}",
        rt["gaps"]
    );
    assert_eq!(rt["timing"]["plant"]["rt"]["requested_priority"], 80);
}

#[test]
fn two_stacks_at_once_do_not_cross_talk() {
    let _one = one_stack_at_a_time();
    // Two lockstep stacks (DOB and SMC) at the same time: any cross-talk would change a trace.
    let dob = std::thread::spawn(|| sim_and_lockstep("dob", "two-dob"));
    let smc = std::thread::spawn(|| sim_and_lockstep("smc", "two-smc"));
    let (s1, r1) = dob.join().expect("dob thread");
    let (s2, r2) = smc.join().expect("smc thread");
    assert_identical(&s1, &r1);
    assert_identical(&s2, &r2);
    assert_ne!(r1, r2);
}

#[test]
fn after_sigkill_the_next_run_starts_without_manual_cleanup() {
    let _one = one_stack_at_a_time();
    let mut run = Background::start(&["--duration", "30"]);
    run.wait_ready();
    let prefix = run
        .seen
        .last()
        .and_then(|l| l.split_whitespace().nth(2))
        .expect("run prefix")
        .to_string();
    let loops: Vec<i32> = ["plant", "inner_loop", "outer_loop"]
        .iter()
        .map(|p| run.pid(p))
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    kill(run.child.id() as i32, "-KILL");
    let _ = run.child.wait();
    // The loops die with their parent (PR_SET_PDEATHSIG); wait until they are gone.
    for _ in 0..200 {
        if loops
            .iter()
            .all(|p| !std::path::Path::new(&format!("/proc/{p}")).exists())
        {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for p in &loops {
        let status = std::fs::read_to_string(format!("/proc/{p}/status")).unwrap_or_default();
        assert!(
            status.is_empty() || status.contains("State:\tZ"),
            "loop process {p} survived its supervisor"
        );
    }
    assert!(
        !shm_with_prefix(&prefix).is_empty(),
        "expected stale shared memory of the killed run {prefix}"
    );
    let o = supervisor_ok(
        &["run", "--clock", "lockstep", "--duration", "1", "--json"],
        "run after SIGKILL",
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains(&format!("stale files of dead run {prefix}")),
        "{}",
        describe(&o)
    );
    assert_eq!(shm_with_prefix(&prefix), Vec::<String>::new());
}

#[test]
fn killing_the_inner_loop_puts_the_plant_in_its_safe_state() {
    let _one = one_stack_at_a_time();
    let run = Background::ready("20", None);
    std::thread::sleep(Duration::from_millis(1000));
    run.signal(&["inner_loop"], "-KILL");
    let j = run.finish_failed("inner_loop exited (signal 9)");
    assert!(
        j["failure"].as_str().unwrap_or("").contains("inner_loop"),
        "failure: {}",
        j["failure"]
    );
    let safe = j["safety"]["safe_state_ticks"].as_u64().unwrap_or(0);
    assert!(safe > 0, "the plant never entered its safe state: {j}");
    assert!(
        j["timing"]["plant"]["safety_events"].as_u64().unwrap_or(0) > 0,
        "the plant's own report shows no safe-state tick"
    );
}

#[test]
fn a_silent_outer_loop_is_named_and_the_inner_loop_holds_zero() {
    let _one = one_stack_at_a_time();
    let run = Background::ready("20", None);
    let outer = run.pid("outer_loop");
    std::thread::sleep(Duration::from_millis(500));
    // Stopped, not dead: only the age of its messages shows it.
    run.signal(&["outer_loop"], "-STOP");
    let j = run.finish_failed("outer_loop stopped sending");
    assert!(
        j["safety"]["ref_stale_steps"].as_u64().unwrap_or(0) > 50,
        "the inner loop did not hold v_d = 0 on a stale reference: {}",
        j["safety"]
    );
    // The supervisor SIGKILLed the stopped process; nothing of it may remain.
    let status = std::fs::read_to_string(format!("/proc/{outer}/status")).unwrap_or_default();
    assert!(status.is_empty(), "outer_loop {outer} still exists");
}

/// A velocity loop paused for 150 ms (shorter than the heartbeat timeout) comes back: the plant
/// was in its safe state meanwhile, both loops restart their controllers and say so in their status
/// messages, the run completes, and `replay resim` reproduces the log bit for bit, restarts
/// included.
#[test]
fn a_paused_inner_loop_recovers_and_resim_reproduces_the_restarts() {
    let (j, log, _lock) = stalled_run("paused_inner", "3", &[(1000, &["inner_loop"], 150)]);
    assert!(
        j["safety"]["safe_state_ticks"].as_u64().unwrap_or(0) > 0,
        "the plant never entered its safe state during the pause: {}",
        j["safety"]
    );
    let r = supervisor()
        .args(["replay", "resim"])
        .arg(&log)
        .output()
        .expect("resim");
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(r.status.success(), "resim failed:\n{}", describe(&r));
    let restarts: u64 = out
        .lines()
        .next()
        .unwrap_or("")
        .split(", ")
        .find_map(|p| p.strip_suffix(" recorded controller restarts reproduced"))
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no restart count in:\n{out}"));
    assert!(restarts >= 1, "no restart recorded after the pause:\n{out}");
}

/// A lockstep recording loses nothing, even when its writer lags: with a 16-message recorder
/// queue (`WMR_RECORDER_QUEUE`, so that the writer lags on any machine; a realtime recording
/// with it drops, see below) and the loops spread over both CPUs (where a 30 s run used to drop
/// 18–42 k of its ~145 k messages with the normal queue), the recorder's queue drops nothing and
/// the log holds every plant state. Lockstep records losslessly: a writer that lags holds back
/// the supervisor's progress, and the plant's flow control waits for it.
#[test]
fn a_lockstep_recording_loses_nothing_when_its_writer_lags() {
    let _one = one_stack_at_a_time();
    let log = scratch("lockstep-lossless").join("run.mcap");
    let spread = [
        "--set",
        "realtime.plant.cpu=0",
        "--set",
        "realtime.inner.cpu=1",
        "--set",
        "realtime.outer.cpu=1",
    ];
    let o = supervisor()
        .args(["run", "--clock", "lockstep", "--json", "--duration", "30"])
        .args(spread)
        .arg("--out")
        .arg(&log)
        .env("WMR_RECORDER_QUEUE", "16")
        .output()
        .expect("spawn supervisor run");
    assert!(o.status.success(), "{}", describe(&o));
    assert_eq!(queue_full(&log), Some(0));
    let states = replay::load(&log, "test", |_| true)
        .expect("load")
        .bus
        .iter()
        .filter(|(_, m)| matches!(m, BusMessage::PlantState(_)))
        .count();
    assert_eq!(states, 30_000);
}

/// The counterpart: a realtime recording never blocks the supervisor, so with a one-message
/// queue it drops, and counts what it dropped in the log's metadata.
#[test]
fn a_realtime_recording_with_a_tiny_queue_drops_and_counts() {
    let _one = one_stack_at_a_time();
    let log = scratch("realtime-tiny-queue").join("run.mcap");
    let o = supervisor()
        .args(["run", "--json", "--duration", "2", "--out"])
        .arg(&log)
        .env("WMR_RECORDER_QUEUE", "1")
        .output()
        .expect("spawn supervisor run");
    assert!(o.status.success(), "{}", describe(&o));
    let n = queue_full(&log).expect("the log counts its queue-full drops");
    assert!(n > 0, "a 1-message queue dropped nothing");
}

/// The recorder's queue-full count in a log's `drops` metadata (None: not recorded).
fn queue_full(log: &std::path::Path) -> Option<u64> {
    let info = runlog::replay::info::info(log).expect("replay info");
    info.metadata
        .get(runlog::record::META_DROPS)?
        .get(runlog::record::QUEUE_FULL_KEY)?
        .parse()
        .ok()
}
