//! Loading a shot: USD through the bridge, or a flattened `.reel` file; [`load_for_render`] adds
//! what a render needs besides (a camera, each frame's next time code), and [`check_assets`]
//! refuses a shot with missing textures or unresolved assets.
//!
//! A render flattens USD in a child `reel flatten` ([`Flattener::Child`]): the embedded
//! interpreter starts once per process and usd-core's stages hold memory, so the rendering
//! process never starts one, frees nothing late, and a shot that crashes usd-core takes only
//! the child down. The Python module flattens in its host interpreter instead
//! ([`Flattener::InProcess`]).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use renderer::{FrameSpec, SceneDesc};
use usd_bridge::FlattenOptions;

use crate::error::{ErrorKind, ReelError};
use crate::job::JobSpec;

/// How USD shots are flattened.
#[derive(Clone, Debug)]
pub enum Flattener {
    /// In this process's interpreter (the `reel` binary's embedded one, or the Python host of
    /// the extension module).
    InProcess,
    /// In a child `reel flatten` process of this executable.
    Child { exe: PathBuf },
}

impl Flattener {
    /// A child of the running `reel` executable.
    pub fn child_of_current_exe() -> Result<Self, ReelError> {
        let exe = std::env::current_exe()
            .map_err(|e| ReelError::Render(anyhow::anyhow!("finding the reel executable: {e}")))?;
        Ok(Flattener::Child { exe })
    }
}

/// Validated flattening options of a job.
pub fn flatten_options(spec: &JobSpec, require_camera: bool) -> Result<FlattenOptions, ReelError> {
    let frames = spec
        .frames
        .as_deref()
        .map(FrameSpec::parse)
        .transpose()
        .map_err(|e| ReelError::usage(format!("--frames: {e}")))?;
    for p in &spec.purposes {
        if !matches!(p.as_str(), "default" | "render" | "proxy" | "guide") {
            return Err(ReelError::usage(format!(
                "--purpose {p}: unknown purpose (expected default, render, proxy or guide)"
            )));
        }
    }
    Ok(FlattenOptions {
        frames,
        camera: spec.camera.clone(),
        require_camera,
        purposes: (!spec.purposes.is_empty()).then(|| spec.purposes.clone()),
        next_time_codes: false,
        handles: 0,
        render_settings: spec.render_settings.clone(),
    })
}

/// True when `path` is a flattened scene rather than a USD file.
pub fn is_reel_file(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "reel")
}

/// Loads `spec.shot` in this process: a `.reel` file as is, anything else through usd-core.
/// The scene's warnings are the caller's to report.
pub fn load(spec: &JobSpec, require_camera: bool) -> Result<SceneDesc, ReelError> {
    let options = flatten_options(spec, require_camera)?;
    load_with(&spec.shot, &options, spec, &Flattener::InProcess, false)
}

/// `frames_of_reel`: a `.reel` file may be given `--frames` (the caller picks them out of it,
/// [`select_frames`]).
fn load_with(
    path: &Path,
    options: &FlattenOptions,
    spec: &JobSpec,
    flattener: &Flattener,
    frames_of_reel: bool,
) -> Result<SceneDesc, ReelError> {
    let scene = if is_reel_file(path) {
        if options.camera.is_some() || options.purposes.is_some() {
            return Err(ReelError::usage(format!(
                "{}: --camera and --purpose apply when flattening; this .reel file is already \
                 flattened (flatten the USD shot again instead)",
                path.display()
            )));
        }
        if options.frames.is_some() && !frames_of_reel {
            return Err(ReelError::usage(format!(
                "{}: --frames applies when flattening or rendering; this .reel file is already \
                 flattened (flatten the USD shot again instead)",
                path.display()
            )));
        }
        let scene = SceneDesc::load(path).map_err(|e| ReelError::Input(e.into()))?;
        if options.require_camera && scene.camera.is_none() {
            return Err(ReelError::input(format!(
                "{}: the shot has no camera (its stage had none when it was flattened); add a \
                 camera to the stage and flatten it again (`reel flatten --camera PATH` picks one)",
                path.display()
            )));
        }
        scene
    } else {
        match flattener {
            Flattener::InProcess => usd_bridge::flatten(path, options)?,
            Flattener::Child { exe } => flatten_in_child(exe, path, options)?,
        }
    };
    check_render_settings(&scene, spec)?;
    Ok(scene)
}

/// `-s PRIM`: a USD shot is flattened with that RenderSettings prim (the bridge refuses a path
/// that is not one); a `.reel` file holds the settings it was flattened with, so another prim is
/// refused rather than silently ignored.
fn check_render_settings(scene: &SceneDesc, spec: &JobSpec) -> Result<(), ReelError> {
    let Some(wanted) = &spec.render_settings else {
        return Ok(());
    };
    match &scene.render.path {
        Some(p) if p == wanted => Ok(()),
        found => Err(ReelError::usage(format!(
            "-s {wanted}: {} was flattened with {}; flatten the USD shot again with -s {wanted}",
            scene.source,
            found.as_deref().unwrap_or("no RenderSettings prim")
        ))),
    }
}

/// Runs `reel flatten` on `path` in a child process and loads what it wrote. The child's
/// standard input is a pipe this process never writes: it stops when this one goes away.
fn flatten_in_child(
    exe: &Path,
    path: &Path,
    options: &FlattenOptions,
) -> Result<SceneDesc, ReelError> {
    let dir = tempfile::tempdir()
        .map_err(|e| ReelError::Render(anyhow::anyhow!("creating a temporary folder: {e}")))?;
    let out = dir.path().join("shot.reel");
    let mut cmd = Command::new(exe);
    cmd.arg("--quiet")
        .arg("--exit-with-stdin")
        .arg("flatten")
        .arg(path)
        .arg("-o")
        .arg(&out);
    if let Some(frames) = &options.frames {
        let list: Vec<String> = frames.frames().iter().map(|f| f.to_string()).collect();
        cmd.arg("--frames").arg(list.join(","));
    }
    if let Some(camera) = &options.camera {
        cmd.arg("--camera").arg(camera);
    }
    if let Some(settings) = &options.render_settings {
        cmd.arg("--settings").arg(settings);
    }
    for p in options.purposes.iter().flatten() {
        cmd.arg("--purpose").arg(p);
    }
    if options.require_camera {
        cmd.arg("--require-camera");
    }
    if options.next_time_codes {
        cmd.arg("--next-time-codes");
    }
    if options.handles > 0 {
        cmd.arg("--sample-handles").arg(options.handles.to_string());
    }
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            ReelError::Render(anyhow::anyhow!("starting {} flatten: {e}", exe.display()))
        })?;
    // Pass the child's lines on as they come, keeping its error message for ours.
    let mut message = Vec::new();
    if let Some(stderr) = child.stderr.take() {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            match line.strip_prefix("reel: error: ") {
                Some(m) => message.push(m.to_string()),
                None if !message.is_empty() => message.push(line),
                None => eprintln!("{line}"),
            }
        }
    }
    let status = child
        .wait()
        .map_err(|e| ReelError::Render(anyhow::anyhow!("waiting for reel flatten: {e}")))?;
    if !status.success() {
        let text = if message.is_empty() {
            format!("{}: reel flatten failed ({status})", path.display())
        } else {
            message.join("\n")
        };
        return Err(match status.code().and_then(ErrorKind::from_exit_code) {
            Some(ErrorKind::Input) => ReelError::input(text),
            Some(ErrorKind::Usage) => ReelError::Usage(text),
            Some(ErrorKind::Interrupted) => ReelError::Interrupted,
            _ => ReelError::Render(anyhow::anyhow!("{text}")),
        });
    }
    SceneDesc::load(&out).map_err(|e| ReelError::Render(e.into()))
}

/// A shot loaded to render.
pub struct RenderShot {
    pub scene: SceneDesc,
    /// How many of the scene's frames (the first ones) the job renders. The frames after them
    /// are next time codes of rendered frames, flattened only for their motion vectors.
    pub rendered: usize,
}

/// Loads `spec.shot` to render it: a camera is required, and with `motion` a USD shot is
/// sampled at each frame's next time code too, so a frame's motion vectors come from the shot
/// whichever frames the job holds (a `.reel` file has the samples it was flattened with).
pub fn load_for_render(
    spec: &JobSpec,
    motion: bool,
    flattener: &Flattener,
) -> Result<RenderShot, ReelError> {
    let mut options = flatten_options(spec, true)?;
    options.next_time_codes = motion;
    options.handles = spec.handles;
    let mut scene = load_with(&spec.shot, &options, spec, flattener, true)?;
    let rendered = match (&options.frames, is_reel_file(&spec.shot)) {
        (Some(frames), true) => select_frames(&mut scene, frames.frames(), &spec.shot)?,
        _ => scene.time.frames.len(),
    };
    // Handle frames the shot has samples for become frames after the rendered ones (built and
    // rendered by the multi-frame pass to feed its reuse, never written).
    for t in renderer::scene::handle_times(&scene.time.frames[..rendered], spec.handles) {
        if scene.time.sample_index(t).is_some() && !scene.time.frames.contains(&t) {
            scene.time.frames.push(t);
        }
    }
    Ok(RenderShot { scene, rendered })
}

/// `--frames` of a `.reel` file: its frames at those time codes become the first ones (the
/// frames the job renders), in the spec's order, the rest after them (handles are taken from
/// those). A farm can flatten a shot once and render its chunks from the file (or render each
/// chunk from the USD: what is animated is read from the stage either way). Returns how many frames are rendered; a time code the file does not hold is refused,
/// naming the file and the frames.
fn select_frames(scene: &mut SceneDesc, wanted: &[f64], path: &Path) -> Result<usize, ReelError> {
    let held = &scene.time.frames;
    let find = |t: f64| {
        held.iter()
            .position(|&h| (h - t).abs() <= 1e-6 * t.abs().max(1.0))
    };
    let mut picked: Vec<usize> = Vec::new();
    let mut missing = Vec::new();
    for &t in wanted {
        match find(t) {
            Some(i) if !picked.contains(&i) => picked.push(i),
            Some(_) => {}
            None => missing.push(format!("{t}")),
        }
    }
    if !missing.is_empty() {
        let (lo, hi) = held
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &t| {
                (a.min(t), b.max(t))
            });
        return Err(ReelError::usage(format!(
            "--frames: {} holds no frame {} (it holds {} frames, {lo} to {hi}); flatten the USD \
             shot again with those frames",
            path.display(),
            missing.join(", "),
            held.len()
        )));
    }
    let rest = (0..held.len()).filter(|i| !picked.contains(i));
    let order: Vec<usize> = picked.iter().copied().chain(rest).collect();
    scene.time.frames = order.iter().map(|&i| held[i]).collect();
    Ok(picked.len())
}

/// The scene's warnings that say an asset is missing: a texture not found or unreadable, a
/// composition error (an unresolved reference, payload or sublayer), usd-core failing to open
/// an asset.
pub fn missing_assets(warnings: &[String]) -> Vec<&String> {
    warnings
        .iter()
        .filter(|w| {
            (w.contains("texture ")
                && (w.contains(" not found") || w.contains("could not be read")))
                || w.starts_with("composition error:")
                || (w.starts_with("usd-core:")
                    && (w.contains("Could not open")
                        || w.contains("could not open")
                        || w.contains("Failed to open")
                        || w.contains("Cannot resolve")))
        })
        .collect()
}

/// Fails the job (as bad input) when assets are missing, unless `allow_missing`: then each is
/// warned about with the other warnings.
pub fn check_assets(scene: &SceneDesc, allow_missing: bool) -> Result<(), ReelError> {
    let missing = missing_assets(&scene.warnings);
    if !missing.is_empty() && !allow_missing {
        let list: Vec<&str> = missing.iter().map(|s| s.as_str()).collect();
        return Err(ReelError::input(format!(
            "{}: {} missing asset(s):\n  {}\n(fix the paths, or render anyway with \
             --allow-missing)",
            scene.source,
            missing.len(),
            list.join("\n  ")
        )));
    }
    for w in &scene.warnings {
        tracing::warn!("{}: {w}", scene.source);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_assets_are_told_from_other_warnings() {
        let w: Vec<String> = [
            "/Mat: texture ./a.png not found; its fallback value is used",
            "/Mat: texture pkg.usdz[b.png] could not be read through USD's asset resolver",
            "composition error: Could not open asset @./rocks.usda@ for reference",
            "usd-core: Could not open asset @./missing_layer.usda@ for sublayer",
            "/World/Light: UsdLux shaping is not rendered yet",
        ]
        .map(String::from)
        .to_vec();
        assert_eq!(missing_assets(&w).len(), 4);
        let mut scene = renderer::scenes::empty("s.usda");
        scene.warnings = w;
        let e = check_assets(&scene, false).unwrap_err();
        assert_eq!(e.exit_code(), 3);
        assert!(e.to_string().contains("--allow-missing"), "{e}");
        assert!(check_assets(&scene, true).is_ok());
    }

    #[test]
    fn a_render_settings_prim_other_than_the_stages_is_refused() {
        let mut scene = renderer::scenes::empty("s.usda");
        scene.render.path = Some("/Render/Main".into());
        let mut spec = JobSpec::default();
        assert!(check_render_settings(&scene, &spec).is_ok());
        spec.render_settings = Some("/Render/Main".into());
        assert!(check_render_settings(&scene, &spec).is_ok());
        spec.render_settings = Some("/Render/Other".into());
        let e = check_render_settings(&scene, &spec).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("/Render/Main"), "{e}");
    }
}
