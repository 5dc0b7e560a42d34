//! Helpers shared by the workspace-level integration tests (in `tests/tests/`).

pub mod bus_support;
pub mod live_support;
pub mod outside_laws;
pub mod record_support;
pub mod sim_support;

/// Helpers of the MCAP tests (`tests/tests/mcap.rs`): the release binary, a Python venv with
/// the official `mcap` reader, and a scratch directory under `target/`.
pub mod mcap_support {
    use std::path::{Path, PathBuf};
    use std::process::Command;

    /// The workspace's `target/` directory.
    pub fn target_dir() -> PathBuf {
        std::env::var_os("CARGO_TARGET_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"))
    }

    /// `target/release/supervisor` (the README's test command builds it first).
    pub fn supervisor_bin() -> PathBuf {
        let p = target_dir().join("release/supervisor");
        assert!(
            p.exists(),
            "{} is missing: run `cargo build --release --workspace` first",
            p.display()
        );
        p
    }

    /// A fresh scratch directory `target/mcap-tests/<name>`.
    pub fn scratch(name: &str) -> PathBuf {
        let d = target_dir().join("mcap-tests").join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create scratch dir");
        d
    }

    /// Python packages of the interop test.
    pub const PY_PACKAGES: [&str; 2] = ["mcap", "mcap-protobuf-support"];

    /// The Python interpreter of `target/py-venv`, created with `python3 -m venv` and the
    /// [`PY_PACKAGES`] installed when missing; reused afterwards.
    pub fn python_venv() -> Result<PathBuf, String> {
        let venv = target_dir().join("py-venv");
        let py = venv.join("bin/python");
        let has = |py: &Path| {
            Command::new(py)
                .args(["-c", "import mcap, mcap_protobuf.decoder"])
                .status()
                .map(|s| s.success())
                .unwrap_or(false)
        };
        if py.exists() && has(&py) {
            return Ok(py);
        }
        let run = |cmd: &mut Command| -> Result<(), String> {
            let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!(
                    "{cmd:?} failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                ))
            }
        };
        if !py.exists() {
            run(Command::new("python3").arg("-m").arg("venv").arg(&venv))?;
        }
        run(Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(PY_PACKAGES))?;
        if has(&py) {
            Ok(py)
        } else {
            Err(format!(
                "{} cannot import mcap after pip install",
                py.display()
            ))
        }
    }
}

/// Helpers of the multi-process stack tests (`tests/tests/stack.rs`): the release binaries,
/// running `supervisor` with a scratch working directory, one stack at a time.
pub mod stack_support {
    use std::path::PathBuf;
    use std::process::{Command, Output};
    use std::sync::atomic::{AtomicU32, Ordering};

    /// A binary of `target/release`, with a clear message when it was not built.
    pub fn release_bin(name: &str) -> PathBuf {
        let p = super::mcap_support::target_dir().join("release").join(name);
        assert!(
            p.exists(),
            "{} is missing: run `cargo build --release --workspace` before `cargo test --release --workspace`",
            p.display()
        );
        p
    }

    /// `supervisor` with the three loop binaries next to it (checked).
    pub fn supervisor() -> Command {
        for b in ["plant", "inner_loop", "outer_loop"] {
            release_bin(b);
        }
        static N: AtomicU32 = AtomicU32::new(0);
        let mut c = Command::new(release_bin("supervisor"));
        // Its own working directory (where `supervisor run` puts its default MCAP log).
        let n = N.fetch_add(1, Ordering::Relaxed);
        c.current_dir(scratch(&format!("cwd-{n}")));
        c
    }

    /// A fresh (emptied) scratch directory `target/stack-tests/<name>`.
    pub fn scratch(name: &str) -> PathBuf {
        let d = super::mcap_support::target_dir()
            .join("stack-tests")
            .join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("create scratch dir");
        d
    }

    /// Held while a test runs its stack: an exclusive `flock` on
    /// `target/stack-tests/one-stack.lock`, released when dropped (or when the test process
    /// dies, by the kernel).
    pub struct OneStack {
        _file: std::fs::File,
    }

    /// Serialises the tests that start real-time stacks (2 vCPUs: concurrent stacks would
    /// distort each other's rates), and with them the tests that load every core (the
    /// emulated fault campaigns), which would starve a stack's catch-up. A lock file, not a
    /// mutex: cargo runs the test binaries one after another, but a second `cargo test` (or
    /// `cargo test -- --test-threads` across binaries under nextest) must wait too. Each call
    /// opens the file anew, so two threads of one binary also exclude each other (a `flock`
    /// belongs to the open file description).
    pub fn one_stack_at_a_time() -> OneStack {
        use std::os::fd::AsRawFd;
        let dir = super::mcap_support::target_dir().join("stack-tests");
        std::fs::create_dir_all(&dir).expect("create target/stack-tests");
        let path = dir.join("one-stack.lock");
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
        loop {
            // SAFETY: flock on a descriptor this function owns.
            let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
            if r == 0 {
                break;
            }
            let e = std::io::Error::last_os_error();
            assert!(
                e.kind() == std::io::ErrorKind::Interrupted,
                "flock {}: {e}",
                path.display()
            );
        }
        OneStack { _file: file }
    }

    /// A recorded stack run of a test. Bind `lock` to a name (`lock: _lock`), not to `_`: the
    /// other stacks wait while it lives.
    pub struct RecordedRun {
        /// `supervisor run --json`, started and ready.
        pub run: Background,
        /// Its log, `target/stack-tests/<tag>/run.mcap`.
        pub log: PathBuf,
        /// [`one_stack_at_a_time`]'s lock.
        pub lock: OneStack,
    }

    /// One stack at a time, `supervisor run` for `seconds` recorded to
    /// `target/stack-tests/<tag>/run.mcap`, once its stack is ready.
    pub fn recorded_run(tag: &str, seconds: &str) -> RecordedRun {
        let lock = one_stack_at_a_time();
        let log = scratch(tag).join("run.mcap");
        RecordedRun {
            run: Background::ready(seconds, Some(&log)),
            log,
            lock,
        }
    }

    /// One stall of a [`stalled_run`]: `after_ms` after the previous one (or the stack's
    /// start), the processes named stopped (SIGSTOP) for `ms`, then continued.
    pub type Stall<'a> = (u64, &'a [&'a str], u64);

    /// [`recorded_run`] with `stalls` applied one after another, to its successful end
    /// ([`Background::finish_ok`]): its `--json` summary, its log, and the lock, which the
    /// caller holds while it judges the log.
    pub fn stalled_run(
        tag: &str,
        seconds: &str,
        stalls: &[Stall],
    ) -> (serde_json::Value, PathBuf, OneStack) {
        let RecordedRun { run, log, lock } = recorded_run(tag, seconds);
        for &(after_ms, processes, ms) in stalls {
            std::thread::sleep(std::time::Duration::from_millis(after_ms));
            run.stall(processes, ms);
        }
        (run.finish_ok(), log, lock)
    }

    /// `supervisor ARGS…` to its end, which must succeed (`what` names it if it does not).
    pub fn supervisor_ok(args: &[&str], what: &str) -> Output {
        let o = supervisor().args(args).output().expect("spawn supervisor");
        assert!(o.status.success(), "{what} failed:\n{}", describe(&o));
        o
    }

    /// Output as text, for assertion messages.
    pub fn describe(o: &Output) -> String {
        format!(
            "status {:?}\n--- stdout\n{}\n--- stderr\n{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    }

    /// The JSON object printed by `--json` (the last line of stdout starting with `{`).
    pub fn json(o: &Output) -> serde_json::Value {
        let text = String::from_utf8_lossy(&o.stdout);
        let line = text
            .lines()
            .rev()
            .find(|l| l.starts_with('{'))
            .unwrap_or_else(|| panic!("no JSON on stdout:\n{}", describe(o)));
        serde_json::from_str(line).unwrap_or_else(|e| panic!("bad JSON ({e}):\n{}", describe(o)))
    }

    /// A `supervisor run --json` in the background, with its stderr read line by line
    /// (`WMR_VERBOSE=1`, so the children's pids are printed).
    pub struct Background {
        /// The `supervisor run` process.
        pub child: std::process::Child,
        lines: std::sync::mpsc::Receiver<String>,
        /// Every stderr line seen so far.
        pub seen: Vec<String>,
    }

    impl Background {
        /// Starts `supervisor run --json EXTRA…`.
        pub fn start(extra: &[&str]) -> Background {
            let mut args = vec!["run", "--json"];
            args.extend_from_slice(extra);
            Background::spawn(&args)
        }

        /// Starts `supervisor run --json --duration SECONDS` (recorded to `log` when given)
        /// and waits until the stack is ready.
        pub fn ready(seconds: &str, log: Option<&std::path::Path>) -> Background {
            let mut args = vec!["--duration", seconds];
            if let Some(log) = log {
                args.extend(["--out", log.to_str().expect("a UTF-8 log path")]);
            }
            let mut run = Background::start(&args);
            run.wait_ready();
            run
        }

        /// Starts `supervisor ARGS…` (any command) with its stderr read line by line.
        pub fn spawn(args: &[&str]) -> Background {
            use std::io::{BufRead, BufReader};
            let mut child = supervisor()
                .args(args)
                .env("WMR_VERBOSE", "1")
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .expect("spawn supervisor");
            let err = child.stderr.take().expect("stderr");
            let (tx, lines) = std::sync::mpsc::channel();
            std::thread::spawn(move || {
                for line in BufReader::new(err).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        break;
                    }
                }
            });
            Background {
                child,
                lines,
                seen: Vec::new(),
            }
        }

        /// Reads stderr until a line contains `what` (60 s at most, then panics).
        pub fn wait_for(&mut self, what: &str) {
            loop {
                match self.lines.recv_timeout(std::time::Duration::from_secs(60)) {
                    Ok(l) => {
                        let done = l.contains(what);
                        self.seen.push(l);
                        if done {
                            return;
                        }
                    }
                    Err(e) => panic!(
                        "no line containing {what:?} ({e}); stderr so far:\n{}",
                        self.seen.join("\n")
                    ),
                }
            }
        }

        /// The last stderr line seen that contains `what`.
        pub fn line_with(&self, what: &str) -> Option<&str> {
            self.seen
                .iter()
                .rev()
                .find(|l| l.contains(what))
                .map(String::as_str)
        }

        /// Waits until the stack has started.
        pub fn wait_ready(&mut self) {
            self.wait_for("): plant, inner_loop, outer_loop ready");
        }

        /// The pid of a loop process (from its `spawned` line).
        pub fn pid(&self, process: &str) -> i32 {
            let key = format!("{process} spawned (pid ");
            self.seen
                .iter()
                .find_map(|l| {
                    l.split_once(&key)
                        .and_then(|(_, r)| r.trim_end_matches(')').parse().ok())
                })
                .unwrap_or_else(|| panic!("no pid of {process} in:\n{}", self.seen.join("\n")))
        }

        /// Sends `sig` (`-STOP`, `-KILL`, …) to the processes named.
        pub fn signal(&self, processes: &[&str], sig: &str) {
            for p in processes {
                kill(self.pid(p), sig);
            }
        }

        /// Sends `sig` (`-INT`, …) to the background process itself.
        pub fn signal_self(&self, sig: &str) {
            kill(self.child.id() as i32, sig);
        }

        /// SIGSTOP of the processes named for `ms`, then SIGCONT.
        pub fn stall(&self, processes: &[&str], ms: u64) {
            self.signal(processes, "-STOP");
            std::thread::sleep(std::time::Duration::from_millis(ms));
            self.signal(processes, "-CONT");
        }

        /// [`Self::stall`] where the processes may already be gone (a run that has stopped by
        /// itself): false, and nothing sent, if `kill -0` finds one of them missing.
        pub fn stall_if_alive(&self, processes: &[&str], ms: u64) -> bool {
            let alive = processes.iter().all(|p| {
                Command::new("kill")
                    .args(["-0", &self.pid(p).to_string()])
                    .stderr(std::process::Stdio::null())
                    .status()
                    .is_ok_and(|s| s.success())
            });
            if alive {
                self.stall(processes, ms);
            }
            alive
        }

        /// Waits for the end; returns the output and every stderr line. The reader thread may
        /// not have read the last lines when the child exits (a race seen once in CI: the
        /// summary's last lines missing), so this reads on until the pipe closes (every process
        /// holding it has exited), for at most 10 s.
        pub fn finish(mut self) -> (Output, String) {
            let o = self.child.wait_with_output().expect("wait");
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
            loop {
                let left = deadline.saturating_duration_since(std::time::Instant::now());
                match self.lines.recv_timeout(left) {
                    Ok(line) => self.seen.push(line),
                    Err(_) => break,
                }
            }
            (o, self.seen.join("\n"))
        }

        /// [`Self::finish`] of a run that must succeed: its `--json` summary.
        pub fn finish_ok(self) -> serde_json::Value {
            let (o, stderr) = self.finish();
            assert!(o.status.success(), "the run failed:\n{stderr}");
            json(&o)
        }

        /// [`Self::finish`] of a run that must fail (exit 1) with a stderr line naming
        /// `named`: its `--json` summary.
        pub fn finish_failed(self, named: &str) -> serde_json::Value {
            let (o, stderr) = self.finish();
            assert_eq!(o.status.code(), Some(1), "stderr:\n{stderr}");
            assert!(
                stderr.contains(named),
                "stderr does not say {named:?}:\n{stderr}"
            );
            json(&o)
        }
    }

    /// The first line where `a` and `b` differ: its number (1-based) and both lines
    /// (`<length>` where one text ends first); None when they are equal.
    pub fn first_difference<'a>(a: &'a str, b: &'a str) -> Option<(usize, &'a str, &'a str)> {
        if a == b {
            return None;
        }
        let (i, (x, y)) = a
            .lines()
            .zip(b.lines())
            .enumerate()
            .find(|(_, (x, y))| x != y)
            .unwrap_or((0, ("<length>", "<length>")));
        Some((i + 1, x, y))
    }

    /// `supervisor replay resim LOG` reproduces the log bit for bit (exit 0).
    pub fn resim_identical(log: &std::path::Path) {
        let r = supervisor()
            .args(["replay", "resim"])
            .arg(log)
            .output()
            .expect("resim");
        assert!(
            r.status.success(),
            "resim of {} is not identical:\n{}{}",
            log.display(),
            String::from_utf8_lossy(&r.stdout),
            String::from_utf8_lossy(&r.stderr)
        );
    }

    /// `supervisor sim OPTIONS --trace DIR/sim.csv` and `supervisor run --clock lockstep
    /// OPTIONS RUN_EXTRA --trace DIR/run.csv`, both of which must succeed: both traces, and the
    /// run's output.
    pub fn sim_and_lockstep(
        dir: &std::path::Path,
        options: &[&str],
        run_extra: &[&str],
    ) -> (String, String, Output) {
        let (sim_csv, run_csv) = (dir.join("sim.csv"), dir.join("run.csv"));
        let o = supervisor()
            .arg("sim")
            .args(options)
            .arg("--trace")
            .arg(&sim_csv)
            .output()
            .expect("spawn supervisor sim");
        assert!(o.status.success(), "sim failed:\n{}", describe(&o));
        let o = supervisor()
            .args(["run", "--clock", "lockstep"])
            .args(options)
            .args(run_extra)
            .arg("--trace")
            .arg(&run_csv)
            .output()
            .expect("spawn supervisor run");
        assert!(o.status.success(), "lockstep run failed:\n{}", describe(&o));
        (
            std::fs::read_to_string(sim_csv).expect("sim trace"),
            std::fs::read_to_string(run_csv).expect("run trace"),
            o,
        )
    }

    /// `kill SIG PID`, asserting that it was delivered.
    pub fn kill(pid: i32, sig: &str) {
        let s = Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .expect("kill");
        assert!(s.success(), "kill {sig} {pid}");
    }

    /// /dev/shm entries whose name starts with `prefix`.
    pub fn shm_with_prefix(prefix: &str) -> Vec<String> {
        std::fs::read_dir("/dev/shm")
            .map(|rd| {
                rd.flatten()
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| n.starts_with(prefix))
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// The embedded default configuration with dotted-key overrides, as `--set` applies them (the
/// simulation tests' one way to make a configuration).
pub fn config(sets: &[(&str, &str)]) -> msgs::config::Config {
    let o: Vec<msgs::config::Override> = sets
        .iter()
        .map(|(k, v)| msgs::config::Override {
            key: k.to_string(),
            value: v.to_string(),
        })
        .collect();
    msgs::config::Config::from_toml_str("", msgs::config::EMBEDDED, &o)
        .expect("valid test configuration")
}
