//! Rendering a shot frame by frame to OpenEXR files (the multi-frame pass replaces the loop
//! when it lands).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use renderer::SceneDesc;
use renderer::aov::{Aov, MotionVectors, RenderVarSource};
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame_with_aovs};
use renderer::output::{ExrCompression, FrameMeta};
use renderer::world::{FrameOptions, Scene};

use crate::cli::{ColorFormatArg, CompressionArg, IntegratorArg, RenderArgs};
use crate::shot::RenderShot;

/// A render job's validated settings: flags over the shot's `reel:*` settings over defaults.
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
    /// What the job ignored (RenderVars Reel cannot render), one line each.
    pub warnings: Vec<String>,
}

/// The AOVs of a job: `--aov` names, else the shot's RenderVars (beauty is always written).
fn choose_aovs(scene: &SceneDesc, names: &[String]) -> Result<(Vec<Aov>, Vec<String>)> {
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
                None => bail!("--aov {n}: unknown AOV; valid names: {}", Aov::names()),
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
    pub fn new(scene: &SceneDesc, args: &RenderArgs) -> Result<Self> {
        let reel = &scene.render.reel;
        let resolution = match &args.res {
            Some(r) if r.len() == 2 => [r[0], r[1]],
            Some(_) => bail!("--res takes two numbers: width and height"),
            None => scene.render.resolution,
        };
        if resolution[0] == 0
            || resolution[1] == 0
            || resolution[0] > 65536
            || resolution[1] > 65536
        {
            bail!(
                "--res {} {}: width and height must be between 1 and 65536",
                resolution[0],
                resolution[1]
            );
        }
        let spp = args.samples.or(reel.samples).unwrap_or(16);
        if spp == 0 {
            bail!("--samples 0: at least one sample per pixel is needed");
        }
        let integrator = match args.integrator {
            Some(IntegratorArg::Bdpt) => IntegratorKind::Bdpt,
            Some(IntegratorArg::Pt) => IntegratorKind::Pt,
            None => match reel.integrator.as_deref() {
                None => IntegratorKind::Bdpt,
                Some(s) => s.parse().map_err(|e: String| {
                    anyhow::anyhow!("{}: reel:integrator: {e}", scene.source)
                })?,
            },
        };
        if args.strategy_images && integrator != IntegratorKind::Bdpt {
            bail!("--strategy-images needs --integrator bdpt");
        }
        if args.crypto_ranks == 0 || args.crypto_ranks > 32 {
            bail!("--crypto-ranks {}: between 1 and 32", args.crypto_ranks);
        }
        if args.threads == Some(0) {
            bail!("--threads 0: at least one thread is needed");
        }
        let (aovs, warnings) = choose_aovs(scene, &args.aovs)?;
        Ok(Self {
            aovs,
            compression: match args.compression {
                CompressionArg::Zip => ExrCompression::Zip,
                CompressionArg::Piz => ExrCompression::Piz,
                CompressionArg::None => ExrCompression::None,
            },
            float_color: args.color_format == ColorFormatArg::Float,
            crypto_ranks: args.crypto_ranks,
            warnings,
            resolution,
            settings: RenderSettings {
                spp,
                integrator,
                seed: args.seed.or(reel.seed).unwrap_or(0),
                strategy_images: args.strategy_images,
                ..RenderSettings::default()
            },
            threads: args.threads,
        })
    }
}

/// The output path of `frame` for a pattern with `$F4`, `$F` or `####` in it.
pub fn frame_path(pattern: &str, frame: f64) -> String {
    let padded = |width: usize| {
        if frame.fract() == 0.0 {
            format!("{:0width$}", frame as i64)
        } else {
            let whole = format!("{:0width$}", frame.trunc() as i64);
            let frac = format!("{:.3}", frame.fract().abs());
            format!(
                "{whole}{}",
                frac.trim_start_matches('0').trim_end_matches('0')
            )
        }
    };
    let mut out = String::new();
    let mut rest = pattern;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("$F") {
            let digits: String = r.chars().take_while(|c| c.is_ascii_digit()).collect();
            let width = digits.parse().unwrap_or(1);
            out.push_str(&padded(width));
            rest = &r[digits.len()..];
        } else if rest.starts_with('#') {
            let width = rest.chars().take_while(|&c| c == '#').count();
            out.push_str(&padded(width));
            rest = &rest[width..];
        } else {
            let c = rest.chars().next().unwrap_or_default();
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// `NAME.exr` → `NAME.s<S>t<T>.exr`.
fn strategy_path(frame: &Path, s: u32, t: u32) -> PathBuf {
    let stem = frame
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = frame
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_else(|| "exr".into());
    frame.with_file_name(format!("{stem}.s{s}t{t}.{ext}"))
}

fn has_frame_token(pattern: &str) -> bool {
    pattern.contains("$F") || pattern.contains('#')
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

/// Renders the frames of `shot` to `pattern`. Returns the files written.
pub fn render(shot: RenderShot, pattern: &str, job: &RenderJob) -> Result<Vec<PathBuf>> {
    let RenderShot {
        mut scene,
        rendered,
    } = shot;
    let frames = scene.time.frames[..rendered].to_vec();
    if frames.len() > 1 && !has_frame_token(pattern) {
        bail!(
            "-o {pattern}: {} frames would all go to one file; put $F4 or #### in the pattern",
            frames.len()
        );
    }
    // Motion vectors of a closed shutter need the scene at each frame's next time code.
    let (next, unmoved) = if job.aovs.contains(&Aov::Motion) {
        let next = next_time_codes(&mut scene, rendered);
        let unmoved: Vec<String> = frames
            .iter()
            .zip(&next)
            .filter(|(t, n)| n.is_none() && !MotionVectors::from_shutter(&scene, **t))
            .map(|(t, _)| format!("{t} (time code {})", t + 1.0))
            .collect();
        (next, unmoved)
    } else {
        (vec![None; rendered], Vec::new())
    };
    let fps = scene.time.frames_per_second;
    let built = Scene::new(scene);
    for w in built.warnings.iter().chain(&job.warnings) {
        tracing::warn!("{}: {w}", built.desc.source);
    }
    if !unmoved.is_empty() {
        tracing::warn!(
            "{}: motion vectors are zero at frame {}: the shutter is closed and the shot has no \
             sample at the next time code (a USD shot rendered with --frames samples it; a .reel \
             file holds the frames it was flattened with)",
            built.desc.source,
            unmoved.join(", ")
        );
    }
    let settings_text = vec![
        ("samples".to_string(), job.settings.spp.to_string()),
        (
            "integrator".to_string(),
            format!("{:?}", job.settings.integrator).to_lowercase(),
        ),
        ("seed".to_string(), job.settings.seed.to_string()),
        ("maxDepth".to_string(), job.settings.max_depth.to_string()),
        ("source".to_string(), built.desc.source.clone()),
    ];
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(job.threads.unwrap_or(0))
        .build()
        .context("starting the render threads")?;
    let bar = indicatif::ProgressBar::new(frames.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] frame {pos}/{len}, tiles {msg} ({elapsed} elapsed, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix("reel");
    let options = FrameOptions {
        resolution: job.resolution,
    };
    let mut written = Vec::new();
    // The scene at the last frame's next time code, kept when it is the next frame rendered.
    let mut kept = None;
    for (i, &t) in frames.iter().enumerate() {
        let path = PathBuf::from(frame_path(pattern, t));
        let started = std::time::Instant::now();
        let (image, world_to_camera, world_to_ndc) = pool.install(|| {
            let frame = match kept.take() {
                Some((j, frame)) if j == i => frame,
                _ => built.frame(i, &options),
            };
            let later = next[i].map(|j| (j, built.frame(j, &options)));
            let image = render_frame_with_aovs(
                &frame,
                later.as_ref().map(|(_, f)| f),
                &job.settings,
                &job.aovs,
                &|done, total| bar.set_message(format!("{done}/{total}")),
            );
            let (w2c, w2ndc) = frame.camera.header_matrices(0.0);
            kept = later;
            (image, w2c, w2ndc)
        });
        let meta = FrameMeta {
            frame: t,
            fps,
            world_to_camera: Some(world_to_camera),
            world_to_ndc: Some(world_to_ndc),
            compression: job.compression,
            float_color: job.float_color,
            crypto_ranks: job.crypto_ranks,
            settings: settings_text.clone(),
        };
        renderer::output::write_frame(&path, &image.film, Some(&image.aovs), &meta)?;
        for ((s, k), film) in &image.strategies {
            let debug = strategy_path(&path, *s, *k);
            renderer::output::write_beauty(&debug, film, t, fps)?;
        }
        bar.inc(1);
        tracing::info!(
            "frame {t}: {} in {:.2} s",
            path.display(),
            started.elapsed().as_secs_f64()
        );
        written.push(path);
    }
    bar.finish_and_clear();
    Ok(written)
}

/// The folder a pattern writes into, for messages.
pub fn pattern_dir(pattern: &str) -> &Path {
    match Path::new(pattern).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_tokens_expand() {
        assert_eq!(frame_path("a.$F4.exr", 7.0), "a.0007.exr");
        assert_eq!(frame_path("a.####.exr", 101.0), "a.0101.exr");
        assert_eq!(frame_path("a.$F.exr", 12.0), "a.12.exr");
        assert_eq!(frame_path("a_$F2_#.exr", 3.0), "a_03_3.exr");
        assert_eq!(frame_path("a.$F4.exr", 101.5), "a.0101.5.exr");
        assert_eq!(frame_path("still.exr", 1.0), "still.exr");
        assert!(has_frame_token("x.####.exr") && !has_frame_token("x.exr"));
        assert_eq!(
            strategy_path(Path::new("out/a.0001.exr"), 1, 2),
            PathBuf::from("out/a.0001.s1t2.exr")
        );
    }
}
