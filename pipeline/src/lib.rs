//! The `reel` pipeline: the command line, the runner it shares with the watch-folder daemon and
//! the Python module, and the daemon.
//!
//! - [`cli`]: the raw command-line flags (clap), turned into a [`job::JobSpec`].
//! - [`job`]: `JobSpec`, the plain job description every front end builds (and `shot.json`).
//! - [`shot`]: loading a shot from USD (in a child `reel flatten`, or in process) or `.reel`.
//! - [`render`]: the runner: checks, the frame loop, atomic EXR writes; `--validate` plans.
//! - [`progress`]: the progress event and its sinks (bar, ALF lines, JSON lines, channel).
//! - [`error`]: the error classes and their exit codes.
//! - [`interrupt`]: SIGINT/SIGTERM and parent-death handling.
//! - [`daemon`]: `reel watch` and its SQLite job store; `status`, `retry`, `cancel`.
//! - [`inspect`]: the `reel inspect` report; [`commands`]: one function per subcommand.

pub mod cli;
pub mod commands;
pub mod daemon;
pub mod error;
pub mod inspect;
pub mod interrupt;
pub mod job;
pub mod logging;
pub mod progress;
pub mod render;
pub mod shot;

pub use commands::run;
pub use error::{ErrorKind, ReelError};
pub use job::JobSpec;

/// The whole `reel` program: parses the command line, runs one command, returns the exit code
/// (see [`error`]: 0 success, 2 usage, 3 bad input, 4 render failure, 130 interrupted; clap's
/// own usage errors exit 2 too).
pub fn main() -> std::process::ExitCode {
    use clap::Parser;
    let cli = cli::Cli::parse();
    let verbosity = if cli.quiet { -1 } else { cli.verbose as i8 };
    let log_file = cli.log_file.clone();
    if let Err(e) = logging::init(verbosity, log_file.as_deref()) {
        eprintln!("reel: error: {e}");
        return std::process::ExitCode::from(ErrorKind::Usage.exit_code());
    }
    let code = match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            let line = format!("reel: error: {e}");
            eprintln!("{line}");
            if let Some(path) = &log_file {
                use std::io::Write;
                if let Ok(mut f) = std::fs::OpenOptions::new().append(true).open(path) {
                    let _ = writeln!(f, "{line}");
                }
            }
            e.exit_code()
        }
    };
    // A process that ran usd-core (`reel flatten`, `reel inspect`) leaves without tearing it
    // down: see `usd_bridge::exit_process`.
    usd_bridge::exit_process(code)
}

/// `e` and its causes, joined by `: `, leaving out a cause the message already says: many
/// errors print their source themselves and return it as their `source()` too, which would
/// repeat an OS error two or three times.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if message.contains(&text) {
            continue;
        }
        if !message.is_empty() {
            message.push_str(": ");
        }
        message.push_str(&text);
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cause_already_said_is_not_repeated() {
        let os = std::io::Error::from(std::io::ErrorKind::NotFound);
        let said = os.to_string();
        let e = anyhow::Error::new(os)
            .context(format!("writing x.exr: {said}"))
            .context("frame 3");
        assert_eq!(error_message(&e), format!("frame 3: writing x.exr: {said}"));
    }
}
