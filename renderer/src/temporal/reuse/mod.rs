//! Splatting one sample's record into every frame of its window.
//!
//! For target frame g, the sample's first vertex x1 is seen through g's camera at the sample's
//! lens position and time; its estimate is re-evaluated for g's view direction
//! (`f(wo_g, x1, wi) · rest` per connection) and weighted over the source frames h of g's
//! window W(g) that could have produced the same path, by *pairwise* MIS (Bitterli,
//! "Correlations and Reuse for Fast and Accurate Physically Based Light Transport", thesis,
//! 2022; Lin et al. 2022, "Generalized Resampled Importance Sampling"; the plain form, not their
//! defensive one, which keeps a floor under the target's own share), which asks only for the
//! two frames at either end of a reuse instead of every frame of the target's window. With q_h = N_h · p_h(x1) · [x1 seen from h] · [path
//! clear in h] (p_h camera h's area density of x1: direction density × cos at x1 / distance²,
//! N_h the samples frame h takes in the pixel where it sees x1) and M = |W(g)| − 1 the target's
//! neighbours:
//!
//! ```text
//! a neighbour's record (f ≠ g):  L̂(x1 → g) · p_g(x1) / (M · q_f + q_g)
//! the target's own record:       L̂(x1 → g) · p_g(x1) · (1/M) Σ_{h ∈ W(g), h ≠ g} 1 / (M · q_h + q_g)
//! ```
//!
//! Per path the weights sum to one over the frames that produce it (Σ_h q_h/(M q_h + q_g) +
//! (q_g/M) Σ_h 1/(M q_h + q_g) = 1, a frame that cannot produce it counting 1/M toward the
//! target's own weight), so every frame converges to its frame-by-frame answer; with equal
//! densities they are the balance heuristic's 1/(M + 1), and no contribution exceeds the
//! target's own estimate L̂/N_g. What the balance heuristic needed and these do not: the
//! densities of every frame of every target's window, f − 2K ..= f + 2K (4K + 1 cameras, each
//! a view of x1 and a visibility ray); here a record asks only its own window's 2K + 1 cameras,
//! the ones it splats to. With g alone the weight is the frame's own estimate L̂/N. Paths
//! through anything that changes over the shot serve their own frame only (q_h = 0 for every
//! other frame), so no frame ever sees another frame's light; but a path whose one changing
//! vertex lies on an object that moves or deforms reaches g shifted
//! ([`crate::integrator::bdpt::shift`]: that vertex carried with the object, the estimate
//! re-evaluated for g), with [path clear in h] read as "the path shifted into h is valid and
//! clear there", which a frame's own record asks of each neighbour as the neighbour's record
//! asks it of the frame.
//!
//! Each estimate also says what it weighs as a sample of its pixel, `p_g(x1)` times its weight
//! over frames for a point that emits one (`Splat::weight`), and the film divides what each
//! pixel received by the sum of those, scaled by the share of the frame's own samples that
//! went through the reuse ([`crate::film::Film::received_scale`]). The sum's expectation is
//! the area of the pixel's reused part, but how many samples of each other frame land in a
//! pixel is random: dividing by it takes out noise that was 40 % of the pass's squared error
//! on the real shader-ball dolly (a ratio estimator: consistent, its bias falling with the
//! samples).
//!
//! Where x1's lobes are narrow (`Record::weighed_by_path`: glossy plastics, lacquer, polished
//! metals, reused by every frame where light sampling is the same in every frame), a path's
//! density in frame h also depends on h's view through x1's BSDF density toward the next
//! vertex (for the strategies that sample that direction by the BSDF). There q_h is multiplied by ρ_h = 1 − share + share ·
//! pdf_h(wi) / pdf_f(wi), frame h's density of the whole path over the source's
//! ([`crate::integrator::bdpt::MisParts::share`]): any positive densities keep the weights
//! summing to one, and these give another camera's sample of a highlight only the weight its
//! own lobe earns (without them, a room of lacquer had fireflies: bench/README.md).

mod carried;

use super::visibility::WindowVisibility;
use crate::aov::LightParts;
use crate::camera::{Camera, CameraView, Depth, ViewLanes};
use crate::geometry::{Ray, Rgb, offset_origin};
use crate::integrator::bdpt::{Connection, Record, Shifted};

/// The window one source frame's samples are reused in.
pub(crate) struct Window<'c> {
    /// Cameras of every slot of the pass.
    pub cameras: &'c [Camera],
    /// The source frame's slot.
    pub source: usize,
    /// Frames each side a sample is reused in.
    pub k: usize,
    /// The source's light-tracing splats are divided by the nominal samples per pixel; this
    /// takes them to the frame's mean samples per pixel (one light subpath per sample).
    pub light_tracing_scale: f32,
    /// Own camera samples per pixel of every frame ([`super::topup`]), by slot (`None`: the
    /// nominal samples everywhere).
    pub slot_samples: Vec<Option<&'c [u32]>>,
    /// Where every frame records its samples that escape to the background
    /// ([`super::topup::records_background`]), by slot (`None`: nowhere).
    pub slot_background: Vec<Option<&'c [bool]>>,
    /// The negative control's wrong variant (see `Reuse::background_unmasked`).
    pub background_unmasked: bool,
    pub wants_parts: bool,
    /// The negative controls' wrong variant (see `Reuse::trust_every_path`).
    pub trust_every_path: bool,
    /// Every frame records the stable paths whose connection segment something that moves
    /// blocks there ([`Connection::source_blocked`], `Bdpt::with_blocked_kept`), so a frame's
    /// density of a path leaves out that segment's visibility: the weights count a frame as
    /// producing the path unless a subpath segment is blocked there (else the baseline,
    /// `Reuse::blocked_dropped`: any segment).
    pub blocked_offered: bool,
    /// The negative control's wrong variant (see `Reuse::blocked_weighed_as_dropped`).
    pub weighs_dropped: bool,
    /// The other negative controls (see `Reuse::source_camera_weights`, `no_light_tracing`).
    pub source_camera_weights: bool,
    pub no_light_tracing: bool,
    /// Light tracing onto every lens of the window for caustics on paths the same in every
    /// frame ([`crate::integrator::bdpt::traced`], `super::tracing`).
    pub traced: bool,
    /// The negative controls' wrong variants (see `Reuse::traced_unshared`,
    /// `traced_blind_share`).
    pub traced_unshared: bool,
    pub traced_blind_share: bool,
    /// Per light of the source frame: for a light whose emission alone changes, its radiance
    /// in each frame of the source's window (slots `source − k ..= source + k`, clipped) over
    /// the source's; empty for the others (and where such paths serve their own frame alone:
    /// `Reuse::no_light_scaling`, every light's empty).
    pub light_scales: Vec<Vec<Rgb>>,
    /// The negative control's wrong variant (see `Reuse::light_scaling_ignored`).
    pub light_scaling_ignored: bool,
    /// Another (see `Reuse::escapes_unsplit`).
    pub escapes_unsplit: bool,
    /// The nominal samples per pixel (light tracing's splats are normalised by the source's
    /// mean: `light_tracing_scale` over this).
    pub spp: u32,
    /// MIS by the power heuristic (else balance): how a record's weight is taken to another
    /// camera (`LightTracing::factor`).
    pub power_heuristic: bool,
    /// The cameras of the source's window (slots `source − k ..= source + k`, clipped) in
    /// lanes, where all of them are still pinholes ([`Window::lanes_of`]).
    pub lanes: Option<ViewLanes>,
    /// Test the segments from x1 to the window's lenses as fans where they can be (else each
    /// on its own: the reference, `Reuse::segment_visibility`).
    pub fans: bool,
    /// By slot: every camera of the slot's window in the pass sees the world as the slot's own
    /// does. Such frames also reuse first vertices with narrow lobes ([`Record::narrow`]);
    /// a source whose window does not takes its narrow lobes itself outside the splat
    /// ([`Window::own_alone`]), so what a handle judges reaches no written frame.
    pub still: Vec<bool>,
    /// The negative control's wrong variant (see `Reuse::narrow_everywhere`).
    pub narrow_everywhere: bool,
    /// Weigh a path over frames by each frame's density of the whole path, its first BSDF's
    /// density toward the next vertex seen from that frame included (else by the densities of
    /// x1 alone: `Reuse::weights_by_x1`).
    pub directional: bool,
    /// First vertices with narrow lobes go to every frame of the window
    /// (`Bdpt::with_narrow_reuse`).
    pub narrow_reused: bool,
    /// The negative control's wrong variant (see `Reuse::path_weights_one_sided`).
    pub one_sided: bool,
    /// Pixels not divided by what their samples weigh (see `Reuse::unnormalised`).
    pub unnormalised: bool,
    /// The negative control's wrong variant (see `Reuse::received_source_density`).
    pub received_source_density: bool,
}

/// What one record contributes to one target frame.
pub(crate) struct Splat {
    pub slot: usize,
    pub pixel: u32,
    pub value: Rgb,
    pub parts: LightParts,
    /// What the estimate weighs as a sample of its pixel (a camera sample's: its weight over
    /// source frames times the target camera's density of x1; the film divides each pixel by
    /// their sum, [`crate::film::Film::received_scale`]). Light traced onto a lens: 0.
    pub weight: f32,
}

/// Per-source counts for the pass's statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReuseCounts {
    /// (Record, other frame of its window) pairs offered, and how many survived: the frame
    /// sees the record's first vertex.
    pub offered: u64,
    pub survived: u64,
    /// Σ over own samples of (total density of the window) / (own density): effective samples
    /// per own sample.
    pub effective: f64,
    pub own_samples: u64,
}

impl ReuseCounts {
    pub fn add(&mut self, o: &ReuseCounts) {
        self.offered += o.offered;
        self.survived += o.survived;
        self.effective += o.effective;
        self.own_samples += o.own_samples;
    }
}

/// Buffers one tile's records reuse, so a sample allocates nothing.
#[derive(Default)]
pub(crate) struct Scratch {
    views: Vec<Option<View>>,
    /// The views whose segment to the lens is still to be tested: slot and segment.
    pending: Vec<(usize, Ray)>,
    /// Per view: the frame's samples times its density of x1 (0 where it does not see x1).
    q: Vec<f32>,
    /// Per connection: its direction in the first BSDF's frame (`None` below the surface).
    wi_local: Vec<Option<glam::Vec3>>,
    chains: Vec<u64>,
    /// Per connection: the frames (bit h − lo) its path is blocked in, and those a segment of
    /// its subpaths is blocked in (its connection segment left out).
    blocked: Vec<u64>,
    walk_blocked: Vec<u64>,
    /// Per connection: its direction's terms for the first BSDF's paired evaluation.
    sides: Vec<Option<crate::material::Side>>,
    /// Per connection: the index of its direction among the record's distinct ones (every
    /// strategy through the same camera vertex x2 leaves x1 along the same direction), so a
    /// target evaluates the first BSDF once per direction, not once per connection.
    direction: Vec<u16>,
    /// Per distinct direction, for the target at hand: the first BSDF's diffuse and specular
    /// parts, and its density (each made when a connection first asks for it).
    evals: Vec<Option<(Rgb, Rgb)>>,
    pdfs: Vec<Option<f32>>,
    /// A shifted connection's densities of x1 per frame, each times that frame's density of
    /// the shifted part over the source's.
    q_shifted: Vec<f32>,
    /// A carried x1's densities per frame, each times its carry's area Jacobian (every frame's
    /// density per the source's area at x1).
    q_carried: Vec<f32>,
    /// Per distinct direction, then per frame of the window: the first BSDF's density toward
    /// it seen from that frame's camera (for the weights by the whole path's density).
    pdf_window: Vec<f32>,
    /// A connection's densities of x1 per frame, each times that frame's density of the rest
    /// of the path over the source's.
    q_path: Vec<f32>,
    /// Per distinct direction: its local direction (`None` inside: below the surface).
    direction_wi: Vec<Option<Option<glam::Vec3>>>,
}

/// The fewest segments tested as one fan: below, each on its own.
const FAN_MIN: usize = 4;

/// Takes the view of each `(h, segment)` of `items` (segments from one origin) out of `views`
/// (indexed `h − lo`) where the segment is blocked in slot h ([`blocked_among`]).
fn settle(
    vis: &WindowVisibility,
    lo: usize,
    items: &[(usize, Ray)],
    fans: bool,
    views: &mut [Option<View>],
) {
    let blocked = blocked_among(vis, lo, items, fans);
    for (h, _) in items {
        if blocked & (1 << (h - lo)) != 0 {
            views[h - lo] = None;
        }
    }
}

/// The frames (bit h − lo) in which each `(h, segment)` of `items` (segments from one origin)
/// is blocked in slot h: the whole fan at once where it settles them (few triangles come near
/// it: each segment is tested against those alone), else each half as a fan, and each segment
/// on its own where a fan of [`FAN_MIN`] or more does not settle it; where every segment is the
/// same (a camera that holds still), one query for all. The answers are each segment's own
/// test's.
pub(super) fn blocked_among(
    vis: &WindowVisibility,
    lo: usize,
    items: &[(usize, Ray)],
    fans: bool,
) -> u64 {
    // One segment for every frame (a camera that holds still over the window): one query
    // answers them all, the static world traced once and what moves for every frame at once.
    if fans
        && let Some((_, first)) = items.first()
        && items.len() > 1
        && items.iter().all(|(_, r)| same_segment(r, first))
    {
        let frames = items.iter().fold(0u64, |m, &(h, _)| m | 1 << (h - lo));
        return vis.blocked_in(first, lo, frames);
    }
    if fans && items.len() >= FAN_MIN {
        if let Some(blocked) = vis.blocked_fan(items) {
            return items
                .iter()
                .enumerate()
                .filter(|&(i, _)| blocked & (1 << i) != 0)
                .fold(0u64, |m, (_, &(h, _))| m | 1 << (h - lo));
        }
        if items.len() >= 2 * FAN_MIN {
            let (a, b) = items.split_at(items.len() / 2);
            return blocked_among(vis, lo, a, fans) | blocked_among(vis, lo, b, fans);
        }
    }
    items
        .iter()
        .filter(|(h, ray)| !vis.unoccluded(*h, ray))
        .fold(0u64, |m, &(h, _)| m | 1 << (h - lo))
}

/// Camera h's view of x1: where it lands and its density; `None` where h does not see x1.
struct View {
    c: CameraView,
    density: f32,
    /// The frame's own samples in the pixel where it sees x1.
    n: f32,
}

impl Window<'_> {
    /// The index of slot `h`'s pixel at `raster` (clamped to its film).
    fn pixel_at(&self, h: usize, raster: glam::Vec2) -> usize {
        let [w, hgt] = self.cameras[h].resolution();
        let x = (raster.x.max(0.0) as u32).min(w - 1);
        let y = (raster.y.max(0.0) as u32).min(hgt - 1);
        (y * w + x) as usize
    }

    /// True when slot `h` records its samples that escape to the background at `raster`
    /// ([`Self::slot_background`]).
    pub fn background_at(&self, h: usize, raster: glam::Vec2) -> bool {
        self.slot_background[h]
            .and_then(|c| c.get(self.pixel_at(h, raster)))
            .copied()
            .unwrap_or(false)
    }

    /// Slot `h`'s own samples in the pixel at `raster`.
    fn samples_at(&self, h: usize, raster: glam::Vec2) -> u32 {
        self.slot_samples[h]
            .and_then(|c| c.get(self.pixel_at(h, raster)))
            .copied()
            .unwrap_or(1)
    }

    /// The lanes of `cameras`' slots `source − k ..= source + k` (clipped to the pass), where
    /// every camera there is a still pinhole; `None` otherwise (views are then each camera's).
    pub fn lanes_of(cameras: &[Camera], source: usize, k: usize) -> Option<ViewLanes> {
        let (lo, hi) = window_range(source, k, cameras.len());
        ViewLanes::new(&cameras[lo..=hi])
    }

    /// True when `rec`'s own frame takes it alone, outside the splat: a narrow lobe where the
    /// source's window does not hold still (the negative control `narrow_everywhere` keeps it
    /// in the splat).
    pub fn own_alone(&self, rec: &Record) -> bool {
        rec.narrow && !self.still[self.source] && !self.narrow_everywhere
    }

    /// True when connection `c`'s path ends on a light whose emission alone changes and the
    /// pass reuses it scaled ([`Self::light_scale`]).
    fn scales(&self, c: &crate::integrator::bdpt::Connection) -> bool {
        c.scaled.is_some_and(|l| self.has_scales(l))
    }

    /// True when light `l`'s radiance in each frame of the window over the source's is here
    /// (`light_scales`).
    fn has_scales(&self, l: u32) -> bool {
        self.light_scales
            .get(l as usize)
            .is_some_and(|s| !s.is_empty())
    }

    /// True when a light of `frame` (the source's) whose emission alone changes has no scales
    /// here (`Reuse::no_light_scaling`, or a frame's radiance not a factor of the source's):
    /// its paths serve their own frame, shifted ones too (`Bdpt::with_scaled_lights_unshifted`).
    pub(crate) fn lacks_light_scales(&self, frame: &crate::world::FrameScene) -> bool {
        (0..frame.lights.len() as u32).any(|l| frame.light_is_scaled(l) && !self.has_scales(l))
    }

    /// What connection `c`'s estimate is scaled by in slot `g`: its light's radiance there over
    /// the source's where its path ends on a light whose emission alone changes
    /// (`Connection::scaled`, shifted or not), else 1 (and in the negative control that
    /// ignores the scaling).
    pub(super) fn connection_scale(&self, c: &Connection, g: usize) -> Rgb {
        match c.scaled.filter(|_| !self.light_scaling_ignored) {
            Some(l) => self.light_scale(l, g),
            None => Rgb::ONE,
        }
    }

    /// Light `l`'s radiance in slot `g` over the source's (1 in the source's own slot, and for
    /// a light whose emission does not change).
    fn light_scale(&self, l: u32, g: usize) -> Rgb {
        if g == self.source {
            return Rgb::ONE;
        }
        let (lo, _) = self.range(self.source, self.k);
        self.light_scales
            .get(l as usize)
            .and_then(|s| s.get(g - lo))
            .copied()
            .unwrap_or(Rgb::ONE)
    }

    /// What `rec`'s first vertex emits toward slot `g`'s camera: its emission, or for a
    /// background record where the lights at infinity scale, each one's share scaled by its
    /// radiance in `g`.
    fn background_emission(&self, rec: &Record, g: usize) -> Rgb {
        if rec.sky.is_empty() || self.light_scaling_ignored {
            return rec.emitted;
        }
        rec.sky
            .iter()
            .map(|&(l, e)| e * self.light_scale(l, g))
            .fold(Rgb::ZERO, |a, b| a + b)
    }

    /// How many frames' samples reach a reusable point in frame `g`: its window's.
    pub fn window_frames(&self, g: usize) -> f32 {
        let (lo, hi) = self.range(g, self.k);
        (hi - lo + 1) as f32
    }

    pub(super) fn range(&self, g: usize, k: usize) -> (usize, usize) {
        window_range(g, k, self.cameras.len())
    }

    /// Splats `rec` (reusable) into every frame of the window through `out`.
    /// Returns what belongs to the sample's own pixel but could not be placed through its own
    /// view (where the visibility test fails for the source itself at a grazing point): its
    /// whole estimate and its light components, which only the source produces there
    /// ([`Self::own_estimate`]). [`Record::narrow`] records (kept to frames whose window
    /// holds still) are left out of the offered and survived counts: whether a frame records
    /// them at all depends on whether a frame of its window holds still, which a chunk's handle may judge otherwise than the whole
    /// range, and the statistics in a written frame's header must not differ between them.
    pub fn splat(
        &self,
        rec: &Record,
        vis: &WindowVisibility,
        scratch: &mut Scratch,
        counts: &mut ReuseCounts,
        out: &mut impl FnMut(Splat),
    ) -> (Rgb, LightParts) {
        if !rec.carried.is_empty() {
            return self.splat_carried(rec, vis, scratch, counts, out);
        }
        let (offered, survived) = (counts.offered, counts.survived);
        let own = self.splat_counted(rec, vis, scratch, counts, out);
        if rec.narrow {
            (counts.offered, counts.survived) = (offered, survived);
        }
        own
    }

    fn splat_counted(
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
            wi_local,
            chains,
            blocked,
            sides,
            direction,
            evals,
            pdfs,
            q_shifted,
            pdf_window,
            q_path,
            direction_wi,
            walk_blocked,
            ..
        } = scratch;
        let bsdf = rec.bsdf;
        // The side of x1 the sample saw: the BSDF's (it reflects only there) or, on a light's
        // shape, the side toward the sample's camera (one-sided emitters emit only there).
        let front = bsdf.map_or_else(|| rec.ng * rec.ng.dot(rec.wo).signum(), |b| b.ng);
        let f = self.source;
        // The frames of the source's window: its targets, whose densities its own frame's
        // weights need (the pairwise weights need no others).
        let (lo, hi) = self.range(f, self.k);
        // The segments to the lenses leave x1 from one of its two sides.
        let origins = [offset_origin(rec.p, rec.ng), offset_origin(rec.p, -rec.ng)];
        // A background record whose lights at infinity scale, where this window has no scales
        // for them (`Reuse::no_light_scaling`): its own frame's alone.
        let sky_unscaled = rec.sky.iter().any(|&(l, _)| !self.has_scales(l));
        // Slot h's view of x1, `c` its camera's (`Camera::view`).
        let see = |h: usize, c: Option<crate::camera::CameraView>| {
            let cam = &self.cameras[h];
            let c = c?;
            // Seen from the same side as the sample saw it (the BSDF reflects only there),
            // and above the shading normal (below it the lobes are black: such a frame's
            // records carry nothing, so it cannot produce the path).
            if !(c.wi.dot(front) > 0.0) || bsdf.is_some_and(|b| !(b.frame.n.dot(c.wi) > 0.0)) {
                return None;
            }
            // A frame with exposure 0 records nothing either (its image is black).
            if !(cam.exposure() > 0.0) {
                return None;
            }
            if rec.at_infinity {
                // The background: a direction, taken by the frames that record the background
                // at the pixel where they see it (the others neither produce nor receive
                // it), its density the camera's of that direction; seen where the camera ray
                // along it escapes.
                if !self.background_unmasked && !self.background_at(h, c.raster)
                    || sky_unscaled && h != f
                {
                    return None;
                }
                let density = c.pdf_dir;
                if !(density > 0.0) || !density.is_finite() {
                    return None;
                }
                let n = self.samples_at(h, c.raster) as f32;
                // (Its camera ray runs to the far plane: what lies behind it, that ray does
                // not meet.)
                let ray = Ray::new(c.near_point, -c.wi, c.near_to_far, rec.time);
                return Some((View { c, density, n }, ray));
            }
            let cos = rec.ng.dot(c.wi).abs();
            let density = c.pdf_dir * cos / (c.dist * c.dist);
            if !(density > 0.0) || !density.is_finite() {
                return None;
            }
            let n = self.samples_at(h, c.raster) as f32;
            Some((View { c, density, n }, seg_to_lens(rec, &origins, &c)))
        };
        views.clear();
        pending.clear();
        let mut put = |h: usize, c| {
            views.push(see(h, c).map(|(view, ray)| {
                pending.push((h, ray));
                view
            }))
        };
        // (The background's far point lies behind any far clipping plane.)
        let depth_of = if rec.at_infinity {
            Depth::Background
        } else {
            Depth::Scene
        };
        match &self.lanes {
            Some(lanes) => lanes.views(rec.p, depth_of, |i, c| put(lo + i, c)),
            None => (lo..=hi).for_each(|h| {
                put(
                    h,
                    self.cameras[h].view(rec.p, rec.u_lens, rec.time, depth_of),
                )
            }),
        }
        // Whether each frame sees x1: one predicate for every frame, the source's own
        // included (the frames counted for a path must not depend on which frame produced
        // it), the segments from each side of x1 tested as fans first; the background's rays
        // from each lens, each in its own frame.
        if rec.at_infinity {
            for (h, ray) in pending.iter() {
                if !vis.unoccluded(*h, ray) {
                    views[*h - lo] = None;
                }
            }
            pending.clear();
        }
        let mut front_side = 0;
        for j in 0..pending.len() {
            if pending[j].1.origin == origins[0] {
                pending.swap(front_side, j);
                front_side += 1;
            }
        }
        let (a, b) = pending.split_at(front_side);
        for side in [a, b] {
            settle(vis, lo, side, self.fans, views);
        }
        // Each frame's density of x1, times the samples it takes where it sees x1.
        q.clear();
        q.extend(
            views
                .iter()
                .map(|v| v.as_ref().map_or(0.0, |v| v.n * v.density)),
        );
        self.blocked_paths(rec, vis, (lo, hi), chains, pending, (blocked, walk_blocked));
        wi_local.clear();
        sides.clear();
        let directions = distinct_directions(&rec.connections, direction);
        // The first BSDF's lobes, prepared to pair each target's view with every connection.
        let paired = bsdf.map(|b| b.paired());
        if let Some(b) = bsdf {
            wi_local.extend(rec.connections.iter().map(|c| b.to_local_above(c.wi)));
        }
        // The connections' terms for the paired evaluation, made when the first connection
        // outside a plain set is evaluated (a Lambert record whose connections every target
        // takes in its plain set needs none).
        let mut sides_ready = false;
        // A plain Lambert BSDF reflects the same toward every camera above it: the connections
        // a target weights by its whole window (stable, clear in its frames, light tracing not
        // competing) are summed once per such set and scaled per target. The set is a function
        // of the target's window alone (as is the order of the sum), so chunks stay bit-identical.
        let view_independent = bsdf.is_some_and(|b| !b.picks_lobe()) && rec.connections.len() <= 64;
        let mut plain_cache: Option<(u64, Rgb, LightParts)> = None;
        // The connections that qualify wherever their path is clear, and the frames any
        // connection is blocked in.
        let candidates = if view_independent {
            rec.connections
                .iter()
                .enumerate()
                .filter(|(_, c)| {
                    (c.stable || self.trust_every_path)
                        && !c.tracing.competes()
                        && !c.source_blocked
                })
                .fold(0u64, |set, (i, _)| set | 1 << i)
        } else {
            0
        };
        let any_blocked = blocked.iter().fold(0u64, |m, b| m | b);
        let own_exposure = self.cameras[f].exposure();
        // The source's own density: where its own frame does not see x1 under the predicate
        // every frame's weights use, no frame counts it as producing the path, so it goes to
        // no other frame (only its own estimate, to its own pixel).
        let q_own = q[f - lo];
        // A narrow lobe where the source's window does not hold still: its own frame takes
        // the sample's own estimate as if it were not recorded (`own_alone`).
        let taken_outside = self.own_alone(rec);
        if !(q_own > 0.0) {
            if taken_outside {
                return (Rgb::ZERO, LightParts::default());
            }
            return self.own_estimate(rec, blocked, f - lo);
        }
        let own_bit = 1u64 << (f - lo);
        // Each frame's first-BSDF density toward every distinct direction of a record whose
        // lobes are narrow (`Record::weighed_by_path`), where some connection's path density
        // depends on it (its direction out of x1 sampled by the BSDF: `Connection::share`):
        // the weights over frames then count each frame's density of the whole path, not of
        // x1 alone (module comment).
        let span = hi - lo + 1;
        pdf_window.clear();
        let directional =
            self.directional && rec.weighed_by_path && rec.connections.iter().any(path_weighted);
        if directional && let (Some(b), Some((pair, lobes_weight))) = (bsdf.as_ref(), paired) {
            pdf_window.resize(directions * span, 0.0);
            // Each distinct direction (in the BSDF's frame), then each frame's view of x1 once.
            direction_wi.clear();
            direction_wi.resize(directions, None);
            for (i, wi) in wi_local.iter().enumerate() {
                direction_wi[usize::from(direction[i])].get_or_insert(*wi);
            }
            for (j, v) in views.iter().enumerate() {
                let Some(wo) = v.as_ref().and_then(|v| b.to_local_above(v.c.wi)) else {
                    continue;
                };
                let side = pair.side(wo);
                for (dir, wi) in direction_wi.iter().enumerate() {
                    if let Some(Some(wi)) = wi {
                        pdf_window[dir * span + j] = pair.pdf(wo, &side, *wi) * lobes_weight;
                    }
                }
            }
        }
        // Connection c's density of its path in slot h over the source's, its direction `dir`.
        let rho = |c: &Connection, dir: usize, h: usize| -> f32 {
            let own = pdf_window[dir * span + (f - lo)];
            if !(own > 0.0) {
                return 1.0;
            }
            (1.0 - c.share) + c.share * (pdf_window[dir * span + (h - lo)] / own)
        };
        // The view direction (in the first BSDF's frame) the evaluations below were made for,
        // and the view's terms, made with the connections' (see `sides_ready`).
        let mut evaluated_for: Option<[u32; 3]> = None;
        let mut side_o = None;
        // A narrow lobe at x1 is reused only by frames whose whole window holds still (every
        // camera there sees x1 as theirs does): the source's own frame, where its window does
        // not, counts it as produced by itself alone (and takes it outside the splat), and no
        // other frame gives it one.
        let own_only = rec.narrow && !self.still[f];
        for g in lo..=hi {
            if taken_outside && g == f {
                continue;
            }
            if rec.narrow && g != f && !self.still[g] && !self.narrow_everywhere {
                continue;
            }
            // Every other frame of the window is offered the record; it survives where that
            // frame sees x1 (on its film, from the same side, unoccluded).
            if g != f {
                counts.offered += 1;
            }
            let Some(view) = &views[g - lo] else {
                continue;
            };
            // The source's own frame counting the record as produced by itself alone.
            let alone = own_only && g == f;
            let (wlo, whi) = self.range(g, self.k);
            let frames_g = if alone { 1.0 } else { (whi - wlo + 1) as f32 };
            // Light tracing counts the frames that sample a path other frames reuse.
            let g_frames = |c: &crate::integrator::bdpt::Connection| {
                if c.stable { frames_g } else { 1.0 }
            };
            let target_bit = 1u64 << (g - lo);
            // The pairwise weight (over the density p_g that `scale` carries) of a path clear
            // in both frames; its own frame's weight for a path blocked in `mask`'s frames.
            let neighbours = frames_g - 1.0;
            let clear = if alone {
                1.0 / q_own
            } else if g == f {
                own_weight(q, f - lo, neighbours, 0)
            } else {
                neighbour_weight(q_own, q[g - lo], neighbours)
            };
            let weight = |mask: u64| {
                if g == f && !alone {
                    own_weight(q, f - lo, neighbours, mask)
                } else {
                    clear
                }
            };
            if g == f {
                counts.effective += if alone {
                    1.0
                } else {
                    (q.iter().sum::<f32>() / q_own) as f64
                };
                counts.own_samples += 1;
            }
            let wo = view.c.wi;
            let scale = view.density * self.cameras[g].exposure() / own_exposure;
            // What the estimate weighs as a sample of g's pixel: its weight over frames for a
            // point that emits one (the weights of a path clear everywhere).
            let sample_weight = if self.received_source_density {
                q_own / views[f - lo].as_ref().map_or(1.0, |v| v.n) * clear
            } else {
                view.density * clear
            };
            let mut value = self.background_emission(rec, g) * (scale * clear);
            let mut parts = LightParts::default();
            let mut cached: Option<(u64, f32)> = None;
            let Some(bsdf) = bsdf.as_ref() else {
                // A light's shape: its emission is the whole estimate.
                push(self, g, view, (value, sample_weight), parts, counts, out);
                continue;
            };
            let wo_local = bsdf.to_local_above(wo);
            let (pair, lobes_weight) = paired.expect("a BSDF's paired lobes");
            // A target that sees x1 along the same direction as the last (a camera that holds
            // still) keeps its evaluations: they depend on that direction alone.
            let key = wo_local.map(|w| w.to_array().map(f32::to_bits));
            if key.is_none() || key != evaluated_for {
                evaluated_for = key;
                evals.clear();
                evals.resize(directions, None);
                pdfs.clear();
                pdfs.resize(directions, None);
                side_o = None;
            }
            // The frames a path must be clear in to take the clear weight: both ends of a reuse;
            // for the source's own frame, every frame of its window.
            let window_bits = if g == f {
                window_mask(0, hi - lo)
            } else {
                own_bit | target_bit
            };
            let plain_set = if !view_independent || wo_local.is_none() {
                0
            } else if any_blocked & window_bits == 0 {
                candidates
            } else {
                // Clear at both ends of the reuse (with blocked connections offered: a frame
                // counts as producing the path where its subpaths are clear, and g takes it
                // where its connection is clear too).
                let gate = |i: usize| {
                    if self.blocked_offered && !self.weighs_dropped {
                        (walk_blocked[i] & window_bits) | (blocked[i] & target_bit) == 0
                    } else {
                        blocked[i] & window_bits == 0
                    }
                };
                (0..blocked.len())
                    .filter(|&i| candidates & (1 << i) != 0 && gate(i))
                    .fold(0u64, |set, i| set | 1 << i)
            };
            if plain_set != 0 {
                let (sum, sum_parts) = match plain_cache {
                    Some((set, v, p)) if set == plain_set => (v, p),
                    _ => {
                        let (v, p) = self.plain_sum(rec, bsdf, wi_local, plain_set);
                        plain_cache = Some((plain_set, v, p));
                        (v, p)
                    }
                };
                let k = scale * clear;
                value += sum * k;
                if self.wants_parts {
                    for (p, q) in parts.0.iter_mut().zip(sum_parts.0) {
                        *p += q * k;
                    }
                }
            }
            for (i, ((c, &mask), &wi_l)) in rec
                .connections
                .iter()
                .zip(blocked.iter())
                .zip(wi_local.iter())
                .enumerate()
            {
                // (A plain set exists only for records of at most 64 connections.)
                if plain_set != 0 && plain_set & (1 << i) != 0 {
                    continue;
                }
                let stable =
                    c.stable || c.shift.is_some() || self.scales(c) || self.trust_every_path;
                // The frames counted as not producing the path: where it is blocked (with
                // blocked connections offered, for an unshifted one: where a segment of its
                // subpaths is).
                let offered = self.blocked_offered
                    && (c.stable || self.trust_every_path)
                    && c.shift.is_none();
                let weigh = if offered && !self.weighs_dropped {
                    walk_blocked[i]
                } else {
                    mask
                };
                let w = if let Some(start) = c.shift {
                    // A shifted path: the frames' densities of x1 scaled by their densities of
                    // the shifted part (relative to the source's).
                    if mask & (target_bit | own_bit) != 0 {
                        continue;
                    }
                    let entries = &rec.shifts[start as usize..][..hi - lo + 1];
                    shifted_weight(q, entries, (f - lo, g - lo), (neighbours, mask), q_shifted)
                } else {
                    // A path blocked at either end of the reuse is not this record's to give
                    // (with blocked connections offered: a subpath segment blocked at either
                    // end, or the connection in g); nor one blocked in its own frame to it.
                    let gives = if offered {
                        walk_blocked[i] & (target_bit | own_bit) == 0 && mask & target_bit == 0
                    } else {
                        mask & (target_bit | own_bit) == 0
                    };
                    if !stable && g != f || !gives || g == f && c.source_blocked {
                        continue;
                    }
                    if !stable {
                        // Only the frame itself produces this path.
                        1.0 / q_own
                    } else if weigh != 0 {
                        match cached {
                            Some((m, w)) if m == weigh => w,
                            _ => {
                                let w = weight(weigh);
                                cached = Some((weigh, w));
                                w
                            }
                        }
                    } else {
                        clear
                    }
                };
                // Weighed by each frame's density of the whole path where it depends on the
                // frame's view (not for a path the source's frame serves alone).
                let w = if directional
                    && !alone
                    && stable
                    && path_weighted(c)
                    && !(self.one_sided && g == f)
                {
                    let dir = usize::from(direction[i]);
                    if g == f {
                        q_path.clear();
                        q_path.extend(q.iter().enumerate().map(|(j, &q)| q * rho(c, dir, lo + j)));
                        own_weight(q_path, f - lo, neighbours, weigh)
                    } else {
                        neighbour_weight(q_own, q[g - lo] * rho(c, dir, g), neighbours)
                    }
                } else {
                    w
                };
                if !sides_ready {
                    sides.extend(wi_local.iter().map(|w| w.map(|w| pair.side(w))));
                    sides_ready = true;
                }
                let side_o = side_o.get_or_insert_with(|| wo_local.map(|w| pair.side(w)));
                if let Some(start) = c.shift.filter(|_| g != f) {
                    // The path shifted into g: its own direction from x1 and estimate.
                    let e = &rec.shifts[start as usize + (g - lo)];
                    let wi_g = bsdf.to_local_above(e.wi);
                    let (d, s) = match (wo_local, wi_g, &*side_o) {
                        (Some(a), Some(b), Some(o)) => pair.eval_split(a, o, b, &pair.side(b)),
                        _ => (Rgb::ZERO, Rgb::ZERO),
                    };
                    // g's own light tracing competes for the shifted path too (counting the
                    // camera-side strategies once: the path changes over the shot).
                    let to_g = if e.tracing.competes() {
                        let pdf = match (wo_local, wi_g, &*side_o) {
                            (Some(a), Some(b), Some(o)) if e.tracing.beyond > 0.0 => {
                                pair.pdf(a, o, b) * lobes_weight
                            }
                            _ => 0.0,
                        };
                        e.tracing
                            .factor(view.density, pdf, 1.0, self.power_heuristic)
                    } else {
                        1.0
                    };
                    let v = (d + s)
                        * lobes_weight
                        * e.rest
                        * (scale * w * to_g)
                        * self.connection_scale(c, g);
                    if v.is_finite() && v != Rgb::ZERO {
                        value += v;
                        if self.wants_parts {
                            parts.add(c.bounces, crate::material::bsdf::diffuse_share_of(d, s), v);
                        }
                    }
                    continue;
                }
                let dir = usize::from(direction[i]);
                let (d, s) = *evals[dir].get_or_insert_with(|| {
                    match (wo_local, wi_l, &*side_o, &sides[i]) {
                        (Some(a), Some(b), Some(o), Some(s)) => pair.eval_split(a, o, b, s),
                        _ => (Rgb::ZERO, Rgb::ZERO),
                    }
                });
                let f = (d + s) * lobes_weight;
                // g's own light tracing competes for this path too: its weight there, from g's
                // density of x1 and x1's density toward the next vertex seen from g.
                let to_g = if !c.tracing.competes() {
                    1.0
                } else if self.source_camera_weights {
                    let pdf = bsdf.pdf(rec.wo, c.wi);
                    c.tracing
                        .factor(rec.p_own, pdf, g_frames(c), self.power_heuristic)
                } else {
                    let pdf = if c.tracing.beyond > 0.0 {
                        *pdfs[dir].get_or_insert_with(|| match (wo_local, wi_l, &*side_o) {
                            (Some(a), Some(b), Some(o)) => pair.pdf(a, o, b) * lobes_weight,
                            _ => 0.0,
                        })
                    } else {
                        0.0
                    };
                    c.tracing
                        .factor(view.density, pdf, g_frames(c), self.power_heuristic)
                };
                let v = f * c.rest * (scale * w * to_g) * self.connection_scale(c, g);
                if !v.is_finite() || v == Rgb::ZERO {
                    continue;
                }
                value += v;
                if self.wants_parts {
                    parts.add(c.bounces, crate::material::bsdf::diffuse_share_of(d, s), v);
                }
            }
            push(self, g, view, (value, sample_weight), parts, counts, out);
        }
        (Rgb::ZERO, LightParts::default())
    }
}

impl Window<'_> {
    /// Whether other frames may take `c`'s path (the same in every frame, shifted, or scaled
    /// by its light), so its masks are read.
    fn trusted(&self, c: &Connection) -> bool {
        c.stable || c.shift.is_some() || self.scales(c) || self.trust_every_path
    }

    /// Per connection of `rec`, the frames of slots `lo ..= hi` (bit h − lo) in which its
    /// path is blocked, into `blocked`: the chains' masks once, then each connection's own
    /// segments; a shifted path where its frame's entry is not valid or one of its moved
    /// segments is blocked there. Into `walk_blocked`, those a segment of its subpaths is
    /// blocked in (its connection segment left out).
    fn blocked_paths(
        &self,
        rec: &Record,
        vis: &WindowVisibility,
        (lo, hi): (usize, usize),
        chains: &mut Vec<u64>,
        pending: &mut Vec<(usize, Ray)>,
        (blocked, walk_blocked): (&mut Vec<u64>, &mut Vec<u64>),
    ) {
        let f = self.source;
        // Frames (bit h − lo) in which each connection's path is blocked: the chains' masks
        // once, then each connection's own segments.
        blocked.clear();
        walk_blocked.clear();
        if rec.camera_chain.is_empty() && rec.light_chain.is_empty() {
            // No chain recorded (geometry that does not change, or a camera subpath that ends
            // at x1 with at most a light point): each link is still tested (a next-event
            // estimate from x1 past something that moves).
            for c in &rec.connections {
                blocked.push(match &c.link {
                    Some(r)
                        if self.trusted(c) && c.camera_segments == 0 && c.light_segments == 0 =>
                    {
                        vis.blocked(r, lo, hi)
                    }
                    _ => 0,
                });
                walk_blocked.push(0);
            }
        } else {
            // Only the segments some stable connection uses: a path through something that
            // changes serves its own frame alone, where it is clear by construction, so its
            // masks are never read.
            let trusted = |c: &&Connection| self.trusted(c);
            let (mut used_camera, mut used_light) = (0, 0);
            for c in rec.connections.iter().filter(trusted) {
                used_camera = used_camera.max(c.camera_segments as usize);
                used_light = used_light.max(c.light_segments as usize);
            }
            chains.clear();
            chains.extend(
                rec.camera_chain[..used_camera.min(rec.camera_chain.len())]
                    .iter()
                    .chain(&rec.light_chain[..used_light.min(rec.light_chain.len())])
                    .map(|r| vis.blocked(r, lo, hi)),
            );
            let (cm, lm) = chains.split_at(used_camera.min(rec.camera_chain.len()));
            for c in &rec.connections {
                if !trusted(&c) {
                    blocked.push(0);
                    walk_blocked.push(0);
                    continue;
                }
                let moved = c.moved_segments;
                let chain = cm[..c.camera_segments as usize]
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| moved & (1 << i) == 0)
                    .chain(
                        lm[..c.light_segments as usize]
                            .iter()
                            .enumerate()
                            .filter(|(i, _)| moved & (1 << (16 + i)) == 0),
                    )
                    .fold(0, |m, (_, b)| m | b);
                blocked.push(chain | c.link.as_ref().map_or(0, |r| vis.blocked(r, lo, hi)));
                walk_blocked.push(chain);
            }
        }
        // A shifted path is blocked where its frame's entry is not valid or one of its moved
        // segments is blocked in that frame (whatever blocks it there, static or moving); in
        // its own frame it is clear by construction.
        for (c, mask) in rec.connections.iter().zip(blocked.iter_mut()) {
            let Some(start) = c.shift else { continue };
            let entries = &rec.shifts[start as usize..][..hi - lo + 1];
            for side in 0..2 {
                // Each side's segments from one vertex, the same in every frame (the moved
                // one's neighbour), where they share an origin: tested as fans.
                pending.clear();
                for (i, e) in entries.iter().enumerate() {
                    let h = lo + i;
                    if h == f {
                        continue;
                    }
                    if !e.valid() {
                        *mask |= 1 << i;
                    } else if e.segments[side].t_max > 0.0 {
                        // (A light end's second segment is empty.)
                        pending.push((h, e.segments[side]));
                    }
                }
                while let Some(&(_, first)) = pending.first() {
                    let n = partition_by(pending, |r| r.origin == first.origin);
                    *mask |= blocked_among(vis, lo, &pending[..n], self.fans);
                    pending.drain(..n);
                }
            }
        }
    }

    /// The record's whole estimate for its own pixel, where its own frame does not see x1
    /// under the predicate every frame's weights use (a grazing point whose segment to the
    /// lens the visibility test finds blocked): every frame then counts the source as not
    /// producing its paths, so none reaches the source's frame from elsewhere and its own
    /// sample is their only producer (weight 1). Light tracing's share is taken off as the
    /// frame's own light tracing counts it: the window's frames for a stable path, once for a
    /// path through something that changes (see `Bdpt::with_multiplicity`). `own`: the
    /// source's bit in `blocked`.
    fn own_estimate(&self, rec: &Record, blocked: &[u64], own: usize) -> (Rgb, LightParts) {
        let mut value = rec.emitted;
        let mut parts = LightParts::default();
        let Some(b) = rec.bsdf else {
            return (value, parts);
        };
        let frames = if rec.narrow && !self.still[self.source] {
            1.0
        } else {
            self.window_frames(self.source)
        };
        for (c, mask) in rec.connections.iter().zip(blocked) {
            if mask & (1 << own) != 0 || c.source_blocked {
                continue;
            }
            // Light tracing counts the camera-side strategies once on a path that changes over
            // the shot (shifted or not), as the frame's own light tracing does.
            let stable = c.stable || self.trust_every_path;
            let pdf = b.pdf(rec.wo, c.wi);
            let m = if stable { frames } else { 1.0 };
            let v = b.eval(rec.wo, c.wi)
                * c.rest
                * c.tracing.factor(rec.p_own, pdf, m, self.power_heuristic);
            if !v.is_finite() {
                continue;
            }
            value += v;
            if self.wants_parts {
                parts.add(c.bounces, b.diffuse_share(rec.wo, c.wi), v);
            }
        }
        (value, parts)
    }

    /// Σ f(x1 → any view, wi) · rest over the connections in `set` (bit i: connection i) of a
    /// record whose first BSDF is plain Lambert, and their light components: what every target
    /// scales by its own density over its window's.
    fn plain_sum(
        &self,
        rec: &Record,
        bsdf: &crate::material::Bsdf,
        wi_local: &[Option<glam::Vec3>],
        set: u64,
    ) -> (Rgb, LightParts) {
        let mut sum = Rgb::ZERO;
        let mut parts = LightParts::default();
        for (i, (c, wi_l)) in rec.connections.iter().zip(wi_local).enumerate() {
            let Some(wi_l) = wi_l else { continue };
            if set & (1 << i) == 0 {
                continue;
            }
            let v = bsdf.eval_local(glam::Vec3::Z, *wi_l) * c.rest;
            if !v.is_finite() || v == Rgb::ZERO {
                continue;
            }
            sum += v;
            if self.wants_parts {
                parts.add(c.bounces, bsdf.diffuse_share(rec.wo, c.wi), v);
            }
        }
        (sum, parts)
    }
}

/// Numbers each connection's direction among the distinct directions of `connections` (bit
/// for bit: strategies through the same next vertex share it) into `out`, and returns how many
/// numbers it gave. The first [`SHARED_DIRECTIONS`] distinct directions are looked up; past
/// them a direction takes a number of its own.
fn distinct_directions(connections: &[Connection], out: &mut Vec<u16>) -> usize {
    out.clear();
    let mut seen = [[0u32; 3]; SHARED_DIRECTIONS];
    let (mut shared, mut n) = (0, 0);
    for c in connections {
        let key = c.wi.to_array().map(f32::to_bits);
        let at = match seen[..shared].iter().position(|w| *w == key) {
            Some(i) => i,
            None => {
                if shared < SHARED_DIRECTIONS {
                    seen[shared] = key;
                    shared += 1;
                }
                n += 1;
                n - 1
            }
        };
        out.push(at as u16);
    }
    n
}

/// How many distinct directions of a record's connections are looked up (see
/// [`distinct_directions`]).
const SHARED_DIRECTIONS: usize = 16;

/// True when connection `c` is weighed over frames by the whole path's density (which depends
/// on each frame's view through x1's BSDF density toward the next vertex): a path not shifted
/// (a shifted path's entries carry their own densities), whose direction out of x1 some
/// strategy samples by the BSDF. Where light tracing competes for it, the target's light
/// tracing keeps its factor and the frames split the rest.
fn path_weighted(c: &Connection) -> bool {
    c.share > 0.0 && c.shift.is_none()
}

/// The frames `g − k ..= g + k` of a shot of `n` frames, clipped to it.
pub(crate) fn window_range(g: usize, k: usize, n: usize) -> (usize, usize) {
    (g.saturating_sub(k), (g + k).min(n - 1))
}

/// The pairwise weight (over the target's density p_g, see the module's comment) of a
/// neighbour's record for a target: 1 / (M · q_source + q_target), M = `neighbours`, the
/// target's window's frames but itself.
fn neighbour_weight(q_source: f32, q_target: f32, neighbours: f32) -> f32 {
    1.0 / (neighbours * q_source + q_target)
}

/// The pairwise weight of a shifted path (over the target's density, as
/// [`neighbour_weight`] and [`own_weight`]) for the target at window index `g` from the source
/// at `own`: each frame's density of x1 (`q`) times its entry's density of the moved part of
/// the path relative to the source's ([`Shifted::density`]), `mask` the frames it is blocked
/// in; `products` holds those products for the source's own weight.
fn shifted_weight(
    q: &[f32],
    entries: &[Shifted],
    (own, g): (usize, usize),
    (neighbours, mask): (f32, u64),
    products: &mut Vec<f32>,
) -> f32 {
    if g == own {
        products.clear();
        products.extend(q.iter().zip(entries).map(|(&q, e)| q * e.density as f32));
        own_weight(products, own, neighbours, mask)
    } else {
        neighbour_weight(q[own], q[g] * entries[g].density as f32, neighbours)
    }
}

/// The pairwise weight of a frame's own record (over its density p_g, see the module's
/// comment): (1/M) Σ over the other frames h of its window of 1 / (M · q_h + q_g), `q` the
/// window's densities (bit i of `blocked`: `q[i]` taken as 0, the path being blocked there),
/// `own` the frame's index in it and M = `neighbours` = `q.len() − 1`. Summed in four running
/// sums in an order that depends only on the window, as chunks need.
fn own_weight(q: &[f32], own: usize, neighbours: f32, blocked: u64) -> f32 {
    let q_own = q[own];
    if q.len() < 2 {
        return 1.0 / q_own;
    }
    let mut acc = [0.0f32; 4];
    for (i, &v) in q.iter().enumerate() {
        if i != own {
            let v = if blocked & (1 << i) == 0 { v } else { 0.0 };
            acc[i % 4] += 1.0 / (neighbours * v + q_own);
        }
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) / neighbours
}

/// Bits `a ..= b` set.
fn window_mask(a: usize, b: usize) -> u64 {
    let span = b - a + 1;
    let ones = if span >= 64 {
        u64::MAX
    } else {
        (1u64 << span) - 1
    };
    ones << a
}

/// Hands target `g` its contribution at the pixel where x1 lands.
fn push(
    win: &Window,
    g: usize,
    view: &View,
    (value, weight): (Rgb, f32),
    parts: LightParts,
    counts: &mut ReuseCounts,
    out: &mut impl FnMut(Splat),
) {
    if g != win.source {
        counts.survived += 1;
    }
    let [w, h] = win.cameras[g].resolution();
    let (x, y) = (view.c.raster.x.floor(), view.c.raster.y.floor());
    if !(x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32 && value.is_finite()) {
        return;
    }
    out(Splat {
        slot: g,
        pixel: y as u32 * w + x as u32,
        value,
        parts,
        weight,
    });
}

/// Moves the items whose segment `keep` accepts to the front (in no particular order);
/// returns how many.
pub(super) fn partition_by(items: &mut [(usize, Ray)], keep: impl Fn(&Ray) -> bool) -> usize {
    let mut n = 0;
    for j in 0..items.len() {
        if keep(&items[j].1) {
            items.swap(n, j);
            n += 1;
        }
    }
    n
}

/// True when two segments are the same to the bit (what one ray test answers for both).
fn same_segment(a: &Ray, b: &Ray) -> bool {
    a.origin.to_array().map(f32::to_bits) == b.origin.to_array().map(f32::to_bits)
        && a.dir.to_array().map(f32::to_bits) == b.dir.to_array().map(f32::to_bits)
        && a.t_max.to_bits() == b.t_max.to_bits()
        && a.time.to_bits() == b.time.to_bits()
}

/// The segment from x1 to camera h's lens, ending at the near plane like a light-tracing
/// connection (what clipping removes from the camera's view blocks nothing); as
/// `FrameScene::segment` builds it. `origins`: x1 moved off its surface along its geometric
/// normal and against it.
fn seg_to_lens(rec: &Record, origins: &[glam::Vec3; 2], c: &CameraView) -> Ray {
    let d = c.near_point - rec.p;
    let o = origins[usize::from(!(rec.ng.dot(d) > 0.0))];
    Ray::new(o, c.near_point - o, 1.0 - 1e-5, rec.time)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ over the frames h of target g's window that produce a path (q_h > 0, clear in h) of
    /// q_h times h's weight for g: one for a consistent set of weights.
    fn weight_sum(q: &[f32], g: usize, blocked: u64, pairwise: bool) -> f32 {
        let m = (q.len() - 1) as f32;
        let clear = |h: usize| blocked & (1 << h) == 0 && q[h] > 0.0;
        (0..q.len())
            .filter(|&h| clear(h))
            .map(|h| {
                let w = if !pairwise {
                    // The wrong variant: each source weighted against its own density alone.
                    1.0 / (m * q[h] + q[h])
                } else if h == g {
                    own_weight(q, g, m, blocked)
                } else {
                    neighbour_weight(q[h], q[g], m)
                };
                q[h] * w
            })
            .sum()
    }

    /// Uniform numbers in [0, 1): the sampler's hash of a counter, from `seed`.
    fn uniforms(seed: u32) -> impl FnMut() -> f32 {
        let mut counter = 0u32;
        move || {
            counter += 1;
            (crate::sampling::sobol::hash(counter ^ seed) >> 8) as f32 / (1u32 << 24) as f32
        }
    }

    /// `n` frames' densities of a point, each 0 (the frame does not see it) with probability
    /// `unseen`, else in (0.01, 10.01).
    fn densities(n: usize, unseen: f32, next: &mut impl FnMut() -> f32) -> Vec<f32> {
        (0..n)
            .map(|_| {
                if next() < unseen {
                    0.0
                } else {
                    0.01 + 10.0 * next()
                }
            })
            .collect()
    }

    #[test]
    fn connections_share_the_evaluation_of_a_direction_only_when_it_is_the_same() {
        // Strategies through one camera vertex x2 leave x1 along one direction and share its
        // number; every other direction gets its own, past the looked-up ones too; a direction
        // that differs in one bit is another direction.
        use crate::integrator::bdpt::LightTracing;
        let c = |wi: glam::Vec3| Connection {
            scaled: None,
            share: 0.0,
            wi,
            rest: Rgb::ONE,
            bounces: 1,
            camera_segments: 0,
            light_segments: 0,
            link: None,
            stable: true,
            tracing: LightTracing::default(),
            shift: None,
            moved_segments: 0,
            source_blocked: false,
        };
        let x = glam::Vec3::X;
        let nudged = glam::Vec3::new(f32::from_bits(1.0f32.to_bits() + 1), 0.0, 0.0);
        let mut out = Vec::new();
        let conns = [
            c(x),
            c(glam::Vec3::Y),
            c(x),
            c(nudged),
            c(glam::Vec3::Y),
            c(x),
        ];
        assert_eq!(distinct_directions(&conns, &mut out), 3);
        assert_eq!(out, [0, 1, 0, 2, 1, 0]);
        let many: Vec<Connection> = (0..SHARED_DIRECTIONS + 4)
            .map(|i| c(glam::Vec3::new(i as f32, 1.0, 0.0)))
            .chain([c(glam::Vec3::new(0.0, 1.0, 0.0))])
            .collect();
        let n = distinct_directions(&many, &mut out);
        assert_eq!(n, SHARED_DIRECTIONS + 4);
        let ids: std::collections::HashSet<u16> = out[..n].iter().copied().collect();
        assert_eq!(ids.len(), n);
        assert_eq!(out[n], 0);
    }

    #[test]
    fn pairwise_weights_over_source_frames_sum_to_one() {
        // Random windows of densities (some frames not seeing x1, some paths blocked): the
        // target's own weight and its neighbours' add up to one for every path it sees; the
        // negative control, each frame's estimate averaged as if all frames had its density,
        // does not.
        let mut next = uniforms(0);
        let mut wrong = 0;
        for trial in 0..500 {
            let len = 1 + trial % 31;
            let q = densities(len, 0.2, &mut next);
            let g = (next() * len as f32) as usize % len;
            if q[g] == 0.0 {
                continue;
            }
            let blocked = (0..len).fold(0u64, |m, h| {
                if h != g && next() < 0.15 {
                    m | 1 << h
                } else {
                    m
                }
            });
            let sum = weight_sum(&q, g, blocked, true);
            assert!(
                (sum - 1.0).abs() < 1e-4,
                "{q:?} g {g} blocked {blocked:b}: {sum}"
            );
            if (weight_sum(&q, g, blocked, false) - 1.0).abs() > 1e-3 {
                wrong += 1;
            }
        }
        assert!(
            wrong > 300,
            "the wrong weights summed to one in all but {wrong} windows"
        );
        // Equal densities: the balance heuristic's 1 / (M + 1) for every frame.
        let q = [2.0f32; 7];
        assert!((own_weight(&q, 3, 6.0, 0) * 2.0 - 1.0 / 7.0).abs() < 1e-6);
    }

    #[test]
    fn pairwise_weights_sum_to_one_across_a_shot_with_clipped_windows() {
        // Whole shots: for every target g, its window's frames (clipped at the shot's ends, so
        // neighbouring frames have windows of different sizes) that see x1 and where the path
        // is clear each weight the path as `splat` does (a neighbour by `neighbour_weight`
        // with the target's window size, g itself by `own_weight` over its window), and the
        // weights add up to one. Negative control: the source's window size in place of the
        // target's fails at the ends of the shot.
        let mut next = uniforms(0x5bd1_e995);
        let mut wrong = 0;
        for trial in 0..400 {
            let n = 2 + trial % 39;
            let k = 1 + (next() * 15.0) as usize % 15;
            let q = densities(n, 0.25, &mut next);
            // Frames the path is blocked in (a target is never blocked for itself).
            let blocked: Vec<bool> = (0..n).map(|_| next() < 0.2).collect();
            let size = |g: usize| {
                let (lo, hi) = window_range(g, k, n);
                (hi - lo) as f32
            };
            for g in (0..n).filter(|&g| q[g] > 0.0 && !blocked[g]) {
                let (lo, hi) = window_range(g, k, n);
                let mask = (lo..=hi)
                    .filter(|&h| blocked[h])
                    .fold(0u64, |m, h| m | 1 << (h - lo));
                let m_g = size(g);
                let sum = |m_of_source: &dyn Fn(usize) -> f32| -> f32 {
                    (lo..=hi)
                        .filter(|&h| q[h] > 0.0 && !blocked[h])
                        .map(|h| {
                            q[h] * if h == g {
                                own_weight(&q[lo..=hi], g - lo, m_g, mask)
                            } else {
                                neighbour_weight(q[h], q[g], m_of_source(h))
                            }
                        })
                        .sum()
                };
                let right = sum(&|_| m_g);
                assert!(
                    (right - 1.0).abs() < 1e-4,
                    "n {n} k {k} g {g}: {right} ({q:?}, blocked {blocked:?})"
                );
                if (sum(&|h| size(h)) - 1.0).abs() > 1e-3 {
                    wrong += 1;
                }
            }
        }
        assert!(
            wrong > 50,
            "the source's window size summed to one in all but {wrong}"
        );
    }

    #[test]
    fn an_own_weight_does_not_depend_on_blocked_frames_outside_its_window() {
        // A path blocked only in frames outside a frame's window takes the weight of a clear
        // path, to the bit (chunks rendered with handles depend on it); the four running sums
        // give the plain sum's value; and a blocked frame inside the window counts as not
        // seeing x1.
        let q: Vec<f32> = (0..31)
            .map(|i| 0.1 + (i as f32 * 0.37).sin().abs())
            .collect();
        let plain = |w: &[f32], own: usize, m: f32| -> f32 {
            w.iter()
                .enumerate()
                .filter(|&(i, _)| i != own)
                .map(|(_, &v)| 1.0 / (m * v + w[own]))
                .sum::<f32>()
                / m
        };
        for (a, b) in [(0, 30), (3, 17), (10, 12), (29, 30)] {
            let window = &q[a..=b];
            let (own, m) = (b - a, (b - a) as f32);
            let clear = own_weight(window, own, m, 0);
            let outside = !window_mask(0, b - a);
            assert_eq!(
                clear.to_bits(),
                own_weight(window, own, m, outside).to_bits()
            );
            let expected = plain(window, own, m);
            assert!((clear - expected).abs() < 1e-5 * expected);
            let mut first_unseen = window.to_vec();
            first_unseen[0] = 0.0;
            let inside = own_weight(window, own, m, 1);
            let expected = plain(&first_unseen, own, m);
            assert!((inside - expected).abs() < 1e-5 * expected);
        }
        assert_eq!(window_mask(2, 4), 0b11100);
        assert_eq!(window_mask(0, 63), u64::MAX);
    }
}
