//! `reel`: Reel's command line. Parses, runs one command, returns an exit code.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = pipeline::cli::Cli::parse();
    pipeline::logging::init(cli.verbose);
    match pipeline::run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reel: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
