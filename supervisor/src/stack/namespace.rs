//! The run's namespace on disk: a unique iceoryx2 prefix, the run directory, stale-run clean-up.
//!
//! A run is named `wmr<supervisor pid>x<nonce>_`. That name is the iceoryx2 prefix (every file in
//! /dev/shm of the run starts with it) and the name of the run directory under
//! `$TMPDIR/wmr-stack/`, which holds the resolved config, the children's timing reports and the
//! iceoryx2 root (`iox/`). A run whose supervisor pid no longer exists is dead: before starting,
//! the supervisor removes its resources, first the iceoryx2 way (`Node::list`, then
//! `try_remove_stale_resources` on every dead node), then whatever is left (the `global_mgmt`
//! segment that iceoryx2 never removes, the directory).

use super::events::EventKind;
use iceoryx2::prelude::*;
use rt_shell::ipc::Namespace;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

/// Where run directories live.
pub fn runs_base() -> PathBuf {
    std::env::temp_dir().join("wmr-stack")
}

/// Where iceoryx2 puts its shared memory.
pub const SHM_DIR: &str = "/dev/shm";

static NONCE: AtomicU32 = AtomicU32::new(0);

/// The namespace and directory of one run.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The iceoryx2 namespace (prefix + root).
    pub ns: Namespace,
    /// The run directory.
    pub dir: PathBuf,
}

impl RunDir {
    /// A fresh, unique run directory (created).
    pub fn create() -> std::io::Result<RunDir> {
        let pid = std::process::id();
        let nonce = (rt_shell::clock::mono_ns() / 1000 % 1_000_000) as u32 * 100
            + NONCE.fetch_add(1, Ordering::Relaxed) % 100;
        let prefix = format!("wmr{pid}x{nonce}_");
        let dir = runs_base().join(&prefix);
        std::fs::create_dir_all(dir.join("iox"))?;
        Ok(RunDir {
            ns: Namespace {
                prefix,
                root: dir.join("iox"),
            },
            dir,
        })
    }

    /// The resolved configuration file of the run.
    pub fn config_file(&self) -> PathBuf {
        self.dir.join("config.toml")
    }

    /// The timing report of a child.
    pub fn report_file(&self, process: &str) -> PathBuf {
        self.dir.join(format!("{process}.timing.json"))
    }

    /// Removes the run's iceoryx2 resources of dead nodes, its /dev/shm files and its directory.
    /// Returns the number of entries removed.
    pub fn remove(&self) -> usize {
        let n = remove_run(&self.ns.prefix, &self.dir);
        // The base directory too, when no other run is using it (fails harmlessly otherwise).
        let _ = std::fs::remove_dir(runs_base());
        n
    }
}

/// The supervisor pid in a run name `wmr<pid>x<nonce>_`.
pub fn pid_of(name: &str) -> Option<u32> {
    let rest = name.strip_prefix("wmr")?;
    let (pid, tail) = rest.split_once('x')?;
    let (nonce, _) = tail.split_once('_')?;
    nonce.parse::<u32>().ok()?;
    pid.parse().ok()
}

/// The run prefix a file name starts with, if it is one of ours.
fn prefix_of(name: &str) -> Option<String> {
    pid_of(name)?;
    let end = name.find('_')?;
    Some(name[..=end].to_string())
}

/// True while `pid` runs; a zombie (killed, not yet reaped by its parent) is dead.
fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => false,
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().next())
            .is_some_and(|state| state != "Z" && state != "X"),
    }
}

/// Removes dead nodes of a namespace the iceoryx2 way (their ports, services they alone held).
pub fn remove_dead_nodes(ns: &Namespace) {
    set_log_level_from_env_or(LogLevel::Error);
    let Ok(cfg) = ns.iox_config() else { return };
    let _ = Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Dead(view) = state {
            let _ = view.try_remove_stale_resources();
        }
        CallbackProgression::Continue
    });
}

/// How many nodes of a namespace belong to a live process.
pub fn live_nodes(ns: &Namespace) -> usize {
    set_log_level_from_env_or(LogLevel::Error);
    let Ok(cfg) = ns.iox_config() else { return 0 };
    let mut n = 0;
    let _ = Node::<ipc::Service>::list(&cfg, |state| {
        if matches!(state, NodeState::Alive(_)) {
            n += 1;
        }
        CallbackProgression::Continue
    });
    n
}

fn remove_run(prefix: &str, dir: &Path) -> usize {
    let mut removed = 0;
    if dir.join("iox").exists() {
        remove_dead_nodes(&Namespace {
            prefix: prefix.to_string(),
            root: dir.join("iox"),
        });
    }
    if let Ok(rd) = std::fs::read_dir(SHM_DIR) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix)
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    if dir.exists() && std::fs::remove_dir_all(dir).is_ok() {
        removed += 1;
    }
    removed
}

/// Removes the resources of every dead run (supervisor pid gone); one event per run cleaned.
pub fn clean_stale_runs() -> Vec<EventKind> {
    let mut prefixes = std::collections::BTreeSet::new();
    for base in [runs_base(), PathBuf::from(SHM_DIR)] {
        if let Ok(rd) = std::fs::read_dir(&base) {
            for e in rd.flatten() {
                if let Some(p) = prefix_of(&e.file_name().to_string_lossy()) {
                    prefixes.insert(p);
                }
            }
        }
    }
    let mut events = Vec::new();
    for prefix in prefixes {
        let Some(pid) = pid_of(&prefix) else { continue };
        if alive(pid) {
            continue;
        }
        let removed = remove_run(&prefix, &runs_base().join(&prefix));
        if removed > 0 {
            events.push(EventKind::StaleCleaned { prefix, removed });
        }
    }
    events
}

/// Files in /dev/shm that belong to the run `prefix` (for tests and diagnostics).
pub fn shm_files(prefix: &str) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(SHM_DIR) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                v.push(e.path());
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_names_parse() {
        assert_eq!(pid_of("wmr123x45_"), Some(123));
        assert_eq!(
            prefix_of("wmr123x45_abc_node.global_mgmt").as_deref(),
            Some("wmr123x45_")
        );
        assert_eq!(pid_of("iox2_abc"), None);
        assert_eq!(pid_of("wmrx1_"), None);
    }
}
