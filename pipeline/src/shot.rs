//! Loading a shot: USD through the bridge, or a flattened `.reel` file.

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
    if is_reel_file(path) {
        if options.frames.is_some() || options.camera.is_some() || options.purposes.is_some() {
            bail!(
                "{}: --frames, --camera and --purpose apply when flattening; \
                 this .reel file is already flattened (flatten the USD shot again instead)",
                path.display()
            );
        }
        return Ok(SceneDesc::load(path)?);
    }
    Ok(usd_bridge::flatten(path, &options)?)
}
