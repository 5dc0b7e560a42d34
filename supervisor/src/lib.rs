//! `supervisor` library: what the user-facing binary does with processes: the multi-process
//! stack ([`stack`]: launch, watch, stop), the fault campaign ([`faults`]), the latency suite
//! ([`latency`]) with its load generators ([`load`]), the `supervisor run` children both start
//! ([`campaign`]), and `replay play` ([`play`], paced by [`playhead`]). The simulation is in
//! `sim`, the log in `runlog`, the report in `report`.

pub mod campaign;
pub mod faults;
pub mod latency;
pub mod load;
pub mod play;
pub mod playhead;
pub mod stack;
