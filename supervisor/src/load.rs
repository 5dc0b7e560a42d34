//! Background load for `supervisor faults` and `supervisor latency`: stress-ng at normal
//! priority when it is installed, else an in-process CPU burner.

use serde::Serialize;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// What kind of load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LoadKind {
    /// No load.
    None,
    /// Two CPU hogs (`stress-ng --cpu 2`).
    Cpu,
    /// Two I/O hogs (`stress-ng --io 2`: sync(2) in a loop) plus a disk writer (`--hdd 1`).
    Io,
    /// Two memory hogs (`stress-ng --vm 2 --vm-bytes 256M`: page faults, cache misses).
    Vm,
}

impl LoadKind {
    /// Stable lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            LoadKind::None => "none",
            LoadKind::Cpu => "cpu",
            LoadKind::Io => "io",
            LoadKind::Vm => "vm",
        }
    }

    /// Parses `none|cpu|io|vm`.
    pub fn parse(s: &str) -> Option<LoadKind> {
        match s {
            "none" => Some(LoadKind::None),
            "cpu" => Some(LoadKind::Cpu),
            "io" => Some(LoadKind::Io),
            "vm" => Some(LoadKind::Vm),
            _ => None,
        }
    }

    fn stress_args(self) -> &'static [&'static str] {
        match self {
            LoadKind::None => &[],
            LoadKind::Cpu => &["--cpu", "2"],
            LoadKind::Io => &["--io", "2", "--hdd", "1", "--hdd-bytes", "64M"],
            LoadKind::Vm => &["--vm", "2", "--vm-bytes", "256M"],
        }
    }
}

/// True when `stress-ng` runs here.
pub fn stress_ng_available() -> bool {
    Command::new("stress-ng")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A running load; stopped when dropped.
pub enum Load {
    /// Nothing.
    Idle,
    /// stress-ng.
    StressNg(Child),
    /// CPU burner or memory-touching threads (when stress-ng is missing).
    Burner(Arc<AtomicBool>, Vec<JoinHandle<()>>),
}

impl Load {
    /// Starts `kind` for at most `secs` seconds: stress-ng if installed (it stops by itself after
    /// the timeout), else for `cpu` two burner threads at normal priority, for `vm` two threads
    /// touching 256 MiB each (`io` then does nothing). Returns the load and what generates it.
    pub fn start(kind: LoadKind, secs: u64) -> (Load, String) {
        if kind == LoadKind::None {
            return (Load::Idle, "none".into());
        }
        let mut args: Vec<String> = kind.stress_args().iter().map(|s| s.to_string()).collect();
        args.extend([
            "--timeout".into(),
            format!("{}s", secs.max(1)),
            "--quiet".into(),
        ]);
        if let Ok(c) = Command::new("stress-ng")
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
        {
            return (Load::StressNg(c), format!("stress-ng {}", args.join(" ")));
        }
        if kind == LoadKind::Io {
            return (
                Load::Idle,
                format!(
                    "none: stress-ng is not installed (apt-get install stress-ng), and the \
                     `{}` load has no built-in fallback; it ran without load",
                    kind.name()
                ),
            );
        }
        if kind == LoadKind::Vm {
            // Memory pressure without stress-ng: two threads that each map 256 MiB and write
            // one byte per page, again and again (page faults, TLB and cache misses).
            let stop = Arc::new(AtomicBool::new(false));
            let threads = (0..2)
                .map(|_| {
                    let stop = stop.clone();
                    std::thread::spawn(move || {
                        while !stop.load(Ordering::Relaxed) {
                            let mut v = vec![0u8; 256 << 20];
                            for i in (0..v.len()).step_by(4096) {
                                v[i] = i as u8;
                                if stop.load(Ordering::Relaxed) {
                                    break;
                                }
                            }
                            std::hint::black_box(&v);
                        }
                    })
                })
                .collect();
            return (
                Load::Burner(stop, threads),
                "2 in-process threads touching 256 MiB each (stress-ng is not installed: \
                 apt-get install stress-ng)"
                    .into(),
            );
        }
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..2)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(x.wrapping_mul(6364136223846793005) + 1);
                    }
                })
            })
            .collect();
        (
            Load::Burner(stop, threads),
            "2 in-process burner threads at normal priority (stress-ng is not installed: \
             apt-get install stress-ng)"
                .into(),
        )
    }
}

impl Drop for Load {
    fn drop(&mut self) {
        match self {
            Load::Idle => {}
            Load::StressNg(c) => {
                let _ = c.kill();
                let _ = c.wait();
            }
            Load::Burner(stop, threads) => {
                stop.store(true, Ordering::Relaxed);
                for t in threads.drain(..) {
                    let _ = t.join();
                }
            }
        }
    }
}
