//! Top-up samples: how many camera samples each pixel of a frame takes itself.
//!
//! A pixel whose first hit no other frame can reuse (something that moves, glass, a narrow
//! specular lobe) gets only its own samples, so it gets more of them: `factor` times the frame's
//! samples per pixel. The rule looks at the frame alone (its pixel centres' first hits, through
//! its own camera), never at which frames the pass holds: a chunk rendered with handles counts
//! its frames' samples exactly as the whole range does, which the bit-identical chunks need.
//! The counts enter the pairwise weights over source frames (each source's density of x1 is
//! weighted by the samples it takes where it sees x1).

use std::collections::HashMap;

use glam::Vec2;

use crate::camera::Camera;
use crate::integrator::bdpt::record::reusable_bsdf;
use crate::world::{FrameScene, Intersection};

/// Keeps `counts` (by slot) for the slots of `reach` and drops those below it; a slot's counts
/// come from its own scene in `built`, else from `fallback` (a static shot: every frame's
/// geometry is the same) seen through the slot's camera.
pub(crate) fn keep_counts(
    counts: &mut HashMap<usize, Vec<u32>>,
    reach: std::ops::RangeInclusive<usize>,
    cameras: &[Camera],
    built: &HashMap<usize, FrameScene>,
    fallback: &FrameScene,
    spp: u32,
    factor: u32,
) {
    counts.retain(|s, _| s >= reach.start());
    for s in reach {
        counts.entry(s).or_insert_with(|| {
            let scene = built.get(&s).unwrap_or(fallback);
            sample_counts(scene, &cameras[s], spp, factor)
        });
    }
}

/// Per pixel of `frame` (seen through `camera`, its own), the camera samples it takes: `spp`,
/// or `spp × factor` where its first hit is not reusable.
pub(crate) fn sample_counts(
    frame: &FrameScene,
    camera: &Camera,
    spp: u32,
    factor: u32,
) -> Vec<u32> {
    let [w, h] = camera.resolution();
    let time = camera.time(0.5);
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let raster = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            let ray = camera.generate_ray(raster, Vec2::splat(0.5), time).ray;
            let reusable = match frame.intersect(&ray) {
                // The background is the same from every frame, and cheap: no more samples.
                None => true,
                Some(Intersection::Light { light, .. }) => frame.light_is_stable(light),
                Some(Intersection::Surface(s)) => {
                    frame.instance_is_stable(s.instance)
                        && reusable_bsdf(&s.bsdf(-ray.dir.normalize()))
                }
            };
            out.push(if reusable { spp } else { spp * factor.max(1) });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::temporal::{ball_box, deforming_box, dolly_box};
    use crate::world::{FrameOptions, Scene};

    fn counts(desc: crate::scene::SceneDesc) -> Vec<u32> {
        let scene = Scene::new(desc);
        let o = FrameOptions {
            resolution: [24, 24],
        };
        let frame = scene.frame(2, &o);
        let camera = Camera::new(&scene.desc, 2, o.resolution);
        sample_counts(&frame, &camera, 3, 4)
    }

    #[test]
    fn pixels_no_other_frame_can_reuse_take_more_samples() {
        // The moving ball's pixels take 4 × 3; the static box's, 3.
        let ball = counts(ball_box(5, 0.5));
        let topped = ball.iter().filter(|&&n| n == 12).count();
        assert!(topped > 10 && topped < ball.len() / 2, "{topped}");
        assert!(ball.iter().all(|&n| n == 3 || n == 12));
        // Nothing moves in the dolly shot: every pixel takes the frame's samples.
        assert!(counts(dolly_box(5, 0.5)).iter().all(|&n| n == 3));
        // A deforming mesh (its points differ per frame, its transform does not) is not
        // reusable either: the blob's pixels take more; the same blob held still does not.
        let blob = counts(deforming_box(5, 0.15));
        let topped = blob.iter().filter(|&&n| n == 12).count();
        assert!(topped > 10 && topped < blob.len() / 2, "{topped}");
        let mut still = deforming_box(5, 0.15);
        let m = still.meshes.last_mut().expect("the blob");
        m.points = crate::scene::Animated::Static(m.points.at(0).clone());
        assert!(counts(still).iter().all(|&n| n == 3));
    }
}

#[cfg(test)]
mod default_window_tests {
    use crate::scenes::temporal::{ball_box, dolly_box, glossy_pan, moving_light_box};
    use crate::temporal::default_window;
    use crate::world::{FrameOptions, Scene};

    fn window(desc: crate::scene::SceneDesc) -> u32 {
        let frames: Vec<usize> = (0..desc.time.frames.len()).collect();
        let o = FrameOptions {
            resolution: [32, 32],
        };
        default_window(&Scene::new(desc), &frames, &o)
    }

    #[test]
    fn the_default_window_renders_frame_by_frame_where_reuse_only_costs() {
        assert!(window(dolly_box(9, 0.6)) >= 1);
        assert!(window(ball_box(9, 0.5)) >= 1);
        assert_eq!(window(moving_light_box(9, 0.4)), 0);
        assert_eq!(window(glossy_pan(9, 0.2)), 0);
    }
}
