//! The transfer's deadline timer, precise to tens of microseconds.
//!
//! tokio's timer wheel has a resolution of one millisecond and fires up to a millisecond
//! late; a retransmit timeout on loopback, or on a fast link, is a fraction of that. On Linux
//! the deadline is a `timerfd` (an hrtimer in the kernel) polled by tokio's reactor, so
//! waiting costs no CPU; elsewhere, and if the timerfd cannot be made, tokio's own timer is
//! used.

use tokio::time::{Instant, sleep_until};

pub struct DeadlineTimer {
    #[cfg(target_os = "linux")]
    fd: Option<tokio::io::unix::AsyncFd<linux::Fd>>,
}

impl DeadlineTimer {
    pub fn new() -> Self {
        DeadlineTimer {
            #[cfg(target_os = "linux")]
            fd: linux::Fd::new().and_then(|fd| {
                // SAFETY: `Fd` owns its timerfd, which stays open until the `AsyncFd` is
                // dropped, and `as_raw_fd` always returns that descriptor.
                unsafe {
                    tokio::io::unix::AsyncFd::register_with_interest(
                        fd,
                        tokio::io::Interest::READABLE,
                    )
                }
                .ok()
            }),
        }
    }

    /// Wait until `deadline`.
    pub async fn sleep_until(&mut self, deadline: Instant) {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return;
        }
        #[cfg(target_os = "linux")]
        if let Some(fd) = &self.fd
            && fd.get_ref().arm(left)
        {
            loop {
                let Ok(mut guard) = fd.readable().await else {
                    break;
                };
                if guard.try_io(|f| f.get_ref().take()).is_ok() {
                    return;
                }
            }
        }
        sleep_until(deadline).await
    }
}

impl Default for DeadlineTimer {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(target_os = "linux")]
mod linux {
    use nix::sys::time::TimeSpec;
    use nix::sys::timerfd::{ClockId, Expiration, TimerFd, TimerFlags, TimerSetTimeFlags};
    use std::os::fd::{AsFd, AsRawFd, RawFd};
    use std::time::Duration;

    pub struct Fd(TimerFd);

    impl Fd {
        pub fn new() -> Option<Fd> {
            TimerFd::new(
                ClockId::CLOCK_MONOTONIC,
                TimerFlags::TFD_NONBLOCK | TimerFlags::TFD_CLOEXEC,
            )
            .ok()
            .map(Fd)
        }

        /// Fire once after `after` (a new arming replaces the old one).
        pub fn arm(&self, after: Duration) -> bool {
            self.0
                .set(
                    Expiration::OneShot(TimeSpec::from_duration(after)),
                    TimerSetTimeFlags::empty(),
                )
                .is_ok()
        }

        /// Consume the expiry; `WouldBlock` if it has not fired yet.
        pub fn take(&self) -> std::io::Result<()> {
            let mut buf = [0u8; 8];
            match nix::unistd::read(self.0.as_fd(), &mut buf) {
                Ok(_) => Ok(()),
                Err(e) => Err(std::io::Error::from_raw_os_error(e as i32)),
            }
        }
    }

    impl AsRawFd for Fd {
        fn as_raw_fd(&self) -> RawFd {
            self.0.as_fd().as_raw_fd()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[tokio::test(flavor = "current_thread")]
    async fn never_fires_early_and_uses_the_kernel_timer_on_linux() {
        let mut t = DeadlineTimer::new();
        assert_eq!(t.fd.is_some(), cfg!(target_os = "linux"));
        for _ in 0..20 {
            let deadline = Instant::now() + Duration::from_micros(300);
            t.sleep_until(deadline).await;
            assert!(Instant::now() >= deadline);
        }
        // Re-arming replaces the earlier expiry: a long wait after a short one is long.
        let deadline = Instant::now() + Duration::from_millis(20);
        t.sleep_until(deadline).await;
        assert!(Instant::now() >= deadline);
    }
}
