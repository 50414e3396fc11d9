//! The clocks every stage shares: CLOCK_MONOTONIC stamps that compare across the processes of one
//! machine, the calling thread's CPU time, and elapsed milliseconds.

use std::time::Instant;

/// CLOCK_MONOTONIC in nanoseconds: the clock every stage stamps messages with, comparable across
/// the processes of one machine (an [`Instant`]'s origin is private to its process).
#[cfg(target_os = "linux")]
pub fn now_ns() -> u64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Nanoseconds since this process first asked (no shared monotonic clock on this platform, so
/// stamps compare only within one process).
#[cfg(not(target_os = "linux"))]
pub fn now_ns() -> u64 {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    EPOCH.get_or_init(Instant::now).elapsed().as_nanos() as u64
}

/// CPU time consumed by the calling thread (CLOCK_THREAD_CPUTIME_ID), milliseconds; 0 where the
/// platform has no such clock.
pub fn thread_cpu_ms() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
        t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6
    }
    #[cfg(not(target_os = "linux"))]
    {
        0.0
    }
}

/// Milliseconds elapsed since `t`.
pub fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clocks_advance() {
        let (a, t) = (now_ns(), Instant::now());
        let c = thread_cpu_ms();
        let mut x = 0u64;
        while ms_since(t) < 5.0 {
            x = x.wrapping_add(std::hint::black_box(1));
        }
        assert!(x > 0);
        let dt_ns = now_ns() - a;
        assert!(dt_ns >= 5_000_000, "{dt_ns} ns");
        assert!(thread_cpu_ms() >= c);
    }
}
