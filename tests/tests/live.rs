//! Issue 10: the live view in Foxglove. A real WebSocket client speaking the Foxglove protocol
//! (written here from the protocol's spec, not with the SDK) connects to `supervisor run
//! --live`, `sim --live` and `replay play --live`, subscribes, and decodes what it gets with the
//! schemas the server advertised (prost-reflect on the advertised FileDescriptorSets); the
//! messages are compared byte for byte with the MCAP log. A viewer that subscribes to everything
//! and then never reads leaves the log exactly as a run without a viewer. No test asserts a
//! wall-clock time: every wait is a watchdog.

use anyhow::{anyhow, bail, ensure, Context, Result};
use base64::Engine as _;
use futures_util::{SinkExt, StreamExt};
use prost_reflect::{DescriptorPool, DynamicMessage, MessageDescriptor, ReflectMessage, Value};
use runlog::replay::read::{scan, Flow, Item};
use stack_tests::live_support::{spawn_live, WATCHDOG};
use stack_tests::stack_support::{describe, one_stack_at_a_time, scratch, supervisor};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::time::Duration;
use tokio::net::TcpStream;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::{MaybeTlsStream, WebSocketStream};

/// The subprotocol the SDK's server speaks (the Foxglove WebSocket protocol v1, under the name
/// the SDK gives it; it refuses the older alias `foxglove.websocket.v1`).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// Every channel a log holds: the registry's bus topics, then the channels the recorder derives
/// (events, the Foxglove topics).
fn topics() -> Vec<&'static str> {
    wire::topics::ALL
        .iter()
        .chain(&runlog::record::DERIVED_TOPICS)
        .copied()
        .collect()
}

/// One advertised channel.
struct Channel {
    id: u64,
    topic: String,
    schema_name: String,
    message: MessageDescriptor,
}

/// A message received on a subscription.
struct Received {
    topic: String,
    log_time: u64,
    payload: Vec<u8>,
    decoded: DynamicMessage,
}

/// What the server sent.
enum Incoming {
    Data(Received),
    PlaybackState {
        status: u8,
        current_time: u64,
        did_seek: bool,
        request_id: String,
    },
    Other,
}

type Ws = WebSocketStream<MaybeTlsStream<TcpStream>>;

struct Viewer {
    ws: Ws,
    server_info: serde_json::Value,
    channels: Vec<Channel>,
    subscriptions: HashMap<u32, usize>,
}

/// The schema of an advertised channel: protobuf schemas travel as base64 FileDescriptorSets.
fn descriptor(c: &serde_json::Value) -> Result<MessageDescriptor> {
    let name = c["schemaName"].as_str().unwrap_or_default();
    ensure!(
        c["schemaEncoding"] == "protobuf" && c["encoding"] == "protobuf",
        "channel {c} is not protobuf"
    );
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(c["schema"].as_str().unwrap_or_default())
        .context("schema is not base64")?;
    let pool = DescriptorPool::decode(&bytes[..]).context("schema is not a FileDescriptorSet")?;
    pool.get_message_by_name(name)
        .ok_or_else(|| anyhow!("the advertised schema does not define {name}"))
}

impl Viewer {
    /// Connects (optionally with a tiny receive buffer: a viewer that will not read) and reads
    /// the serverInfo and the advertisement of every channel of `expect`.
    async fn connect(addr: &str, expect: &[&str], recv_buffer: Option<u32>) -> Result<Viewer> {
        let sock_addr: std::net::SocketAddr = addr.parse()?;
        let socket = tokio::net::TcpSocket::new_v4()?;
        if let Some(b) = recv_buffer {
            socket.set_recv_buffer_size(b)?;
        }
        let stream = socket.connect(sock_addr).await?;
        let mut req = format!("ws://{addr}").into_client_request()?;
        req.headers_mut().insert(
            "sec-websocket-protocol",
            HeaderValue::from_static(SUBPROTOCOL),
        );
        let (ws, resp) =
            tokio_tungstenite::client_async(req, MaybeTlsStream::Plain(stream)).await?;
        ensure!(
            resp.headers()
                .get("sec-websocket-protocol")
                .map(|v| v.as_bytes())
                == Some(SUBPROTOCOL.as_bytes()),
            "the server did not accept {SUBPROTOCOL}: {resp:?}"
        );
        let mut v = Viewer {
            ws,
            server_info: serde_json::Value::Null,
            channels: Vec::new(),
            subscriptions: HashMap::new(),
        };
        let want: BTreeSet<&str> = expect.iter().copied().collect();
        while v.server_info.is_null()
            || !want
                .iter()
                .all(|t| v.channels.iter().any(|c| c.topic == *t))
        {
            let Message::Text(t) = v.frame().await? else {
                continue;
            };
            let j: serde_json::Value = serde_json::from_str(&t)?;
            match j["op"].as_str() {
                Some("serverInfo") => v.server_info = j,
                Some("advertise") => {
                    for c in j["channels"].as_array().into_iter().flatten() {
                        v.channels.push(Channel {
                            id: c["id"].as_u64().context("channel id")?,
                            topic: c["topic"].as_str().unwrap_or_default().into(),
                            schema_name: c["schemaName"].as_str().unwrap_or_default().into(),
                            message: descriptor(c)?,
                        });
                    }
                }
                _ => {}
            }
        }
        Ok(v)
    }

    async fn frame(&mut self) -> Result<Message> {
        match tokio::time::timeout(WATCHDOG, self.ws.next()).await {
            Ok(Some(m)) => Ok(m?),
            Ok(None) => bail!("the server closed the connection"),
            Err(_) => bail!("nothing from the server for {WATCHDOG:?}"),
        }
    }

    fn topics(&self) -> BTreeSet<String> {
        self.channels.iter().map(|c| c.topic.clone()).collect()
    }

    async fn subscribe(&mut self, topics: &[&str]) -> Result<()> {
        let mut subs = Vec::new();
        for t in topics {
            let i = self
                .channels
                .iter()
                .position(|c| c.topic == *t)
                .ok_or_else(|| anyhow!("{t} is not advertised"))?;
            let id = self.subscriptions.len() as u32 + 1;
            self.subscriptions.insert(id, i);
            subs.push(serde_json::json!({"id": id, "channelId": self.channels[i].id}));
        }
        let msg = serde_json::json!({"op": "subscribe", "subscriptions": subs});
        self.ws.send(Message::Text(msg.to_string().into())).await?;
        Ok(())
    }

    /// A playback control request (binary opcode 3): play or pause, speed, optional seek.
    async fn playback(&mut self, play: bool, seek: Option<u64>, id: &str) -> Result<()> {
        let mut b = vec![3u8, if play { 0 } else { 1 }];
        b.extend_from_slice(&1.0f32.to_le_bytes());
        b.push(seek.is_some() as u8);
        b.extend_from_slice(&seek.unwrap_or(0).to_le_bytes());
        b.extend_from_slice(&(id.len() as u32).to_le_bytes());
        b.extend_from_slice(id.as_bytes());
        self.ws.send(Message::Binary(b.into())).await?;
        Ok(())
    }

    async fn next(&mut self) -> Result<Incoming> {
        let Message::Binary(b) = self.frame().await? else {
            return Ok(Incoming::Other);
        };
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
        let u64_at = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
        match b.first() {
            // MessageData: subscription id u32, log time u64, payload.
            Some(1) => {
                ensure!(b.len() >= 13, "short message data");
                let sub = u32_at(1);
                let c = &self.channels[*self.subscriptions.get(&sub).context("unknown sub")?];
                let payload = b[13..].to_vec();
                let decoded = DynamicMessage::decode(c.message.clone(), &payload[..])
                    .with_context(|| format!("{} does not decode as {}", c.topic, c.schema_name))?;
                Ok(Incoming::Data(Received {
                    topic: c.topic.clone(),
                    log_time: u64_at(5),
                    payload,
                    decoded,
                }))
            }
            // PlaybackState: status u8, current time u64, speed f32, did seek u8, request id.
            Some(5) => {
                ensure!(b.len() >= 19, "short playback state");
                let n = u32_at(15) as usize;
                Ok(Incoming::PlaybackState {
                    status: b[1],
                    current_time: u64_at(2),
                    did_seek: b[14] != 0,
                    request_id: String::from_utf8_lossy(&b[19..19 + n]).into_owned(),
                })
            }
            _ => Ok(Incoming::Other),
        }
    }

    /// Receives until every topic of `topics` has at least `n` messages.
    async fn collect(&mut self, topics: &[&str], n: usize) -> Result<Vec<Received>> {
        let mut got = Vec::new();
        let mut count: BTreeMap<String, usize> = BTreeMap::new();
        while topics
            .iter()
            .any(|t| count.get(*t).copied().unwrap_or(0) < n)
        {
            if let Incoming::Data(r) = self.next().await? {
                *count.entry(r.topic.clone()).or_default() += 1;
                got.push(r);
            }
        }
        Ok(got)
    }
}

fn field(m: &DynamicMessage, path: &str) -> Value {
    let mut cur = m.clone();
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let v = cur
            .get_field_by_name(p)
            .unwrap_or_else(|| panic!("no field {p} in {}", cur.descriptor().full_name()))
            .into_owned();
        if i + 1 == parts.len() {
            return v;
        }
        cur = match v {
            Value::Message(m) => m,
            other => panic!("{p} is not a message: {other:?}"),
        };
    }
    unreachable!()
}

fn f64_of(m: &DynamicMessage, path: &str) -> f64 {
    match field(m, path) {
        Value::F64(x) => x,
        other => panic!("{path}: {other:?}"),
    }
}

/// Every message of a log: (topic, log time) → payloads; and each topic's schema name.
type LogIndex = (
    HashMap<(String, u64), Vec<Vec<u8>>>,
    BTreeMap<String, String>,
);

fn index_log(path: &Path) -> Result<LogIndex> {
    let mut msgs: HashMap<(String, u64), Vec<Vec<u8>>> = HashMap::new();
    let mut schemas = BTreeMap::new();
    let outcome = scan(path, "index", |item| {
        match item {
            Item::Channel(c) => {
                schemas.insert(c.topic.clone(), c.schema_name.clone());
            }
            Item::Message {
                channel,
                header,
                data,
            } => msgs
                .entry((channel.topic.clone(), header.log_time))
                .or_default()
                .push(data.to_vec()),
            _ => {}
        }
        Flow::Continue
    })?;
    ensure!(
        outcome.complete,
        "{}: {:?}",
        path.display(),
        outcome.problem
    );
    Ok((msgs, schemas))
}

fn topic_counts(path: &Path) -> Result<BTreeMap<String, u64>> {
    let mut counts = BTreeMap::new();
    scan(path, "count", |item| {
        match item {
            Item::Channel(c) => {
                counts.entry(c.topic.clone()).or_insert(0);
            }
            Item::Message { channel, .. } => *counts.entry(channel.topic.clone()).or_insert(0) += 1,
            _ => {}
        }
        Flow::Continue
    })?;
    Ok(counts)
}

fn drops(path: &Path) -> Result<BTreeMap<String, String>> {
    let info = runlog::replay::info::info(path)?;
    Ok(info
        .metadata
        .get(runlog::record::META_DROPS)
        .cloned()
        .unwrap_or_default())
}

/// The received messages are the logged ones, byte for byte, with the same log times; the
/// advertised channels are the log's, with the same schemas.
fn same_as_log(viewer: &Viewer, got: &[Received], log: &Path) -> Result<()> {
    let (msgs, schemas) = index_log(log)?;
    let advertised: BTreeMap<String, String> = viewer
        .channels
        .iter()
        .map(|c| (c.topic.clone(), c.schema_name.clone()))
        .collect();
    ensure!(
        advertised == schemas,
        "advertised {advertised:?}\nlog {schemas:?}"
    );
    for r in got {
        let logged = msgs
            .get(&(r.topic.clone(), r.log_time))
            .ok_or_else(|| anyhow!("{} at {} is not in the log", r.topic, r.log_time))?;
        ensure!(
            logged.contains(&r.payload),
            "{} at {}: the bytes differ from the log",
            r.topic,
            r.log_time
        );
    }
    Ok(())
}

/// What every decoded message must show: the pose topics agree with plant/state at the same
/// log time; the scene holds the robot at that pose.
fn check_decoded(got: &[Received]) -> Result<()> {
    let states: HashMap<u64, &DynamicMessage> = got
        .iter()
        .filter(|r| r.topic == "plant/state")
        .map(|r| (r.log_time, &r.decoded))
        .collect();
    let mut matched = BTreeMap::new();
    let mut last_seq = None;
    for r in got {
        let m = &r.decoded;
        match r.topic.as_str() {
            "plant/state" => {
                let Value::U64(seq) = field(m, "header.seq") else {
                    bail!("header.seq")
                };
                if let Some(prev) = last_seq {
                    ensure!(seq > prev, "plant/state seq {seq} after {prev}");
                }
                last_seq = Some(seq);
                ensure!(f64_of(m, "x").is_finite() && f64_of(m, "wheel_speed_r").is_finite());
            }
            "/tf" => {
                ensure!(field(m, "parent_frame_id") == Value::String("world".into()));
                ensure!(field(m, "child_frame_id") == Value::String("robot".into()));
                if let Some(s) = states.get(&r.log_time) {
                    ensure!(f64_of(m, "translation.x") == f64_of(s, "x"));
                    ensure!(f64_of(m, "translation.y") == f64_of(s, "y"));
                    *matched.entry("/tf").or_insert(0) += 1;
                }
            }
            "/robot/pose" => {
                ensure!(field(m, "frame_id") == Value::String("world".into()));
                if let Some(s) = states.get(&r.log_time) {
                    ensure!(f64_of(m, "pose.position.x") == f64_of(s, "x"));
                    *matched.entry("/robot/pose").or_insert(0) += 1;
                }
            }
            "/scene" => {
                let Value::List(entities) = field(m, "entities") else {
                    bail!("entities")
                };
                let ids: Vec<String> = entities
                    .iter()
                    .map(|e| match e {
                        Value::Message(e) => match field(e, "id") {
                            Value::String(s) => s,
                            _ => String::new(),
                        },
                        _ => String::new(),
                    })
                    .collect();
                ensure!(
                    ids == [
                        "robot",
                        "reference_path",
                        "desired_point",
                        "lookahead_point"
                    ],
                    "{ids:?}"
                );
                let Value::Message(robot) = &entities[0] else {
                    bail!("robot")
                };
                let Value::List(wheels) = field(robot, "cylinders") else {
                    bail!("cylinders")
                };
                ensure!(wheels.len() == 2);
                // The wheels straddle M = the pose of plant/state at the same log time, ±b.
                if let Some(s) = states.get(&r.log_time) {
                    let mid: Vec<(f64, f64)> = wheels
                        .iter()
                        .map(|w| match w {
                            Value::Message(w) => {
                                (f64_of(w, "pose.position.x"), f64_of(w, "pose.position.y"))
                            }
                            _ => (f64::NAN, f64::NAN),
                        })
                        .collect();
                    let (cx, cy) = ((mid[0].0 + mid[1].0) / 2.0, (mid[0].1 + mid[1].1) / 2.0);
                    ensure!(
                        (cx - f64_of(s, "x")).abs() < 1e-9 && (cy - f64_of(s, "y")).abs() < 1e-9
                    );
                    let track = (mid[0].0 - mid[1].0).hypot(mid[0].1 - mid[1].1);
                    ensure!((track - 0.6).abs() < 1e-9, "track {track}");
                    *matched.entry("/scene").or_insert(0) += 1;
                }
            }
            _ => {}
        }
    }
    for t in ["/tf", "/robot/pose"] {
        ensure!(
            matched.get(t).copied().unwrap_or(0) > 0,
            "no {t} message met a plant/state of the same log time: {matched:?}"
        );
    }
    Ok(())
}

fn runtime() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("tokio runtime")
}

/// `supervisor ARGS… --live 127.0.0.1:0`, which must succeed, watched by a viewer that
/// subscribes to `wanted` and collects `n` messages of each: the viewer, what it got and the
/// command's stderr.
fn watched_live(
    args: &[&str],
    wanted: &[&str],
    n: usize,
) -> Result<(Viewer, Vec<Received>, String)> {
    let (bg, addr) = spawn_live(args);
    let (viewer, got) = runtime().block_on(async {
        let mut v = Viewer::connect(&addr, &topics(), None).await?;
        v.subscribe(wanted).await?;
        let got = v.collect(wanted, n).await?;
        Ok::<_, anyhow::Error>((v, got))
    })?;
    let (o, stderr) = bg.finish();
    ensure!(o.status.success(), "{}\n{stderr}", describe(&o));
    Ok((viewer, got, stderr))
}

/// `supervisor run --live 127.0.0.1:0` serves every channel it records, with its schemas; a
/// viewer gets /tf, /robot/pose, plant/state and /scene, decodes them with the advertised
/// schemas, and they are the log's messages byte for byte.
#[test]
fn run_live_serves_what_it_records() -> Result<()> {
    let _one = one_stack_at_a_time();
    let dir = scratch("live-run");
    let log = dir.join("run.mcap");
    let (viewer, got, stderr) = watched_live(
        &[
            "run",
            "--json",
            "--duration",
            "4",
            "--out",
            log.to_str().unwrap(),
        ],
        &["/tf", "/robot/pose", "plant/state", "/scene"],
        30,
    )?;
    ensure!(
        viewer.topics() == topics().iter().map(|t| t.to_string()).collect(),
        "advertised {:?}",
        viewer.topics()
    );
    // And those are the channels of the log itself, not only the registry's list of them.
    let logged: BTreeSet<String> = topic_counts(&log)?.into_keys().collect();
    ensure!(viewer.topics() == logged, "logged {logged:?}");
    check_decoded(&got)?;
    same_as_log(&viewer, &got, &log)?;
    ensure!(drops(&log)?[runlog::record::QUEUE_FULL_KEY] == "0");
    ensure!(
        stderr.contains("live: ") && stderr.contains("messages forwarded to viewers"),
        "{stderr}"
    );
    Ok(())
}

/// A viewer that subscribes to every channel and then never reads (a tiny receive buffer,
/// never polled) costs the log nothing: every message the loops published is recorded (no
/// sequence gap on any bus topic, nothing dropped by the recorder's queue, all 20 000 plant
/// states and their derived poses); and the viewer really was too slow: once the server is
/// gone it can read back only what the sockets' buffers held, far fewer messages than were
/// recorded (the server dropped the rest for it).
#[test]
fn a_viewer_that_never_reads_costs_the_log_nothing() -> Result<()> {
    let _one = one_stack_at_a_time();
    let dir = scratch("live-stalled");
    let log = dir.join("watched.mcap");
    let (bg, addr) = spawn_live(&[
        "run",
        "--json",
        "--duration",
        "20",
        "--out",
        log.to_str().unwrap(),
    ]);
    let rt = runtime();
    let mut viewer = rt.block_on(async {
        let mut v = Viewer::connect(&addr, &topics(), Some(4096)).await?;
        v.subscribe(&topics()).await?;
        Ok::<_, anyhow::Error>(v)
    })?;
    // The viewer now never reads while the stack runs.
    let (o, stderr) = bg.finish();
    ensure!(o.status.success(), "{}\n{stderr}", describe(&o));

    let counts = topic_counts(&log)?;
    let d = drops(&log)?;
    for (k, v) in &d {
        ensure!(v == "0", "{k} = {v}: the recorder lost messages\n{d:?}");
    }
    ensure!(d.contains_key(runlog::record::QUEUE_FULL_KEY), "{d:?}");
    ensure!(counts["plant/state"] == 20_000, "{counts:?}");
    ensure!(
        counts["/tf"] == 2000 && counts["/robot/pose"] == 2000,
        "{counts:?}"
    );
    ensure!(
        counts["/scene"] == counts["outer/status"].div_ceil(5),
        "{counts:?}"
    );
    // What the stalled viewer can still read (the server is gone): far from everything.
    let recorded: u64 = counts.values().sum();
    let received = rt.block_on(async {
        let mut n = 0u64;
        while let Ok(Some(Ok(m))) =
            tokio::time::timeout(Duration::from_secs(2), viewer.ws.next()).await
        {
            if matches!(&m, Message::Binary(b) if b.first() == Some(&1)) {
                n += 1;
            }
        }
        n
    });
    eprintln!("stalled viewer: read back {received} of {recorded} recorded messages");
    ensure!(
        received * 2 < recorded,
        "the stalled viewer got {received} of {recorded} messages: it was not slow"
    );
    Ok(())
}

/// `replay play FILE --live` streams the log's channels with their schemas and bytes; the
/// app's pause and seek (the SDK's playback control) act on the player.
#[test]
fn replay_play_live_streams_the_log_and_obeys_pause_and_seek() -> Result<()> {
    let dir = scratch("live-replay");
    let log = dir.join("sim.mcap");
    let o = supervisor()
        .args(["sim", "--duration", "8", "--out", log.to_str().unwrap()])
        .output()?;
    ensure!(o.status.success(), "{}", describe(&o));
    let (bg, addr) = spawn_live(&[
        "replay",
        "play",
        log.to_str().unwrap(),
        "--namespace",
        "live-test",
    ]);
    let wanted = ["/tf", "/robot/pose", "plant/state"];
    let (viewer, got, end_ns) = runtime().block_on(async {
        let mut v = Viewer::connect(&addr, &topics(), None).await?;
        let info = &v.server_info;
        let caps: Vec<&str> = info["capabilities"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| c.as_str())
            .collect();
        ensure!(
            caps.contains(&"playbackControl") && caps.contains(&"time"),
            "{info}"
        );
        let ts = |k: &str| {
            info[k]["sec"].as_u64().unwrap_or(0) * 1_000_000_000
                + info[k]["nsec"].as_u64().unwrap_or(0)
        };
        let (start_ns, end_ns) = (ts("dataStartTime"), ts("dataEndTime"));
        ensure!(end_ns > start_ns + 7_000_000_000, "{info}");
        v.subscribe(&wanted).await?;
        let mut got = v.collect(&wanted, 20).await?;

        // Pause: the player answers with its state, paused.
        v.playback(false, None, "pause-1").await?;
        let paused_at = loop {
            match v.next().await? {
                Incoming::PlaybackState {
                    status,
                    current_time,
                    request_id,
                    ..
                } if request_id == "pause-1" => {
                    ensure!(status == 1, "status {status} after pause");
                    break current_time;
                }
                Incoming::Data(r) => got.push(r),
                _ => {}
            }
        };
        // Seek 2 s before the end (well after where it paused) and play.
        let target = end_ns - 2_000_000_000;
        ensure!(target > paused_at + 1_000_000_000, "paused at {paused_at}");
        v.playback(true, Some(target), "seek-1").await?;
        let mut answered = false;
        let first_after = loop {
            match v.next().await? {
                Incoming::PlaybackState {
                    status,
                    did_seek,
                    current_time,
                    request_id,
                } if request_id == "seek-1" => {
                    ensure!(
                        status == 0 && did_seek,
                        "status {status}, did_seek {did_seek}"
                    );
                    ensure!(
                        current_time >= target,
                        "at {current_time} after seeking to {target}"
                    );
                    answered = true;
                }
                Incoming::Data(r) if r.topic == "plant/state" => {
                    // Nothing between the pause and the seek target is ever played.
                    ensure!(
                        r.log_time <= paused_at + 100_000_000 || r.log_time >= target,
                        "played {} (paused at {paused_at}, seek to {target})",
                        r.log_time
                    );
                    let t = r.log_time;
                    got.push(r);
                    if answered && t >= target {
                        break t;
                    }
                }
                Incoming::Data(r) => got.push(r),
                _ => {}
            }
        };
        ensure!(
            first_after < target + 500_000_000,
            "the first state after the seek is at {first_after}, target {target}"
        );
        Ok::<_, anyhow::Error>((v, got, end_ns))
    })?;
    ensure!(end_ns > 0);
    check_decoded(&got)?;
    same_as_log(&viewer, &got, &log)?;
    bg.signal_self("-INT");
    let (o, stderr) = bg.finish();
    ensure!(o.status.success(), "{}\n{stderr}", describe(&o));
    ensure!(
        String::from_utf8_lossy(&o.stdout).contains("played "),
        "{}",
        describe(&o)
    );
    Ok(())
}

/// `supervisor sim --out … --live` (paced at real time by default) serves the same channels,
/// and its scene holds the robot at the pose of plant/state.
#[test]
fn sim_live_serves_the_scene() -> Result<()> {
    let dir = scratch("live-sim");
    let log = dir.join("sim.mcap");
    let (viewer, got, _) = watched_live(
        &["sim", "--duration", "3", "--out", log.to_str().unwrap()],
        &["plant/state", "/scene", "/tf", "/robot/pose"],
        10,
    )?;
    check_decoded(&got)?;
    ensure!(
        got.iter().any(|r| r.topic == "/scene"),
        "no scene message received"
    );
    same_as_log(&viewer, &got, &log)?;
    Ok(())
}

/// A bad `--live` address is one line and exit code 2, before anything runs; so is one the
/// server cannot listen on.
#[test]
fn bad_live_addresses_are_usage_errors() -> Result<()> {
    let dir = scratch("live-bad");
    let out = dir.join("x.mcap");
    let taken = std::net::TcpListener::bind("127.0.0.1:0")?;
    let busy = taken.local_addr()?.to_string();
    for (args, says) in [
        (
            vec!["run", "--live", "robot.local:8765"],
            "not an IP address",
        ),
        (vec!["run", "--live", "127.0.0.1"], "no port"),
        (
            vec![
                "sim",
                "--out",
                out.to_str().unwrap(),
                "--live",
                "127.0.0.1:70000",
            ],
            "port",
        ),
        (
            vec!["sim", "--out", out.to_str().unwrap(), "--live", &busy],
            "cannot listen on",
        ),
        (
            vec!["replay", "play", out.to_str().unwrap(), "--live", "nowhere"],
            "no port",
        ),
        // A run's namespace form: `run`'s stale-run cleaner would take it for a dead run.
        (
            vec![
                "replay",
                "play",
                out.to_str().unwrap(),
                "--namespace",
                "wmr12x34",
            ],
            "has the form of a `supervisor run` namespace",
        ),
    ] {
        let o = supervisor().args(&args).output()?;
        let err = String::from_utf8_lossy(&o.stderr);
        ensure!(o.status.code() == Some(2), "{args:?}: {}", describe(&o));
        ensure!(
            err.trim().lines().count() == 1 && err.contains(says),
            "{args:?}: {err}"
        );
    }
    drop(taken);
    Ok(())
}
