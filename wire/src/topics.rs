//! The registry: every topic of the stack, declared once. The same names name the iceoryx2
//! services and the MCAP channels, so a log reads like the bus.
//!
//! The recorded topics are the entries of `bus!` (`bus.rs`): each gives its constant, its
//! [`BusMessage`] variant and its place in [`RECORDED`], [`ALL`] and [`for_each_topic`]; a
//! payload type is the payload of one recorded topic only. Registry order is the order of the
//! log's channels. The topics below the registry travel on the bus but are not recorded.

use crate::messages::{
    Control, InnerStatus, OuterStatus, PlantState, PlantTruth, Ready, VelocityRef, WheelTorque,
};
use crate::{EventTopic, Origin, Qos, Topic};

// The registry's entries; `bus!` makes the rest (`bus.rs`).

crate::bus::bus! {
    /// Plant sensors: [`PlantState`], once per plant tick.
    PLANT_STATE: PlantState = Topic::new("plant/state", Origin::Plant);
    /// Plant ground truth: [`PlantTruth`], once per plant tick.
    PLANT_TRUTH: PlantTruth = Topic::new("plant/truth", Origin::Plant);
    /// Velocity-loop command: [`WheelTorque`], once per inner step.
    INNER_TORQUE: WheelTorque = Topic::new("inner/torque", Origin::VelocityLoop);
    /// Velocity-loop internals: [`InnerStatus`], once per inner step.
    INNER_STATUS: InnerStatus = Topic::new("inner/status", Origin::VelocityLoop);
    /// Position-loop command: [`VelocityRef`], once per outer step.
    OUTER_VELOCITY_REF: VelocityRef = Topic::new("outer/velocity_ref", Origin::PositionLoop);
    /// Position-loop internals: [`OuterStatus`], once per outer step.
    OUTER_STATUS: OuterStatus = Topic::new("outer/status", Origin::PositionLoop);
    /// Supervisor start/stop/safe: [`Control`]. Two publishers: the supervisor's main thread
    /// and its watchdog thread (SAFE).
    SUPERVISOR_CONTROL: Control =
        Topic::new("supervisor/control", Origin::Supervisor).publishers(2);
}

/// Readiness of each loop process: [`Ready`] (start-up only; not recorded). One publisher per
/// loop, and a spare.
pub const PROCESS_READY: &Topic<Ready> =
    &Topic::new("process/ready", Origin::EachLoop).publishers(4);

/// Lockstep flow control: [`Control`] of kind `PROGRESS` from the supervisor to the plant (not
/// recorded).
pub const SUPERVISOR_PROGRESS: &Topic<Control> =
    &Topic::new("supervisor/progress", Origin::Supervisor);

/// Event only (no payload): in lockstep the plant notifies it after publishing the state of an
/// outer tick, so the position loop wakes on its ticks only (the states themselves travel on
/// [`PLANT_STATE`]).
pub const PLANT_STATE_OUTER_TICK: &EventTopic = &EventTopic {
    name: "plant/state/outer_tick",
    qos: Qos::STACK,
};

/// The recorded topic named `name`.
pub fn find(name: &str) -> Option<&'static dyn crate::AnyTopic> {
    RECORDED.iter().copied().find(|t| t.name() == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages as m;
    use crate::Message;
    use prost::Message as _;
    use prost_types::FileDescriptorSet;
    use std::collections::BTreeSet;

    /// Names and schemas are unique, [`ALL`] and [`for_each_topic`] follow [`RECORDED`], and
    /// each payload's [`BusPayload::TOPIC`] is the entry it was declared in.
    #[test]
    fn the_registry_is_consistent() {
        let names: BTreeSet<_> = RECORDED.iter().map(|t| t.name()).collect();
        let schemas: BTreeSet<_> = RECORDED.iter().map(|t| t.schema_name()).collect();
        assert_eq!(names.len(), RECORDED.len());
        assert_eq!(schemas.len(), RECORDED.len());
        assert_eq!(
            ALL.to_vec(),
            RECORDED.iter().map(|t| t.name()).collect::<Vec<_>>()
        );
        struct Names(Vec<&'static str>);
        impl ForEachTopic for Names {
            fn topic<T: BusPayload>(&mut self, topic: &'static Topic<T>) {
                assert_eq!(topic.name, T::TOPIC.name);
                assert_eq!(T::default().into_bus().topic(), topic.name);
                self.0.push(topic.name);
            }
        }
        let mut seen = Names(Vec::new());
        for_each_topic(&mut seen);
        assert_eq!(seen.0, ALL.to_vec());
        assert!(find("plant/state").is_some());
        assert!(find(PROCESS_READY.name).is_none(), "not recorded");
        assert_eq!(PlantState::SCHEMA, "wmr.PlantState");
    }

    /// The topic names and their order are part of the log format (channel ids follow it).
    #[test]
    fn names_and_order_are_fixed() {
        assert_eq!(
            ALL,
            [
                "plant/state",
                "plant/truth",
                "inner/torque",
                "inner/status",
                "outer/velocity_ref",
                "outer/status",
                "supervisor/control",
            ]
        );
        assert_eq!(SUPERVISOR_CONTROL.qos.max_publishers, 2);
        assert_eq!(PROCESS_READY.qos.max_publishers, 4);
        assert_eq!(PLANT_STATE.qos.max_publishers, 1);
    }

    /// Every recorded payload's schema is its own message of `wmr/messages.proto`, alone.
    #[test]
    fn every_payload_has_its_schema() {
        for t in RECORDED {
            let data = t.schema_data();
            let fds = FileDescriptorSet::decode(&data[..]).unwrap();
            assert_eq!(fds.file.len(), 1, "{}", t.schema_name());
            let f = &fds.file[0];
            assert_eq!(f.name(), "wmr/messages.proto");
            assert!(f
                .message_type
                .iter()
                .any(|msg| format!("wmr.{}", msg.name()) == t.schema_name()));
        }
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
        let mut buf = vec![1, 2, 3];
        encode_bus(&msg, &mut buf);
        let back = decode_bus("wmr.InnerStatus", &buf).unwrap();
        assert_eq!(format!("{msg:?}"), format!("{back:?}"));
        assert!(decode_bus("wmr.InnerStatus", &[0xff, 0xff]).is_err());
        assert!(matches!(
            decode_bus("wmr.Nope", &buf),
            Err(crate::DecodeError::NotBus(_))
        ));
    }

    /// Every payload of the registry round-trips bit for bit through the bus encoding, and the
    /// generic path ([`BusMessage::with_payload`]) sees the same topic and header.
    #[test]
    fn every_payload_round_trips() {
        struct Check;
        impl ForEachTopic for Check {
            fn topic<T: BusPayload>(&mut self, topic: &'static Topic<T>) {
                let mut x = T::default();
                for (i, (_, set)) in T::FLOAT_FIELDS.iter().enumerate() {
                    set(
                        &mut x,
                        if i % 2 == 0 {
                            -0.0
                        } else {
                            1.0 / (i as f64 + 3.0)
                        },
                    );
                }
                let b = x.into_bus();
                let mut buf = Vec::new();
                encode_bus(&b, &mut buf);
                let back = decode_bus(T::SCHEMA, &buf).unwrap();
                assert_eq!(format!("{b:?}"), format!("{back:?}"), "{}", T::SCHEMA);
                assert_eq!(b.topic(), topic.name);
                assert_eq!(b.header(), *x.header());
                assert!(b.is_finite());
                struct Name;
                impl WithPayload for Name {
                    type Out = &'static str;
                    fn apply<P: BusPayload>(self, _: &P) -> &'static str {
                        P::TOPIC.name
                    }
                }
                assert_eq!(b.with_payload(Name), topic.name);
                assert!(T::from_bus(&b).is_some());
            }
        }
        for_each_topic(&mut Check);
    }
}
