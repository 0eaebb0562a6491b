//! Log output via `tracing`: warnings (and with `-v` info) on stderr, and with `--log-file` the
//! same lines, uncoloured and timestamped, appended to a file.

use std::io::IsTerminal;
use std::path::Path;

use tracing_subscriber::prelude::*;

/// Installs the subscriber; `RUST_LOG` overrides the level. `verbosity`: -1 errors only (`-q`),
/// 0 warnings, 1 info (`-v`), 2 and more debug. Colour only on a terminal, and never with
/// `NO_COLOR` set (no-color.org): logs and farm captures get plain text.
pub fn init(verbosity: i8, log_file: Option<&Path>) -> std::io::Result<()> {
    let colour = std::io::stderr().is_terminal()
        && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty());
    let default = match verbosity {
        ..=-1 => "error",
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let file = match log_file {
        Some(path) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .map_err(|e| {
                    std::io::Error::new(e.kind(), format!("--log-file {}: {e}", path.display()))
                })?,
        ),
        None => None,
    };
    let stderr_layer = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(colour)
        .with_target(false)
        .without_time();
    let file_layer = file.map(|f| {
        tracing_subscriber::fmt::layer()
            .with_writer(std::sync::Mutex::new(f))
            .with_ansi(false)
            .with_target(false)
    });
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(stderr_layer)
        .with(file_layer)
        .try_init();
    Ok(())
}
