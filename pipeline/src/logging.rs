//! Log output: warnings and progress on stderr, via `tracing`.

use std::io::IsTerminal;

/// Installs the stderr subscriber; `RUST_LOG` overrides the level. Colour only on a terminal,
/// and never with `NO_COLOR` set (no-color.org): logs and farm captures get plain text.
pub fn init(verbose: bool) {
    let colour = std::io::stderr().is_terminal()
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let default = if verbose { "info" } else { "warn" };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_target(false)
        .without_time()
        .try_init();
}
