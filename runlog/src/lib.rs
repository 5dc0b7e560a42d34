//! `runlog`: the record of a run and everything read from it.
//!
//! - [`record`]: the MCAP recorder of a run (every topic, the config, the path, the events),
//!   with [`proto`] (the protobuf schemas) and [`scene`] (the 3D scene of the view);
//! - [`events`]: what the supervisor logs of a run ([`events::SupervisorEvent`]) and the
//!   recorder's interface ([`events::RunRecorder`]);
//! - [`live`]: the Foxglove WebSocket server of the same channels, fed by the recorder;
//! - [`replay`]: the log tools (read, info, export, plot, resim, recover).

pub mod events;
pub mod live;
pub mod proto;
pub mod record;
pub mod replay;
pub mod scene;
