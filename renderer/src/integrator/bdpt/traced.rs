//! Light tracing onto every lens of a window: caustics reused across frames.
//!
//! Light tracing onto the lens (t = 1) is the one strategy that finds a caustic, light a delta
//! surface (glass, a mirror) focuses onto one the camera sees: the camera side cannot connect
//! through the delta scattering. In the pass each frame's camera-side strategies are reused by
//! every frame of the window, and light tracing onto the own lens is not: there, a caustic's
//! noise stays frame by frame's. So in reuse mode a light subpath's vertex y reached by a delta
//! scattering at the surface before it, on a path the same in every frame (y, the vertices
//! before it and the light unchanged over the shot), at a point the window's cameras would
//! reuse as a first vertex (a BSDF any view can re-evaluate), is kept ([`Traced`]) and
//! connected to the lens of every frame of the source's window (`temporal::tracing`, which
//! also shares the weight between the frames that trace the same subpath). Its MIS weight at
//! a camera is the one light tracing onto that lens has in its own frame, the camera side
//! counted the window's frames over ([`LightTracing::tracing_weight`]), so the camera side's
//! weights are unchanged. Other light vertices (most: on diffuse paths the camera side takes
//! nearly all of the weight there, and connecting each to every lens of the window cost a
//! third more time on the bench's glossy pan for 6 % less variance) keep light tracing onto
//! their own lens.

use glam::{Vec2, Vec3};

use super::Bdpt;
use super::mis::LightTracing;
use super::record::FirstVertexReuse;
use super::vertex::{Vertex, VertexKind};
use crate::camera::Camera;
use crate::geometry::{Ray, Rgb};
use crate::sampling::Sampler;
use crate::world::FrameScene;

/// A light subpath's vertex y to be connected to the lens of every frame of the window.
#[derive(Clone, Debug)]
pub struct Traced {
    /// y as the light subpath reached it (its throughput, BSDF and incoming direction).
    pub vertex: Vertex,
    /// The lens sample and time of the connection (each camera is evaluated at these).
    pub u_lens: Vec2,
    pub time: f32,
    /// Light-subpath segments before y (`Record::light_chain[..chain]`).
    pub chain: u8,
    /// Unit direction from y toward the vertex before it, from their positions (as the MIS
    /// weights take directions, not the walk's ray from an offset origin).
    pub before: Vec3,
    /// The other strategies' terms relative to light tracing's, the camera's part taken out:
    /// a camera with area density p of y whose view direction gives y's BSDF density `pdf`
    /// toward the vertex before it, its camera side counted m times, weights light tracing
    /// 1 / (1 + term(m · p) · (at + beyond · term(pdf))) ([`LightTracing::tracing_weight`],
    /// the complement of the factor the camera side takes for the same path). (`at`, strategy
    /// (s − 1, 2)'s term, is 0 for a caustic: the vertex before y is a delta scattering.)
    pub tracing: LightTracing,
}

/// y seen through one camera.
pub struct TracedView {
    pub raster: Vec2,
    /// What reaches that camera's film, unweighted (throughput, BSDF, cosine, importance over
    /// the lens density, exposure).
    pub value: Rgb,
    /// Light tracing's MIS weight at that camera.
    pub weight: f32,
    /// The segment from y to the lens (to the near plane), as the own frame's connection
    /// builds it.
    pub segment: Ray,
    /// Unit direction from y toward the lens point.
    pub wi: Vec3,
}

impl Traced {
    /// y connected to `camera`'s lens at the entry's lens sample; `None` where that camera does
    /// not see y or nothing reaches it. `frame`: the source's (it builds the segment);
    /// `multiplicity`: the frames whose samples the camera's frame reuses at y (its window's:
    /// [`LightTracing::factor`]), `power`: the power heuristic (else balance).
    pub fn onto(
        &self,
        camera: &Camera,
        frame: &FrameScene,
        (multiplicity, power): (f32, bool),
    ) -> Option<TracedView> {
        let y = &self.vertex;
        let bsdf = y.bsdf.as_ref()?;
        let c = camera.connect(y.p, self.u_lens, self.time)?;
        // The camera's area density of y, as the camera side's splat counts it
        // (`temporal::reuse`), and y's BSDF density toward the vertex before it from there.
        let density = c.pdf_dir * y.ng.dot(c.wi).abs() / (c.dist * c.dist);
        let pdf = bsdf.pdf(c.wi, self.before);
        let weight = self
            .tracing
            .tracing_weight(density, pdf, multiplicity, power);
        if !(weight > 0.0) {
            return None;
        }
        let mut lens = Vertex::camera(
            c.lens_point,
            Rgb::splat(c.importance / c.pdf * camera.exposure()),
        );
        lens.ng = c.forward;
        lens.ns = c.forward;
        lens.time = self.time;
        let mut value = y.beta * y.f(&lens, true) * lens.beta;
        if y.on_surface() {
            value *= c.wi.dot(y.ns).abs();
        }
        if !(value.max_element() > 0.0) || !value.is_finite() {
            return None;
        }
        Some(TracedView {
            raster: c.raster,
            value,
            weight,
            segment: frame.segment(y.p, y.ng, c.near_point, Vec3::ZERO, self.time),
            wi: c.wi,
        })
    }
}

impl Bdpt<'_> {
    /// True when strategy (s, 1) goes to every lens of the window ([`Traced`]): a tracer told
    /// so ([`Bdpt::with_traced_window`]), a caustic (y reached by a delta scattering at the
    /// surface before it), y connectible, on a path the same in every frame, and reused as a
    /// first vertex by any view. A function of the light subpath alone. (A light subpath from
    /// a light at infinity is stable exactly when a camera path that escapes is: the lights at
    /// infinity count as one class, `Bdpt::stable_vertex`.)
    pub(super) fn traces_onto_window(&self, s: usize) -> bool {
        if !self.traced_window || s < 3 {
            return false;
        }
        let (Some(y), Some(before)) = (self.light.get(s - 1), self.light.get(s - 2)) else {
            return false;
        };
        before.kind == VertexKind::Surface
            && before.delta
            && y.bsdf.is_some()
            && y.connectible(self.frame)
            && self.first_vertex_reuse(y) == FirstVertexReuse::AnyView
            && self.path_is_stable(s, 1, None)
    }

    /// Strategy (s, 1)'s vertex kept for the window's lenses, its lens sample drawn from the
    /// dimensions light tracing onto the own lens draws it from.
    pub(super) fn traced(&self, s: usize, time: f32, sampler: &mut Sampler) -> Traced {
        sampler.start_dimension(
            self.connect_dimension_base() + 3 * (self.settings.max_depth + 3) + 2 * s as u32,
        );
        let (y, before) = (&self.light[s - 1], &self.light[s - 2]);
        Traced {
            vertex: y.clone(),
            u_lens: sampler.next_2d(),
            time,
            chain: (s - 1) as u8,
            before: (before.p - y.p).normalize_or_zero(),
            tracing: self.traced_terms(s),
        }
    }
}
