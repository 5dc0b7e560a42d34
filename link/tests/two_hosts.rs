//! Two hosts on one machine: a ping-pong over iceoryx2 carried by `link_tunnel` across a veth
//! pair between two network namespaces, then the same ping-pong over bare Zenoh on that link
//! (the baseline the tunnel's round trip is compared with).
//!
//! Each side runs in a network namespace of its own (created and removed here; names unique per
//! run) and in a mount namespace of its own with a private tmpfs on `/dev/shm` and a private
//! iceoryx2 root directory, so nothing can pass by shared memory: what arrives crossed the veth.
//! Zenoh uses explicit TCP endpoints on the veth addresses with multicast scouting off, so no
//! packet leaves the two namespaces. Every child is bounded in time and killed (with its process
//! group) by a guard that also removes the namespaces, however the test ends.
//!
//! Root is needed (`ip netns`, veth, `mount`), and `ip` and `unshare`. Without any of them the
//! test FAILS saying so: it never passes without having carried a ping-pong across the veth (to
//! leave it out, filter it out by name, e.g. `cargo test --release --test stack_qos`).
//! `WMR_LINK_PINGS` sets the number of measured pings per transport (default 1000, one per
//! millisecond).
//!
//! ```text
//! cd link && sudo -E cargo test --release --test two_hosts -- --nocapture
//! ```

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const TUNNEL: &str = env!("CARGO_BIN_EXE_link_tunnel");
const PINGPONG: &str = env!("CARGO_BIN_EXE_link_pingpong");
const ADDR_A: &str = "10.77.0.1";
const ADDR_B: &str = "10.77.0.2";
/// Longest a side may run (warm-up, pings, shutdown).
const SIDE_TIMEOUT: Duration = Duration::from_secs(90);

/// Panics, saying why, when this machine cannot run the test (there is no skip).
fn precheck() {
    let how = "two_hosts needs root (it creates network namespaces, a veth pair and tmpfs \
               mounts) and `ip` and `unshare`: run `cd link && sudo -E cargo test --release \
               --test two_hosts`";
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        panic!("{how} (not root here)");
    }
    for (tool, args) in [
        ("ip", &["netns", "list"][..]),
        ("unshare", &["--version"][..]),
    ] {
        let ok = Command::new(tool)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "{how} (`{tool} {}` does not work here)", args.join(" "));
    }
}

/// The two namespaces, the veth between them, the children and the scratch directory; all
/// removed on drop.
struct Hosts {
    ns: [String; 2],
    dir: PathBuf,
    children: Vec<Child>,
}

fn sh(cmd: &[&str]) {
    let out = Command::new(cmd[0])
        .args(&cmd[1..])
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", cmd.join(" ")));
    assert!(
        out.status.success(),
        "{} failed: {}",
        cmd.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

impl Hosts {
    fn new() -> Hosts {
        let tag = format!(
            "{:x}",
            ((std::process::id() as u64) << 20)
                ^ std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map(|d| d.subsec_nanos() as u64)
                    .unwrap_or(0)
        );
        let tag = &tag[tag.len().saturating_sub(7)..];
        let dir = std::env::temp_dir().join(format!("wmr-link-test-{tag}"));
        std::fs::create_dir_all(&dir).expect("scratch dir");
        let hosts = Hosts {
            ns: [format!("wmrla{tag}"), format!("wmrlb{tag}")],
            dir,
            children: Vec::new(),
        };
        // Interface names are at most 15 bytes.
        let (va, vb) = (format!("wla{tag}"), format!("wlb{tag}"));
        let [a, b] = &hosts.ns;
        sh(&["ip", "netns", "add", a]);
        sh(&["ip", "netns", "add", b]);
        sh(&[
            "ip", "link", "add", &va, "netns", a, "type", "veth", "peer", "name", &vb, "netns", b,
        ]);
        for (ns, dev, addr) in [(a, &va, ADDR_A), (b, &vb, ADDR_B)] {
            sh(&[
                "ip",
                "-n",
                ns,
                "addr",
                "add",
                &format!("{addr}/30"),
                "dev",
                dev,
            ]);
            sh(&["ip", "-n", ns, "link", "set", dev, "up"]);
            sh(&["ip", "-n", ns, "link", "set", "lo", "up"]);
        }
        hosts
    }

    /// Starts `script` under `sh` in namespace `side` (0 = A, 1 = B), in a mount namespace of
    /// its own with a private /dev/shm; stdout and stderr go to files named `label`.
    fn spawn(&mut self, side: usize, label: &str, script: &str) -> usize {
        let full = format!("mount -t tmpfs -o size=256m tmpfs /dev/shm && {script}");
        let out = std::fs::File::create(self.dir.join(format!("{label}.out"))).expect("out");
        let err = std::fs::File::create(self.dir.join(format!("{label}.err"))).expect("err");
        let child = Command::new("ip")
            .args(["netns", "exec", &self.ns[side], "unshare", "--mount"])
            .args(["--propagation", "private", "sh", "-c", &full])
            .stdout(out)
            .stderr(err)
            .process_group(0)
            .spawn()
            .expect("spawn a side");
        self.children.push(child);
        self.children.len() - 1
    }

    /// Waits (bounded) for child `i`; kills its group past `deadline`.
    fn wait(&mut self, i: usize, label: &str, deadline: Instant) -> (bool, String, String) {
        let child = &mut self.children[i];
        let status = loop {
            if let Some(s) = child.try_wait().expect("try_wait") {
                break Some(s);
            }
            if Instant::now() >= deadline {
                kill_group(child);
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let read = |ext: &str| {
            std::fs::read_to_string(self.dir.join(format!("{label}.{ext}"))).unwrap_or_default()
        };
        let (out, err) = (read("out"), read("err"));
        match status {
            Some(s) => (s.success(), out, err),
            None => (
                false,
                out,
                format!("{err}\n(killed: past its {SIDE_TIMEOUT:?})"),
            ),
        }
    }
}

fn kill_group(child: &Child) {
    // SAFETY: kill has no memory preconditions; the group is the child's own (process_group(0)).
    unsafe {
        libc::kill(-(child.id() as i32), libc::SIGKILL);
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for c in &mut self.children {
            if c.try_wait().ok().flatten().is_none() {
                kill_group(c);
                let _ = c.wait();
            }
        }
        for ns in &self.ns {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The ping side's JSON line, as (key, value) lookups.
fn field(json: &str, key: &str) -> f64 {
    let pat = format!("\"{key}\":");
    let at = json
        .find(&pat)
        .unwrap_or_else(|| panic!("no {key} in {json}"));
    let rest = &json[at + pat.len()..];
    let end = rest.find([',', '}']).unwrap_or(rest.len());
    rest[..end].trim_matches('"').parse().unwrap_or(f64::NAN)
}

fn check_path(p: &Path) {
    let s = p.to_string_lossy();
    assert!(
        !s.contains([' ', '\'', '"', '$', '\\']),
        "path {s} is not safe to pass to sh"
    );
}

/// One ping-pong between the sides; returns whether both sides ended well, and the ping side's
/// JSON line.
fn pingpong(hosts: &mut Hosts, transport: &str, pings: u64, prefix: &str) -> (bool, String) {
    check_path(Path::new(TUNNEL));
    check_path(Path::new(PINGPONG));
    check_path(&hosts.dir);
    let side = |hosts: &Hosts, me: usize| -> String {
        let (addr, peer) = if me == 0 {
            (ADDR_A, ADDR_B)
        } else {
            (ADDR_B, ADDR_A)
        };
        let role = if me == 0 { "ping" } else { "pong" };
        let root = hosts.dir.join(format!("iox-{role}"));
        let root = root.display();
        let connect = |port: u16| {
            // B connects to A; both listen on their own veth address only.
            if me == 1 {
                format!("--connect tcp/{peer}:{port}")
            } else {
                String::new()
            }
        };
        let pp = format!(
            "{PINGPONG} --role {role} --transport {transport} --prefix {prefix} --root {root} \
             --count {pings} --timeout-s 60"
        );
        match transport {
            "iceoryx2" => format!(
                "mkdir -p {root} && {{ {TUNNEL} --prefix {prefix} --root {root} \
                 --listen tcp/{addr}:7447 {} --multicast-scouting off & T=$!; }} && \
                 {pp}; rc=$?; kill -TERM $T; wait $T; exit $rc",
                connect(7447)
            ),
            _ => format!("{pp} --listen tcp/{addr}:7448 {}", connect(7448)),
        }
    };
    let (pong_script, ping_script) = (side(hosts, 1), side(hosts, 0));
    let pong = hosts.spawn(1, &format!("{transport}-pong"), &pong_script);
    let ping = hosts.spawn(0, &format!("{transport}-ping"), &ping_script);
    let deadline = Instant::now() + SIDE_TIMEOUT;
    let (ping_ok, ping_out, ping_err) = hosts.wait(ping, &format!("{transport}-ping"), deadline);
    let (pong_ok, pong_out, pong_err) = hosts.wait(pong, &format!("{transport}-pong"), deadline);
    let json = ping_out
        .lines()
        .find(|l| l.starts_with('{'))
        .unwrap_or_default()
        .to_string();
    eprintln!("two_hosts: {transport}: {json}");
    eprintln!("two_hosts: {transport} ping side: {}", ping_err.trim());
    eprintln!("two_hosts: {transport} pong side: {}", pong_err.trim());
    let ok = ping_ok && pong_ok && !json.is_empty();
    if !ok {
        eprintln!(
            "two_hosts: {transport} ping-pong failed (ping ok {ping_ok}, pong ok {pong_ok})\n\
             --- ping stdout\n{ping_out}\n--- pong stdout\n{pong_out}"
        );
    }
    (ok, json)
}

#[test]
fn a_ping_pong_crosses_the_tunnel_between_two_hosts() {
    precheck();
    let pings: u64 = std::env::var("WMR_LINK_PINGS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    let mut hosts = Hosts::new();
    let prefix = format!("wmrlk{}_", &hosts.ns[0][5..]);

    // Both run before either is judged, so a failure still shows the other's figures.
    let (tunnel_ok, tunnel) = pingpong(&mut hosts, "iceoryx2", pings, &prefix);
    let (bare_ok, bare) = pingpong(&mut hosts, "zenoh", pings, &prefix);
    assert!(tunnel_ok, "the tunnel's ping-pong failed (above)");
    assert_eq!(
        field(&tunnel, "answered") as u64,
        pings,
        "every ping answered: {tunnel}"
    );
    assert_eq!(field(&tunnel, "unanswered") as u64, 0, "{tunnel}");
    assert!(bare_ok, "the bare Zenoh ping-pong failed (above)");
    assert_eq!(
        field(&bare, "answered") as u64,
        pings,
        "every ping answered: {bare}"
    );

    // Nothing of the run reached the machine's own shared memory.
    let leaked: Vec<_> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.file_name())
                .collect()
        })
        .unwrap_or_default();
    assert!(
        leaked.is_empty(),
        "files of the run in the host's /dev/shm: {leaked:?}"
    );

    eprintln!(
        "two_hosts: round trip over {pings} pings, p50 / p99 µs: tunnel {:.0} / {:.0}, bare \
         zenoh {:.0} / {:.0} (tunnel p99 = {:.2}× bare)",
        field(&tunnel, "p50_us"),
        field(&tunnel, "p99_us"),
        field(&bare, "p50_us"),
        field(&bare, "p99_us"),
        field(&tunnel, "p99_us") / field(&bare, "p99_us"),
    );
}
