//! The launcher's SIGINT and SIGTERM: the first asks for an orderly stop (a run finishes its
//! tick and reports; a batch launches no new run), the second abandons what still runs (a
//! batch's running sessions stop too). The exit status of an interrupted command is
//! 128 + the signal's number, the shell's convention: 130 for SIGINT, 143 for SIGTERM.

use std::process::ExitCode;
use std::sync::Once;
use std::sync::atomic::{AtomicBool, AtomicI32, AtomicUsize, Ordering};

/// Signals received.
static COUNT: AtomicUsize = AtomicUsize::new(0);
/// The number of the last signal received (0: none).
static LAST: AtomicI32 = AtomicI32::new(0);
/// Set by the first signal.
static STOP: AtomicBool = AtomicBool::new(false);
/// Set by the second signal.
static ABANDON: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(sig: nix::libc::c_int) {
    LAST.store(sig, Ordering::SeqCst);
    if COUNT.fetch_add(1, Ordering::SeqCst) >= 1 {
        ABANDON.store(true, Ordering::SeqCst);
    }
    STOP.store(true, Ordering::SeqCst);
}

/// Installs the SIGINT and SIGTERM handlers (once) and returns the flag the first signal
/// sets, which sessions poll once per tick.
pub fn stop_on_signals() -> &'static AtomicBool {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        use nix::sys::signal::{SaFlags, SigAction, SigHandler, SigSet, Signal, sigaction};
        let action = SigAction::new(
            SigHandler::Handler(on_signal),
            SaFlags::SA_RESTART,
            SigSet::empty(),
        );
        for sig in [Signal::SIGINT, Signal::SIGTERM] {
            // SAFETY: the handler only stores to atomics, which is async-signal-safe.
            if let Err(e) = unsafe { sigaction(sig, &action) } {
                tracing::warn!("cannot install a {sig} handler: {e}");
            }
        }
    });
    &STOP
}

/// The flag the second signal sets.
pub fn abandon() -> &'static AtomicBool {
    &ABANDON
}

/// Signals received so far.
pub fn count() -> usize {
    COUNT.load(Ordering::SeqCst)
}

/// The exit status of a command stopped early: 128 + the last signal's number, or 130 (as
/// for SIGINT) when it stopped for another reason (a batch's `--stop-after`).
pub fn interrupted_exit_code() -> ExitCode {
    exit_code_for(LAST.load(Ordering::SeqCst))
}

fn exit_code_for(sig: i32) -> ExitCode {
    match u8::try_from(128 + sig) {
        Ok(code) if sig > 0 => ExitCode::from(code),
        _ => ExitCode::from(128 + nix::libc::SIGINT as u8),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exit_code_is_128_plus_the_signal() {
        assert_eq!(exit_code_for(nix::libc::SIGTERM), ExitCode::from(143));
        assert_eq!(exit_code_for(nix::libc::SIGINT), ExitCode::from(130));
        assert_eq!(exit_code_for(0), ExitCode::from(130));
    }
}
