//! [`JobSpec`]: the plain description of one render job, between the front ends and the runner.
//!
//! The command line ([`crate::cli`]), the watch-folder daemon (a shot's `shot.json`, read as a
//! [`ShotFile`]), the daemon's job store and the Python module all build a `JobSpec`; the runner
//! ([`crate::render::run_job`]) takes nothing else. It is serde data, so the daemon stores it and
//! a child `reel render --job FILE` reads it back unchanged. Every field's default is the shot's
//! own setting (a `reel:*` attribute or RenderSettings), else the default named on the field.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::error::ReelError;

/// One render job.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JobSpec {
    /// The shot: a USD file (`.usd`, `.usda`, `.usdc`, `.usdz`) or a flattened `.reel` file.
    pub shot: PathBuf,
    /// Frames in USD's FrameSpec grammar (`101:148x2`, `1,5,9`). Default: the stage's range.
    pub frames: Option<String>,
    /// The render camera's prim path. Default: the render settings' camera, else the stage's.
    pub camera: Option<String>,
    /// The `UsdRender.Settings` prim to render with (husk's `-s`). Default: the stage's
    /// `renderSettingsPrimPath`, else its first RenderSettings prim.
    pub render_settings: Option<String>,
    /// Purposes rendered besides `default`. Default: the settings' `includedPurposes`.
    pub purposes: Vec<String>,
    /// Output path pattern (`$F`, `$F4`, `####`, `%04d`).
    pub output: String,
    /// AOVs besides the beauty, by Reel name. Default: the shot's RenderVars.
    pub aovs: Vec<String>,
    /// Overrides of the shot's render settings.
    pub overrides: Overrides,
    /// Frames rendered on each side of the range to feed reuse across frames, never written.
    /// Default 0. Frame by frame (`reuse: false`, or until the multi-frame pass lands) there is
    /// nothing to feed and no handle frame is rendered.
    pub handles: u32,
    /// Leave frames whose output file already exists alone. Default false.
    pub skip_existing: bool,
    /// Create the output folder when missing (otherwise a missing folder is a usage error).
    /// Default false.
    pub make_output_path: bool,
    /// Warn about missing textures and unresolved assets and render anyway. Default false: they
    /// fail the job as bad input.
    pub allow_missing: bool,
    /// How the EXR files are encoded.
    pub exr: ExrOptions,
}

/// Overrides of the shot's render settings; `None` keeps the shot's value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Overrides {
    /// Image size `[width, height]`. Default: the RenderSettings resolution.
    pub resolution: Option<[u32; 2]>,
    /// Samples per pixel. Default: `reel:samples`, else 16.
    pub samples: Option<u32>,
    /// Light transport. Default: `reel:integrator`, else BDPT.
    pub integrator: Option<Integrator>,
    /// Sampler seed. Default: `reel:seed`, else 0.
    pub seed: Option<u32>,
    /// Reuse path estimates across frames (the multi-frame pass). Default: `reel:reuse`, else
    /// on. Off is frame-by-frame BDPT, the baseline.
    pub reuse: Option<bool>,
    /// Frames per multi-frame window. Default: `reel:window`, else the renderer's choice.
    pub window: Option<u32>,
    /// Worker threads. Default: every core.
    pub threads: Option<usize>,
}

/// The light transport algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Bidirectional path tracing.
    Bdpt,
    /// Path tracing with next-event estimation.
    Pt,
}

/// EXR encoding options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExrOptions {
    /// Default zip.
    pub compression: Compression,
    /// Sample type of the colour channels (data AOVs are always float). Default half.
    pub color_format: ColorFormat,
    /// Cryptomatte ranks per pixel. Default [`renderer::aov::CRYPTOMATTE_RANKS`].
    pub crypto_ranks: usize,
    /// Also write one MIS-weighted image per BDPT strategy next to each frame. Default false.
    pub strategy_images: bool,
}

impl Default for ExrOptions {
    fn default() -> Self {
        Self {
            compression: Compression::Zip,
            color_format: ColorFormat::Half,
            crypto_ranks: renderer::aov::CRYPTOMATTE_RANKS,
            strategy_images: false,
        }
    }
}

/// Sample type of colour channels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ColorFormat {
    #[default]
    Half,
    Float,
}

/// OpenEXR compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    #[default]
    Zip,
    Piz,
    None,
}

impl JobSpec {
    /// Reads a job file (`reel render --job FILE`): a `JobSpec` as JSON.
    pub fn load(path: &std::path::Path) -> Result<Self, ReelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| ReelError::usage(format!("--job {}: {e}", path.display())))?;
        serde_json::from_str(&text)
            .map_err(|e| ReelError::usage(format!("--job {}: {e}", path.display())))
    }
}

/// A watch-folder shot's `shot.json`: what a TD writes beside the shot. `shot` is relative to
/// the folder holding it, or absolute (it is only read); `output` is relative to the shot's
/// output folder (`DIR/<shot>/`) and may not leave it.
///
/// ```json
/// { "shot": "shot.usda", "frames": "101:148", "camera": "/World/Cam",
///   "settings": { "samples": 64, "resolution": [1920, 1080] },
///   "aovs": ["albedo", "N"], "output": "beauty.####.exr" }
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShotFile {
    /// The USD file, relative to the folder or absolute. Default: the folder's only USD file.
    pub shot: Option<PathBuf>,
    pub frames: Option<String>,
    pub camera: Option<String>,
    /// The `UsdRender.Settings` prim path.
    pub render_settings: Option<String>,
    pub purposes: Vec<String>,
    /// Overrides of the shot's render settings.
    pub settings: Overrides,
    pub aovs: Vec<String>,
    /// Output file pattern inside the shot's output folder. Default `<shot>.####.exr`.
    pub output: Option<String>,
    pub handles: u32,
    pub allow_missing: bool,
    pub exr: ExrOptions,
}

impl ShotFile {
    /// Parses `shot.json` text; unknown fields are refused, naming them.
    pub fn parse(text: &str) -> Result<Self, ReelError> {
        serde_json::from_str(text).map_err(|e| ReelError::input(format!("shot.json: {e}")))
    }

    /// The job this file asks for, with the shot resolved against `folder` and the output
    /// pattern (already checked to stay inside it) under `out_dir`.
    pub fn into_spec(self, shot: PathBuf, output: String) -> JobSpec {
        JobSpec {
            shot,
            frames: self.frames,
            camera: self.camera,
            render_settings: self.render_settings,
            purposes: self.purposes,
            output,
            aovs: self.aovs,
            overrides: self.settings,
            handles: self.handles,
            skip_existing: true,
            make_output_path: true,
            allow_missing: self.allow_missing,
            exr: self.exr,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_specs_round_trip_through_json() {
        let spec = JobSpec {
            shot: "shot.usda".into(),
            frames: Some("1:9x2".into()),
            output: "out/a.$F4.exr".into(),
            overrides: Overrides {
                samples: Some(4),
                reuse: Some(false),
                window: Some(8),
                ..Overrides::default()
            },
            handles: 2,
            ..JobSpec::default()
        };
        let text = serde_json::to_string(&spec).unwrap();
        assert_eq!(serde_json::from_str::<JobSpec>(&text).unwrap(), spec);
    }

    #[test]
    fn shot_files_refuse_unknown_fields_by_name() {
        let err = ShotFile::parse(r#"{"shot": "a.usda", "samples": 4}"#).unwrap_err();
        assert!(err.to_string().contains("unknown field `samples`"), "{err}");
        let ok = ShotFile::parse(r#"{"settings": {"samples": 4}, "frames": "1:3"}"#).unwrap();
        assert_eq!(ok.settings.samples, Some(4));
    }
}
