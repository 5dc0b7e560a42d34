//! The simulator's messages: the bus messages ([`wire::BusMessage`]) a run would publish.
//!
//! `supervisor run` receives them from iceoryx2; `supervisor sim` makes the same messages from
//! its [`TickRecord`]s (with `publish_mono_ns = 0`), so the recorder, the metrics and every
//! replay tool see one stream type and one set of topics.

use crate::TickRecord;
use wire::messages::{
    Header, InnerStatus, OuterStatus, PlantState, PlantTruth, VelocityRef, WheelTorque,
};

use wire::BusMessage;

/// Per-topic sequence counters of the in-process simulator's virtual publishers.
#[derive(Debug, Clone, Default)]
pub struct SimPublishers {
    truth: u64,
    torque: u64,
    inner_status: u64,
    velocity_ref: u64,
    outer_status: u64,
}

impl SimPublishers {
    /// The messages the multi-process stack would publish at this tick, in publication order:
    /// `plant/state`, `plant/truth`, then `outer/velocity_ref` + `outer/status` (outer ticks),
    /// then `inner/torque` + `inner/status` (inner ticks).
    pub fn messages(&mut self, r: &TickRecord, mut out: impl FnMut(BusMessage)) {
        let header = |seq: u64| Header {
            seq,
            state_seq: r.k,
            sim_time_s: r.t,
            publish_mono_ns: 0,
        };
        out(BusMessage::PlantState(PlantState {
            header: header(r.k),
            x: r.state.x,
            y: r.state.y,
            theta: r.state.theta,
            wheel_speed: [r.state.w_r, r.state.w_l],
        }));
        out(BusMessage::PlantTruth(PlantTruth {
            header: header(bump(&mut self.truth)),
            slip_long: r.slip.gamma_dot,
            slip_lat: r.slip.eta_dot,
            disturbance: r.disturbance,
            applied_torque: r.tau,
            torque_age_ticks: r.applied.age_ticks,
            safe_state: r.applied.safe as u8,
            _pad: [0; 7],
        }));
        if let Some(o) = &r.outer {
            out(BusMessage::VelocityRef(VelocityRef {
                header: header(bump(&mut self.velocity_ref)),
                v_ref: o.v_d,
            }));
            out(BusMessage::OuterStatus(OuterStatus {
                header: header(bump(&mut self.outer_status)),
                desired: o.desired,
                target: o.target,
                e_p: o.e_p,
                d_hat: o.d_hat,
                compute_ns: 0,
                restarted: 0,
                _pad: [0; 7],
            }));
        }
        if let Some(i) = &r.inner {
            out(BusMessage::WheelTorque(WheelTorque {
                header: header(bump(&mut self.torque)),
                torque: i.tau,
            }));
            out(BusMessage::InnerStatus(InnerStatus {
                header: header(bump(&mut self.inner_status)),
                v_ref: r.v_d,
                v_ref_state_seq: r.v_d_state_seq,
                e_v: i.e_v,
                d_hat: i.d_hat,
                compute_ns: 0,
                ref_stale: 0,
                restarted: 0,
                _pad: [0; 6],
            }));
        }
    }
}

fn bump(c: &mut u64) -> u64 {
    let v = *c;
    *c += 1;
    v
}
