//! The films' memory estimate that bounds the multi-frame pass's default window
//! (`FrameImage::bytes_estimate`) against what a rendered frame's buffers hold, counted by the
//! allocator as the frame is dropped: never below it (the window's films must fit its budget),
//! and not far above it (a pessimistic estimate would narrow the window for nothing). A global
//! allocator counts, so this test is its own binary.

use renderer::aov::Aov;
use renderer::integrator::{FrameImage, IntegratorKind, RenderSettings, render_frame_with_aovs};
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<std::alloc::System> = &INSTRUMENTED_SYSTEM;

#[test]
fn the_film_memory_estimate_bounds_a_rendered_frame() {
    // A closed box: every pixel sees an id, so every id list holds one.
    let mut d = scenes::cornell_box(true);
    let [w, h] = [48, 32];
    d.render.resolution = [w, h];
    let scene = Scene::new(d);
    let frame = scene.frame(0, &FrameOptions { resolution: [w, h] });
    let settings = RenderSettings {
        spp: 2,
        integrator: IntegratorKind::Bdpt,
        ..RenderSettings::default()
    };
    for aovs in [
        &[][..],
        &[Aov::Albedo, Aov::Z, Aov::PrimId][..],
        &Aov::ALL[..],
    ] {
        let image = render_frame_with_aovs(&frame, None, &settings, aovs, &|_, _| {});
        let region = Region::new(GLOBAL);
        drop(image);
        let held = region.change().bytes_deallocated as u64;
        let estimate = FrameImage::bytes_estimate(w, h, aovs);
        assert!(
            held <= estimate && 2 * held >= estimate,
            "{} AOVs: the frame held {held} bytes, the estimate says {estimate}",
            aovs.len()
        );
    }
}
