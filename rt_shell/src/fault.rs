//! Fault injection for `supervisor faults`: SIGUSR1 makes a loop process publish its next
//! command (or state) with NaN in every float field, once per signal.
//!
//! This exists so that the fault campaign can prove, on the real binaries, that a receiver
//! rejects and counts a non-finite message (`msgs::messages::Finite`) and that the run goes on or
//! stops safely. Without a SIGUSR1 the hook does nothing; the handler only stores to an atomic
//! (async-signal-safe).

use std::sync::atomic::{AtomicU32, Ordering};

static PENDING: AtomicU32 = AtomicU32::new(0);

extern "C" fn on_sigusr1(_: libc::c_int) {
    PENDING.fetch_add(1, Ordering::SeqCst);
}

/// Installs the SIGUSR1 handler (call once at start-up).
pub fn install() {
    // SAFETY: the handler only increments an atomic; `sa` is zeroed and filled before use.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_sigusr1 as *const () as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        sa.sa_flags = libc::SA_RESTART;
        libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut());
    }
}

/// True (once per SIGUSR1 received) when the next published message must be NaN.
pub fn take_nan_request() -> bool {
    PENDING
        .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1))
        .is_ok()
}

/// `v` with every element replaced by NaN when `poison` is true.
pub fn poison<const N: usize>(v: [f64; N], poison: bool) -> [f64; N] {
    if poison {
        [f64::NAN; N]
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_signal_poisons_one_message() {
        install();
        assert!(!take_nan_request());
        // SAFETY: raising a signal whose handler was installed above.
        unsafe { libc::raise(libc::SIGUSR1) };
        assert!(take_nan_request());
        assert!(!take_nan_request());
        assert!(poison([1.0, 2.0], true).iter().all(|x| x.is_nan()));
        assert_eq!(poison([1.0, 2.0], false), [1.0, 2.0]);
    }
}
