//! The log's own protobuf schemas, beside the bus payloads' (each payload's
//! [`wire::Message`] impl, schemas in `wire/proto/`).
//!
//! The supervisor's events are `wire/proto/wmr/events.proto`, compiled with the payloads' schemas
//! by the `wire` crate (one protobuf package, [`wmr`]). The Foxglove well-known schemas the 3D panel understands
//! (`foxglove.FrameTransform`, `foxglove.PoseInFrame`, `foxglove.SceneUpdate`) are the Foxglove
//! SDK's own types and descriptors (`foxglove::messages`), not copies. [`schema_for`] gives the
//! MCAP schema data of any message a log holds: a FileDescriptorSet holding the file that
//! defines it and all of that file's dependencies, dependencies first.

/// The `wmr` protobuf package: the payloads' mirrors and the supervisor's events.
pub use wire::proto::wmr;

/// The Foxglove well-known message types, from the Foxglove SDK.
pub use foxglove::messages as fg;

/// Serialized FileDescriptorSet of the `wmr` package (payloads and events) and its
/// dependencies.
pub use wire::proto::DESCRIPTORS;

/// Topic of the supervisor's events ([`wmr::SupervisorEvent`]).
pub const EVENTS_TOPIC: &str = "/supervisor/events";
/// Topic of the robot's pose as a transform world → robot ([`fg::FrameTransform`]).
pub const TF_TOPIC: &str = "/tf";
/// Topic of the robot's pose ([`fg::PoseInFrame`] in `world`).
pub const ROBOT_POSE_TOPIC: &str = "/robot/pose";
/// Topic of the reference point D(t) ([`fg::PoseInFrame`] in `world`).
pub const REFERENCE_POSE_TOPIC: &str = "/reference/pose";
/// Fixed frame of the Foxglove topics.
pub const WORLD_FRAME: &str = "world";
/// Frame of the robot (child of [`WORLD_FRAME`]).
pub const ROBOT_FRAME: &str = "robot";

/// The MCAP schema data for `full_name` (e.g. `"wmr.PlantState"`, `"wmr.SupervisorEvent"`,
/// `"foxglove.SceneUpdate"`), or `None` if neither the bus payloads, the events nor the SDK's
/// well-known schemas define it.
pub fn schema_for(full_name: &str) -> Option<Vec<u8>> {
    well_known_schema(full_name).or_else(|| wire::proto::schema_of(full_name))
}

/// The schema name of a Foxglove well-known type (`"foxglove.SceneUpdate"`).
pub fn well_known_name<T: foxglove::Encode>() -> String {
    T::get_schema().map(|s| s.name).unwrap_or_default()
}

/// The SDK's FileDescriptorSet of a Foxglove well-known schema this crate writes.
fn well_known_schema(full_name: &str) -> Option<Vec<u8>> {
    use foxglove::Encode;
    let schema = match full_name {
        "foxglove.FrameTransform" => fg::FrameTransform::get_schema(),
        "foxglove.PoseInFrame" => fg::PoseInFrame::get_schema(),
        "foxglove.SceneUpdate" => fg::SceneUpdate::get_schema(),
        _ => None,
    }?;
    Some(schema.data.into_owned())
}

/// Nanoseconds since the epoch of the log's time base → protobuf Timestamp.
pub fn timestamp(ns: u64) -> prost_types::Timestamp {
    prost_types::Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

/// Nanoseconds since the epoch of the log's time base → the SDK's Timestamp (seconds saturate
/// at u32::MAX, year 2106).
pub fn fg_timestamp(ns: u64) -> fg::Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    fg::Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// World → robot transform at pose (x, y, θ), time `ns`.
pub fn frame_transform(ns: u64, x: f64, y: f64, theta: f64) -> fg::FrameTransform {
    fg::FrameTransform {
        timestamp: Some(fg_timestamp(ns)),
        parent_frame_id: WORLD_FRAME.into(),
        child_frame_id: ROBOT_FRAME.into(),
        translation: Some(fg::Vector3 { x, y, z: 0.0 }),
        rotation: Some(yaw(theta)),
    }
}

/// Pose (x, y, θ) in the world frame at time `ns`.
pub fn pose_in_world(ns: u64, x: f64, y: f64, theta: f64) -> fg::PoseInFrame {
    fg::PoseInFrame {
        timestamp: Some(fg_timestamp(ns)),
        frame_id: WORLD_FRAME.into(),
        pose: Some(planar_pose(x, y, 0.0, theta)),
    }
}

/// The pose at (x, y, z) rotated by θ about z.
pub fn planar_pose(x: f64, y: f64, z: f64, theta: f64) -> fg::Pose {
    fg::Pose {
        position: Some(fg::Vector3 { x, y, z }),
        orientation: Some(yaw(theta)),
    }
}

/// Rotation by θ about z (θ = 0 gives the identity, w = 1).
pub fn yaw(theta: f64) -> fg::Quaternion {
    let (s, c) = (theta / 2.0).sin_cos();
    fg::Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message as _;
    use prost_types::FileDescriptorSet;

    #[test]
    fn every_schema_is_complete() {
        for name in [
            "wmr.PlantState",
            "wmr.SupervisorEvent",
            "foxglove.FrameTransform",
            "foxglove.PoseInFrame",
            "foxglove.SceneUpdate",
        ] {
            let fds = FileDescriptorSet::decode(&schema_for(name).unwrap()[..]).unwrap();
            assert!(!fds.file.is_empty(), "{name}");
        }
        assert!(schema_for("wmr.Nope").is_none());
    }
}
