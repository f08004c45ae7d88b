//! SIGINT and SIGTERM, the same for every chainsim process: the first asks for an orderly
//! stop (a session finishes its tick and reports, an agent leaves, a batch starts no new run),
//! the second abandons what still runs. Both only set flags that the loops poll.

use std::sync::Once;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};

/// Signals received.
static COUNT: AtomicUsize = AtomicUsize::new(0);
/// The number of the last signal received (0: none).
static LAST: AtomicI32 = AtomicI32::new(0);
/// Set by the first signal, or by [`request_stop`].
static STOP: AtomicBool = AtomicBool::new(false);
/// Set by the second signal.
static ABANDON: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(sig: libc::c_int) {
    LAST.store(sig, Ordering::SeqCst);
    if COUNT.fetch_add(1, Ordering::SeqCst) >= 1 {
        ABANDON.store(true, Ordering::SeqCst);
    }
    STOP.store(true, Ordering::SeqCst);
}

/// Whether a blocking call interrupted by a signal resumes (`SA_RESTART`) or returns early.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interrupt {
    /// The call resumes: for the launcher, whose waits read pipes and children.
    Resume,
    /// The call returns: the world's and the agents' futex waits then see the flag at once
    /// instead of after their timeout.
    Wake,
}

/// Installs the SIGINT and SIGTERM handlers (once per process; the first call's `interrupt`
/// holds) and returns the flag the first signal sets.
pub fn stop_on_signals(interrupt: Interrupt) -> &'static AtomicBool {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        use nix::sys::signal::{SaFlags, SigAction, SigHandler, SigSet, Signal, sigaction};
        let flags = match interrupt {
            Interrupt::Resume => SaFlags::SA_RESTART,
            Interrupt::Wake => SaFlags::empty(),
        };
        let action = SigAction::new(SigHandler::Handler(on_signal), flags, SigSet::empty());
        for sig in [Signal::SIGINT, Signal::SIGTERM] {
            // SAFETY: the handler only stores to atomics, which is async-signal-safe.
            if let Err(e) = unsafe { sigaction(sig, &action) } {
                tracing::warn!("cannot install a {sig} handler: {e}");
            }
        }
    });
    &STOP
}

/// Asks for the same orderly stop as a first signal (a dead launcher, for instance).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// The flag the second signal sets.
pub fn abandon() -> &'static AtomicBool {
    &ABANDON
}

/// Signals received so far.
pub fn count() -> usize {
    COUNT.load(Ordering::SeqCst)
}

/// The number of the last signal received (0: none).
pub fn last() -> i32 {
    LAST.load(Ordering::SeqCst)
}
