//! Reproducibility: a render depends on its settings, never on threads.

use renderer::integrator::{IntegratorKind, RenderSettings};
use renderer::scenes;

use crate::util::*;

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn thread_count_does_not_change_a_single_bit() {
    let mut d = scenes::cornell_box(false);
    d.render.resolution = [40, 24];
    for k in [IntegratorKind::Bdpt, IntegratorKind::Pt] {
        let s = settings(k, 8, 3);
        let one = in_pool(1, || render(&d, &s));
        let three = in_pool(3, || render(&d, &s));
        let again = in_pool(3, || render(&d, &s));
        let bits = |v: &[renderer::geometry::Rgb]| -> Vec<[u32; 3]> {
            v.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
        };
        assert_eq!(bits(&one), bits(&three), "{k:?}: 1 vs 3 threads");
        assert_eq!(bits(&three), bits(&again), "{k:?}: run to run");
        let other_seed = render(&d, &settings(k, 8, 4));
        assert_ne!(bits(&one), bits(&other_seed), "{k:?}: the seed must matter");
    }
}

#[test]
fn seed_per_frame_decides_whether_noise_moves() {
    let mut d = scenes::cornell_box(true);
    d.render.resolution = [16, 16];
    d.time = renderer::scene::TimeDesc::from_frames(vec![1.0, 2.0], 24.0);
    let scene = renderer::world::Scene::new(d.clone());
    let opts = renderer::world::FrameOptions {
        resolution: [16, 16],
    };
    let frame_image = |i: usize, per_frame: bool| {
        let s = RenderSettings {
            seed_per_frame: per_frame,
            ..settings(IntegratorKind::Pt, 4, 1)
        };
        renderer::integrator::render_frame(&scene.frame(i, &opts), &s, &|_, _| {})
            .film
            .beauty()
    };
    assert_eq!(
        frame_image(0, false),
        frame_image(1, false),
        "a still scene with fixed noise"
    );
    assert_ne!(
        frame_image(0, true),
        frame_image(1, true),
        "noise changes per frame"
    );
}

#[test]
fn late_frames_keep_sub_frame_precision() {
    // Ray times are offsets from the frame: the same motion inside the shutter renders the
    // same at frame 86401 (an hour at 24 fps) as at frame 1, where an absolute f32 time code
    // would quantise the shutter to 1/128 of a frame.
    let early = renderer::scenes::transport::moving_emitter_box();
    let mut late = early.clone();
    late.time.frames = vec![86401.0];
    late.time.samples = vec![86400.5, 86401.0, 86401.5];
    let settings = RenderSettings {
        spp: 8,
        seed_per_frame: false,
        ..RenderSettings::default()
    };
    for integrator in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let s = RenderSettings {
            integrator,
            ..settings.clone()
        };
        let (a, b) = (render(&early, &s), render(&late, &s));
        assert!(
            a == b,
            "{integrator:?}: frame 86401 renders differently from frame 1"
        );
    }
}

#[test]
fn light_units_do_not_change_the_noise() {
    // Russian roulette on light subpaths looks at throughput relative to the light's emission:
    // a light 10⁴ times dimmer gives the same image 10⁴ times darker, sample for sample.
    let d = scenes::cornell_box(true);
    let mut dim = d.clone();
    if let renderer::scene::Animated::Static(e) = &mut dim.lights[0].emission {
        e.intensity *= 1e-4;
    }
    let s = settings(IntegratorKind::Bdpt, 4, 3);
    let (a, b) = (render(&d, &s), render(&dim, &s));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| ((*x * 1e-4 - *y).abs() / (x.max_element() * 1e-4).max(1e-9)).max_element())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-3, "pixels differ by up to {worst} (relative)");
}

#[test]
fn camera_exposure_scales_every_strategy_alike() {
    // The exposure scales what the camera sees, splats of light tracing included, and changes
    // no random decision: the image is exactly scaled.
    let d = scenes::cornell_box(true);
    let mut bright = d.clone();
    if let Some(c) = bright.camera.as_mut() {
        c.exposure = renderer::scene::Animated::Static(2.0);
    }
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let s = settings(k, 4, 5);
        let (a, b) = (render(&d, &s), render(&bright, &s));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (*x * 2.0 - *y).abs().max_element() / x.max_element().max(1e-6))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 1e-4,
            "{k:?}: pixels off by up to {worst} (relative)"
        );
    }
}
