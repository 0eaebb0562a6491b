//! Raw command-line flags. Validation into job settings happens in [`crate::commands`].

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "reel", version, about = "Reel: a multi-frame USD render node")]
pub struct Cli {
    /// Print progress information.
    #[arg(short, long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Flatten a USD shot into Reel's compact scene file.
    Flatten {
        /// The shot: a USD file (.usd, .usda, .usdc, .usdz).
        shot: PathBuf,
        /// Where to write the flattened scene (conventionally `.reel`).
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        job: JobArgs,
    },
    /// Summarise a shot (USD or .reel): frames, camera, meshes, lights, materials, storage.
    Inspect {
        /// The shot: a USD file, or a `.reel` file written by `reel flatten`.
        shot: PathBuf,
        /// Print machine-readable JSON instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        job: JobArgs,
    },
    /// Flatten and inspect the bundled demo shot (rendering it lands with the renderer).
    Demo {
        /// Folder for the demo's files.
        #[arg(short, long, default_value = "reel-demo")]
        output: PathBuf,
    },
}

/// Flags shared by every command that reads a shot.
#[derive(Debug, Args, Clone, Default)]
pub struct JobArgs {
    /// Frames, in USD's FrameSpec grammar: `101:148`, `101:148x2`, `1,5,9`.
    /// Default: the stage's start to end time code.
    #[arg(long, value_name = "SPEC")]
    pub frames: Option<String>,
    /// The render camera's prim path. Default: the render settings' camera, else the stage's camera.
    #[arg(long, value_name = "PATH")]
    pub camera: Option<String>,
    /// Purposes to render besides `default` (repeatable). Default: the settings' includedPurposes.
    #[arg(long = "purpose", value_name = "PURPOSE")]
    pub purposes: Vec<String>,
}
