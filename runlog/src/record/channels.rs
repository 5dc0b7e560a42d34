//! The channels of a log: every topic it records (the registry's, [`wire::topics::RECORDED`],
//! and any the caller declares beside them) and the derived ones, each registered once with its
//! protobuf schema, and the spec of each kept for the live server.

use super::{RecordError, DERIVED_TOPICS};
use crate::live::ChannelSpec;
use crate::proto::{self, fg, wmr};
use crate::scene::SCENE_TOPIC;
use mcap::Writer;
use prost::Name as _;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// The channel ids of a log, and the spec of every channel.
pub(super) struct Channels {
    pub(super) bus: BTreeMap<&'static str, u16>,
    pub(super) events: u16,
    pub(super) tf: u16,
    pub(super) robot_pose: u16,
    pub(super) reference_pose: u16,
    pub(super) scene: u16,
    pub(super) specs: Vec<ChannelSpec>,
}

/// Registers every channel of the log on `w` (the file `path`): `topics` first, in their order
/// (a name given twice is an error), then the derived ones.
pub(super) fn register(
    w: &mut Writer<BufWriter<File>>,
    path: &Path,
    topics: &[&'static dyn wire::AnyTopic],
) -> Result<Channels, RecordError> {
    let werr = |source| RecordError::Write {
        path: path.to_path_buf(),
        source,
    };
    // Every channel, registered once, with its spec kept for the live server.
    let mut specs = Vec::new();
    let mut channel =
        |w: &mut Writer<BufWriter<File>>, topic: &str, schema_name: &str, data: Option<Vec<u8>>| {
            let data = data.ok_or_else(|| RecordError::Schema(schema_name.into()))?;
            let sid = w.add_schema(schema_name, "protobuf", &data).map_err(werr)?;
            let id = w
                .add_channel(sid, topic, "protobuf", &BTreeMap::new())
                .map_err(werr)?;
            specs.push(ChannelSpec {
                id,
                topic: topic.into(),
                message_encoding: "protobuf".into(),
                schema_name: schema_name.into(),
                schema_encoding: "protobuf".into(),
                schema_data: data,
            });
            Ok::<u16, RecordError>(id)
        };
    let mut bus_channels = BTreeMap::new();
    for t in topics {
        let data = Some(t.schema_data().into_owned()).filter(|d| !d.is_empty());
        let id = channel(w, t.name(), t.schema_name(), data)?;
        if bus_channels.insert(t.name(), id).is_some() || DERIVED_TOPICS.contains(&t.name()) {
            return Err(RecordError::DuplicateTopic(t.name().into()));
        }
    }
    let mut derived = |w: &mut Writer<BufWriter<File>>, topic: &str, schema_name: &str| {
        channel(w, topic, schema_name, proto::schema_for(schema_name))
    };
    let events_ch = derived(w, proto::EVENTS_TOPIC, &wmr::SupervisorEvent::full_name())?;
    let tf_ch = derived(
        w,
        proto::TF_TOPIC,
        &proto::well_known_name::<fg::FrameTransform>(),
    )?;
    let pose = proto::well_known_name::<fg::PoseInFrame>();
    let robot_pose_ch = derived(w, proto::ROBOT_POSE_TOPIC, &pose)?;
    let reference_pose_ch = derived(w, proto::REFERENCE_POSE_TOPIC, &pose)?;
    let scene_ch = derived(w, SCENE_TOPIC, &proto::well_known_name::<fg::SceneUpdate>())?;
    Ok(Channels {
        bus: bus_channels,
        events: events_ch,
        tf: tf_ch,
        robot_pose: robot_pose_ch,
        reference_pose: reference_pose_ch,
        scene: scene_ch,
        specs,
    })
}
