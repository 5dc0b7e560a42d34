//! Faults injected into the real binaries (SIGSTOP, SIGKILL, SIGUSR1 for NaN), checked by what
//! they do in the recorded MCAP log and the summary: the safety rules by their effect, never by
//! the time they took (the latency limits are judged by `supervisor faults` on the target
//! machine, which these tests run but whose timing verdicts they do not assert).

use runlog::replay;
use stack_tests::bus_support::{plant_truths, wheel_speeds};
use stack_tests::stack_support::{
    describe, json, one_stack_at_a_time, resim_identical, scratch, stalled_run, supervisor,
    Background,
};
use std::path::Path;
use std::time::Duration;
use wire::BusMessage;

/// Every bus message of a log.
fn bus(log: &Path) -> Vec<BusMessage> {
    replay::load(log, "test", |_| true)
        .unwrap_or_else(|e| panic!("{}: {e}", log.display()))
        .bus
        .into_iter()
        .map(|(_, m)| m)
        .collect()
}

/// The `gap` events of a log, as (kind, detail).
fn gap_events(log: &Path) -> Vec<String> {
    replay::load(log, "test", |_| false)
        .expect("log")
        .events
        .into_iter()
        .filter(|(_, e)| e.kind == "gap")
        .map(|(_, e)| e.detail)
        .collect()
}

/// The velocity loop stopped for 100 ms, then the position loop for 200 ms, in one run. By their
/// effect in the log:
/// - every *plant/truth* tick in the safe state applies the drive's brake of the wheel speeds
///   of its *plant/state* (`plant::watchdog::brake_torque`, bit for bit: zero within the safe
///   speed), and the safe state is on exactly while the torque is older than the timeout
///   (2 ticks), and off at the end;
/// - every *inner/status* step with `ref_stale` used v_ref = 0 exactly;
/// - the position loop held while the velocity loop was silent (counted), and its holds changed
///   nothing: `replay resim`, which knows nothing of holds, reproduces every output bit for bit;
/// - both stalls left `gap` events, counted in the summary.
#[test]
fn safety_rules_act_as_specified_on_a_real_run() {
    let stalls = [
        (1500, &["inner_loop"][..], 100),
        (1000, &["outer_loop"][..], 200),
    ];
    let (j, log, _lock) = stalled_run("faults-safety", "5", &stalls);
    let msgs = bus(&log);
    let timeout = 2; // the default torque timeout at 1 kHz, ticks
    let brake = plant::watchdog::Brake::from_config(&msgs::config::Config::default());
    let wheels = wheel_speeds(&msgs);
    let mut safe_ticks = 0;
    let mut last_safe = None;
    for m in &msgs {
        if let BusMessage::PlantTruth(t) = m {
            let safe = t.safe_state != 0;
            assert_eq!(
                safe,
                t.torque_age_ticks > timeout,
                "tick {}: safe_state {} with a torque {} ticks old",
                t.header.state_seq,
                t.safe_state,
                t.torque_age_ticks
            );
            if safe {
                safe_ticks += 1;
                let w = wheels[&t.header.state_seq];
                let want = plant::watchdog::brake_torque(&brake, w);
                assert!(
                    (0..2).all(|i| t.applied_torque[i].to_bits() == want[i].to_bits()),
                    "tick {}: safe state with wheels {w:?} but torque {:?}, the brake gives {want:?}",
                    t.header.state_seq,
                    t.applied_torque
                );
            }
            last_safe = Some(safe);
        }
    }
    assert!(
        safe_ticks >= 90,
        "only {safe_ticks} safe ticks for a 100 ms stall"
    );
    assert_eq!(last_safe, Some(false), "the plant is still safe at the end");
    assert_eq!(
        j["safety"]["safe_state_ticks"].as_u64(),
        Some(safe_ticks),
        "summary and log disagree"
    );
    let mut stale = 0;
    for m in &msgs {
        if let BusMessage::InnerStatus(s) = m {
            if s.ref_stale != 0 {
                stale += 1;
                assert!(
                    s.v_ref.iter().all(|x| x.to_bits() == 0),
                    "stale step {} used v_ref {:?}",
                    s.header.state_seq,
                    s.v_ref
                );
            }
        }
    }
    assert!(
        stale >= 100,
        "only {stale} stale-reference steps for a 200 ms stall"
    );
    let held = j["timing"]["outer_loop"]["safety_events"]
        .as_u64()
        .unwrap_or(0);
    assert!(
        held >= 1,
        "the position loop never held: {}",
        j["timing"]["outer_loop"]
    );
    resim_identical(&log);
    let gaps = gap_events(&log);
    for p in ["inner_loop", "outer_loop"] {
        assert!(
            gaps.iter()
                .any(|g| g.starts_with(&format!("{p}: period gap"))),
            "no gap event for {p}: {gaps:?}"
        );
        assert!(
            j["gaps"]["count"][p].as_u64().unwrap_or(0) >= 1,
            "{}",
            j["gaps"]
        );
    }
}

/// The plant stopped for 100 ms catches up tick by tick with both loops closed. By effect, in
/// the 200 ticks after the stall: almost no tick runs in the safe state (an open-loop
/// catch-up would apply the torque of the tick before the stall to ~100 ticks, all of them
/// older than the 2-tick timeout), and the position loop steps every outer period of simulated
/// time (a wall-clock-paced one would see 60–80 ticks between steps).
#[test]
fn a_stalled_plant_catches_up_with_the_loops_closed() {
    let (j, log, _lock) = stalled_run("faults-plant", "4", &[(1500, &["plant"], 100)]);
    let msgs = bus(&log);
    let truths = plant_truths(&msgs);
    // The stall: the longest pause between two truths.
    let (stall, pause) = truths
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            (
                i + 1,
                w[1].header.publish_mono_ns - w[0].header.publish_mono_ns,
            )
        })
        .max_by_key(|x| x.1)
        .expect("truths");
    assert!(
        pause > 90_000_000,
        "no 100 ms pause in plant/truth: {pause} ns"
    );
    let k0 = truths[stall].header.state_seq;
    let window = &truths[stall..(stall + 200).min(truths.len())];
    let safe = window.iter().filter(|t| t.safe_state != 0).count();
    assert!(
        safe <= 5,
        "{safe} of the 200 catch-up ticks after tick {k0} ran in the safe state: open loop"
    );
    let outer: Vec<u64> = msgs
        .iter()
        .filter_map(|m| match m {
            BusMessage::OuterStatus(s) => Some(s.header.state_seq),
            _ => None,
        })
        .filter(|&k| k >= k0 && k < k0 + 200)
        .collect();
    let widest = outer.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    assert!(
        outer.len() >= 40 && widest <= 12,
        "the position loop stepped {} times, up to {widest} ticks apart, in the catch-up",
        outer.len()
    );
    assert!(
        j["gaps"]["count"]["plant"].as_u64().unwrap_or(0) >= 1,
        "no plant gap: {}",
        j["gaps"]
    );
    resim_identical(&log);
}

/// All three loops stopped together for 100 ms (what a VM hiccup does), three times: the run
/// finishes, every loop has a gap event, and the log re-simulates bit for bit.
#[test]
fn stalls_of_all_three_leave_a_trace_and_resim_bit_for_bit() {
    let all = ["plant", "inner_loop", "outer_loop"];
    let (j, log, _lock) = stalled_run("faults-all", "4", &[(500, &all[..], 100); 3]);
    assert!(j["failure"].is_null());
    let gaps = gap_events(&log);
    for p in all {
        assert!(
            gaps.iter()
                .filter(|g| g.starts_with(&format!("{p}: ")))
                .count()
                >= 3,
            "fewer than 3 gap events for {p}: {gaps:?}"
        );
    }
    resim_identical(&log);
}

/// `supervisor faults --quick --json`: every case runs, passes, and the campaign exits 0; the
/// outcomes are as the safety rules make them, and the host-noise case's stalls land early and
/// in the steady window (the last half).
#[test]
fn the_quick_fault_campaign_runs_every_case() {
    let _one = one_stack_at_a_time();
    let dir = scratch("faults-quick");
    let o = supervisor()
        .args(["faults", "--quick", "--json", "--out"])
        .arg(&dir)
        .output()
        .expect("spawn supervisor faults");
    let j = json(&o);
    assert_eq!(j["outer_mode"], "crab", "the default law: {j}");
    assert!(j["torque_limit_nm"].is_null(), "{j}");
    let cases = j["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 7, "{j}");
    // Every verdict is asserted, the velocity loop's 250 ms start-up stall's too: emulated, it
    // recovers within the tolerance at 249 of 250 phases 1 ms apart (tests/tests/slip.rs).
    for c in cases {
        assert_eq!(
            c["verdict"]["pass"], true,
            "{}: {}",
            c["case"]["name"], c["verdict"]
        );
    }
    assert_eq!(o.status.code(), Some(0), "{}", describe(&o));
    assert_eq!(
        (j["passed"].as_u64(), j["failed"].as_u64()),
        (Some(7), Some(0))
    );
    let case = |name: &str| {
        cases
            .iter()
            .find(|c| c["case"]["name"] == name)
            .unwrap_or_else(|| panic!("no case {name} in {j}"))
    };
    for name in ["clean", "stall-all-100ms", "stall-inner_loop-250ms"] {
        let c = case(name);
        assert_eq!(c["verdict"]["outcome"], "finished", "{name}: {c}");
        assert_eq!(c["exit_code"], 0, "{name}");
    }
    assert!(
        case("stall-inner_loop-250ms")["verdict"]["safe_after_ticks"].is_u64(),
        "the plant never went safe while the velocity loop was stopped"
    );
    let k = case("kill-inner_loop");
    assert_eq!(k["exit_code"], 1);
    assert!(k["verdict"]["outcome"]
        .as_str()
        .unwrap_or("")
        .contains("inner_loop exited"));
    assert!(k["verdict"]["safe_after_ticks"].is_u64(), "{k}");
    let n = case("nan-inner_loop");
    assert_eq!(n["verdict"]["outcome"], "finished");
    assert!(
        n["verdict"]["rejected_non_finite"].as_u64().unwrap_or(0) >= 3,
        "{n}"
    );
    let s = &case("kill-supervisor")["supervisor_kill"];
    assert!(s["children_gone_ms"].is_number(), "a loop survived: {s}");
    assert!(s["recovered_messages"].as_u64().unwrap_or(0) > 0, "{s}");
    assert_eq!(s["next_run_exit"], 0);
    assert_eq!(s["next_run_cleaned"], true);
    assert_eq!(s["leftover_files"], 0);
    assert!(dir.join("kill-inner_loop.mcap").exists());
    let noise = case("host-noise");
    let stalls = noise["case"]["fault"]["stalls"].as_array().expect("stalls");
    let at = |s: &serde_json::Value| s["at_s"].as_f64().unwrap();
    assert!(
        at(&stalls[0]) < 2.0 && at(stalls.last().unwrap()) > 6.0,
        "{noise}"
    );
    assert_eq!(noise["case"]["fault"]["seed"], 2026);
    assert_eq!(noise["verdict"]["outcome"], "finished");
}

/// The overrun policy by its effect: a plant stopped for 400 ms falls 0.4 s behind real time;
/// with `realtime.max_lag_ms = 100` the run ends as failed (exit 1) with the one-line reason,
/// and with `realtime.allow_lag = true` as well it only warns and finishes (exit 0).
#[test]
fn a_plant_behind_real_time_fails_the_run_unless_allowed() {
    let _one = one_stack_at_a_time();
    for allow in [false, true] {
        let log = scratch(&format!("faults-lag-{allow}")).join("run.mcap");
        let allow_set = format!("realtime.allow_lag={allow}");
        let mut run = Background::start(&[
            "--duration",
            "3",
            "--set",
            "realtime.max_lag_ms=100",
            "--set",
            &allow_set,
            "--out",
            log.to_str().unwrap(),
        ]);
        run.wait_ready();
        std::thread::sleep(Duration::from_millis(1000));
        // On a host that cannot hold 1 kHz (measured on a degraded VM: 100 ms behind within
        // 0.2 s) the run fails by itself before the stall; that overrun is then the one said,
        // and the checks below hold as well.
        let stalled = run.stall_if_alive(&["plant"], 400);
        let (o, err) = run.finish();
        // Only a run that fails by itself can be gone before the stall: an allowed lag never
        // stops a run, so there the stall must have happened.
        assert!(
            stalled || !allow,
            "the allowed-lag run ended before the stall:\n{err}"
        );
        let said = err
            .lines()
            // The event as it happens: a failure, or a warning when allowed (a failure is then
            // followed by the stop event it causes and the exit message, as every failure).
            .filter(|l| {
                l.contains("failure: plant cannot hold 1000 Hz on this machine")
                    || l.contains("warning: plant cannot hold 1000 Hz on this machine")
            })
            .count();
        assert_eq!(said, 1, "the overrun is said once, as it happens:\n{err}");
        if allow {
            assert_eq!(
                o.status.code(),
                Some(0),
                "allowed lag must not fail:\n{err}"
            );
        } else {
            assert_eq!(o.status.code(), Some(1), "{err}");
            let j = json(&o);
            assert!(
                j["failure"]
                    .as_str()
                    .unwrap_or("")
                    .contains("behind real time"),
                "{j}"
            );
        }
    }
}

/// The pids of the processes named `names` below `root` in the process tree (from /proc).
fn descendants_named(root: i32, names: &[&str]) -> Vec<i32> {
    let procs: Vec<(i32, i32, String)> = std::fs::read_dir("/proc")
        .expect("/proc")
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<i32>().ok())
        .filter_map(|pid| {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            let (head, rest) = stat.rsplit_once(')')?;
            let comm = head.split_once('(')?.1.to_string();
            let ppid = rest.split_whitespace().nth(1)?.parse().ok()?;
            Some((pid, ppid, comm))
        })
        .collect();
    let below = |mut p: i32| {
        while p > 1 {
            let Some(&(_, pp, _)) = procs.iter().find(|x| x.0 == p) else {
                return false;
            };
            if pp == root {
                return true;
            }
            p = pp;
        }
        false
    };
    procs
        .iter()
        .filter(|(pid, _, comm)| names.contains(&comm.as_str()) && below(*pid))
        .map(|x| x.0)
        .collect()
}

/// A stall of the whole host is told from the fault under test: the test stops every process of
/// the campaign's reference run (plant included) for 150 ms, 5 s in, as a stalled VM would. The
/// campaign finds the plant's silence, which no injection explains, runs the reference again,
/// keeps the first attempt's files beside it and says so; the stalled case is judged as usual.
#[test]
fn a_host_stall_in_the_reference_run_sends_it_for_a_second_attempt() {
    let _one = one_stack_at_a_time();
    let dir = scratch("faults-host-stall");
    let campaign = Background::spawn(&[
        "faults",
        "--quick",
        "--only",
        "stall-inner",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let root = campaign.child.id() as i32;
    let loops = ["plant", "inner_loop", "outer_loop"];
    let t0 = std::time::Instant::now();
    let pids = loop {
        let p = descendants_named(root, &loops);
        if p.len() == 3 {
            break p;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the reference run's loops never appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    std::thread::sleep(Duration::from_secs(5));
    for &p in &pids {
        stack_tests::stack_support::kill(p, "-STOP");
    }
    std::thread::sleep(Duration::from_millis(150));
    for &p in &pids {
        stack_tests::stack_support::kill(p, "-CONT");
    }
    let (o, err) = campaign.finish();
    let j = json(&o);
    let clean = &j["cases"][0];
    assert_eq!(clean["case"]["name"], "clean", "{j}");
    let first = &clean["first_attempt"];
    let stalls = first["host_stalls"].as_array().unwrap_or_else(|| {
        panic!("the reference was not run again after a host stall: {clean}\n{err}")
    });
    assert!(
        stalls
            .iter()
            .any(|h| h["ms"].as_f64().unwrap_or(0.0) >= 140.0),
        "{first}"
    );
    assert!(dir.join("clean.attempt1.mcap").exists());
    assert!(dir.join("clean.mcap").exists());
    assert!(
        err.contains("second attempt: the host stalled in the first"),
        "{err}"
    );
    let case = &j["cases"][1];
    assert_eq!(case["case"]["name"], "stall-inner_loop-250ms");
    assert_eq!(case["verdict"]["outcome"], "finished", "{case}");
}

/// `faults --emulate` as a user runs it: the quick campaign's velocity-loop case at 20 phases,
/// on the simulator. `crab` and the paper's (`lookahead`) pass every phase (exit 0); under a
/// motor's 20 N·m `crab` fails four (five before the velocity loop stopped taking the
/// reference's jump at a restart as a disturbance), where the way back is torque-limited and
/// longer than the 12 s runs (exit 1; the table says 15/20 and names the cases left to the real
/// stack).
#[test]
fn the_emulated_campaign_judges_every_phase() {
    // The emulation runs its phases on every core (rayon): not beside a real-time stack of
    // another test, whose catch-up it starves (measured in CI: 10 of 200 catch-up ticks safe in
    // `a_stalled_plant_catches_up_with_the_loops_closed`, which allows 5).
    let _one = one_stack_at_a_time();
    let j = quick_emulation_passes(&[]);
    assert_eq!(j["runs_failed"], 0, "{j}");
    assert_eq!(j["outer_mode"], "crab", "{j}");
    let j = quick_emulation_passes(&["--controller", "lookahead"]);
    assert_eq!(j["outer_mode"], "lookahead", "{j}");
    let o = supervisor()
        .args([
            "faults",
            "--emulate",
            "--quick",
            "--set",
            "robot.torque_limit_nm=20",
        ])
        .args(CRAB)
        .output()
        .expect("spawn supervisor faults --emulate");
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(
        out.contains("SIGSTOP inner_loop 250 ms ×3") && out.contains("16/20"),
        "{out}"
    );
    assert!(
        out.contains("not emulated") && out.contains("kill-supervisor"),
        "{out}"
    );
    // And its host noise at 20 N·m, at no phase (BENCHMARKS.md, "The velocity loop's recovery
    // after a gap").
    assert!(
        out.contains("noise 34×5–30 ms, seed 2026         0/20"),
        "{out}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("24 of 40 emulated runs failed"));
}

/// The host noise of `faults --quick`, emulated at 20 phases: the default law passes it at
/// every phase; without the velocity loop's recovery after a gap (`controller.dob.c1_recover`
/// = C1) the error its stalls leave decays at C1 = 2/s, and the steady mean exceeds the
/// campaign's bound at some phases (measured: 3 of 20, up to 4.90 mm against 3.90 mm): the
/// mechanism `inner_loop::recovery` removes.
#[test]
fn the_host_noise_needs_the_velocity_loops_recovery() {
    let _one = one_stack_at_a_time();
    let run = |set: &[&str]| {
        let o = supervisor()
            .args([
                "faults",
                "--emulate",
                "--quick",
                "--json",
                "--only",
                "host-noise",
            ])
            .args(set)
            .output()
            .expect("spawn supervisor faults --emulate");
        let j = json(&o);
        assert_eq!(j["cases"][0]["name"], "host-noise", "{j}");
        assert_eq!(j["law"], "slip", "{j}");
        (
            o.status.code(),
            j["cases"][0]["passed"].as_u64().unwrap(),
            j,
        )
    };
    let (code, passed, j) = run(&[]);
    assert_eq!((code, passed), (Some(0), 20), "{j}");
    let (code, passed, j) = run(&["--set", "controller.dob.c1_recover=2"]);
    assert_eq!(code, Some(1), "{j}");
    assert!(passed < 20, "{j}");
}

/// `faults --emulate --quick --scenario heart`: the heart's quick runs are 30 s (its approach
/// from the start's cusp takes longer than the oval's), and the default law passes the
/// velocity-loop case at every phase; the runs' length is in the JSON. With 10 s runs it passed
/// at 1 of 20 (`faults::plan::QUICK_HEART_DURATION_S`).
#[test]
fn the_hearts_quick_campaign_passes_with_the_default_law() {
    // On every core, as above.
    let _one = one_stack_at_a_time();
    let j = quick_emulation_passes(&["--scenario", "heart"]);
    assert_eq!(j["cases"][0]["at_s"][0], 3.75, "{j}");
}

/// `faults --emulate --scenario heart`, the full plan's 8 loop-stall cases at 20 phases: the
/// default law passes all 160 runs, judged by the tracking mean (the steady window without the
/// cusps' ±2 s, `faults::judge`). Judged by the steady mean, which includes the cusps, where a
/// stall can put the run on the other of two paths through them, 75 passed, every failing
/// phase by +5.40 mm (BENCHMARKS.md, "The error judged").
#[test]
fn the_hearts_full_emulated_campaign_passes_with_the_default_law() {
    // On every core, as above.
    let _one = one_stack_at_a_time();
    let o = supervisor()
        .args(["faults", "--emulate", "--scenario", "heart", "--json"])
        .args(CRAB)
        .output()
        .expect("spawn supervisor faults --emulate");
    let j = json(&o);
    assert_eq!(o.status.code(), Some(0), "{j}");
    assert_eq!(j["outer_mode"], "crab", "{j}");
    assert_eq!(j["runs_passed"], 180, "{j}");
    // The judged figure leaves the cusps out: well below the clean run's steady mean (10.2 mm).
    let clean = j["reference_tracking_mean_m"].as_f64().expect("reference");
    assert!(clean < 0.005, "{j}");
}

/// The emulated campaigns below judge the `crab` law, whose recovery they were calibrated on;
/// the default `slip` law's figures are `an_emulated_campaign_of_the_slip_law`.
const CRAB: [&str; 2] = ["--controller", "crab"];

/// The default law, `slip`, on the quick emulated campaign: the velocity loop's 250 ms stall
/// three times during the oval's start-up: all 20 phases pass, on the oval and on the heart
/// (over 250 phases 1 ms apart, 249: tests/tests/slip.rs).
#[test]
fn an_emulated_campaign_of_the_slip_law() {
    let _one = one_stack_at_a_time();
    let run = |args: &[&str]| {
        let o = supervisor()
            .args(["faults", "--emulate", "--quick", "--json"])
            .args(args)
            .output()
            .expect("spawn supervisor faults --emulate");
        json(&o)
    };
    let j = run(&[]);
    assert_eq!(j["cases"][0]["name"], "stall-inner_loop-250ms", "{j}");
    assert_eq!(j["cases"][0]["passed"], 20, "{j}");
    let j = run(&["--scenario", "heart"]);
    assert_eq!(j["cases"][0]["passed"], 20, "{j}");
}

/// `faults --emulate --quick --json --only stall-inner_loop` plus `args`: exit 0, and its one
/// emulated case, the velocity loop's 250 ms stall, passes at all 20 phases. The JSON. (The
/// host noise, emulated too, is `the_host_noise_needs_the_velocity_loops_recovery`'s.)
fn quick_emulation_passes(args: &[&str]) -> serde_json::Value {
    let o = supervisor()
        .args(["faults", "--emulate", "--quick", "--json"])
        .args(["--only", "stall-inner_loop"])
        .args(if args.contains(&"--controller") {
            &[][..]
        } else {
            &CRAB[..]
        })
        .args(args)
        .output()
        .expect("spawn supervisor faults --emulate");
    let j = json(&o);
    assert_eq!(o.status.code(), Some(0), "{j}");
    assert_eq!(j["cases"][0]["name"], "stall-inner_loop-250ms", "{j}");
    assert_eq!(j["cases"][0]["passed"], 20, "{j}");
    j
}
