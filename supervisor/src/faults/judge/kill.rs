//! The criteria of a SIGKILL: of a loop ([`Fault::Kill`](super::Fault)) and of the supervisor
//! ([`Fault::KillSupervisor`](super::Fault)).

use super::common::{safe_after, Ctx, Findings};
use super::{KILL_DETECT_MS, SAFE_WITHIN_TICKS, SUPERVISOR_KILL_GONE_MS};

/// A SIGKILL of `target`: exit 1 with a failure naming it within [`KILL_DETECT_MS`]; for a
/// control loop the plant safe within its bound, applying the brake.
pub(super) fn judge_kill(c: &Ctx, target: &str, f: &mut Findings) {
    let (obs, reasons) = (c.obs, &mut f.reasons);
    if obs.exit_code != Some(1) {
        reasons.push(format!("exit code {:?}, expected 1", obs.exit_code));
    }
    if !c.failure.as_deref().is_some_and(|x| x.contains(target)) {
        reasons.push(format!(
            "the failure does not name {target}: {:?}",
            c.failure
        ));
    }
    if let (Some((start, _)), Some(f_ns)) = (c.inj, c.s.and_then(|s| s["failure_mono_ns"].as_u64()))
    {
        let d = f_ns.saturating_sub(start) as f64 / 1e6;
        f.detected_ms = Some(d);
        if d > KILL_DETECT_MS {
            reasons.push(format!("named after {d:.1} ms (limit {KILL_DETECT_MS} ms)"));
        }
    } else {
        reasons.push("no failure time in the summary".into());
    }
    if target != "plant" {
        // The velocity loop's death: the torque timeout and the SAFE latch, whichever
        // comes first. The position loop's: the SAFE latch, which waits for the kernel
        // to finish the process (its teardown took 3.5 ms once, 4 plant ticks), and at
        // the latest the velocity loop's stale-reference stop.
        let limit = if target == "outer_loop" {
            c.lim.stale_ticks
        } else {
            SAFE_WITHIN_TICKS
        };
        f.safe_after_ticks = c
            .inj
            .and_then(|(start, _)| safe_after(&obs.truths, start, 1000));
        match f.safe_after_ticks {
            Some(n) if n <= limit => {}
            Some(n) => reasons.push(format!("plant safe after {n} ticks (limit {limit})")),
            None => reasons.push("the plant never entered its safe state".into()),
        }
        c.brake_applied(reasons);
    }
}

/// A SIGKILL of the supervisor: every loop gone within [`SUPERVISOR_KILL_GONE_MS`], the log
/// recovers, the next run starts and removes the dead run's files.
pub(super) fn judge_supervisor_kill(c: &Ctx, f: &mut Findings) {
    let reasons = &mut f.reasons;
    match &c.obs.supervisor_kill {
        None => reasons.push("nothing observed after the kill".into()),
        Some(k) => {
            f.detected_ms = k.children_gone_ms;
            match k.children_gone_ms {
                Some(ms) if ms <= SUPERVISOR_KILL_GONE_MS => {}
                Some(ms) => reasons.push(format!(
                    "loops gone after {ms:.1} ms (limit {SUPERVISOR_KILL_GONE_MS} ms)"
                )),
                None => reasons.push("a loop process survived its supervisor".into()),
            }
            match k.recovered_messages {
                Some(n) if n > 0 => {}
                Some(_) => reasons.push("the recovered log holds no message".into()),
                None => reasons.push(format!(
                    "the log does not recover: {}",
                    k.recover_error.as_deref().unwrap_or("?")
                )),
            }
            if k.next_run_exit != Some(0) {
                reasons.push(format!("the next run exited {:?}", k.next_run_exit));
            }
            if !k.next_run_cleaned || k.leftover_files > 0 {
                reasons.push(format!(
                    "the dead run's files were not removed by the next run ({} left)",
                    k.leftover_files
                ));
            }
        }
    }
}
