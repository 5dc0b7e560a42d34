//! What a case left to read: its *plant/truth* and the losses in its log, its summary.

use super::judge::TruthFact;
use runlog::replay;
use std::path::Path;
use wire::topics;
use wire::BusMessage;

/// *plant/truth* of a log, in tick order, each with the wheel speeds of its *plant/state* (an
/// unreadable log gives what could be read).
pub(super) fn truths_of(log: &Path) -> Vec<TruthFact> {
    let Ok(l) = replay::load(log, "faults", |t| {
        t == topics::PLANT_TRUTH.name || t == topics::PLANT_STATE.name
    }) else {
        return Vec::new();
    };
    let wheels: std::collections::HashMap<u64, [f64; 2]> = l
        .bus
        .iter()
        .filter_map(|(_, m)| match m {
            BusMessage::PlantState(s) => Some((s.header.state_seq, s.wheel_speed)),
            _ => None,
        })
        .collect();
    let mut v: Vec<TruthFact> = l
        .bus
        .iter()
        .filter_map(|(_, m)| match m {
            BusMessage::PlantTruth(t) => Some(TruthFact {
                tick: t.header.state_seq,
                publish_mono_ns: t.header.publish_mono_ns,
                safe: t.safe_state != 0,
                age_ticks: t.torque_age_ticks,
                applied: t.applied_torque,
                wheels: wheels.get(&t.header.state_seq).copied(),
            }),
            _ => None,
        })
        .collect();
    v.sort_by_key(|t| t.tick);
    v
}

/// Records lost anywhere on the way to `log` (the sum of its `drops`); None: unreadable.
pub(super) fn lost_records(log: &Path) -> Option<u64> {
    replay::info::info(log).ok().map(|i| {
        i.metadata
            .get(runlog::record::META_DROPS)
            .map(|d| d.values().filter_map(|v| v.parse::<u64>().ok()).sum())
            .unwrap_or(0)
    })
}

/// The `--json` summary of a run: the last line of its stdout that parses.
pub(super) fn summary_of(stdout: &str) -> Option<serde_json::Value> {
    stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
}
