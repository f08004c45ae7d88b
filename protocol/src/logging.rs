//! Log setup shared by every process of a run: the launcher, the world server and the agents.

/// Logs on stderr, filtered like `RUST_LOG`, else at `default` ("warn" for the world and the
/// agents, since fifty agents and a world share one terminal; "info" for the launcher).
pub fn init_stderr(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
}
