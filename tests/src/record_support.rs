//! Helpers of the tests that write a log with the recorder's own [`runlog::record::McapLog`]
//! (`tests/tests/memory.rs`, `tests/tests/topic.rs`).

use runlog::record::{RecordOptions, TimeBase, QUEUE_CAPACITY};

/// The options of a test's recording: stamped on the sim time base, lossless, `source` "test",
/// no further metadata, the recorder's default queue, no live view.
pub fn sim_time_options() -> RecordOptions {
    RecordOptions {
        time_base: TimeBase::Sim,
        lossless: true,
        source: "test".into(),
        extra: Default::default(),
        queue_capacity: QUEUE_CAPACITY,
        live: None,
    }
}
