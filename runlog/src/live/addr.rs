//! The `--live [ADDR]` address: parsed and checked before anything starts (pure).

use std::net::{IpAddr, Ipv4Addr, SocketAddr};

/// What `--live` alone means: the Foxglove app's default WebSocket address.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// A `--live` address that does not parse: what is wrong, and what was given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "--live: {why}: expected HOST:PORT with HOST an IP address or localhost (e.g. \
     {DEFAULT_ADDR}; port 0 picks a free one), got {given:?}"
)]
pub struct AddrError {
    /// What is wrong.
    pub why: &'static str,
    /// The text given.
    pub given: String,
}

/// Parses `HOST:PORT`, HOST an IPv4 address, `[IPv6]` or `localhost`; port 0 picks a free one.
/// The error is one line naming what was given.
pub fn parse_addr(s: &str) -> Result<SocketAddr, AddrError> {
    let bad = |why: &'static str| AddrError {
        why,
        given: s.to_string(),
    };
    let s = s.trim();
    if let Ok(a) = s.parse::<SocketAddr>() {
        return Ok(a);
    }
    let (host, port) = s.rsplit_once(':').ok_or_else(|| bad("no port"))?;
    let port: u16 = port
        .parse()
        .map_err(|_| bad("the port is not a number in 0..=65535"))?;
    if host.eq_ignore_ascii_case("localhost") {
        return Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), port));
    }
    if host.is_empty() {
        return Err(bad("no host"));
    }
    Err(bad("the host is not an IP address"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_addresses() {
        assert_eq!(
            parse_addr(DEFAULT_ADDR).unwrap(),
            "127.0.0.1:8765".parse().unwrap()
        );
        assert_eq!(parse_addr("0.0.0.0:0").unwrap().port(), 0);
        assert_eq!(
            parse_addr("localhost:9000").unwrap(),
            "127.0.0.1:9000".parse().unwrap()
        );
        assert!(parse_addr("[::1]:8765").unwrap().is_ipv6());
    }

    #[test]
    fn bad_addresses_say_what_is_wrong() {
        for (s, why) in [
            ("8765", "no port"),
            ("127.0.0.1", "no port"),
            ("127.0.0.1:99999", "port"),
            ("127.0.0.1:http", "port"),
            (":8765", "no host"),
            ("robot.local:8765", "not an IP address"),
            ("", "no port"),
        ] {
            let e = parse_addr(s).unwrap_err().to_string();
            assert!(e.contains(why), "{s:?}: {e}");
            assert!(e.starts_with("--live: ") && !e.contains('\n'), "{e}");
        }
    }
}
