//! The run's namespace on disk: a unique iceoryx2 prefix, the run directory, stale-run clean-up.
//!
//! A run is named `wmr<supervisor pid>x<nonce>_`. That name is the iceoryx2 prefix (every file in
//! /dev/shm of the run starts with it) and the name of the run directory under
//! `$TMPDIR/wmr-stack/`, which holds the resolved config, the children's timing reports and the
//! iceoryx2 root (`iox/`).
//!
//! Ownership is a lock, not a pid: before it makes anything, the supervisor takes an exclusive
//! `flock` on `$TMPDIR/wmr-stack/<name>.lock` ([`OwnerLock`]) and holds it for the life of the
//! run; the kernel releases it when the process dies, however it dies. A run whose lock can be
//! taken is dead (a reused pid changes nothing): before starting, the supervisor takes the lock
//! of every such run and removes its resources, first the iceoryx2 way (`Node::list`, then
//! `try_remove_stale_resources` on every dead node), then whatever is left (the `global_mgmt`
//! segment that iceoryx2 never removes, the directory), then the lock file. `replay play`
//! owns its namespace by the same lock, under `$TMPDIR/wmr-replay/`.

use super::events::EventKind;
use iceoryx2::prelude::*;
use rt_shell::ipc::Namespace;
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;

/// The exclusive, lifelong right to a namespace: an `flock(LOCK_EX)` on a lock file holding the
/// owner's pid (for messages only). Dropping it unlinks the file while still holding the lock,
/// then releases it; a dead owner's lock is released by the kernel and the file stays for the
/// next [`OwnerLock::try_take`] to claim.
#[derive(Debug)]
pub struct OwnerLock {
    file: std::fs::File,
    path: PathBuf,
}

/// Why a lock could not be taken.
#[derive(Debug)]
pub enum LockError {
    /// A live process holds it; its pid as written in the file.
    Held(String),
    /// The file could not be opened or created.
    Io(std::io::Error),
}

impl OwnerLock {
    /// Takes the lock at `path` (created if missing) without waiting.
    pub fn try_take(path: &Path) -> Result<OwnerLock, LockError> {
        use std::io::{Read, Seek, Write};
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(path)
                .map_err(LockError::Io)?;
            // SAFETY: flock on a descriptor this function owns.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Err(LockError::Held(holder.trim().to_string()));
            }
            // The previous owner's cleaner may have unlinked the file between our open and our
            // flock: then this lock is on a dead inode; start again.
            let same = match (file.metadata(), std::fs::metadata(path)) {
                (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                _ => false,
            };
            if !same {
                continue;
            }
            let _ = file.set_len(0);
            let _ = file.rewind();
            let _ = write!(file, "{}", std::process::id());
            return Ok(OwnerLock {
                file,
                path: path.to_path_buf(),
            });
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OwnerLock {
    fn drop(&mut self) {
        // Unlink while still holding the lock, then release it by closing.
        let _ = std::fs::remove_file(&self.path);
        let _ = &self.file;
    }
}

/// Where run directories live.
pub fn runs_base() -> PathBuf {
    std::env::temp_dir().join("wmr-stack")
}

/// Where iceoryx2 puts its shared memory.
pub const SHM_DIR: &str = "/dev/shm";

static NONCE: AtomicU32 = AtomicU32::new(0);

/// The namespace and directory of one run, owned by this process for as long as it lives.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The iceoryx2 namespace (prefix + root).
    pub ns: Namespace,
    /// The run directory.
    pub dir: PathBuf,
    lock: Arc<OwnerLock>,
}

/// The lock file of run `prefix`.
fn lock_path(prefix: &str) -> PathBuf {
    runs_base().join(format!("{prefix}.lock"))
}

impl RunDir {
    /// A fresh, unique run directory (created), its lock taken first.
    pub fn create() -> std::io::Result<RunDir> {
        let pid = std::process::id();
        std::fs::create_dir_all(runs_base())?;
        loop {
            let nonce = (rt_shell::clock::mono_ns() / 1000 % 1_000_000) as u32 * 100
                + NONCE.fetch_add(1, Ordering::Relaxed) % 100;
            let prefix = format!("wmr{pid}x{nonce}_");
            let lock = match OwnerLock::try_take(&lock_path(&prefix)) {
                Ok(l) => l,
                // The name is someone else's (a pid reused within the nonce's microsecond).
                Err(LockError::Held(_)) => continue,
                Err(LockError::Io(e)) => return Err(e),
            };
            let dir = runs_base().join(&prefix);
            std::fs::create_dir_all(dir.join("iox"))?;
            return Ok(RunDir {
                ns: Namespace {
                    prefix,
                    root: dir.join("iox"),
                },
                dir,
                lock: Arc::new(lock),
            });
        }
    }

    /// The lock file this run holds.
    pub fn lock_file(&self) -> &Path {
        self.lock.path()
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

/// The run prefix a file name starts with, if it is one of ours (`<prefix>.lock` included).
pub fn prefix_of(name: &str) -> Option<String> {
    pid_of(name)?;
    let end = name.find('_')?;
    Some(name[..=end].to_string())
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

/// Removes the resources of every dead run (its lock free, or no lock file at all); one event
/// per run cleaned. A live run's lock is held, so its files are never touched.
pub fn clean_stale_runs() -> Vec<EventKind> {
    let _ = std::fs::create_dir_all(runs_base());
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
        // Held while removing, so no new owner can start on the name meanwhile; dropping it
        // unlinks the lock file.
        let Ok(_dead) = OwnerLock::try_take(&lock_path(&prefix)) else {
            continue;
        };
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

    /// The tests here that clean (a cleaner that holds a dead run's lock makes another skip it).
    static CLEANERS: std::sync::Mutex<()> = std::sync::Mutex::new(());

    /// Before: a run was judged by its supervisor's pid, so a dead run whose pid had been
    /// reused (here: our own, alive) kept its files for ever. Now its free lock says dead.
    #[test]
    fn a_dead_run_with_a_reused_pid_is_cleaned() {
        let _one = CLEANERS.lock().unwrap_or_else(|e| e.into_inner());
        let prefix = format!("wmr{}x999999_", std::process::id());
        let dir = runs_base().join(&prefix);
        std::fs::create_dir_all(dir.join("iox")).unwrap();
        let shm = Path::new(SHM_DIR).join(format!("{prefix}test_segment"));
        std::fs::write(&shm, b"stale").unwrap();
        let events = clean_stale_runs();
        assert!(!dir.exists() && !shm.exists(), "stale run kept");
        assert!(!lock_path(&prefix).exists(), "its lock file is gone too");
        assert!(
            events.iter().any(
                |e| matches!(e, EventKind::StaleCleaned { prefix: p, removed } if *p == prefix && *removed == 2)
            ),
            "{events:?}"
        );
    }

    /// A live owner's lock is held: a cleaner (even in the same process: a flock belongs to
    /// the open file description) leaves its files alone, and they go with `remove`.
    #[test]
    fn a_live_run_is_never_cleaned() {
        let _one = CLEANERS.lock().unwrap_or_else(|e| e.into_inner());
        let run = RunDir::create().unwrap();
        let shm = Path::new(SHM_DIR).join(format!("{}test_segment", run.ns.prefix));
        std::fs::write(&shm, b"live").unwrap();
        clean_stale_runs();
        assert!(run.dir.exists() && shm.exists(), "a live run was cleaned");
        assert!(matches!(
            OwnerLock::try_take(run.lock_file()),
            Err(LockError::Held(ref pid)) if *pid == std::process::id().to_string()
        ));
        let lock = run.lock_file().to_path_buf();
        run.remove();
        assert!(!shm.exists() && !run.dir.exists());
        drop(run);
        assert!(!lock.exists(), "the lock file goes with its owner");
    }
}
