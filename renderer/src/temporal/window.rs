//! The default window: how many frames each side of a source reuse its samples. (The films of
//! a window, the frames still receiving contributions, are [`crate::film::window`]'s.)

use super::{MAX_WINDOW, Reuse};
use crate::aov::Aov;
use crate::camera::Camera;
use crate::film::FrameImage;
use crate::integrator::bdpt::FirstCarry;
use crate::world::{FrameOptions, Scene};

/// The most bytes the open films of a default window may hold: 2K + 1 frames of
/// [`FrameImage::bytes_estimate`] each. A fixed budget, not a share of this machine's memory,
/// so the same shot picks the same window on every machine (the images then agree): at 1080p
/// with all 16 AOVs (1.07 GB a frame) it allows ±7; with the beauty alone, or at 720p with
/// every AOV, ±15. `--window K` sets any window.
pub const FILM_BUDGET: u64 = 16 << 30;

/// The default window K for a shot: frames each side whose views stay close enough to reuse.
///
/// Reuse pays while a point stays on screen and seen from a similar direction; it fails at
/// disocclusions and where the view direction turns (glossy lobes). The default is the number
/// of frames over which the scene's bounding box corners move by half the image width on
/// screen (median over the corners and the shot's frame steps), clamped to 1 ..=
/// [`MAX_WINDOW`]. Measured at equal error against frame by frame, wider was better on both
/// camera-only shots: ±15 gave 1.2× the speed-up of ±8 on the bench's box, and on a real asset
/// (`bench/real_dolly.sh`, the scene moving a 32nd to a 24th of the width a frame) ±8 and ±15 gave
/// 1.3–1.7× where ±3, the eighth-of-the-width rule's pick, gave 1.0–1.4×;
/// a shot with moving geometry gets at most 4 (its per-frame visibility costs more, and
/// disocclusions cut reuse short); and at most what [`FILM_BUDGET`] holds of frames with
/// `aovs` at the shot's resolution (a light that only moves counts as moving geometry: the
/// paths it ends are shifted; where the lights that move carry more than half the shot's light,
/// at most the frames over which they turn by [`MOVING_LIGHT_TURN`] seen from the scene; a light
/// whose intensity or colour alone changes moves nothing). One with a light the pass cannot follow
/// ([`a_light_changes`]), or whose first frame shows
/// mostly surfaces no other frame can reuse (narrow lobes count as reusable where the camera
/// holds still there, or where the pass reuses them: no light tracing), renders frame by
/// frame.
pub fn default_window(
    scene: &Scene,
    frames: &[usize],
    options: &FrameOptions,
    aovs: &[Aov],
) -> u32 {
    if frames.len() < 2 {
        return 0;
    }
    if a_light_changes(scene) {
        return 0;
    }
    let [w, h] = options.resolution;
    let frame_bytes = FrameImage::bytes_estimate(w, h, aovs).max(1);
    let fits = ((FILM_BUDGET / frame_bytes).saturating_sub(1) / 2).min(u64::from(MAX_WINDOW));
    let cap = if scene.geometry_is_static() {
        MAX_WINDOW
    } else {
        4
    }
    .min(fits as u32)
    .max(1);
    let frame = scene.frame(frames[0], options);
    // Where a quarter of the picture or more is something no other frame can reuse (glossy or
    // glass surfaces, moving objects), the pass pays its window for little: measured at 0.7×
    // the efficiency of frame by frame on `scenes::temporal::glossy_pan` (a glossy block and
    // back wall, about a third of the picture).
    let coarse = [
        options.resolution[0].clamp(1, 64),
        options.resolution[1].clamp(1, 64),
    ];
    let probe = Camera::new(&scene.desc, frames[0], coarse);
    // Narrow lobes count as reusable under a camera that holds still at the first frame (a
    // heuristic of the default only: a run given handles takes its window from them).
    let cams: Vec<Camera> = frames
        .iter()
        .map(|&i| Camera::new(&scene.desc, i, options.resolution))
        .collect();
    // Narrow lobes count as reusable too where the pass reuses them in every frame (light
    // sampling the same in every frame).
    let holds = cams[0].same_view(&cams[1]) || super::reuses_narrow_lobes(scene, &Reuse::default());
    let footprints = super::topup::footprints(&frame, &probe, true, (holds, FirstCarry::None));
    let unreusable = footprints.iter().filter(|f| f.own).count();
    if 4 * unreusable > footprints.len() {
        return 0;
    }
    let b = frame.accel.bounds();
    if b.is_empty() {
        return cap;
    }
    let (lo, hi) = (glam::Vec3::from(b.min), glam::Vec3::from(b.max));
    let corners: Vec<glam::Vec3> = (0..8)
        .map(|i| {
            glam::Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .chain([0.5 * (lo + hi)])
        .collect();
    let cap = if moving_lights_share(&frame) > 0.5 {
        moving_light_window(scene, &frame, frames, &corners).map_or(cap, |k| k.clamp(1, cap))
    } else {
        cap
    };
    let mut moves: Vec<f32> = Vec::new();
    for pair in cams.windows(2) {
        for &c in &corners {
            if let (Some(a), Some(b)) = (pair[0].raster(c, 0.0), pair[1].raster(c, 0.0)) {
                moves.push((a - b).length());
            }
        }
    }
    if moves.is_empty() {
        return cap;
    }
    moves.sort_by(f32::total_cmp);
    let median = moves[moves.len() / 2];
    let budget = options.resolution[0] as f32 / 2.0;
    let k = if median > 0.0 {
        budget / median
    } else {
        cap as f32
    };
    (k.floor() as u32).clamp(1, cap)
}

/// The most a light that moves may turn, seen from the scene, between a source frame and the
/// farthest frame of its window (radians), where the lights that move carry most of the shot's
/// light: the paths such a light ends are shifted into every frame of the window
/// (`shift/carry.rs`), each shift costing a re-evaluation and a visibility test per frame, and
/// what a shift gains falls as the light's direction from what it lights turns away from the
/// source's. Measured (2026-12-25, speed-up at equal error at 1 / 2 / 4 / 8 spp): the bench's
/// light sliding along the box's ceiling (`cargo bench -p renderer --bench temporal -- medium
/// light k=K`, 0.021 rad a frame by [`default_window`]'s median) gains most at ±1 (1.0–1.1 /
/// 0.9–1.1 / 1.1–1.5 / 1.2–1.4× over four runs; ±2 0.9–1.1 / 0.9–1.0 / 1.2–1.4 / 1.1–1.3×,
/// ±4 0.8 / 0.8 / 1.0 / 0.9×); the real shader ball's light rig sliding above it
/// (`bench/real_rig.sh`, 0.0049 rad a frame) at ±4, the most moving geometry gets (0.98 /
/// 1.34× at 4 / 8 spp; ±2 0.91 / 1.05×, ±1 0.89 / 0.96×). This turn gives them ±1 and ±4.
pub const MOVING_LIGHT_TURN: f32 = 0.03;

/// The window over which the lights that move turn by [`MOVING_LIGHT_TURN`]: the median, each
/// light weighted by its share of the frame's light selection, over the lights, the shot's
/// frame steps and `points` (the scene box's corners and centre) of how far a light turns in
/// one step, seen from the point: the angle its position turns by from there, or the angle its
/// own axes turn by where that is larger (a light turning in place). `None` where no light
/// moves. The lights are `frame`'s UsdLux lights that move (as [`moving_lights_share`] counts
/// them), found in the shot by their prims.
fn moving_light_window(
    scene: &Scene,
    frame: &crate::world::FrameScene,
    frames: &[usize],
    points: &[glam::Vec3],
) -> Option<u32> {
    let time = &scene.desc.time;
    // The angle between two directions, 0 where either is none.
    let angle = |u: glam::DVec3, v: glam::DVec3| {
        if u.length() > 0.0 && v.length() > 0.0 {
            u.angle_between(v)
        } else {
            0.0
        }
    };
    // (turn, weight) of every light, step and point.
    let mut turns: Vec<(f64, f64)> = Vec::new();
    for l in moving_lights(frame) {
        let light = &frame.lights[l as usize];
        let Some(desc) = scene.desc.lights.iter().find(|d| d.path == light.path) else {
            continue;
        };
        let pose = |f: usize| *desc.transform.at(time.frame_sample_index(f).unwrap_or(0));
        let mut own: Vec<f64> = Vec::new();
        for pair in frames.windows(2) {
            let (a, b) = (pose(pair[0]), pose(pair[1]));
            let axes = [glam::DVec3::X, glam::DVec3::Z]
                .map(|axis| angle(a.transform_vector3(axis), b.transform_vector3(axis)))
                .into_iter()
                .fold(0.0, f64::max);
            for &p in points {
                let p = p.as_dvec3();
                own.push(angle(a.translation - p, b.translation - p).max(axes));
            }
        }
        let weight = f64::from(frame.selector.pmf(l as usize)) / own.len().max(1) as f64;
        turns.extend(own.into_iter().map(|t| (t, weight)));
    }
    let total: f64 = turns.iter().map(|&(_, w)| w).sum();
    if turns.is_empty() || !(total > 0.0) {
        return None;
    }
    turns.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut below = 0.0;
    let median = turns
        .iter()
        .find(|&&(_, w)| {
            below += w;
            below >= 0.5 * total
        })
        .map_or(0.0, |&(t, _)| t);
    Some(if median > 0.0 {
        (f64::from(MOVING_LIGHT_TURN) / median)
            .floor()
            .min(f64::from(MAX_WINDOW)) as u32
    } else {
        MAX_WINDOW
    })
}

/// The frame's UsdLux lights (first in its list) that move: not the same in every frame, their
/// emission not merely scaled (where the lights sample alike, such a light only moves).
fn moving_lights<'f>(frame: &'f crate::world::FrameScene<'_>) -> impl Iterator<Item = u32> + 'f {
    (0..frame.scaled_lights.len() as u32)
        .filter(|&l| !frame.light_is_stable(l) && !frame.light_is_scaled(l))
}

/// The share of the frame's light selection (by power) that goes to [`moving_lights`].
fn moving_lights_share(frame: &crate::world::FrameScene) -> f32 {
    moving_lights(frame)
        .map(|l| frame.selector.pmf(l as usize))
        .sum()
}

/// True when a light changes over the shot in a way the pass cannot follow: its visibility,
/// its size, or its emission other than by a positive factor per channel (one that goes dark),
/// or it moves and its emission changes too. Such a light takes every path it lights out of
/// reuse: the pass would pay its visibility work and its camera-independent estimator for
/// nothing (measured at 0.4× the efficiency of frame by frame on
/// `scenes::temporal::moving_light_box` before the paths a moving light ends were shifted), so
/// the default window is 0 there. A light that only moves does not count (the paths it ends
/// are carried into the window's frames with it, [`crate::integrator::bdpt::shift`], and the
/// shot takes the window of moving geometry), nor one whose intensity or colour alone changes
/// (the paths it ends are reused scaled by its radiance in each frame: on the bench's
/// flickering practical, `scenes::temporal::flicker_box`, the pass at ±8 is 3.7–5.8× frame by
/// frame at equal error).
pub fn a_light_changes(scene: &Scene) -> bool {
    !scene.lights_sample_alike
}
