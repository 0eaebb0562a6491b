//! Generating the camera and light subpaths by random walks.

use glam::{UVec2, Vec3};

use super::Bdpt;
use super::vertex::{Vertex, VertexKind, infinite_light_density, shading_correction};
use crate::geometry::{Ray, Rgb};
use crate::integrator::CAMERA_DIMENSIONS;
use crate::sampling::Sampler;
use crate::world::Intersection;

/// Dimensions one bounce of a walk consumes.
pub(super) const BOUNCE_DIMENSIONS: u32 = 4;

impl<'a> Bdpt<'a> {
    /// First dimension of the light subpath.
    pub(super) fn light_dimension_base(&self) -> u32 {
        CAMERA_DIMENSIONS + BOUNCE_DIMENSIONS * (self.settings.max_depth + 1)
    }

    /// First dimension of the connection strategies.
    pub(super) fn connect_dimension_base(&self) -> u32 {
        self.light_dimension_base() + 5 + BOUNCE_DIMENSIONS * (self.settings.max_depth + 1)
    }

    /// Fills `self.camera` with the camera subpath of `pixel`; returns the sample's time and
    /// lens sample.
    pub(super) fn camera_subpath(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
    ) -> (f32, glam::Vec2) {
        // A new camera subpath: what its first vertex's BSDF answered for the last is stale.
        self.first_to_x2 = super::FirstToX2::default();
        let frame = self.frame;
        let (cam, u_lens) = crate::integrator::path::camera_ray(frame, pixel, sampler);
        let time = cam.ray.time;
        // The camera's exposure scales everything it sees: its importance, in effect.
        let exposure = Rgb::splat(frame.camera.exposure());
        let mut v0 = Vertex::camera(cam.lens, exposure);
        v0.time = time;
        // A camera light tracing cannot connect to (orthographic) is a delta endpoint: the
        // MIS weights leave out the strategy that would end at it.
        v0.delta = !frame.camera.connectible();
        self.camera.clear();
        self.camera.push(v0);
        let (_, _, pdf_dir) = frame.camera.importance(cam.lens, cam.ray.dir, time);
        let mut walk = std::mem::take(&mut self.camera);
        let mut first = self.first_hit.take();
        if let Some(f) = first.as_mut() {
            f.1 = None;
        }
        self.random_walk(
            &mut walk,
            cam.ray,
            exposure,
            pdf_dir,
            false,
            sampler,
            CAMERA_DIMENSIONS,
            first.as_mut().map(|f| &mut f.1),
        );
        if let Some(f) = first.as_mut() {
            f.0 = Some(cam);
        }
        self.first_hit = first;
        self.camera = walk;
        (time, u_lens)
    }

    /// Fills `self.light` with a light subpath at `time`.
    pub(super) fn light_subpath(&mut self, time: f32, sampler: &mut Sampler) {
        let frame = self.frame;
        self.light.clear();
        sampler.start_dimension(self.light_dimension_base());
        let u_light = sampler.next_1d();
        let u_pos = sampler.next_2d();
        let u_dir = sampler.next_2d();
        let Some((li, pmf)) = frame.selector.sample(u_light) else {
            return;
        };
        let light = &frame.lights[li];
        let Some(e) = light.sample_emission(u_pos, u_dir, &frame.sphere, time) else {
            return;
        };
        if !(e.pdf_pos > 0.0 && e.pdf_dir > 0.0) || e.le == Rgb::ZERO {
            return;
        }
        let mut v0 = Vertex::endpoint(
            VertexKind::Light {
                light: Some(li as u32),
            },
            e.origin,
            e.normal,
            e.le,
            e.pdf_pos * pmf,
        );
        v0.time = time;
        let cos = if e.normal == Vec3::ZERO {
            1.0
        } else {
            e.normal.dot(e.dir).abs()
        };
        let beta = e.le * (cos / (pmf * e.pdf_pos * e.pdf_dir));
        let infinite = light.is_infinite();
        let mut walk = std::mem::take(&mut self.light);
        walk.push(v0);
        // Emitters in the BVH (emissive triangles) must not hit themselves.
        let ray = if e.normal == Vec3::ZERO {
            Ray::new(e.origin, e.dir, f32::INFINITY, time)
        } else {
            frame.spawn(e.origin, e.normal, e.dir, time)
        };
        let base = self.light_dimension_base() + 5;
        self.random_walk(&mut walk, ray, beta, e.pdf_dir, true, sampler, base, None);
        if infinite {
            // Lights at infinity: the first surface's density is the origin's on the disk, and
            // the origin's is the directional density of all infinite lights.
            if walk.len() > 1 {
                walk[1].pdf_fwd = e.pdf_pos;
                if walk[1].on_surface() {
                    walk[1].pdf_fwd *= e.dir.dot(walk[1].ng).abs();
                }
            }
            walk[0].pdf_fwd = infinite_light_density(frame, -e.dir);
        }
        self.light = walk;
    }

    /// Extends `path` (holding its endpoint) from `ray`; `pdf` is the solid-angle density of
    /// `ray`'s direction. Light subpaths use importance transport.
    #[allow(clippy::too_many_arguments)]
    fn random_walk(
        &self,
        path: &mut Vec<Vertex>,
        mut ray: Ray,
        mut beta: Rgb,
        pdf: f32,
        importance: bool,
        sampler: &mut Sampler,
        base: u32,
        mut first: Option<&mut Option<Intersection<'a>>>,
    ) {
        let frame = self.frame;
        let max_vertices = self.settings.max_depth as usize + 1;
        let mut pdf_fwd = pdf;
        // Russian roulette looks at the throughput relative to the start's: a light path's
        // throughput is in the light's units, and whether it goes on must not depend on them.
        let reference = beta.max_element();
        let mut reference = if reference > 0.0 && reference.is_finite() {
            reference
        } else {
            1.0
        };
        let time = ray.time;
        let mut bounce = 0u32;
        while path.len() < max_vertices + usize::from(!importance) {
            sampler.start_dimension(base + bounce * BOUNCE_DIMENSIONS);
            let dir = ray.dir.normalize();
            let prev_index = path.len() - 1;
            let isect = frame.intersect(&ray);
            // The camera ray's hit, kept for the AOVs (no second trace of the same ray).
            if let Some(slot) = first.take() {
                slot.clone_from(&isect);
            }
            let Some(isect) = isect else {
                // Camera rays reach the lights at infinity.
                if !importance && !frame.infinite_lights.is_empty() {
                    let prev = &path[prev_index];
                    let mut v = Vertex::endpoint(
                        VertexKind::Light { light: None },
                        prev.p + dir,
                        Vec3::ZERO,
                        beta,
                        pdf_fwd,
                    );
                    v.time = time;
                    path.push(v);
                }
                break;
            };
            let mut v = match &isect {
                Intersection::Light { light, p, n, .. } => {
                    if importance {
                        // Light subpaths end where they hit a light's shape.
                        break;
                    }
                    let mut v = Vertex::endpoint(VertexKind::Surface, *p, *n, beta, 0.0);
                    v.light = Some(*light);
                    v
                }
                Intersection::Surface(s) => {
                    let mut v = Vertex::endpoint(VertexKind::Surface, s.p, s.ng, beta, 0.0);
                    let bsdf = s.bsdf(-dir);
                    // The wound geometric normal: one-sided emitters emit on its side, and
                    // every other use of `ng` ignores its sign.
                    v.ng = s.ng;
                    v.ns = bsdf.frame.n;
                    v.bsdf = Some(bsdf);
                    v.light = s.light;
                    v.st = s.st;
                    v.instance = s.instance;
                    v.prim = s.prim;
                    v
                }
            };
            v.wo = -dir;
            v.time = time;
            v.pdf_fwd = path[prev_index].convert_density(pdf_fwd, &v, frame);
            path.push(v);
            let last = path.len() - 1;
            if path.len() >= max_vertices + usize::from(!importance) {
                break;
            }
            let Some(bsdf) = path[last].bsdf else {
                break;
            };
            let wo = -dir;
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
            // A delta event has no density another strategy could match (Veach §10.3.5).
            pdf_fwd = if bs.delta { 0.0 } else { bs.pdf };
            path[last].delta = bs.delta;
            beta *= bs.f * (bsdf.cos(bs.wi) / bs.pdf);
            if importance {
                // The adjoint BSDF: shading normals, and no radiance compression on refraction.
                beta *= shading_correction(&bsdf, wo, bs.wi) * bs.eta * bs.eta;
            }
            if !beta.is_finite() || beta == Rgb::ZERO {
                break;
            }
            if !importance {
                // Radiance is compressed by 1/η² inside glass and restored leaving it: the
                // roulette compares against a reference scaled alike (see `path`).
                reference /= bs.eta * bs.eta;
            }
            let pdf_rev = if bs.delta { 0.0 } else { bsdf.pdf(bs.wi, wo) };
            let rev = path[last].convert_density(pdf_rev, &path[last - 1], frame);
            path[last - 1].pdf_rev = rev;
            bounce += 1;
            if bounce >= self.settings.rr_depth {
                let u = sampler.next_1d();
                match crate::integrator::path::roulette(beta.max_element() / reference, u) {
                    Some(survival) => beta /= survival,
                    None => break,
                }
            }
            let p = path[last].p;
            ray = frame.spawn(p, bsdf.ng, bs.wi, time);
        }
    }
}
