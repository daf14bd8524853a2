//! Process-wide settings of the world and agent processes: the fd limit, the stop signals, the
//! scheduling priority and iceoryx2's log level.

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::prelude::*;

/// Raises the soft `RLIMIT_NOFILE` to the hard limit; returns the new soft limit. The world
/// needs it: it holds ~6 fds per agent, and running out is silent in iceoryx2 (robots just stop
/// getting snapshots).
pub fn raise_fd_limit() -> u64 {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: plain getrlimit/setrlimit on a local struct.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) != 0 {
            return 0;
        }
        lim.rlim_cur = lim.rlim_max;
        libc::setrlimit(libc::RLIMIT_NOFILE, &lim);
        libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim);
    }
    lim.rlim_cur
}

/// Set by the stop handler.
static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// Installs a SIGINT/SIGTERM handler that only sets a flag ([`stop_requested`]). Without
/// `SA_RESTART`, a blocking WaitSet wait returns early, so the process stops promptly and still
/// cleans up its shared memory.
pub fn install_stop_handler() {
    // SAFETY: a zeroed sigaction with a handler that only stores to an atomic.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_stop_signal as *const () as usize;
        sa.sa_flags = 0;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGINT, &sa, std::ptr::null_mut());
        libc::sigaction(libc::SIGTERM, &sa, std::ptr::null_mut());
    }
}

/// True once SIGINT or SIGTERM arrived (after [`install_stop_handler`]).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Gives the calling process (the world) real-time round-robin scheduling, so hundreds of
/// busy agent processes cannot starve the referee's tick loop of CPU; falls back to a nice
/// value of -10, then to nothing. Returns what was obtained.
pub fn raise_priority() -> &'static str {
    // SAFETY: plain scheduler calls on the calling process with a valid sched_param.
    unsafe {
        let param = libc::sched_param { sched_priority: 10 };
        if libc::sched_setscheduler(0, libc::SCHED_RR, &param) == 0 {
            return "SCHED_RR";
        }
        if libc::setpriority(libc::PRIO_PROCESS, 0, -10) == 0 {
            return "nice -10";
        }
    }
    "default"
}

/// Quiets iceoryx2's console logging to warnings and errors (`IOX2_LOG_LEVEL` overrides).
pub fn quiet_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}
