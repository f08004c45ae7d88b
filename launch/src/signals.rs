//! The launcher's SIGINT and SIGTERM: the first asks for an orderly stop (a run finishes its
//! tick and reports; a batch launches no new run), the second abandons what still runs (a
//! batch's running sessions stop too). The exit status of an interrupted command is
//! 128 + the signal's number, the shell's convention: 130 for SIGINT, 143 for SIGTERM.

use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

pub use protocol::ipc::signals::{abandon, count};

/// Installs the handlers (the launcher's waits resume after a signal) and returns the flag the
/// first signal sets, which sessions poll once per tick.
pub fn stop_on_signals() -> &'static AtomicBool {
    protocol::ipc::signals::stop_on_signals(protocol::ipc::signals::Interrupt::Resume)
}

/// The exit status of a command stopped early: 128 + the last signal's number, or 130 (as
/// for SIGINT) when it stopped for another reason (a batch's `--stop-after`).
pub fn interrupted_exit_code() -> ExitCode {
    exit_code_for(protocol::ipc::signals::last())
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
