//! Path vertices and the densities BDPT's MIS weights are made of.
//!
//! Densities are kept in area measure (`pdf_fwd`: of sampling this vertex from the previous one
//! on its own subpath; `pdf_rev`: from the next one, as the other subpath would), except at
//! lights at infinity, whose "area" densities are solid-angle densities (Veach 1997 §10.2;
//! the structure follows pbrt-v3's `Vertex`).

use glam::Vec3;

use crate::geometry::Rgb;
use crate::material::Bsdf;
use crate::world::FrameScene;

/// What a vertex lies on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VertexKind {
    /// The lens.
    Camera,
    /// The start of a light subpath, a light sampled for an s = 1 connection, or (`light:
    /// None`) a camera ray that escaped to the lights at infinity.
    Light { light: Option<u32> },
    /// A mesh surface, or the shape of a light (then without a BSDF).
    Surface,
}

/// One vertex of a camera or light subpath.
#[derive(Clone, Debug)]
pub struct Vertex {
    pub kind: VertexKind,
    pub p: Vec3,
    /// Geometric normal, zero where there is no surface (lens, point lights, infinity).
    pub ng: Vec3,
    /// Shading normal (the BSDF frame's), zero where there is no surface.
    pub ns: Vec3,
    /// Path throughput up to and including this vertex.
    pub beta: Rgb,
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    pub delta: bool,
    pub bsdf: Option<Bsdf>,
    /// Direction toward the previous vertex on the subpath.
    pub wo: Vec3,
    /// The light this surface vertex emits as (emissive triangle or light shape).
    pub light: Option<u32>,
    /// Radiance the surface emits (used when `light` is set), by direction for one-sided lights.
    pub st: glam::Vec2,
    /// Index of the instance and triangle for surface vertices (first-hit records).
    pub instance: u32,
    pub prim: u32,
    /// The sample's time (the camera's pose depends on it).
    pub time: f32,
}

impl Vertex {
    pub fn camera(p: Vec3, beta: Rgb) -> Self {
        Self::endpoint(VertexKind::Camera, p, Vec3::ZERO, beta, 0.0)
    }

    pub fn endpoint(kind: VertexKind, p: Vec3, n: Vec3, beta: Rgb, pdf_fwd: f32) -> Self {
        Self {
            kind,
            p,
            ng: n,
            ns: n,
            beta,
            pdf_fwd,
            pdf_rev: 0.0,
            delta: false,
            bsdf: None,
            wo: Vec3::ZERO,
            light: None,
            st: glam::Vec2::ZERO,
            instance: u32::MAX,
            prim: u32::MAX,
            time: 0.0,
        }
    }

    pub fn on_surface(&self) -> bool {
        self.ng != Vec3::ZERO
    }

    /// True when another vertex can connect to this one.
    pub fn connectible(&self, frame: &FrameScene) -> bool {
        match self.kind {
            VertexKind::Camera => true,
            VertexKind::Light { light: Some(l) } => !frame.lights[l as usize].is_delta_direction(),
            VertexKind::Light { light: None } => false,
            VertexKind::Surface => self.bsdf.is_some_and(|b| b.has_non_delta()),
        }
    }

    /// True when the vertex emits: a light endpoint or an emitting surface.
    pub fn is_light(&self) -> bool {
        matches!(self.kind, VertexKind::Light { .. }) || self.light.is_some()
    }

    pub fn is_delta_light(&self, frame: &FrameScene) -> bool {
        match self.kind {
            VertexKind::Light { light: Some(l) } => frame.lights[l as usize].is_delta(),
            _ => false,
        }
    }

    pub fn is_infinite_light(&self, frame: &FrameScene) -> bool {
        match self.kind {
            VertexKind::Light { light: None } => true,
            VertexKind::Light { light: Some(l) } => frame.lights[l as usize].is_infinite(),
            _ => false,
        }
    }

    /// The BSDF toward `next` times the shading-normal correction for importance transport.
    pub fn f(&self, next: &Vertex, importance: bool) -> Rgb {
        let Some(bsdf) = &self.bsdf else {
            return Rgb::ZERO;
        };
        let wi = (next.p - self.p).normalize_or_zero();
        let f = bsdf.eval(self.wo, wi);
        if importance {
            f * shading_correction(bsdf, self.wo, wi)
        } else {
            f
        }
    }

    /// [`Vertex::f`] toward `other` for a connection from this surface vertex, reached from
    /// `prev` on its own subpath, and what the connection's MIS weights read of its BSDF
    /// ([`LinkEnd`]): the two directions, in the BSDF's frame, whose densities
    /// [`LinkEnd::pdfs`] gives. `None` for any other vertex (the weights then ask
    /// [`Vertex::pdf`]).
    pub fn link_end(
        &self,
        prev: Option<&Vertex>,
        other: &Vertex,
        importance: bool,
    ) -> (Rgb, Option<LinkEnd>) {
        let Some(bsdf) = &self.bsdf else {
            return (Rgb::ZERO, None);
        };
        if self.kind != VertexKind::Surface {
            return (self.f(other, importance), None);
        }
        let wi = (other.p - self.p).normalize_or_zero();
        let toward = bsdf.to_local_above(wi);
        // `Bsdf::eval` is the local value where both directions lie above the surface.
        let f = match (bsdf.to_local_above(self.wo), toward) {
            (Some(o), Some(i)) => bsdf.eval_local(o, i),
            _ => Rgb::ZERO,
        };
        let f = if importance {
            f * shading_correction(bsdf, self.wo, wi)
        } else {
            f
        };
        let back = prev.and_then(|p| bsdf.to_local_above((p.p - self.p).normalize_or_zero()));
        (f, Some(LinkEnd { toward, back }))
    }

    /// Converts a solid-angle density at this vertex toward `next` into `next`'s area measure.
    pub fn convert_density(&self, pdf: f32, next: &Vertex, frame: &FrameScene) -> f32 {
        if next.is_infinite_light(frame) {
            return pdf;
        }
        let w = next.p - self.p;
        let d2 = w.length_squared();
        if !(d2 > 0.0) {
            return 0.0;
        }
        let mut pdf = pdf / d2;
        if next.on_surface() {
            pdf *= next.ng.dot(w / d2.sqrt()).abs();
        }
        pdf
    }

    /// Area density of this vertex sampling `next`, having come from `prev`.
    pub fn pdf(&self, frame: &FrameScene, prev: Option<&Vertex>, next: &Vertex) -> f32 {
        if let VertexKind::Light { .. } = self.kind {
            return self.pdf_light(frame, next);
        }
        let wn = (next.p - self.p).normalize_or_zero();
        if wn == Vec3::ZERO {
            return 0.0;
        }
        let pdf = match self.kind {
            VertexKind::Camera => frame.camera.importance(self.p, wn, self.time).2,
            _ => {
                let (Some(bsdf), Some(prev)) = (&self.bsdf, prev) else {
                    return 0.0;
                };
                let wp = (prev.p - self.p).normalize_or_zero();
                bsdf.pdf(wp, wn)
            }
        };
        self.convert_density(pdf, next, frame)
    }

    /// Area density of a light subpath starting at this (light) vertex reaching `next`.
    pub fn pdf_light(&self, frame: &FrameScene, next: &Vertex) -> f32 {
        let w = next.p - self.p;
        let d2 = w.length_squared();
        if !(d2 > 0.0) {
            return 0.0;
        }
        let w = w / d2.sqrt();
        let mut pdf = if self.is_infinite_light(frame) {
            1.0 / (std::f32::consts::PI * frame.sphere.radius * frame.sphere.radius)
        } else {
            let Some(light) = self.light_index() else {
                return 0.0;
            };
            let (_, pdf_dir) =
                frame.lights[light as usize].pdf_emission(w, self.ng, &frame.sphere, self.time);
            pdf_dir / d2
        };
        if next.on_surface() {
            pdf *= next.ng.dot(w).abs();
        }
        pdf
    }

    /// Density of choosing this (light) vertex as a light subpath's origin, seen from `next`.
    pub fn pdf_light_origin(&self, frame: &FrameScene, next: &Vertex) -> f32 {
        let w = (next.p - self.p).normalize_or_zero();
        if w == Vec3::ZERO {
            return 0.0;
        }
        if self.is_infinite_light(frame) {
            return infinite_light_density(frame, -w);
        }
        let Some(light) = self.light_index() else {
            return 0.0;
        };
        let (pdf_pos, _) =
            frame.lights[light as usize].pdf_emission(w, self.ng, &frame.sphere, self.time);
        pdf_pos * frame.selector.pmf(light as usize)
    }

    /// The light this vertex is as a path's light end: a light's vertex (its shape, a point
    /// sampled on it, a light subpath's origin) or an emitting surface without a BSDF; `None`
    /// for the background and anything else. A light whose emission alone changes scales the
    /// paths that end here (`Bdpt::scaled_light_end`), and is the same place in every frame to
    /// the shift (`Bdpt::moved_vertex`).
    pub fn light_end(&self) -> Option<u32> {
        match self.kind {
            VertexKind::Light { light } => light,
            VertexKind::Surface if self.bsdf.is_none() => self.light,
            _ => None,
        }
    }

    fn light_index(&self) -> Option<u32> {
        match self.kind {
            VertexKind::Light { light } => light,
            _ => self.light,
        }
    }

    /// Radiance this vertex emits toward `toward`.
    pub fn le(&self, frame: &FrameScene, toward: &Vertex) -> Rgb {
        if !self.is_light() {
            return Rgb::ZERO;
        }
        let w = (toward.p - self.p).normalize_or_zero();
        if self.is_infinite_light(frame) {
            return frame.escaped(-w);
        }
        match self.light_index() {
            Some(l) => frame.lights[l as usize].radiance_at(self.ng, w, self.st),
            None => Rgb::ZERO,
        }
    }
}

/// One end of a connection (a surface vertex with a BSDF): the directions toward the other end
/// and back toward the vertex before it on its own subpath, in its BSDF's frame (`None` where
/// one lies below the geometric surface, or there is no vertex before). Made once with the
/// connection's value ([`Vertex::link_end`]) for the MIS weights, which need both densities.
#[derive(Clone, Copy, Debug)]
pub struct LinkEnd {
    toward: Option<Vec3>,
    back: Option<Vec3>,
}

impl LinkEnd {
    /// The solid-angle densities of `v`'s BSDF (this end's vertex) toward the other end having
    /// come from the vertex before, and toward the vertex before having come from the other
    /// end: the answers [`Vertex::pdf`] converts to area measure, bit for bit.
    pub fn pdfs(&self, v: &Vertex) -> (f32, f32) {
        v.bsdf
            .as_ref()
            .map_or((0.0, 0.0), |b| b.pdfs_local(self.back, self.toward))
    }

    /// The two directions exchanged (the tests' negative control).
    #[cfg(test)]
    pub fn swapped(self) -> Self {
        Self {
            toward: self.back,
            back: self.toward,
        }
    }
}

/// Solid-angle density of all lights at infinity together choosing direction `dir` (from the
/// scene toward the light), including their selection probabilities.
pub fn infinite_light_density(frame: &FrameScene, dir: Vec3) -> f32 {
    frame
        .infinite_lights
        .iter()
        .map(|&i| {
            frame.selector.pmf(i as usize)
                * frame.lights[i as usize].pdf_li(Vec3::ZERO, dir, Vec3::ZERO, Vec3::ZERO, 0.0)
        })
        .sum()
}

/// Largest value [`shading_correction`] may take.
pub const MAX_SHADING_CORRECTION: f32 = 10.0;

/// Veach's correction for shading normals under importance transport (1997, eq. 5.17): with
/// `wo` toward the light (the previous vertex of a light subpath) and `wi` the direction the
/// importance-carrying path continues in, |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|), so that with the
/// |wi·ns| of the scattering integral the light side's throughput carries |wo·ns| |wi·ng| / |wo·ng|
/// (the adjoint BSDF).
///
/// The factor grows without bound as `wo` grazes the geometric surface while the shading normal
/// still faces it (the silhouettes of coarse smooth-shaded meshes), where it makes fireflies
/// that the camera-side strategies never have. It is clamped at [`MAX_SHADING_CORRECTION`]:
/// the energy lost lies only where |wo·ns| > 10 |wo·ng| (wo within a few degrees of the
/// geometric tangent plane), and the MIS weights there favour the camera-side strategies anyway.
pub fn shading_correction(bsdf: &Bsdf, wo: Vec3, wi: Vec3) -> f32 {
    let num = wo.dot(bsdf.frame.n).abs() * wi.dot(bsdf.ng).abs();
    let den = wo.dot(bsdf.ng).abs() * wi.dot(bsdf.frame.n).abs();
    if den == 0.0 {
        0.0
    } else {
        (num / den).min(MAX_SHADING_CORRECTION)
    }
}
