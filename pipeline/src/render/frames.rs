//! The one place frames are rendered: [`render_frames`].
//!
//! It takes the built scene, the frames to write (indices into the scene's frames), the handle
//! count and the pass settings, and hands each finished frame to `on_frame` in order. Where the
//! images go (paths, skip-existing, atomic writes) is the caller's business. With reuse on (the
//! default) the frames go through the multi-frame pass (`renderer::temporal`), with the
//! `handles` frames each side of the range as extra sources; `--reuse off` renders frame by
//! frame, the baseline.

use renderer::aov::Aov;
use renderer::camera::Camera;
use renderer::integrator::{FrameImage, RenderSettings, render_frame_with_aovs};
use renderer::temporal::{self, FrameStats, Reuse};
use renderer::world::{FrameOptions, Scene};

use crate::error::ReelError;
use crate::progress::Tracker;

/// One frame the job writes.
#[derive(Clone, Copy, Debug)]
pub struct FrameToRender {
    /// Its index among the built scene's frames.
    pub index: usize,
    /// The index of the frame at its next time code, when its motion vectors need one.
    pub next: Option<usize>,
}

/// How the frames are rendered.
#[derive(Clone, Debug)]
pub struct PassSettings {
    pub settings: RenderSettings,
    pub options: FrameOptions,
    /// Reuse path estimates across frames (the multi-frame pass); frame by frame ignores it.
    pub reuse: bool,
    /// Frames each side a sample is reused in (`None`: the renderer's choice from the motion,
    /// [`temporal::default_window`]); frame by frame ignores it.
    pub window: Option<u32>,
    /// Frames rendered on each side of the range to feed reuse, never handed out. Frame by
    /// frame there is nothing to feed, so none are rendered.
    pub handles: u32,
}

/// What an EXR header needs from the frame's camera (Imath row-vector layout).
#[derive(Clone, Copy, Debug)]
pub struct CameraHeader {
    pub world_to_camera: [f32; 16],
    pub world_to_ndc: [f32; 16],
    /// What the multi-frame pass did for the frame (`None` frame by frame).
    pub reuse: Option<FrameStats>,
}

/// Renders `frames` of `scene` in order, calling `on_frame(position in frames, image, header)`
/// as each finishes; stops at the first error `on_frame` returns.
pub fn render_frames(
    scene: &Scene,
    frames: &[FrameToRender],
    pass: &PassSettings,
    aovs: &[Aov],
    progress: &Tracker<'_>,
    on_frame: &mut dyn FnMut(usize, FrameImage, CameraHeader) -> Result<(), ReelError>,
) -> Result<(), ReelError> {
    if pass.reuse && frames.len() + 2 * pass.handles as usize > 1 {
        if let Some(why) = temporal::reuse_blocker(scene, &pass.settings, &pass.options) {
            tracing::info!("rendering frame by frame: {why}");
        } else {
            return multi_frame(scene, frames, pass, aovs, progress, on_frame);
        }
    }
    // The scene at the last frame's next time code, kept when it is the next frame rendered.
    let mut kept = None;
    for (position, f) in frames.iter().enumerate() {
        progress.frame_started(scene.desc.time.frames[f.index]);
        let frame = match kept.take() {
            Some((j, frame)) if j == f.index => frame,
            _ => scene.frame(f.index, &pass.options),
        };
        let later = f.next.map(|j| (j, scene.frame(j, &pass.options)));
        let image = render_frame_with_aovs(
            &frame,
            later.as_ref().map(|(_, n)| n),
            &pass.settings,
            aovs,
            &|done, total| progress.tiles(done, total),
        );
        let (world_to_camera, world_to_ndc) = frame.camera.header_matrices(0.0);
        kept = later;
        on_frame(
            position,
            image,
            CameraHeader {
                world_to_camera,
                world_to_ndc,
                reuse: None,
            },
        )?;
    }
    Ok(())
}

/// The slots of a multi-frame pass: the frames to write in time order, with up to `handles`
/// frames of the shot each side (the shot's frames before the first and after the last).
/// Returns the shot frame indices by slot and the slots written.
fn slots(
    scene: &Scene,
    frames: &[FrameToRender],
    handles: usize,
) -> (Vec<usize>, std::ops::Range<usize>) {
    let times = &scene.desc.time.frames;
    let mut written: Vec<usize> = frames.iter().map(|f| f.index).collect();
    written.sort_by(|a, b| times[*a].total_cmp(&times[*b]));
    let (Some(&first), Some(&last)) = (written.first(), written.last()) else {
        return (Vec::new(), 0..0);
    };
    let mut others: Vec<usize> = (0..times.len()).filter(|i| !written.contains(i)).collect();
    others.sort_by(|a, b| times[*a].total_cmp(&times[*b]));
    let before: Vec<usize> = others
        .iter()
        .copied()
        .filter(|&i| times[i] < times[first])
        .collect();
    let after = others.iter().copied().filter(|&i| times[i] > times[last]);
    let mut out: Vec<usize> = before[before.len().saturating_sub(handles)..].to_vec();
    let start = out.len();
    out.extend(&written);
    let end = out.len();
    out.extend(after.take(handles));
    (out, start..end)
}

/// The window a pass over the shot frames `slot_frames` (handles included) reuses across.
pub fn window_of(scene: &Scene, slot_frames: &[usize], pass: &PassSettings, aovs: &[Aov]) -> u32 {
    match pass.window {
        Some(k) => k,
        // Handles exist to feed reuse: a run given handles reuses exactly across them. Every
        // chunk of a shot rendered with the same handles then picks the same window (the
        // motion-based default depends on the frames a run holds), so chunks agree bit for
        // bit with each other and with the whole range rendered with those handles.
        None if pass.handles > 0 => {
            if temporal::a_light_changes(scene) {
                0
            } else {
                pass.handles.min(temporal::MAX_WINDOW)
            }
        }
        None => temporal::default_window(scene, slot_frames, &pass.options, aovs),
    }
    .min(slot_frames.len().saturating_sub(1) as u32)
}

/// The multi-frame pass over `frames` (and the handles around them).
fn multi_frame(
    scene: &Scene,
    frames: &[FrameToRender],
    pass: &PassSettings,
    aovs: &[Aov],
    progress: &Tracker<'_>,
    on_frame: &mut dyn FnMut(usize, FrameImage, CameraHeader) -> Result<(), ReelError>,
) -> Result<(), ReelError> {
    let (slot_frames, write) = slots(scene, frames, pass.handles as usize);
    let window = window_of(scene, &slot_frames, pass, aovs);
    if pass.handles > 0 && pass.handles < window {
        tracing::warn!(
            "--handles {} is less than the window ±{window}: the frames within {window} of the \
             range's ends get fewer sources than in the whole shot, so chunk borders can show \
             (give --handles {window})",
            pass.handles
        );
    }
    let next: Vec<Option<usize>> = slot_frames
        .iter()
        .map(|i| frames.iter().find(|f| f.index == *i).and_then(|f| f.next))
        .collect();
    let range = temporal::Range {
        frames: &slot_frames,
        write,
        next: &next,
    };
    let times = &scene.desc.time.frames;
    progress.frame_started(times[slot_frames[range.write.start]]);
    let per_source = renderer::integrator::tile_count(pass.options.resolution);
    let reuse = Reuse {
        window,
        ..Reuse::default()
    };
    tracing::info!(
        "multi-frame pass: {} frames ({} written), window ±{window}",
        slot_frames.len(),
        range.write.len()
    );
    temporal::render_range(
        scene,
        &range,
        &pass.options,
        &pass.settings,
        aovs,
        reuse,
        &|done, _| progress.tiles((done - 1) % per_source + 1, per_source),
        &mut |slot, image, stats| {
            let index = slot_frames[slot];
            let position = frames
                .iter()
                .position(|f| f.index == index)
                .unwrap_or_default();
            let camera = Camera::new(&scene.desc, index, pass.options.resolution);
            let (world_to_camera, world_to_ndc) = camera.header_matrices(0.0);
            tracing::info!(
                "frame {}: window ±{}, {:.0} % of reuses survived, {:.1} effective samples per \
                 pixel ({} own)",
                times[index],
                stats.window,
                100.0 * stats.survived(),
                stats.effective_spp(),
                stats.spp
            );
            on_frame(
                position,
                image,
                CameraHeader {
                    world_to_camera,
                    world_to_ndc,
                    reuse: Some(stats),
                },
            )
        },
    )
}
