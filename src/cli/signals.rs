//! Stopping a run by a signal. SIGINT (Ctrl-C) and SIGTERM (what `kill`,
//! `docker stop`, systemd and Slurm's time limit send) both ask the run to
//! stop after the current step, with every output intact, a checkpoint and
//! the summary written; the process then exits with 128 + the signal's
//! number (130, 143). A second signal a second or more after the first
//! exits at once (the last checkpoint stays); one sooner is the same request
//! delivered twice (`timeout -s INT` signals the process and then its
//! process group), not a second one.
//!
//! The handler runs in signal context, so it only touches atomics and calls
//! the async-signal-safe `clock_gettime` and `_exit`.

use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};

/// Set by the first signal; the run loop stops at the end of its step.
pub static INTERRUPT: AtomicBool = AtomicBool::new(false);
/// The first signal's number (0: none yet).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// When the first signal came, monotonic nanoseconds (0: none yet).
static FIRST_NS: AtomicU64 = AtomicU64::new(0);

/// Installs the handler for SIGINT and SIGTERM.
pub fn install() {
    #[cfg(unix)]
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is valid; the handler is an
        // `extern "C" fn(c_int)` that is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            action.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    let now = monotonic_ns().max(1);
    match FIRST_NS.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
        Ok(_) => {
            SIGNAL.store(sig, Ordering::SeqCst);
            INTERRUPT.store(true, Ordering::SeqCst);
        }
        Err(first) if now.saturating_sub(first) >= 1_000_000_000 => {
            // SAFETY: _exit is async-signal-safe
            unsafe { libc::_exit(exit_code().into()) }
        }
        Err(_) => {}
    }
}

#[cfg(unix)]
fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The exit code of a run a signal stopped: 128 + the signal's number
/// (130 for SIGINT, 143 for SIGTERM).
pub fn exit_code() -> u8 {
    match SIGNAL.load(Ordering::SeqCst) {
        s @ 1..=127 => 128 + s as u8,
        _ => 130,
    }
}

/// For the commands that only print (`systems`, `check`, `status`,
/// `collect`): a closed pipe on stdout (`cellflow systems | head`) ends the
/// process quietly, as it does a Unix tool, instead of the panic that Rust's
/// ignored SIGPIPE turns a failed print into. (A run keeps SIGPIPE ignored:
/// it is never killed half-way through a step by its reader going away.)
pub fn quiet_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE is always sound
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
