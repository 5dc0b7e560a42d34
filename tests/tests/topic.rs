//! A topic is one declaration (ARCHITECTURE.md "Topics"): this file declares a topic the stack
//! has never heard of, `test/odometry`, as a new topic is declared (its payload with
//! `impl Message`, its protobuf schema, its `Topic`), and nothing else in the workspace names
//! it. From that declaration alone it gets its iceoryx2 services (a message goes through a real
//! publisher and subscriber, and a NaN one is rejected), its recorder channel with its schema
//! (written by the recorder's own `McapLog`, which also advertises it to the live view), and
//! replay: `replay info` lists it with its schema, `replay export` flattens it along the schema
//! the file carries, and `replay::read_topic` gives back every message bit for bit.

use anyhow::{ensure, Result};
use iceoryx2::prelude::ZeroCopySend;
use prost::Message as _;
use rt_shell::ipc::{Namespace, Rx, Tx};
use runlog::record::McapLog;
use stack_tests::record_support::sim_time_options;
use std::borrow::Cow;
use std::path::PathBuf;
use wire::messages::{FieldSetter, Finite, FloatFields, Header};
use wire::proto::{d, decode_as, encode_into, hdr, unhdr};
use wire::{DecodeError, Message, Origin, Topic};

// ---- The declaration: payload, schema, topic. ----

/// `test/odometry`: the distance each wheel has rolled since the start, and whole laps.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmrtest::Odometry")]
struct Odometry {
    header: Header,
    /// (right, left) distance rolled, m.
    distance: [f64; 2],
    /// Whole laps of the reference completed.
    laps: u32,
    _pad: u32,
}

/// Its schema: a new file that imports the bus's `wmr.Header`.
const ODOMETRY_PROTO: &str = r#"
syntax = "proto3";
package wmrtest;
import "wmr/messages.proto";
// test/odometry: distance rolled by each wheel since the start.
message Odometry {
  wmr.Header header = 1;
  // Right wheel, m.
  optional double distance_r = 2;
  // Left wheel, m.
  optional double distance_l = 3;
  // Whole laps completed.
  uint32 laps = 4;
}
"#;
const ODOMETRY_FILE: &str = "wmrtest/odometry.proto";

/// The protobuf mirror of [`Odometry`] (what prost-build would generate from the schema).
#[derive(Clone, PartialEq, prost::Message)]
struct OdometryPb {
    #[prost(message, optional, tag = "1")]
    header: Option<wire::proto::wmr::Header>,
    #[prost(double, optional, tag = "2")]
    distance_r: Option<f64>,
    #[prost(double, optional, tag = "3")]
    distance_l: Option<f64>,
    #[prost(uint32, tag = "4")]
    laps: u32,
}

impl Finite for Odometry {
    fn is_finite(&self) -> bool {
        self.header.is_finite() && self.distance.iter().all(|x| x.is_finite())
    }
}

impl FloatFields for Odometry {
    const FLOAT_FIELDS: &'static [(&'static str, FieldSetter<Self>)] = &[
        ("header.sim_time_s", |m, v| m.header.sim_time_s = v),
        ("distance[0]", |m, v| m.distance[0] = v),
        ("distance[1]", |m, v| m.distance[1] = v),
    ];
}

impl Message for Odometry {
    const SCHEMA: &'static str = "wmrtest.Odometry";
    fn schema_data() -> Cow<'static, [u8]> {
        // Compiled as build.rs compiles the bus's: protox, imports included, no source info;
        // `wmr/messages.proto` comes from the bus's own descriptors.
        use protox::file::{ChainFileResolver, DescriptorSetFileResolver, File, FileResolver};
        struct Source;
        impl FileResolver for Source {
            fn open_file(&self, name: &str) -> Result<File, protox::Error> {
                match name {
                    ODOMETRY_FILE => File::from_source(name, ODOMETRY_PROTO),
                    _ => Err(protox::Error::file_not_found(name)),
                }
            }
        }
        let mut files = ChainFileResolver::new();
        files.add(Source);
        files.add(DescriptorSetFileResolver::decode(wire::proto::DESCRIPTORS).unwrap());
        let mut c = protox::Compiler::with_file_resolver(files);
        c.include_imports(true).include_source_info(false);
        c.open_file(ODOMETRY_FILE).unwrap();
        Cow::Owned(c.encode_file_descriptor_set())
    }
    fn header(&self) -> &Header {
        &self.header
    }
    fn encode(&self, buf: &mut Vec<u8>) {
        encode_into(
            &OdometryPb {
                header: hdr(&self.header),
                distance_r: Some(self.distance[0]),
                distance_l: Some(self.distance[1]),
                laps: self.laps,
            },
            buf,
        )
    }
    fn decode(data: &[u8]) -> Result<Self, DecodeError> {
        let p: OdometryPb = decode_as(Self::SCHEMA, data)?;
        Ok(Odometry {
            header: unhdr(p.header),
            distance: [d(p.distance_r), d(p.distance_l)],
            laps: p.laps,
            _pad: 0,
        })
    }
}

/// The topic.
static ODOMETRY: Topic<Odometry> = Topic::new("test/odometry", Origin::PositionLoop);

// ---- What the declaration gives. ----

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wmr-topic-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Messages of every kind the encoding must keep: -0.0, subnormals, thirds, a big count.
fn odometry(k: u64) -> Odometry {
    Odometry {
        header: Header {
            seq: k,
            state_seq: 10 * k,
            sim_time_s: k as f64 * 0.004,
            publish_mono_ns: 0,
        },
        distance: [
            k as f64 / 3.0,
            if k == 0 { -0.0 } else { -(k as f64) * 1e-310 },
        ],
        laps: (k as u32) * 1000,
        _pad: 0,
    }
}

/// Through the topic's own iceoryx2 services: what is sent arrives, a non-finite message is
/// rejected and counted.
fn through_iceoryx2(sent: &[Odometry]) -> Result<Vec<Odometry>> {
    let prefix = format!("wmrtest{}topic_", std::process::id());
    let ns = Namespace {
        prefix: prefix.clone(),
        root: scratch("iox"),
    };
    let got = {
        let node = ns.node("topic_test").map_err(anyhow::Error::msg)?;
        let rx = Rx::new(&node, &ODOMETRY, 64, true).map_err(anyhow::Error::msg)?;
        let mut tx = Tx::new(&node, &ODOMETRY).map_err(anyhow::Error::msg)?;
        ensure!(rx.fd().is_some(), "the paired event service has a listener");
        let mut bad = odometry(99);
        bad.distance[1] = f64::NAN;
        for m in sent {
            tx.send(*m).map_err(anyhow::Error::msg)?;
        }
        tx.send(bad).map_err(anyhow::Error::msg)?;
        rx.drain_events().map_err(anyhow::Error::msg)?;
        let mut got = Vec::new();
        while let Some(m) = rx.receive().map_err(anyhow::Error::msg)? {
            got.push(m);
        }
        ensure!(rx.rejected() == 1, "the NaN message was not rejected");
        got
    };
    for e in std::fs::read_dir("/dev/shm")?.flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
    let _ = std::fs::remove_dir_all(&ns.root);
    Ok(got)
}

#[test]
fn a_topic_declared_in_one_file_is_carried_recorded_and_replayed() -> Result<()> {
    let sent: Vec<Odometry> = (0..50).map(odometry).collect();
    let received = through_iceoryx2(&sent)?;
    ensure!(received == sent, "iceoryx2 changed the messages");

    // Recorded by the recorder's core, beside the registry's topics, on the sim time base.
    let dir = scratch("log");
    let path = dir.join("odometry.mcap");
    let opts = sim_time_options();
    let cfg = msgs::Config::default();
    let mut log = McapLog::create_with_topics(&path, &cfg, &opts, &[&ODOMETRY])?;
    let spec = log
        .channel_specs()
        .iter()
        .find(|c| c.topic == ODOMETRY.name)
        .cloned();
    // Skip seq 20: the recorder counts the gap on this topic as on any other.
    for m in received.iter().filter(|m| m.header.seq != 20) {
        let t = runlog::record::sim_ns(m.header.sim_time_s);
        log.record(&ODOMETRY, t, m)?;
    }
    log.finish(0, 0)?;

    // The live view advertises it as the file holds it.
    let spec = spec.ok_or_else(|| anyhow::anyhow!("no live channel for test/odometry"))?;
    ensure!(spec.schema_name == "wmrtest.Odometry" && spec.schema_encoding == "protobuf");
    ensure!(spec.schema_data == Odometry::schema_data().as_ref());

    // `replay info`: the channel, its schema, its count, its gap; the registry's channels too.
    let info = runlog::replay::info::info(&path)?;
    let t = info
        .topics
        .iter()
        .find(|t| t.topic == ODOMETRY.name)
        .ok_or_else(|| anyhow::anyhow!("replay info does not list test/odometry"))?;
    ensure!(t.schema == "wmrtest.Odometry", "schema {}", t.schema);
    ensure!(t.messages == 49, "{} messages", t.messages);
    ensure!(info.metadata["drops"][ODOMETRY.name] == "1");
    for name in wire::topics::ALL {
        ensure!(
            info.topics.iter().any(|t| t.topic == *name),
            "{name} missing"
        );
    }

    // The schema in the file is the declared one, with its import, and it describes the bytes.
    let mut schema = None;
    runlog::replay::read::scan(&path, "test", |item| {
        if let runlog::replay::read::Item::Channel(c) = item {
            if c.topic == ODOMETRY.name {
                schema = Some(c.schema_data.clone());
            }
        }
        runlog::replay::read::Flow::Continue
    })?;
    let fds = prost_types::FileDescriptorSet::decode(&schema.unwrap()[..])?;
    let names: Vec<_> = fds.file.iter().map(|f| f.name().to_string()).collect();
    ensure!(names == ["wmr/messages.proto", ODOMETRY_FILE], "{names:?}");

    // `replay export`: flattened along that schema, losslessly.
    let csv_dir = dir.join("csv");
    runlog::replay::export::export_csv(&path, &csv_dir)?;
    let csv = std::fs::read_to_string(csv_dir.join("test__odometry.csv"))?;
    let mut lines = csv.lines();
    let head = lines.next().unwrap_or_default();
    for col in [
        "header.seq",
        "header.sim_time_s",
        "distance_r",
        "distance_l",
        "laps",
    ] {
        ensure!(head.split(',').any(|c| c == col), "no {col} in {head}");
    }
    ensure!(lines.count() == 49);

    // `replay::read_topic`: every recorded message back, bit for bit (-0.0 and subnormals too).
    let (back, outcome) = runlog::replay::read_topic(&path, &ODOMETRY)?;
    ensure!(outcome.complete && outcome.problem.is_none(), "{outcome:?}");
    let want: Vec<_> = sent.iter().filter(|m| m.header.seq != 20).collect();
    ensure!(back.len() == want.len());
    for ((log_time, got), want) in back.iter().zip(want) {
        ensure!(
            format!("{got:?}") == format!("{want:?}"),
            "{got:?} != {want:?}"
        );
        ensure!(got.distance[1].to_bits() == want.distance[1].to_bits());
        ensure!(*log_time == runlog::record::sim_ns(want.header.sim_time_s));
    }
    // Read as another payload type, it is refused by name, not misread.
    ensure!(
        runlog::replay::read_topic(&path, wire::topics::PLANT_STATE)?
            .0
            .is_empty()
    );
    let wrong: Topic<wire::messages::PlantState> = Topic::new("test/odometry", Origin::Plant);
    ensure!(runlog::replay::read_topic(&path, &wrong).is_err());

    // A topic the log has no channel of, or one declared twice, is refused.
    let mut log = McapLog::create(&dir.join("plain.mcap"), &cfg, &opts)?;
    ensure!(log.record(&ODOMETRY, 0, &sent[0]).is_err());
    drop(log);
    ensure!(McapLog::create_with_topics(
        &dir.join("twice.mcap"),
        &cfg,
        &opts,
        &[wire::topics::PLANT_STATE]
    )
    .is_err());
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
