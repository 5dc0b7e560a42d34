//! Issue 35 (item 6): the live server also admits viewers of the protocol's older name,
//! `foxglove.websocket.v1` (Lichtblick before 1.x, `@foxglove/ws-protocol` < 0.8). A client
//! written here from the protocol's spec asks for that subprotocol only, is answered with it,
//! gets the server's info and the advertisement of the bus topics, subscribes to *plant/state*
//! and receives its messages (binary opcode 1 with its subscription id). Every wait is a
//! watchdog, never a pass criterion.

use anyhow::{bail, ensure, Context, Result};
use futures_util::{SinkExt, StreamExt};
use stack_tests::live_support::{spawn_live, WATCHDOG};
use stack_tests::stack_support::{describe, scratch};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::http::HeaderValue;
use tokio_tungstenite::tungstenite::Message;

const LEGACY: &str = "foxglove.websocket.v1";

#[test]
fn a_legacy_client_is_admitted_and_served() -> Result<()> {
    let dir = scratch("live-legacy");
    let log = dir.join("sim.mcap");
    let (bg, addr) = spawn_live(&["sim", "--duration", "3", "--out", log.to_str().unwrap()]);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let (protocol, topics, states) = rt.block_on(async {
        let mut req = format!("ws://{addr}").into_client_request()?;
        req.headers_mut()
            .insert("sec-websocket-protocol", HeaderValue::from_static(LEGACY));
        let (mut ws, resp) = tokio::time::timeout(WATCHDOG, tokio_tungstenite::connect_async(req))
            .await
            .context("the handshake hung")??;
        let protocol = resp
            .headers()
            .get("sec-websocket-protocol")
            .map(|v| v.to_str().unwrap_or_default().to_string());
        let mut topics = Vec::new();
        let mut states = 0u32;
        let mut subscribed = false;
        while states < 10 {
            let m = match tokio::time::timeout(WATCHDOG, ws.next()).await {
                Ok(Some(m)) => m?,
                Ok(None) => bail!("the server closed after {states} states"),
                Err(_) => bail!("nothing from the server for {WATCHDOG:?}"),
            };
            match m {
                Message::Text(t) => {
                    let j: serde_json::Value = serde_json::from_str(&t)?;
                    if j["op"] != "advertise" {
                        continue;
                    }
                    for c in j["channels"].as_array().into_iter().flatten() {
                        let topic = c["topic"].as_str().unwrap_or_default().to_string();
                        if topic == "plant/state" && !subscribed {
                            let sub = serde_json::json!({"op": "subscribe",
                                "subscriptions": [{"id": 7, "channelId": c["id"]}]});
                            ws.send(Message::Text(sub.to_string().into())).await?;
                            subscribed = true;
                        }
                        topics.push(topic);
                    }
                }
                // Opcode 1, message data: subscription id (u32 LE), log time, payload.
                Message::Binary(b) if b.len() > 13 && b[0] == 1 => {
                    ensure!(
                        b[1..5] == 7u32.to_le_bytes(),
                        "subscription id {:?}",
                        &b[1..5]
                    );
                    states += 1;
                }
                _ => {}
            }
        }
        Ok::<_, anyhow::Error>((protocol, topics, states))
    })?;
    let (o, stderr) = bg.finish();
    ensure!(o.status.success(), "{}\n{stderr}", describe(&o));
    ensure!(
        protocol.as_deref() == Some(LEGACY),
        "answered with {protocol:?}"
    );
    for t in [
        "plant/state",
        "inner/torque",
        "outer/velocity_ref",
        "/scene",
    ] {
        ensure!(
            topics.iter().any(|x| x == t),
            "{t} not advertised: {topics:?}"
        );
    }
    ensure!(states == 10);
    Ok(())
}
