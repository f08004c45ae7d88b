//! Log setup shared by every process of a run: the launcher, the world server and the agents.

/// The tracing target under which iceoryx2's log messages arrive.
const ICEORYX2_TARGET: &str = "iceoryx2_bb_loggers";

/// Logs on stderr, filtered like `RUST_LOG`, else at `default` ("warn" for the world and the
/// agents, since fifty agents and a world share one terminal; "info" for the launcher).
///
/// Without `RUST_LOG`, iceoryx2's own messages show from errors up: it warns, several
/// kilobytes each, about every dead node it cleans up, and with faults injected that is the
/// expected case, which the fault log already reports (`RUST_LOG=iceoryx2_bb_loggers=warn`
/// brings them back).
///
/// A process that has set up its own logging keeps it (a user's agent `main`, say).
pub fn init_stderr(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!("{default},{ICEORYX2_TARGET}=error"))
    });
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}
