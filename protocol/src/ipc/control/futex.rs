//! Futex words in shared memory: the one wait and the one wake every bell of the control
//! block is made of. Other processes wake the same words, so no call is `FUTEX_PRIVATE_FLAG`.

use std::io;
use std::sync::atomic::AtomicU32;
use std::time::Duration;

/// What a futex wait ended with. Callers re-check their condition after each of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// Woken, or the word had already changed.
    Changed,
    TimedOut,
    Interrupted,
}

/// One `futex(2)` call on a word in shared memory (no `FUTEX_PRIVATE_FLAG`: other processes
/// wake it).
fn futex(word: &AtomicU32, op: i32, val: u32, timeout: Option<&libc::timespec>, bits: u32) -> i64 {
    // SAFETY: the word is a live AtomicU32 in a mapping that outlives the call; the kernel
    // only reads it and the timespec, which outlives the call too.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            op,
            val,
            timeout.map_or(std::ptr::null(), |t| t as *const libc::timespec),
            std::ptr::null::<u32>(),
            bits,
        )
    }
}

fn wait_outcome(r: i64) -> Wake {
    if r == 0 {
        return Wake::Changed;
    }
    match io::Error::last_os_error().raw_os_error() {
        Some(libc::ETIMEDOUT) => Wake::TimedOut,
        Some(libc::EINTR) => Wake::Interrupted,
        _ => Wake::Changed,
    }
}

/// `FUTEX_WAIT`: sleeps while the word holds `seen`, for at most `timeout`. Returns at once
/// when the word no longer holds `seen`.
pub fn futex_wait(word: &AtomicU32, seen: u32, timeout: Duration) -> Wake {
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    wait_outcome(futex(word, libc::FUTEX_WAIT, seen, Some(&ts), 0))
}

/// `FUTEX_WAKE` for up to `n` waiters of `word`.
pub fn futex_wake(word: &AtomicU32, n: i32) {
    futex(word, libc::FUTEX_WAKE, n as u32, None, 0);
}
