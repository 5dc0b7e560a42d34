//! Protobuf encoding of the bus for MCAP logs.
//!
//! `proto/wmr/*.proto` mirror `msgs::messages` field by field (two-element arrays split into
//! `_r`/`_l` or `_x`/`_y`); build.rs compiles them with protox (no system `protoc`) and
//! prost-build. The Foxglove well-known schemas the 3D panel understands (`foxglove.FrameTransform`,
//! `foxglove.PoseInFrame`, `foxglove.SceneUpdate`) are the Foxglove SDK's own types and
//! descriptors (`foxglove::messages`), not copies. [`schema_for`] gives the MCAP schema data of one
//! message: a FileDescriptorSet holding the file that defines it and all of that file's
//! dependencies, dependencies first.
//!
//! The conversions [`encode_bus`] / [`decode_bus`] are exact: doubles travel as binary64, so
//! `decode_bus(encode_bus(m)) == m` bit for bit.

use msgs::messages as m;
use msgs::topics;
use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};
use sim::bus::BusMessage;
use std::collections::{HashMap, HashSet};

/// Generated from `proto/wmr/*.proto`.
#[allow(missing_docs, clippy::all)]
pub mod wmr {
    include!(concat!(env!("OUT_DIR"), "/wmr.rs"));
}

/// The Foxglove well-known message types, from the Foxglove SDK.
pub use foxglove::messages as fg;

/// Serialized FileDescriptorSet of every compiled `wmr` file and its dependencies.
pub const DESCRIPTORS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/descriptors.bin"));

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

/// The MCAP schema data for `full_name` (e.g. `"wmr.PlantState"`, `"foxglove.SceneUpdate"`), or
/// `None` if neither a compiled file nor the SDK's well-known schemas define it.
pub fn schema_for(full_name: &str) -> Option<Vec<u8>> {
    if let Some(data) = well_known_schema(full_name) {
        return Some(data);
    }
    let all = FileDescriptorSet::decode(DESCRIPTORS).ok()?;
    let by_name: HashMap<&str, &FileDescriptorProto> =
        all.file.iter().map(|f| (f.name(), f)).collect();
    let root = all.file.iter().find(|f| {
        f.message_type
            .iter()
            .any(|msg| format!("{}.{}", f.package(), msg.name()) == full_name)
    })?;
    fn visit<'a>(
        f: &'a FileDescriptorProto,
        by_name: &HashMap<&str, &'a FileDescriptorProto>,
        seen: &mut HashSet<String>,
        out: &mut Vec<FileDescriptorProto>,
    ) -> Option<()> {
        if !seen.insert(f.name().to_string()) {
            return Some(());
        }
        for dep in &f.dependency {
            visit(by_name.get(dep.as_str())?, by_name, seen, out)?;
        }
        out.push(f.clone());
        Some(())
    }
    let mut out = Vec::new();
    visit(root, &by_name, &mut HashSet::new(), &mut out)?;
    Some(FileDescriptorSet { file: out }.encode_to_vec())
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

/// The protobuf full name of the schema of a bus topic.
pub fn schema_name_of_topic(topic: &str) -> Option<&'static str> {
    Some(match topic {
        topics::PLANT_STATE => "wmr.PlantState",
        topics::PLANT_TRUTH => "wmr.PlantTruth",
        topics::INNER_TORQUE => "wmr.WheelTorque",
        topics::INNER_STATUS => "wmr.InnerStatus",
        topics::OUTER_VELOCITY_REF => "wmr.VelocityRef",
        topics::OUTER_STATUS => "wmr.OuterStatus",
        topics::SUPERVISOR_CONTROL => "wmr.Control",
        _ => return None,
    })
}

/// Nanoseconds since the epoch of the log's time base → protobuf Timestamp.
pub fn timestamp(ns: u64) -> prost_types::Timestamp {
    prost_types::Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

fn hdr(h: &m::Header) -> Option<wmr::Header> {
    Some(wmr::Header {
        seq: h.seq,
        state_seq: h.state_seq,
        sim_time_s: Some(h.sim_time_s),
        publish_mono_ns: h.publish_mono_ns,
    })
}

fn unhdr(h: Option<wmr::Header>) -> m::Header {
    let h = h.unwrap_or_default();
    m::Header {
        seq: h.seq,
        state_seq: h.state_seq,
        sim_time_s: d(h.sim_time_s),
        publish_mono_ns: h.publish_mono_ns,
    }
}

/// An absent double decodes as 0.0.
fn d(v: Option<f64>) -> f64 {
    v.unwrap_or(0.0)
}

/// Encodes a bus message as its protobuf mirror.
pub fn encode_bus(msg: &BusMessage, buf: &mut Vec<u8>) {
    buf.clear();
    // Encoding into a Vec cannot run out of capacity, so `encode` cannot fail.
    let _ = match msg {
        BusMessage::PlantState(s) => wmr::PlantState {
            header: hdr(&s.header),
            x: Some(s.x),
            y: Some(s.y),
            theta: Some(s.theta),
            wheel_speed_r: Some(s.wheel_speed[0]),
            wheel_speed_l: Some(s.wheel_speed[1]),
        }
        .encode(buf),
        BusMessage::PlantTruth(s) => wmr::PlantTruth {
            header: hdr(&s.header),
            slip_long_r: Some(s.slip_long[0]),
            slip_long_l: Some(s.slip_long[1]),
            slip_lat: Some(s.slip_lat),
            disturbance_r: Some(s.disturbance[0]),
            disturbance_l: Some(s.disturbance[1]),
            applied_torque_r: Some(s.applied_torque[0]),
            applied_torque_l: Some(s.applied_torque[1]),
            torque_age_ticks: s.torque_age_ticks,
            safe_state: s.safe_state.into(),
        }
        .encode(buf),
        BusMessage::WheelTorque(s) => wmr::WheelTorque {
            header: hdr(&s.header),
            torque_r: Some(s.torque[0]),
            torque_l: Some(s.torque[1]),
        }
        .encode(buf),
        BusMessage::InnerStatus(s) => wmr::InnerStatus {
            header: hdr(&s.header),
            v_ref_r: Some(s.v_ref[0]),
            v_ref_l: Some(s.v_ref[1]),
            v_ref_state_seq: s.v_ref_state_seq,
            e_v_r: Some(s.e_v[0]),
            e_v_l: Some(s.e_v[1]),
            d_hat_r: Some(s.d_hat[0]),
            d_hat_l: Some(s.d_hat[1]),
            compute_ns: s.compute_ns,
            ref_stale: s.ref_stale.into(),
            restarted: s.restarted.into(),
        }
        .encode(buf),
        BusMessage::VelocityRef(s) => wmr::VelocityRef {
            header: hdr(&s.header),
            v_ref_r: Some(s.v_ref[0]),
            v_ref_l: Some(s.v_ref[1]),
        }
        .encode(buf),
        BusMessage::OuterStatus(s) => wmr::OuterStatus {
            header: hdr(&s.header),
            desired_x: Some(s.desired[0]),
            desired_y: Some(s.desired[1]),
            target_x: Some(s.target[0]),
            target_y: Some(s.target[1]),
            e_p_x: Some(s.e_p[0]),
            e_p_y: Some(s.e_p[1]),
            d_hat_x: Some(s.d_hat[0]),
            d_hat_y: Some(s.d_hat[1]),
            compute_ns: s.compute_ns,
            restarted: s.restarted.into(),
        }
        .encode(buf),
        BusMessage::Control(s) => wmr::Control {
            header: hdr(&s.header),
            kind: s.kind,
            start_mono_ns: s.start_mono_ns,
        }
        .encode(buf),
    };
}

/// Why a recorded message could not be turned back into a bus message.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// The schema is not one of the bus's.
    #[error("schema `{0}` is not a bus message")]
    NotBus(String),
    /// The bytes are not a valid protobuf message of the schema.
    #[error("invalid `{schema}` payload: {source}")]
    Invalid {
        /// Schema name.
        schema: String,
        /// What prost said.
        source: prost::DecodeError,
    },
}

fn narrow_u8(v: u32) -> u8 {
    u8::try_from(v).unwrap_or(u8::MAX)
}

/// Decodes a recorded bus message from its schema name and protobuf bytes.
pub fn decode_bus(schema: &str, data: &[u8]) -> Result<BusMessage, DecodeError> {
    let inv = |source| DecodeError::Invalid {
        schema: schema.to_string(),
        source,
    };
    Ok(match schema {
        "wmr.PlantState" => {
            let s = wmr::PlantState::decode(data).map_err(inv)?;
            BusMessage::PlantState(m::PlantState {
                header: unhdr(s.header),
                x: d(s.x),
                y: d(s.y),
                theta: d(s.theta),
                wheel_speed: [d(s.wheel_speed_r), d(s.wheel_speed_l)],
            })
        }
        "wmr.PlantTruth" => {
            let s = wmr::PlantTruth::decode(data).map_err(inv)?;
            BusMessage::PlantTruth(m::PlantTruth {
                header: unhdr(s.header),
                slip_long: [d(s.slip_long_r), d(s.slip_long_l)],
                slip_lat: d(s.slip_lat),
                disturbance: [d(s.disturbance_r), d(s.disturbance_l)],
                applied_torque: [d(s.applied_torque_r), d(s.applied_torque_l)],
                torque_age_ticks: s.torque_age_ticks,
                safe_state: narrow_u8(s.safe_state),
                _pad: [0; 7],
            })
        }
        "wmr.WheelTorque" => {
            let s = wmr::WheelTorque::decode(data).map_err(inv)?;
            BusMessage::WheelTorque(m::WheelTorque {
                header: unhdr(s.header),
                torque: [d(s.torque_r), d(s.torque_l)],
            })
        }
        "wmr.InnerStatus" => {
            let s = wmr::InnerStatus::decode(data).map_err(inv)?;
            BusMessage::InnerStatus(m::InnerStatus {
                header: unhdr(s.header),
                v_ref: [d(s.v_ref_r), d(s.v_ref_l)],
                v_ref_state_seq: s.v_ref_state_seq,
                e_v: [d(s.e_v_r), d(s.e_v_l)],
                d_hat: [d(s.d_hat_r), d(s.d_hat_l)],
                compute_ns: s.compute_ns,
                ref_stale: narrow_u8(s.ref_stale),
                restarted: narrow_u8(s.restarted),
                _pad: [0; 6],
            })
        }
        "wmr.VelocityRef" => {
            let s = wmr::VelocityRef::decode(data).map_err(inv)?;
            BusMessage::VelocityRef(m::VelocityRef {
                header: unhdr(s.header),
                v_ref: [d(s.v_ref_r), d(s.v_ref_l)],
            })
        }
        "wmr.OuterStatus" => {
            let s = wmr::OuterStatus::decode(data).map_err(inv)?;
            BusMessage::OuterStatus(m::OuterStatus {
                header: unhdr(s.header),
                desired: [d(s.desired_x), d(s.desired_y)],
                target: [d(s.target_x), d(s.target_y)],
                e_p: [d(s.e_p_x), d(s.e_p_y)],
                d_hat: [d(s.d_hat_x), d(s.d_hat_y)],
                compute_ns: s.compute_ns,
                restarted: narrow_u8(s.restarted),
                _pad: [0; 7],
            })
        }
        "wmr.Control" => {
            let s = wmr::Control::decode(data).map_err(inv)?;
            BusMessage::Control(m::Control {
                header: unhdr(s.header),
                kind: s.kind,
                _pad: 0,
                start_mono_ns: s.start_mono_ns,
            })
        }
        other => return Err(DecodeError::NotBus(other.to_string())),
    })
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

    #[test]
    fn bus_round_trip_is_exact() {
        let msg = BusMessage::InnerStatus(m::InnerStatus {
            header: m::Header {
                seq: 7,
                state_seq: 70,
                sim_time_s: 0.1 + 0.2,
                publish_mono_ns: 5,
            },
            v_ref: [1.0 / 3.0, -0.0],
            v_ref_state_seq: 60,
            e_v: [f64::MIN_POSITIVE, 2.5],
            d_hat: [1e-300, -7.0],
            compute_ns: 9,
            ref_stale: 1,
            restarted: 1,
            _pad: [0; 6],
        });
        let mut buf = Vec::new();
        encode_bus(&msg, &mut buf);
        let back = decode_bus("wmr.InnerStatus", &buf).unwrap();
        assert_eq!(format!("{msg:?}"), format!("{back:?}"));
        assert!(decode_bus("wmr.InnerStatus", &[0xff, 0xff]).is_err());
    }
}
