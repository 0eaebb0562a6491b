//! The multiple importance sampling weight of one (s, t) strategy.
//!
//! The weight compares the density of the path as this strategy sampled it with the densities
//! of every other strategy that could have produced it, by walking outward from the connection
//! and multiplying ratios of reverse to forward densities (Veach 1997 §10.2; pbrt-v3
//! `MISWeight`). The four densities next to the connection change with it; they are computed
//! here and passed along, leaving the subpaths untouched.
//!
//! In reuse mode (`Bdpt::for_reuse`) the light-tracing strategy's term is kept apart, with
//! what takes it to any other camera ([`LightTracing`]): a sample
//! reused by another frame keeps its weight without light tracing times 1 − that frame's own
//! light-tracing weight for the path, which the frame's light tracing uses: the weights of
//! every frame still add up to one on every path.

use super::Bdpt;
use super::vertex::{LinkEnd, Vertex};

/// The ends of the connection a strategy's weight is for, where [`Vertex::link_end`] made
/// them ([`Bdpt::mis_parts_of`]): the light subpath's (qs) and the camera subpath's (pt).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Ends {
    pub q: Option<LinkEnd>,
    pub p: Option<LinkEnd>,
}

/// Zero densities (delta events) count as 1 in the ratios.
fn remap0(x: f32) -> f32 {
    if x != 0.0 { x } else { 1.0 }
}

/// The parts of a strategy's MIS weight. Terms are `mis_term`ed density ratios (squares for
/// the power heuristic).
#[derive(Clone, Copy, Debug, Default)]
pub struct MisParts {
    /// 1 + the terms of every other strategy except (in reuse mode) light tracing (t = 1).
    pub sum1: f32,
    /// In reuse mode, where light tracing competes (not at a delta vertex, nor for a lens
    /// nothing connects to): the other strategies' terms relative to light tracing's
    /// with the camera's part taken out — those whose camera subpath ends at x1 (t = 2) divided
    /// by the term of the camera's area density of x1, those that go on from x1 (t ≥ 3) by the
    /// term of that density times x1's BSDF density toward the next vertex. Neither depends on
    /// the camera, so any camera's light-tracing weight follows ([`LightTracing::factor`]).
    pub tracing: LightTracing,
    /// `tracing`'s factor at the own camera.
    pub own_factor: f32,
    /// The share of the frame's strategies (light tracing left out) in the density of this
    /// strategy's path that sample the direction out of x1 by its BSDF (the camera subpath
    /// goes on from x1, t ≥ 3): plain densities, whatever the heuristic. Another camera that
    /// samples lights as this one's frame does has a density of the path, relative to this
    /// one's, of `p'(x1) / p(x1) · (1 − share + share · pdf' / pdf)`, `p` the cameras'
    /// densities of x1 and `pdf` x1's BSDF densities toward the next vertex seen from each
    /// (what the pass's weights over frames use, `temporal::reuse`; found in reuse mode only,
    /// 0 otherwise).
    pub share: f32,
}

/// What takes a reused strategy's weight to another camera's, where light tracing competes:
/// the camera-free sums of [`MisParts::tracing`]. For a camera with area density `p` of x1 and
/// x1's BSDF density `pdf` (toward the path's next vertex, seen from that camera), light
/// tracing's weight is 1 / (1 + term(m · p) · (`at_x1` + `beyond` · term(pdf))) with the
/// camera-side strategies counted m times (the frames whose samples reach x1), and every other
/// strategy's is its weight without light tracing times 1 − that.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightTracing {
    pub at_x1: f32,
    pub beyond: f32,
    /// True when light tracing competes (else the factor is 1; with both sums 0 it takes the
    /// whole path: the factor is 0).
    competes: bool,
}

impl LightTracing {
    /// Light tracing not competing (the default).
    pub const NONE: LightTracing = LightTracing {
        at_x1: 0.0,
        beyond: 0.0,
        competes: false,
    };

    /// True when light tracing competes (else the factor is 1).
    pub fn competes(&self) -> bool {
        self.competes
    }

    /// The factor 1 − w_t1 for a camera with area density `p` of x1 and x1's BSDF density `pdf`
    /// toward the next vertex, the camera-side strategies counted `multiplicity` times (the
    /// frames whose samples reach x1 there); `power`: the power heuristic (else balance).
    pub fn factor(&self, p: f32, pdf: f32, multiplicity: f32, power: bool) -> f32 {
        if !self.competes() {
            return 1.0;
        }
        let term = |x: f32| if power { x * x } else { x };
        let a = term(multiplicity * p) * (self.at_x1 + self.beyond * term(pdf));
        let f = a / (1.0 + a);
        if f.is_finite() { f } else { 1.0 }
    }

    /// Light tracing's own weight, 1 / (1 + a) for [`Self::factor`]'s a (0 where it does not
    /// compete): what the factor leaves it.
    pub fn tracing_weight(&self, p: f32, pdf: f32, multiplicity: f32, power: bool) -> f32 {
        if !self.competes() {
            return 0.0;
        }
        let term = |x: f32| if power { x * x } else { x };
        let a = term(multiplicity * p) * (self.at_x1 + self.beyond * term(pdf));
        let w = 1.0 / (1.0 + a);
        if w.is_finite() { w } else { 0.0 }
    }
}

impl MisParts {
    /// The weight at the sample's own camera (light tracing counted where it competes).
    pub fn own_weight(&self) -> f32 {
        if self.tracing.competes() {
            self.inner_weight() * self.own_factor
        } else {
            self.inner_weight()
        }
    }

    /// The weight without the light-tracing term (what a reuse record stores).
    pub fn inner_weight(&self) -> f32 {
        let w = 1.0 / self.sum1;
        if w.is_finite() { w } else { 0.0 }
    }
}

impl Bdpt<'_> {
    /// MIS weight of strategy (s, t); `sampled` is the vertex the connection sampled (the light
    /// point for s = 1, the lens point for t = 1). In reuse mode, the weight for the sample's
    /// own camera (light tracing counted where it competes).
    #[cfg(test)]
    pub(super) fn mis_weight(&self, s: usize, t: usize, sampled: Option<&Vertex>) -> f32 {
        self.mis_parts(s, t, sampled).own_weight()
    }

    /// The parts of strategy (s, t)'s MIS weight ([`MisParts`]).
    #[cfg(test)]
    pub(super) fn mis_parts(&self, s: usize, t: usize, sampled: Option<&Vertex>) -> MisParts {
        self.mis_parts_of(&self.camera, &self.light, s, t, sampled, Ends::default())
    }

    /// [`Self::mis_parts`] of the path made of subpaths `cam` and `light` (the tracer's own, or
    /// a copy with one vertex moved: [`super::shift`]). Only light tracing's multiplicities
    /// (`own_factor`, and the t = 1 weight) look at the tracer's own subpaths; a moved copy
    /// reads neither. `ends`: the BSDF directions the connection's ends already found
    /// ([`Vertex::link_end`]; `Ends::default()` where none did): the same weights, bit for bit.
    pub(super) fn mis_parts_of(
        &self,
        cam: &[Vertex],
        light: &[Vertex],
        s: usize,
        t: usize,
        sampled: Option<&Vertex>,
        ends: Ends,
    ) -> MisParts {
        let none = MisParts {
            sum1: 1.0,
            ..MisParts::default()
        };
        if s + t == 2 {
            return none;
        }
        let frame = self.frame;
        let qs: Option<&Vertex> = match s {
            0 => None,
            1 => sampled.or(light.first()),
            _ => Some(&light[s - 1]),
        };
        let Some(pt) = (if t == 1 { sampled } else { Some(&cam[t - 1]) }) else {
            return MisParts {
                sum1: f32::INFINITY,
                ..none
            };
        };
        let qs_minus = (s > 1).then(|| &light[s - 2]);
        let pt_minus = (t > 1).then(|| &cam[t - 2]);

        // Reverse densities of the vertices around the connection: each end's BSDF densities
        // toward the other end and back, from its `LinkEnd` where the connection made one.
        let q_pdfs = ends.q.zip(qs).map(|(e, q)| e.pdfs(q));
        let p_pdfs = ends.p.map(|e| e.pdfs(pt));
        let pt_rev = match (qs, q_pdfs) {
            (Some(q), Some((toward, _))) => q.convert_density(toward, pt, frame),
            (Some(q), None) => q.pdf(frame, qs_minus, pt),
            (None, _) => pt_minus.map_or(0.0, |pm| pt.pdf_light_origin(frame, pm)),
        };
        let pt_minus_rev = pt_minus.map(|pm| match (qs, p_pdfs) {
            (Some(_), Some((_, back))) => pt.convert_density(back, pm, frame),
            (Some(q), None) => pt.pdf(frame, Some(q), pm),
            (None, _) => pt.pdf_light(frame, pm),
        });
        let qs_rev = qs.map(|q| match p_pdfs {
            Some((toward, _)) => pt.convert_density(toward, q, frame),
            None => pt.pdf(frame, pt_minus, q),
        });
        let qs_minus_rev = match (qs, qs_minus, q_pdfs) {
            (Some(q), Some(qm), Some((_, back))) => Some(q.convert_density(back, qm, frame)),
            (Some(q), Some(qm), None) => Some(q.pdf(frame, Some(pt), qm)),
            _ => None,
        };

        // A light subpath from a light at infinity starts on a disk of the scene's sphere: it
        // cannot reach a point beside or upstream of it (in the pass the sphere bounds only
        // the static world, and moving geometry can lie there). The strategies that would have
        // it reach the path's camera-side end (s = 1: pt; s = 0, pt the light at infinity: the
        // vertex before it) take nothing of the path, nor those with more light vertices.
        let unreached = |origin: &Vertex, v: &Vertex| {
            origin.is_infinite_light(frame)
                && !frame
                    .sphere
                    .reached_from_infinity(v.p, (v.p - origin.p).normalize_or_zero())
        };
        let unreached_from = match (s, qs, pt_minus) {
            (1, Some(q), _) if unreached(q, pt) => Some(t - 1),
            (0, _, Some(pm)) if unreached(pt, pm) => Some(t - 2),
            _ => None,
        };

        let term = |x: f32| self.settings.mis_term(x);
        let mut sum = 0.0f32;
        // In reuse mode: light tracing's ratio, and the other terms by where the strategy's
        // camera subpath ends (at x1, or beyond it). This strategy's own term is 1.
        let mut r_t1 = 0.0f32;
        let (mut at_x1, mut beyond) = if t == 2 { (1.0f32, 0.0f32) } else { (0.0, 1.0) };
        // The same sums of plain density ratios (for `share`).
        let (mut at_raw, mut beyond_raw) = (at_x1, beyond);
        // Camera side: the strategies that sample more of the path from the light (the one at
        // index i keeps i camera vertices).
        let mut ri = 1.0f32;
        for i in (1..t).rev() {
            let rev = if i == t - 1 {
                pt_rev
            } else if i + 2 == t {
                pt_minus_rev.unwrap_or(cam[i].pdf_rev)
            } else {
                cam[i].pdf_rev
            };
            let fwd = if i == t - 1 {
                pt.pdf_fwd
            } else {
                cam[i].pdf_fwd
            };
            let delta_i = i != t - 1 && cam[i].delta;
            let delta_prev = cam[i - 1].delta;
            ri = if unreached_from.is_some_and(|from| i <= from) {
                0.0
            } else {
                ri * remap0(rev) / remap0(fwd)
            };
            if delta_i || delta_prev {
                continue;
            }
            if self.reuse && i == 1 {
                if self.light_tracing {
                    r_t1 = ri;
                }
            } else {
                sum += term(ri);
                if i == 2 {
                    at_x1 += term(ri);
                    at_raw += ri;
                } else {
                    beyond += term(ri);
                    if i > 2 {
                        beyond_raw += ri;
                    }
                }
            }
        }
        // Light side: the strategies that sample more of the path from the camera (all go on
        // beyond x1).
        let rev = (qs_rev.unwrap_or(0.0), qs_minus_rev);
        self.walk_light_side(light, qs, s, rev, |_, t, raw| {
            sum += t;
            beyond += t;
            beyond_raw += raw;
        });
        // (Ratios too large for f32 mean that side takes the whole density; light tracing's
        // own strategy, t = 1, has no share; only the pass's records read it.)
        let share = if !self.reuse || t < 2 {
            0.0
        } else if beyond_raw.is_infinite() {
            1.0
        } else if at_raw.is_infinite() {
            0.0
        } else {
            let (a, b) = (f64::from(at_raw), f64::from(beyond_raw));
            let s = b / (a + b);
            if s.is_finite() { s as f32 } else { 0.0 }
        };
        let mut parts = MisParts {
            sum1: 1.0 + sum,
            share,
            ..MisParts::default()
        };
        if self.reuse && t == 1 {
            // Light tracing onto the lens against camera-side strategies that every frame of
            // the window samples where the vertex is reused (see `multiplicity`).
            // The vertex the lens is connected to.
            let m = if self.reused_here(qs.unwrap_or(pt)) && self.path_is_stable(s, t, sampled) {
                self.multiplicity
            } else {
                1.0
            };
            parts.sum1 = 1.0 + term(m) * sum;
            return parts;
        }
        // x1 is cam[1]; light tracing competes where the lens can be connected to.
        if r_t1 > 0.0 && self.frame.camera.connectible() {
            let p_own = cam[1].pdf_fwd;
            // (Every strategy with t ≥ 3 of the tracer's own subpaths shares it; a moved copy
            // of them, `shift`'s, finds its own.)
            let pdf_own = if t >= 3 && std::ptr::eq(cam, self.camera.as_slice()) {
                self.first_to_x2.pdf(&cam[1], &cam[2])
            } else {
                first_vertex_density(cam, light, s, t, sampled)
            };
            let t1 = term(r_t1);
            parts.tracing = LightTracing {
                at_x1: at_x1 / (t1 * term(p_own)),
                beyond: if beyond > 0.0 {
                    beyond / (t1 * term(p_own * pdf_own))
                } else {
                    0.0
                },
                competes: true,
            };
            if !(parts.tracing.at_x1.is_finite() && parts.tracing.beyond.is_finite()) {
                // A density of x1 (or toward the next vertex) too small to divide by: the other
                // strategies take the whole path, light tracing nothing (both sides agree).
                parts.tracing = LightTracing::default();
            }
            let m = if self.first_reusable && self.path_is_stable(s, t, sampled) {
                self.multiplicity
            } else {
                1.0
            };
            let power = self.settings.heuristic == crate::integrator::Heuristic::Power;
            parts.own_factor = parts.tracing.factor(p_own, pdf_own, m, power);
        }
        parts
    }
}

impl Bdpt<'_> {
    /// Light tracing's terms for the lens of any camera, for strategy (s, 1) with y = the
    /// light subpath's vertex s − 1 ([`super::traced::Traced::tracing`]): the light-side walk of
    /// [`Bdpt::mis_parts_of`] with the camera's two densities (its area density of y, and y's
    /// BSDF density toward the vertex before it from the lens) left out, the terms of strategy
    /// (s − 1, 2) in `at_x1` and the rest (which also depend on the second) in `beyond`.
    pub(super) fn traced_terms(&self, s: usize) -> LightTracing {
        let light = &self.light;
        let (mut at, mut beyond) = (0.0f32, 0.0f32);
        // The camera's densities taken out: 1 for its density of y, the area conversion at the
        // vertex before y for y's BSDF density toward it.
        let before = light[s - 1].convert_density(1.0, &light[s - 2], self.frame);
        self.walk_light_side(light, None, s, (1.0, Some(before)), |i, t, _| {
            if i == s - 1 {
                at += t;
            } else {
                beyond += t;
            }
        });
        let t = LightTracing {
            at_x1: at,
            beyond,
            competes: true,
        };
        if t.at_x1.is_finite() && t.beyond.is_finite() {
            t
        } else {
            LightTracing::default()
        }
    }

    /// The light side of a strategy's MIS walk over light subpath `light` (its vertex s − 1
    /// replaced by `qs` where given): for i = s − 1 down to 0, the term of the strategy that
    /// samples light vertices i … s − 1 from the camera instead, relative to this strategy's,
    /// handed to `add(i, term, plain ratio)` where neither end of that connection is a delta.
    /// `rev`: the reverse densities of vertex s − 1 (from the camera side's vertex) and of
    /// vertex s − 2 (through vertex s − 1; `None`: its stored one).
    fn walk_light_side(
        &self,
        light: &[Vertex],
        qs: Option<&Vertex>,
        s: usize,
        (rev_last, rev_before): (f32, Option<f32>),
        mut add: impl FnMut(usize, f32, f32),
    ) {
        let frame = self.frame;
        let term = |x: f32| self.settings.mis_term(x);
        let mut ri = 1.0f32;
        for i in (0..s).rev() {
            let v = match qs {
                Some(q) if i == s - 1 => q,
                _ => &light[i],
            };
            let rev = if i == s - 1 {
                rev_last
            } else if i + 2 == s {
                rev_before.unwrap_or(light[i].pdf_rev)
            } else {
                light[i].pdf_rev
            };
            let delta_i = i != s - 1 && v.delta;
            let delta_light = if i > 0 {
                light[i - 1].delta
            } else {
                v.is_delta_light(frame)
            };
            ri *= remap0(rev) / remap0(v.pdf_fwd);
            if !delta_i && !delta_light {
                add(i, term(ri), ri);
            }
        }
    }
}

/// x1's BSDF density (solid angle) of the direction toward the vertex after it on strategy
/// (s, t)'s path over subpaths `cam` and `light`, seen from the camera `cam[1]` looks toward;
/// 0 where there is none.
fn first_vertex_density(
    cam: &[Vertex],
    light: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
) -> f32 {
    let first = &cam[1];
    let next = if t >= 3 {
        cam.get(2)
    } else if s == 1 {
        sampled
    } else if s >= 2 {
        light.get(s - 1)
    } else {
        None
    };
    match (next, &first.bsdf) {
        (Some(next), Some(b)) => b.pdf(first.wo, (next.p - first.p).normalize_or_zero()),
        _ => 0.0,
    }
}
