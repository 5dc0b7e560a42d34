//! A message with a NaN or an infinity never reaches a control law: the receiving port drops it
//! and counts it (DESIGN "Bad input gets a clear error and nothing is lost"). Table-driven over
//! every payload type and every one of its float fields (`wire::messages::FloatFields`), through
//! real iceoryx2 ports.

use iceoryx2::prelude::ZeroCopySend;
use rt_shell::ipc::{Namespace, Rx, Tx};
use wire::messages::{
    Control, Finite, FloatFields, InnerStatus, OuterStatus, PlantState, PlantTruth, Ready,
    VelocityRef, WheelTorque,
};
use wire::{Origin, Topic};

/// Through one topic: a good message, then every field poisoned with NaN, +inf and −inf, then a
/// good one: exactly the two good ones arrive and every bad one is counted.
fn through_a_port<T>(
    node: &iceoryx2::node::Node<iceoryx2::prelude::ipc::Service>,
    name: &'static str,
) where
    T: Finite + FloatFields + Default + Copy + std::fmt::Debug + ZeroCopySend + 'static,
{
    let topic = &Topic::<T>::new(name, Origin::Plant);
    let rx = Rx::<T>::new(node, topic, 256, false).expect("subscriber");
    let mut tx = Tx::<T>::new(node, topic).expect("publisher");
    let topic = name;
    tx.send(T::default()).unwrap();
    let mut bad = 0;
    for (_, set) in T::FLOAT_FIELDS {
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut m = T::default();
            set(&mut m, v);
            tx.send(m).unwrap();
            bad += 1;
        }
    }
    tx.send(T::default()).unwrap();
    let mut got = 0;
    while let Some(m) = rx.receive().unwrap() {
        assert!(
            m.is_finite(),
            "{topic}: a non-finite message was delivered: {m:?}"
        );
        got += 1;
    }
    assert_eq!(
        got, 2,
        "{topic}: only the two finite messages are delivered"
    );
    assert_eq!(rx.received(), 2, "{topic}");
    assert_eq!(rx.rejected(), bad, "{topic}: every bad message is counted");
}

#[test]
fn non_finite_messages_are_rejected_and_counted_on_every_payload() {
    let prefix = format!("wmrtest{}nan_", std::process::id());
    let root = std::env::temp_dir().join(format!("{prefix}root"));
    let ns = Namespace {
        prefix: prefix.clone(),
        root: root.clone(),
    };
    {
        let node = ns.node("nan_test").expect("node");
        through_a_port::<PlantState>(&node, "test/state");
        through_a_port::<PlantTruth>(&node, "test/truth");
        through_a_port::<WheelTorque>(&node, "test/torque");
        through_a_port::<InnerStatus>(&node, "test/inner_status");
        through_a_port::<VelocityRef>(&node, "test/velocity_ref");
        through_a_port::<OuterStatus>(&node, "test/outer_status");
        through_a_port::<Control>(&node, "test/control");
        through_a_port::<Ready>(&node, "test/ready");
    }
    // The ports and the node are gone; remove what iceoryx2 leaves of the namespace.
    for e in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let _ = std::fs::remove_dir_all(&root);
}
