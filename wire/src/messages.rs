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

impl FloatFields for PlantState {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("x", |m, v| m.x = v),
        ("y", |m, v| m.y = v),
        ("theta", |m, v| m.theta = v),
        ("wheel_speed[0]", |m, v| m.wheel_speed[0] = v),
        ("wheel_speed[1]", |m, v| m.wheel_speed[1] = v),
    ];
}

impl FloatFields for PlantTruth {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("slip_long[0]", |m, v| m.slip_long[0] = v),
        ("slip_long[1]", |m, v| m.slip_long[1] = v),
        ("slip_lat", |m, v| m.slip_lat = v),
        ("disturbance[0]", |m, v| m.disturbance[0] = v),
        ("disturbance[1]", |m, v| m.disturbance[1] = v),
        ("applied_torque[0]", |m, v| m.applied_torque[0] = v),
        ("applied_torque[1]", |m, v| m.applied_torque[1] = v),
    ];
}

impl FloatFields for WheelTorque {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("torque[0]", |m, v| m.torque[0] = v),
        ("torque[1]", |m, v| m.torque[1] = v),
    ];
}

impl FloatFields for InnerStatus {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("v_ref[0]", |m, v| m.v_ref[0] = v),
        ("v_ref[1]", |m, v| m.v_ref[1] = v),
        ("e_v[0]", |m, v| m.e_v[0] = v),
        ("e_v[1]", |m, v| m.e_v[1] = v),
        ("d_hat[0]", |m, v| m.d_hat[0] = v),
        ("d_hat[1]", |m, v| m.d_hat[1] = v),
    ];
}

impl FloatFields for VelocityRef {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("v_ref[0]", |m, v| m.v_ref[0] = v),
        ("v_ref[1]", |m, v| m.v_ref[1] = v),
    ];
}

impl FloatFields for OuterStatus {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("desired[0]", |m, v| m.desired[0] = v),
        ("desired[1]", |m, v| m.desired[1] = v),
        ("target[0]", |m, v| m.target[0] = v),
        ("target[1]", |m, v| m.target[1] = v),
        ("e_p[0]", |m, v| m.e_p[0] = v),
        ("e_p[1]", |m, v| m.e_p[1] = v),
        ("d_hat[0]", |m, v| m.d_hat[0] = v),
        ("d_hat[1]", |m, v| m.d_hat[1] = v),
    ];
}

impl FloatFields for Control {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] =
        &[("header.sim_time_s", |m, v| m.header.sim_time_s = v)];
}

impl FloatFields for Ready {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] =
        &[("header.sim_time_s", |m, v| m.header.sim_time_s = v)];
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Finite for PlantState {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
            && all_finite(&[self.x, self.y, self.theta])
            && all_finite(&self.wheel_speed)
    }
}

impl Finite for PlantTruth {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
            && all_finite(&self.slip_long)
            && self.slip_lat.is_finite()
            && all_finite(&self.disturbance)
            && all_finite(&self.applied_torque)
    }
}

impl Finite for WheelTorque {
    fn is_finite(&self) -> bool {
        self.header.is_finite() && all_finite(&self.torque)
    }
}

impl Finite for InnerStatus {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
            && all_finite(&self.v_ref)
            && all_finite(&self.e_v)
            && all_finite(&self.d_hat)
    }
}

impl Finite for VelocityRef {
    fn is_finite(&self) -> bool {
        self.header.is_finite() && all_finite(&self.v_ref)
    }
}

impl Finite for OuterStatus {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
            && all_finite(&self.desired)
            && all_finite(&self.target)
            && all_finite(&self.e_p)
            && all_finite(&self.d_hat)
    }
}

impl Finite for Ready {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
    }
}

impl Finite for Control {
    fn is_finite(&self) -> bool {
        self.header.is_finite()
    }
}

/// The schema data of `name`, a message of `proto/wmr/messages.proto`.
fn wmr_schema(name: &str) -> Cow<'static, [u8]> {
    // Every payload's schema is compiled in (tested: `every_payload_has_its_schema`).
    Cow::Owned(schema_of(name).unwrap_or_default())
}

impl Message for PlantState {
    const SCHEMA: &'static str = "wmr.PlantState";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::PlantState {
                header: hdr(&self.header),
                x: Some(self.x),
                y: Some(self.y),
                theta: Some(self.theta),
                wheel_speed_r: Some(self.wheel_speed[0]),
                wheel_speed_l: Some(self.wheel_speed[1]),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::PlantState = decode_as(Self::SCHEMA, data)?;
        Ok(PlantState {
            header: unhdr(s.header),
            x: d(s.x),
            y: d(s.y),
            theta: d(s.theta),
            wheel_speed: [d(s.wheel_speed_r), d(s.wheel_speed_l)],
        })
    }
}

impl Message for PlantTruth {
    const SCHEMA: &'static str = "wmr.PlantTruth";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::PlantTruth {
                header: hdr(&self.header),
                slip_long_r: Some(self.slip_long[0]),
                slip_long_l: Some(self.slip_long[1]),
                slip_lat: Some(self.slip_lat),
                disturbance_r: Some(self.disturbance[0]),
                disturbance_l: Some(self.disturbance[1]),
                applied_torque_r: Some(self.applied_torque[0]),
                applied_torque_l: Some(self.applied_torque[1]),
                torque_age_ticks: self.torque_age_ticks,
                safe_state: self.safe_state.into(),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::PlantTruth = decode_as(Self::SCHEMA, data)?;
        Ok(PlantTruth {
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
}

impl Message for WheelTorque {
    const SCHEMA: &'static str = "wmr.WheelTorque";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::WheelTorque {
                header: hdr(&self.header),
                torque_r: Some(self.torque[0]),
                torque_l: Some(self.torque[1]),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::WheelTorque = decode_as(Self::SCHEMA, data)?;
        Ok(WheelTorque {
            header: unhdr(s.header),
            torque: [d(s.torque_r), d(s.torque_l)],
        })
    }
}

impl Message for InnerStatus {
    const SCHEMA: &'static str = "wmr.InnerStatus";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::InnerStatus {
                header: hdr(&self.header),
                v_ref_r: Some(self.v_ref[0]),
                v_ref_l: Some(self.v_ref[1]),
                v_ref_state_seq: self.v_ref_state_seq,
                e_v_r: Some(self.e_v[0]),
                e_v_l: Some(self.e_v[1]),
                d_hat_r: Some(self.d_hat[0]),
                d_hat_l: Some(self.d_hat[1]),
                compute_ns: self.compute_ns,
                ref_stale: self.ref_stale.into(),
                restarted: self.restarted.into(),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::InnerStatus = decode_as(Self::SCHEMA, data)?;
        Ok(InnerStatus {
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
}

impl Message for VelocityRef {
    const SCHEMA: &'static str = "wmr.VelocityRef";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::VelocityRef {
                header: hdr(&self.header),
                v_ref_r: Some(self.v_ref[0]),
                v_ref_l: Some(self.v_ref[1]),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::VelocityRef = decode_as(Self::SCHEMA, data)?;
        Ok(VelocityRef {
            header: unhdr(s.header),
            v_ref: [d(s.v_ref_r), d(s.v_ref_l)],
        })
    }
}

impl Message for OuterStatus {
    const SCHEMA: &'static str = "wmr.OuterStatus";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::OuterStatus {
                header: hdr(&self.header),
                desired_x: Some(self.desired[0]),
                desired_y: Some(self.desired[1]),
                target_x: Some(self.target[0]),
                target_y: Some(self.target[1]),
                e_p_x: Some(self.e_p[0]),
                e_p_y: Some(self.e_p[1]),
                d_hat_x: Some(self.d_hat[0]),
                d_hat_y: Some(self.d_hat[1]),
                compute_ns: self.compute_ns,
                restarted: self.restarted.into(),
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::OuterStatus = decode_as(Self::SCHEMA, data)?;
        Ok(OuterStatus {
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
}

impl Message for Control {
    const SCHEMA: &'static str = "wmr.Control";
    fn schema_data() -> Cow<'static, [u8]> {
        wmr_schema(Self::SCHEMA)
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &wmr::Control {
                header: hdr(&self.header),
                kind: self.kind,
                start_mono_ns: self.start_mono_ns,
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let s: wmr::Control = decode_as(Self::SCHEMA, data)?;
        Ok(Control {
            header: unhdr(s.header),
            kind: s.kind,
            _pad: 0,
            start_mono_ns: s.start_mono_ns,
        })
    }
}

#[cfg(test)]
mod tests;
