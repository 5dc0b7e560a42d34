//! Fault injection for `supervisor faults`: SIGUSR1 makes a loop process publish its next
//! command (or state) with NaN in every float field, once per signal.
//!
//! This exists so that the fault campaign can prove, on the real binaries, that a receiver
//! rejects and counts a non-finite message (`wire::messages::Finite`) and that the run goes on or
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

/// `m` with every float field ([`wire::messages::FloatFields`], the header's time included)
/// set to NaN when `poison` is true: what a loop publishes for one SIGUSR1.
pub fn poison_fields<T: wire::messages::FloatFields>(mut m: T, poison: bool) -> T {
    if poison {
        for (_, set) in T::FLOAT_FIELDS {
            set(&mut m, f64::NAN);
        }
    }
    m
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
    }

    /// Every float field of every bus message is NaN after poisoning: with all the others put
    /// back to 0, each one alone still makes the message non-finite. Before, the plant poisoned
    /// only its pose (the wheel speeds went out finite).
    #[test]
    fn poisoning_sets_every_float_field() {
        use wire::messages::{
            Finite, FloatFields, InnerStatus, OuterStatus, PlantState, PlantTruth, VelocityRef,
            WheelTorque,
        };
        fn each<T: FloatFields + Finite + Default + Copy>() {
            let p = poison_fields(T::default(), true);
            assert!(!p.is_finite());
            for (i, (name, _)) in T::FLOAT_FIELDS.iter().enumerate() {
                let mut only = p;
                for (j, (_, set)) in T::FLOAT_FIELDS.iter().enumerate() {
                    if j != i {
                        set(&mut only, 0.0);
                    }
                }
                assert!(!only.is_finite(), "{name} was not poisoned");
            }
            assert!(poison_fields(T::default(), false).is_finite());
        }
        each::<PlantState>();
        each::<PlantTruth>();
        each::<WheelTorque>();
        each::<InnerStatus>();
        each::<VelocityRef>();
        each::<OuterStatus>();
    }
}
