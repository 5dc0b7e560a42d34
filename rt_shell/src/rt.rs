//! Real-time set-up of the calling thread, and what was actually in force.
//!
//! Order: timer slack 1 ns, SCHED_FIFO at the configured priority
//! (`thread_priority::set_thread_priority_and_policy`, which really switches the policy, unlike
//! `ThreadPriority::set_for_current`), `mlockall(MCL_CURRENT | MCL_FUTURE)`, CPU affinity. Each
//! step may be refused by the OS (no CAP_SYS_NICE, RLIMIT_MEMLOCK, a CPU that does not exist):
//! the process then prints ONE warning line naming what was refused and runs on; the
//! [`RtInForce`] it returns reads the policy and priority back from the kernel, so the summary
//! reports what was in force, not what was asked for.

use serde::{Deserialize, Serialize};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy, ThreadPriority,
    ThreadPriorityValue, ThreadSchedulePolicy,
};

/// What a loop asks for (from `[realtime]` of the config).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtRequest {
    /// SCHED_FIFO priority 1..=99; 0 = stay at normal scheduling.
    pub priority: u8,
    /// Pin to this CPU; `None` = no affinity.
    pub cpu: Option<usize>,
    /// Lock all current and future pages.
    pub mlockall: bool,
}

impl RtRequest {
    /// The request of a loop's `[realtime.<loop>]` section (`mlockall` from `[realtime]`).
    pub fn of(l: &msgs::config::LoopRt, mlockall: bool) -> Self {
        RtRequest {
            priority: l.priority,
            cpu: l.cpu,
            mlockall,
        }
    }
}

/// What was actually in force after [`apply`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct RtInForce {
    /// Priority asked for (0 = normal).
    pub requested_priority: u8,
    /// Scheduling policy read back from the kernel: `SCHED_FIFO`, `SCHED_OTHER`, ….
    pub policy: String,
    /// Priority read back from the kernel (0 under SCHED_OTHER).
    pub priority: u8,
    /// Whether mlockall succeeded (false when not asked for).
    pub mlocked: bool,
    /// CPU the thread is pinned to, if affinity was asked for and set.
    pub cpu: Option<usize>,
    /// Timer slack read back, ns.
    pub timer_slack_ns: u64,
    /// What the OS refused, one entry per step.
    pub refused: Vec<String>,
}

/// Makes the calling process receive SIGKILL when its parent dies (PR_SET_PDEATHSIG), and exits
/// at once if the parent is already gone (re-parented to init or a subreaper).
pub fn die_with_parent(expected_parent: Option<u32>) {
    // SAFETY: prctl with PR_SET_PDEATHSIG and a signal number has no memory effects.
    unsafe {
        libc::prctl(
            libc::PR_SET_PDEATHSIG,
            libc::SIGKILL as libc::c_ulong,
            0,
            0,
            0,
        )
    };
    if let Some(p) = expected_parent {
        // SAFETY: getppid cannot fail.
        if unsafe { libc::getppid() } as u32 != p {
            std::process::exit(1);
        }
    }
}

fn policy_name(p: libc::c_int) -> &'static str {
    match p {
        libc::SCHED_FIFO => "SCHED_FIFO",
        libc::SCHED_RR => "SCHED_RR",
        libc::SCHED_OTHER => "SCHED_OTHER",
        libc::SCHED_BATCH => "SCHED_BATCH",
        libc::SCHED_IDLE => "SCHED_IDLE",
        _ => "unknown",
    }
}

/// Reads the calling thread's policy and priority back from the kernel.
pub fn current_policy() -> (String, u8) {
    // SAFETY: pthread_self is always valid; `param` is a valid out-pointer.
    unsafe {
        let mut policy: libc::c_int = 0;
        let mut param = libc::sched_param { sched_priority: 0 };
        if libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) != 0 {
            return ("unknown".into(), 0);
        }
        (
            policy_name(policy).to_string(),
            param.sched_priority.clamp(0, 255) as u8,
        )
    }
}

/// Applies `req` to the calling thread (and, for mlockall, the process). `who` names the
/// process in the one warning line printed to stderr when the OS refused something.
pub fn apply(who: &str, req: RtRequest) -> RtInForce {
    let mut refused = Vec::new();
    // SAFETY: prctl(PR_SET_TIMERSLACK, 1) only changes this thread's timer slack.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) } != 0 {
        refused.push(format!(
            "timer slack 1 ns: {}",
            std::io::Error::last_os_error()
        ));
    }
    if req.priority > 0 {
        let result = ThreadPriorityValue::try_from(req.priority)
            .map_err(|e| e.to_string())
            .and_then(|v| {
                set_thread_priority_and_policy(
                    thread_native_id(),
                    ThreadPriority::Crossplatform(v),
                    ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                )
                .map_err(|e| format!("{e:?}"))
            });
        if let Err(e) = result {
            refused.push(format!("SCHED_FIFO priority {}: {e}", req.priority));
        }
    }
    let mut mlocked = false;
    if req.mlockall {
        // SAFETY: mlockall has no memory-safety preconditions.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            mlocked = true;
        } else {
            refused.push(format!("mlockall: {}", std::io::Error::last_os_error()));
        }
    }
    let mut cpu = None;
    if let Some(c) = req.cpu {
        // SAFETY: `set` is a zeroed cpu_set_t, filled with CPU_SET for one index below
        // CPU_SETSIZE; sched_setaffinity(0) applies it to the calling thread.
        let ok = c < libc::CPU_SETSIZE as usize
            && unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(c, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            };
        if ok {
            cpu = Some(c);
        } else {
            refused.push(format!(
                "affinity to CPU {c}: {}",
                std::io::Error::last_os_error()
            ));
        }
    }
    // SAFETY: PR_GET_TIMERSLACK takes no pointer and returns the slack.
    let slack = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    let (policy, priority) = current_policy();
    if !refused.is_empty() {
        eprintln!(
            "{who}: warning: the OS refused {}; running on with {policy} priority {priority}",
            refused.join("; ")
        );
    }
    RtInForce {
        requested_priority: req.priority,
        policy,
        priority,
        mlocked,
        cpu,
        timer_slack_ns: slack.max(0) as u64,
        refused,
    }
}
