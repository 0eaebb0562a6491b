//! Bidirectional path tracing (Veach 1997, ch. 10).
//!
//! Each camera sample traces a camera subpath and a light subpath ([`walk`]) and evaluates every
//! strategy (s, t) that joins s light vertices to t camera vertices ([`connect`]): s = 0 counts
//! camera paths that reach a light, s = 1 samples a light point from a camera vertex, t = 1
//! connects light vertices to the lens and splats the result onto the film, and the rest join two
//! surface vertices. Each contribution is weighted by [`mis`] (balance or power heuristic), and
//! Russian roulette ends long subpaths.
//!
//! For the multi-frame pass, a sample can also report its **first eye vertex**
//! ([`FirstVertexRecord`]): the point, the direction toward the camera, and for every strategy
//! through it the direction it continues in and the contribution with the first BSDF factored
//! out, so another frame's camera can re-evaluate exactly the view-dependent part.

mod connect;
mod mis;
#[cfg(test)]
mod mis_sum;
mod vertex;
mod walk;

use glam::{UVec2, Vec3};

pub use vertex::{Vertex, VertexKind};

use super::{RenderSettings, SampleOutput, TileContext};
use crate::geometry::Rgb;
use crate::sampling::Sampler;
use crate::world::FrameScene;

/// The first surface a camera sample hit and what reached the camera through it.
#[derive(Clone, Debug, Default)]
pub struct FirstVertexRecord {
    pub p: Vec3,
    pub ng: Vec3,
    pub ns: Vec3,
    /// Unit direction from the point toward the camera.
    pub wo: Vec3,
    pub instance: u32,
    pub prim: u32,
    /// The first vertex's BSDF (placed for `wo`): what another camera re-evaluates.
    pub bsdf: Option<crate::material::Bsdf>,
    /// Emission of the first vertex itself toward the camera (strategy s = 0, t = 2), weighted.
    pub emitted: Rgb,
    /// For each other strategy through the vertex: the direction the path continues in, and the
    /// weighted contribution divided by the first vertex's BSDF for (wo, wi). The sample's
    /// camera-pixel estimate is `emitted + Σ f(wo, wi) · rest`.
    pub connections: Vec<(Vec3, Rgb)>,
    /// False when the camera ray hit nothing (or only a light's shape), or when the first
    /// vertex scattered by a delta event (glass), which no other camera can re-evaluate.
    pub valid: bool,
}

/// A per-thread BDPT tracer: the frame, the settings and reused subpath buffers.
pub struct Bdpt<'a> {
    frame: &'a FrameScene<'a>,
    settings: &'a RenderSettings,
    camera: Vec<Vertex>,
    light: Vec<Vertex>,
}

impl<'a> Bdpt<'a> {
    pub fn new(frame: &'a FrameScene<'a>, settings: &'a RenderSettings) -> Self {
        let n = settings.max_depth as usize + 2;
        Self {
            frame,
            settings,
            camera: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
        }
    }

    /// One camera sample of `pixel`: its estimate for the pixel; light-tracing splats go to
    /// `ctx`. With `record`, the first eye vertex's data is written there too.
    pub(crate) fn sample(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
        ctx: &mut TileContext,
        mut record: Option<&mut FirstVertexRecord>,
    ) -> SampleOutput {
        let time = self.camera_subpath(pixel, sampler);
        self.light_subpath(time, sampler);
        if let Some(r) = record.as_deref_mut() {
            *r = FirstVertexRecord::default();
            // A first vertex that scattered by a delta event (glass) has no BSDF value another
            // camera could re-evaluate: its record is not valid.
            if let Some(v) = self.camera.get(1) {
                if v.bsdf.is_some() && !v.delta {
                    r.p = v.p;
                    r.ng = v.ng;
                    r.ns = v.ns;
                    r.wo = v.wo;
                    r.instance = v.instance;
                    r.prim = v.prim;
                    r.bsdf = v.bsdf;
                    r.valid = true;
                }
            }
        }
        let mut l = Rgb::ZERO;
        let mut parts = crate::aov::LightParts::default();
        let wants_parts = ctx.part_splats.is_some();
        for (s, t) in self.strategies() {
            let c = self.connect(s, t, time, sampler);
            if c.value == Rgb::ZERO {
                continue;
            }
            ctx.strategy(s as u32, t as u32, pixel, c.raster, c.value);
            if t == 1 {
                if let Some(r) = c.raster {
                    ctx.splat(r, c.value);
                    if wants_parts {
                        // The light vertex the lens sees is the first surface.
                        let qs = &self.light[s - 1];
                        let share = match (&qs.bsdf, &c.sampled) {
                            (Some(b), Some(cam)) => {
                                b.diffuse_share(qs.wo, (cam.p - qs.p).normalize_or_zero())
                            }
                            _ => Rgb::ZERO,
                        };
                        let mut p = crate::aov::LightParts::default();
                        p.add(s as u32 - 1, share, c.value);
                        ctx.splat_parts(r, p);
                    }
                }
                continue;
            }
            l += c.value;
            if wants_parts {
                let share = self
                    .next_after_first(s, t, c.sampled.as_ref())
                    .and_then(|next| {
                        let first = &self.camera[1];
                        first.bsdf.map(|b| {
                            b.diffuse_share(first.wo, (next.p - first.p).normalize_or_zero())
                        })
                    })
                    .unwrap_or(Rgb::ZERO);
                parts.add((s + t - 2) as u32, share, c.value);
            }
            if let Some(r) = record.as_deref_mut().filter(|r| r.valid) {
                self.record_connection(r, s, t, c.sampled.as_ref(), c.value);
            }
        }
        let hit = self
            .camera
            .get(1)
            .is_some_and(|v| v.kind != (VertexKind::Light { light: None }));
        SampleOutput {
            radiance: l,
            alpha: if hit { 1.0 } else { 0.0 },
            parts,
        }
    }

    /// Every strategy (s, t) the current subpaths allow, within the depth limit. Next-event
    /// estimation (s = 1) samples its own light point: it is offered even when the light
    /// subpath found nothing to start from (an emitter's black texel or cut-out hole), or the
    /// MIS weights of the other strategies would miss it.
    fn strategies(&self) -> impl Iterator<Item = (usize, usize)> + use<> {
        let max = self.settings.max_depth as usize;
        let (lights, cameras) = (self.light.len().max(1), self.camera.len());
        (1..=cameras)
            .flat_map(move |t| (0..=lights).map(move |s| (s, t)))
            .filter(move |&(s, t)| !(s == 1 && t == 1) && s + t >= 2 && s + t - 2 <= max)
    }

    /// The vertex a strategy's path continues to after the first eye vertex.
    fn next_after_first<'v>(
        &'v self,
        s: usize,
        t: usize,
        sampled: Option<&'v Vertex>,
    ) -> Option<&'v Vertex> {
        if t >= 3 {
            Some(&self.camera[2])
        } else if s == 1 {
            sampled
        } else if s >= 2 {
            Some(&self.light[s - 1])
        } else {
            None
        }
    }

    /// Splits a contribution through the first eye vertex into its BSDF factor and the rest.
    fn record_connection(
        &self,
        r: &mut FirstVertexRecord,
        s: usize,
        t: usize,
        sampled: Option<&Vertex>,
        value: Rgb,
    ) {
        let first = &self.camera[1];
        let next = self.next_after_first(s, t, sampled);
        let Some(next) = next else {
            r.emitted += value;
            return;
        };
        let f = first.f(next, false);
        let div = |a: f32, b: f32| if b > 0.0 { a / b } else { 0.0 };
        let rest = Rgb::new(div(value.x, f.x), div(value.y, f.y), div(value.z, f.z));
        let wi = (next.p - first.p).normalize_or_zero();
        r.connections.push((wi, rest));
    }

    /// [`Bdpt::sample`] for callers outside the driver (tests, the multi-frame pass): splats
    /// are returned as (pixel index, value) pairs.
    pub fn sample_with_record(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
        record: &mut FirstVertexRecord,
    ) -> (Rgb, Vec<(u32, Rgb)>) {
        let [w, h] = self.frame.camera.resolution();
        let mut film = crate::film::TileFilm::new(UVec2::ZERO, UVec2::new(w, h));
        let mut ctx = TileContext {
            film: &mut film,
            strategies: None,
            width: w,
            height: h,
            part_splats: None,
        };
        let out = self.sample(pixel, sampler, &mut ctx, Some(record));
        (out.radiance, film.splats)
    }
}
