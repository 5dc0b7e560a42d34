//! What a bridged service must leave free for the link, on one host with no network (a Zenoh
//! session with no endpoint and multicast scouting off; no root needed).
//!
//! The link opens its own publisher and subscriber on every publish-subscribe service it
//! bridges, and its own notifier and listener on every event service. The topic here is the
//! stack's own *plant/state*, declared in `wire::topics` (its payload and QoS), opened as
//! `rt_shell::ipc::pubsub` and `event` open it. With the QoS it is declared with today (one
//! publisher, like every topic but *process/ready* and *supervisor/control*) it has no publisher
//! slot left for the link, so the link cannot bridge it; with the link's room
//! (`link::with_room_for_link`) it can.

use iceoryx2::prelude::*;
use link::{Link, LinkOptions, MirrorQos, ZenohOptions};
use std::time::{Duration, Instant};
use wire::messages::PlantState;
use wire::topics::PLANT_STATE;
use wire::Qos;

/// A namespace of its own, removed (with /dev/shm leftovers) on drop.
struct Scratch {
    prefix: String,
    root: std::path::PathBuf,
}

impl Scratch {
    fn new(tag: &str) -> Scratch {
        let prefix = format!("wmrlq{}{tag}_", std::process::id());
        let root = std::env::temp_dir().join(format!("wmr-link-qos-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&root).expect("root");
        Scratch { prefix, root }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
        if let Ok(d) = std::fs::read_dir("/dev/shm") {
            for e in d.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

fn offline() -> ZenohOptions {
    ZenohOptions {
        config_file: None,
        listen: Some(Vec::new()),
        connect: Some(Vec::new()),
        multicast_scouting: Some(false),
    }
}

fn options() -> LinkOptions {
    LinkOptions {
        discover_period: Duration::from_millis(20),
        ..LinkOptions::default()
    }
}

/// Opens *plant/state* (its pub/sub of [`PlantState`] + its event) with `qos`, with one
/// subscriber, one publisher and one notifier on it, then waits (bounded) for the link's view to
/// settle; returns what the link bridged of it.
fn bridged_with(qos: &Qos, tag: &str) -> (bool, bool) {
    let (ps, ev, _) = run_case(qos, tag, false);
    (ps, ev)
}

/// As [`bridged_with`]; with `link_first`, the link runs before the publisher is created (as
/// when the supervisor opens every service before it spawns the loops), and the third value
/// says whether the application's publisher could still be created.
fn run_case(q: &Qos, tag: &str, link_first: bool) -> (bool, bool, bool) {
    let scratch = Scratch::new(tag);
    let cfg =
        link::iox_config(&scratch.prefix, &scratch.root, &MirrorQos::default()).expect("config");
    let node = NodeBuilder::new()
        .config(&cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node");
    // Opened as the stack opens a topic's services (rt_shell::ipc), with the QoS of the case.
    let mut topic = wire::Topic::<PlantState>::new(PLANT_STATE.name, PLANT_STATE.origin);
    topic.qos = *q;
    let ps = rt_shell::ipc::pubsub(&node, &topic).expect("pubsub");
    let subscriber = ps.subscriber_builder().create().expect("subscriber");
    let mut publisher = None;
    if !link_first {
        publisher = Some(ps.publisher_builder().create().expect("publisher"));
    }
    let ev = rt_shell::ipc::event(&node, topic.name, &topic.qos).expect("event");
    let _notifier = ev.notifier_builder().create().expect("notifier");

    let link = Link::open(&scratch.prefix, &scratch.root, &offline(), &options()).expect("link");
    // A watchdog, not a deadline: the answer is read once several discoveries have run.
    let give_up = Instant::now() + Duration::from_secs(10);
    while link
        .stats()
        .discoveries
        .load(std::sync::atomic::Ordering::Relaxed)
        < 5
        && Instant::now() < give_up
    {
        std::thread::sleep(Duration::from_millis(10));
    }
    if link_first {
        publisher = ps.publisher_builder().create().ok();
    }
    let b = link.stats().bridged();
    let has = |p: iceoryx2::service::messaging_pattern::MessagingPattern| {
        b.iter().any(|(n, q)| n == PLANT_STATE.name && *q == p)
    };
    let out = (
        has(iceoryx2::service::messaging_pattern::MessagingPattern::PublishSubscribe),
        has(iceoryx2::service::messaging_pattern::MessagingPattern::Event),
    );
    link.stop();
    drop(subscriber);
    (out.0, out.1, publisher.is_some())
}

#[test]
fn a_topic_with_room_for_the_link_is_bridged() {
    let q = link::with_room_for_link(&PLANT_STATE.qos);
    assert_eq!(bridged_with(&q, "room"), (true, true));
}

#[test]
fn a_topic_with_one_more_publisher_slot_only_is_bridged() {
    // The publisher slot is what the stack's QoS lacks: one more is enough for this set of
    // ports (one subscriber, one publisher, one notifier).
    let q = Qos {
        max_publishers: PLANT_STATE.qos.max_publishers + 1,
        ..PLANT_STATE.qos
    };
    assert_eq!(bridged_with(&q, "slot"), (true, true));
}

#[test]
fn a_topic_with_the_stacks_single_publisher_slot_is_not_bridged_today() {
    // wire::topics gives every topic but process/ready and supervisor/control one publisher:
    // the link's own publisher does not fit, the topic does not cross (issue 35: the stack's
    // QoS must reserve the link's ports). The event side has room (4 notifiers, one used).
    assert_eq!(PLANT_STATE.qos.max_publishers, 1);
    assert_eq!(bridged_with(&PLANT_STATE.qos, "full"), (false, true));
}

#[test]
fn a_link_that_comes_first_takes_the_only_publisher_slot() {
    // The supervisor opens every service before it spawns the loops: a link running by then
    // bridges the topic (someone else holds a port: the subscriber) and its publisher takes the
    // one slot, so the loop's own publisher cannot be created.
    let (ps, _, app_publisher) = run_case(&PLANT_STATE.qos, "first", true);
    assert!(
        ps,
        "the link bridged the topic before the loop's publisher came"
    );
    assert!(!app_publisher, "the loop's publisher found no slot left");
}
