//! Log setup shared by the world server and every agent process.

/// Logs on stderr, filtered like `RUST_LOG` (default: warnings only, since fifty agents and a
/// world share one terminal).
pub fn init_stderr() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .init();
}
