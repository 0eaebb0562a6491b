//! The `reel` pipeline: command line, shot loading and reports.
//!
//! - [`cli`]: the raw command-line flags (clap).
//! - [`shot`]: loading a shot from USD (through `usd_bridge`) or from a flattened `.reel` file.
//! - [`inspect`]: the `reel inspect` report (human text and `--json`).
//! - [`commands`]: one function per subcommand, shared by the CLI and (later) the daemon.

pub mod cli;
pub mod commands;
pub mod inspect;
pub mod logging;
pub mod shot;

pub use commands::run;
