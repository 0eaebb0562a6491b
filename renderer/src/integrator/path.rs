//! The reference path tracer: BSDF sampling plus next-event estimation at every vertex, the two
//! combined by multiple importance sampling (Veach 1997, ch. 9), Russian roulette on throughput.

use glam::{UVec2, Vec2, Vec3};

use super::{CAMERA_DIMENSIONS, RenderSettings, SampleOutput};
use crate::aov::LightParts;
use crate::camera::CameraRay;
use crate::geometry::Rgb;
use crate::material::Bsdf;
use crate::sampling::Sampler;
use crate::world::{FrameScene, Intersection};

/// Dimensions one bounce consumes.
const BOUNCE_DIMENSIONS: u32 = 5;

/// The camera ray of a sample: pixel jitter, lens, time (dimensions 0–2); also the lens sample
/// (another frame's camera is evaluated through the same lens position).
pub(crate) fn camera_ray(
    frame: &FrameScene,
    pixel: UVec2,
    sampler: &mut Sampler,
) -> (CameraRay, Vec2) {
    sampler.start_dimension(0);
    let jitter = sampler.next_2d();
    let lens = sampler.next_2d();
    let time = frame.camera.time(sampler.next_1d());
    let raster = Vec2::new(pixel.x as f32, pixel.y as f32) + jitter;
    (frame.camera.generate_ray(raster, lens, time), lens)
}

/// Russian roulette on a path whose throughput (relative to where it started, without glass's
/// radiance compression) is `throughput`: `None` ends the path, else the probability it
/// survived, to divide by. Paths that still carry all their energy always go on (pbrt-v4's
/// rule): a fixed minimum end probability would make light trapped by total internal
/// reflection, which loses nothing per bounce, survive many bounces only with weights growing
/// like 1/0.95^k — unbiased, but so heavy-tailed that renders come out visibly dark.
pub(crate) fn roulette(throughput: f32, u: f32) -> Option<f32> {
    if !(throughput < 1.0) {
        return Some(1.0);
    }
    let survival = throughput.max(0.0);
    (u < survival).then_some(survival)
}

/// MIS weight of a strategy with density `a` against one with density `b`.
fn weight(settings: &RenderSettings, a: f32, b: f32) -> f32 {
    if !(a > 0.0) {
        return 0.0;
    }
    1.0 / (1.0 + settings.mis_term(b / a))
}

/// The camera ray of the last sample, what it hit first and the BSDF there (toward the
/// camera), for the AOVs.
pub(crate) type FirstHitSlot<'s> = Option<(CameraRay, Option<Intersection<'s>>, Option<Bsdf>)>;

/// What a sample computes besides its radiance.
#[derive(Default)]
pub(crate) struct Extras<'x, 's> {
    /// Where to keep the camera ray and its hit (the AOVs' first hit, traced once).
    pub first_hit: Option<&'x mut FirstHitSlot<'s>>,
    /// Split the radiance into light components ([`SampleOutput::parts`]); else they stay 0.
    pub parts: bool,
}

/// One camera sample.
pub(crate) fn sample<'s>(
    frame: &FrameScene<'s>,
    settings: &RenderSettings,
    pixel: UVec2,
    sampler: &mut Sampler,
    extras: Extras<'_, 's>,
) -> SampleOutput {
    let (cam, _) = camera_ray(frame, pixel, sampler);
    let mut first_isect = None;
    let mut first_bsdf = None;
    let keep = extras.first_hit.is_some();
    let (radiance, hit, parts) = trace(
        frame,
        settings,
        cam.ray,
        sampler,
        keep.then_some((&mut first_isect, &mut first_bsdf)),
        extras.parts,
    );
    if let Some(slot) = extras.first_hit {
        *slot = Some((cam, first_isect, first_bsdf));
    }
    let exposure = frame.camera.exposure();
    SampleOutput {
        radiance: radiance * exposure,
        alpha: if hit { 1.0 } else { 0.0 },
        parts: parts.scaled(exposure),
    }
}

/// Radiance along a camera ray, and whether the ray hit anything; the light components when
/// `want_parts`, and the ray's first hit into `first` when given.
fn trace<'s>(
    frame: &FrameScene<'s>,
    settings: &RenderSettings,
    mut ray: crate::geometry::Ray,
    sampler: &mut Sampler,
    mut first: Option<(&mut Option<Intersection<'s>>, &mut Option<Bsdf>)>,
    want_parts: bool,
) -> (Rgb, bool, LightParts) {
    let mut hit_anything = false;
    let mut parts = LightParts::default();
    // The diffuse share of the first surface's BSDF along the path's first bounce.
    let mut share = Rgb::ZERO;
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    // Product of η² over the refractions so far: Russian roulette looks at `beta · eta_scale`,
    // the throughput without radiance's compression inside glass (which light leaving it undoes).
    let mut eta_scale = 1.0f32;
    // Density of the BSDF sample that produced `ray` (0 for camera rays: count emission fully).
    let mut prev_pdf = 0.0f32;
    let mut prev_p = ray.origin;
    for depth in 0..=settings.max_depth {
        sampler.start_dimension(CAMERA_DIMENSIONS + depth * BOUNCE_DIMENSIONS);
        let dir = ray.dir.normalize();
        let isect = frame.intersect(&ray);
        let first_bsdf = first.take().map(|(slot, bsdf)| {
            slot.clone_from(&isect);
            bsdf
        });
        let Some(isect) = isect else {
            // Lights at infinity.
            for &li in &frame.infinite_lights {
                let light = &frame.lights[li as usize];
                let le = light.radiance_escaping(dir);
                if le == Rgb::ZERO {
                    continue;
                }
                let w = if prev_pdf > 0.0 {
                    let pl = frame.selector.pmf(li as usize)
                        * light.pdf_li(prev_p, dir, Vec3::ZERO, Vec3::ZERO, ray.time);
                    weight(settings, prev_pdf, pl)
                } else {
                    1.0
                };
                l += beta * le * w;
                if want_parts {
                    parts.add(depth, share, beta * le * w);
                }
            }
            break;
        };
        if depth == 0 {
            hit_anything = true;
        }
        let (surface, light_hit) = match &isect {
            &Intersection::Light { light, p, n, .. } => (None, Some((light, p, n, Vec2::ZERO))),
            Intersection::Surface(s) => {
                let lh = s.light.map(|li| (li, s.p, s.ng, s.st));
                (Some(s), lh)
            }
        };
        // Emission reached by BSDF sampling (or seen directly).
        if let Some((li, p, n, st)) = light_hit {
            let light = &frame.lights[li as usize];
            let le = light.radiance_at(n, -dir, st);
            if le != Rgb::ZERO {
                let w = if prev_pdf > 0.0 {
                    let pl =
                        frame.selector.pmf(li as usize) * light.pdf_li(prev_p, dir, p, n, ray.time);
                    weight(settings, prev_pdf, pl)
                } else {
                    1.0
                };
                l += beta * le * w;
                if want_parts {
                    parts.add(depth, share, beta * le * w);
                }
            }
        }
        let Some(s) = surface else {
            break;
        };
        if depth == settings.max_depth {
            break;
        }
        let wo = -dir;
        let bsdf = s.bsdf(wo);
        if let Some(slot) = first_bsdf {
            *slot = Some(bsdf);
        }

        // Next-event estimation: one light chosen by power.
        // With one light the choice is made: its number would go unused.
        let u_light = if frame.lights.len() > 1 {
            sampler.next_1d()
        } else {
            sampler.skip_1d();
            0.0
        };
        let u_pos = sampler.next_2d();
        if let Some((li, pmf)) = frame.selector.sample(u_light) {
            let light = &frame.lights[li];
            if let Some(ls) = light.sample_li(s.p, u_pos, &frame.sphere, ray.time) {
                if ls.pdf > 0.0 && ls.li != Rgb::ZERO {
                    let (f, bsdf_pdf) = bsdf.eval_pdf(wo, ls.wi);
                    let f = f * bsdf.cos(ls.wi);
                    if f != Rgb::ZERO {
                        let shadow = if ls.dist.is_infinite() {
                            frame.spawn(s.p, s.ng, ls.wi, ray.time)
                        } else {
                            frame.segment(s.p, s.ng, ls.point, ls.normal, ray.time)
                        };
                        if frame.unoccluded(&shadow) {
                            let w = if ls.delta {
                                1.0
                            } else {
                                weight(settings, pmf * ls.pdf, bsdf_pdf)
                            };
                            let v = beta * f * ls.li * (w / (pmf * ls.pdf));
                            l += v;
                            if want_parts {
                                let nee_share = if depth == 0 {
                                    bsdf.diffuse_share(wo, ls.wi)
                                } else {
                                    share
                                };
                                parts.add(depth + 1, nee_share, v);
                            }
                        }
                    }
                }
            }
        }

        // Continue the path by sampling the BSDF.
        let u_lobe = if bsdf.picks_lobe() {
            sampler.next_1d()
        } else {
            sampler.skip_1d();
            0.0
        };
        let u_dir = sampler.next_2d();
        let Some(bs) = bsdf.sample(wo, u_lobe, u_dir) else {
            break;
        };
        if depth == 0 && want_parts {
            share = bsdf.diffuse_share(wo, bs.wi);
        }
        beta *= bs.f * (bsdf.cos(bs.wi) / bs.pdf);
        if !beta.is_finite() || beta == Rgb::ZERO {
            break;
        }
        eta_scale *= bs.eta * bs.eta;
        if depth + 1 >= settings.rr_depth {
            if let Some(survival) = roulette(beta.max_element() * eta_scale, sampler.next_1d()) {
                beta /= survival;
            } else {
                break;
            }
        }
        // After a delta event, a light the path reaches counts fully (NEE cannot sample it).
        prev_pdf = if bs.delta { 0.0 } else { bs.pdf };
        prev_p = s.p;
        ray = frame.spawn(s.p, s.ng, bs.wi, ray.time);
    }
    (l, hit_anything, parts)
}
