//! Raw command-line flags (clap). [`RenderCli::to_spec`] turns them into the [`JobSpec`] every
//! front end shares; validation happens in the runner.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::error::ReelError;
pub use crate::job::Integrator as IntegratorArg;
pub use crate::job::{ColorFormat as ColorFormatArg, Compression as CompressionArg};
use crate::job::{ExrOptions, JobSpec, Overrides};

const EXIT_CODES: &str = "Exit codes: 0 success, 2 usage error, 3 bad input (USD parse or \
composition error, missing asset, no camera), 4 render failure, 130 interrupted (SIGINT/SIGTERM; \
frames finished before it are whole, nothing partial is written).";

#[derive(Debug, Parser)]
#[command(name = "reel", version, about = "Reel: a multi-frame USD render node", after_help = EXIT_CODES)]
pub struct Cli {
    /// More log output (info; twice: debug).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Errors only: no warnings.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Also write the log to this file (appended, never coloured).
    #[arg(long, global = true, value_name = "FILE")]
    pub log_file: Option<PathBuf>,
    /// Stop (exit 130) when standard input closes: how the daemon and `reel render` stop the
    /// children they start, and how a child notices its parent died.
    #[arg(long, global = true, hide = true)]
    pub exit_with_stdin: bool,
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
        /// Refuse a stage without a camera (what a render needs).
        #[arg(long, hide = true)]
        require_camera: bool,
        /// Also sample each frame's next time code (for motion vectors of a closed shutter).
        #[arg(long, hide = true)]
        next_time_codes: bool,
        /// Also sample N frames each side of the range (a render's handles, fed to reuse).
        #[arg(
            long = "sample-handles",
            hide = true,
            default_value_t = 0,
            value_name = "N"
        )]
        sample_handles: u32,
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
    #[command(after_help = EXIT_CODES)]
    Render(Box<RenderCli>),
    /// Render the bundled demo shot (a camera dolly past a bouncing ball) to OpenEXR files.
    Demo {
        /// Folder for the demo's files.
        #[arg(short, long, default_value = "reel-demo")]
        output: PathBuf,
        #[command(flatten)]
        render: RenderArgs,
    },
    /// Watch a folder for shots and render each into DIR/<shot>/ (see the README's watch-folder
    /// convention).
    Watch(crate::daemon::WatchArgs),
    /// The daemon's jobs, from its store.
    Status {
        #[command(flatten)]
        store: StoreArg,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Queue a failed or cancelled job again.
    Retry {
        #[command(flatten)]
        store: StoreArg,
        /// The job id (`reel status` lists them).
        job: i64,
    },
    /// Cancel a queued or running job (a running render stops; nothing partial is written).
    Cancel {
        #[command(flatten)]
        store: StoreArg,
        job: i64,
    },
}

/// Where the daemon's job store is.
#[derive(Debug, Args, Clone)]
pub struct StoreArg {
    /// The job store (SQLite). Default: `$REEL_STORE`, else
    /// `$XDG_STATE_HOME/reel/jobs.sqlite` (`~/.local/state/reel/jobs.sqlite`).
    #[arg(long, value_name = "FILE")]
    pub store: Option<PathBuf>,
}

/// `reel render`'s flags.
#[derive(Debug, Args, Clone)]
pub struct RenderCli {
    /// The shot: a USD file, or a `.reel` file written by `reel flatten`.
    #[arg(required_unless_present = "job_file")]
    pub shot: Option<PathBuf>,
    /// Output path pattern: `$F4`, `####` or `%04d` become the zero-padded frame (`$F`
    /// unpadded), e.g. `out/shot.$F4.exr`.
    #[arg(
        short,
        long,
        value_name = "PATTERN",
        required_unless_present = "job_file"
    )]
    pub output: Option<String>,
    /// Read the whole job from a JSON file (a JobSpec; what the daemon hands its renders).
    #[arg(long = "job", value_name = "FILE", conflicts_with_all = ["shot", "output"])]
    pub job_file: Option<PathBuf>,
    #[command(flatten)]
    pub job: JobArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Leave frames whose output file exists alone.
    #[arg(long)]
    pub skip_existing: bool,
    /// Create the output folder when missing (husk's flag; Reel always does, so farm
    /// command lines written for husk work unchanged).
    #[arg(long)]
    pub make_output_path: bool,
    /// Load the shot, check camera, products and referenced files, print the plan (frames,
    /// outputs, AOVs, estimated memory) and render nothing. Exit 3 when assets are missing.
    #[arg(long)]
    pub validate: bool,
    /// Warn about missing textures and unresolved assets and render anyway (by default they
    /// fail the job, exit 3).
    #[arg(long)]
    pub allow_missing: bool,
    /// Progress reporting: a bar on a terminal (auto), `alf` prints `ALF_PROGRESS nn%` lines
    /// (Tractor, Deadline, OpenCue), `json` prints JSON lines (phase, frame, pass, percent,
    /// eta_s, samples_per_s), `none`.
    #[arg(long, value_enum, default_value_t = ProgressArg::Auto)]
    pub progress: ProgressArg,
}

/// How `reel render` reports progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressArg {
    Auto,
    Alf,
    Json,
    None,
}

/// On or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    On,
    Off,
}

/// Flags of the commands that render. Each overrides the shot's `reel:*` render settings.
#[derive(Debug, Args, Clone, Default)]
pub struct RenderArgs {
    /// Image size in pixels. Default: the shot's RenderSettings resolution.
    #[arg(long, num_args = 2, value_names = ["W", "H"])]
    pub res: Option<Vec<u32>>,
    /// Samples per pixel. Default: `reel:samples`, else 16.
    #[arg(short = 'p', long, value_name = "N")]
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
    /// Reuse path estimates across neighbouring frames (the multi-frame pass). `off` is
    /// frame-by-frame BDPT, the baseline. Default: `reel:reuse`, else on (the path tracer,
    /// strategy images and orthographic cameras render frame by frame).
    #[arg(long, value_enum, value_name = "on|off")]
    pub reuse: Option<Switch>,
    /// Frames each side a sample is reused in (at most 15; 0: frame by frame). Default:
    /// `reel:window`, else `--handles` where given (0 when a light changes other than by
    /// moving or by its intensity or colour; a light at infinity, other than by its intensity
    /// or colour), else from the
    /// screen motion of the frames the run holds: the frames over which the scene moves half
    /// the picture's width (1 to 15, and what a 16 GiB budget holds of the window's films; 4
    /// at most with moving geometry; 0 when such a light changes or a quarter of the first
    /// frame shows surfaces no other frame can reuse). `--validate` prints it.
    #[arg(long, value_name = "K")]
    pub window: Option<u32>,
    /// Frames rendered on each side of the range to feed reuse, never written; without
    /// `--window` the window is N. Chunks of a range rendered with the same handles give the
    /// whole range's pixels bit for bit. With `--reuse off` there is nothing to feed, so none
    /// are rendered.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub handles: u32,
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

/// Flags shared by every command that reads a shot.
#[derive(Debug, Args, Clone, Default)]
pub struct JobArgs {
    /// Frames, in USD's FrameSpec grammar: `101:148`, `101:148x2`, `1,5,9`.
    /// Default: the stage's start to end time code. `reel render` of a `.reel` file renders
    /// those of its frames (the others feed `--handles`): flatten a shot once and render its
    /// chunks from the file.
    #[arg(long, value_name = "SPEC", conflicts_with = "frame")]
    pub frames: Option<String>,
    /// First frame (husk's `-f`); with `--frame-count` and `--frame-inc`.
    #[arg(short = 'f', long, value_name = "N", allow_negative_numbers = true)]
    pub frame: Option<f64>,
    /// Frames to render from `--frame` (default 1).
    #[arg(short = 'n', long, value_name = "C", requires = "frame")]
    pub frame_count: Option<u32>,
    /// Step between frames from `--frame` (default 1).
    #[arg(short = 'i', long, value_name = "I", requires = "frame")]
    pub frame_inc: Option<f64>,
    /// The render camera's prim path. Default: the render settings' camera, else the stage's
    /// camera (a render refuses a shot without one).
    #[arg(short = 'c', long, value_name = "PATH")]
    pub camera: Option<String>,
    /// The UsdRender.Settings prim to render with. Default: the stage's
    /// renderSettingsPrimPath, else its first RenderSettings prim (a path that is not one:
    /// exit 3).
    #[arg(short = 's', long = "settings", value_name = "PRIM")]
    pub render_settings: Option<String>,
    /// Purposes to render besides `default` (repeatable). Default: the settings' includedPurposes.
    #[arg(long = "purpose", value_name = "PURPOSE")]
    pub purposes: Vec<String>,
}

impl JobArgs {
    /// The frames asked for, as a FrameSpec string: `--frames`, or husk's start/count/step.
    pub fn frame_spec(&self) -> Result<Option<String>, ReelError> {
        if let Some(f) = &self.frames {
            return Ok(Some(f.clone()));
        }
        let Some(start) = self.frame else {
            return Ok(None);
        };
        let count = self.frame_count.unwrap_or(1);
        let inc = self.frame_inc.unwrap_or(1.0);
        if count == 0 {
            return Err(ReelError::usage("--frame-count 0: at least one frame"));
        }
        if inc.is_nan() || inc <= 0.0 {
            return Err(ReelError::usage(format!(
                "--frame-inc {inc}: the step must be positive"
            )));
        }
        let list: Vec<String> = (0..count)
            .map(|k| (start + inc * f64::from(k)).to_string())
            .collect();
        Ok(Some(list.join(",")))
    }

    /// The spec of a command that only reads `shot` (inspect, flatten).
    pub fn to_spec(&self, shot: PathBuf) -> Result<JobSpec, ReelError> {
        Ok(JobSpec {
            shot,
            frames: self.frame_spec()?,
            camera: self.camera.clone(),
            render_settings: self.render_settings.clone(),
            purposes: self.purposes.clone(),
            ..JobSpec::default()
        })
    }
}

impl RenderArgs {
    /// The overrides and EXR options these flags ask for.
    pub fn apply(&self, spec: &mut JobSpec) -> Result<(), ReelError> {
        let resolution = match &self.res {
            Some(r) if r.len() == 2 => Some([r[0], r[1]]),
            Some(_) => {
                return Err(ReelError::usage(
                    "--res takes two numbers: width and height",
                ));
            }
            None => None,
        };
        spec.overrides = Overrides {
            resolution,
            samples: self.samples,
            integrator: self.integrator,
            seed: self.seed,
            reuse: self.reuse.map(|s| s == Switch::On),
            window: self.window,
            threads: self.threads,
        };
        spec.aovs = self.aovs.clone();
        spec.handles = self.handles;
        spec.exr = ExrOptions {
            compression: self.compression,
            color_format: self.color_format,
            crypto_ranks: self.crypto_ranks,
            strategy_images: self.strategy_images,
        };
        Ok(())
    }
}

impl RenderCli {
    /// The job these flags describe (`--job FILE` as it is).
    pub fn to_spec(&self) -> Result<JobSpec, ReelError> {
        if let Some(file) = &self.job_file {
            return JobSpec::load(file);
        }
        let shot = self.shot.clone().unwrap_or_default();
        let mut spec = self.job.to_spec(shot)?;
        spec.output = self.output.clone().unwrap_or_default();
        self.render.apply(&mut spec)?;
        spec.skip_existing = self.skip_existing;
        spec.allow_missing = self.allow_missing;
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn husk_frame_flags_become_a_frame_list() {
        let cli = Cli::try_parse_from([
            "reel",
            "render",
            "s.usda",
            "-o",
            "o.$F4.exr",
            "-f",
            "101",
            "-n",
            "3",
            "-i",
            "2",
            "-c",
            "/Cam",
            "-p",
            "4",
            "--reuse",
            "off",
            "--window",
            "5",
            "--handles",
            "2",
        ])
        .unwrap();
        let Command::Render(r) = cli.command else {
            panic!("not render")
        };
        let spec = r.to_spec().unwrap();
        assert_eq!(spec.frames.as_deref(), Some("101,103,105"));
        assert_eq!(spec.camera.as_deref(), Some("/Cam"));
        assert_eq!(spec.overrides.samples, Some(4));
        assert_eq!(spec.overrides.reuse, Some(false));
        assert_eq!((spec.overrides.window, spec.handles), (Some(5), 2));
        assert!(
            Cli::try_parse_from([
                "reel", "render", "s.usda", "-o", "x", "--frames", "1", "-f", "1"
            ])
            .is_err()
        );
    }
}
