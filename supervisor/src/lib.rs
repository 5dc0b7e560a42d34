//! `supervisor` library: everything the user-facing binary does that is worth testing on its
//! own: configuration loading, the in-process simulator, metrics, traces, the reproduction
//! report and its figures, the path suite.

pub mod bus;
pub mod config_file;
pub mod faults;
pub mod feasibility;
pub mod gaps;
pub mod latency;
pub mod live;
pub mod load;
pub mod metrics;
pub mod plots;
pub mod proto;
pub mod record;
pub mod replay;
pub mod report;
pub mod scene;
pub mod sim;
pub mod stack;
pub mod suite;
pub mod summary;
pub mod trace;

pub use config_file::ConfigSource;
