//! Helpers of the tests that judge a recorded run by its bus messages (`tests/tests/faults.rs`,
//! `tests/tests/kills.rs`): the records of one topic, picked out of a log's messages.

use std::collections::HashMap;
use wire::messages::PlantTruth;
use wire::BusMessage;

/// The wheel speeds of every *plant/state* among `msgs`, by tick (`header.state_seq`).
pub fn wheel_speeds<'a>(msgs: impl IntoIterator<Item = &'a BusMessage>) -> HashMap<u64, [f64; 2]> {
    msgs.into_iter()
        .filter_map(|m| match m {
            BusMessage::PlantState(s) => Some((s.header.state_seq, s.wheel_speed)),
            _ => None,
        })
        .collect()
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
