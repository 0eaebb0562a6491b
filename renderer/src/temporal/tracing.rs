//! Light tracing onto every lens of a window: a source's caustic light vertices on paths the
//! same in every frame ([`Traced`](crate::integrator::bdpt::Traced)), each connected to the
//! camera of every frame of the source's window.
//!
//! For target g, source h's vertex y reaches g's film where g's camera sees it: the segment
//! from y to g's lens clear in g, and the light subpath before y clear in g (both by the
//! window's visibility test, which every frame applies alike, its own frame included). Its MIS
//! weight w is light tracing's at g's camera as g's own light tracing
//! has it (`Traced::onto`). Every frame h of W(g) whose scene leaves the subpath clear traces
//! it with the same density (light sampling is the same in every frame), so w is shared by the
//! pairwise rule of [`super::reuse`]: a neighbour h ≠ g takes w / |W(g)|, g's own light tracing
//! w · (1 − n / |W(g)|) with n its neighbours where the subpath is clear (where something that
//! moves blocks it there, that frame cannot trace it; where the test finds it blocked in the
//! source's own frame, the source takes it alone). The shares of the frames that trace the
//! path add up to w, so every frame keeps its frame-by-frame weights. The
//! splats are estimates already normalised by the source's mean samples per pixel (one light
//! subpath per camera sample), as its own light tracing is.

use super::reuse::{Splat, Window, blocked_among, partition_by};
use super::visibility::WindowVisibility;
use crate::aov::LightParts;
use crate::geometry::Ray;
use crate::integrator::bdpt::{Record, TracedView};
use crate::world::FrameScene;

/// What one record's light vertices reuse per target, kept so a sample allocates nothing.
#[derive(Default)]
pub(crate) struct TracedScratch {
    views: Vec<(usize, TracedView)>,
    pending: Vec<(usize, Ray)>,
    /// Per prefix of the light chain: the frames (bit h − lo) where one of its segments is
    /// blocked.
    chains: Vec<u64>,
}

impl Window<'_> {
    /// Splats each of `rec`'s light vertices ([`Record::traced`]) onto every lens of the
    /// source's window through `out`; `frame` is the source's.
    pub fn splat_traced(
        &self,
        rec: &Record,
        frame: &FrameScene,
        vis: &WindowVisibility,
        scratch: &mut TracedScratch,
        out: &mut impl FnMut(Splat),
    ) {
        let TracedScratch {
            views,
            pending,
            chains,
        } = scratch;
        let f = self.source;
        let (lo, hi) = self.range(f, self.k);
        let own_bit = 1u64 << (f - lo);
        let frames = self.window_frames(f);
        // Light tracing's splats of the source: over its mean samples per pixel.
        let norm = self.light_tracing_scale / self.spp.max(1) as f32;
        // The frames where the light chain's first i segments are blocked, for each i the
        // entries ask for (a shot where nothing moves records no chain: clear everywhere).
        let longest = rec.traced.iter().map(|e| usize::from(e.chain)).max();
        chains.clear();
        chains.push(0);
        for r in rec.light_chain.iter().take(longest.unwrap_or(0)) {
            let m = chains[chains.len() - 1] | vis.blocked(r, lo, hi);
            chains.push(m);
        }
        for e in &rec.traced {
            let chain = chains[usize::from(e.chain).min(chains.len() - 1)];
            // Where the test finds the subpath blocked in the source's own frame (it traced it,
            // but every frame judges by the test), no frame counts the source as tracing it:
            // it takes the path alone, onto its own lens. Else the pairwise share (as
            // `reuse`'s): a neighbour takes 1 / |W(g)| of the weight, the source's own frame
            // what the neighbours that trace the same subpath (clear there) leave,
            // 1 − n / |W(f)|.
            let alone = chain & own_bit != 0 && !self.traced_blind_share;
            let blocked_in = if self.traced_blind_share {
                0
            } else {
                (chain & !own_bit).count_ones()
            };
            let own_share = if alone {
                1.0
            } else {
                1.0 - ((hi - lo) as u32 - blocked_in) as f32 / frames
            };
            views.clear();
            pending.clear();
            for g in lo..=hi {
                if g != f && (alone || chain & (1 << (g - lo)) != 0) {
                    continue;
                }
                let weighing = (self.window_frames(g), self.power_heuristic);
                if let Some(v) = e.onto(&self.cameras[g], frame, weighing) {
                    pending.push((g, v.segment));
                    views.push((g, v));
                }
            }
            // The segments to the lenses, from y's two sides, each side's as fans.
            let mut blocked = 0u64;
            while let Some(&(_, first)) = pending.first() {
                let n = partition_by(pending, |r| r.origin == first.origin);
                blocked |= blocked_among(vis, lo, &pending[..n], self.fans);
                pending.drain(..n);
            }
            for (g, v) in views.iter() {
                if blocked & (1 << (g - lo)) != 0 {
                    continue;
                }
                let [width, height] = self.cameras[*g].resolution();
                let (px, py) = (v.raster.x.floor(), v.raster.y.floor());
                if !(px >= 0.0 && py >= 0.0 && px < width as f32 && py < height as f32) {
                    continue;
                }
                let share = if self.traced_unshared {
                    1.0
                } else if *g == f {
                    own_share
                } else {
                    1.0 / self.window_frames(*g)
                };
                let value = v.value * (v.weight * share * norm);
                if !value.is_finite() {
                    continue;
                }
                let mut parts = LightParts::default();
                if self.wants_parts
                    && let Some(b) = &e.vertex.bsdf
                {
                    parts.add(
                        u32::from(e.chain),
                        b.diffuse_share(e.vertex.wo, v.wi),
                        value,
                    );
                }
                out(Splat {
                    slot: *g,
                    pixel: py as u32 * width + px as u32,
                    value,
                    parts,
                    weight: 0.0,
                });
            }
        }
    }
}
