//! A run's memory does not grow with its duration.
//!
//! Before: the supervisor preallocated per tick for the whole run (`--duration 90000` held
//! 3.4 GB after 8 s, more as it ran, and a Ctrl-C under an address-space limit aborted it with
//! a log `replay info` could not read); the MCAP writer kept ~700 bytes of chunk and message
//! indexes per 100 ms chunk (630 MB over 25 hours).

use runlog::record::{McapLog, FLUSH_PERIOD};
use stack_tests::record_support::sim_time_options;
use stack_tests::stack_support::{self, Background};
use std::time::Duration;
use wire::BusMessage;

/// Resident set of a process, bytes.
fn rss_bytes(pid: u32) -> u64 {
    supervisor::faults::rss_bytes(pid as i32).expect("VmRSS of a live process")
}

const MB: u64 = 1 << 20;

/// A 25-hour `supervisor run` starts at once, holds far less than 100 MB, does not grow over
/// 10 s beyond what its log's chunk indexes take, and a Ctrl-C leaves a complete, readable log.
#[test]
fn a_25_hour_run_holds_bounded_memory_and_ctrl_c_leaves_a_readable_log() {
    let _one = stack_support::one_stack_at_a_time();
    let dir = stack_support::scratch("memory-25h");
    let log = dir.join("long.mcap");
    let mut bg = Background::start(&["--duration", "90000", "--out", log.to_str().unwrap()]);
    bg.wait_ready();
    std::thread::sleep(Duration::from_secs(2));
    let pid = bg.child.id();
    let before = rss_bytes(pid);
    std::thread::sleep(Duration::from_secs(10));
    let after = rss_bytes(pid);
    bg.signal_self("-INT");
    let (o, stderr) = bg.finish();
    eprintln!(
        "supervisor RSS {:.1} MB, then {:.1} MB 10 s later",
        before as f64 / MB as f64,
        after as f64 / MB as f64
    );
    assert!(after < 100 * MB, "supervisor holds {after} bytes");
    // 10 s are 20 chunks of ≈ 130 bytes of index: anything near a megabyte is per-tick growth.
    assert!(
        after.saturating_sub(before) < MB,
        "grew {} bytes in 10 s",
        after - before
    );
    assert_eq!(o.status.code(), Some(1), "interrupted: {stderr}");
    assert!(stderr.contains("interrupted by a signal"), "{stderr}");
    let info = runlog::replay::info::info(&log).expect("replay info of the interrupted run");
    assert!(info.complete, "the log is closed cleanly on Ctrl-C");
    assert!(info.messages > 10_000, "{} messages", info.messages);
}

/// The writer keeps one chunk index per chunk until its summary: over the 25 hours of chunks
/// a run closes (one every `FLUSH_PERIOD`), that stays well inside a 100 MB budget.
#[test]
fn the_chunk_indexes_of_25_hours_fit_the_memory_budget() {
    let dir = stack_support::scratch("memory-chunks");
    let path = dir.join("chunks.mcap");
    let opts = sim_time_options();
    let mut log = McapLog::create(&path, &msgs::config::Config::default(), &opts).unwrap();
    let chunks = (25.0 * 3600.0 / FLUSH_PERIOD.as_secs_f64()) as u64;
    let mut state = wire::messages::PlantState::default();
    let mut write = |log: &mut McapLog, k: u64| {
        state.header.seq = k;
        state.header.state_seq = k;
        log.bus(k * 1000, &BusMessage::PlantState(state)).unwrap();
        log.flush_chunk().unwrap();
    };
    for k in 0..1000 {
        write(&mut log, k);
    }
    let before = rss_bytes(std::process::id());
    for k in 1000..chunks {
        write(&mut log, k);
    }
    let after = rss_bytes(std::process::id());
    let grown = after.saturating_sub(before);
    eprintln!(
        "{chunks} chunks: {:.1} MB more, {:.0} bytes per chunk",
        grown as f64 / MB as f64,
        grown as f64 / chunks as f64
    );
    log.finish(0, 0).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(grown < 60 * MB, "{grown} bytes for {chunks} chunks");
}
