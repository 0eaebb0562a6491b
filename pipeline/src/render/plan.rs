//! `reel render --validate`: load the shot, check camera, products and referenced files, and
//! say what the job would do — frames, outputs, AOVs, estimated memory — rendering nothing.

use std::fmt::Write;

use serde::Serialize;

use crate::error::ReelError;
use crate::job::JobSpec;
use crate::shot::{self, Flattener};

use super::{RenderJob, frame_path, has_frame_token};

/// What a job would render.
#[derive(Debug, Serialize)]
pub struct Plan {
    pub shot: String,
    pub camera: Option<String>,
    pub render_settings: Option<String>,
    pub frames: Vec<f64>,
    pub outputs: Vec<String>,
    /// Outputs that exist (left alone with `--skip-existing`).
    pub existing: Vec<String>,
    pub resolution: [u32; 2],
    pub samples: u32,
    pub integrator: String,
    pub aovs: Vec<String>,
    /// Frames each side the multi-frame pass reuses samples across (0: frame by frame).
    pub window: u32,
    /// A rough peak: the flattened scene, its BVHs and the open frames' film and AOV buffers
    /// (2 × window + 1 of them).
    pub estimated_memory_bytes: u64,
    /// Missing textures and unresolved assets (the job fails on them without
    /// `--allow-missing`).
    pub missing_assets: Vec<String>,
    pub warnings: Vec<String>,
}

impl Plan {
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "shot:       {}", self.shot);
        let _ = writeln!(
            s,
            "camera:     {}",
            self.camera.as_deref().unwrap_or("(none)")
        );
        if let Some(rs) = &self.render_settings {
            let _ = writeln!(s, "settings:   {rs}");
        }
        let _ = writeln!(
            s,
            "image:      {}x{}, {} spp, {}",
            self.resolution[0], self.resolution[1], self.samples, self.integrator
        );
        let _ = writeln!(s, "aovs:       beauty{}", {
            let mut a = String::new();
            for n in &self.aovs {
                a.push_str(", ");
                a.push_str(n);
            }
            a
        });
        let _ = writeln!(
            s,
            "frames:     {} ({})",
            self.frames.len(),
            summarise(&self.frames)
        );
        if let (Some(first), Some(last)) = (self.outputs.first(), self.outputs.last()) {
            let _ = writeln!(s, "outputs:    {first} … {last}");
        }
        if !self.existing.is_empty() {
            let _ = writeln!(s, "existing:   {} of them", self.existing.len());
        }
        if self.window > 0 {
            let _ = writeln!(s, "window:     ±{} frames (multi-frame pass)", self.window);
        } else {
            let _ = writeln!(s, "window:     none (frame by frame)");
        }
        let _ = writeln!(
            s,
            "memory:     about {:.1} MiB",
            self.estimated_memory_bytes as f64 / (1024.0 * 1024.0)
        );
        for m in &self.missing_assets {
            let _ = writeln!(s, "missing:    {m}");
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning:    {w}");
        }
        s
    }
}

fn summarise(frames: &[f64]) -> String {
    match frames {
        [] => "none".into(),
        [one] => one.to_string(),
        [first, .., last] => format!("{first} to {last}"),
    }
}

/// Loads the shot and builds its plan. Fails (as bad input) on missing assets unless the spec
/// allows them — after the plan is printed by the caller, which gets it either way.
pub fn plan(spec: &JobSpec, flattener: &Flattener) -> Result<(Plan, Option<ReelError>), ReelError> {
    let motion = spec.aovs.is_empty() || spec.aovs.iter().any(|a| a == "motion");
    let shot = shot::load_for_render(spec, motion, flattener)?;
    let scene = &shot.scene;
    let job = RenderJob::new(scene, spec)?;
    let frames = scene.time.frames[..shot.rendered].to_vec();
    if frames.len() > 1 && !has_frame_token(&spec.output) {
        return Err(ReelError::usage(format!(
            "-o {}: {} frames would all go to one file; put $F4, #### or %04d in the pattern",
            spec.output,
            frames.len()
        )));
    }
    let outputs: Vec<String> = frames
        .iter()
        .map(|&t| frame_path(&spec.output, t))
        .collect();
    let existing = outputs
        .iter()
        .filter(|p| std::path::Path::new(p).is_file())
        .cloned()
        .collect();
    let stats = scene.stats();
    let [w, h] = job.resolution;
    // The films: one frame's (beauty and AOVs), times the 2K + 1 a multi-frame pass holds
    // open; the BVH about 64 bytes a triangle.
    let window = window_of_job(scene, &job, shot.rendered);
    let open = (2 * window as usize + 1).min(shot.rendered + 2 * job.handles as usize);
    let film = renderer::integrator::FrameImage::bytes_estimate(w, h, &job.aovs) * open as u64;
    let bvh = 64 * (stats.triangles_stored_once + 2 * stats.triangles_per_frame);
    let missing: Vec<String> = shot::missing_assets(&scene.warnings)
        .into_iter()
        .cloned()
        .collect();
    let warnings = scene
        .warnings
        .iter()
        .filter(|w| !missing.contains(w))
        .chain(&job.warnings)
        .cloned()
        .collect();
    let failure = (!missing.is_empty() && !spec.allow_missing).then(|| {
        ReelError::input(format!(
            "{}: {} missing asset(s) (listed above); fix them, or render anyway with \
             --allow-missing",
            scene.source,
            missing.len()
        ))
    });
    Ok((
        Plan {
            shot: scene.source.clone(),
            camera: scene.camera.as_ref().map(|c| c.path.clone()),
            render_settings: scene.render.path.clone(),
            frames,
            outputs,
            existing,
            resolution: job.resolution,
            samples: job.settings.spp,
            integrator: format!("{:?}", job.settings.integrator).to_lowercase(),
            aovs: job.aovs.iter().map(|a| a.name().to_string()).collect(),
            window,
            estimated_memory_bytes: stats.bytes + bvh + film,
            missing_assets: missing,
            warnings,
        },
        failure,
    ))
}

/// The window the job's render would reuse across: 0 where it renders frame by frame.
fn window_of_job(scene: &renderer::scene::SceneDesc, job: &RenderJob, rendered: usize) -> u32 {
    let options = renderer::world::FrameOptions {
        resolution: job.resolution,
    };
    if !job.reuse || rendered < 2 {
        return 0;
    }
    let built = renderer::world::Scene::new(scene.clone());
    if renderer::temporal::reuse_blocker(&built, &job.settings, &options).is_some() {
        return 0;
    }
    let pass = super::frames::PassSettings {
        settings: job.settings.clone(),
        options,
        reuse: job.reuse,
        window: job.window,
        handles: job.handles,
    };
    let slots: Vec<usize> = (0..rendered).collect();
    super::frames::window_of(&built, &slots, &pass, &job.aovs)
}
