//! `link_pingpong`: the probe of the two-hosts test and the round-trip bench.
//!
//! `--role ping` sends `--count` small `#[repr(C)]` pings one at a time and waits for each pong;
//! `--role pong` answers every ping. Over `--transport iceoryx2` each side is a plain iceoryx2
//! publish-subscribe + event pair in its namespace (a `link_tunnel` on each host carries it);
//! over `--transport zenoh` each side is a bare Zenoh publisher + subscriber (the baseline). The
//! ping side prints one JSON line: counts and round-trip percentiles in µs.

use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// One ping or pong: 16 bytes, as small as a stack message's header.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("wmr::link::Probe")]
struct Probe {
    /// Sequence number; `WARMUP | k` while the path is being found, `DONE` at the end.
    seq: u64,
    /// The pinger's monotonic send time, ns (only the pinger reads it back).
    sent_ns: u64,
}

const WARMUP: u64 = 1 << 62;
const DONE: u64 = u64::MAX;
const PING: &str = "link_probe/ping";
const PONG: &str = "link_probe/pong";
/// How soon a receiver woken with nothing to read looks again.
const RECHECK: Duration = Duration::from_micros(200);
/// For how long it keeps looking at that pace.
const RECHECK_FOR: Duration = Duration::from_millis(20);

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Role {
    Ping,
    Pong,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Transport {
    Iceoryx2,
    Zenoh,
}

/// Ping-pong of a 16-byte repr(C) message over iceoryx2 (carried by link_tunnel) or bare Zenoh.
#[derive(Debug, Parser)]
#[command(name = "link_pingpong")]
struct Cli {
    #[arg(long, value_enum)]
    role: Role,
    #[arg(long, value_enum, default_value = "iceoryx2")]
    transport: Transport,
    /// iceoryx2 prefix (transport iceoryx2).
    #[arg(long, default_value = "wmrlinkprobe_")]
    prefix: String,
    /// iceoryx2 root directory (transport iceoryx2).
    #[arg(long, default_value = "/tmp/wmr-link-probe")]
    root: PathBuf,
    /// Zenoh endpoint to listen on (transport zenoh; repeatable).
    #[arg(long)]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to (transport zenoh; repeatable).
    #[arg(long)]
    connect: Vec<String>,
    /// Measured pings.
    #[arg(long, default_value_t = 1000)]
    count: u64,
    /// Pause between a pong and the next ping, µs (a loop's period, not a flood).
    #[arg(long, default_value_t = 1000)]
    gap_us: u64,
    /// Give up after this many seconds in all.
    #[arg(long, default_value_t = 60)]
    timeout_s: u64,
}

fn now_ns(t0: Instant) -> u64 {
    t0.elapsed().as_nanos() as u64
}

/// The two ends of one side: send a probe, wait (bounded) for the next one.
trait Port {
    fn send(&mut self, p: Probe) -> anyhow::Result<()>;
    /// The next probe within `timeout`, else `None`.
    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<Probe>>;
    /// Wake-ups that found no probe (a notification ahead of its sample); iceoryx2 only.
    fn woken_empty(&self) -> u64 {
        0
    }
}

/// iceoryx2: publisher + notifier out, subscriber + listener in.
struct Iox {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Probe, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Probe, ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    _node: Node<ipc::Service>,
    /// Wake-ups that found no sample (an event ahead of its sample).
    woken_empty: u64,
}

impl Iox {
    fn open(prefix: &str, root: &std::path::Path, out: &str, inp: &str) -> anyhow::Result<Iox> {
        set_log_level_from_env_or(LogLevel::Error);
        // The stack's QoS (wire::Qos::STACK, opened as rt_shell::ipc opens a topic), with room
        // for the link's ports: 2 publishers (the app's and the link's), 5 subscribers, 9 nodes,
        // 5 notifiers, 6 listeners.
        let q = link::with_room_for_link(&wire::Qos::STACK);
        let cfg = link::iox_config(prefix, root, &link::MirrorQos::default())?;
        let node = NodeBuilder::new()
            .config(&cfg)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("node: {e:?}"))?;
        let ps = |name: &str| -> anyhow::Result<_> {
            node.service_builder(&ServiceName::new(name).map_err(|e| anyhow::anyhow!("{e:?}"))?)
                .publish_subscribe::<Probe>()
                .max_publishers(q.max_publishers)
                .max_subscribers(q.max_subscribers)
                .max_nodes(q.max_nodes)
                .history_size(q.history_size)
                .subscriber_max_buffer_size(q.subscriber_max_buffer_size)
                .subscriber_max_borrowed_samples(q.subscriber_max_borrowed_samples)
                .enable_safe_overflow(true)
                .open_or_create()
                .map_err(|e| anyhow::anyhow!("pubsub {name}: {e:?}"))
        };
        let ev = |name: &str| -> anyhow::Result<_> {
            node.service_builder(&ServiceName::new(name).map_err(|e| anyhow::anyhow!("{e:?}"))?)
                .event()
                .max_notifiers(q.max_notifiers)
                .max_listeners(q.max_listeners)
                .max_nodes(q.max_nodes)
                .open_or_create()
                .map_err(|e| anyhow::anyhow!("event {name}: {e:?}"))
        };
        let publisher = ps(out)?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("publisher {out}: {e:?}"))?;
        let notifier = ev(out)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("notifier {out}: {e:?}"))?;
        let subscriber = ps(inp)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("subscriber {inp}: {e:?}"))?;
        let listener = ev(inp)?
            .listener_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("listener {inp}: {e:?}"))?;
        Ok(Iox {
            publisher,
            notifier,
            subscriber,
            listener,
            _node: node,
            woken_empty: 0,
        })
    }
}

impl Port for Iox {
    fn send(&mut self, p: Probe) -> anyhow::Result<()> {
        self.publisher
            .send_copy(p)
            .map_err(|e| anyhow::anyhow!("send: {e:?}"))?;
        self.notifier
            .notify()
            .map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<Probe>> {
        let deadline = Instant::now() + timeout;
        let mut recheck_until: Option<Instant> = None;
        loop {
            // Drain first: a notification of a sample already taken must not count as a wake.
            self.listener
                .try_wait(|_| {})
                .map_err(|e| anyhow::anyhow!("drain: {e:?}"))?;
            if let Some(s) = self
                .subscriber
                .receive()
                .map_err(|e| anyhow::anyhow!("receive: {e:?}"))?
            {
                return Ok(Some(*s.payload()));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            // After a wake that found nothing, look again soon: the sample may come after its
            // notification, and then no notification follows it (see the crate's docs).
            let rechecking = recheck_until.is_some_and(|t| Instant::now() < t);
            let wait = if rechecking { left.min(RECHECK) } else { left };
            let woke = self
                .listener
                .timed_wait(|_| {}, wait)
                .map_err(|e| anyhow::anyhow!("wait: {e:?}"))?;
            if woke > 0 && !self.subscriber.has_samples().unwrap_or(true) {
                self.woken_empty += 1;
                recheck_until = Some(Instant::now() + RECHECK_FOR);
            }
        }
    }

    fn woken_empty(&self) -> u64 {
        self.woken_empty
    }
}

/// Bare Zenoh: a reliable publisher out, a subscriber into a channel in.
struct Bare {
    publisher: zenoh::pubsub::Publisher<'static>,
    rx: std::sync::mpsc::Receiver<Probe>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    _session: zenoh::Session,
}

impl Bare {
    fn open(cli: &Cli, out: &str, inp: &str) -> anyhow::Result<Bare> {
        use zenoh::Wait;
        let cfg = link::ZenohOptions {
            config_file: None,
            listen: Some(cli.listen.clone()),
            connect: Some(cli.connect.clone()),
            multicast_scouting: Some(false),
        }
        .config()?;
        let session = zenoh::open(cfg)
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh open: {e}"))?;
        let publisher = session
            .declare_publisher(out.to_string())
            .reliability(zenoh::qos::Reliability::Reliable)
            .wait()
            .map_err(|e| anyhow::anyhow!("publisher: {e}"))?;
        let (tx, rx) = std::sync::mpsc::channel();
        let subscriber = session
            .declare_subscriber(inp.to_string())
            .callback(move |s| {
                let b = s.payload().to_bytes();
                if b.len() == 16 {
                    let seq = u64::from_ne_bytes(b[0..8].try_into().unwrap_or_default());
                    let sent_ns = u64::from_ne_bytes(b[8..16].try_into().unwrap_or_default());
                    let _ = tx.send(Probe { seq, sent_ns });
                }
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("subscriber: {e}"))?;
        Ok(Bare {
            publisher,
            rx,
            _subscriber: subscriber,
            _session: session,
        })
    }
}

impl Port for Bare {
    fn send(&mut self, p: Probe) -> anyhow::Result<()> {
        use zenoh::Wait;
        let mut b = [0u8; 16];
        b[0..8].copy_from_slice(&p.seq.to_ne_bytes());
        b[8..16].copy_from_slice(&p.sent_ns.to_ne_bytes());
        self.publisher
            .put(b.to_vec())
            .wait()
            .map_err(|e| anyhow::anyhow!("put: {e}"))
    }

    fn recv(&mut self, timeout: Duration) -> anyhow::Result<Option<Probe>> {
        match self.rx.recv_timeout(timeout) {
            Ok(p) => Ok(Some(p)),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Ok(None),
            Err(e) => bail!("zenoh subscriber gone: {e}"),
        }
    }
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match run(&cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("link_pingpong: {e:#}");
            std::process::ExitCode::from(1)
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<()> {
    let (out, inp) = match cli.role {
        Role::Ping => (PING, PONG),
        Role::Pong => (PONG, PING),
    };
    let (zout, zinp) = (format!("wmr/{out}"), format!("wmr/{inp}"));
    let deadline = Instant::now() + Duration::from_secs(cli.timeout_s);
    let mut port: Box<dyn Port> = match cli.transport {
        Transport::Iceoryx2 => {
            Box::new(Iox::open(&cli.prefix, &cli.root, out, inp).context("iceoryx2 ports")?)
        }
        Transport::Zenoh => Box::new(Bare::open(cli, &zout, &zinp).context("zenoh ports")?),
    };
    match cli.role {
        Role::Pong => pong(port.as_mut(), deadline),
        Role::Ping => ping(cli, port.as_mut(), deadline),
    }
}

fn pong(port: &mut dyn Port, deadline: Instant) -> anyhow::Result<()> {
    println!("link_pingpong: pong ready");
    let mut answered = 0u64;
    while Instant::now() < deadline {
        let Some(p) = port.recv(Duration::from_millis(100))? else {
            continue;
        };
        if p.seq == DONE {
            // Echo it, and stay a moment so this side's link carries the echo before it stops.
            port.send(p)?;
            std::thread::sleep(Duration::from_millis(300));
            eprintln!(
                "link_pingpong: pong answered {answered} (woken empty {})",
                port.woken_empty()
            );
            return Ok(());
        }
        port.send(p)?;
        answered += 1;
    }
    bail!("pong: no DONE within the timeout ({answered} answered)")
}

fn ping(cli: &Cli, port: &mut dyn Port, deadline: Instant) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // Warm-up: probe every 50 ms until one comes back (the tunnel's discovery, Zenoh's
    // matching), then drain stragglers.
    let mut k = 0u64;
    let warm = loop {
        if Instant::now() >= deadline {
            bail!("ping: no answer to any warm-up probe within the timeout");
        }
        port.send(Probe {
            seq: WARMUP | k,
            sent_ns: now_ns(t0),
        })?;
        k += 1;
        if let Some(p) = port.recv(Duration::from_millis(50))? {
            if p.seq & WARMUP != 0 {
                break now_ns(t0);
            }
        }
    };
    while port.recv(Duration::from_millis(200))?.is_some() {}
    let mut rtt_ns = Vec::with_capacity(cli.count as usize);
    let mut unanswered = 0u64;
    let mut out_of_order = 0u64;
    for seq in 0..cli.count {
        if Instant::now() >= deadline {
            unanswered += cli.count - seq;
            break;
        }
        let sent = now_ns(t0);
        port.send(Probe { seq, sent_ns: sent })?;
        let wait_until = Instant::now() + Duration::from_secs(1);
        loop {
            let left = wait_until.saturating_duration_since(Instant::now());
            match port.recv(left)? {
                Some(p) if p.seq == seq => {
                    rtt_ns.push(now_ns(t0) - p.sent_ns);
                    break;
                }
                Some(_) => out_of_order += 1,
                None => {
                    unanswered += 1;
                    break;
                }
            }
        }
        std::thread::sleep(Duration::from_micros(cli.gap_us));
    }
    port.send(Probe {
        seq: DONE,
        sent_ns: 0,
    })?;
    // Wait (bounded) for the echo, so neither side's link is stopped with DONE in flight.
    let mut done_echoed = false;
    let until = Instant::now() + Duration::from_secs(2);
    while !done_echoed && Instant::now() < until {
        done_echoed = port
            .recv(Duration::from_millis(100))?
            .is_some_and(|p| p.seq == DONE);
    }
    rtt_ns.sort_unstable();
    let pct = |q: f64| -> f64 {
        if rtt_ns.is_empty() {
            return f64::NAN;
        }
        let i = ((rtt_ns.len() as f64 * q).ceil() as usize).clamp(1, rtt_ns.len()) - 1;
        rtt_ns[i] as f64 / 1e3
    };
    println!(
        "{{\"transport\":\"{:?}\",\"count\":{},\"answered\":{},\"unanswered\":{},\"out_of_order\":{},\
         \"woken_empty\":{},\"done_echoed\":{},\"warmup_ms\":{:.1},\"p50_us\":{:.1},\"p90_us\":{:.1},\"p99_us\":{:.1},\"max_us\":{:.1}}}",
        cli.transport,
        cli.count,
        rtt_ns.len(),
        unanswered,
        out_of_order,
        port.woken_empty(),
        done_echoed,
        warm as f64 / 1e6,
        pct(0.5),
        pct(0.9),
        pct(0.99),
        pct(1.0),
    );
    Ok(())
}
