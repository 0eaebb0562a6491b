//! Rendering a shot frame by frame to OpenEXR files (the multi-frame pass replaces the loop
//! when it lands).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use renderer::SceneDesc;
use renderer::aov::Aov;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame_with_aovs};
use renderer::output::{ExrCompression, FrameMeta};
use renderer::world::{FrameOptions, Scene};

use crate::cli::{ColorFormatArg, CompressionArg, IntegratorArg, RenderArgs};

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
            let beauty = matches!(
                var.source_name.as_str(),
                "Ci" | "C" | "color" | "beauty" | "a"
            ) || var.name == "color";
            if beauty {
                continue;
            }
            match Aov::from_name(&var.source_name).or_else(|| Aov::from_name(&var.name)) {
                Some(a) => push(a),
                None => warnings.push(format!(
                    "{}: RenderVar sourceName `{}` ({}) is not an AOV Reel renders (valid: {}); skipped",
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

/// Renders every frame of `scene` to `pattern`. Returns the files written.
pub fn render(scene: SceneDesc, pattern: &str, job: &RenderJob) -> Result<Vec<PathBuf>> {
    let frames = scene.time.frames.clone();
    if frames.len() > 1 && !has_frame_token(pattern) {
        bail!(
            "-o {pattern}: {} frames would all go to one file; put $F4 or #### in the pattern",
            frames.len()
        );
    }
    let fps = scene.time.frames_per_second;
    let built = Scene::new(scene);
    for w in built.warnings.iter().chain(&job.warnings) {
        tracing::warn!("{}: {w}", built.desc.source);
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
    let wants_motion = job.aovs.contains(&Aov::Motion);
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
    let mut written = Vec::new();
    let mut upcoming = None;
    for (i, &t) in frames.iter().enumerate() {
        let path = PathBuf::from(frame_path(pattern, t));
        let started = std::time::Instant::now();
        let options = FrameOptions {
            resolution: job.resolution,
        };
        let (image, world_to_camera, world_to_ndc) = pool.install(|| {
            // Motion vectors need the next frame; it is kept for the next iteration.
            let frame = upcoming.take().unwrap_or_else(|| built.frame(i, &options));
            let next = (wants_motion && i + 1 < frames.len()).then(|| built.frame(i + 1, &options));
            let image = render_frame_with_aovs(
                &frame,
                next.as_ref(),
                &job.settings,
                &job.aovs,
                &|done, total| bar.set_message(format!("{done}/{total}")),
            );
            let (w2c, w2ndc) = frame.camera.header_matrices(0.0);
            upcoming = next;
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
    Path::new(pattern).parent().unwrap_or(Path::new("."))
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
