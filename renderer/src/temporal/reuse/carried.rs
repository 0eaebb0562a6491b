//! Splatting a record whose first vertex lies on an object that moves or deforms.
//!
//! The record carried x1 into every frame h of the window with its object
//! ([`Record::carried`]: where h poses it, its BSDF there and h's view of it), and each
//! strategy through it that the shift moves (x1 the one vertex that changes, z_2 and past it
//! the same in every frame) has an entry per frame: its estimate and its direction from the
//! carried x1 ([`crate::integrator::bdpt::Shifted`]). Target g sees the carried x1 from its
//! own lens, evaluates the first BSDF as g poses it for g's view and the entry's direction,
//! and weights it by the pairwise MIS over source frames of the module above: frame h's
//! density of x1 is its camera's density of the carried x1 (per h's area) times the entry's
//! density, h's density of the moved part of the path over the source's, which carries the
//! area Jacobian (so every frame's density is per the source's area at x1). Whether h sees
//! x1 is one segment to its lens from x1 as h poses it, tested in h. Strategies the shift does
//! not move (longer paths, a delta lobe next to x1, a second vertex that changes) serve the
//! source's own frame alone, as before.

use super::*;
use crate::integrator::bdpt::shift::CarriedFirst;

impl Window<'_> {
    /// [`Window::splat`] for a record whose x1 moves ([`Record::carried`] not empty).
    pub(super) fn splat_carried(
        &self,
        rec: &Record,
        vis: &WindowVisibility,
        scratch: &mut Scratch,
        counts: &mut ReuseCounts,
        out: &mut impl FnMut(Splat),
    ) -> (Rgb, LightParts) {
        let Scratch {
            views,
            pending,
            q,
            chains,
            blocked,
            q_shifted,
            q_carried,
            walk_blocked,
            ..
        } = scratch;
        let f = self.source;
        let (lo, hi) = self.range(f, self.k);
        views.clear();
        views.extend((lo..=hi).map(|h| {
            let c = rec.carried.get(h - lo).and_then(Option::as_ref)?;
            self.see_carried(h, c, rec.time, vis)
        }));
        q.clear();
        q.extend(
            views
                .iter()
                .map(|v| v.as_ref().map_or(0.0, |v| v.n * v.density)),
        );
        // Per the source's area at x1: what weighs the estimate as a sample of a pixel.
        q_carried.clear();
        q_carried.extend(
            q.iter()
                .zip(&rec.carried)
                .map(|(&q, c)| c.as_ref().map_or(0.0, |c| q * c.jacobian)),
        );
        self.blocked_paths(rec, vis, (lo, hi), chains, pending, (blocked, walk_blocked));
        let q_own = q[f - lo];

        if !(q_own > 0.0) {
            return self.own_estimate(rec, blocked, f - lo);
        }
        let own_bit = 1u64 << (f - lo);
        let own_exposure = self.cameras[f].exposure();
        for g in lo..=hi {
            if g != f {
                counts.offered += 1;
            }
            let (Some(view), Some(x1)) = (&views[g - lo], rec.carried[g - lo].as_ref()) else {
                continue;
            };
            let Some(bsdf) = x1.vertex.bsdf else {
                continue;
            };
            let (wlo, whi) = self.range(g, self.k);
            let neighbours = (whi - wlo) as f32;
            let target_bit = 1u64 << (g - lo);
            // The weight of a path clear in every frame, with the densities of x1 alone:
            // what the estimate weighs as a sample of g's pixel.
            let clear = if g == f {
                own_weight(q_carried, f - lo, neighbours, 0)
            } else {
                neighbour_weight(q_own, q_carried[g - lo], neighbours)
            };
            if g == f {
                counts.effective += (q_carried.iter().sum::<f32>() / q_own) as f64;
                counts.own_samples += 1;
            }
            let wo = view.c.wi;
            let scale = view.density * self.cameras[g].exposure() / own_exposure;
            let mut value = Rgb::ZERO;
            let mut parts = LightParts::default();
            for (c, &mask) in rec.connections.iter().zip(blocked.iter()) {
                let (wi, rest, tracing, w) = if let Some(start) = c.shift {
                    if mask & (target_bit | own_bit) != 0 {
                        continue;
                    }
                    // Each frame's density of x1 times its density of the moved part of the
                    // path (relative to the source's).
                    let entries = &rec.shifts[start as usize..][..hi - lo + 1];
                    let w =
                        shifted_weight(q, entries, (f - lo, g - lo), (neighbours, mask), q_shifted);
                    if g == f {
                        (c.wi, c.rest, c.tracing, w)
                    } else {
                        let e = &entries[g - lo];
                        (e.wi, e.rest, e.tracing, w)
                    }
                } else {
                    // Not moved by the shift: only the source's own frame produces it.
                    if g != f {
                        continue;
                    }
                    (c.wi, c.rest, c.tracing, 1.0 / q_own)
                };
                // g's own light tracing competes for the path (counting the camera-side
                // strategies once: the path changes over the shot).
                let to_g = if tracing.competes() {
                    let pdf = if tracing.beyond > 0.0 {
                        bsdf.pdf(wo, wi)
                    } else {
                        0.0
                    };
                    tracing.factor(view.density, pdf, 1.0, self.power_heuristic)
                } else {
                    1.0
                };
                let v = bsdf.eval(wo, wi) * rest * (scale * w * to_g) * self.connection_scale(c, g);

                if !v.is_finite() || v == Rgb::ZERO {
                    continue;
                }
                value += v;
                if self.wants_parts {
                    parts.add(c.bounces, bsdf.diffuse_share(wo, wi), v);
                }
            }
            push(
                self,
                g,
                view,
                (value, view.density * x1.jacobian * clear),
                parts,
                counts,
                out,
            );
        }
        (Rgb::ZERO, LightParts::default())
    }

    /// Slot h's view of x1 as h poses it (`c`): where it lands, its density and h's samples
    /// there, where h's camera sees it from the side its BSDF reflects on, above its shading
    /// normal, and nothing in h blocks the segment to the lens; `time`: the sample's.
    fn see_carried(
        &self,
        h: usize,
        c: &CarriedFirst,
        time: f32,
        vis: &WindowVisibility,
    ) -> Option<View> {
        let v = &c.vertex;
        let bsdf = v.bsdf?;
        let view = c.view;
        if !(view.wi.dot(bsdf.ng) > 0.0 && bsdf.frame.n.dot(view.wi) > 0.0) {
            return None;
        }
        if !(self.cameras[h].exposure() > 0.0) {
            return None;
        }
        let density = view.pdf_dir * v.ng.dot(view.wi).abs() / (view.dist * view.dist);
        if !(density > 0.0) || !density.is_finite() {
            return None;
        }
        let side = if v.ng.dot(view.near_point - v.p) > 0.0 {
            v.ng
        } else {
            -v.ng
        };
        let o = offset_origin(v.p, side);
        let segment = Ray::new(o, view.near_point - o, 1.0 - 1e-5, time);
        if !vis.unoccluded(h, &segment) {
            return None;
        }
        let n = self.samples_at(h, view.raster) as f32;
        Some(View {
            c: view,
            density,
            n,
        })
    }
}
