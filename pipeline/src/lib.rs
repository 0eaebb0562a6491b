//! The `reel` pipeline: command line, shot loading and reports.
//!
//! - [`cli`]: the raw command-line flags (clap).
//! - [`shot`]: loading a shot from USD (through `usd_bridge`) or from a flattened `.reel` file.
//! - [`inspect`]: the `reel inspect` report (human text and `--json`).
//! - [`render`]: rendering a shot's frames to OpenEXR files.
//! - [`commands`]: one function per subcommand, shared by the CLI and (later) the daemon.

pub mod cli;
pub mod commands;
pub mod inspect;
pub mod logging;
pub mod render;
pub mod shot;

pub use commands::run;

/// The whole `reel` program: parses the command line, runs one command, returns the exit code
/// (0 success, 1 failure; usage errors exit 2 through clap).
pub fn main() -> std::process::ExitCode {
    use clap::Parser;
    let cli = cli::Cli::parse();
    logging::init(cli.verbose);
    match run(cli.command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reel: error: {}", error_message(&e));
            std::process::ExitCode::from(1)
        }
    }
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
