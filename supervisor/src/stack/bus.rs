//! [`Bus`]: the supervisor's ports (a subscriber on every topic, the publishers of
//! *supervisor/control* and *supervisor/progress*), and draining them.

use super::emit::Emitter;
use super::namespace::RunDir;
use super::{collect, EventKind};
use msgs::messages::{
    control_kind, Control, Header, InnerStatus, OuterStatus, PlantState, PlantTruth, Ready,
    VelocityRef, WheelTorque,
};
use msgs::topics;
use rt_shell::clock::mono_ns;
use rt_shell::ipc::{self, IpcError, Rx, Tx, MAX_BUFFER, READY};
use sim::bus::BusMessage;

/// The supervisor's ports.
pub(super) struct Bus {
    _node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    _events:
        Vec<iceoryx2::service::port_factory::event::PortFactory<iceoryx2::prelude::ipc::Service>>,
    pub(super) state: Rx<PlantState>,
    pub(super) truth: Rx<PlantTruth>,
    pub(super) torque: Rx<WheelTorque>,
    pub(super) inner_status: Rx<InnerStatus>,
    pub(super) vref: Rx<VelocityRef>,
    pub(super) outer_status: Rx<OuterStatus>,
    pub(super) ready: Rx<Ready>,
    pub(super) control: Tx<Control>,
    pub(super) progress: Tx<Control>,
}

impl Bus {
    pub(super) fn open(run: &RunDir) -> Result<Bus, IpcError> {
        let node = run.ns.node("supervisor")?;
        let mut events = Vec::new();
        for t in topics::ALL.iter().chain([
            &READY,
            &topics::SUPERVISOR_PROGRESS,
            &topics::PLANT_STATE_OUTER_TICK,
        ]) {
            events.push(ipc::event(&node, t)?);
        }
        Ok(Bus {
            state: Rx::new(&node, topics::PLANT_STATE, MAX_BUFFER, false)?,
            truth: Rx::new(&node, topics::PLANT_TRUTH, MAX_BUFFER, false)?,
            torque: Rx::new(&node, topics::INNER_TORQUE, MAX_BUFFER, false)?,
            inner_status: Rx::new(&node, topics::INNER_STATUS, MAX_BUFFER, false)?,
            vref: Rx::new(&node, topics::OUTER_VELOCITY_REF, MAX_BUFFER, false)?,
            outer_status: Rx::new(&node, topics::OUTER_STATUS, MAX_BUFFER, false)?,
            ready: Rx::new(&node, READY, 16, false)?,
            control: Tx::new(&node, topics::SUPERVISOR_CONTROL)?,
            progress: Tx::new(&node, topics::SUPERVISOR_PROGRESS)?,
            _events: events,
            _node: node,
        })
    }

    /// Lockstep flow control: every tick below `ticks` has been received.
    pub(super) fn progress(&mut self, ticks: u64) -> Result<(), IpcError> {
        self.progress.send(Control {
            header: Header {
                seq: self.progress.sent,
                state_seq: ticks,
                publish_mono_ns: mono_ns(),
                ..Header::default()
            },
            kind: control_kind::PROGRESS,
            _pad: 0,
            start_mono_ns: 0,
        })
    }

    /// Publishes START or STOP and returns the message, so that the supervisor's own topic is
    /// recorded like every other.
    pub(super) fn control(
        &mut self,
        kind: u32,
        start_mono_ns: u64,
    ) -> Result<BusMessage, IpcError> {
        let c = Control {
            header: Header {
                seq: self.control.sent,
                publish_mono_ns: mono_ns(),
                ..Header::default()
            },
            kind,
            _pad: 0,
            start_mono_ns,
        };
        self.control.send(c)?;
        Ok(BusMessage::Control(c))
    }
}

/// Drains every topic: each message goes to the collector and the recorder, each gap it
/// reveals becomes an event.
pub(super) fn drain_all(
    bus: &Bus,
    col: &mut collect::Collector,
    em: &mut Emitter,
) -> Result<(), IpcError> {
    macro_rules! drain {
        ($rx:expr, $variant:ident) => {
            while let Some(m) = $rx.receive()? {
                let now = mono_ns();
                let b = BusMessage::$variant(m);
                col.see(now, &b);
                em.message(now, &b);
                for g in col.new_gaps.drain(..) {
                    em.event(EventKind::of_gap(&g));
                }
            }
        };
    }
    drain!(bus.state, PlantState);
    drain!(bus.truth, PlantTruth);
    drain!(bus.vref, VelocityRef);
    drain!(bus.outer_status, OuterStatus);
    drain!(bus.torque, WheelTorque);
    drain!(bus.inner_status, InnerStatus);
    Ok(())
}
