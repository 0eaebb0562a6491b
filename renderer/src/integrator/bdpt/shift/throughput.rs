//! The parts of a strategy's estimate and MIS weight that moving one vertex changes.

use super::{Path, light_of};
use crate::geometry::Rgb;
use crate::integrator::bdpt::Bdpt;
use crate::integrator::bdpt::vertex::{Vertex, VertexKind};

impl Bdpt<'_> {
    /// Recomputes, in the moved copy, the stored densities the MIS weights read that B's
    /// move (or h's view of x1) changes: B's own and those of the two vertices each side of
    /// it on its subpath, as the walks would have stored them. Returns the product of the
    /// recomputed forward densities (the frame's density of sampling the moved part of the
    /// path, but for what every frame shares), `None` where one is 0 (the frame cannot
    /// produce the path).
    pub(super) fn redo_densities(
        &self,
        cam: &mut [Vertex],
        light: &mut [Vertex],
        sampled: &mut Option<Vertex>,
        path: &Path,
        k: usize,
    ) -> Option<f64> {
        let frame = self.frame;
        let (s, t) = (path.s, path.t);
        let mut density = 1.0f64;
        let mut forward = |pdf: f32| {
            density *= f64::from(pdf);
            (pdf > 0.0).then_some(())
        };
        // Camera subpath: pdf_fwd of i from i − 1 (having come from i − 2), pdf_rev of i
        // from i + 1 (having come from i + 2); x1's BSDF density toward z_2 always (h's view).
        if t >= 3 {
            for i in 2..t {
                if i == 2 || (i >= k && i <= k + 2) {
                    let pdf = cam[i - 1].pdf(frame, Some(&cam[i - 2]), &cam[i]);
                    forward(pdf)?;
                    cam[i].pdf_fwd = pdf;
                }
            }
            for i in 1..t.saturating_sub(2) {
                if i + 2 >= k && i <= k {
                    cam[i].pdf_rev = cam[i + 1].pdf(frame, Some(&cam[i + 2]), &cam[i]);
                }
            }
        }
        // Light subpath index a is z_{s+t−1−a}; B's index there:
        if let Some(a) = (s + t - 1).checked_sub(k).filter(|&a| s >= 2 && a < s) {
            for i in a.max(1)..s.min(a + 3) {
                let pdf = if i == 1 {
                    light[0].pdf_light(frame, &light[1])
                } else {
                    light[i - 1].pdf(frame, Some(&light[i - 2]), &light[i])
                };
                forward(pdf)?;
                light[i].pdf_fwd = pdf;
            }
            for i in a.saturating_sub(2)..s.saturating_sub(2).min(a + 1) {
                light[i].pdf_rev = light[i + 1].pdf(frame, Some(&light[i + 2]), &light[i]);
            }
        }
        // The light point a connection samples: from B (k + 1 = t), or B itself (k = t).
        if s == 1 && (k + 1 == t || k == t) {
            if let Some(y) = sampled.as_mut() {
                y.pdf_fwd = y.pdf_light_origin(frame, &cam[t - 1]);
                // A point light's position has no density: the same in every frame.
                if !y.is_delta_light(frame) {
                    forward(y.pdf_fwd)?;
                }
            }
        }
        Some(density)
    }

    /// The product of the factors of strategy (s, t)'s estimate that vertex k touches: the
    /// BSDFs (or emission) at k − 1, k, k + 1 (not x1's, which the splat evaluates for each
    /// camera) and the two segments at k past x1, each as the walks and the connection count it
    /// (a sampled segment: the sender's cosine, the receiver's area conversion of the kept
    /// density; the connection: both cosines over the squared distance).
    pub(super) fn local_throughput(&self, path: &Path, k: usize) -> Rgb {
        let frame = self.frame;
        let n = path.last();
        let (s, t) = (path.s, path.t);
        let z = |i: usize| path.z(i).expect("a vertex of the path");
        let mut f = Rgb::ONE;
        for i in (k - 1)..=(k + 1).min(n) {
            if i < 2 {
                continue;
            }
            let v = z(i);
            f *= if i < t {
                if s == 0 && i == t - 1 {
                    v.le(frame, z(i - 1))
                } else {
                    v.f(z(i + 1), false)
                }
            } else if i == n {
                match light_of(frame, v) {
                    // A delta direction's radiance, whatever the distance, sampled from the
                    // vertex before it or the origin of the light subpath (no direction
                    // escaping toward it finds it: `le` would read none).
                    Some(l) if l.is_delta_direction() => l.radiance,
                    // A point light's radiance at the point it lights, 1/d² included (from
                    // the vertex, which a moved copy places where the light is in its frame).
                    Some(l) if s == 1 && l.is_delta() => {
                        let d2 = (v.p - z(i - 1).p).length_squared();
                        if d2 > 0.0 { l.radiance / d2 } else { Rgb::ZERO }
                    }
                    _ => v.le(frame, z(i - 1)),
                }
            } else {
                v.f(z(i - 1), true)
            };
        }
        // (Not the lens's segment to x1, where x1 moves: the splat's view of it.)
        for i in [k - 1, k].into_iter().filter(|&i| i >= 1 && i < n) {
            let (a, b) = (z(i), z(i + 1));
            let d = b.p - a.p;
            let d2 = d.length_squared();
            let w = d / d2.sqrt();
            let g = if i + 1 < t {
                // Sampled from a by the camera walk.
                if b.kind == (VertexKind::Light { light: None }) {
                    a.ns.dot(w).abs()
                } else {
                    a.ns.dot(w).abs() * b.ng.dot(w).abs() / d2
                }
            } else if i + 1 == t {
                // The connection.
                if s == 1 {
                    match light_of(frame, b) {
                        Some(l) if l.is_infinite() || l.is_delta() => a.ns.dot(w).abs(),
                        _ => a.ns.dot(w).abs() * b.ng.dot(w).abs() / d2,
                    }
                } else {
                    a.ns.dot(w).abs() * b.ns.dot(w).abs() / d2
                }
            } else if i + 1 == n {
                // Sampled from the light's origin: on a shape, or on the disk of a light at
                // infinity (a density per area perpendicular to its direction: the receiver's
                // cosine alone).
                if light_of(frame, b).is_some_and(|l| l.is_infinite()) {
                    a.ng.dot(w).abs()
                } else {
                    b.ng.dot(w).abs() * a.ng.dot(w).abs() / d2
                }
            } else {
                // Sampled from b by the light walk.
                b.ns.dot(w).abs() * a.ng.dot(w).abs() / d2
            };
            f *= g;
        }
        f
    }
}

/// `a / b` per channel, 0 where `b` is.
pub(super) fn ratio_of(a: Rgb, b: Rgb) -> Rgb {
    let div = |a: f32, b: f32| if b > 0.0 { a / b } else { 0.0 };
    Rgb::new(div(a.x, b.x), div(a.y, b.y), div(a.z, b.z))
}
