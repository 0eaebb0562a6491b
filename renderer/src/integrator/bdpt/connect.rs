//! Evaluating one (s, t) strategy: joining the first s light vertices to the first t camera
//! vertices (Veach 1997 §10.2; pbrt-v3 `ConnectBDPT`).

use glam::{Vec2, Vec3};

use super::Bdpt;
use super::mis::{Ends, MisParts};
use super::vertex::{Vertex, VertexKind};
use crate::geometry::Rgb;
use crate::sampling::Sampler;

/// A strategy's MIS-weighted contribution, and where it lands when it is not the sample's own
/// pixel (t = 1: light tracing onto the film).
pub(super) struct Contribution {
    pub value: Rgb,
    /// In reuse mode: the contribution weighted without the light-tracing term, and the parts
    /// of its weight (see [`super::mis::MisParts`]); a record stores these.
    pub inner: Rgb,
    pub mis: MisParts,
    pub raster: Option<Vec2>,
    /// The connected vertex of an s = 1 or t = 1 strategy.
    pub sampled: Option<Vertex>,
    /// In reuse mode: the connection's segment is blocked in this frame only by something
    /// that changes over the shot ([`Bdpt::with_blocked_kept`]). `value` is
    /// then 0 (the frame's own estimate) and `inner` the path's as if clear, for the frames of
    /// the window that find it clear.
    pub blocked: bool,
}

impl Bdpt<'_> {
    pub(super) fn connect(
        &self,
        s: usize,
        t: usize,
        time: f32,
        sampler: &mut Sampler,
    ) -> Contribution {
        let frame = self.frame;
        let none = Contribution {
            value: Rgb::ZERO,
            inner: Rgb::ZERO,
            mis: MisParts::default(),
            raster: None,
            sampled: None,
            blocked: false,
        };
        // Where a blocked connection is kept for the frames that find it clear: a path the
        // same in every frame, blocked by nothing that never changes. (Never by whether this
        // frame's window holds still, which a chunk's handle may judge otherwise than the
        // whole range: what a record holds depends on the path alone.)
        let keeps_blocked = |ray: &crate::geometry::Ray, sampled: Option<&Vertex>| {
            self.reuse
                && self
                    .keeps_blocked
                    .is_some_and(|stable| stable.unoccluded(ray))
                && self.path_is_stable(s, t, sampled)
        };
        let mut blocked = false;
        if t > 1 && s != 0 && self.camera[t - 1].kind == (VertexKind::Light { light: None }) {
            return none;
        }
        let mut sampled = None;
        let mut raster = None;
        let mut ends = Ends::default();
        let l = if s == 0 {
            // The camera subpath reached a light on its own.
            let pt = &self.camera[t - 1];
            if pt.is_light() {
                pt.le(frame, &self.camera[t - 2]) * pt.beta
            } else {
                Rgb::ZERO
            }
        } else if t == 1 {
            // Light tracing: connect a light vertex to a point on the lens.
            let qs = &self.light[s - 1];
            if !qs.connectible(frame) || qs.bsdf.is_none() {
                return none;
            }
            sampler.start_dimension(
                self.connect_dimension_base() + 3 * (self.settings.max_depth + 3) + 2 * s as u32,
            );
            let u = sampler.next_2d();
            let Some(c) = frame.camera.connect(qs.p, u, time) else {
                return none;
            };
            let mut v = Vertex::camera(
                c.lens_point,
                Rgb::splat(c.importance / c.pdf * frame.camera.exposure()),
            );
            v.ng = c.forward;
            v.ns = c.forward;
            v.time = time;
            let (f, end) = qs.link_end(s.checked_sub(2).map(|i| &self.light[i]), &v, true);
            ends.q = end;
            let mut l = qs.beta * f * v.beta;
            if qs.on_surface() {
                l *= c.wi.dot(qs.ns).abs();
            }
            if l != Rgb::ZERO {
                // Up to the near plane, where camera rays start: what clipping removes from
                // the camera's view does not block light tracing either.
                let ray = frame.segment(qs.p, qs.ng, c.near_point, Vec3::ZERO, time);
                if !frame.unoccluded(&ray) {
                    l = Rgb::ZERO;
                }
            }
            raster = Some(c.raster);
            sampled = Some(v);
            l
        } else if s == 1 {
            // Next-event estimation: sample a point on a light.
            let pt = &self.camera[t - 1];
            if !pt.connectible(frame) {
                return none;
            }
            sampler.start_dimension(self.connect_dimension_base() + 3 * t as u32);
            let u_light = if frame.lights.len() > 1 {
                sampler.next_1d()
            } else {
                sampler.skip_1d();
                0.0
            };
            let u = sampler.next_2d();
            let Some((li, pmf)) = frame.selector.sample(u_light) else {
                return none;
            };
            let light = &frame.lights[li];
            let Some(ls) = light.sample_li(pt.p, u, &frame.sphere, time) else {
                return none;
            };
            if !(ls.pdf > 0.0) || ls.li == Rgb::ZERO {
                return none;
            }
            let mut v = Vertex::endpoint(
                VertexKind::Light {
                    light: Some(li as u32),
                },
                ls.point,
                ls.normal,
                ls.li / (ls.pdf * pmf),
                0.0,
            );
            v.time = time;
            v.pdf_fwd = v.pdf_light_origin(frame, pt);
            let (f, end) = pt.link_end(Some(&self.camera[t - 2]), &v, false);
            ends.p = end;
            let mut l = pt.beta * f * v.beta;
            if pt.on_surface() {
                l *= ls.wi.dot(pt.ns).abs();
            }
            if l != Rgb::ZERO {
                let ray = if ls.dist.is_infinite() {
                    frame.spawn(pt.p, pt.ng, ls.wi, time)
                } else {
                    frame.segment(pt.p, pt.ng, ls.point, ls.normal, time)
                };
                if !frame.unoccluded(&ray) {
                    if keeps_blocked(&ray, Some(&v)) {
                        blocked = true;
                    } else {
                        l = Rgb::ZERO;
                    }
                }
            }
            sampled = Some(v);
            l
        } else {
            // Join two surface vertices.
            let qs = &self.light[s - 1];
            let pt = &self.camera[t - 1];
            if !(qs.connectible(frame) && pt.connectible(frame)) {
                return none;
            }
            let (fq, end_q) = qs.link_end(Some(&self.light[s - 2]), pt, true);
            let (fp, end_p) = pt.link_end(Some(&self.camera[t - 2]), qs, false);
            ends = Ends { q: end_q, p: end_p };
            let mut l = qs.beta * fq * fp * pt.beta;
            if l != Rgb::ZERO {
                let d = qs.p - pt.p;
                let d2 = d.length_squared();
                let dn = d / d2.sqrt();
                let mut g = 1.0 / d2;
                if qs.on_surface() {
                    g *= qs.ns.dot(dn).abs();
                }
                if pt.on_surface() {
                    g *= pt.ns.dot(dn).abs();
                }
                l *= g;
                if l != Rgb::ZERO {
                    let ray = frame.segment(pt.p, pt.ng, qs.p, qs.ng, time);
                    if !frame.unoccluded(&ray) {
                        if keeps_blocked(&ray, None) {
                            blocked = true;
                        } else {
                            l = Rgb::ZERO;
                        }
                    }
                }
            }
            l
        };
        if l == Rgb::ZERO || !l.is_finite() {
            return none;
        }
        let mis = self.mis_parts_of(&self.camera, &self.light, s, t, sampled.as_ref(), ends);
        let w = mis.own_weight();
        Contribution {
            value: if blocked { Rgb::ZERO } else { l * w },
            inner: if self.reuse {
                l * mis.inner_weight()
            } else {
                l * w
            },
            mis,
            raster,
            sampled,
            blocked,
        }
    }
}
