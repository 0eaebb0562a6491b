//! Top-up samples: how many camera samples each pixel of a frame takes itself.
//!
//! A pixel whose footprint no other frame can reuse in full (something that moves, glass, a
//! narrow specular lobe, over all of it or part of it) gets only its own samples there, so it
//! gets more of them: `factor` times the frame's samples per pixel. So does a pixel on the edge
//! of a light seen directly: reused samples land anywhere in it, unstratified, and the light's
//! coverage noise, far brighter than its surroundings, would dominate the frame's error (on the
//! dolly shot a dozen such pixels carried a fifth of the pass's squared error). The rule looks
//! at the frame alone (probes at its pixels' centres and corners, through its own camera),
//! never at which frames the pass holds: a chunk rendered with handles counts its frames'
//! samples exactly as the whole range does, which the bit-identical chunks need. The counts
//! enter the pairwise weights over source frames (each source's density of x1 is weighted by
//! the samples it takes where it sees x1).

use std::collections::HashMap;

use glam::Vec2;
use rayon::prelude::*;

use crate::camera::Camera;
use crate::integrator::bdpt::FirstCarry;
use crate::integrator::bdpt::record::{reusable_lobes, reusable_with_transmission};
use crate::world::{FrameScene, Intersection};

/// A frame's own samples, by pixel: how many it takes, and where its footprint is all on
/// what the window's frames reuse ([`Footprint::all_reused`], where the film divides what the
/// pixel receives by what it weighs: [`crate::film::Film::received_scale`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct OwnSamples {
    pub counts: Vec<u32>,
    pub all_reused: Vec<bool>,
    /// Where the frame records its samples that escape to the background
    /// ([`records_background`]); `None` where it records them nowhere.
    pub background: Option<Vec<bool>>,
}

/// Keeps the own samples (by slot) of the slots of `reach` and drops those below it; a
/// slot's come from its own scene in `built`, else from `fallback` (a shot whose geometry is
/// static: every frame's geometry is the same, a light's emission aside) seen through the
/// slot's camera. They depend on the slot's frame alone (see the module's note), never on
/// whether its neighbours' cameras hold still: a chunk's outermost handle knows nothing of
/// the frames beyond it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn keep_counts(
    samples: &mut HashMap<usize, OwnSamples>,
    reach: std::ops::RangeInclusive<usize>,
    cameras: &[Camera],
    built: &HashMap<usize, FrameScene>,
    fallback: &FrameScene,
    spp: u32,
    factor: u32,
    (narrow_reused, carries_first): (bool, FirstCarry),
    background: bool,
) {
    samples.retain(|s, _| s >= reach.start());
    for s in reach {
        samples.entry(s).or_insert_with(|| {
            let scene = built.get(&s).unwrap_or(fallback);
            let footprints = footprints(scene, &cameras[s], true, (narrow_reused, carries_first));
            // (Only where the lights at infinity are the same in every frame or scale
            // together, and through a perspective camera: an orthographic one's density of a
            // direction is a delta.)
            let background =
                (background && cameras[s].connectible() && scene.infinite_lights_reusable())
                    .then(|| records_background(&footprints, cameras[s].resolution()));
            let all_reused = match &background {
                Some(b) => footprints
                    .iter()
                    .zip(b)
                    .map(|(f, &b)| !f.own && (!f.background || b))
                    .collect(),
                None => footprints.iter().map(|f| f.all_reused()).collect(),
            };
            OwnSamples {
                counts: counts_of(&footprints, spp, factor),
                all_reused,
                background,
            }
        });
    }
}

/// Per pixel of `footprints` (`resolution`), whether the frame records its samples that
/// escape to the background there: where its probes or its neighbours' (the 3 × 3 pixels
/// around it) find something other than the background, whether or not any probe finds the
/// background itself (sky between geometry finer than the probes' spacing, as between the
/// real PointInstancer grid's cubes, is seen by no probe: requiring one kept that sky to the
/// frame's own samples). The background's share of such a pixel then gets the window's
/// samples as the rest does: kept to the frame's own samples, that share's coverage noise
/// would be the background's whole radiance, not its contrast with what it borders (as it is
/// frame by frame, where one sample finds one or the other). A pixel with nothing but
/// background around it does not record (every sample there finds the same sky: its own
/// suffice); one that no sample leaves for the sky records nothing, so the rule costs only
/// where the sky is seen. The rule is the frame's own, and every frame counts only the frames
/// that record at the pixel where they see a direction.
pub(crate) fn records_background(footprints: &[Footprint], [w, h]: [u32; 2]) -> Vec<bool> {
    let (w, h) = (w as usize, h as usize);
    let other = |f: &Footprint| f.surface || f.emitter || f.own;
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let mut something = false;
            for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    something |= other(&footprints[ny * w + nx]);
                }
            }
            something
        })
        .collect()
}

/// What a probe ray from the camera finds first, for the top-up rule.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Probe {
    /// A surface with a BSDF another view can re-evaluate, stable or carried with its moving
    /// object: another frame's samples can land on it.
    Reusable,
    /// The background: the same from every frame and cheap; reused where the pixel borders
    /// something else ([`records_background`]), else taken whole by the frame's own
    /// samples.
    Background,
    /// A stable light's shape: reused, but seen directly it is far brighter than its
    /// surroundings.
    Emitter,
    /// Something only the frame's own samples serve: moving, deforming, glass, a narrow lobe.
    Own,
}

/// What a pixel's probes found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Footprint {
    /// Something only the frame's own samples serve, in whole or in part (moving, deforming,
    /// glass, a narrow lobe).
    pub own: bool,
    /// A stable light's shape.
    pub emitter: bool,
    /// A stable surface other frames' samples land on.
    pub surface: bool,
    /// The background.
    pub background: bool,
}

impl Footprint {
    /// The edge of a light seen directly: reused, but it takes more samples.
    pub fn light_edge(self) -> bool {
        !self.own && self.emitter && (self.surface || self.background)
    }

    /// Only what other frames' samples reuse, or the background: the frame's own samples
    /// suffice.
    pub fn reused(self) -> bool {
        !self.own && !self.light_edge()
    }

    /// Every probe on something the window's frames reuse (no background, which the frame's
    /// own samples take whole unless the frame records it there: [`records_background`],
    /// and nothing only they serve), still or carried.
    pub fn all_reused(self) -> bool {
        !self.own && !self.background
    }
}

/// Per pixel, the camera samples it takes from its `footprints` (probed through the frame's
/// own camera): `spp`, or `spp × factor` where its footprint is not all reusable or lies on a
/// light's edge. A narrow lobe counts as not reusable (whether the frame's window holds still
/// is not the frame's alone to know) unless the pass reuses narrow lobes in every frame
/// (`Bdpt::with_narrow_reuse`, a shot-wide choice: [`keep_counts`]'s `narrow_reused`).
fn counts_of(footprints: &[Footprint], spp: u32, factor: u32) -> Vec<u32> {
    footprints
        .iter()
        .map(|&f| if f.reused() { spp } else { spp * factor.max(1) })
        .collect()
}

/// Per pixel of `frame` seen through `camera`, what its footprint shows. Probes at the pixel's
/// centre and its four corners (corners shared with the neighbours): `Own` where any probe
/// finds something no other frame reuses (a moving object's silhouette covers part of it),
/// `LightEdge` where its probes see both an emitter and something else: the edge of a light
/// seen directly, whose coverage noise dominates the pixel and which reused samples, landing
/// anywhere in the pixel, do not stratify as the frame's own do. `holds`: narrow lobes count
/// as reused (the default window's rule where the camera holds still, [`super::default_window`],
/// and a pass that reuses them in every frame: [`keep_counts`]). `corners`
/// false (the tests' negative control): the centre's probe alone.
pub(crate) fn footprints(
    frame: &FrameScene,
    camera: &Camera,
    corners: bool,
    (holds, carries): (bool, FirstCarry),
) -> Vec<Footprint> {
    let carried = crate::integrator::bdpt::ShiftWindow::first_carried_instances(frame, carries);
    let [w, h] = camera.resolution();
    let time = camera.time(0.5);
    let probe = |x: f32, y: f32| {
        let ray = camera
            .generate_ray(Vec2::new(x, y), Vec2::splat(0.5), time)
            .ray;
        match frame.intersect(&ray) {
            None => Probe::Background,
            Some(Intersection::Light { light, .. }) if frame.light_is_stable(light) => {
                Probe::Emitter
            }
            Some(Intersection::Light { .. }) => Probe::Own,
            Some(Intersection::Surface(s)) => {
                let stable = frame.instance_is_stable(s.instance)
                    && s.light.is_none_or(|l| frame.light_is_stable(l));
                if stable && s.light.is_some() {
                    Probe::Emitter
                } else if stable && {
                    // What the BSDF there would answer, from the material alone.
                    let ctx = s.shading_context();
                    let transmission = s.material.transmission(&ctx);
                    reusable_lobes(&s.material.lobes(&ctx), transmission)
                        || (holds && reusable_with_transmission(transmission))
                } {
                    Probe::Reusable
                } else if s.light.is_none() && carried.get(s.instance as usize) == Some(&true) && {
                    let ctx = s.shading_context();
                    let transmission = s.material.transmission(&ctx);
                    reusable_lobes(&s.material.lobes(&ctx), transmission)
                } {
                    // On an object that moves (or deforms), whose first hits the pass carries
                    // with it (`Bdpt::carry_first`): other frames' samples land on it too.
                    Probe::Reusable
                } else {
                    Probe::Own
                }
            }
        }
    };
    let corner_probes: Vec<Probe> = if corners {
        (0..=h)
            .into_par_iter()
            .flat_map_iter(|y| (0..=w).map(move |x| probe(x as f32, y as f32)))
            .collect()
    } else {
        Vec::new()
    };
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let corner_probes = &corner_probes;
            let probe = &probe;
            (0..w).map(move |x| {
                let c = |dx: u32, dy: u32| {
                    corner_probes
                        .get(((y + dy) * (w + 1) + x + dx) as usize)
                        .copied()
                };
                let probes = [
                    Some(probe(x as f32 + 0.5, y as f32 + 0.5)),
                    c(0, 0),
                    c(1, 0),
                    c(0, 1),
                    c(1, 1),
                ];
                let has = |p: Probe| probes.contains(&Some(p));
                Footprint {
                    own: has(Probe::Own),
                    emitter: has(Probe::Emitter),
                    surface: has(Probe::Reusable),
                    background: has(Probe::Background),
                }
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::temporal::{ball_box, deforming_box, dolly_box};
    use crate::world::{FrameOptions, Scene};

    const RES: u32 = 24;

    fn setup(desc: crate::scene::SceneDesc) -> (Scene, FrameOptions) {
        let o = FrameOptions {
            resolution: [RES, RES],
        };
        (Scene::new(desc), o)
    }

    fn counts(desc: crate::scene::SceneDesc) -> Vec<u32> {
        counts_by(desc, true)
    }

    fn counts_by(desc: crate::scene::SceneDesc, corners: bool) -> Vec<u32> {
        counts_with(desc, corners, FirstCarry::None)
    }

    fn counts_with(desc: crate::scene::SceneDesc, corners: bool, first: FirstCarry) -> Vec<u32> {
        let (scene, o) = setup(desc);
        let frame = scene.frame(2, &o);
        let camera = Camera::new(&scene.desc, 2, o.resolution);
        counts_of(&footprints(&frame, &camera, corners, (false, first)), 3, 4)
    }

    #[test]
    fn carried_first_hits_take_no_top_up_where_the_pass_carries_them() {
        // The moving ball's first hits are carried (it moves rigidly): only the pixels on its
        // silhouette still take more. The deforming blob's are not (`FirstCarry::Rigid`): its
        // pixels take more, as with nothing carried, unless deforming meshes are carried too.
        let topped = |desc, first| {
            counts_with(desc, true, first)
                .iter()
                .filter(|&&n| n == 12)
                .count()
        };
        let ball = |first| topped(ball_box(5, 0.5), first);
        let (kept, carried) = (ball(FirstCarry::None), ball(FirstCarry::Rigid));
        assert!(carried + 5 < kept, "{carried} {kept}");
        assert!(carried > 5, "{carried}: the silhouette");
        assert_eq!(ball(FirstCarry::Deforming), carried);
        let blob = |first| topped(deforming_box(5, 0.15), first);
        assert_eq!(blob(FirstCarry::Rigid), blob(FirstCarry::None));
        assert!(blob(FirstCarry::Deforming) + 5 < blob(FirstCarry::None));
    }

    /// Per pixel, what 8 × 8 rays spread over it find, told apart by `kind` (an independent
    /// look at each pixel's footprint, not the rule's five probes): true where they differ.
    fn mixed(
        desc: crate::scene::SceneDesc,
        kind: impl Fn(&FrameScene, &Intersection) -> u8,
    ) -> Vec<bool> {
        let (scene, o) = setup(desc);
        let frame = scene.frame(2, &o);
        let camera = Camera::new(&scene.desc, 2, o.resolution);
        let time = camera.time(0.5);
        let mut out = Vec::new();
        for y in 0..RES {
            for x in 0..RES {
                let mut seen = [false; 3];
                for j in 0..8 {
                    for i in 0..8 {
                        let raster = Vec2::new(
                            x as f32 + (i as f32 + 0.5) / 8.0,
                            y as f32 + (j as f32 + 0.5) / 8.0,
                        );
                        let ray = camera.generate_ray(raster, Vec2::splat(0.5), time).ray;
                        let k = frame.intersect(&ray).map_or(0, |h| kind(&frame, &h));
                        seen[k as usize] = true;
                    }
                }
                out.push(seen.iter().filter(|&&s| s).count() > 1);
            }
        }
        out
    }

    /// Topped pixels against pixels whose footprint is mixed: (topped, mixed, topped and
    /// mixed).
    fn overlap(counts: &[u32], mixed: &[bool], topped: u32) -> (usize, usize, usize) {
        let t = counts.iter().filter(|&&n| n == topped).count();
        let m = mixed.iter().filter(|&&m| m).count();
        let both = counts
            .iter()
            .zip(mixed)
            .filter(|(n, m)| **n == topped && **m)
            .count();
        (t, m, both)
    }

    #[test]
    fn pixels_no_other_frame_can_reuse_take_more_samples() {
        // The moving ball's pixels take 4 × 3; the static box's, 3.
        let ball = counts(ball_box(5, 0.5));
        let topped = ball.iter().filter(|&&n| n == 12).count();
        assert!(topped > 10 && topped < ball.len() / 2, "{topped}");
        assert!(ball.iter().all(|&n| n == 3 || n == 12));
        // A deforming mesh (its points differ per frame, its transform does not) is not
        // reusable either: the blob's pixels take more; the same blob held still does not
        // (only the light's edge does, as in every shot of the box).
        let blob = counts(deforming_box(5, 0.15));
        let topped_blob = blob.iter().filter(|&&n| n == 12).count();
        let mut still = deforming_box(5, 0.15);
        let m = still.meshes.last_mut().expect("the blob");
        m.points = crate::scene::Animated::Static(m.points.at(0).clone());
        let topped_still = counts(still).iter().filter(|&&n| n == 12).count();
        assert!(
            topped_blob > topped_still + 10,
            "{topped_blob} {topped_still}"
        );
        assert!(topped_blob < blob.len() / 2, "{topped_blob}");
    }

    #[test]
    fn a_moving_silhouette_tops_up_the_pixels_it_covers_in_part() {
        // Every pixel the ball covers in part (8 × 8 rays over it meet the ball and something
        // else) takes more, not only those whose centre it covers.
        let shot = || ball_box(5, 0.5);
        let is_ball = |f: &FrameScene, h: &Intersection| match h {
            Intersection::Surface(s) => u8::from(!f.instance_is_stable(s.instance)),
            Intersection::Light { .. } => 0,
        };
        let edge = mixed(shot(), is_ball);
        let covered = |corners: bool| {
            let (_, m, both) = overlap(&counts_by(shot(), corners), &edge, 12);
            assert!(m > 10, "{m}");
            // The five probes may miss a sliver of the ball that crosses a pixel between them.
            both * 10 >= m * 8
        };
        assert!(covered(true));
        // The negative control: the pixel centres alone miss much of the silhouette.
        assert!(!covered(false));
    }

    #[test]
    fn the_edge_of_a_light_seen_directly_takes_more_samples() {
        // Nothing moves in the dolly shot: the pixels that take more are those on the edge of
        // the ceiling light (8 × 8 rays over them meet the light and the ceiling), not those
        // wholly on it or off it.
        let is_light = |_: &FrameScene, h: &Intersection| match h {
            Intersection::Light { .. } => 1,
            Intersection::Surface(s) => u8::from(s.light.is_some()),
        };
        let edge = mixed(dolly_box(5, 0.5), is_light);
        let found = |corners: bool| {
            let c = counts_by(dolly_box(5, 0.5), corners);
            let (t, m, both) = overlap(&c, &edge, 12);
            assert!(m >= 8, "{m}");
            assert!(c.iter().all(|&n| n == 3 || n == 12));
            // Topped pixels are edge pixels (allowing the few whose corner probe lies exactly
            // on the edge), and most edge pixels are topped.
            assert!(
                both * 10 >= t * 9,
                "{both} of {t} topped pixels on the edge"
            );
            both * 10 >= m * 8
        };
        assert!(found(true));
        // The negative control: the pixel centres alone find no edge.
        assert!(!found(false));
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
        default_window(&Scene::new(desc), &frames, &o, &[])
    }

    #[test]
    fn the_default_window_fits_the_film_budget() {
        use crate::aov::Aov;
        use crate::film::FrameImage;
        use crate::temporal::{FILM_BUDGET, MAX_WINDOW};
        let k = |res: [u32; 2], aovs: &[Aov]| {
            let desc = dolly_box(31, 0.6);
            let frames: Vec<usize> = (0..desc.time.frames.len()).collect();
            default_window(
                &Scene::new(desc),
                &frames,
                &FrameOptions { resolution: res },
                aovs,
            )
        };
        // Small frames: the motion alone decides, up to the widest window.
        let small = k([64, 64], &Aov::ALL);
        assert!(small > 8 && small <= MAX_WINDOW, "{small}");
        // 4K with every AOV: what the budget holds, and its films fit it.
        let big = k([3840, 2160], &Aov::ALL);
        let bytes = FrameImage::bytes_estimate(3840, 2160, &Aov::ALL);
        assert!(big >= 1 && big < small, "{big}");
        assert!(u64::from(2 * big + 1) * bytes <= FILM_BUDGET || big == 1);
        assert!(u64::from(2 * big + 3) * bytes > FILM_BUDGET);
        // The beauty alone at 4K costs far less: a wider window.
        assert!(k([3840, 2160], &[]) > big);
    }

    #[test]
    fn the_default_window_spans_half_the_picture_s_motion() {
        // A camera panning about its own centre so that the middle of the picture moves a tenth
        // of its width a frame (tan θ = 0.1 · 2 · tan(fov / 2), the box camera's 48.4° fov):
        // the window is the frames over which the scene moves half the width: ±3, since the
        // box's corners, off the centre, move faster than its middle (about a seventh of the
        // width a frame). An eighth of the width, the rule before 2026-12-22, gives ±1.
        use glam::{DAffine3, DVec3};
        let theta = (0.1f64 * 2.0 * (18.0f64 / 40.0)).atan();
        let mut desc = dolly_box(31, 0.0);
        let eye = DVec3::new(0.5, 0.5, 2.2);
        let keys = (0..31)
            .map(|i| {
                let phi = (i as f64 - 15.0) * theta;
                let target = eye + DVec3::new(phi.sin(), 0.0, -phi.cos());
                DAffine3::look_at_rh(eye, target, DVec3::Y).inverse()
            })
            .collect();
        desc.camera.as_mut().expect("a camera").transform = crate::scene::Animated::Sampled(keys);
        let k = window(desc);
        assert!((2..=5).contains(&k), "{k}");
    }

    #[test]
    fn the_default_window_renders_frame_by_frame_where_reuse_only_costs() {
        assert!(window(dolly_box(9, 0.6)) >= 1);
        assert!(window(ball_box(9, 0.5)) >= 1);
        // Glossy walls and block narrower than the reuse roughness: reused by every frame
        // (weighed by the whole path's density), so the pan takes a window; the same box all
        // of glass is a picture no other frame reuses: frame by frame.
        assert!(window(glossy_pan(9, 0.2)) >= 1);
        let mut glass = glossy_pan(9, 0.2);
        for m in &mut glass.materials {
            m.opacity = crate::scene::Input::Constant(0.0);
        }
        assert_eq!(window(glass), 0);
        // A light that only moves: the paths it ends are shifted. Where such lights carry
        // most of the light, the window spans the frames over which they turn by
        // `MOVING_LIGHT_TURN` seen from the scene: the box's light sliding 0.05 a frame across
        // its ceiling (0.04 rad a frame) gets ±1, sliding an eighth as fast the window of
        // moving geometry; where they carry little (the same static light beside it, nine
        // times as bright), that of moving geometry too. One whose intensity changes (the
        // paths it ends reused scaled) takes the window of a still world; one that goes dark,
        // or hides, renders frame by frame.
        assert_eq!(window(moving_light_box(9, 0.4)), 1);
        let slow = window(moving_light_box(9, 0.05));
        assert!((3..=4).contains(&slow), "{slow}");
        // A second light, /Lights/Fill: `light` nine times as bright.
        let nine_times = |light: &crate::scene::LightDesc| {
            let mut fill = light.clone();
            fill.path = "/Lights/Fill".into();
            let e = *fill.emission.at(0);
            fill.emission = crate::scene::Animated::Static(crate::scene::LightEmission {
                intensity: 9.0 * e.intensity,
                ..e
            });
            fill
        };
        let mut faint = moving_light_box(9, 0.4);
        let mut key = nine_times(&faint.lights[0]);
        key.transform = crate::scene::Animated::Static(*key.transform.at(0));
        faint.lights.push(key);
        let faint = window(faint);
        assert!((3..=4).contains(&faint), "{faint}");
        // The turn is weighed by each light's share: the fast light beside a slow one nine
        // times as bright takes the slow one's window. A light turning in place (0.1 rad a
        // frame about its own axis) turns as it lights: ±1.
        let mut pair = moving_light_box(9, 0.4);
        pair.lights
            .push(nine_times(&moving_light_box(9, 0.05).lights[0]));
        let pair = window(pair);
        assert!((3..=4).contains(&pair), "{pair}");
        let mut turning = moving_light_box(9, 0.0);
        for l in &mut turning.lights {
            let m = *l.transform.at(0);
            l.transform = crate::scene::Animated::Sampled(
                (0..9)
                    .map(|i| m * glam::DAffine3::from_rotation_y(0.1 * i as f64))
                    .collect(),
            );
        }
        assert_eq!(window(turning), 1);
        let dimmed = |to: f32| {
            let mut d = dolly_box(9, 0.6);
            for l in &mut d.lights {
                let e = *l.emission.at(0);
                l.emission = crate::scene::Animated::Sampled(
                    (0..9)
                        .map(|i| crate::scene::LightEmission {
                            intensity: e.intensity * (1.0 - (1.0 - to) * i as f32 / 8.0),
                            ..e
                        })
                        .collect(),
                );
            }
            d
        };
        assert_eq!(window(dimmed(0.6)), window(dolly_box(9, 0.6)));
        assert_eq!(window(dimmed(0.0)), 0);
        let mut hiding = dolly_box(9, 0.6);
        for l in &mut hiding.lights {
            l.visible = crate::scene::Animated::Sampled((0..9).map(|i| i < 6).collect());
        }
        assert_eq!(window(hiding), 0);
    }
}
