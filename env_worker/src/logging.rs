//! The worker's log: stderr, which the pool forwards into the training log.

/// Logs to stderr (the pool forwards it), `RUST_LOG` filtered, default
/// `info`; a subscriber the binary already installed wins.
pub(super) fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(false)
        .try_init();
}
