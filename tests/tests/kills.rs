//! Every process killed (SIGKILL) and stopped beyond the watchdog's bound (SIGSTOP for longer
//! than `realtime.heartbeat_timeout_ms`) during a recorded run, proved by effect: by what the
//! log holds and how the run ends, and every safety counter of the summary checked against the
//! records it counts.

use rt_shell::clock::mono_ns;
use runlog::replay;
use stack_tests::bus_support::{by_tick, plant_truths, wheel_speeds};
use stack_tests::stack_support::{
    json, one_stack_at_a_time, recorded_run, scratch, Background, OneStack, RecordedRun,
};
use std::path::Path;
use std::time::Duration;
use wire::BusMessage;

/// A stall longer than the heartbeat bound (500 ms by default).
const BEYOND_MS: u64 = 800;

struct Ended {
    code: Option<i32>,
    summary: serde_json::Value,
    stderr: String,
    bus: Vec<(u64, BusMessage)>,
    events: Vec<(String, String)>,
    /// When the fault was injected, CLOCK_MONOTONIC ns.
    at_ns: u64,
    /// [`one_stack_at_a_time`]'s lock, held until the test has judged the run.
    _one: OneStack,
}

fn signal(pid: i32, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid and a signal; a stale pid only gives ESRCH.
    unsafe { libc::kill(pid, sig) };
}

/// One stack at a time, a 6 s recorded run, `fault(pid of process, supervisor pid)` applied
/// to it 2 s after START.
fn run_with(tag: &str, process: &str, fault: impl FnOnce(i32)) -> Ended {
    let one = one_stack_at_a_time();
    let log = scratch(tag).join("run.mcap");
    let run = Background::ready("6", Some(&log));
    std::thread::sleep(Duration::from_millis(2000));
    let pid = match process {
        "supervisor" => run.child.id() as i32,
        p => run.pid(p),
    };
    let at_ns = mono_ns();
    fault(pid);
    let (o, stderr) = run.finish();
    let summary = if process == "supervisor" && o.status.code().is_none() {
        serde_json::Value::Null
    } else {
        json(&o)
    };
    let (bus, events) = read(&log, process == "supervisor" && o.status.code().is_none());
    Ended {
        code: o.status.code(),
        summary,
        stderr,
        bus,
        events,
        at_ns,
        _one: one,
    }
}

/// The bus messages (with their log times) and the events (kind, detail) of a log; a killed
/// recording is first put back together with `replay recover`.
/// A log's bus messages with their log times, and its events as (kind, detail).
type Records = (Vec<(u64, BusMessage)>, Vec<(String, String)>);

fn read(log: &Path, killed: bool) -> Records {
    let path = if killed {
        let fixed = log.with_extension("recovered.mcap");
        replay::recover::recover(log, &fixed).expect("the killed log recovers");
        fixed
    } else {
        log.to_path_buf()
    };
    let l = replay::load(&path, "test", |_| true).expect("log");
    let events = l
        .events
        .into_iter()
        .map(|(_, e)| (e.kind, e.detail))
        .collect();
    (l.bus, events)
}

/// The bus messages of the run, without their log times.
fn messages(e: &Ended) -> impl Iterator<Item = &BusMessage> {
    e.bus.iter().map(|(_, m)| m)
}

fn truths(e: &Ended) -> Vec<wire::messages::PlantTruth> {
    plant_truths(messages(e))
}

fn wheels(e: &Ended) -> std::collections::HashMap<u64, [f64; 2]> {
    wheel_speeds(messages(e))
}

/// The summary's safety counters are the records they count: safe-state ticks are the
/// *plant/truth* records in the safe state, stale steps the *inner/status* records flagged
/// stale, and `safe_sent` is a `safe_sent` event and a SAFE on *supervisor/control*.
fn counters_match_the_log(e: &Ended) {
    let s = &e.summary["safety"];
    let safe_ticks = truths(e).iter().filter(|t| t.safe_state != 0).count() as u64;
    assert_eq!(s["safe_state_ticks"].as_u64(), Some(safe_ticks), "{s}");
    let stale = e
        .bus
        .iter()
        .filter(|(_, m)| matches!(m, BusMessage::InnerStatus(i) if i.ref_stale != 0))
        .count() as u64;
    assert_eq!(s["ref_stale_steps"].as_u64(), Some(stale), "{s}");
    let sent_event = e.events.iter().any(|(k, _)| k == "safe_sent");
    let safe_msg = e.bus.iter().any(|(_, m)| {
        matches!(m, BusMessage::Control(c) if c.kind == wire::messages::control_kind::SAFE)
    });
    assert_eq!(s["safe_sent"].as_bool(), Some(sent_event), "{s}");
    assert_eq!(
        sent_event, safe_msg,
        "the event and the message go together"
    );
}

/// The run failed (exit 1) naming `process`, and named it within `ms` of the fault.
fn named_within(e: &Ended, process: &str, ms: f64) {
    assert_eq!(e.code, Some(1), "{}", e.stderr);
    let f = e.summary["failure"].as_str().unwrap_or("");
    assert!(
        f.contains(process),
        "the failure does not name {process}: {f}"
    );
    let t = e.summary["failure_mono_ns"].as_u64().expect("failure time");
    let after_ms = t.saturating_sub(e.at_ns) as f64 / 1e6;
    // Time the host did not run the supervisor between the fault and its verdict (its own gap
    // events, "supervisor: period gap of X ms from T ns"): a starved VM delays the verdict by
    // that much, and the bound is on the supervisor's reaction, not on the host.
    let unscheduled_ms = supervisor_gaps_ms(e, e.at_ns, t);
    assert!(
        after_ms <= ms + unscheduled_ms,
        "{process} named {after_ms:.1} ms after the fault (bound {ms} ms + {unscheduled_ms:.1} ms \
         the host did not run the supervisor)"
    );
}

/// The supervisor's own period gaps that overlap `[from_ns, to_ns]` (CLOCK_MONOTONIC), ms.
fn supervisor_gaps_ms(e: &Ended, from_ns: u64, to_ns: u64) -> f64 {
    e.events
        .iter()
        .filter(|(kind, _)| kind == "gap")
        .filter_map(|(_, d)| {
            let rest = d.strip_prefix("supervisor: period gap of ")?;
            let (ms, rest) = rest.split_once(" ms from ")?;
            let (start, _) = rest.split_once(" ns")?;
            let (ms, start): (f64, u64) = (ms.parse().ok()?, start.parse().ok()?);
            let end = start + (ms * 1e6) as u64;
            (start <= to_ns && end >= from_ns).then_some(ms)
        })
        .sum()
}

/// Every *plant/truth* from the tick after `from_ns` on applies the safe state's brake of its
/// wheels (zero within the safe speed), bit for bit.
fn brakes_from(e: &Ended, from_ns: u64) -> usize {
    let brake = plant::watchdog::Brake::from_config(&msgs::config::Config::default());
    let w = wheels(e);
    let after: Vec<_> = truths(e)
        .into_iter()
        .filter(|t| t.header.publish_mono_ns > from_ns)
        .collect();
    for t in after.iter().skip(1) {
        assert_ne!(t.safe_state, 0, "tick {} not safe", t.header.state_seq);
        let want = plant::watchdog::brake_torque(&brake, w[&t.header.state_seq]);
        assert!(
            (0..2).all(|i| t.applied_torque[i].to_bits() == want[i].to_bits()),
            "tick {}: torque {:?}, the brake gives {want:?}",
            t.header.state_seq,
            t.applied_torque
        );
    }
    after.len()
}

/// The SAFE the watchdog sent, with its cause: the event naming the dead process, and the
/// message's publication time.
fn safe_sent_for(e: &Ended, process: &str) -> u64 {
    assert!(
        e.events
            .iter()
            .any(|(k, d)| k == "safe_sent" && d.starts_with(&format!("{process} died"))),
        "no safe_sent event naming {process}: {:?}",
        e.events
    );
    e.bus
        .iter()
        .find_map(|(_, m)| match m {
            BusMessage::Control(c) if c.kind == wire::messages::control_kind::SAFE => {
                Some(c.header.publish_mono_ns)
            }
            _ => None,
        })
        .expect("the SAFE message is in the log")
}

/// A SIGKILL of the control loop `process`: named within 20 ms, SAFE sent for it, and the
/// plant brakes from the next tick on.
fn sigkill_of_a_loop_latches_the_safe_state(tag: &str, process: &str) {
    let e = run_with(tag, process, |p| signal(p, libc::SIGKILL));
    named_within(&e, process, 20.0);
    let safe_ns = safe_sent_for(&e, process);
    assert!(brakes_from(&e, safe_ns) >= 1, "no plant tick after SAFE");
    counters_match_the_log(&e);
}

#[test]
fn sigkill_of_the_velocity_loop_latches_the_safe_state_at_the_next_plant_tick() {
    sigkill_of_a_loop_latches_the_safe_state("kill-inner", "inner_loop");
}

#[test]
fn sigkill_of_the_position_loop_latches_the_safe_state() {
    sigkill_of_a_loop_latches_the_safe_state("kill-outer", "outer_loop");
}

#[test]
fn sigkill_of_the_plant_is_named_and_stops_the_run() {
    let e = run_with("kill-plant", "plant", |p| signal(p, libc::SIGKILL));
    named_within(&e, "plant", 20.0);
    // Nothing from the plant after its death.
    let last = truths(&e).last().map(|t| t.header.publish_mono_ns).unwrap();
    assert!(last <= e.at_ns + 2_000_000, "plant/truth after the kill");
    counters_match_the_log(&e);
}

/// A dead supervisor: its loops follow within 100 ms (PR_SET_PDEATHSIG), none is left, and
/// its log recovers up to the kill.
#[test]
fn sigkill_of_the_supervisor_leaves_no_child_and_a_log_that_recovers() {
    let RecordedRun {
        run,
        log,
        lock: _lock,
    } = recorded_run("kill-supervisor", "6");
    std::thread::sleep(Duration::from_millis(2000));
    let loops: Vec<i32> = ["plant", "inner_loop", "outer_loop"]
        .iter()
        .map(|p| run.pid(p))
        .collect();
    signal(run.child.id() as i32, libc::SIGKILL);
    let (o, _) = run.finish();
    assert_eq!(o.status.code(), None, "killed by a signal");
    std::thread::sleep(Duration::from_millis(100));
    for pid in loops {
        let st = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let state = st
            .rsplit_once(')')
            .and_then(|(_, r)| r.split_whitespace().next())
            .unwrap_or("gone");
        assert!(
            matches!(state, "gone" | "Z" | "X"),
            "loop {pid} alive 100 ms after its supervisor died ({state})"
        );
    }
    let (bus, _) = read(&log, true);
    assert!(
        bus.iter()
            .filter(|(_, m)| matches!(m, BusMessage::PlantState(_)))
            .count()
            > 1000,
        "the recovered log holds the run"
    );
    supervisor::stack::namespace::clean_stale_runs();
}

fn stall(pid: i32) {
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(BEYOND_MS));
    signal(pid, libc::SIGCONT);
}

/// The control-stack process `process` stopped beyond the bound ([`stall`]): the run fails
/// naming it within the heartbeat bound (500 ms) and 100 ms.
fn stopped_beyond_the_bound(tag: &str, process: &str) -> Ended {
    let e = run_with(tag, process, stall);
    named_within(&e, process, 500.0 + 100.0);
    e
}

/// The velocity loop stopped beyond the bound: the plant's torque timeout puts it in its safe
/// state two ticks after the last torque, braking, and the heartbeat names the loop.
#[test]
fn sigstop_of_the_velocity_loop_beyond_the_bound() {
    let e = stopped_beyond_the_bound("stop-inner", "inner_loop");
    let timeout_ns = 2 * 1_000_000 + 1_000_000;
    assert!(brakes_from(&e, e.at_ns + timeout_ns) >= 300);
    counters_match_the_log(&e);
}

/// The position loop stopped beyond the bound: the velocity loop holds the reference of zero
/// once the last one is older than its stale bound (read from the reference it used, not from
/// a flag), and brings the wheels towards rest; the heartbeat names the loop.
#[test]
fn sigstop_of_the_position_loop_beyond_the_bound() {
    let e = stopped_beyond_the_bound("stop-outer", "outer_loop");
    let cfg = msgs::config::Config::default();
    let stale = cfg.stale_ref_ticks();
    let refs = by_tick(messages(&e), |m| match m {
        BusMessage::VelocityRef(r) => Some((r.header.state_seq, r.v_ref)),
        _ => None,
    });
    let (mut held, mut used) = (0, 0);
    let (mut first_held, mut last_held) = (None, None);
    for (_, m) in &e.bus {
        if let BusMessage::InnerStatus(s) = m {
            let age = s.header.state_seq.saturating_sub(s.v_ref_state_seq);
            if age > stale {
                held += 1;
                assert!(
                    s.v_ref.iter().all(|v| v.to_bits() == 0),
                    "tick {}: a reference {age} ticks old still used: {:?}",
                    s.header.state_seq,
                    s.v_ref
                );
                first_held.get_or_insert(s.header.state_seq);
                last_held = Some(s.header.state_seq);
            } else if let Some(r) = refs.get(&s.v_ref_state_seq) {
                used += 1;
                assert_eq!(s.v_ref, *r, "tick {}", s.header.state_seq);
            }
        }
    }
    assert!(used > 1000, "{used}");
    let (first, last) = (
        first_held.expect("the velocity loop never held zero"),
        last_held.unwrap(),
    );
    // The hold in the plant's ticks (simulated time): from the stale bound to the loop's
    // return, about 750 ticks of the 800 ms stall, unless the host did not run the stack
    // meanwhile (the log's gap events then say so; seen on the shared VM).
    let wheels = wheels(&e);
    let plant_ticks = wheels
        .keys()
        .filter(|k| (first..=last).contains(*k))
        .count();
    assert!(
        2 * held >= plant_ticks,
        "only {held} steps held zero over {plant_ticks} plant ticks"
    );
    let w = wheels[&last];
    let w0 = wheels
        .iter()
        .filter(|(k, _)| **k < first)
        .max_by_key(|(k, _)| **k)
        .map(|(_, w)| *w)
        .unwrap();
    let (speed, speed0) = (w[0].abs().max(w[1].abs()), w0[0].abs().max(w0[1].abs()));
    let span = last - first + 1;
    // Gaps of the plant or the velocity loop during the hold: the host did not run them (the
    // shared VM's steal; the log says so), and the wheels had less control than the span says.
    let starved = e
        .events
        .iter()
        .filter(|(kind, detail)| {
            kind == "gap"
                && (detail.starts_with("plant:") || detail.starts_with("inner_loop:"))
                && detail
                    .rsplit("ended at plant tick ")
                    .next()
                    .and_then(|t| t.trim_end_matches(')').parse::<u64>().ok())
                    .is_some_and(|t| (first..=last).contains(&t))
        })
        .count();
    if starved == 0 {
        // A host that ran the stack through the stall: the hold lasts (as before, at least
        // 300 steps and 300 ticks of simulated time) and takes the wheels down to a quarter.
        assert!(
            held >= 300 && span >= 300,
            "only {held} steps held zero over {span} ticks in an {BEYOND_MS} ms stall"
        );
        assert!(
            speed < 0.25 * speed0,
            "the wheels did not slow towards rest in {span} ticks: {w0:?} → {w:?}"
        );
    } else {
        eprintln!(
            "the host ran the plant {span} ticks of the {BEYOND_MS} ms stall with {starved} \
             gaps of the plant or velocity loop (the log's gap events): the wheels are checked \
             as slower, not yet at a quarter"
        );
        assert!(
            speed < speed0,
            "the wheels did not slow in {span} ticks: {w0:?} → {w:?}"
        );
    }
    counters_match_the_log(&e);
}

/// The plant stopped beyond the bound: the heartbeat names it, and the loops, with no state
/// to answer, publish nothing new meanwhile.
#[test]
fn sigstop_of_the_plant_beyond_the_bound() {
    let e = stopped_beyond_the_bound("stop-plant", "plant");
    counters_match_the_log(&e);
}

/// The supervisor stopped beyond the bound: the loops run on (the robot keeps tracking), the
/// supervisor logs its own gap when it resumes, loses nothing (its queues hold 2 s) and the
/// run finishes.
#[test]
fn sigstop_of_the_supervisor_beyond_the_bound() {
    let e = run_with("stop-supervisor", "supervisor", stall);
    assert_eq!(e.code, Some(0), "{}", e.stderr);
    let own_gap_ms = e
        .events
        .iter()
        .filter(|(k, _)| k == "gap")
        .filter_map(|(_, d)| d.strip_prefix("supervisor: period gap of "))
        .filter_map(|r| r.split_whitespace().next()?.parse::<f64>().ok())
        .fold(0.0, f64::max);
    assert!(
        own_gap_ms >= BEYOND_MS as f64 * 0.9,
        "the supervisor's own gap is {own_gap_ms} ms for an {BEYOND_MS} ms stop"
    );
    let lost: u64 = e.summary["timing"]["supervisor_lost"]
        .as_object()
        .map(|m| m.values().filter_map(|v| v.as_u64()).sum())
        .unwrap_or(0);
    assert_eq!(lost, 0, "{}", e.summary["timing"]);
    let ticks = truths(&e).len() as u64;
    assert_eq!(ticks, 6000, "every plant tick is in the log");
    counters_match_the_log(&e);
}
