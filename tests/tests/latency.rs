//! `supervisor latency` as a user runs it: every field of its JSON is there (cyclictest's part
//! may be absent with a reason, as on a machine without rt-tests), its files are written, and
//! the cyclictest parser reads a recorded histogram. No test asserts a time: the figures are
//! the machine's, judged by the person who runs it.

use stack_tests::stack_support::{json, one_stack_at_a_time, scratch, supervisor};
use supervisor::latency::cyclictest;

/// The keys every latency series has (`cyclictest` or one loop of the stack).
const SERIES_KEYS: &[&str] = &[
    "name",
    "measures",
    "samples",
    "wake",
    "jitter_us",
    "period_us",
    "compute_us",
    "deadline_misses",
    "budget_us",
    "p99_ratio_to_cyclictest",
];
const WAKE_KEYS: &[&str] = &["min_us", "p50_us", "p99_us", "p999_us", "max_us"];

fn has_all(v: &serde_json::Value, keys: &[&str], what: &str) {
    for k in keys {
        assert!(v.get(*k).is_some(), "{what} has no `{k}`: {v}");
    }
}

fn check_wake(w: &serde_json::Value, what: &str) {
    has_all(w, WAKE_KEYS, what);
    let q: Vec<f64> = WAKE_KEYS
        .iter()
        .map(|k| w[*k].as_f64().unwrap_or_else(|| panic!("{what}.{k}: {w}")))
        .collect();
    assert!(
        q.windows(2).all(|p| p[0] <= p[1]),
        "{what}: min ≤ p50 ≤ p99 ≤ p99.9 ≤ max: {w}"
    );
}

fn run_latency(name: &str, path_env: Option<&str>) -> serde_json::Value {
    let dir = scratch(name);
    let mut cmd = supervisor();
    cmd.args([
        "latency",
        "--duration",
        "1",
        "--load",
        "none",
        "--json",
        "--out",
    ])
    .arg(&dir);
    if let Some(p) = path_env {
        cmd.env("PATH", p);
    }
    let o = cmd.output().expect("spawn supervisor latency");
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j = json(&o);
    assert!(dir.join("latency-none.png").exists(), "no histogram PNG");
    assert!(dir.join("latency-none.csv").exists(), "no histogram CSV");
    j
}

fn check_stack_part(j: &serde_json::Value) {
    has_all(
        j,
        &[
            "duration_s",
            "plant_hz",
            "interval_us",
            "priority",
            "machine",
            "loads",
        ],
        "latency JSON",
    );
    let loads = j["loads"].as_array().expect("loads");
    assert_eq!(loads.len(), 1, "{j}");
    let l = &loads[0];
    has_all(
        l,
        &[
            "load",
            "load_tool",
            "cyclictest",
            "cyclictest_absent",
            "stack",
            "end_to_end",
            "stack_failure",
            "ipc_one_way",
            "ipc_one_way_absent",
            "inner_p99_over_ipc_one_way_p99",
            "plant_lag_max_ms",
            "png",
            "csv",
        ],
        "load",
    );
    assert_eq!(l["load"], "none");
    assert!(l["stack_failure"].is_null(), "{l}");
    let stack = l["stack"].as_array().expect("stack");
    let names: Vec<&str> = stack
        .iter()
        .map(|s| s["name"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(names, ["plant", "inner_loop", "outer_loop"]);
    for s in stack {
        let n = s["name"].as_str().unwrap_or("?");
        has_all(s, SERIES_KEYS, n);
        check_wake(&s["wake"], n);
        assert!(s["samples"].as_u64().unwrap_or(0) > 100, "{n}: {s}");
        assert_eq!(s["compute_us"].as_array().map(Vec::len), Some(3), "{n}");
        assert_eq!(s["period_us"].as_array().map(Vec::len), Some(3), "{n}");
        assert!(s["deadline_misses"].is_u64(), "{n}");
    }
    check_wake(&l["end_to_end"], "end_to_end");
    assert!(l["ipc_one_way_absent"].is_null(), "{l}");
    check_wake(&l["ipc_one_way"], "ipc_one_way");
    let r = l["inner_p99_over_ipc_one_way_p99"].as_f64().unwrap_or(0.0);
    let want = stack[1]["wake"]["p99_us"].as_f64().unwrap_or(f64::NAN)
        / l["ipc_one_way"]["p99_us"].as_f64().unwrap_or(f64::NAN);
    assert!(
        (r - want).abs() < 1e-9 * want.abs().max(1.0),
        "{r} vs {want}"
    );
}

#[test]
fn latency_json_has_every_field() {
    let _one = one_stack_at_a_time();
    let j = run_latency("latency-json", None);
    check_stack_part(&j);
    let l = &j["loads"][0];
    // Never a silent pass: without cyclictest this test fails and says what to install (`.ci/run`
    // installs it); the absent case has its own test below, with an empty PATH.
    assert!(
        !l["cyclictest"].is_null(),
        "cyclictest is missing: install rt-tests (apt-get install rt-tests); {}",
        l["cyclictest_absent"]
    );
    has_all(&l["cyclictest"], SERIES_KEYS, "cyclictest");
    check_wake(&l["cyclictest"]["wake"], "cyclictest");
    for s in l["stack"].as_array().expect("stack") {
        assert!(s["p99_ratio_to_cyclictest"].is_number(), "{s}");
    }
}

#[test]
fn latency_without_cyclictest_still_measures_the_stack() {
    let _one = one_stack_at_a_time();
    // An empty PATH: no cyclictest, no stress-ng (the stack's binaries are found beside the
    // supervisor's own).
    let empty = scratch("latency-empty-path");
    let j = run_latency(
        "latency-no-cyclictest",
        Some(empty.to_str().expect("utf-8 path")),
    );
    check_stack_part(&j);
    let l = &j["loads"][0];
    assert!(l["cyclictest"].is_null(), "{l}");
    let why = l["cyclictest_absent"].as_str().unwrap_or("");
    assert!(
        why.contains("rt-tests"),
        "the reason says how to install it: {why}"
    );
    for s in l["stack"].as_array().expect("stack") {
        assert!(s["p99_ratio_to_cyclictest"].is_null(), "{s}");
    }
}

#[test]
fn cyclictest_parser_reads_a_recorded_histogram() {
    let text = include_str!("../fixtures/cyclictest_histogram.txt");
    let h = cyclictest::parse(text).expect("parse the fixture");
    assert_eq!(h.total, 3000);
    assert_eq!(
        (h.min_us, h.avg_us, h.max_us, h.overflows),
        (6, 55, 6166, 0)
    );
    let counted: u64 = h.buckets.iter().map(|b| b.1).sum();
    assert_eq!(counted, h.total, "every sample is in a bucket");
    assert_eq!(h.buckets.first(), Some(&(6, 5)));
    let (p50, p99) = (h.quantile_us(0.5), h.quantile_us(0.99));
    assert!((6..=6166).contains(&p50) && p50 <= p99, "{p50} {p99}");
    assert_eq!(h.quantile_us(1.0), 6166);
}
