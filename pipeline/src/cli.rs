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
    /// Render a shot (USD or .reel) to OpenEXR files, one per frame.
    Render {
        /// The shot: a USD file, or a `.reel` file written by `reel flatten`.
        shot: PathBuf,
        /// Output path pattern; `$F4` or `####` become the zero-padded frame number
        /// (`$F` unpadded), e.g. `out/shot.$F4.exr`.
        #[arg(short, long, value_name = "PATTERN")]
        output: String,
        #[command(flatten)]
        job: JobArgs,
        #[command(flatten)]
        render: RenderArgs,
    },
    /// Render the bundled demo shot (a camera dolly past a bouncing ball) to OpenEXR files.
    Demo {
        /// Folder for the demo's files.
        #[arg(short, long, default_value = "reel-demo")]
        output: PathBuf,
        #[command(flatten)]
        render: RenderArgs,
    },
}

/// The light transport algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    /// Bidirectional path tracing.
    Bdpt,
    /// Path tracing with next-event estimation.
    Pt,
}

/// Flags of the commands that render. Each overrides the shot's `reel:*` render settings.
#[derive(Debug, Args, Clone, Default)]
pub struct RenderArgs {
    /// Image size in pixels. Default: the shot's RenderSettings resolution.
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    pub res: Option<Vec<u32>>,
    /// Samples per pixel. Default: `reel:samples`, else 16.
    #[arg(long, value_name = "N")]
    pub samples: Option<u32>,
    /// Light transport. Default: `reel:integrator`, else bdpt.
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Worker threads. Default: every core.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Sampler seed. Default: `reel:seed`, else 0.
    #[arg(long, value_name = "N")]
    pub seed: Option<u32>,
    /// Also write one image per BDPT strategy (s light vertices, t camera vertices), MIS-weighted,
    /// next to each frame as `NAME.s<S>t<T>.exr`: they add up to the frame.
    #[arg(long)]
    pub strategy_images: bool,
    /// An AOV to write besides the beauty (repeatable): albedo, N, Neye, P, Z, motion, primId,
    /// materialId, elementId, emission, diffuse_direct, diffuse_indirect, specular_direct,
    /// specular_indirect, CryptoObject, CryptoMaterial. Default: the shot's RenderVars.
    #[arg(long = "aov", value_name = "NAME",
          value_parser = clap::builder::PossibleValuesParser::new(renderer::aov::Aov::ALL.map(renderer::aov::Aov::name)))]
    pub aovs: Vec<String>,
    /// Sample type of the colour channels (beauty and colour AOVs); data AOVs are always float.
    #[arg(long, value_enum, default_value_t = ColorFormatArg::Half)]
    pub color_format: ColorFormatArg,
    /// Cryptomatte ranks (id/coverage pairs) per pixel; two per RGBA layer.
    #[arg(long, value_name = "N", default_value_t = renderer::aov::CRYPTOMATTE_RANKS)]
    pub crypto_ranks: usize,
    /// EXR compression.
    #[arg(long, value_enum, default_value_t = CompressionArg::Zip)]
    pub compression: CompressionArg,
}

/// Sample type of colour channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ColorFormatArg {
    #[default]
    Half,
    Float,
}

/// OpenEXR compression.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum CompressionArg {
    #[default]
    Zip,
    Piz,
    None,
}

/// Flags shared by every command that reads a shot.
#[derive(Debug, Args, Clone, Default)]
pub struct JobArgs {
    /// Frames, in USD's FrameSpec grammar: `101:148`, `101:148x2`, `1,5,9`.
    /// Default: the stage's start to end time code.
    #[arg(long, value_name = "SPEC")]
    pub frames: Option<String>,
    /// The render camera's prim path. Default: the render settings' camera, else the stage's
    /// camera (a render refuses a shot without one).
    #[arg(long, value_name = "PATH")]
    pub camera: Option<String>,
    /// Purposes to render besides `default` (repeatable). Default: the settings' includedPurposes.
    #[arg(long = "purpose", value_name = "PURPOSE")]
    pub purposes: Vec<String>,
}
