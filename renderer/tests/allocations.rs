//! No heap allocation per camera sample: a frame at 8 samples per pixel allocates as often as
//! the same frame at 2 (tile buffers, per-thread tracers and the image are allocated per frame,
//! tile or pixel, never per sample), give or take the few times a tile's list of light-tracing
//! splats doubles. Counted by a global allocator (`stats_alloc`),
//! so this test is its own binary.

use renderer::aov::Aov;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame_with_aovs};
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};

#[global_allocator]
static GLOBAL: &StatsAlloc<std::alloc::System> = &INSTRUMENTED_SYSTEM;

/// Allocations of one render of the Cornell box at `spp` on one thread.
fn allocations(kind: IntegratorKind, aovs: &[Aov], spp: u32) -> u64 {
    let mut d = scenes::cornell_box(true);
    d.render.resolution = [32, 24];
    let scene = Scene::new(d);
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [32, 24],
        },
    );
    let settings = RenderSettings {
        spp,
        integrator: kind,
        ..RenderSettings::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        // Warm up whatever the pool allocates once.
        render_frame_with_aovs(&frame, None, &settings, aovs, &|_, _| {});
        let region = Region::new(GLOBAL);
        render_frame_with_aovs(&frame, None, &settings, aovs, &|_, _| {});
        let stats = region.change();
        (stats.allocations + stats.reallocations) as u64
    })
}

/// The id AOVs (primId, Cryptomatte) keep a short list of the ids each pixel saw: they
/// allocate per id new to a pixel (more samples see more ids at edges), not per sample, and are
/// left out here.
#[test]
fn camera_samples_allocate_nothing() {
    let aovs = [Aov::Albedo, Aov::N, Aov::Z, Aov::Motion, Aov::DiffuseDirect];
    for kind in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        for aovs in [&[][..], &aovs[..]] {
            let (few, many) = (allocations(kind, aovs, 2), allocations(kind, aovs, 8));
            // 32 × 24 pixels × 6 more samples; a growing list doubles a handful of times.
            let more_samples = 32 * 24 * 6;
            assert!(
                many.saturating_sub(few) * 100 < more_samples,
                "{kind:?} with {} AOVs: {few} allocations at 2 spp, {many} at 8",
                aovs.len()
            );
        }
    }
}

/// The control: the counter sees per-sample allocations (a fresh sampler per sample allocates
/// its two seed tables).
#[test]
fn the_counter_sees_an_allocation_per_sample() {
    let region = Region::new(GLOBAL);
    let mut sum = 0.0;
    for i in 0..1000 {
        let mut s = renderer::sampling::Sampler::new(1, 2, i, 3, 4);
        sum += s.next_1d();
    }
    let stats = region.change();
    assert!(sum > 0.0);
    assert!(
        stats.allocations >= 2000,
        "{} allocations for 1000 fresh samplers",
        stats.allocations
    );
}
