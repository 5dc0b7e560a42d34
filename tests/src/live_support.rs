//! Helpers of the live-view tests (`tests/tests/live.rs`, `tests/tests/live_legacy.rs`): a
//! `supervisor` command serving `--live` on a free port, and the address it says it serves on.

use crate::stack_support::Background;
use std::time::Duration;

/// Every wait for the server is bounded by this watchdog (never a pass criterion).
pub const WATCHDOG: Duration = Duration::from_secs(60);
/// The line the supervisor prints the address on.
pub const LIVE_LINE: &str = "live: Foxglove WebSocket server on ws://";

/// The `host:port` of a [`LIVE_LINE`].
pub fn addr_from(line: &str) -> String {
    let rest = &line[line.find("ws://").expect("ws:// in the line") + 5..];
    rest.split_whitespace()
        .next()
        .unwrap_or_default()
        .to_string()
}

/// `supervisor ARGS… --live 127.0.0.1:0` in the background, once its live server listens: the
/// command, and the address the server took.
pub fn spawn_live(args: &[&str]) -> (Background, String) {
    let mut bg = Background::spawn(&[args, &["--live", "127.0.0.1:0"]].concat());
    bg.wait_for(LIVE_LINE);
    let addr = addr_from(bg.line_with(LIVE_LINE).expect("the live line"));
    (bg, addr)
}
