//! Loading a shot: USD through the bridge, or a flattened `.reel` file; [`load_for_render`] adds
//! what a render needs besides (a camera, each frame's next time code).

use std::path::Path;

use anyhow::{Context, Result, bail};
use renderer::{FrameSpec, SceneDesc};
use usd_bridge::FlattenOptions;

use crate::cli::JobArgs;

/// Validated job options for loading a shot.
pub fn flatten_options(job: &JobArgs, require_camera: bool) -> Result<FlattenOptions> {
    let frames = job
        .frames
        .as_deref()
        .map(FrameSpec::parse)
        .transpose()
        .context("--frames")?;
    for p in &job.purposes {
        if !matches!(p.as_str(), "default" | "render" | "proxy" | "guide") {
            bail!("--purpose {p}: unknown purpose (expected default, render, proxy or guide)");
        }
    }
    Ok(FlattenOptions {
        frames,
        camera: job.camera.clone(),
        require_camera,
        purposes: (!job.purposes.is_empty()).then(|| job.purposes.clone()),
        next_time_codes: false,
    })
}

/// True when `path` is a flattened scene rather than a USD file.
pub fn is_reel_file(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "reel")
}

/// Loads `path`: a `.reel` file as is, anything else through usd-core. The scene's warnings are
/// the caller's to report.
pub fn load(path: &Path, job: &JobArgs, require_camera: bool) -> Result<SceneDesc> {
    let options = flatten_options(job, require_camera)?;
    load_with(path, &options)
}

fn load_with(path: &Path, options: &FlattenOptions) -> Result<SceneDesc> {
    if is_reel_file(path) {
        if options.frames.is_some() || options.camera.is_some() || options.purposes.is_some() {
            bail!(
                "{}: --frames, --camera and --purpose apply when flattening; \
                 this .reel file is already flattened (flatten the USD shot again instead)",
                path.display()
            );
        }
        let scene = SceneDesc::load(path)?;
        if options.require_camera && scene.camera.is_none() {
            bail!(
                "{}: the shot has no camera (its stage had none when it was flattened); add a \
                 camera to the stage and flatten it again (`reel flatten --camera PATH` picks one)",
                path.display()
            );
        }
        return Ok(scene);
    }
    Ok(usd_bridge::flatten(path, options)?)
}

/// A shot loaded to render.
pub struct RenderShot {
    pub scene: SceneDesc,
    /// How many of the scene's frames (the first ones) the job renders. The frames after them
    /// are next time codes of rendered frames, flattened only for their motion vectors.
    pub rendered: usize,
}

/// Loads `path` to render it: a camera is required, and with `motion` a USD shot is sampled at
/// each frame's next time code too, so a frame's motion vectors come from the shot whichever
/// frames the job holds (a `.reel` file has the samples it was flattened with).
pub fn load_for_render(path: &Path, job: &JobArgs, motion: bool) -> Result<RenderShot> {
    let mut options = flatten_options(job, true)?;
    options.next_time_codes = motion;
    let scene = load_with(path, &options)?;
    let rendered = scene.time.frames.len();
    Ok(RenderShot { scene, rendered })
}
