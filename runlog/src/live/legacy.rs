//! The live server's front door: it also admits viewers of the older `foxglove.websocket.v1`
//! subprotocol.
//!
//! The Foxglove SDK's server negotiates only `foxglove.sdk.v1` (and `v1.1`), the same Foxglove
//! WebSocket protocol v1 under the name the SDK gives it; clients from before the SDK
//! (Lichtblick before 1.x, `@foxglove/ws-protocol` < 0.8, custom tools) ask for
//! `foxglove.websocket.v1` and are refused. The front listens on the user's address and
//! relays every connection to the SDK's server on a loopback port. Only the HTTP upgrade is
//! touched: a request that offers `foxglove.websocket.v1` and not `foxglove.sdk.v1` is
//! forwarded offering `foxglove.sdk.v1`, and the server's `Sec-WebSocket-Protocol` answer is
//! turned back into `foxglove.websocket.v1`, so the client sees the protocol it asked for.
//! After the upgrade the bytes pass through unchanged (the frames and messages are the same
//! protocol v1). The handshake's `Sec-WebSocket-Accept` depends on the key only, not on the
//! subprotocol, so the rewrite keeps it valid.
//!
//! A slow viewer stays the SDK's business: the relay's buffers are small
//! ([`RELAY_BUFFER`], [`BACKEND_RECV_BUFFER`]), so its per-viewer queue still fills and drops
//! the oldest messages of a viewer that does not read.

use std::net::SocketAddr;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpSocket, TcpStream};

/// The subprotocol the SDK negotiates.
pub const SDK_SUBPROTOCOL: &str = "foxglove.sdk.v1";
/// The older name of the same protocol, which the front also admits.
pub const LEGACY_SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The longest HTTP upgrade head the front reads, bytes (a browser's is well under 2 KiB).
const MAX_HEAD: usize = 16 * 1024;
/// The relay's copy buffer in each direction, bytes.
pub const RELAY_BUFFER: usize = 16 * 1024;
/// Receive buffer of the relay's connection to the SDK's server, bytes.
pub const BACKEND_RECV_BUFFER: u32 = 64 * 1024;

/// What the front did to an upgrade request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rewritten {
    /// The head to forward.
    pub head: Vec<u8>,
    /// The client asked for the legacy name only: answer with it.
    pub legacy: bool,
}

/// The upgrade request `head` (through its blank line) as the SDK's server must see it: the
/// `Sec-WebSocket-Protocol` offer with `foxglove.websocket.v1` replaced by `foxglove.sdk.v1`
/// when the client offers the legacy name and not the SDK's; any other head unchanged.
pub fn rewrite_request(head: &[u8]) -> Rewritten {
    let text = String::from_utf8_lossy(head);
    let mut legacy = false;
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive("\r\n") {
        match protocol_header(line) {
            Some(value) => {
                let offers: Vec<&str> = value.split(',').map(str::trim).collect();
                if offers.contains(&LEGACY_SUBPROTOCOL) && !offers.contains(&SDK_SUBPROTOCOL) {
                    legacy = true;
                    let new: Vec<&str> = offers
                        .iter()
                        .map(|o| {
                            if *o == LEGACY_SUBPROTOCOL {
                                SDK_SUBPROTOCOL
                            } else {
                                o
                            }
                        })
                        .collect();
                    out.push_str("Sec-WebSocket-Protocol: ");
                    out.push_str(&new.join(", "));
                    out.push_str("\r\n");
                } else {
                    out.push_str(line);
                }
            }
            None => out.push_str(line),
        }
    }
    if !legacy {
        return Rewritten {
            head: head.to_vec(),
            legacy,
        };
    }
    Rewritten {
        head: out.into_bytes(),
        legacy,
    }
}

/// The server's answer `head` as a legacy client must see it: its `Sec-WebSocket-Protocol:
/// foxglove.sdk.v1` named `foxglove.websocket.v1`.
pub fn rewrite_response(head: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(head);
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive("\r\n") {
        match protocol_header(line) {
            Some(v) if v.trim() == SDK_SUBPROTOCOL => {
                out.push_str("Sec-WebSocket-Protocol: ");
                out.push_str(LEGACY_SUBPROTOCOL);
                out.push_str("\r\n");
            }
            _ => out.push_str(line),
        }
    }
    out.into_bytes()
}

/// The value of a `Sec-WebSocket-Protocol` header line (names are case-insensitive).
fn protocol_header(line: &str) -> Option<&str> {
    let (name, value) = line.split_once(':')?;
    name.trim()
        .eq_ignore_ascii_case("sec-websocket-protocol")
        .then(|| value.trim_end_matches("\r\n").trim())
}

/// Reads from `s` through the end of an HTTP head (the blank line). Returns the head and
/// whatever came after it in the same reads; `None` when the peer closed first or the head is
/// longer than [`MAX_HEAD`].
async fn read_head(s: &mut TcpStream) -> std::io::Result<Option<(Vec<u8>, Vec<u8>)>> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let rest = buf.split_off(end + 4);
            return Ok(Some((buf, rest)));
        }
        if buf.len() > MAX_HEAD {
            return Ok(None);
        }
        let n = s.read(&mut chunk).await?;
        if n == 0 {
            return Ok(None);
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

/// One viewer's connection: the upgrade rewritten where it must be, then the bytes relayed
/// both ways until either side closes.
async fn relay(mut client: TcpStream, backend: SocketAddr) -> std::io::Result<()> {
    client.set_nodelay(true)?;
    let Some((head, rest)) = read_head(&mut client).await? else {
        return Ok(());
    };
    let req = rewrite_request(&head);
    let socket = match backend {
        SocketAddr::V4(_) => TcpSocket::new_v4()?,
        SocketAddr::V6(_) => TcpSocket::new_v6()?,
    };
    socket.set_recv_buffer_size(BACKEND_RECV_BUFFER)?;
    let mut server = socket.connect(backend).await?;
    server.set_nodelay(true)?;
    server.write_all(&req.head).await?;
    server.write_all(&rest).await?;
    let Some((answer, after)) = read_head(&mut server).await? else {
        return Ok(());
    };
    let answer = if req.legacy {
        rewrite_response(&answer)
    } else {
        answer
    };
    client.write_all(&answer).await?;
    client.write_all(&after).await?;
    tokio::io::copy_bidirectional_with_sizes(&mut client, &mut server, RELAY_BUFFER, RELAY_BUFFER)
        .await?;
    Ok(())
}

/// Accepts viewers on `listener` and relays each to the SDK's server at `backend`, forever
/// (the task ends with the runtime).
pub async fn serve(listener: TcpListener, backend: SocketAddr) {
    loop {
        let Ok((client, _)) = listener.accept().await else {
            continue;
        };
        tokio::spawn(async move {
            // A viewer that goes away mid-handshake or mid-stream ends only its own relay.
            let _ = relay(client, backend).await;
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KEY: &str = "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n";

    fn request(protocol_line: &str) -> Vec<u8> {
        format!("GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n{KEY}{protocol_line}\r\n")
            .into_bytes()
    }

    /// The request with `protocol_line` as rewritten, which must offer the legacy protocol;
    /// its head must then offer `offer` instead.
    fn rewritten_legacy(protocol_line: &str, offer: &str) -> String {
        let r = rewrite_request(&request(protocol_line));
        assert!(r.legacy, "{protocol_line:?}");
        let text = String::from_utf8(r.head).unwrap();
        assert!(
            text.contains(&format!("Sec-WebSocket-Protocol: {offer}\r\n")),
            "{text}"
        );
        text
    }

    #[test]
    fn a_legacy_offer_is_forwarded_as_the_sdks_and_answered_in_its_own_name() {
        let text = rewritten_legacy(
            "sec-websocket-protocol: foxglove.websocket.v1\r\n",
            "foxglove.sdk.v1",
        );
        assert!(!text.contains(LEGACY_SUBPROTOCOL), "{text}");
        assert!(text.contains(KEY) && text.ends_with("\r\n\r\n"), "{text}");
        let answer = b"HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\nSec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n\r\n";
        let back = String::from_utf8(rewrite_response(answer)).unwrap();
        assert!(
            back.contains("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"),
            "{back}"
        );
        assert!(back.contains("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"));
        assert!(back.ends_with("\r\n\r\n"));
    }

    #[test]
    fn other_offers_pass_unchanged() {
        for line in [
            "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n",
            "Sec-WebSocket-Protocol: foxglove.websocket.v1, foxglove.sdk.v1\r\n",
            "Sec-WebSocket-Protocol: something.else\r\n",
            "",
        ] {
            let head = request(line);
            let r = rewrite_request(&head);
            assert_eq!((r.head, r.legacy), (head, false), "{line:?}");
        }
    }

    #[test]
    fn a_list_keeps_its_other_offers() {
        rewritten_legacy(
            "Sec-WebSocket-Protocol: a.b, foxglove.websocket.v1\r\n",
            "a.b, foxglove.sdk.v1",
        );
    }
}
