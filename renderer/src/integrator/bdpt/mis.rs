//! The multiple importance sampling weight of one (s, t) strategy.
//!
//! The weight compares the density of the path as this strategy sampled it with the densities
//! of every other strategy that could have produced it, by walking outward from the connection
//! and multiplying ratios of reverse to forward densities (Veach 1997 §10.2; pbrt-v3
//! `MISWeight`). The four densities next to the connection change with it; they are computed
//! here and passed along, leaving the subpaths untouched.

use super::Bdpt;
use super::vertex::Vertex;

/// Zero densities (delta events) count as 1 in the ratios.
fn remap0(x: f32) -> f32 {
    if x != 0.0 { x } else { 1.0 }
}

impl Bdpt<'_> {
    /// MIS weight of strategy (s, t); `sampled` is the vertex the connection sampled (the light
    /// point for s = 1, the lens point for t = 1).
    pub(super) fn mis_weight(&self, s: usize, t: usize, sampled: Option<&Vertex>) -> f32 {
        if s + t == 2 {
            return 1.0;
        }
        let frame = self.frame;
        let cam = &self.camera;
        let light = &self.light;
        let qs: Option<&Vertex> = match s {
            0 => None,
            1 => sampled.or(light.first()),
            _ => Some(&light[s - 1]),
        };
        let Some(pt) = (if t == 1 { sampled } else { Some(&cam[t - 1]) }) else {
            return 0.0;
        };
        let qs_minus = (s > 1).then(|| &light[s - 2]);
        let pt_minus = (t > 1).then(|| &cam[t - 2]);

        // Reverse densities of the vertices around the connection.
        let pt_rev = match qs {
            Some(q) => q.pdf(frame, qs_minus, pt),
            None => pt_minus.map_or(0.0, |pm| pt.pdf_light_origin(frame, pm)),
        };
        let pt_minus_rev = pt_minus.map(|pm| match qs {
            Some(q) => pt.pdf(frame, Some(q), pm),
            None => pt.pdf_light(frame, pm),
        });
        let qs_rev = qs.map(|q| pt.pdf(frame, pt_minus, q));
        let qs_minus_rev = match (qs, qs_minus) {
            (Some(q), Some(qm)) => Some(q.pdf(frame, Some(pt), qm)),
            _ => None,
        };

        let mut sum = 0.0f32;
        // Camera side: the strategies that sample more of the path from the light. In reuse
        // mode the lens is not part of the estimator (x1 is its start), so the light-tracing
        // strategy t = 1 is not among them.
        let mut ri = 1.0f32;
        let first = if self.reuse { 2 } else { 1 };
        for i in (first..t).rev() {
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
            ri *= remap0(rev) / remap0(fwd);
            if !delta_i && !delta_prev {
                sum += self.settings.mis_term(ri);
            }
        }
        // Light side: the strategies that sample more of the path from the camera.
        let mut ri = 1.0f32;
        for i in (0..s).rev() {
            let v = match qs {
                Some(q) if i == s - 1 => q,
                _ => &light[i],
            };
            let rev = if i == s - 1 {
                qs_rev.unwrap_or(0.0)
            } else if i + 2 == s {
                qs_minus_rev.unwrap_or(light[i].pdf_rev)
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
                sum += self.settings.mis_term(ri);
            }
        }
        let w = 1.0 / (1.0 + sum);
        if w.is_finite() { w } else { 0.0 }
    }
}
