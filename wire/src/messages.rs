//! Message payloads exchanged over iceoryx2 (and recorded to MCAP).
//!
//! Every payload is `#[repr(C)]`, fixed size, `ZeroCopySend`, with a stable `type_name` (so a
//! type may move between modules and crates without breaking the cross-process type check), and
//! starts with a [`Header`]. Wheel order is always (Right, Left). Controllers never read
//! [`PlantTruth`].
//!
//! Every payload implements [`Finite`]: a receiver rejects (and counts) a message with a NaN or
//! an infinity instead of feeding it to a control law. Every recorded payload implements
//! [`Message`]: its schema in `proto/wmr/messages.proto` and the exact conversion to and from
//! it (at the end of this file).

use crate::proto::{d, decode_as, encode_into, hdr, narrow_u8, schema_of, unhdr, wmr};
use iceoryx2::prelude::ZeroCopySend;
use std::borrow::Cow;

/// What every payload is, and has: [`crate::message`]'s, here for the payloads' users.
pub use crate::message::{DecodeError, FieldSetter, Finite, FloatFields, Header, Message};

/// `plant/state`: what the sensors give, once per plant tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::PlantState")]
pub struct PlantState {
    /// Header; `seq == state_seq ==` plant tick k.
    pub header: Header,
    /// x of M, m.
    pub x: f64,
    /// y of M, m.
    pub y: f64,
    /// Heading θ, rad.
    pub theta: f64,
    /// Wheel speeds (φ̇R, φ̇L), rad/s.
    pub wheel_speed: [f64; 2],
}

/// `plant/truth`: what only the emulator knows, once per plant tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::PlantTruth")]
pub struct PlantTruth {
    /// Header; `state_seq` = the tick described.
    pub header: Header,
    /// Longitudinal slip velocities (γ̇R, γ̇L), m/s.
    pub slip_long: [f64; 2],
    /// Lateral slip velocity η̇, m/s.
    pub slip_lat: f64,
    /// Input disturbance τ_d, N·m.
    pub disturbance: [f64; 2],
    /// Torque applied over this tick, N·m (in the safe state the drive's brake,
    /// `plant::watchdog::brake_torque`: zero while the wheels are within the safe speed).
    pub applied_torque: [f64; 2],
    /// Age of the torque in use: this tick minus the `state_seq` it answered, ticks.
    pub torque_age_ticks: u64,
    /// 1 when the plant is in its safe state (torque too old, or SAFE latched), else 0.
    pub safe_state: u8,
    /// Padding, always 0.
    pub _pad: [u8; 7],
}

/// `inner/torque`: the velocity loop's command.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::WheelTorque")]
pub struct WheelTorque {
    /// Header; `state_seq` = the plant state this torque answers.
    pub header: Header,
    /// (τR, τL), N·m, after saturation.
    pub torque: [f64; 2],
}

/// `inner/status`: the velocity loop's internals, once per inner step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::InnerStatus")]
pub struct InnerStatus {
    /// Header; `state_seq` = the plant state used.
    pub header: Header,
    /// Wheel-speed reference used, rad/s.
    pub v_ref: [f64; 2],
    /// `state_seq` of the velocity reference used.
    pub v_ref_state_seq: u64,
    /// e_v = v − v_d, rad/s.
    pub e_v: [f64; 2],
    /// d̂_v, rad/s² (zero for SMC).
    pub d_hat: [f64; 2],
    /// Time spent in the control law, ns.
    pub compute_ns: u64,
    /// 1 when the reference was stale and v_d = 0 was held, else 0.
    pub ref_stale: u8,
    /// 1 when the controller was restarted from its initial state before this step (after a
    /// scheduling gap, see the `inner_loop` shell), else 0. `replay resim` restarts with it.
    pub restarted: u8,
    /// Padding, always 0.
    pub _pad: [u8; 6],
}

/// `outer/velocity_ref`: the position loop's command to the velocity loop.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::VelocityRef")]
pub struct VelocityRef {
    /// Header; `state_seq` = the plant state this reference answers.
    pub header: Header,
    /// Wheel-speed reference v_d = (φ̇R, φ̇L), rad/s.
    pub v_ref: [f64; 2],
}

/// `outer/status`: the position loop's internals, once per outer step.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::OuterStatus")]
pub struct OuterStatus {
    /// Header; `state_seq` = the plant state used.
    pub header: Header,
    /// D(t), m.
    pub desired: [f64; 2],
    /// The regulated point: D' (lookahead) or D (switch), m.
    pub target: [f64; 2],
    /// Regulated error in the robot frame, m.
    pub e_p: [f64; 2],
    /// d̂_p, m/s (zero for SMC).
    pub d_hat: [f64; 2],
    /// Time spent in the control law, ns.
    pub compute_ns: u64,
    /// 1 when the controller was restarted from its initial state before this step (after the
    /// velocity loop was lost, or a scheduling gap; see the `outer_loop` shell), else 0.
    pub restarted: u8,
    /// Padding, always 0.
    pub _pad: [u8; 7],
}

/// Kinds of [`Control`] message.
pub mod control_kind {
    /// Start: all loops begin at `start_mono_ns`.
    pub const START: u32 = 1;
    /// Stop: finish the current cycle, report, exit.
    pub const STOP: u32 = 2;
    /// Progress (on `supervisor/progress`, lockstep only): the supervisor has received the
    /// messages of every plant tick below `header.state_seq`.
    pub const PROGRESS: u32 = 3;
    /// Safe: a loop process died; the plant latches its safe state at once (sent by
    /// the supervisor's watchdog thread, without waiting for the torque timeout).
    pub const SAFE: u32 = 4;
}

/// `supervisor/control`: start and stop the stack.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::Control")]
pub struct Control {
    /// Header (`state_seq` unused, 0).
    pub header: Header,
    /// One of [`control_kind`].
    pub kind: u32,
    /// Padding, always 0.
    pub _pad: u32,
    /// CLOCK_MONOTONIC instant at which the loops start (START), ns.
    pub start_mono_ns: u64,
}

/// Which process a heartbeat or timing report comes from.
pub mod process_id {
    /// The plant emulator.
    pub const PLANT: u32 = 1;
    /// The velocity loop.
    pub const INNER: u32 = 2;
    /// The position loop.
    pub const OUTER: u32 = 3;
}

/// `process/ready`: sent once by each loop process when its ports exist and its real-time
/// set-up is done; the supervisor starts the stack when all three have sent it.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::Ready")]
pub struct Ready {
    /// Header (`state_seq` unused, 0).
    pub header: Header,
    /// One of [`process_id`].
    pub process: u32,
    /// The process id (OS pid) of the sender.
    pub pid: u32,
    /// SCHED_FIFO priority in force (0 = normal scheduling).
    pub priority: u32,
    /// 1 when mlockall is in force, else 0.
    pub mlocked: u8,
    /// Padding, always 0.
    pub _pad: [u8; 3],
}

/// A payload's float fields, listed once: its [`FloatFields`] table (the header's time first)
/// and its [`Finite`] check (the header's and every listed field's), so the two cannot drift.
macro_rules! float_fields {
    ($ty:ty { $($field:ident $([$i:literal])?),* $(,)? }) => {
        impl FloatFields for $ty {
            const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
                ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
                $((
                    concat!(stringify!($field) $(, "[", stringify!($i), "]")?),
                    |m, v| m.$field $([$i])? = v,
                )),*
            ];
        }

        impl Finite for $ty {
            fn is_finite(&self) -> bool {
                self.header.is_finite() $(&& self.$field $([$i])?.is_finite())*
            }
        }
    };
}

float_fields!(PlantState { x, y, theta, wheel_speed[0], wheel_speed[1] });
float_fields!(PlantTruth {
    slip_long[0], slip_long[1], slip_lat, disturbance[0], disturbance[1],
    applied_torque[0], applied_torque[1],
});
float_fields!(WheelTorque { torque[0], torque[1] });
float_fields!(InnerStatus { v_ref[0], v_ref[1], e_v[0], e_v[1], d_hat[0], d_hat[1] });
float_fields!(VelocityRef { v_ref[0], v_ref[1] });
float_fields!(OuterStatus {
    desired[0], desired[1], target[0], target[1], e_p[0], e_p[1], d_hat[0], d_hat[1],
});
float_fields!(Ready {});
float_fields!(Control {});

/// The schema data of `name`, a message of `proto/wmr/messages.proto`.
fn wmr_schema(name: &str) -> Cow<'static, [u8]> {
    // Every payload's schema is compiled in (tested: `every_payload_has_its_schema`).
    Cow::Owned(schema_of(name).unwrap_or_default())
}

/// A payload's [`Message`] impl: schema `wmr.<Type>`, its header, and the exact conversion to
/// (`|m| <its wmr:: mirror>`) and from (`|s| <the payload>`) its protobuf mirror.
macro_rules! proto_message {
    ($ty:ident, encode: |$m:ident| $enc:expr, decode: |$s:ident| $dec:expr $(,)?) => {
        impl Message for $ty {
            const SCHEMA: &'static str = concat!("wmr.", stringify!($ty));
            fn schema_data() -> Cow<'static, [u8]> {
                wmr_schema(Self::SCHEMA)
            }
            fn header(&self) -> &Header {
                &self.header
            }
            fn encode(&self, buf: &mut Vec<u8>) {
                let $m = self;
                encode_into(&$enc, buf)
            }
            fn decode(data: &[u8]) -> Result<Self, DecodeError> {
                let $s: wmr::$ty = decode_as(Self::SCHEMA, data)?;
                Ok($dec)
            }
        }
    };
}

proto_message!(
    PlantState,
    encode: |m| wmr::PlantState {
        header: hdr(&m.header),
        x: Some(m.x),
        y: Some(m.y),
        theta: Some(m.theta),
        wheel_speed_r: Some(m.wheel_speed[0]),
        wheel_speed_l: Some(m.wheel_speed[1]),
    },
    decode: |s| PlantState {
        header: unhdr(s.header),
        x: d(s.x),
        y: d(s.y),
        theta: d(s.theta),
        wheel_speed: [d(s.wheel_speed_r), d(s.wheel_speed_l)],
    },
);

proto_message!(
    PlantTruth,
    encode: |m| wmr::PlantTruth {
        header: hdr(&m.header),
        slip_long_r: Some(m.slip_long[0]),
        slip_long_l: Some(m.slip_long[1]),
        slip_lat: Some(m.slip_lat),
        disturbance_r: Some(m.disturbance[0]),
        disturbance_l: Some(m.disturbance[1]),
        applied_torque_r: Some(m.applied_torque[0]),
        applied_torque_l: Some(m.applied_torque[1]),
        torque_age_ticks: m.torque_age_ticks,
        safe_state: m.safe_state.into(),
    },
    decode: |s| PlantTruth {
        header: unhdr(s.header),
        slip_long: [d(s.slip_long_r), d(s.slip_long_l)],
        slip_lat: d(s.slip_lat),
        disturbance: [d(s.disturbance_r), d(s.disturbance_l)],
        applied_torque: [d(s.applied_torque_r), d(s.applied_torque_l)],
        torque_age_ticks: s.torque_age_ticks,
        safe_state: narrow_u8(s.safe_state),
        _pad: [0; 7],
    },
);

proto_message!(
    WheelTorque,
    encode: |m| wmr::WheelTorque {
        header: hdr(&m.header),
        torque_r: Some(m.torque[0]),
        torque_l: Some(m.torque[1]),
    },
    decode: |s| WheelTorque {
        header: unhdr(s.header),
        torque: [d(s.torque_r), d(s.torque_l)],
    },
);

proto_message!(
    InnerStatus,
    encode: |m| wmr::InnerStatus {
        header: hdr(&m.header),
        v_ref_r: Some(m.v_ref[0]),
        v_ref_l: Some(m.v_ref[1]),
        v_ref_state_seq: m.v_ref_state_seq,
        e_v_r: Some(m.e_v[0]),
        e_v_l: Some(m.e_v[1]),
        d_hat_r: Some(m.d_hat[0]),
        d_hat_l: Some(m.d_hat[1]),
        compute_ns: m.compute_ns,
        ref_stale: m.ref_stale.into(),
        restarted: m.restarted.into(),
    },
    decode: |s| InnerStatus {
        header: unhdr(s.header),
        v_ref: [d(s.v_ref_r), d(s.v_ref_l)],
        v_ref_state_seq: s.v_ref_state_seq,
        e_v: [d(s.e_v_r), d(s.e_v_l)],
        d_hat: [d(s.d_hat_r), d(s.d_hat_l)],
        compute_ns: s.compute_ns,
        ref_stale: narrow_u8(s.ref_stale),
        restarted: narrow_u8(s.restarted),
        _pad: [0; 6],
    },
);

proto_message!(
    VelocityRef,
    encode: |m| wmr::VelocityRef {
        header: hdr(&m.header),
        v_ref_r: Some(m.v_ref[0]),
        v_ref_l: Some(m.v_ref[1]),
    },
    decode: |s| VelocityRef {
        header: unhdr(s.header),
        v_ref: [d(s.v_ref_r), d(s.v_ref_l)],
    },
);

proto_message!(
    OuterStatus,
    encode: |m| wmr::OuterStatus {
        header: hdr(&m.header),
        desired_x: Some(m.desired[0]),
        desired_y: Some(m.desired[1]),
        target_x: Some(m.target[0]),
        target_y: Some(m.target[1]),
        e_p_x: Some(m.e_p[0]),
        e_p_y: Some(m.e_p[1]),
        d_hat_x: Some(m.d_hat[0]),
        d_hat_y: Some(m.d_hat[1]),
        compute_ns: m.compute_ns,
        restarted: m.restarted.into(),
    },
    decode: |s| OuterStatus {
        header: unhdr(s.header),
        desired: [d(s.desired_x), d(s.desired_y)],
        target: [d(s.target_x), d(s.target_y)],
        e_p: [d(s.e_p_x), d(s.e_p_y)],
        d_hat: [d(s.d_hat_x), d(s.d_hat_y)],
        compute_ns: s.compute_ns,
        restarted: narrow_u8(s.restarted),
        _pad: [0; 7],
    },
);

proto_message!(
    Control,
    encode: |m| wmr::Control {
        header: hdr(&m.header),
        kind: m.kind,
        start_mono_ns: m.start_mono_ns,
    },
    decode: |s| Control {
        header: unhdr(s.header),
        kind: s.kind,
        _pad: 0,
        start_mono_ns: s.start_mono_ns,
    },
);

#[cfg(test)]
mod tests;
