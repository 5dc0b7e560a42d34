//! The channels of a log: every bus topic and the derived ones, each registered once with its
//! protobuf schema, and the spec of each kept for the live server.

use super::RecordError;
use crate::live::ChannelSpec;
use crate::proto::{self, fg, wmr};
use crate::scene::SCENE_TOPIC;
use mcap::Writer;
use msgs::topics;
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

/// Registers every channel of the log on `w` (the file `path`), bus topics first.
pub(super) fn register(
    w: &mut Writer<BufWriter<File>>,
    path: &Path,
) -> Result<Channels, RecordError> {
    let werr = |source| RecordError::Write {
        path: path.to_path_buf(),
        source,
    };
    // Every channel, registered once, with its spec kept for the live server.
    let mut specs = Vec::new();
    let mut channel = |w: &mut Writer<BufWriter<File>>, topic: &str, schema_name: &str| {
        let data = proto::schema_for(schema_name)
            .ok_or_else(|| RecordError::Schema(schema_name.into()))?;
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
    for topic in topics::ALL {
        let name =
            proto::schema_name_of_topic(topic).ok_or_else(|| RecordError::Schema(topic.into()))?;
        bus_channels.insert(topic, channel(w, topic, name)?);
    }
    let events_ch = channel(w, proto::EVENTS_TOPIC, &wmr::SupervisorEvent::full_name())?;
    let tf_ch = channel(
        w,
        proto::TF_TOPIC,
        &proto::well_known_name::<fg::FrameTransform>(),
    )?;
    let pose = proto::well_known_name::<fg::PoseInFrame>();
    let robot_pose_ch = channel(w, proto::ROBOT_POSE_TOPIC, &pose)?;
    let reference_pose_ch = channel(w, proto::REFERENCE_POSE_TOPIC, &pose)?;
    let scene_ch = channel(w, SCENE_TOPIC, &proto::well_known_name::<fg::SceneUpdate>())?;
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
