//! [`Bus`]: the supervisor's ports (a subscriber on every recorded topic of the registry that
//! it does not publish itself, the publishers of *supervisor/control* and
//! *supervisor/progress*), and draining them.

use super::emit::Emitter;
use super::namespace::RunDir;
use super::{collect, EventKind};
use rt_shell::clock::mono_ns;
use rt_shell::ipc::{self, IpcError, Rx, Tx, MAX_BUFFER, READY};
use wire::messages::{control_kind, Control, Header, Ready};
use wire::{topics, BusMessage, BusPayload, ForEachTopic, Origin, Topic};

/// A subscriber of one recorded topic, its payload type erased, so that the supervisor drains
/// every topic alike.
pub(super) trait BusRx {
    /// Hands every pending finite message to `f`, as a bus message.
    fn drain(&self, f: &mut dyn FnMut(BusMessage)) -> Result<(), IpcError>;
    /// The topic.
    fn topic(&self) -> &'static str;
    /// Messages rejected because a field was NaN or infinite.
    fn rejected(&self) -> u64;
}

impl<T: BusPayload> BusRx for Rx<T> {
    fn drain(&self, f: &mut dyn FnMut(BusMessage)) -> Result<(), IpcError> {
        while let Some(m) = self.receive()? {
            f(m.into_bus());
        }
        Ok(())
    }
    fn topic(&self) -> &'static str {
        Rx::topic(self)
    }
    fn rejected(&self) -> u64 {
        Rx::rejected(self)
    }
}

/// Opens a subscriber (queue [`MAX_BUFFER`]) on every recorded topic not the supervisor's own.
struct Subscribe<'a> {
    node: &'a iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    rx: Vec<(Origin, Box<dyn BusRx>)>,
    failed: Option<IpcError>,
}

impl ForEachTopic for Subscribe<'_> {
    fn topic<T: BusPayload>(&mut self, topic: &'static Topic<T>) {
        if topic.origin == Origin::Supervisor || self.failed.is_some() {
            return;
        }
        match Rx::new(self.node, topic, MAX_BUFFER, false) {
            Ok(rx) => self.rx.push((topic.origin, Box::new(rx))),
            Err(e) => self.failed = Some(e),
        }
    }
}

/// The supervisor's ports.
pub(super) struct Bus {
    _node: iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    _events:
        Vec<iceoryx2::service::port_factory::event::PortFactory<iceoryx2::prelude::ipc::Service>>,
    /// A subscriber per recorded topic the loops publish, in [`Origin`] order (the order of a
    /// tick's publications, so that a lockstep log holds them as `supervisor sim` writes them),
    /// registry order within an origin.
    pub(super) recorded: Vec<Box<dyn BusRx>>,
    pub(super) ready: Rx<Ready>,
    pub(super) control: Tx<Control>,
    pub(super) progress: Tx<Control>,
}

impl Bus {
    pub(super) fn open(run: &RunDir) -> Result<Bus, IpcError> {
        let node = run.ns.node("supervisor")?;
        let mut events = Vec::new();
        for t in topics::RECORDED {
            events.push(ipc::event(&node, t.name(), t.qos())?);
        }
        for (name, qos) in [
            (READY.name, &READY.qos),
            (
                topics::SUPERVISOR_PROGRESS.name,
                &topics::SUPERVISOR_PROGRESS.qos,
            ),
            (
                topics::PLANT_STATE_OUTER_TICK.name,
                &topics::PLANT_STATE_OUTER_TICK.qos,
            ),
        ] {
            events.push(ipc::event(&node, name, qos)?);
        }
        let mut sub = Subscribe {
            node: &node,
            rx: Vec::new(),
            failed: None,
        };
        topics::for_each_topic(&mut sub);
        if let Some(e) = sub.failed {
            return Err(e);
        }
        // Stable: registry order within an origin.
        sub.rx.sort_by_key(|(origin, _)| *origin);
        let recorded = sub.rx.into_iter().map(|(_, rx)| rx).collect();
        Ok(Bus {
            recorded,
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

/// Drains every topic, in [`Bus::recorded`] order: each message goes to the collector and the
/// recorder, each gap it reveals becomes an event.
pub(super) fn drain_all(
    bus: &Bus,
    col: &mut collect::Collector,
    em: &mut Emitter,
) -> Result<(), IpcError> {
    for rx in &bus.recorded {
        rx.drain(&mut |b| {
            let now = mono_ns();
            col.see(now, &b);
            em.message(now, &b);
            for g in col.new_gaps.drain(..) {
                em.event(EventKind::of_gap(&g));
            }
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The supervisor drains the loops' topics in the order a tick publishes them: the plant's
    /// state and truth, the position loop's reference and status, the velocity loop's torque
    /// and status (the order `supervisor sim` writes a tick in, which a lockstep log repeats).
    #[test]
    fn the_loops_topics_are_drained_in_the_order_a_tick_publishes_them() {
        let mut order: Vec<_> = topics::RECORDED
            .iter()
            .filter(|t| t.origin() != Origin::Supervisor)
            .map(|t| (t.origin(), t.name()))
            .collect();
        order.sort_by_key(|(origin, _)| *origin);
        let names: Vec<_> = order.into_iter().map(|(_, n)| n).collect();
        assert_eq!(
            names,
            [
                "plant/state",
                "plant/truth",
                "outer/velocity_ref",
                "outer/status",
                "inner/torque",
                "inner/status",
            ]
        );
    }
}
