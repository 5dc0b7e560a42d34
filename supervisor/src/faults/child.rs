//! The processes of a campaign: a `supervisor run` child with its stderr read line by line
//! ([`RunChild`]), signals, reaping, resident memory and shared-memory files.

use super::CampaignError;
use rt_shell::clock::mono_ns;
use std::ffi::OsString;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

pub(super) fn become_subreaper() {
    // SAFETY: prctl with PR_SET_CHILD_SUBREAPER and an integer flag has no memory effects.
    unsafe { libc::prctl(libc::PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) };
}

pub(super) fn signal(pid: i32, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid and a signal number; a stale pid only gives ESRCH.
    unsafe { libc::kill(pid, sig) };
}

/// True when `pid` no longer runs (reaped, gone, or a zombie, which this subreaper then reaps).
pub(super) fn gone(pid: i32) -> bool {
    let mut status = 0;
    // SAFETY: waitpid on a specific pid with WNOHANG; `status` is a valid out-pointer.
    let r = unsafe { libc::waitpid(pid, &mut status, libc::WNOHANG) };
    if r == pid {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(s) => s
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|st| st == "Z" || st == "X"),
    }
}

/// Resident memory of `pid` (`VmRSS` in /proc/PID/status), bytes; None when it is gone.
pub fn rss_bytes(pid: i32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb: u64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kb * 1024)
}

pub(super) fn sleep_until(t_ns: u64) {
    let now = mono_ns();
    if t_ns > now {
        std::thread::sleep(Duration::from_nanos(t_ns - now));
    }
}

/// A running `supervisor run` child with its stderr read line by line.
pub(super) struct RunChild {
    pub(super) child: std::process::Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl RunChild {
    pub(super) fn spawn(exe: &Path, args: &[OsString]) -> Result<RunChild, CampaignError> {
        let mut child = Command::new(exe)
            .args(args)
            .env("WMR_VERBOSE", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| CampaignError::Setup(format!("cannot start {}: {e}", exe.display())))?;
        let err = child.stderr.take().expect("stderr is piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Ok(RunChild {
            child,
            lines,
            seen: Vec::new(),
        })
    }

    /// Waits (≤ 60 s) for a stderr line containing `what`; returns when it was seen.
    pub(super) fn wait_for(&mut self, what: &str) -> Option<u64> {
        let until = mono_ns() + 60_000_000_000;
        while mono_ns() < until {
            match self.lines.recv_timeout(Duration::from_millis(100)) {
                Ok(l) => {
                    let hit = l.contains(what);
                    self.seen.push(l);
                    if hit {
                        return Some(mono_ns());
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Ok(Some(_)) = self.child.try_wait() {
                        return None;
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return None,
            }
        }
        None
    }

    pub(super) fn pid_of(&self, process: &str) -> Option<i32> {
        let key = format!("{process} spawned (pid ");
        self.seen.iter().find_map(|l| {
            l.split_once(&key)
                .and_then(|(_, r)| r.trim_end_matches(')').parse().ok())
        })
    }

    /// The run's iceoryx2 prefix, from its "run PREFIX (… clock)" line.
    pub(super) fn prefix(&self) -> Option<String> {
        self.seen.iter().find_map(|l| {
            l.strip_prefix("supervisor: run ")
                .and_then(|r| r.split_whitespace().next())
                .map(str::to_string)
        })
    }

    /// Waits for the exit; returns (exit code, stdout, all stderr lines).
    pub(super) fn finish(mut self) -> (Option<i32>, String, Vec<String>) {
        let mut out = String::new();
        if let Some(mut o) = self.child.stdout.take() {
            use std::io::Read;
            let _ = o.read_to_string(&mut out);
        }
        let status = self.child.wait().ok();
        while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
            self.seen.push(l);
        }
        (status.and_then(|s| s.code()), out, self.seen)
    }
}

pub(super) fn shm_files_with(prefix: &str) -> usize {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
                .count()
        })
        .unwrap_or(0)
}
