//! CLOCK_MONOTONIC and the periodic timer.
//!
//! The timer keeps absolute deadlines: `next = previous + period`, never `now + period`, so a
//! late wake-up does not shift the schedule (DESIGN "Real time on Linux"). Waiting is
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`.

/// Nanoseconds per second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// CLOCK_MONOTONIC now, ns.
pub fn mono_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * NS_PER_S + ts.tv_nsec as u64
}

/// `timespec` of an instant or duration in ns.
pub fn timespec(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (ns / NS_PER_S) as libc::time_t,
        tv_nsec: (ns % NS_PER_S) as libc::c_long,
    }
}

/// Sleeps until the CLOCK_MONOTONIC instant `deadline_ns` (absolute; EINTR resumes the wait).
pub fn sleep_until(deadline_ns: u64) {
    let ts = timespec(deadline_ns);
    loop {
        // SAFETY: `ts` is a valid timespec; the remainder pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// One wake-up of a [`PeriodicTimer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Index of the period, from 0.
    pub index: u64,
    /// The deadline waited for, ns (CLOCK_MONOTONIC).
    pub deadline_ns: u64,
    /// When the thread actually ran again, ns.
    pub woke_ns: u64,
}

impl Wake {
    /// Wake-up latency against the deadline, ns (0 if early, which clock_nanosleep never is).
    pub fn latency_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.deadline_ns)
    }
}

/// Absolute-deadline periodic timer.
#[derive(Debug, Clone)]
pub struct PeriodicTimer {
    next_ns: u64,
    period_ns: u64,
    index: u64,
}

impl PeriodicTimer {
    /// First deadline at `start_ns`, then every `period_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        PeriodicTimer {
            next_ns: start_ns,
            period_ns: period_ns.max(1),
            index: 0,
        }
    }

    /// The deadline the next [`PeriodicTimer::wait`] sleeps until, ns.
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_ns
    }

    /// Sleeps until the next deadline, or until one of `fds` is readable, whichever comes first.
    /// Returns the wake-up (and advances the deadline) when the deadline came; `None` (the
    /// deadline unchanged) when an fd woke it first. `timer` is a [`DeadlineFd`] owned by the
    /// caller.
    pub fn wait_or(&mut self, timer: &DeadlineFd, fds: &[i32]) -> Option<Wake> {
        let deadline_ns = self.next_ns;
        timer.arm(deadline_ns);
        let mut all = [-1; 4];
        all[0] = timer.fd();
        for (slot, &fd) in all[1..].iter_mut().zip(fds) {
            *slot = fd;
        }
        loop {
            wait_readable(&all[..1 + fds.len().min(3)], None);
            let woke_ns = mono_ns();
            if woke_ns >= deadline_ns {
                timer.clear();
                return Some(self.advance(woke_ns));
            }
            if fds.iter().any(|&fd| wait_readable(&[fd], Some(0))) {
                return None;
            }
        }
    }

    /// Sleeps until the next deadline, then advances it by one period.
    pub fn wait(&mut self) -> Wake {
        let deadline_ns = self.next_ns;
        sleep_until(deadline_ns);
        self.advance(mono_ns())
    }

    /// The wake-up at `woke_ns` for the current deadline; the next deadline is one period on.
    fn advance(&mut self, woke_ns: u64) -> Wake {
        let w = Wake {
            index: self.index,
            deadline_ns: self.next_ns,
            woke_ns,
        };
        self.next_ns += self.period_ns;
        self.index += 1;
        w
    }
}

/// An absolute-deadline timer as a file descriptor (`timerfd_create(CLOCK_MONOTONIC)` armed with
/// `TFD_TIMER_ABSTIME`), so that a loop can wait for its deadline *or* an event in one `ppoll`
/// (the outer loop's catch-up wake-up). Readable once the deadline has passed.
#[derive(Debug)]
pub struct DeadlineFd {
    fd: i32,
}

impl DeadlineFd {
    /// A disarmed timer; `None` if the kernel refuses one.
    pub fn new() -> Option<DeadlineFd> {
        // SAFETY: timerfd_create takes a clock id and flags and returns a new fd or −1.
        let fd = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_CLOEXEC | libc::TFD_NONBLOCK,
            )
        };
        (fd >= 0).then_some(DeadlineFd { fd })
    }

    /// Arms the timer for the CLOCK_MONOTONIC instant `deadline_ns` (one shot); a deadline in
    /// the past makes it readable at once.
    pub fn arm(&self, deadline_ns: u64) {
        let spec = libc::itimerspec {
            it_interval: timespec(0),
            it_value: timespec(deadline_ns.max(1)),
        };
        // SAFETY: `spec` is a valid itimerspec; the old value pointer may be null.
        unsafe {
            libc::timerfd_settime(
                self.fd,
                libc::TFD_TIMER_ABSTIME,
                &spec,
                std::ptr::null_mut(),
            )
        };
    }

    /// Consumes the expiry (call once the fd polled readable).
    pub fn clear(&self) {
        let mut buf = [0u8; 8];
        // SAFETY: reads at most 8 bytes into `buf`; the fd is non-blocking, so a timer that has
        // not expired yet gives EAGAIN (and re-arming resets its count anyway).
        unsafe { libc::read(self.fd, buf.as_mut_ptr().cast(), 8) };
    }

    /// The file descriptor, for `ppoll`.
    pub fn fd(&self) -> i32 {
        self.fd
    }
}

impl Drop for DeadlineFd {
    fn drop(&mut self) {
        // SAFETY: the fd was opened by `new` and is closed once.
        unsafe { libc::close(self.fd) };
    }
}

/// Waits until one of `fds` is readable or `timeout_ns` passed (`None` = no timeout), with
/// nanosecond resolution (`ppoll`). Returns true when something is readable; EINTR counts as
/// a timeout (the caller re-checks its flags).
pub fn wait_readable(fds: &[i32], timeout_ns: Option<u64>) -> bool {
    wait_readable_mask(fds, timeout_ns) != 0
}

/// Like [`wait_readable`], but says which: bit i is set when `fds[i]` is readable (0 on a
/// timeout or EINTR). Lets a caller drain only the listeners that were notified.
pub fn wait_readable_mask(fds: &[i32], timeout_ns: Option<u64>) -> u32 {
    let mut pfds = [libc::pollfd {
        fd: -1,
        events: 0,
        revents: 0,
    }; 4];
    let n = fds.len().min(pfds.len());
    for (p, &fd) in pfds.iter_mut().zip(fds) {
        p.fd = fd;
        p.events = libc::POLLIN;
    }
    let ts = timeout_ns.map(timespec);
    let ts_ptr = ts
        .as_ref()
        .map(|t| t as *const libc::timespec)
        .unwrap_or(std::ptr::null());
    // SAFETY: `pfds` holds `n` valid pollfd entries; `ts_ptr` is null or points to `ts`.
    let rc = unsafe {
        libc::ppoll(
            pfds.as_mut_ptr(),
            n as libc::nfds_t,
            ts_ptr,
            std::ptr::null(),
        )
    };
    if rc <= 0 {
        return 0;
    }
    pfds[..n]
        .iter()
        .enumerate()
        .filter(|(_, p)| p.revents != 0)
        .fold(0, |m, (i, _)| m | (1 << i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadline_fd_fires_at_its_deadline() {
        let t = DeadlineFd::new().expect("timerfd");
        let deadline = mono_ns() + 2_000_000;
        t.arm(deadline);
        assert!(!wait_readable(&[t.fd()], Some(0)), "not yet");
        assert!(wait_readable(&[t.fd()], Some(1_000_000_000)));
        assert!(mono_ns() >= deadline);
        t.clear();
        assert!(!wait_readable(&[t.fd()], Some(0)), "cleared");
    }

    #[test]
    fn deadlines_advance_by_the_period_not_from_now() {
        let start = mono_ns() + 1_000_000;
        let mut t = PeriodicTimer::new(start, 500_000);
        let a = t.wait();
        let b = t.wait();
        assert_eq!(a.deadline_ns, start);
        assert_eq!(b.deadline_ns, start + 500_000);
        assert!(a.woke_ns >= a.deadline_ns && b.woke_ns >= b.deadline_ns);
        assert_eq!(t.next_deadline_ns(), start + 1_000_000);
    }
}
