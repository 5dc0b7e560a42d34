//! Helpers of the tests that judge a recorded run by its bus messages (`tests/tests/faults.rs`,
//! `tests/tests/kills.rs`): the records of one topic, picked out of a log's messages.

use std::collections::HashMap;
use wire::messages::PlantTruth;
use wire::BusMessage;

/// What `pick` takes of each message among `msgs` that it picks, by the tick it names (for one
/// record a tick, `header.state_seq`).
pub fn by_tick<'a, T>(
    msgs: impl IntoIterator<Item = &'a BusMessage>,
    pick: impl Fn(&'a BusMessage) -> Option<(u64, T)>,
) -> HashMap<u64, T> {
    msgs.into_iter().filter_map(pick).collect()
}

/// The wheel speeds of every *plant/state* among `msgs`, by tick (`header.state_seq`).
pub fn wheel_speeds<'a>(msgs: impl IntoIterator<Item = &'a BusMessage>) -> HashMap<u64, [f64; 2]> {
    by_tick(msgs, |m| match m {
        BusMessage::PlantState(s) => Some((s.header.state_seq, s.wheel_speed)),
        _ => None,
    })
}

/// Every *plant/truth* among `msgs`, in their order.
pub fn plant_truths<'a>(msgs: impl IntoIterator<Item = &'a BusMessage>) -> Vec<PlantTruth> {
    msgs.into_iter()
        .filter_map(|m| match m {
            BusMessage::PlantTruth(t) => Some(*t),
            _ => None,
        })
        .collect()
}
