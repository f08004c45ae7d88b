//! Log setup shared by every process of a run: the launcher, the world server and the agents.

use std::ffi::OsStr;
use std::io::IsTerminal;

/// The tracing target under which iceoryx2's log messages arrive.
const ICEORYX2_TARGET: &str = "iceoryx2_bb_loggers";
/// Where Zenoh's TLS links warn, at every dial, that they skip the server-name check, which a
/// run across hosts turns off on purpose (`world::server::hosts::link`).
const ZENOH_TLS_TARGET: &str = "zenoh_link_tls::utils";

/// Logs on stderr, filtered like `RUST_LOG`, else at `default` ("warn" for the world and the
/// agents, since fifty agents and a world share one terminal; "info" for the launcher).
///
/// Without `RUST_LOG`, iceoryx2's own messages show from errors up: it warns, several
/// kilobytes each, about every dead node it cleans up, and with faults injected that is the
/// expected case, which the fault log already reports (`RUST_LOG=iceoryx2_bb_loggers=warn`
/// brings them back). Zenoh's TLS links likewise show only errors.
///
/// Colours only on a terminal ([`colour`]): a log redirected to a file or read through a pipe
/// (every agent's and the world's stderr in a run) is plain text.
///
/// A process that has set up its own logging keeps it (a user's agent `main`, say).
pub fn init_stderr(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{default},{ICEORYX2_TARGET}=error,{ZENOH_TLS_TARGET}=error"
        ))
    });
    let ansi = colour(
        std::io::stderr().is_terminal(),
        std::env::var_os("NO_COLOR").as_deref(),
    );
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(ansi)
        .with_target(false)
        .try_init();
}

/// Whether a log written to a stream colours its levels: only when the stream is a terminal,
/// and `NO_COLOR` (its value, if set) is not a non-empty string, as <https://no-color.org>
/// asks.
pub fn colour(terminal: bool, no_color: Option<&OsStr>) -> bool {
    terminal && no_color.is_none_or(OsStr::is_empty)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_only_on_a_terminal_without_no_color() {
        assert!(colour(true, None));
        assert!(colour(true, Some(OsStr::new(""))));
        assert!(!colour(true, Some(OsStr::new("1"))));
        assert!(!colour(false, None));
        assert!(!colour(false, Some(OsStr::new(""))));
    }
}
