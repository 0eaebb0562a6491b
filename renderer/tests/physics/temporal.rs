//! The multi-frame pass: every frame converges to its own frame-by-frame answer.

use renderer::geometry::{Rgb, luminance};
use renderer::integrator::bdpt::record::MIN_REUSE_ROUGHNESS;
use renderer::integrator::{IntegratorKind, RenderSettings};
use renderer::scene::SceneDesc;
use renderer::scenes::temporal as shots;
use renderer::temporal::{FrameStats, Range, Reuse, render_range};
use renderer::world::{FrameOptions, Scene};

use crate::transport::{Agreement, Estimate, agreement, agrees};
use crate::util::*;

/// Every frame of `desc` through the pass with window `k`: (pixels, stats) per frame.
pub fn render_shot(
    desc: &SceneDesc,
    reuse: Reuse,
    settings: &RenderSettings,
    write: std::ops::Range<usize>,
    frames: &[usize],
) -> Vec<(Vec<Rgb>, FrameStats)> {
    let scene = Scene::new(desc.clone());
    let options = FrameOptions {
        resolution: desc.render.resolution,
    };
    let next = vec![None; frames.len()];
    let range = Range {
        frames,
        write,
        next: &next,
    };
    let mut out = Vec::new();
    render_range::<()>(
        &scene,
        &range,
        &options,
        settings,
        &[],
        reuse,
        &|_, _| {},
        &mut |_, img, stats| {
            out.push((img.film.beauty(), stats));
            Ok(())
        },
    )
    .unwrap();
    out
}

fn all(desc: &SceneDesc) -> Vec<usize> {
    (0..desc.time.frames.len()).collect()
}

/// Per frame of `desc`, `runs` independent renders (luminance): through the pass with `reuse`.
fn estimates(desc: &SceneDesc, reuse: Reuse, spp: u32, runs: u32) -> Vec<Estimate> {
    let frames = all(desc);
    let n = frames.len();
    let mut per_frame: Vec<Vec<Vec<f64>>> = vec![Vec::new(); n];
    for r in 0..runs {
        let s = settings(IntegratorKind::Bdpt, spp, 7919 * (r + 1));
        for (i, (img, _)) in render_shot(desc, reuse, &s, 0..n, &frames)
            .into_iter()
            .enumerate()
        {
            per_frame[i].push(img.iter().map(|&p| luminance(p) as f64).collect());
        }
    }
    per_frame
        .into_iter()
        .map(|images| Estimate {
            width: desc.render.resolution[0] as usize,
            images,
        })
        .collect()
}

fn window(k: u32) -> Reuse {
    Reuse {
        window: k,
        ..Reuse::default()
    }
}

/// The pass (8 samples) against frame-by-frame BDPT (24 samples), 8 renders each, on every
/// frame of `desc`: each frame's agreement.
fn converges(desc: &SceneDesc, reuse: Reuse) -> Vec<Agreement> {
    converges_over(desc, reuse, 8)
}

/// [`converges`] over `runs` renders each.
fn converges_over(desc: &SceneDesc, reuse: Reuse, runs: u32) -> Vec<Agreement> {
    let fast = estimates(desc, reuse, 8, runs);
    let reference = estimates(desc, Reuse::default(), 24, runs);
    fast.iter()
        .zip(&reference)
        .map(|(a, b)| agreement(a, b))
        .collect()
}

fn small(mut d: SceneDesc) -> SceneDesc {
    d.render.resolution = [24, 24];
    d
}

fn check(name: &str, results: &[Agreement]) -> bool {
    let mut ok = true;
    for (i, a) in results.iter().enumerate() {
        println!("{name} frame {i}: {a:?}");
        ok &= agrees(a, 0.02);
    }
    ok
}

/// `d` converges in every frame under the pass at ±2 (`name`), and does not under `wrong`
/// (the negative control, `wrong_name`).
fn converges_but_not(name: &str, d: &SceneDesc, (wrong_name, wrong): (&str, Reuse)) {
    assert!(check(name, &converges(d, window(2))));
    assert!(!check(wrong_name, &converges(d, wrong)));
}

#[test]
fn a_camera_move_converges_to_every_frames_own_answer() {
    // Plain Lambert walls: no light tracing in the pass (nothing can focus light). The camera
    // pans over glossy walls, with light tracing and its negative control, below.
    let d = small(shots::dolly_box(5, 0.6));
    assert!(check("dolly", &converges(&d, window(2))));
}

#[test]
fn a_pan_over_glossy_walls_converges_to_every_frames_own_answer() {
    // GGX walls rough enough to reuse: each frame's light tracing (forced on: the pass leaves
    // it out where every lobe is this broad) competes for paths whose first vertex reflects
    // differently toward every camera (its weight there depends on the view through x1's BSDF
    // density), so this checks that part of the weights too.
    let d = small(shots::glossy_pan(5, 0.4));
    assert!(!Scene::new(d.clone()).may_focus_light(MIN_REUSE_ROUGHNESS));
    let traced = Reuse {
        light_tracing_always: true,
        ..window(2)
    };
    assert!(check("glossy", &converges(&d, traced)));
    assert!(check("glossy, no light tracing", &converges(&d, window(2))));
    let source_weights = Reuse {
        source_camera_weights: true,
        ..traced
    };
    assert!(!check(
        "glossy, source camera's weights",
        &converges(&d, source_weights)
    ));
}

#[test]
fn narrow_lobes_are_reused_where_the_camera_holds_still() {
    // Glossy walls too narrow to reuse under a moving camera (roughness 0.1) seen by a camera
    // that holds still for five frames, then pans: frames whose whole window holds still (the
    // first three) reuse them, the others keep them to themselves, and every frame gets its
    // own answer.
    // (Plastic walls and block, and a dim second light that blinks: light sampling changes
    // between frames, so the pass traces no light and cannot weigh narrow lobes by the whole
    // path; it keeps them to frames whose window holds still.)
    let d = with_blinking_light(small(shots::plastic_hold(7, 0.1, 0..5)));
    assert!(!Scene::new(d.clone()).light_sampling_is_stable());
    assert!(check("glossy hold", &converges_over(&d, window(2), 16)));
    // The held frame's window reuses its glossy walls: more effective samples than the same
    // frame of a shot whose camera moves from the start.
    let s = settings(IntegratorKind::Bdpt, 4, 3);
    let effective = |held| {
        let d = with_blinking_light(small(shots::plastic_hold(5, 0.1, held)));
        render_shot(&d, window(2), &s, 0..5, &all(&d))[0]
            .1
            .effective_spp()
    };
    let (held, moving) = (effective(0..3), effective(0..0));
    assert!(held > 1.3 * moving, "held {held}, moving {moving}");
    // Negative control: the narrow lobes handed to every frame, while the frames whose window
    // does not hold still keep counting them as their own alone.
    let wrong = Reuse {
        narrow_everywhere: true,
        ..window(2)
    };
    assert!(!check(
        "glossy hold, narrow lobes everywhere",
        &converges(&d, wrong)
    ));
}

/// `d` with a second light, a copy of its first at a twentieth of its power, shown in every
/// other frame: which light a sample picks, and with what probability, changes between frames.
fn with_blinking_light(mut d: SceneDesc) -> SceneDesc {
    use renderer::scene::Animated;
    let mut blink = d.lights[0].clone();
    blink.path = "/Lights/Blink".into();
    let e = *blink.emission.at(0);
    blink.emission = Animated::Static(renderer::scene::LightEmission {
        intensity: 0.05 * e.intensity,
        ..e
    });
    blink.visible = Animated::Sampled((0..d.time.frames.len()).map(|i| i % 2 == 0).collect());
    d.lights.push(blink);
    d
}

#[test]
fn narrow_lobes_are_reused_by_every_frame_weighed_by_the_whole_path() {
    // Glossy plastics at roughness 0.1 under a panning camera, nothing that focuses light (no
    // light tracing in the pass): every frame of the window reuses their first vertices, each
    // path weighed over the frames by each frame's density of the whole path (x1's BSDF
    // density toward the next vertex seen from that frame included), and every frame gets its
    // own answer: the plastic wall and block, a room all of glossy plastic, and a camera that
    // holds still, then pans (the last two over 16 renders: with 8, a block of highlights read
    // 5.1 to 5.3 standard errors off in the estimates' heavy tail, reuse or not; 2.2 to 2.9
    // with 40).
    let d = small(shots::plastic_pan(5, 0.1));
    assert!(!Scene::new(d.clone()).may_focus_light(MIN_REUSE_ROUGHNESS));
    assert!(check("plastic", &converges(&d, window(2))));
    let room = small(shots::plastic_room(5, 0.1));
    assert!(check("plastic room", &converges_over(&room, window(2), 16)));
    let held = small(shots::plastic_hold(7, 0.1, 0..5));
    assert!(check("plastic hold", &converges_over(&held, window(2), 16)));
    // It pays: the room's middle frame at equal samples (no top-up samples in either) has a
    // lower pixel variance than a pass that keeps those first vertices to their frame, and far
    // lower than the same reuse weighed by the densities of x1 alone (another camera's samples
    // of a highlight weigh as much as the frame's own there: fireflies).
    let variance = |reuse: Reuse| pixel_variance(&room, reuse, 4, 8, 2);
    let flat = Reuse {
        topup: Some(1),
        ..window(2)
    };
    let reused = variance(flat);
    let kept = variance(Reuse {
        weights_by_x1: true,
        ..flat
    });
    let by_x1 = variance(Reuse {
        narrow_by_x1: true,
        ..flat
    });
    println!("room variance: reused {reused}, kept to their frame {kept}, weighed by x1 {by_x1}");
    assert!(reused < 0.8 * kept, "reused {reused}, kept {kept}");
    assert!(
        reused < 0.5 * by_x1,
        "reused {reused}, weighed by x1 {by_x1}"
    );
    // Negative control: the whole path's densities in a neighbour's weights, x1's alone in a
    // frame's own.
    let one_sided = Reuse {
        path_weights_one_sided: true,
        ..window(2)
    };
    assert!(!check(
        "plastic room, one-sided weights",
        &converges(&room, one_sided)
    ));
}

#[test]
fn a_glossy_ball_moving_under_a_dome_converges_with_light_tracing() {
    // Moving geometry and a light at infinity: the pass bounds the dome's sphere by the static
    // world so light sampling is the same in every frame, and traces light onto the lens (the
    // ball is glossy; forced on, its lobe being broad). Every frame still gets its own answer...
    let d = small(shots::glossy_ball_under_dome(5, 0.5));
    let scene = Scene::new(d.clone());
    assert!(scene.light_sampling_is_stable());
    let traced = Reuse {
        light_tracing_always: true,
        ..window(2)
    };
    assert!(check("dome", &converges(&d, traced)));
    // ...and a pass that trusts every path (the ball's included) fails the same test.
    let trusting = Reuse {
        trust_every_path: true,
        ..traced
    };
    assert!(!check("dome, trusting", &converges(&d, trusting)));
}

#[test]
fn moving_geometry_and_lights_are_never_reused_stale() {
    // A ball crossing the box (its shadow and the walls it uncovers change) and a light sliding
    // along the ceiling: the pass must still give each frame its own answer...
    let ball = small(shots::ball_box(5, 0.5));
    let light = small(shots::moving_light_box(5, 0.4));
    // A deforming mesh too: its points change per frame, its transform does not.
    let blob = small(shots::deforming_box(5, 0.6));
    assert!(check("ball", &converges(&ball, window(2))));
    assert!(check("light", &converges(&light, window(2))));
    assert!(check("blob", &converges(&blob, window(2))));
    // ...and the same test must catch a pass that trusts every path (negative control).
    let trusting = Reuse {
        window: 2,
        trust_every_path: true,
        ..Reuse::default()
    };
    assert!(!check("ball, trusting", &converges(&ball, trusting)));

    assert!(!check("light, trusting", &converges(&light, trusting)));
    assert!(!check("blob, trusting", &converges(&blob, trusting)));
}

/// Frame `frame`'s pixel variance over `runs` renders of `desc` through the pass at `spp`
/// (mean over the pixels that do not show a light's shape: those brighter than 4× the median,
/// whose bright edges, served by their own frame, would swamp every other pixel's variance).
fn pixel_variance(desc: &SceneDesc, reuse: Reuse, spp: u32, runs: u32, frame: usize) -> f64 {
    let e = &estimates(desc, reuse, spp, runs)[frame];
    variance_over(e, &not_lights(&pixel_means(e)))
}

/// The pixels whose mean (of `means`) is at most 4× the median: those that do not show a
/// light's shape.
fn not_lights(means: &[f64]) -> Vec<usize> {
    let mut sorted = means.to_vec();
    sorted.sort_by(f64::total_cmp);
    let bright = 4.0 * sorted[sorted.len() / 2];
    (0..means.len()).filter(|&i| means[i] <= bright).collect()
}

/// Per pixel: the mean of `e`'s renders.
fn pixel_means(e: &Estimate) -> Vec<f64> {
    let k = e.images.len() as f64;
    (0..e.images[0].len())
        .map(|i| e.images.iter().map(|im| im[i]).sum::<f64>() / k)
        .collect()
}

/// The variance of `e`'s renders at each of `pixels`, mean over them.
fn variance_over(e: &Estimate, pixels: &[usize]) -> f64 {
    let k = e.images.len() as f64;
    let means = pixel_means(e);
    pixels
        .iter()
        .map(|&i| {
            e.images
                .iter()
                .map(|im| (im[i] - means[i]).powi(2))
                .sum::<f64>()
                / (k - 1.0)
        })
        .sum::<f64>()
        / pixels.len() as f64
}

/// What each pixel of the pass receives, divided by what it weighs together
/// (`Film::received_scale`): on the camera dolly (every pixel's footprint reused) the middle
/// frame's pixel variance at equal samples is lower than the pass's that adds reused estimates
/// as they are (`Reuse::unnormalised`, the baseline: unbiased, but how many samples of each
/// other frame a pixel receives is random). That every frame still converges to its own answer
/// the other tests of the pass check (they run with it); the negative control here, weights
/// that take the source camera's density of the point instead of the target's, fails to.
#[test]
fn pixels_divided_by_what_their_samples_weigh_have_less_noise() {
    let dolly = small(shots::dolly_box(5, 0.6));
    let unnormalised = Reuse {
        unnormalised: true,
        ..window(2)
    };
    let wrong = Reuse {
        received_source_density: true,
        ..window(2)
    };
    pays_and_wrong_fails("dolly, divided", &dolly, unnormalised, 0.8, wrong);
}

/// The pass with window ±2 on `d`: its middle frame's pixel variance at equal samples (4 spp,
/// mean over pixels, 8 renders) is below `ratio` times `baseline`'s, and the negative control
/// `wrong` fails to converge.
fn pays_and_wrong_fails(name: &str, d: &SceneDesc, baseline: Reuse, ratio: f64, wrong: Reuse) {
    let variance = |reuse: Reuse| pixel_variance(d, reuse, 4, 8, 2);
    pays_by_and_wrong_fails(name, d, variance, (baseline, ratio), wrong);
}

/// [`pays_and_wrong_fails`] with `variance` measuring each pass (window ±2, then `baseline`).
fn pays_by_and_wrong_fails(
    name: &str,
    d: &SceneDesc,
    variance: impl Fn(Reuse) -> f64,
    (baseline, ratio): (Reuse, f64),
    wrong: Reuse,
) {
    let (pass, base) = (variance(window(2)), variance(baseline));
    println!("{name} variance: the pass {pass}, the baseline {base}");
    assert!(
        pass < ratio * base,
        "{name}: the pass {pass}, the baseline {base}"
    );
    assert!(!check(
        &format!("{name}, wrong variant"),
        &converges(d, wrong)
    ));
}

/// A shot whose wall is lit only by paths through one moving object, shifted (window ±2):
/// every frame converges to its own answer; the middle frame's pixel variance at equal
/// samples (mean over pixels, 8 renders) is less than half a pass's that keeps those paths to
/// their frame; and the negative control, shifted paths that keep the source's throughput and
/// weight, fails.
fn shifts_pay_and_converge(name: &str, d: &SceneDesc) {
    assert!(check(name, &converges(d, window(2))));
    let kept = Reuse {
        no_shift: true,
        ..window(2)
    };
    let unweighted = Reuse {
        shift_unweighted: true,
        ..window(2)
    };
    pays_and_wrong_fails(name, d, kept, 0.5, unweighted);
}

#[test]
fn light_bounced_off_a_moving_card_converges_when_shifted() {
    // A wall lit only by a card sliding above the camera's view: every path to the light
    // bounces off the card, so the pass reuses the wall's light only by shifting those paths
    // into the other frames (the card's vertex carried with it).
    shifts_pay_and_converge("card", &small(shots::bounce_card(5, 0.6)));
}

/// The pixels of `d`'s middle frame (of five) that show a ball of `radius` whose centre is
/// there at `centre`, with what lies within half a pixel of its outline.
fn ball_pixels(d: &SceneDesc, centre: [f32; 3], radius: f32) -> Vec<usize> {
    use glam::{Vec2, Vec3};
    use renderer::camera::{Camera, Depth};
    let [w, h] = d.render.resolution;
    let cam = Camera::new(d, 2, d.render.resolution);
    let raster = |p: Vec3| {
        cam.view(p, Vec2::splat(0.5), 0.0, Depth::Scene)
            .expect("on the film")
            .raster
    };
    let centre = Vec3::from(centre);
    let (centre, radius) = (
        raster(centre),
        (raster(centre + Vec3::new(radius, 0.0, 0.0)) - raster(centre)).length() + 0.5,
    );
    let ball: Vec<usize> = (0..(w * h) as usize)
        .filter(|&i| {
            let p = Vec2::new((i % w as usize) as f32 + 0.5, (i / w as usize) as f32 + 0.5);
            (p - centre).length() < radius
        })
        .collect();
    assert!(ball.len() > 8, "{} pixels", ball.len());
    ball
}

/// A shot with a moving ball (`ball`: its centre in the middle frame, and radius) whose paths
/// the pass shifts (window ±2): every frame converges to its own answer; at equal own samples
/// (no top-up) the ball's pixels in the middle frame have less than half the variance of a
/// pass that keeps paths through the ball to their frame; and the negative control, shifted
/// paths that keep the source's throughput and weight, fails.
fn ball_shifts_pay_and_converge(name: &str, d: &SceneDesc, (centre, radius): ([f32; 3], f32)) {
    let ball = ball_pixels(d, centre, radius);
    let variance = |reuse: Reuse| middle_frame_variance(d, reuse, &ball, 8);
    let kept = Reuse {
        no_shift: true,
        ..window(2)
    };
    let unweighted = Reuse {
        shift_unweighted: true,
        ..window(2)
    };
    assert!(check(name, &converges(d, window(2))));
    pays_by_and_wrong_fails(name, d, variance, (kept, 0.5), unweighted);
}

#[test]
fn sunlight_on_a_moving_ball_is_shifted_under_a_sun_of_zero_angle() {
    // A ball flying over the ground under a distant light of angle 0 (a delta direction, the
    // default of Maya's and Arnold's distant lights) and a steady dome. Until 2026-12-25 the
    // shift left out every path whose next-event estimate from the moving vertex sampled
    // such a light (its emission there was read as the sky's radiance along its direction,
    // none): the ball's own sunlight and the light it bounces onto the ground served their
    // own frame alone.
    // At equal samples (no top-up, which gives the ball's pixels 4× the samples where their
    // paths serve their frame alone) its pixels have 0.25 of the variance of the pass that
    // keeps those paths to their frame (0.80 before).
    let d = small(shots::sunlit_ball(5, 0.6, 0.0));
    ball_shifts_pay_and_converge("sunlit ball", &d, ([0.5, 0.3, 0.45], 0.15));
}

#[test]
fn light_subpaths_from_the_sun_through_a_moving_card_are_shifted() {
    // A wall edge-on to a sun shining straight up, lit only by the sunlight a card sliding
    // above the camera's view bounces onto it. A light subpath from the sun reaches the wall
    // only through the card. Until 2026-12-25 such a subpath (from a light at infinity, its
    // first vertex on a moving object) served its own frame: the origin on the sun's disk has
    // to follow the moved vertex along the direction it is lit from. At equal samples the
    // wall's variance is 0.17 of the pass that keeps paths through the card to their frame
    // (0.67 before), under a sun of angle 0 (a delta direction) and of 4 degrees (radiance
    // read along the kept direction, as a dome's is).
    for angle in [0.0, 4.0] {
        shifts_pay_and_converge(
            &format!("sunlit card, sun of {angle} degrees"),
            &small(shots::sunlit_card(5, 0.6, angle)),
        );
    }
}

#[test]
fn moving_geometry_beyond_the_static_worlds_sphere_is_lit_from_infinity_in_full() {
    // The pass's lights at infinity start their light subpaths on a disk of the sphere around
    // what never changes (the wall), so a moving object reaching beyond it (the sun's card,
    // stretched to 4 m deep) can be lit there by the other strategies alone. Their MIS weights
    // counted the light subpaths as able to reach it: the wall it lights came out 21 % dark
    // (z 30–55) until 2026-12-25; now those strategies take nothing there. Negative control:
    // shifted paths that keep the source's throughput and weight fail.
    let mut d = small(shots::sunlit_card(5, 0.6, 0.0));
    let card = d
        .meshes
        .iter()
        .position(|m| m.path == "/Card")
        .expect("the card");
    let renderer::scene::Animated::Static(points) = &mut d.meshes[card].points else {
        panic!("the card's points are static");
    };
    for p in points.iter_mut().filter(|p| p[2] > 1.0) {
        p[2] = 4.0;
    }
    let unweighted = Reuse {
        shift_unweighted: true,
        ..window(2)
    };
    converges_but_not(
        "card beyond the sphere",
        &d,
        ("card beyond the sphere, wrong variant", unweighted),
    );
}

#[test]
fn paths_through_a_moving_ball_to_a_dimming_sky_are_shifted_and_scaled() {
    // The sunlit ball with its dome dimming and brightening from frame to frame (clouds
    // passing): the lights at infinity scale as one class, the steady sun by 1. Until
    // 2026-12-25 a path through the moving ball to either (a next-event estimate of it, a light
    // subpath from it) had two vertices that change and served its own frame, while the
    // ball's pixels, carried with it, took no top-up. Now such a path is shifted and scaled by
    // its light's radiance in the target frame. The ball's pixels have 0.34 of the variance
    // of the pass that keeps paths through the ball to their frame (1.06 before); the
    // negative control, shifted paths left unscaled, fails too.
    let d = small(shots::dimming_sunlit_ball(5, 0.6));
    let ball = ball_pixels(&d, [0.5, 0.3, 0.45], 0.15);
    let variance = |reuse: Reuse| middle_frame_variance(&d, reuse, &ball, 8);
    let kept = Reuse {
        no_shift: true,
        ..window(2)
    };
    let unscaled = Reuse {
        light_scaling_ignored: true,
        ..window(2)
    };
    let name = "ball under a dimming sky";
    assert!(check(name, &converges(&d, window(2))));
    pays_by_and_wrong_fails(name, &d, variance, (kept, 0.5), unscaled);
}

#[test]
fn a_steady_sun_of_a_colour_with_a_black_channel_beside_a_dimming_sky_converges() {
    // The lights at infinity scale as one class: the steady sun by 1. Its radiance in another
    // frame over the source's was 0 / 0 in a channel it does not emit, so every path to it
    // was lost (rel 0.27–0.42, worst block 270–360 before the fix).
    let mut yellow = small(shots::dimming_sunlit_ball(5, 0.6));
    for l in yellow.lights.iter_mut().filter(|l| l.path == "/Lights/Sun") {
        let e = *l.emission.at(0);
        l.emission = renderer::scene::Animated::Static(renderer::scene::LightEmission {
            color: [1.0, 0.8, 0.0],
            ..e
        });
    }
    assert!(check(
        "ball under a dimming sky and a yellow sun",
        &converges(&yellow, window(2))
    ));
}

#[test]
fn the_baseline_without_light_scaling_keeps_paths_to_scaled_lights_to_their_frame() {
    // `Reuse::no_light_scaling`, the baseline the scaling is measured against, must be
    // unbiased too. Until a review found it, it reused the background of a dimming sky and
    // paths shifted through a moving object to a scaled light with the source's emission
    // (worst block 17–19 on the ball under the dimming sky, and on the card under a dimming
    // sun).
    let no_scaling = Reuse {
        no_light_scaling: true,
        ..window(2)
    };
    let ball = small(shots::dimming_sunlit_ball(5, 0.6));
    assert!(check(
        "ball under a dimming sky, no scaling",
        &converges(&ball, no_scaling)
    ));
    let mut card = small(shots::sunlit_card(5, 0.6, 0.0));
    let e = *card.lights[0].emission.at(0);
    card.lights[0].emission = renderer::scene::Animated::Sampled(
        (0..5)
            .map(|i| renderer::scene::LightEmission {
                intensity: e.intensity * [1.0, 0.4, 0.8, 0.3, 0.6][i],
                ..e
            })
            .collect(),
    );
    // (Its wall is lit by a card's bounce alone, noisy at the test's samples: the means within
    // 5 %, z < 4. Unfixed: 23–71 %, z 27–63.)
    for (i, a) in converges(&card, no_scaling).iter().enumerate() {
        println!("card under a dimming sun, no scaling, frame {i}: {a:?}");
        assert!(agrees(a, 0.05), "frame {i}: {a:?}");
    }
}

#[test]
fn paths_through_a_moving_ball_to_a_flickering_light_are_shifted_and_scaled() {
    // The box with its ceiling light flickering, a large ball sliding across it: every path
    // through the ball ends on a light whose emission alone changes. Until 2026-12-25 such a
    // path had two vertices that change (the ball's and the light's emission) and served its
    // own frame; now it is shifted and scaled by the light's radiance in the target frame.
    // The ball's pixels have 0.38 of the variance of the pass that keeps paths through the
    // ball to their frame, as under a steady light (1.09 before); the negative control,
    // shifted paths left unscaled, fails too.
    let d = small(shots::flicker_ball_box(5, 0.3));
    ball_shifts_pay_and_converge("flickering ball", &d, ([0.5, 0.35, 0.5], 0.3));
    let unscaled = Reuse {
        light_scaling_ignored: true,
        ..window(2)
    };
    assert!(!check(
        "flickering ball, unscaled",
        &converges(&d, unscaled)
    ));
}

#[test]
fn light_bounced_off_a_deforming_card_converges_when_shifted() {
    // The card shot with a card whose points slide and bend (its transform still): paths
    // through it are shifted by carrying the card's vertex with its triangle and barycentric
    // coordinates.
    shifts_pay_and_converge(
        "flapping card",
        &small(shots::flapping_card(5, 0.6, 0.15, 6)),
    );
}

/// The variance of `pixels` in the middle frame of a five-frame `desc` over `runs` renders of
/// the pass at 4 samples with one top-up (every pixel the same own samples, whatever
/// `reuse` counts as reused).
fn middle_frame_variance(desc: &SceneDesc, reuse: Reuse, pixels: &[usize], runs: u32) -> f64 {
    let one = Reuse {
        topup: Some(1),
        ..reuse
    };
    variance_over(&estimates(desc, one, 4, runs)[2], pixels)
}

#[test]
fn first_vertices_on_a_moving_object_are_carried_with_it() {
    // A large ball sliding and turning in the middle of the box: the samples that land on it
    // are reused by the other frames with x1 carried with the ball (its BSDF turned with it),
    // every strategy through it shifted. Every frame converges to its own answer, and so it
    // does with the ball growing by a third as it slides (the carry's area Jacobian, 1 for a
    // rigid move, in every density and in what each estimate weighs as a sample of its pixel:
    // left out of the latter, the ratio the film divides by is off by the growth, worst block
    // 8.4, z 3.2 in the first frame). At equal own samples (one top-up), the ball's pixels in
    // the middle frame have less than half the variance of a pass that keeps those samples to
    // their frame (measured 0.37 … 0.42 of it, turning 0 … 1.6 rad over the shot; a still ball
    // reused as static geometry 0.33). The negative control, shifted paths that keep the
    // source's throughput and weight, fails.
    let d = small(shots::big_ball_box(5, 0.3));
    assert!(check("big ball", &converges(&d, window(2))));
    let mut growing = d.clone();
    let ball = growing
        .objects
        .iter_mut()
        .find(|o| o.path == "/BigBall")
        .expect("the ball");
    if let renderer::scene::Animated::Sampled(keys) = &mut ball.transform {
        for (i, m) in keys.iter_mut().enumerate() {
            *m *= glam::DAffine3::from_scale(glam::DVec3::splat(1.0 + 0.3 * i as f64 / 4.0));
        }
    }
    assert!(check("growing ball", &converges(&growing, window(2))));
    let kept = Reuse {
        first_kept: true,
        ..window(2)
    };
    // The ball's pixels (it covers the middle of the frame in every frame).
    let ball: Vec<usize> = (9..15)
        .flat_map(|y| (9..15).map(move |x| y * 24 + x))
        .collect();
    let variance = |reuse: Reuse| middle_frame_variance(&d, reuse, &ball, 8);
    let (pass, base) = (variance(window(2)), variance(kept));
    println!("big ball variance: carried {pass}, kept to its frame {base}");
    assert!(pass < 0.5 * base, "carried {pass}, kept {base}");
    let unweighted = Reuse {
        shift_unweighted: true,
        ..window(2)
    };
    assert!(!check("big ball, unweighted", &converges(&d, unweighted)));
}

#[test]
fn light_a_moving_object_blocks_in_one_frame_goes_to_the_frames_it_does_not() {
    // The ball crossing the box, its shadow sliding over the floor: light to the floor that
    // the ball blocks in the sample's frame is recorded as if clear
    // (`Connection::source_blocked`) and goes to the frames whose ball is elsewhere, so each
    // frame counts a neighbour as producing such a path wherever the neighbour's subpaths are
    // clear. Every frame converges (`moving_geometry_and_lights_are_never_reused_stale`); at
    // equal samples the floor the shadow crosses, in the middle frame, has less than 0.85 of
    // the variance of the pass that drops those paths (measured 0.73 over 16 renders; locally
    // 0.3 … 0.6 in the shadow, the rest of the frame unchanged). The negative control, such
    // paths offered while the weights still count a frame they are blocked in as not
    // producing them, fails (worst block 9 … 13).
    let d = small(shots::ball_box(5, 0.5));
    let floor: Vec<usize> = (18..21)
        .flat_map(|y| (4..22).map(move |x| y * 24 + x))
        .collect();
    let variance = |reuse: Reuse| middle_frame_variance(&d, reuse, &floor, 16);
    let dropped = Reuse {
        blocked_dropped: true,
        ..window(2)
    };
    let wrong = Reuse {
        blocked_weighed_as_dropped: true,
        ..window(2)
    };
    pays_by_and_wrong_fails(
        "ball's floor, blocked offered",
        &d,
        variance,
        (dropped, 0.85),
        wrong,
    );
}

#[test]
fn light_from_a_moving_light_converges_when_shifted() {
    // The box lit by a rect light sliding along its ceiling: every path that a light point
    // ends is shifted, the point carried with the light (its place on the rectangle kept).
    let d = small(shots::moving_light_box(5, 0.4));
    assert!(renderer::world::Scene::new(d.clone()).light_sampling_is_stable());
    shifts_pay_and_converge("moving rect light", &d);
    // The light as a sphere, a disk and a point (each carried by its own shape's
    // coordinates), and turning as it slides, a little below the ceiling (a point light on
    // it would light the ceiling by 1/d² without bound): each frame still gets its own answer.
    use renderer::scene::{Animated, LightShape};
    for (name, shape) in [
        (
            "sphere",
            LightShape::Sphere {
                radius: 0.08,
                treat_as_point: false,
            },
        ),
        ("disk", LightShape::Disk { radius: 0.12 }),
        (
            "point",
            LightShape::Sphere {
                radius: 0.05,
                treat_as_point: true,
            },
        ),
    ] {
        let mut d = d.clone();
        for l in &mut d.lights {
            l.shape = shape.clone();
            if let Animated::Sampled(keys) = &mut l.transform {
                for (i, m) in keys.iter_mut().enumerate() {
                    *m = glam::DAffine3::from_translation(glam::DVec3::new(0.0, -0.15, 0.0))
                        * *m
                        * glam::DAffine3::from_rotation_z(0.1 * i as f64);
                }
            }
        }
        assert!(check(
            &format!("moving {name} light"),
            &converges(&d, window(2))
        ));
    }
    // The rect tilting as it slides (0.4 rad a frame): carried with its emitting side as each
    // frame turns it, every frame gets its own answer. (Re-evaluated with the source frame's
    // side instead, as before 2026-12-24's review, this fails: z 11, worst block 15.)
    let mut tilting = d.clone();
    for l in &mut tilting.lights {
        if let Animated::Sampled(keys) = &mut l.transform {
            for (i, m) in keys.iter_mut().enumerate() {
                *m *= glam::DAffine3::from_rotation_x(0.4 * i as f64);
            }
        }
    }
    assert!(check("tilting rect light", &converges(&tilting, window(2))));
}

#[test]
fn two_parts_of_one_instance_are_never_mistaken_for_each_other() {
    // The card as an instancer's prototype of two parts of one mesh, side by side: both parts
    // carry the instance's prim path, so a shift cannot tell which part a moved vertex lies on
    // in another frame by path and mesh. Carried onto the wrong part, the wall would get one
    // card's light twice and the other's never: the pass must still give every frame its own
    // answer.
    use glam::{DAffine3, DVec3};
    use renderer::scene::{Animated, InstancerDesc, PrototypeDesc, PrototypePart};
    let mut d = small(shots::bounce_card(5, 0.6));
    let card = d
        .objects
        .iter()
        .position(|o| o.path == "/Card")
        .expect("the card");
    let o = d.objects.remove(card);
    let Animated::Sampled(keys) = o.transform else {
        panic!("the card moves")
    };
    let part = |x: f64| PrototypePart {
        mesh: o.mesh,
        transform: Animated::Static(DAffine3::from_translation(DVec3::new(x, 0.0, 0.0))),
        material: o.material,
        visible: Animated::Static(true),
    };
    d.instancers.push(InstancerDesc {
        path: "/Cards".into(),
        prototypes: vec![PrototypeDesc {
            path: "/Cards/Prototype".into(),
            parts: vec![part(-0.25), part(0.25)],
        }],
        proto_indices: vec![0],
        transforms: Animated::Sampled(keys.into_iter().map(|k| vec![k]).collect()),
        visible: Animated::Static(vec![true]),
        instance_paths: vec![],
        instance_materials: vec![],
    });
    assert!(check("two cards", &converges(&d, window(2))));
}

#[test]
fn a_card_shot_whose_light_selection_changes_converges() {
    // The card shot with a second light beside the key whose intensity grows 200× over the
    // shot: light selection by each frame's power would differ from frame to frame, and a
    // path shifted into another frame would carry MIS weights made with the source frame's
    // probabilities. The pass picks such a light by its peak power over the shot, so the
    // selection is the same in every frame: paths through the moving card are shifted, the
    // fill's paths reused scaled by its intensity, and every frame gets its own answer.
    use renderer::scene::Animated;
    let mut d = small(shots::bounce_card(5, 0.6));
    let mut fill = d.lights[0].clone();
    fill.path = "/Lights/Fill".into();
    let glam::DVec3 { x, y, z } = fill.transform.at(0).translation;
    fill.transform = Animated::Static(
        glam::DAffine3::from_translation(glam::DVec3::new(x + 0.35, y, z))
            * glam::DAffine3::from_mat3(fill.transform.at(0).matrix3),
    );
    let base = *fill.emission.at(0);
    fill.emission = Animated::Sampled(
        (0..5)
            .map(|i| renderer::scene::LightEmission {
                intensity: base.intensity * (0.02 + i as f32),
                ..base
            })
            .collect(),
    );
    d.lights.push(fill);
    assert!(renderer::world::Scene::new(d.clone()).light_sampling_is_stable());
    assert!(check("card, changing fill", &converges(&d, window(2))));
}

fn bits(images: &[(Vec<Rgb>, FrameStats)]) -> Vec<Vec<[u32; 3]>> {
    images
        .iter()
        .map(|(px, _)| px.iter().map(|p| p.to_array().map(f32::to_bits)).collect())
        .collect()
}

/// [`bits`] and what each frame's EXR header reports of the pass (offered and survived reuses,
/// effective samples, own samples).
fn bits_and_stats(images: &[(Vec<Rgb>, FrameStats)]) -> Vec<(Vec<[u32; 3]>, [u64; 4])> {
    let stats = images.iter().map(|(_, st)| {
        let c = st.counts;
        [c.offered, c.survived, c.effective.to_bits(), c.own_samples]
    });
    bits(images).into_iter().zip(stats).collect()
}

#[test]
fn chunks_with_handles_are_bit_identical_to_the_whole_range() {
    // What lets a farm split a shot: frames 0..9 in one pass, and in two chunks with K frames
    // of handles each side, give the same bits — for a moving camera, for moving geometry, and
    // for narrow lobes under a camera that moves, then holds still, and one that holds still
    // for three frames only (the second chunk's first handle, frame 2, has a window cut short
    // at the chunk's edge that would hold still, where the whole range's does not).
    for d in [
        shots::dolly_box(9, 0.6),
        shots::ball_box(9, 0.5),
        shots::glossy_hold(9, 0.1, 2..9),
        shots::glossy_hold(9, 0.1, 2..5),
        // Narrow lobes reused by every frame (no light tracing), under a camera that moves,
        // then holds still.
        shots::plastic_hold(9, 0.1, 2..5),
        // A dome over moving geometry, light tracing in the pass (caustics of delta lights)
        // and a deforming mesh.
        shots::glossy_ball_under_dome(9, 0.5),
        shots::caustic_dolly(9, 0.5),
        shots::deforming_box(9, 0.6),
        // A caustic traced onto every lens of the window, a card's shadow crossing it.
        shots::caustic_closeup(9, 0.3, true),
        // Paths from a flickering light reused scaled.
        shots::flicker_box(9, 0.5),
        // Paths through a moving object shifted into the window's frames.
        shots::bounce_card(9, 0.6),
        shots::flapping_card(9, 0.6, 0.15, 4),
        // Paths from a moving light shifted, its shape tested in each frame.
        shots::moving_light_box(9, 0.4),
        // Light traced from a glowing panel off a metal wall, paths through a moving ball
        // shifted beside it.
        shots::glowing_panel_ball(9, 0.5, 0.2, 1.0),
    ] {
        let d = small(d);
        let k = 2;
        let s = settings(IntegratorKind::Bdpt, 2, 3);
        let frames = all(&d);
        let whole = bits_and_stats(&render_shot(&d, window(k), &s, 0..9, &frames));
        // Chunk 1 writes frames 0..4 (handles 4, 5); chunk 2 writes 4..9 (handles 2, 3).
        let first = bits_and_stats(&render_shot(&d, window(k), &s, 0..4, &frames[0..6]));
        let second = bits_and_stats(&render_shot(&d, window(k), &s, 2..7, &frames[2..9]));
        let chunked: Vec<_> = first.into_iter().chain(second).collect();
        assert_eq!(chunked.len(), 9);
        for (i, (a, b)) in whole.iter().zip(&chunked).enumerate() {
            assert!(
                a == b,
                "{}: frame {i} differs between the whole range and its chunk",
                d.source
            );
        }
        // As `reel render --frames A:B --handles K` loads a chunk: a shot that holds only the
        // chunk's frames (nothing is known of the frames past its handles), the written ones
        // first and the handles after them (first − 1, last + 1, first − 2, …), the pass's
        // slots in time order.
        let as_flattened = |written: std::ops::Range<usize>| {
            let mut held: Vec<usize> = written.clone().collect();
            for j in 1..=k as usize {
                held.extend(written.start.checked_sub(j));
                held.extend(Some(written.end - 1 + j).filter(|&i| i < frames.len()));
            }
            let mut chunk = d.clone();
            chunk.time.frames = held.iter().map(|&i| d.time.frames[i]).collect();
            let mut slots: Vec<usize> = (0..held.len()).collect();
            slots.sort_by_key(|&s| held[s]);
            let first = slots
                .iter()
                .position(|&s| held[s] == written.start)
                .unwrap();
            let write = first..first + written.len();
            bits_and_stats(&render_shot(&chunk, window(k), &s, write, &slots))
        };
        let flattened: Vec<_> = as_flattened(0..4)
            .into_iter()
            .chain(as_flattened(4..9))
            .collect();
        for (i, (a, b)) in whole.iter().zip(&flattened).enumerate() {
            assert!(
                a == b,
                "{}: frame {i} differs between the whole range and its chunk as flattened",
                d.source
            );
        }
        // A chunk without handles is a different (still consistent) render: the check above
        // is not vacuous.
        let bare = bits(&render_shot(&d, window(k), &s, 0..5, &frames[4..9]));
        assert!(
            bare[0] != whole[4].0,
            "{}: handles made no difference",
            d.source
        );
    }
}

#[test]
fn the_multi_frame_visibility_structure_answers_like_tracing_every_frame() {
    // The ball shot through the MFVDS and through per-frame tracing: the same decisions, so
    // the same image; and the pass is not the frame-by-frame one (reuse happened).
    let d = small(shots::ball_box(5, 0.5));
    let s = settings(IntegratorKind::Bdpt, 2, 5);
    let frames = all(&d);
    let mfvds = render_shot(&d, window(2), &s, 0..5, &frames);
    // The shot rendered again the way `reuse` says, as bits.
    let again =
        |desc: &SceneDesc, reuse: Reuse| bits(&render_shot(desc, reuse, &s, 0..5, &all(desc)));
    let per_frame = Reuse {
        per_frame_visibility: true,
        ..window(2)
    };
    assert_eq!(bits(&mfvds), again(&d, per_frame));
    // Deforming meshes (a bottom level per frame): the blob rippling under the dolly, the
    // flapping card under a still camera — their placements swept over their triangles,
    // looked up frame by frame, tested near the fans of segments.
    for deforming in [
        small(shots::deforming_box(5, 0.15)),
        small(shots::flapping_card(5, 0.6, 0.15, 6)),
    ] {
        assert_eq!(
            bits(&render_shot(
                &deforming,
                window(2),
                &s,
                0..5,
                &all(&deforming)
            )),
            again(&deforming, per_frame),
            "{}",
            deforming.source
        );
    }
    // With the light sliding along the ceiling too: its shape, which the structure does not
    // hold, tested in each frame beside it, and paths it ends shifted.
    let mut lit = d.clone();
    for l in &mut lit.lights {
        let m = *l.transform.at(0);
        l.transform = renderer::scene::Animated::Sampled(
            (0..5)
                .map(|i| {
                    glam::DAffine3::from_translation(glam::DVec3::new(0.1 * i as f64, 0.0, 0.0)) * m
                })
                .collect(),
        );
    }
    assert_eq!(
        bits(&render_shot(&lit, window(2), &s, 0..5, &all(&lit))),
        again(&lit, per_frame)
    );
    // The cameras' views of x1 eight at a time in lanes (these still pinholes) and one by
    // one: the same bits.
    let scalar_views = Reuse {
        scalar_views: true,
        ..window(2)
    };
    assert_eq!(bits(&mfvds), again(&d, scalar_views));
    // Most reuses survive; those of floor points the ball hides in the target frame (or
    // that leave its picture) do not.
    let survived = mfvds[2].1.survived();
    assert!(survived > 0.5 && survived < 0.999, "{:?}", mfvds[2].1);
    // The segments from x1 to the window's lenses as fans and one by one: the same bits, on
    // the moving ball (fans over what never moves, each segment through the MFVDS) and on
    // the dolly (everything still, the box's block hiding some of its floor from some
    // cameras).
    let segments = Reuse {
        segment_visibility: true,
        ..window(2)
    };
    assert_eq!(bits(&mfvds), again(&d, segments));
    let dolly = small(shots::dolly_box(5, 0.6));
    let fans = render_shot(&dolly, window(2), &s, 0..5, &all(&dolly));
    assert_eq!(bits(&fans), again(&dolly, segments));
    assert!(fans[2].1.survived() < 0.999, "{:?}", fans[2].1);
    // Under a camera that holds still every frame's segment to the lens is the same one,
    // asked once for all frames (the still world once, the ball in every frame at once): the
    // same bits as one by one, and the ball still hides floor points from some frames.
    let mut locked = shots::ball_box(5, 0.5);
    locked.camera = shots::dolly_box(5, 0.0).camera;
    let locked = small(locked);
    let grouped = render_shot(&locked, window(2), &s, 0..5, &all(&locked));
    assert_eq!(bits(&grouped), again(&locked, segments));
    assert_eq!(bits(&grouped), again(&locked, per_frame));
    let survived = grouped[2].1.survived();
    assert!(survived > 0.5 && survived < 0.999, "{:?}", grouped[2].1);
}

#[test]
fn a_pass_does_not_depend_on_the_thread_count() {
    let d = small(shots::ball_box(4, 0.5));
    let s = settings(IntegratorKind::Bdpt, 2, 9);
    let frames = all(&d);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| bits(&render_shot(&d, window(1), &s, 0..4, &frames)))
    };
    assert_eq!(run(1), run(3));
}

/// For profiling (`perf record`): the camera-dolly shot of `cargo bench --bench temporal`
/// (31 frames at 64×64, ±15, 4 samples) through the pass, then frame by frame (not with
/// `REEL_PROFILE_PASS_ONLY`); nothing checked.
#[test]
#[ignore]
fn profile_the_pass() {
    // REEL_PROFILE_SHOT=ball: the bench's moving-ball shot (±8) instead; =glossy: its glossy
    // pan (±15; glossy materials, so light tracing runs in the pass); =card: the wall lit by a
    // sliding card (±8; every path shifted); =flap: the same card bending (±8; every path
    // shifted by its surface); =light: the box under a light sliding along its ceiling (±4;
    // every path its light ends shifted); =caustic: a glass ball's caustics under a dolly
    // (±8; light traced onto the window's lenses); =deform: a blob rippling in the dolly box
    // (±15; paths through it shifted by its surface).
    let (mut d, k) = match std::env::var("REEL_PROFILE_SHOT").as_deref() {
        Ok("ball") => (shots::ball_box(31, 0.6), 8),
        Ok("glossy") => (shots::glossy_pan(31, 0.2), 15),
        Ok("card") => (shots::bounce_card(31, 0.6), 8),
        Ok("flap") => (shots::flapping_card(31, 0.6, 0.15, 6), 8),
        Ok("light") => (shots::moving_light_box(31, 0.4), 4),
        Ok("caustic") => (shots::caustic_dolly(31, 0.6), 8),
        Ok("deform") => (shots::deforming_box(31, 0.15), 15),
        _ => (shots::dolly_box(31, 0.6), 15),
    };
    // REEL_PROFILE_RES=N: N × N pixels (a short run, for an instruction count under
    // valgrind's callgrind).
    let res = std::env::var("REEL_PROFILE_RES")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(64);
    d.render.resolution = [res, res];
    let f = all(&d);
    // Seconds, and a checksum of the images (a change meant to be pure speed keeps it).
    let time = |reuse: Reuse| {
        let t = std::time::Instant::now();
        let frames = render_shot(&d, reuse, &settings(IntegratorKind::Bdpt, 4, 1), 0..31, &f);
        let seconds = t.elapsed().as_secs_f64();
        let mut h = crc32fast::Hasher::new();
        for p in frames.iter().flat_map(|(img, _)| img) {
            for c in p.to_array() {
                h.update(&c.to_le_bytes());
            }
        }
        (seconds, h.finalize())
    };
    // REEL_OWN_LENS=1: light tracing onto each source's own lens alone.
    let (pass, sum) = time(Reuse {
        own_lens_tracing: std::env::var_os("REEL_OWN_LENS").is_some(),
        ..window(k)
    });
    let fbf = if std::env::var_os("REEL_PROFILE_PASS_ONLY").is_some() {
        0.0
    } else {
        time(Reuse::default()).0
    };
    println!("pass {pass:.2} s (images {sum:08x}), frame by frame {fbf:.2} s");
}

#[test]
fn light_components_add_up_to_the_beauty_under_reuse() {
    use renderer::aov::Aov;
    // The light components of every frame, reused across the window like the beauty, plus
    // the first hit's emission, give the beauty (the ball's pixels take top-up samples).
    let d = small(shots::ball_box(5, 0.5));
    let scene = Scene::new(d.clone());
    let options = FrameOptions {
        resolution: d.render.resolution,
    };
    let frames = all(&d);
    let next = vec![None; frames.len()];
    let range = Range {
        frames: &frames,
        write: 0..frames.len(),
        next: &next,
    };
    let parts = [
        Aov::Emission,
        Aov::DiffuseDirect,
        Aov::DiffuseIndirect,
        Aov::SpecularDirect,
        Aov::SpecularIndirect,
    ];
    let mut checked = 0;
    render_range::<()>(
        &scene,
        &range,
        &options,
        &settings(IntegratorKind::Bdpt, 16, 2),
        &parts,
        window(2),
        &|_, _| {},
        &mut |_, img, _| {
            let n = img.film.sums.len();
            let beauty: f64 = (0..n).map(|i| luminance(img.film.pixel(i)) as f64).sum();
            let sum: f64 = (0..n)
                .map(|i| {
                    (0..parts.len())
                        .map(|k| luminance(Rgb::from(img.aovs.pixel(k, i))) as f64)
                        .sum::<f64>()
                })
                .sum();
            let rel = (sum - beauty).abs() / beauty;
            assert!(rel < 0.03, "components {sum:.3} vs beauty {beauty:.3}");
            checked += 1;
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(checked, 5);
}

#[test]
fn caustics_of_delta_lights_converge_in_the_pass() {
    use renderer::temporal::reuse_blocker;
    // A point light and a sharp sun through a glass ball: the light the glass focuses onto the
    // ground is found only by light tracing onto the lens, which each frame of the pass does
    // for its own camera. The pass takes the shot and gives every frame its own answer...
    let d = small(shots::caustic_dolly(5, 0.4));
    let s = settings(IntegratorKind::Bdpt, 1, 1);
    let o = FrameOptions {
        resolution: [24, 24],
    };
    assert!(reuse_blocker(&Scene::new(d.clone()), &s, &o).is_none());
    // ...and the same test catches a pass without light tracing (negative control).
    let without = Reuse {
        no_light_tracing: true,
        ..window(2)
    };
    converges_but_not("caustic", &d, ("caustic, no light tracing", without));
    // Beside a glowing card that slides, light sampling changes between frames and the pass
    // would have to leave light tracing out: it renders frame by frame instead. Held still,
    // the card leaves the pass its light tracing.
    let mut glowing = d.clone();
    let mut glow = renderer::scenes::lambert("/Looks/Glow", [0.0; 3]);
    glow.emissive_color = renderer::scene::Input::Constant([5.0; 3]);
    glowing.materials.push(glow);
    let glow = glowing.materials.len() as u32 - 1;
    renderer::scenes::add(
        &mut glowing,
        renderer::scenes::quad(
            "/Card",
            [
                [-1., 0.5, -1.],
                [-0.7, 0.5, -1.],
                [-0.7, 0.8, -1.],
                [-1., 0.8, -1.],
            ],
        ),
        Some(glow),
    );
    let card = glowing.objects.len() - 1;
    let still = Scene::new(glowing.clone());
    assert!(still.light_sampling_is_stable() && reuse_blocker(&still, &s, &o).is_none());
    glowing.objects[card].transform = renderer::scene::Animated::Sampled(
        (0..5)
            .map(|i| glam::DAffine3::from_translation(glam::DVec3::new(0.05 * i as f64, 0., 0.)))
            .collect(),
    );
    let sliding = Scene::new(glowing);
    assert!(sliding.has_delta_caustics() && reuse_blocker(&sliding, &s, &o).is_some());
}

/// Per pixel of frame `frame`: the mean of `runs` renders of `desc` through `reuse` at `spp`.
fn mean_image(desc: &SceneDesc, reuse: Reuse, spp: u32, runs: u32, frame: usize) -> Vec<f64> {
    pixel_means(&estimates(desc, reuse, spp, runs)[frame])
}

#[test]
fn caustics_traced_onto_every_lens_of_the_window_converge_and_pay() {
    // A glass ball's caustic, which only light tracing onto the lens finds: the pass traces
    // it onto every lens of the window, a card's shadow crossing it in some frames (the
    // frames where the card blocks a light subpath cannot trace it). Every frame converges
    // to its own answer...
    for blocker in [false, true] {
        let d = small(shots::caustic_closeup(5, 0.3, blocker));
        assert!(check(
            &format!("caustic, blocker {blocker}"),
            &converges(&d, window(2))
        ));
    }
    // ...the caustic's pixels (where a pass without light tracing misses a quarter of the
    // light or more) are far less noisy than with light tracing onto each source's own lens...
    let d = small(shots::caustic_closeup(5, 0.3, false));
    let full = mean_image(&d, Reuse::default(), 64, 4, 2);
    let without = Reuse {
        no_light_tracing: true,
        ..window(2)
    };
    let missing = mean_image(&d, without, 64, 4, 2);
    let caustic: Vec<usize> = (0..full.len())
        .filter(|&i| full[i] - missing[i] > 0.25 * full[i])
        .collect();
    assert!(caustic.len() >= 8, "{} caustic pixels", caustic.len());
    let variance = |reuse: Reuse| variance_over(&estimates(&d, reuse, 4, 16)[2], &caustic);
    let own_lens = Reuse {
        own_lens_tracing: true,
        ..window(2)
    };
    // ...and the negative control, each source's light tracing onto another lens taking the
    // whole weight instead of its share, fails.
    let unshared = Reuse {
        traced_unshared: true,
        ..window(2)
    };
    pays_by_and_wrong_fails(
        "caustic traced onto the window",
        &d,
        variance,
        (own_lens, 0.5),
        unshared,
    );
    // So does the source's own share taken as 1 / |W| where the card blocks the subpath in
    // some of its neighbours.
    let blind = Reuse {
        traced_blind_share: true,
        ..window(2)
    };
    let d = small(shots::caustic_closeup(5, 0.3, true));
    assert!(!check("caustic, blind share", &converges(&d, blind)));
}

#[test]
fn paths_from_a_flickering_light_are_reused_scaled_and_converge() {
    // A practical flickering beside the box's steady ceiling light, under a camera dolly: the
    // paths it ends are the same in every frame but for its emission, so the pass reuses them
    // scaled by its radiance in each frame (light choice by peak power, the same in every
    // frame).
    let d = small(shots::flicker_box(5, 0.5));
    let scene = Scene::new(d.clone());
    assert!(scene.light_sampling_is_stable() && scene.geometry_is_static());
    assert!(!scene.is_static_shot());
    scaled_paths_pay_and_converge("flicker", &d);
}

/// `d`'s paths from lights whose emission alone changes, reused scaled: every frame converges
/// to its own answer, with less variance (at 4 own samples, frame 2) than a pass that keeps
/// those paths to their own frame; the negative control, those paths reused with the
/// source's emission, fails.
fn scaled_paths_pay_and_converge(name: &str, d: &SceneDesc) {
    assert!(check(name, &converges(d, window(2))));
    let own = Reuse {
        no_light_scaling: true,
        ..window(2)
    };
    let (scaled, kept) = (
        pixel_variance(d, window(2), 4, 8, 2),
        pixel_variance(d, own, 4, 8, 2),
    );
    println!("{name} variance: scaled {scaled}, kept to their frame {kept}");
    assert!(scaled < 0.7 * kept, "{name}: scaled {scaled}, kept {kept}");
    let unscaled = Reuse {
        light_scaling_ignored: true,
        ..window(2)
    };
    assert!(!check(
        &format!("{name}, unscaled"),
        &converges(d, unscaled)
    ));
}

#[test]
fn paths_to_a_dimming_sky_are_reused_scaled_and_converge() {
    // Outdoors under a dome whose intensity changes from frame to frame and a steady, soft
    // sun of 90° (so big that camera paths escaping into it carry a good share of its light,
    // against next-event estimates of it), under a camera dolly. Until 2026-12-25 a light at
    // infinity whose emission changed made the shot's lights "change" (window 0 by default:
    // frame by frame). Now the lights at infinity scale together (the sun by 1), every path
    // to them is reused scaled, and an escaped camera path is split between the two by their
    // radiance along it.
    let d = small(shots::dimming_sky(5, 0.5, 90.0));
    let scene = Scene::new(d.clone());
    assert!(scene.light_sampling_is_stable() && scene.geometry_is_static());
    assert!(!renderer::temporal::a_light_changes(&scene));
    scaled_paths_pay_and_converge("sky", &d);
    // Another negative control fails too: escaped paths scaled whole by the dome's radiance
    // (the sun's share of them too).
    let unsplit = Reuse {
        escapes_unsplit: true,
        ..window(2)
    };
    assert!(!check("sky, escapes unsplit", &converges(&d, unsplit)));
}

#[test]
fn the_sky_between_thin_slats_is_reused_and_converges() {
    // A fence of thin slats against a steady sky under a camera dolly: most pixels show a
    // slat and the sky beside it. Until 2026-12-25 a camera ray that escaped to the sky served
    // its own frame alone while the slat's share of the pixel got the window's samples: the
    // sky's coverage noise was then its whole radiance, not its contrast with the slats, and
    // the pass was noisier than frame by frame there (its error at 1 sample 2.4× frame by
    // frame's, at equal samples). Now such pixels record their escaped rays too.
    let d = small(shots::fence_sky(5, 0.5, false));
    // Every frame converges to its own answer...
    assert!(check("fence", &converges(&d, window(2))));
    // ...with far less variance than the pass that keeps the sky to its own frame...
    let kept = Reuse {
        background_kept: true,
        ..window(2)
    };
    let (reused, own) = (
        pixel_variance(&d, window(2), 2, 8, 2),
        pixel_variance(&d, kept, 2, 8, 2),
    );
    let fbf = pixel_variance(&d, Reuse::default(), 2, 8, 2);
    println!(
        "fence variance: sky reused {reused}, sky kept to its frame {own}, frame by frame {fbf}"
    );
    assert!(reused < 0.3 * own, "reused {reused}, kept {own}");
    assert!(reused < fbf, "reused {reused}, frame by frame {fbf}");
    // ...and the negative control fails: weights over frames that count every frame seeing
    // a direction, not only those recording the sky at the pixel there.
    let unmasked = Reuse {
        background_unmasked: true,
        ..window(2)
    };
    assert!(!check("fence, unmasked", &converges(&d, unmasked)));
    // Under a dimming sky the background records carry the sky's and the sun's shares
    // apart, each scaled by its light in every frame; the negative control, the source's
    // emission kept, fails.
    let dimming = small(shots::fence_sky(5, 0.5, true));
    assert!(check("fence, dimming", &converges(&dimming, window(2))));
    let v = pixel_variance(&dimming, window(2), 2, 8, 2);
    let v_kept = pixel_variance(&dimming, kept, 2, 8, 2);
    println!("fence under a dimming sky: variance {v}, the sky kept to its frame {v_kept}");
    assert!(v < 0.3 * v_kept, "reused {v}, kept {v_kept}");
    let unscaled = Reuse {
        light_scaling_ignored: true,
        ..window(2)
    };
    assert!(!check(
        "fence, dimming, unscaled",
        &converges(&dimming, unscaled)
    ));
}

#[test]
fn the_sky_behind_a_far_clipping_plane_is_reused() {
    // The fence under a camera whose far clipping plane lies between the fence and a wall
    // behind it: the camera sees the sky through the slats, not the wall. Until 2026-12-25 the
    // background's far point (`BACKGROUND_DISTANCE` out) lay behind every camera's far plane,
    // so no frame saw it and the sky served its own frame alone wherever a shot set a
    // clipping range (the real PointInstancer grid under a still camera: 0.65 of frame by
    // frame's variance at ±15 frames, its sky between the cubes kept to each frame's own
    // samples), and its visibility ray ran on past the far plane into what the camera does not
    // see. Either fault keeps the sky's coverage to each frame's own samples here.
    use renderer::scene::{Animated, LensDesc};
    let mut d = small(shots::fence_sky(5, 0.5, false));
    let wall = [
        [-6., -3., -4.],
        [6., -3., -4.],
        [6., 5., -4.],
        [-6., 5., -4.],
    ];
    renderer::scenes::add(&mut d, renderer::scenes::quad("/Wall", wall), Some(0));
    let c = d.camera.as_mut().expect("a camera");
    c.lens = Animated::Static(LensDesc {
        clipping_range_m: [0.05, 4.0],
        ..*c.lens.at(0)
    });
    assert!(check("fence, clipped", &converges(&d, window(2))));
    // (Either fault: 0.53 of frame by frame's variance; without them 0.18.)
    let reused = pixel_variance(&d, window(2), 2, 8, 2);
    let fbf = pixel_variance(&d, Reuse::default(), 2, 8, 2);
    println!("fence behind a far plane: variance {reused}, frame by frame {fbf}");
    assert!(reused < 0.25 * fbf, "reused {reused}, frame by frame {fbf}");
}

#[test]
fn the_sky_in_gaps_that_every_probe_misses_is_reused() {
    // A still camera square on to a fence of vertical slats two to a pixel, each centred on a
    // column of the top-up rule's probes (the pixels' centres and corners) and 60 % of their
    // spacing wide: every probe finds a slat, yet 40 % of every pixel is sky. Until 2026-12-25
    // the pass recorded escaped camera rays only where a probe of the 3 × 3 pixels around
    // found the sky, here nowhere: the sky's share of every pixel was then measured by each
    // frame's own samples alone (as between the real PointInstancer grid's cubes, where no
    // probe sees the sky either). Now a pixel records them wherever something is near (the
    // old rule: 0.41 of frame by frame's variance; this one 0.17).
    use glam::{Vec2, Vec3};
    use renderer::camera::{Camera, Depth};
    let mut d = small(shots::fence_sky(5, 0.0, false));
    d.meshes.clear();
    d.objects.clear();
    let [w, _] = d.render.resolution;
    let cam = Camera::new(&d, 0, d.render.resolution);
    let raster_x = |x: f32| {
        let p = Vec3::new(x, 0.6, 0.0);
        cam.view(p, Vec2::splat(0.5), 0.0, Depth::Scene)
            .expect("on the film")
            .raster
            .x
    };
    let per_unit = raster_x(1.0) - raster_x(0.0);
    let spacing = 0.5 / per_unit;
    let left = -raster_x(0.0) / per_unit;
    for k in 0..=2 * w {
        let (x, half) = (left + k as f32 * spacing, 0.3 * spacing);
        let slat = [
            [x - half, -3., 0.],
            [x + half, -3., 0.],
            [x + half, 5., 0.],
            [x - half, 5., 0.],
        ];
        renderer::scenes::add(
            &mut d,
            renderer::scenes::quad(&format!("/Slat{k}"), slat),
            Some(0),
        );
    }
    assert!(check("fine fence", &converges(&d, window(2))));
    let reused = pixel_variance(&d, window(2), 2, 8, 2);
    let fbf = pixel_variance(&d, Reuse::default(), 2, 8, 2);
    println!("fence finer than the probes: variance {reused}, frame by frame {fbf}");
    assert!(reused < 0.25 * fbf, "reused {reused}, frame by frame {fbf}");
}

#[test]
fn light_bounced_off_a_moving_card_from_a_glowing_panel_converges_when_shifted() {
    // The card shot lit by a glowing panel (an emissive mesh) instead of a rect light. Its
    // triangles are the same lights in every frame whatever the card does, so light sampling is
    // the same in every frame and the card's paths are shifted, ending on the panel. (Until
    // 2026-12-24 any emissive surface beside moving geometry kept every path to its own frame:
    // then the variance test below fails.)
    let d = small(shots::bounce_card_glowing(5, 0.6));
    assert!(Scene::new(d.clone()).light_sampling_is_stable());
    shifts_pay_and_converge("card, glowing panel", &d);
}

#[test]
fn a_glowing_panel_beside_a_moving_ball_converges_with_light_tracing() {
    // The box lit by its emissive ceiling panel, a ball crossing it, the back wall a glossy
    // metal: the pass traces light from the panel onto every lens of the window and shifts
    // paths through the ball. Every frame still gets its own answer, and a pass that trusts
    // every path fails.
    use renderer::scene::Animated;
    let d = small(shots::glowing_panel_ball(5, 0.5, 0.2, 1.0));
    let scene = Scene::new(d.clone());
    assert!(scene.light_sampling_is_stable() && scene.may_focus_light(MIN_REUSE_ROUGHNESS));
    let trusting = Reuse {
        trust_every_path: true,
        ..window(2)
    };
    converges_but_not("glowing panel", &d, ("glowing panel, trusting", trusting));
    // A panel that moves, blinks or changes colour is not the same lights in every frame: the
    // pass keeps light tracing and shifts out, and still converges. (With the plastic wall:
    // without light tracing the metal's caustics speckle too much for this test.)
    let d = small(shots::glowing_panel_ball(5, 0.5, 0.2, 0.0));
    let panel = d
        .objects
        .iter()
        .position(|o| o.path == "/Lights/Panel")
        .expect("the panel");
    let mut moving = d.clone();
    moving.objects[panel].transform = Animated::Sampled(
        (0..5)
            .map(|i| glam::DAffine3::from_translation(glam::DVec3::new(0.02 * i as f64, 0.0, 0.0)))
            .collect(),
    );
    let mut blinking = d.clone();
    blinking.objects[panel].visible = Animated::Sampled(vec![true, true, false, true, true]);
    // (The panel's emission is a constant: a mesh whose primvars change counts as changing,
    // since an emission may read its displayColor.)
    let mut recoloured = d.clone();
    let mesh = recoloured.objects[panel].mesh as usize;
    recoloured.meshes[mesh].display_color = Some(renderer::scene::Primvar {
        interpolation: renderer::scene::Interpolation::Constant,
        values: Animated::Sampled(
            (0..5)
                .map(|i| vec![[1.0, 1.0, 0.5 + 0.1 * i as f32]])
                .collect(),
        ),
    });
    for (name, shot) in [
        ("moving", &moving),
        ("blinking", &blinking),
        ("recoloured", &recoloured),
    ] {
        assert!(
            !Scene::new(shot.clone()).light_sampling_is_stable(),
            "{name} panel"
        );
    }
    assert!(check("moving panel", &converges(&moving, window(2))));
    // Nor does it reuse the plastic wall's narrow lobes there: the frames' densities of a path
    // then differ by their light sampling too, which the weights by the whole path leave out.
    // The moving panel's images are those of the pass before narrow lobes were reused (weights
    // by x1), bit for bit; with the panel still, they are not.
    let s = settings(IntegratorKind::Bdpt, 2, 3);
    let by_x1 = Reuse {
        weights_by_x1: true,
        ..window(2)
    };
    let image_bits = |shot: &SceneDesc, r: Reuse| bits(&render_shot(shot, r, &s, 0..5, &all(shot)));
    assert!(image_bits(&moving, window(2)) == image_bits(&moving, by_x1));
    assert!(image_bits(&d, window(2)) != image_bits(&d, by_x1));
}

#[test]
fn light_a_moving_clear_coat_focuses_is_traced_from_the_light() {
    // The ball crossing the box clear-coated like the demo's (coat roughness 0.05): the coat
    // reflects an image of the light onto the walls and floor that moves with the ball. Paths
    // through the ball serve their own frame alone, and the camera side finds that light only
    // by rare hits of the coat's narrow lobe, so the pass traces light here
    // (`Material::may_focus_light` on a moving surface) as frame by frame does. Every frame
    // converges; at equal own samples (4, one top-up, 8 renders) the middle frame's pixels
    // have less variance than frame by frame's (measured 0.24–0.39 of it over 6–16 renders).
    // The negative control, the pass as it was without light tracing here, has more
    // (1.6–2.1×): fireflies on the floor, as the demo shot had.
    let d = small(shots::coated_ball_box(5, 0.5));
    assert!(Scene::new(d.clone()).may_focus_light(MIN_REUSE_ROUGHNESS));
    assert!(check("coated ball", &converges(&d, window(2))));
    let fbf = &estimates(&d, Reuse::default(), 4, 8)[2];
    let lit = not_lights(&pixel_means(fbf));
    let base = variance_over(fbf, &lit);
    let variance = |reuse: Reuse| middle_frame_variance(&d, reuse, &lit, 8);
    let pass = variance(window(2));
    let untraced = variance(Reuse {
        no_light_tracing: true,
        ..window(2)
    });
    println!(
        "coated ball variance: the pass {pass}, without light tracing {untraced}, frame by frame {base}"
    );
    assert!(pass < base, "the pass {pass}, frame by frame {base}");
    assert!(
        untraced >= base,
        "without light tracing {untraced}, frame by frame {base}"
    );
}
