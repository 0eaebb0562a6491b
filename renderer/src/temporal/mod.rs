//! The multi-frame pass: a shot range rendered in one pass, each camera sample reused by the
//! frames around it (Havran et al. 2003; Méndez-Feliu, Sbert and Szirmay-Kalos 2006).
//!
//! Every frame traces its own BDPT samples, in reuse mode: each strategy through the first
//! vertex x1 carries the MIS weight of the estimator that starts at x1 (which does not depend
//! on the camera) and what takes it to any camera's weight against light tracing
//! ([`crate::integrator::bdpt::LightTracing`]). Each sample of source frame f is then splatted
//! into every frame g of its window f − K ..= f + K where the path exists unchanged
//! ([`reuse`]): x1 seen from g's camera at the sample's lens position and time, the first BSDF
//! re-evaluated for g's view direction, weighted by pairwise MIS over the source frames'
//! densities of x1 (the source's and the target's alone; [`reuse`]) and by 1 − g's own
//! light-tracing weight for the path. Light tracing
//! onto the lens (t = 1) serves each frame's own camera, its weight counting the camera-side
//! strategies as often as the window's frames sample them; but a caustic (a light vertex
//! reached through glass, on a path the same in every frame), which light tracing alone finds,
//! is traced onto the lens of every frame of the window, its weight shared between the frames
//! that trace the same light subpath ([`tracing`]). The weights over source frames,
//! strategies and light tracing sum to one for every path, so each frame converges to its own
//! frame-by-frame answer. What each pixel receives is then divided by what it weighs together
//! (whose expectation is the reused part's area; dividing by it takes out the noise of how
//! many samples of each other frame land in the pixel) and scaled by that part's area as the
//! frame's own samples measure it ([`crate::film::Film::received_scale`]).
//!
//! Sources are processed in time order; target g's film receives sources g − K ..= g + K in
//! that order, each source's tiles in tile order: a frame's pixels do not depend on the thread
//! count, and a chunk rendered with K frames of handles each side is bit-identical to the same
//! frames of the whole range. The films alive are the 2K + 1 targets of the current source,
//! held by a [`WindowFilms`] ([`crate::film::window`]); [`window`] picks the default K.
//!
//! A first hit on an object that moves rigidly is reused carried with its object: x1 placed
//! where each frame poses it, seen from that frame's lens, every strategy through it shifted
//! with x1 as the moved vertex ([`crate::integrator::bdpt::shift`]; strategies the shift does
//! not move serve their own frame). One on a deforming mesh serves its own frame
//! ([`FirstCarry`]: carried, it did not pay).
//!
//! What is not reused (served by the sample's own frame only, so never stale): first hits on
//! lights that change, on moving objects whose texture coordinates or colours animate or
//! whose lobes are narrow, on glass, on the background where nothing but the background is
//! near or where a light at infinity changes other than by scaling with the others (a stable
//! light's shape is reused: its emission is the whole estimate), on narrow specular lobes
//! except in frames whose whole window's camera holds still (every frame there sees them
//! along the same direction); paths through lights whose visibility or size changes, or whose emission
//! changes other than by a positive factor per channel, or blocked in the target frame. A path
//! whose only change over the shot is the emission of the light it ends on (a flickering
//! practical, a light fading up) is the same path in every frame: it is reused scaled by that
//! light's radiance in the target frame over the source's (the pass picks such lights by
//! their peak power over the shot, so light selection is the same in every frame). A path
//! whose one vertex that changes (x1 included; the emission of a light at a finite place, as
//! above, not counted: the path is then shifted and scaled both) lies on an object that moves
//! or deforms, or is its light end on a light that moves, is reused shifted: that vertex
//! carried with its object (by its transform, or by its triangle and barycentric coordinates
//! on a deforming mesh) or its light (by its place on the light's shape) into the target
//! frame, the path re-evaluated and re-weighted there ([`crate::integrator::bdpt::shift`]).
//! The shapes of moving lights, which the multi-frame visibility structure does not hold, are
//! tested in each frame beside it. A stable path whose connection segment only something that
//! moves blocks in its own frame (a shadow ray into the moving ball's shadow) is recorded as if
//! clear and goes to the frames that find that segment clear; so every frame's weights count
//! a frame as producing a path wherever that frame's subpaths are clear, whatever blocks the
//! connection there ([`crate::integrator::bdpt::Connection::source_blocked`]).
//!
//! Whether each frame of the window sees x1 is one segment per camera, tested as fans first
//! ([`crate::accel::fan`]: one traversal clears all of them where nothing comes near their
//! hull). A frame's own samples draw consecutive blocks of one sequence that every frame of the
//! shot shares (`Sequence`), so reused samples stratify together.

mod reuse;
mod topup;
mod tracing;
mod visibility;
mod window;

use std::collections::HashMap;

use glam::UVec2;
use rayon::prelude::*;

pub use reuse::ReuseCounts;
pub use window::{FILM_BUDGET, MOVING_LIGHT_TURN, a_light_changes, default_window};

use crate::aov::{Aov, MotionVectors, first_hit_of};
use crate::camera::Camera;
use crate::film::{CryptoIds, Tile, WindowFilms, WindowSplats};
use crate::geometry::Rgb;
use crate::integrator::bdpt::record::MIN_REUSE_ROUGHNESS;
use crate::integrator::bdpt::{Bdpt, FirstCarry, Record, ShiftWindow};
use crate::integrator::{FrameImage, IntegratorKind, RenderSettings, frame_key, tiles};
use crate::sampling::Sampler;
use crate::world::{FrameOptions, FrameScene, Scene};
use reuse::{Splat, Window};
use visibility::WindowVisibility;

/// The most frames each side a sample is reused in: a window's frames, ±K around a source,
/// are one 64-bit mask.
pub const MAX_WINDOW: u32 = 15;

/// Which numbers a pass frame's samples draw. A frame's own samples of a pixel (the first
/// `spp`) are samples `n · spp ..` of one Owen-scrambled Sobol sequence per pixel that every
/// frame of the shot shares, `n` the frame's time code rounded down (frames between whole time
/// codes share another sequence per fraction, so no two frames draw the same numbers; the time
/// code, not the frame's place in the job, so every chunk agrees): where a point holds still on
/// the screen, what its pixel receives from the window's frames is consecutive blocks of one
/// sequence, stratified together, instead of independently scrambled sets (the dolly's error
/// at 8 spp 0.0087 → 0.0083, at 1 spp 0.0344 → 0.0303; `bench/README.md`). A pixel that takes
/// top-up samples (more than `spp`: where its footprint is not all reused, [`topup`]) draws all
/// of them, its first `spp` too, as samples `0 ..` of the frame's own sequence: what only its
/// own samples serve is then one stratified set, as frame by frame's is, not a shared block
/// with the rest appended (the spinning pyramids' own pixels at 4 spp × 4: RMSE 0.0429 →
/// 0.0366, frame by frame's at 16 spp 0.0363). Both depend on the frame, pixel and sample
/// alone, never on the chunk or thread. Without `seed_per_frame` every frame draws the same
/// numbers, as frame by frame does.
#[derive(Clone, Copy, Debug)]
struct Sequence {
    shared_key: u32,
    offset: u32,
    own_key: u32,
}

impl Sequence {
    /// Seeds the shot-wide sequences (with the fraction of a frame's time code).
    const SHARED: u32 = 0x5eed_0f5e;

    /// The frame at time code `time`, `own_key` its [`frame_key`].
    fn of(time: f64, own_key: u32, settings: &RenderSettings) -> Self {
        if !settings.seed_per_frame {
            return Self {
                shared_key: own_key,
                offset: 0,
                own_key,
            };
        }
        let whole = time.floor();
        let fraction = (time - whole) as f32;
        Self {
            shared_key: crate::sampling::sobol::hash_combine(Self::SHARED, fraction.to_bits()),
            offset: (whole as i64 as u32).wrapping_mul(settings.spp),
            own_key,
        }
    }

    /// The sequence (its key) and the index in it of sample `i` of a pixel that takes `taken`
    /// samples, `spp` of them its nominal ones.
    fn draw(&self, i: u32, spp: u32, taken: u32) -> (u32, u32) {
        if taken <= spp {
            (self.shared_key, self.offset + i)
        } else {
            (self.own_key, i)
        }
    }
}

/// What the pass did for one frame, for the log and the EXR header.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameStats {
    /// Frames each side reused (0: frame by frame).
    pub window: u32,
    pub counts: ReuseCounts,
    /// Own camera samples per pixel.
    pub spp: u32,
}

impl FrameStats {
    /// Share of the (sample, other frame) pairs whose first vertex that frame saw.
    pub fn survived(&self) -> f64 {
        if self.counts.offered == 0 {
            0.0
        } else {
            self.counts.survived as f64 / self.counts.offered as f64
        }
    }

    /// Effective samples per pixel, own and reused: the frame's samples times the mean ratio of
    /// the window's density of their first vertices to the frame's own.
    pub fn effective_spp(&self) -> f64 {
        if self.counts.own_samples == 0 {
            self.spp as f64
        } else {
            self.spp as f64 * self.counts.effective / self.counts.own_samples as f64
        }
    }
}

/// The frames of a pass: slots (positions in `frames`, indices into the shot's frames in time
/// order), of which `write` are handed back; the others are handles, rendered to feed reuse.
pub struct Range<'f> {
    pub frames: &'f [usize],
    pub write: std::ops::Range<usize>,
    /// Per slot, the shot frame at the next time code, for closed-shutter motion vectors.
    pub next: &'f [Option<usize>],
}

/// Why reuse was turned off for a pass, if it was.
pub fn reuse_blocker(
    scene: &Scene,
    settings: &RenderSettings,
    options: &FrameOptions,
) -> Option<String> {
    if settings.integrator != IntegratorKind::Bdpt {
        return Some(
            "the path tracer renders frame by frame (reuse needs --integrator bdpt)".into(),
        );
    }
    if settings.strategy_images {
        return Some("strategy images are per frame".into());
    }
    let cam = Camera::new(&scene.desc, 0, options.resolution);
    if !cam.connectible() {
        return Some("an orthographic camera sees each point along one direction only".into());
    }
    if !scene.light_sampling_is_stable() && scene.has_delta_caustics() {
        // The pass then leaves light tracing out, and nothing else finds those caustics.
        return Some(
            "light sampling changes between frames (an emissive surface that moves, deforms \
             or blinks, or a light that changes) while a light without size shines on glass: \
             its caustics need light tracing, which the pass cannot weigh across frames then"
                .into(),
        );
    }
    None
}

/// How the pass reuses samples.
#[derive(Clone, Copy, Debug, Default)]
pub struct Reuse {
    /// Frames each side a sample is reused in (0: frame by frame, the baseline).
    pub window: u32,
    /// A deliberately wrong variant for the tests' negative controls: every path counts as
    /// unchanged in every frame (moving lights and blockers ignored). Never set it otherwise.
    #[doc(hidden)]
    pub trust_every_path: bool,
    /// A deliberately wrong variant for the tests' negative controls: reused samples keep the
    /// light-tracing weight of the camera that took them instead of the target's. Never set
    /// it otherwise.
    #[doc(hidden)]
    pub source_camera_weights: bool,
    /// A deliberately wrong variant for the tests' negative controls: no light tracing onto
    /// the lens (what only it finds, caustics of point lights through glass, goes missing).
    /// Never set it otherwise.
    #[doc(hidden)]
    pub no_light_tracing: bool,
    /// Light tracing onto the lenses even where nothing can focus light (which the pass
    /// otherwise leaves to the camera side: [`Scene::may_focus_light`]): for the tests of its
    /// weights on broad glossy lobes, and for side-by-side benches.
    #[doc(hidden)]
    pub light_tracing_always: bool,
    /// A deliberately wrong variant for the tests' negative controls: first vertices with
    /// narrow lobes go to every frame of the window, as if every window held still, while
    /// frames whose window does not keep counting them as their own alone. Never set it
    /// otherwise.
    #[doc(hidden)]
    pub narrow_everywhere: bool,
    /// Paths weighed over frames by each frame's density of x1 alone, as before the weights
    /// counted the whole path's density (its first BSDF's density toward the next vertex seen
    /// from each frame, [`reuse`]), and first vertices with narrow lobes kept to their frame
    /// under a moving camera: the baseline that is measured against.
    pub weights_by_x1: bool,
    /// A deliberately wrong variant for the tests' controls: narrow lobes reused by every
    /// frame, weighed by the densities of x1 alone (unbiased, but another camera's samples of
    /// a highlight then weigh as much as the target's own). Never set it otherwise.
    #[doc(hidden)]
    pub narrow_by_x1: bool,
    /// A deliberately wrong variant for the tests' negative controls: the whole path's
    /// densities in a neighbour's weights, x1's alone in a frame's own (weights that no longer
    /// add up to one). Never set it otherwise.
    #[doc(hidden)]
    pub path_weights_one_sided: bool,
    /// Each pixel's reused estimates added as they are, not divided by what they weigh
    /// together (`film::Film::received_scale`): the baseline that is measured against
    /// (unbiased, noisier: how many samples of each other frame a pixel receives is random).
    pub unnormalised: bool,
    /// A deliberately wrong variant for the tests' negative controls: what a reused estimate
    /// weighs as a sample of its pixel takes the source camera's density of the point, not the
    /// target's (so what a pixel's samples weigh together no longer measures the area of its
    /// reused part). Never set it otherwise.
    #[doc(hidden)]
    pub received_source_density: bool,
    /// Paths through objects that move rigidly serve their own frame alone, as they did
    /// before the shift ([`crate::integrator::bdpt::shift`]): the baseline it is measured
    /// against.
    pub no_shift: bool,
    /// First vertices on objects that move or deform serve their own frame alone, as they
    /// did before they were carried with their object ([`reuse`]'s `carried`): the baseline
    /// that is measured against.
    pub first_kept: bool,
    /// First vertices on deforming meshes are carried too (by triangle and barycentric
    /// coordinates), not only those on objects that move rigidly
    /// ([`crate::integrator::bdpt::FirstCarry`]): the variant that was measured against.
    pub deforming_carried: bool,
    /// A stable path whose connection segment something that moves blocks in the sample's
    /// own frame is dropped there, as before such paths went to the frames that find that
    /// segment clear ([`crate::integrator::bdpt::Connection::source_blocked`]): the baseline
    /// that is measured against.
    pub blocked_dropped: bool,
    /// A deliberately wrong variant for the tests' negative controls: blocked connections go
    /// to the frames that find them clear, but every frame's weights still count a frame whose
    /// connection segment is blocked as not producing the path (so such paths are counted
    /// twice over). Never set it otherwise.
    #[doc(hidden)]
    pub blocked_weighed_as_dropped: bool,
    /// A deliberately wrong variant for the tests' negative controls: shifted paths keep the
    /// source's throughput and weight. Never set it otherwise.
    #[doc(hidden)]
    pub shift_unweighted: bool,
    /// Paths that end on a light whose emission alone changes serve their own frame alone, as
    /// before they were reused scaled by the light's radiance ([`reuse`]): the baseline that
    /// is measured against.
    pub no_light_scaling: bool,
    /// A deliberately wrong variant for the tests' negative controls: such paths reused
    /// unscaled (the source's emission kept). Never set it otherwise.
    #[doc(hidden)]
    pub light_scaling_ignored: bool,
    /// A deliberately wrong variant for the tests' negative controls: a camera path that
    /// escapes where the lights at infinity scale counted whole as the first one's path, not
    /// split among them by their radiance along it. Never set it otherwise.
    #[doc(hidden)]
    pub escapes_unsplit: bool,
    /// Camera rays that escape to the background served by their own frame alone, as before
    /// the pass recorded them (`Bdpt::with_background_records`): the baseline it is measured
    /// against.
    pub background_kept: bool,
    /// A deliberately wrong variant for the tests' negative controls: a background record's
    /// weights over frames count every frame that sees its direction, not only those that
    /// record the background at the pixel there. Never set it otherwise.
    #[doc(hidden)]
    pub background_unmasked: bool,
    /// Light tracing onto the source's own lens alone, as before it reached every lens of the
    /// window ([`crate::integrator::bdpt::traced`]): the baseline it is measured against.
    pub own_lens_tracing: bool,
    /// A deliberately wrong variant for the tests' negative controls: each source's light
    /// tracing onto another frame's lens takes the whole weight, not its share of the
    /// window's. Never set it otherwise.
    #[doc(hidden)]
    pub traced_unshared: bool,
    /// A deliberately wrong variant for the tests' negative controls: the source's own light
    /// tracing onto its lens takes 1 / |W| of the weight even where something that moves
    /// blocks the subpath in its neighbours (which then cannot trace it). Never set it
    /// otherwise.
    #[doc(hidden)]
    pub traced_blind_share: bool,
    /// Trace every frame of the window on its own instead of the multi-frame visibility
    /// structure: the reference it is tested against (same answers, far slower).
    pub per_frame_visibility: bool,
    /// Every camera's view of a first vertex on its own instead of eight at a time in lanes
    /// (`camera::ViewLanes`): the reference the lanes are tested against (same answers).
    pub scalar_views: bool,
    /// Every camera's segment to a first vertex tested on its own instead of the window's
    /// segments as fans (`accel::fan`): the reference the fans are tested against (same
    /// answers).
    pub segment_visibility: bool,
    /// Pixels whose footprint no other frame can reuse in full, or on a light's edge, take
    /// this many times the samples ([`topup`]); 0 or 1: none. Default [`TOPUP`].
    pub topup: Option<u32>,
}

/// Default top-up factor: pixels that get no reused samples over all or part of their footprint,
/// and pixels on the edge of a light seen directly, take 4× their own ([`topup`]).
pub const TOPUP: u32 = 4;

/// True when the pass with `reuse` traces light onto the window's lenses in `scene`. Light
/// tracing's weights travel between frames only where light sampling is the same in every
/// frame; elsewhere the pass leaves light tracing out (as unbiased, caustics then come from
/// the camera side only). Nor where nothing can focus light (no glass, no strong specular lobe
/// below the reuse roughness): broad lobes blur light, a plastic's 4 % reflects little, camera
/// paths find that light as well, and light tracing onto the window's lenses would cost
/// without paying, or even add variance (bench/README.md, temporal section, "glowing panel").
fn traces_light(scene: &Scene, reuse: &Reuse) -> bool {
    !reuse.no_light_tracing
        && scene.light_sampling_is_stable()
        && (reuse.light_tracing_always || scene.may_focus_light(MIN_REUSE_ROUGHNESS))
}

/// True when the pass with `reuse` reuses first vertices with narrow lobes in every frame of
/// the window ([`crate::integrator::bdpt::Bdpt::with_narrow_reuse`]): where light sampling is
/// the same in every frame (the weights by the whole path's density read every frame's density
/// of the path with the source's light sampling). Light tracing, where it runs, keeps its
/// share of each path (its factor at the target, `LightTracing::factor`); the frames split the
/// rest by those weights.
pub(crate) fn reuses_narrow_lobes(scene: &Scene, reuse: &Reuse) -> bool {
    scene.light_sampling_is_stable() && (!reuse.weights_by_x1 || reuse.narrow_by_x1)
}

/// Renders `range`, reusing each sample in the frames of its window, and hands each written
/// frame to `on_frame` in order as soon as no later source can add to it.
#[allow(clippy::too_many_arguments)]
pub fn render_range<E>(
    scene: &Scene,
    range: &Range,
    options: &FrameOptions,
    settings: &RenderSettings,
    aovs: &[Aov],
    reuse: Reuse,
    progress: &(dyn Fn(usize, usize) + Sync),
    on_frame: &mut dyn FnMut(usize, FrameImage, FrameStats) -> Result<(), E>,
) -> Result<(), E> {
    let n = range.frames.len();
    let k = if reuse_blocker(scene, settings, options).is_some() {
        0
    } else {
        (reuse.window.min(MAX_WINDOW) as usize).min(n.saturating_sub(1))
    };
    if k == 0 {
        return frame_by_frame(scene, range, options, settings, aovs, progress, on_frame);
    }
    let cameras: Vec<Camera> = range
        .frames
        .iter()
        .map(|&i| Camera::new(&scene.desc, i, options.resolution))
        .collect();
    // Slots whose window's cameras all see the world as their own does (a camera that holds
    // still): they also reuse first vertices with narrow lobes. Judged over the slot's window
    // in the pass (its slots are in time order): a written frame's window is the same frames
    // in a chunk with handles as in the whole range, and what a handle judges reaches no
    // written frame (a target takes narrow records by its own judgement; every slot's
    // samples per pixel, [`topup`], do not depend on it).
    let still: Vec<bool> = (0..n)
        .map(|s| {
            let (lo, hi) = reuse::window_range(s, k, n);
            (lo..=hi).all(|h| cameras[h].same_view(&cameras[s]))
        })
        .collect();
    let [w, h] = options.resolution;
    let tile_list = tiles(w, h);
    let total = tile_list.len() * n;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || {
        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(d, total);
    };
    // Frame scenes by slot, built once, dropped when no window needs them.
    // (A shot where only the camera and the lights' emission change needs no frame but the
    // source's: nothing moves.)
    let per_frame = !scene.geometry_is_static() && !reuse.trust_every_path;
    let mut built: HashMap<usize, FrameScene> = HashMap::new();
    let mut samples: HashMap<usize, topup::OwnSamples> = HashMap::new();
    // What never changes, for the per-segment static half of the visibility queries.
    let stable = per_frame.then(|| scene.stable_frame(range.frames[0], options));
    // The MFVDS places moving instances at their frame's time code: with an open shutter they
    // move inside it, so every frame is traced on its own.
    let open_shutter = scene
        .desc
        .camera
        .as_ref()
        .is_some_and(|c| c.shutter[0] != c.shutter[1]);
    let brute_force = reuse.per_frame_visibility || open_shutter;
    let no_light_tracing = !traces_light(scene, &reuse);
    // Without light tracing (and with the same light sampling in every frame), first vertices
    // with narrow lobes go to every frame of the window too, weighed by each frame's density
    // of the whole path (`Bdpt::with_narrow_reuse`).
    let narrow_reused = reuses_narrow_lobes(scene, &reuse);
    // Paths through objects that move or deform, shifted into the window's frames, where
    // light sampling is the same in every frame (a shifted path's weights are the target
    // frame's, computed with the source's lights); first hits on them carried too.
    let shifts = per_frame && !reuse.no_shift && scene.light_sampling_is_stable();
    // Stable paths whose connection segment something that moves blocks in their frame,
    // kept for the frames that find it clear (not in shots with cut-outs, whose blockers the
    // multi-frame visibility structure does not model).
    let blocked_kept = per_frame && !reuse.blocked_dropped && !scene.has_cutouts;
    // First hits on moving objects carried with them (on rigid ones, unless asked otherwise:
    // `FirstCarry`).
    let carries_first = if !shifts || reuse.first_kept {
        FirstCarry::None
    } else if reuse.deforming_carried {
        FirstCarry::Deforming
    } else {
        FirstCarry::Rigid
    };
    let mut targets = WindowFilms::new(
        aovs,
        w,
        h,
        settings.spp,
        FrameStats {
            window: k as u32,
            spp: settings.spp,
            ..FrameStats::default()
        },
    );
    for f in 0..n {
        let (lo, hi) = if per_frame {
            (f.saturating_sub(k), (f + k).min(n - 1))
        } else {
            (f, f)
        };
        built.retain(|&s, _| s >= lo);
        for s in lo..=hi {
            built
                .entry(s)
                .or_insert_with(|| scene.frame_for_reuse(range.frames[s], options));
        }
        let frame = &built[&f];
        // Own samples per pixel of every slot of the source's window (its weights' densities).
        let reach = f.saturating_sub(k)..=(f + k).min(n - 1);
        let factor = reuse.topup.unwrap_or(TOPUP);
        topup::keep_counts(
            &mut samples,
            reach,
            &cameras,
            &built,
            frame,
            settings.spp,
            factor,
            (narrow_reused, carries_first),
            !reuse.background_kept,
        );
        let next_scene = range.next[f].map(|j| scene.frame(j, options));
        let motion = if aovs.contains(&Aov::Motion) {
            MotionVectors::new(frame, next_scene.as_ref())
        } else {
            MotionVectors::zero()
        };
        // The moving part of the window in one structure, unless every frame is to be traced
        // on its own.
        let window_frames: Vec<&FrameScene> = (lo..=hi).map(|s| &built[&s]).collect();
        let moving = (per_frame && !brute_force)
            .then(|| visibility::moving_structure(&window_frames))
            .flatten();
        let vis = match (&moving, &stable) {
            (Some(m), Some(st)) => WindowVisibility::Mfvds {
                first: lo,
                stable: st,
                moving: m,
                lights: visibility::changing_light_shapes(&window_frames),
            },
            _ if per_frame => WindowVisibility::PerFrame {
                first: lo,
                frames: window_frames,
            },
            _ => WindowVisibility::Static(frame),
        };
        let win = Window {
            cameras: &cameras,
            source: f,
            k,
            light_tracing_scale: samples.get(&f).map_or(1.0, |s| {
                let c = &s.counts;
                let mean = c.iter().map(|&n| f64::from(n)).sum::<f64>() / c.len().max(1) as f64;
                if mean > 0.0 {
                    (f64::from(settings.spp) / mean) as f32
                } else {
                    1.0
                }
            }),
            slot_samples: (0..cameras.len())
                .map(|h| samples.get(&h).map(|s| s.counts.as_slice()))
                .collect(),
            slot_background: (0..cameras.len())
                .map(|h| samples.get(&h).and_then(|s| s.background.as_deref()))
                .collect(),
            background_unmasked: reuse.background_unmasked,
            wants_parts: aovs.iter().any(|a| a.light_part().is_some()),
            trust_every_path: reuse.trust_every_path,
            blocked_offered: blocked_kept,
            weighs_dropped: reuse.blocked_weighed_as_dropped,
            source_camera_weights: reuse.source_camera_weights,
            no_light_tracing,
            light_scales: if reuse.no_light_scaling {
                Vec::new()
            } else {
                light_scales(scene, range, frame, reuse::window_range(f, k, n))
            },
            light_scaling_ignored: reuse.light_scaling_ignored,
            escapes_unsplit: reuse.escapes_unsplit,
            traced: !no_light_tracing && !reuse.own_lens_tracing,
            traced_unshared: reuse.traced_unshared,
            traced_blind_share: reuse.traced_blind_share,
            spp: settings.spp,
            power_heuristic: settings.heuristic == crate::integrator::Heuristic::Power,
            fans: !reuse.segment_visibility,
            still: still.clone(),
            narrow_everywhere: reuse.narrow_everywhere,
            directional: !reuse.weights_by_x1 && !reuse.narrow_by_x1,
            one_sided: reuse.path_weights_one_sided,
            unnormalised: reuse.unnormalised,
            received_source_density: reuse.received_source_density,
            narrow_reused,
            lanes: if reuse.scalar_views {
                None
            } else {
                Window::lanes_of(&cameras, f, k)
            },
        };
        targets.open_until((f + k).min(n - 1));
        let shift = shifts.then(|| {
            let mut s = ShiftWindow::new(frame, (lo..=hi).map(|h| (&cameras[h], &built[&h])));
            s.unweighted = reuse.shift_unweighted;
            s.first = carries_first;
            s
        });
        let crypto = CryptoIds::new(frame, aovs);
        let inputs = TileInputs {
            frame,
            stable: stable.as_ref(),
            shift: shift.as_ref(),
            sequence: Sequence::of(frame.time, frame_key(frame, settings), settings),
            win: &win,
            vis: &vis,
            motion: &motion,
            crypto: &crypto,
            settings,
            aovs,
        };
        inputs.render_all(&tile_list, &mut targets, &tick);
        targets.finish(f, frame, &crypto);
        // Targets whose whole window is done: every source up to g + K.
        let last = if f + 1 == n {
            n
        } else {
            (f + 1).saturating_sub(k)
        };
        let all_reused = |slot: usize| samples.get(&slot).map(|s| s.all_reused.as_slice());
        targets.emit_before(last, &range.write, &all_reused, on_frame)?;
    }
    Ok(())
}

/// Per light of `frame` (the source's, of slot `f` in `range`): for a light whose emission
/// alone changes, its radiance in each slot `lo ..= hi` over its radiance in the source's
/// (`reuse::Window::light_scales`); empty for the others.
fn light_scales(
    scene: &Scene,
    range: &Range,
    frame: &FrameScene,
    (lo, hi): (usize, usize),
) -> Vec<Vec<Rgb>> {
    (0..frame.lights.len() as u32)
        .map(|l| {
            if !frame.light_is_scaled(l) {
                return Vec::new();
            }
            let own = frame.lights[l as usize].radiance;
            // (Where a frame's radiance cannot be found, or is not the source's times a
            // factor per channel, the light's paths stay unscaled, kept to their own frame. A
            // channel the light never emits scales by 1: a steady sun beside a dimming dome
            // scales by 1 in every channel, whatever its colour.)
            let ratio = |r: f32, o: f32| match (o > 0.0, r == 0.0) {
                (true, _) => Some(r / o),
                (false, true) => Some(1.0),
                (false, false) => None,
            };
            (lo..=hi)
                .map(|h| {
                    let r = scene.light_radiance(l, range.frames[h])?;
                    Some(Rgb::new(
                        ratio(r.x, own.x)?,
                        ratio(r.y, own.y)?,
                        ratio(r.z, own.z)?,
                    ))
                })
                .collect::<Option<Vec<Rgb>>>()
                .unwrap_or_default()
        })
        .collect()
}

/// `--reuse off`: each frame on its own, by the integrator's own driver.
fn frame_by_frame<E>(
    scene: &Scene,
    range: &Range,
    options: &FrameOptions,
    settings: &RenderSettings,
    aovs: &[Aov],
    progress: &(dyn Fn(usize, usize) + Sync),
    on_frame: &mut dyn FnMut(usize, FrameImage, FrameStats) -> Result<(), E>,
) -> Result<(), E> {
    let n = range.write.len();
    for (i, slot) in range.write.clone().enumerate() {
        let frame = scene.frame(range.frames[slot], options);
        let next = range.next[slot].map(|j| scene.frame(j, options));
        let image = crate::integrator::render_frame_with_aovs(
            &frame,
            next.as_ref(),
            settings,
            aovs,
            &|d, t| progress(i * t + d, n * t),
        );
        let stats = FrameStats {
            spp: settings.spp,
            ..FrameStats::default()
        };
        on_frame(slot, image, stats)?;
    }
    Ok(())
}

/// What one tile of a source frame produced.
struct TileResult {
    /// The source frame's own samples: coverage, the estimates of samples no other frame
    /// reuses, and the first-hit AOVs.
    own: Tile,
    /// Reused contributions by (slot, pixel), pre-divided by their densities.
    splats: WindowSplats,
    counts: ReuseCounts,
}

/// What every tile of a source frame shares.
struct TileInputs<'t, 'a> {
    frame: &'t FrameScene<'a>,
    /// What never changes over the shot (`None` where the geometry does not change).
    stable: Option<&'t FrameScene<'a>>,
    shift: Option<&'t ShiftWindow<'t>>,
    sequence: Sequence,
    win: &'t Window<'t>,
    vis: &'t WindowVisibility<'t, 'a>,
    motion: &'t MotionVectors<'t>,
    crypto: &'t CryptoIds,
    settings: &'t RenderSettings,
    aovs: &'t [Aov],
}

impl TileInputs<'_, '_> {
    /// Renders the source frame's tiles in batches, each batch in parallel, merged into the
    /// open targets in tile order (so no pixel depends on the thread count).
    fn render_all(
        &self,
        tiles: &[(UVec2, UVec2)],
        targets: &mut WindowFilms<FrameStats>,
        tick: &(dyn Fn() + Sync),
    ) {
        for batch in tiles.chunks(64) {
            let results: Vec<TileResult> = batch
                .par_iter()
                .map(|&(origin, size)| {
                    let r = self.render(origin, size);
                    tick();
                    r
                })
                .collect();
            for r in &results {
                if let Some(stats) = targets.merge(self.win.source, &r.own, &r.splats) {
                    stats.counts.add(&r.counts);
                }
            }
        }
    }

    fn render(&self, origin: UVec2, size: UVec2) -> TileResult {
        let TileInputs {
            frame,
            stable,
            shift,
            sequence,
            win,
            vis,
            motion,
            crypto,
            settings,
            aovs,
        } = *self;
        let mut own = Tile::new(
            origin,
            size,
            frame.camera.resolution(),
            aovs,
            &[],
            win.wants_parts,
        );
        let mut splats = WindowSplats::default();
        let mut counts = ReuseCounts::default();
        let (lo, hi) = reuse::window_range(win.source, win.k, win.still.len());
        let mut bdpt = Bdpt::for_reuse(frame, settings)
            .with_multiplicity(win.window_frames(win.source))
            .with_still_cameras(win.still[win.source], win.still[lo..=hi].contains(&true));
        if win.no_light_tracing {
            bdpt = bdpt.without_light_tracing();
        }
        if win.escapes_unsplit {
            bdpt = bdpt.with_escapes_unsplit();
        }
        if win.lacks_light_scales(frame) {
            bdpt = bdpt.with_scaled_lights_unshifted();
        }
        if win.slot_background[win.source].is_some() {
            bdpt = bdpt.with_background_records();
        }
        if win.narrow_reused {
            bdpt = bdpt.with_narrow_reuse();
        }
        if let Some(shift) = shift {
            bdpt = bdpt.with_shift(shift);
        }
        if let Some(stable) = stable.filter(|_| win.blocked_offered) {
            bdpt = bdpt.with_blocked_kept(stable);
        }
        if win.traced {
            bdpt = bdpt.with_traced_window();
        }
        if !aovs.is_empty() {
            bdpt = bdpt.keep_first_hit();
        }
        let mut record = Record::default();
        let mut scratch = reuse::Scratch::default();
        let mut traced_scratch = tracing::TracedScratch::default();
        let wants_parts = win.wants_parts;
        let mut sampler = Sampler::for_pixel(origin.x, origin.y, settings.seed, 0);
        for y in origin.y..origin.y + size.y {
            for x in origin.x..origin.x + size.x {
                let local = ((y - origin.y) * size.x + (x - origin.x)) as usize;
                let taken = win.slot_samples[win.source].map_or(settings.spp, |c| {
                    c[(y * frame.camera.resolution()[0] + x) as usize]
                });
                let (key, _) = sequence.draw(0, settings.spp, taken);
                sampler.move_to_pixel(x, y, settings.seed, key);
                for i in 0..taken {
                    let (_, index) = sequence.draw(i, settings.spp, taken);
                    sampler.set_sample(index);
                    let pixel = UVec2::new(x, y);
                    let out = bdpt.sample_for_reuse(pixel, &mut sampler, &mut own, &mut record);
                    // The background is recorded only where the frame's rule says so.
                    if record.at_infinity
                        && !win.background_at(win.source, glam::Vec2::new(x as f32, y as f32))
                    {
                        record.reusable = false;
                    }
                    // The AOVs' first hit is the tracer's own camera ray's.
                    if let Some((cam, isect, bsdf)) = bdpt.first_hit() {
                        let hit = first_hit_of(frame, motion, cam, isect, bsdf);
                        own.aovs.add(local, &hit, crypto);
                    }
                    // A narrow lobe where the source's window does not hold still goes to
                    // the frames that do; its own frame takes it as if it were not recorded
                    // (the same bits whether a neighbour holds still or not).
                    let own_alone = record.reusable && win.own_alone(&record);
                    if record.reusable {
                        let (leftover, leftover_parts) =
                            win.splat(&record, vis, &mut scratch, &mut counts, &mut |s: Splat| {
                                let parts = wants_parts.then_some(&s.parts);
                                let own_frame = s.slot == win.source;
                                let weight = if win.unnormalised { 0.0 } else { s.weight };
                                splats.add(
                                    s.slot as u32,
                                    s.pixel,
                                    s.value,
                                    parts,
                                    weight,
                                    own_frame,
                                );
                            });
                        if !own_alone {
                            own.film.add(x, y, leftover, out.alpha);
                            if wants_parts {
                                own.aovs.add_parts(local, &leftover_parts);
                            }
                        }
                    }
                    if !record.traced.is_empty() {
                        win.splat_traced(
                            &record,
                            frame,
                            vis,
                            &mut traced_scratch,
                            &mut |s: Splat| {
                                let parts = wants_parts.then_some(&s.parts);
                                splats.add_traced(s.slot as u32, s.pixel, s.value, parts);
                            },
                        );
                    }
                    if !record.reusable || own_alone {
                        counts.own_samples += 1;
                        counts.effective += 1.0;
                        let finite = out.radiance.is_finite();
                        own.film.add(
                            x,
                            y,
                            if finite { out.radiance } else { Rgb::ZERO },
                            out.alpha,
                        );
                        if wants_parts && finite {
                            own.aovs.add_parts(local, &out.parts);
                        }
                    }
                }
            }
        }
        splats.flush();
        // Light tracing onto the source's lens: one light subpath per camera sample, so the
        // splats count against the frame's mean samples per pixel, not its nominal ones.
        let scale = win.light_tracing_scale;
        if scale != 1.0 {
            for (_, v) in &mut own.film.splats {
                *v *= scale;
            }
            // The light components' splats are divided by each pixel's own samples (not the
            // nominal ones): scale them by that count over the mean instead.
            let counts = win.slot_samples[win.source];
            for (i, p) in own.part_splats.iter_mut().flatten() {
                let n = counts
                    .and_then(|c| c.get(*i as usize))
                    .map_or(settings.spp, |&n| n);
                *p = p.scaled(scale * n as f32 / settings.spp as f32);
            }
        }
        TileResult {
            own,
            splats,
            counts,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The (key, index) each sample of one pixel that takes `taken` draws, frame by frame of
    /// a shot.
    fn draws(settings: &RenderSettings, taken: u32) -> Vec<Vec<(u32, u32)>> {
        (0..6)
            .map(|n| {
                let s = Sequence::of(n as f64, 1000 + n as u32, settings);
                (0..taken).map(|i| s.draw(i, settings.spp, taken)).collect()
            })
            .collect()
    }

    #[test]
    fn frames_own_samples_are_consecutive_blocks_of_one_sequence() {
        let settings = RenderSettings {
            spp: 4,
            ..RenderSettings::default()
        };
        let d = draws(&settings, 4);
        // The frames' own samples, in frame order, are samples 0, 1, 2, … of one sequence.
        let own: Vec<(u32, u32)> = d.iter().flat_map(|f| f.to_vec()).collect();
        let shared = own[0].0;
        assert!(own.iter().all(|&(k, _)| k == shared));
        assert!(own.iter().map(|&(_, i)| i).eq(0..24));
        // By time code, not by place in the job: frame 3 draws the same alone as in a range.
        let alone = Sequence::of(3.0, 7, &settings);
        assert_eq!((alone.shared_key, alone.offset), (shared, 12));
        // A frame between whole time codes draws from another sequence (frame 2.5 and frame 2
        // share their block's indices, never their numbers); frames before 0 too.
        assert_ne!(Sequence::of(2.5, 7, &settings).shared_key, shared);
        assert_eq!(Sequence::of(2.5, 7, &settings).offset, 8);
        assert_eq!(Sequence::of(-1.0, 7, &settings).offset, 4u32.wrapping_neg());
        // A pixel that takes top-up samples draws all of them, its first four too, as
        // samples 0, 1, 2, … of its frame's own sequence, never from the shared one.
        for (n, f) in draws(&settings, 12).iter().enumerate() {
            assert!(f.iter().all(|&(k, _)| k == 1000 + n as u32));
            assert!(f.iter().map(|&(_, i)| i).eq(0..12));
        }
        // Without a seed per frame every frame draws the same numbers (as frame by frame).
        let still = draws(
            &RenderSettings {
                seed_per_frame: false,
                ..settings
            },
            4,
        );
        assert!(still.iter().all(|f| f.iter().map(|&(_, i)| i).eq(0..4)));
    }
}
