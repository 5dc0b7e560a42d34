//! The judge's rules, case by case.

use super::*;
use crate::faults::plan::plan;
use serde_json::json;

const MS: u64 = 1_000_000;

fn limits() -> Limits {
    Limits {
        clean_tracking_m: Some(0.08),
        clean_steady_m: Some(0.08),
        stale_ticks: 50,
        timeout_ticks: 2,
        brake: Brake::from_config(&msgs::config::Config::default()),
        gap_threshold_ms: 5.0,
        periods_ms: [1.0, 1.0, 4.0],
    }
}

fn case(name: &str) -> Case {
    plan(20.0, false)
        .into_iter()
        .find(|c| c.name == name)
        .unwrap()
}

fn truths(safe_from: Option<u64>, until: u64) -> Vec<TruthFact> {
    (0..until)
        .map(|k| {
            let safe = safe_from.is_some_and(|s| k >= s && k < s + 5);
            TruthFact {
                tick: k,
                publish_mono_ns: k * MS,
                safe,
                age_ticks: if safe { 3 } else { 0 },
                applied: if safe { [0.0; 2] } else { [1.0, 2.0] },
                wheels: Some([5.0, -5.0]),
            }
        })
        .collect()
}

/// A stall case's summary with the tracking mean `tracking`; its steady mean, which the
/// judge does not read (module doc), is 50 mm more, as if the cusps had moved.
fn stall_summary(tracking: f64) -> serde_json::Value {
    json!({
        "failure": null,
        "error": {"tracking_mean_m": tracking, "steady_mean_m": tracking + 0.05},
        "gaps": {"list": [{"process": "inner_loop", "kind": "period",
            "start_mono_ns": 100 * MS, "duration_ms": 101.0,
            "detected_mono_ns": 107 * MS}]},
        "timing": {}
    })
}

/// A silence of the plant is the host's only where no injection (widened by the margin)
/// overlaps it, and only from the threshold up.
#[test]
fn host_stalls_are_silences_no_injection_explains() {
    let mut t = truths(None, 1000);
    // Silences (the period of 1 ms plus a delay): 61 ms before tick 200, 49 ms before 400,
    // 121 ms before 700 (every tick from there on is published that much later).
    for (from, ms) in [(200, 60), (400, 48), (700, 120)] {
        for x in t.iter_mut().filter(|x| x.tick >= from) {
            x.publish_mono_ns += ms * MS;
        }
    }
    let all = host_stalls(&t, &[], HOST_STALL_MS, INJECTION_MARGIN_MS);
    let ticks: Vec<u64> = all.iter().map(|h| h.tick).collect();
    assert_eq!(ticks, vec![200, 700], "{all:?}");
    assert!((all[0].ms - 61.0).abs() < 1e-9 && (all[1].ms - 121.0).abs() < 1e-9);
    // An injection ending 40 ms before the silence at 700 explains it; one ending 60 ms
    // before does not.
    let silence_start = t[699].publish_mono_ns;
    let near = [(silence_start - 100 * MS, silence_start - 40 * MS)];
    let far = [(silence_start - 100 * MS, silence_start - 60 * MS)];
    let ticks = |inj: &[(u64, u64)]| -> Vec<u64> {
        host_stalls(&t, inj, HOST_STALL_MS, INJECTION_MARGIN_MS)
            .iter()
            .map(|h| h.tick)
            .collect()
    };
    assert_eq!(ticks(&near), vec![200]);
    assert_eq!(ticks(&far), vec![200, 700]);
    // A SIGSTOP of the plant itself is the injection.
    let own = [(t[199].publish_mono_ns + MS, t[200].publish_mono_ns - MS)];
    assert_eq!(ticks(&own), vec![700]);
    assert!(host_stalls(&[], &[], HOST_STALL_MS, INJECTION_MARGIN_MS).is_empty());
}

#[test]
fn a_recovered_stall_passes_with_its_detection_and_safe_ticks() {
    let obs = Observed {
        exit_code: Some(0),
        summary: Some(stall_summary(0.081)),
        injections: vec![(100 * MS + 300_000, 200 * MS)],
        truths: truths(Some(103), 1000),
        ..Observed::default()
    };
    let v = judge(&case("stall-inner_loop-100ms"), &obs, &limits());
    assert!(v.pass, "{:?}", v.reasons);
    assert_eq!(v.outcome, "finished");
    assert!((v.detected_ms.unwrap() - 6.7).abs() < 1e-9);
    assert_eq!(v.safe_after_ticks, Some(2));
    assert!((v.tracking_delta_m.unwrap() - 0.001).abs() < 1e-12);
}

#[test]
fn a_stall_fails_on_error_inconsistent_safety_or_a_missing_trace() {
    let mut obs = Observed {
        exit_code: Some(0),
        summary: Some(stall_summary(0.095)),
        injections: vec![(100 * MS, 200 * MS)],
        truths: truths(None, 1000),
        ..Observed::default()
    };
    obs.truths[500].age_ticks = 9; // old torque but not safe
    obs.truths[999].safe = true; // and safe at the end, with a torque
    obs.truths[999].age_ticks = 9;
    let v = judge(&case("stall-plant-100ms"), &obs, &limits());
    assert!(!v.pass);
    let all = v.reasons.join("\n");
    assert!(all.contains("tracking mean error 15.00 mm"), "{all}");
    assert!(all.contains("plant tick 500: safe_state = 0"), "{all}");
    assert!(
        all.contains("plant tick 999: safe state with the torque [1.0, 2.0], where the brake gives [0.0, 0.0]"),
        "{all}"
    );
    assert!(all.contains("still in its safe state"), "{all}");
    assert!(all.contains("no gap event for plant"), "{all}");
}

/// The safe state's torque is judged against the brake of the logged wheel speeds: zero
/// within the safe speed, the excess braked beyond it; a tick without its state is held to
/// zero.
#[test]
fn a_safe_tick_must_apply_the_brake_of_its_wheel_speeds() {
    let b = limits().brake;
    let mut t = truths(Some(10), 20)[10];
    assert_eq!(t.brake_mismatch(&b), None, "within the safe speed: zero");
    t.wheels = Some([40.0, -3.0]);
    assert_eq!(t.brake_mismatch(&b), Some([-200.0, 0.0]), "coasting");
    t.applied = [-200.0, 0.0];
    assert_eq!(t.brake_mismatch(&b), None);
    t.wheels = None;
    assert_eq!(
        t.brake_mismatch(&b),
        Some([0.0, 0.0]),
        "no state: zero expected"
    );
    t.applied = [0.0, 0.0];
    assert_eq!(t.brake_mismatch(&b), None);
    let mut running = truths(None, 1)[0];
    running.wheels = Some([100.0, 100.0]);
    assert_eq!(
        running.brake_mismatch(&b),
        None,
        "not safe: the loop's torque"
    );
}

#[test]
fn a_divergence_fails_every_case() {
    let obs = Observed {
        exit_code: Some(1),
        summary: Some(json!({"failure": "diverged at t = 7.0 s", "error": {}, "timing": {}})),
        truths: truths(None, 10),
        ..Observed::default()
    };
    for name in ["clean", "stall-all-20ms", "load-cpu", "nan-plant"] {
        let v = judge(&case(name), &obs, &limits());
        assert!(!v.pass, "{name}");
        assert!(v.outcome.contains("diverged"));
    }
}

#[test]
fn a_kill_must_be_named_fast_and_make_the_plant_safe() {
    let mut obs = Observed {
        exit_code: Some(1),
        summary: Some(json!({"failure": "inner_loop exited (signal 9)",
            "failure_mono_ns": 102 * MS + 500_000, "error": {}, "timing": {}})),
        injections: vec![(100 * MS + 100_000, 100 * MS + 100_000)],
        truths: truths(Some(103), 110),
        ..Observed::default()
    };
    let v = judge(&case("kill-inner_loop"), &obs, &limits());
    assert!(v.pass, "{:?}", v.reasons);
    assert_eq!(v.safe_after_ticks, Some(2));
    assert!((v.detected_ms.unwrap() - 2.4).abs() < 1e-9);
    obs.truths = truths(Some(105), 110);
    obs.summary.as_mut().unwrap()["failure_mono_ns"] = json!(150 * MS);
    let v = judge(&case("kill-inner_loop"), &obs, &limits());
    let all = v.reasons.join("\n");
    assert!(all.contains("plant safe after 4 ticks"), "{all}");
    assert!(all.contains("named after 49.9 ms"), "{all}");
    let v = judge(&case("kill-outer_loop"), &obs, &limits());
    assert!(v
        .reasons
        .iter()
        .any(|r| r.contains("does not name outer_loop")));
}

#[test]
fn nan_must_be_rejected_and_counted() {
    let mut obs = Observed {
        exit_code: Some(0),
        summary: Some(json!({"failure": null, "error": {},
            "timing": {"plant": {"rejected_non_finite": {"inner/torque": 3}},
                       "supervisor_rejected_non_finite": {"inner/torque": 3}}})),
        truths: truths(None, 10),
        ..Observed::default()
    };
    let v = judge(&case("nan-inner_loop"), &obs, &limits());
    assert!(v.pass, "{:?}", v.reasons);
    assert_eq!(v.rejected_non_finite, 6);
    obs.summary = Some(json!({"failure": null, "error": {}, "timing": {}}));
    obs.panicked = true;
    let v = judge(&case("nan-inner_loop"), &obs, &limits());
    assert_eq!(v.reasons.len(), 2, "{:?}", v.reasons);
}

#[test]
fn a_supervisor_kill_needs_dead_children_a_recoverable_log_and_a_clean_next_run() {
    let mut obs = Observed {
        exit_code: None,
        supervisor_kill: Some(SupervisorKillFacts {
            children_gone_ms: Some(31.0),
            recovered_messages: Some(5000),
            recover_error: None,
            next_run_exit: Some(0),
            next_run_cleaned: true,
            leftover_files: 0,
        }),
        ..Observed::default()
    };
    let v = judge(&case("kill-supervisor"), &obs, &limits());
    assert!(v.pass, "{:?}", v.reasons);
    assert_eq!(v.outcome, "killed");
    obs.supervisor_kill = Some(SupervisorKillFacts {
        children_gone_ms: None,
        ..SupervisorKillFacts::default()
    });
    let v = judge(&case("kill-supervisor"), &obs, &limits());
    assert_eq!(v.reasons.len(), 4, "{:?}", v.reasons);
}

/// The host-noise rule: a steady mean within 2 × the reference's + 2 mm, nothing lost, a
/// gap event for each stall long enough to leave one, and for the soak at most 5 MB of
/// growth; each breach is its own reason.
#[test]
fn host_noise_is_judged_by_steady_mean_losses_gaps_and_memory() {
    use crate::faults::plan::{Fault, NoiseStall};
    let noise = Case {
        name: "host-noise".into(),
        fault: Fault::Noise {
            seed: 1,
            stalls: vec![
                NoiseStall {
                    at_s: 1.0,
                    target: "inner_loop",
                    ms: 20,
                },
                NoiseStall {
                    at_s: 1.3,
                    target: "outer_loop",
                    ms: 6,
                },
            ],
        },
        at_s: 1.0,
        every_s: 0.0,
        duration_s: None,
    };
    let summary = |steady: f64, gap: bool| {
        json!({
            "failure": null,
            "error": {"tracking_mean_m": steady, "steady_mean_m": steady},
            "gaps": {"list": if gap { json!([{"process": "inner_loop", "kind": "period",
                "start_mono_ns": 100 * MS, "duration_ms": 21.0}]) } else { json!([]) }},
            "timing": {}
        })
    };
    let obs = |steady: f64, gap: bool, lost: u64| Observed {
        exit_code: Some(0),
        summary: Some(summary(steady, gap)),
        // The second stall (6 ms on a 4 ms loop) is too short for a gap event.
        injections: vec![(100 * MS, 120 * MS), (400 * MS, 406 * MS)],
        truths: truths(None, 1000),
        lost_records: Some(lost),
        ..Observed::default()
    };
    let lim = limits(); // reference 80 mm: the bound is 162 mm
    assert!(judge(&noise, &obs(0.161, true, 0), &lim).pass);
    let v = judge(&noise, &obs(0.163, true, 0), &lim);
    assert!(
        !v.pass && v.reasons[0].contains("steady mean error 163.00 mm"),
        "{:?}",
        v.reasons
    );
    let v = judge(&noise, &obs(0.1, false, 0), &lim);
    assert_eq!(
        v.reasons,
        vec!["1 stalls left no gap event in the log".to_string()]
    );
    let v = judge(&noise, &obs(0.1, true, 3), &lim);
    assert_eq!(
        v.reasons,
        vec!["3 records lost on the way to the log".to_string()]
    );
    let soak = Case {
        name: "soak".into(),
        fault: Fault::Soak,
        at_s: 0.0,
        every_s: 0.0,
        duration_s: Some(600.0),
    };
    let grow = |by: u64| Observed {
        rss: vec![RssGrowth {
            process: "supervisor".into(),
            start_bytes: 30 << 20,
            end_bytes: (30 << 20) + by,
        }],
        ..obs(0.1, true, 0)
    };
    assert!(judge(&soak, &grow(SOAK_RSS_GROWTH_BYTES), &lim).pass);
    let v = judge(&soak, &grow(SOAK_RSS_GROWTH_BYTES + 1), &lim);
    assert!(
        v.reasons[0].starts_with("supervisor grew 5.0 MB"),
        "{:?}",
        v.reasons
    );
    let v = judge(
        &soak,
        &Observed {
            rss: vec![],
            ..grow(0)
        },
        &lim,
    );
    assert_eq!(v.reasons, vec!["no memory samples of the soak".to_string()]);
}
