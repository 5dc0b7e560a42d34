//! The loop processes: spawning them (in their own process group, dying with the
//! supervisor) and reaping them.

use super::emit::Emitter;
use super::namespace::RunDir;
use super::{EventKind, LaunchError, RunOptions};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Command, ExitStatus, Stdio};

fn status_text(s: &ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(3), _) => "exit code 3: the state diverged".into(),
        (Some(2), _) => "exit code 2: configuration error".into(),
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(sig)) => format!("signal {sig}"),
        _ => "unknown status".into(),
    }
}

/// A spawned loop process.
pub(super) struct Proc {
    pub(super) name: &'static str,
    pub(super) child: Child,
    pub(super) status: Option<ExitStatus>,
}

/// Spawns the loop binary `name` of `opts.bin_dir` for `run`.
pub(super) fn spawn(
    run: &RunDir,
    opts: &RunOptions,
    name: &'static str,
) -> Result<Child, LaunchError> {
    let bin = opts.bin_dir.join(name);
    let mut cmd = Command::new(&bin);
    cmd.arg("--config")
        .arg(run.config_file())
        .arg("--namespace")
        .arg(&run.ns.prefix)
        .arg("--root")
        .arg(&run.ns.root)
        .arg("--clock")
        .arg(opts.clock.name())
        .arg("--report")
        .arg(run.report_file(name))
        .arg("--parent-pid")
        .arg(std::process::id().to_string())
        .stdin(Stdio::null())
        .process_group(0);
    die_with_supervisor(&mut cmd);
    cmd.spawn().map_err(|e| {
        LaunchError::Setup(format!(
            "cannot start {name} ({}): {e}; build the loops with `cargo build --release --workspace`",
            bin.display()
        ))
    })
}

/// Reaps children that exited; returns the first unexpected exit as a failure message.
pub(super) fn reap(procs: &mut [Proc], em: &mut Emitter, expected: bool) -> Option<String> {
    let mut failure = None;
    for p in procs.iter_mut() {
        if p.status.is_some() {
            continue;
        }
        if let Ok(Some(s)) = p.child.try_wait() {
            p.status = Some(s);
            let status = status_text(&s);
            let ok = expected && s.success();
            em.event(EventKind::ChildExit {
                process: p.name,
                status: status.clone(),
                expected: ok || expected,
            });
            if !expected && failure.is_none() {
                failure = Some(format!("{} exited ({status})", p.name));
            } else if expected && !s.success() {
                em.event(EventKind::Warning {
                    message: format!("{} exited after STOP with {status}", p.name),
                });
            }
        }
    }
    failure
}

/// Makes the child started by `cmd` receive SIGKILL when the supervisor dies
/// (PR_SET_PDEATHSIG, set between fork and exec), so no loop outlives it.
pub(super) fn die_with_supervisor(cmd: &mut Command) {
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGKILL as libc::c_ulong,
                0,
                0,
                0,
            );
            Ok(())
        });
    }
}
