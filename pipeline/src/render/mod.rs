//! Rendering a job: [`run_job`] loads the shot, checks it, renders its frames through
//! [`frames::render_frames`] and writes each finished frame atomically.
//!
//! - [`pattern`]: output path patterns (`$F4`, `####`, `%04d`).
//! - [`frames`]: the frame loop, the one piece the multi-frame pass replaces.
//! - [`plan`]: `--validate`: what a job would render, without rendering.
//!
//! [`RenderJob`] is the validated form of a [`JobSpec`]'s overrides over the shot's `reel:*`
//! settings over the defaults.

pub mod frames;
pub mod pattern;
pub mod plan;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use renderer::SceneDesc;
use renderer::aov::{Aov, MotionVectors, RenderVarSource};
use renderer::integrator::{IntegratorKind, RenderSettings};
use renderer::output::{ExrCompression, FrameMeta};
use renderer::world::{FrameOptions, Scene};

use crate::error::{Classify, ReelError};
use crate::job::{ColorFormat, Compression, Integrator, JobSpec};
use crate::progress::{ProgressSink, Tracker};
use crate::shot::{self, Flattener, RenderShot};

pub use pattern::{frame_path, has_frame_token, pattern_dir};

/// A render job's validated settings: the spec's overrides over the shot's `reel:*` settings
/// over defaults.
#[derive(Clone, Debug)]
pub struct RenderJob {
    pub resolution: [u32; 2],
    pub settings: RenderSettings,
    pub threads: Option<usize>,
    pub aovs: Vec<Aov>,
    pub compression: ExrCompression,
    /// Colour channels as 32-bit floats.
    pub float_color: bool,
    /// Cryptomatte ranks per pixel.
    pub crypto_ranks: usize,
    /// Reuse across frames (default on; frame by frame until the multi-frame pass lands).
    pub reuse: bool,
    /// Frames per multi-frame window.
    pub window: Option<u32>,
    pub handles: u32,
    /// What the job ignored (RenderVars Reel cannot render), one line each.
    pub warnings: Vec<String>,
}

/// The AOVs of a job: `--aov` names, else the shot's RenderVars (beauty is always written).
fn choose_aovs(scene: &SceneDesc, names: &[String]) -> Result<(Vec<Aov>, Vec<String>), ReelError> {
    let mut aovs = Vec::new();
    let mut warnings = Vec::new();
    let mut push = |a: Aov| {
        if !aovs.contains(&a) {
            aovs.push(a);
        }
    };
    if !names.is_empty() {
        for n in names {
            match Aov::from_name(n) {
                Some(a) => push(a),
                None => {
                    return Err(ReelError::usage(format!(
                        "--aov {n}: unknown AOV; valid names: {}",
                        Aov::names()
                    )));
                }
            }
        }
        return Ok((aovs, warnings));
    }
    for product in &scene.render.products {
        for var in &product.vars {
            // By sourceName (Reel's names and Hydra's tokens), else by the RenderVar's name.
            let source = RenderVarSource::parse(&var.source_name)
                .or_else(|| RenderVarSource::parse(&var.name));
            match source {
                Some(RenderVarSource::Beauty) => {}
                Some(RenderVarSource::Aov(a)) => push(a),
                None => warnings.push(format!(
                    "{}: RenderVar sourceName `{}` ({}) is not an AOV Reel renders (valid: {}, \
                     and Hydra's color, depth, cameraDepth, normal, instanceId); skipped",
                    var.path,
                    var.source_name,
                    var.source_type,
                    Aov::names()
                )),
            }
        }
    }
    Ok((aovs, warnings))
}

impl RenderJob {
    pub fn new(scene: &SceneDesc, spec: &JobSpec) -> Result<Self, ReelError> {
        let reel = &scene.render.reel;
        let o = &spec.overrides;
        let resolution = o.resolution.unwrap_or(scene.render.resolution);
        if resolution[0] == 0
            || resolution[1] == 0
            || resolution[0] > 65536
            || resolution[1] > 65536
        {
            return Err(ReelError::usage(format!(
                "--res {} {}: width and height must be between 1 and 65536",
                resolution[0], resolution[1]
            )));
        }
        let spp = o.samples.or(reel.samples).unwrap_or(16);
        if spp == 0 {
            return Err(ReelError::usage(
                "--samples 0: at least one sample per pixel is needed",
            ));
        }
        let integrator = match o.integrator {
            Some(Integrator::Bdpt) => IntegratorKind::Bdpt,
            Some(Integrator::Pt) => IntegratorKind::Pt,
            None => match reel.integrator.as_deref() {
                None => IntegratorKind::Bdpt,
                Some(s) => s.parse().map_err(|e: String| {
                    ReelError::input(format!("{}: reel:integrator: {e}", scene.source))
                })?,
            },
        };
        if spec.exr.strategy_images && integrator != IntegratorKind::Bdpt {
            return Err(ReelError::usage(
                "--strategy-images needs --integrator bdpt",
            ));
        }
        if spec.exr.crypto_ranks == 0 || spec.exr.crypto_ranks > 32 {
            return Err(ReelError::usage(format!(
                "--crypto-ranks {}: between 1 and 32",
                spec.exr.crypto_ranks
            )));
        }
        if o.threads == Some(0) {
            return Err(ReelError::usage(
                "--threads 0: at least one thread is needed",
            ));
        }
        let window = o.window.or(reel.window);
        if let Some(k) = window.filter(|&k| k > renderer::temporal::MAX_WINDOW) {
            return Err(ReelError::usage(format!(
                "--window {k}: at most {} frames each side (0: frame by frame)",
                renderer::temporal::MAX_WINDOW
            )));
        }
        let (aovs, warnings) = choose_aovs(scene, &spec.aovs)?;
        Ok(Self {
            aovs,
            compression: match spec.exr.compression {
                Compression::Zip => ExrCompression::Zip,
                Compression::Piz => ExrCompression::Piz,
                Compression::None => ExrCompression::None,
            },
            float_color: spec.exr.color_format == ColorFormat::Float,
            crypto_ranks: spec.exr.crypto_ranks,
            reuse: o.reuse.or(reel.reuse).unwrap_or(true),
            window,
            handles: spec.handles,
            warnings,
            resolution,
            settings: RenderSettings {
                spp,
                integrator,
                seed: o.seed.or(reel.seed).unwrap_or(0),
                strategy_images: spec.exr.strategy_images,
                ..RenderSettings::default()
            },
            threads: o.threads,
        })
    }

    /// The `reel/*` header attributes of every frame.
    fn header_settings(&self, source: &str) -> Vec<(String, String)> {
        vec![
            ("samples".to_string(), self.settings.spp.to_string()),
            (
                "integrator".to_string(),
                format!("{:?}", self.settings.integrator).to_lowercase(),
            ),
            ("seed".to_string(), self.settings.seed.to_string()),
            ("maxDepth".to_string(), self.settings.max_depth.to_string()),
            ("source".to_string(), header_text(source)),
        ]
    }
}

/// The header's settings plus what the multi-frame pass did for the frame: the window, the
/// share of reused samples that survived validation, the effective samples per pixel.
fn with_reuse_stats(
    header: &[(String, String)],
    stats: Option<&renderer::temporal::FrameStats>,
) -> Vec<(String, String)> {
    let mut out = header.to_vec();
    let (window, survived, effective) = match stats {
        Some(s) => (
            s.window.to_string(),
            format!("{:.3}", s.survived()),
            format!("{:.1}", s.effective_spp()),
        ),
        None => ("0".into(), "0".into(), String::new()),
    };
    out.push(("reuseWindow".into(), window));
    out.push(("reuseSurvived".into(), survived));
    if !effective.is_empty() {
        out.push(("effectiveSamples".into(), effective));
    }
    out
}

/// `text` as an EXR header string: OpenEXR text attributes hold bytes, and the `exr` crate
/// refuses (panics on) characters past Latin-1, so anything outside printable ASCII is written as
/// a `\u{…}` escape (a shot path with odd Unicode in it must not crash the write).
fn header_text(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii() && !c.is_ascii_control() {
                c.to_string()
            } else {
                c.escape_unicode().to_string()
            }
        })
        .collect()
}

/// What a finished job did.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct JobOutcome {
    /// Frames written, in order.
    pub written: Vec<PathBuf>,
    /// Frames left alone because their file existed (`skip_existing`).
    pub skipped: Vec<PathBuf>,
    pub resolution: [u32; 2],
    pub samples: u32,
    pub integrator: String,
    pub seconds: f64,
}

/// Loads `spec`'s shot (flattening USD with `flattener`) and renders it; see [`render_shot`].
pub fn run_job(
    spec: &JobSpec,
    flattener: &Flattener,
    sink: &dyn ProgressSink,
    cancel: Option<&AtomicBool>,
) -> Result<JobOutcome, ReelError> {
    if spec.output.is_empty() {
        return Err(ReelError::usage("-o: an output pattern is needed"));
    }
    Tracker::new(sink, 0, 0).loading();
    // Without --aov the shot's RenderVars, known once it is loaded, may ask for motion.
    let motion = spec.aovs.is_empty() || spec.aovs.iter().any(|a| a == Aov::Motion.name());
    let shot = shot::load_for_render(spec, motion, flattener)?;
    shot::check_assets(&shot.scene, spec.allow_missing)?;
    render_shot(shot, spec, sink, cancel)
}

/// Renders the frames of a loaded `shot` to `spec.output`, writing each through
/// [`renderer::fs::write_atomic`] under [`crate::interrupt::guard_write`]. With `cancel` set
/// (the Python module's interrupt) the job stops before writing the next frame.
pub fn render_shot(
    shot: RenderShot,
    spec: &JobSpec,
    sink: &dyn ProgressSink,
    cancel: Option<&AtomicBool>,
) -> Result<JobOutcome, ReelError> {
    let started = std::time::Instant::now();
    let job = RenderJob::new(&shot.scene, spec)?;
    let RenderShot {
        mut scene,
        rendered,
    } = shot;
    let pattern = spec.output.as_str();
    let times = scene.time.frames[..rendered].to_vec();
    if times.len() > 1 && !has_frame_token(pattern) {
        return Err(ReelError::usage(format!(
            "-o {pattern}: {} frames would all go to one file; put $F4, #### or %04d in the \
             pattern",
            times.len()
        )));
    }
    // Frames whose file exists are left alone with skip_existing (a requeued daemon job
    // resumes this way: files are whole or absent, never partial).
    let paths: Vec<PathBuf> = times
        .iter()
        .map(|&t| PathBuf::from(frame_path(pattern, t)))
        .collect();
    let mut outcome = JobOutcome {
        resolution: job.resolution,
        samples: job.settings.spp,
        integrator: format!("{:?}", job.settings.integrator).to_lowercase(),
        ..JobOutcome::default()
    };
    let todo: Vec<usize> = (0..rendered)
        .filter(|&i| {
            let skip = spec.skip_existing && paths[i].is_file();
            if skip {
                outcome.skipped.push(paths[i].clone());
            }
            !skip
        })
        .collect();
    // Motion vectors of a closed shutter need the scene at each frame's next time code.
    let next = if job.aovs.contains(&Aov::Motion) {
        let next = next_time_codes(&mut scene, rendered);
        let unmoved: Vec<String> = todo
            .iter()
            .filter(|&&i| next[i].is_none() && !MotionVectors::from_shutter(&scene, times[i]))
            .map(|&i| format!("{} (time code {})", times[i], times[i] + 1.0))
            .collect();
        if !unmoved.is_empty() {
            tracing::warn!(
                "{}: motion vectors are zero at frame {}: the shutter is closed and the shot \
                 has no sample at the next time code (a USD shot rendered with --frames samples \
                 it; a .reel file holds the frames it was flattened with)",
                scene.source,
                unmoved.join(", ")
            );
        }
        next
    } else {
        vec![None; rendered]
    };
    let fps = scene.time.frames_per_second;
    let frames: Vec<frames::FrameToRender> = todo
        .iter()
        .map(|&i| frames::FrameToRender {
            index: i,
            next: next[i],
        })
        .collect();
    let pixels = u64::from(job.resolution[0]) * u64::from(job.resolution[1]);
    let tracker = Tracker::new(sink, rendered, pixels * u64::from(job.settings.spp));
    for _ in &outcome.skipped {
        tracker.frame_finished(true);
    }
    if !frames.is_empty() {
        let built = Scene::new(scene);
        for w in built.warnings.iter().chain(&job.warnings) {
            tracing::warn!("{}: {w}", built.desc.source);
        }
        let header = job.header_settings(&built.desc.source);
        let pass = frames::PassSettings {
            settings: job.settings.clone(),
            options: FrameOptions {
                resolution: job.resolution,
            },
            reuse: job.reuse,
            window: job.window,
            handles: job.handles,
        };
        // Frames whose camera saw nothing but lights and the background: said after the
        // render (a camera aimed away from the shot otherwise gives a silent empty frame).
        let mut empty: Vec<f64> = Vec::new();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(job.threads.unwrap_or(0))
            .build()
            .render_err("starting the render threads")?;
        let mut write = |position: usize,
                         image: renderer::integrator::FrameImage,
                         camera: frames::CameraHeader| {
            if cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                return Err(ReelError::Interrupted);
            }
            let i = frames[position].index;
            let (t, path) = (times[i], &paths[i]);
            if image.film.alphas.iter().all(|&a| a == 0.0) {
                empty.push(t);
            }
            let meta = FrameMeta {
                frame: t,
                fps,
                world_to_camera: Some(camera.world_to_camera),
                world_to_ndc: Some(camera.world_to_ndc),
                compression: job.compression,
                float_color: job.float_color,
                crypto_ranks: job.crypto_ranks,
                settings: with_reuse_stats(&header, camera.reuse.as_ref()),
            };
            crate::interrupt::guard_write(|| -> Result<(), ReelError> {
                renderer::output::write_frame(path, &image.film, Some(&image.aovs), &meta)
                    .render_err(format!("frame {t}"))?;
                for ((s, k), film) in &image.strategies {
                    let debug = pattern::strategy_path(path, *s, *k);
                    renderer::output::write_beauty(&debug, film, t, fps)
                        .render_err(format!("frame {t}"))?;
                }
                Ok(())
            })?;
            tracing::info!("frame {t}: {}", path.display());
            outcome.written.push(path.clone());
            tracker.frame_finished(false);
            Ok(())
        };
        pool.install(|| {
            frames::render_frames(&built, &frames, &pass, &job.aovs, &tracker, &mut write)
        })?;
        if !empty.is_empty() {
            let camera = built
                .desc
                .camera
                .as_ref()
                .map_or("the default camera".to_string(), |c| {
                    format!("camera {}", c.path)
                });
            let shown: Vec<String> = empty.iter().take(8).map(|t| t.to_string()).collect();
            tracing::warn!(
                "{}: {} of {} frame(s) show no geometry ({}{}): {camera} sees only lights and \
                 the background there; check its placement, aim and clipping range",
                built.desc.source,
                empty.len(),
                frames.len(),
                shown.join(", "),
                if empty.len() > 8 { ", ..." } else { "" }
            );
        }
    }
    tracker.done();
    outcome.seconds = started.elapsed().as_secs_f64();
    Ok(outcome)
}

/// For each of the first `rendered` frames of `scene` whose motion vectors need it (a closed
/// shutter), the index of the frame at its next time code: a frame of the scene, or a sample
/// time made a frame (built, never rendered). `None` where the shot has no sample there.
fn next_time_codes(scene: &mut SceneDesc, rendered: usize) -> Vec<Option<usize>> {
    let mut index: HashMap<u64, usize> = HashMap::new();
    for (j, f) in scene.time.frames.iter().enumerate() {
        index.entry(f.to_bits()).or_insert(j);
    }
    (0..rendered)
        .map(|i| {
            let t = scene.time.frames[i];
            if MotionVectors::from_shutter(scene, t) {
                return None;
            }
            let next = t + 1.0;
            if let Some(&j) = index.get(&next.to_bits()) {
                return Some(j);
            }
            let time = &mut scene.time;
            time.sample_index(next)?;
            time.frames.push(next);
            index.insert(next.to_bits(), time.frames.len() - 1);
            Some(time.frames.len() - 1)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_beat_shot_settings_and_reuse_defaults_on() {
        let mut scene = renderer::scenes::empty("test");
        scene.render.reel.samples = Some(64);
        scene.render.reel.window = Some(12);
        let mut spec = JobSpec::default();
        let job = RenderJob::new(&scene, &spec).unwrap();
        assert_eq!(
            (job.settings.spp, job.window, job.reuse),
            (64, Some(12), true)
        );
        spec.overrides.samples = Some(2);
        spec.overrides.reuse = Some(false);
        let job = RenderJob::new(&scene, &spec).unwrap();
        assert_eq!((job.settings.spp, job.reuse), (2, false));
        spec.overrides.samples = Some(0);
        let e = RenderJob::new(&scene, &spec).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{e}");
    }

    #[test]
    fn header_text_escapes_what_exr_cannot_hold() {
        assert_eq!(header_text("/a/b.usda"), "/a/b.usda");
        assert_eq!(header_text("x\u{202e}é"), "x\\u{202e}\\u{e9}");
    }
}
