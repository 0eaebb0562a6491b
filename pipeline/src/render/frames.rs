//! The one place frames are rendered: [`render_frames`].
//!
//! It takes the built scene, the frames to write (indices into the scene's frames), the handle
//! count and the pass settings, and hands each finished frame to `on_frame` in order. Where the
//! images go (paths, skip-existing, atomic writes) is the caller's business. Today it renders
//! frame by frame; the multi-frame pass (`renderer::temporal`) replaces the loop body, and is
//! the only code here that needs to know about `reuse`, `window` and `handles`.

use renderer::aov::Aov;
use renderer::integrator::{FrameImage, RenderSettings, render_frame_with_aovs};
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
    /// Frames per multi-frame window (`None`: the renderer's choice); frame by frame ignores it.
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
            },
        )?;
    }
    Ok(())
}
