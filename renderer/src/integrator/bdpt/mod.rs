//! Bidirectional path tracing (Veach 1997, ch. 10).
//!
//! Each camera sample traces a camera subpath and a light subpath ([`walk`]) and evaluates every
//! strategy (s, t) that joins s light vertices to t camera vertices ([`connect`]): s = 0 counts
//! camera paths that reach a light, s = 1 samples a light point from a camera vertex, t = 1
//! connects light vertices to the lens and splats the result onto the film, and the rest join two
//! surface vertices. Each contribution is weighted by [`mis`] (balance or power heuristic), and
//! Russian roulette ends long subpaths.
//!
//! For the multi-frame pass, a tracer in reuse mode ([`Bdpt::for_reuse`]) reports each sample's
//! **first eye vertex** ([`Record`], in [`record`]): the point, the direction toward the camera,
//! and for every strategy through it the direction it continues in and the contribution with
//! the first BSDF factored out, so another frame's camera can re-evaluate exactly the
//! view-dependent part.

mod connect;
mod mis;
#[cfg(test)]
mod mis_sum;
pub mod record;
pub mod shift;
pub mod traced;
mod vertex;
mod walk;

use glam::UVec2;

pub use mis::{LightTracing, MisParts};
pub use record::{Connection, Record};
pub use shift::{FirstCarry, ShiftWindow, Shifted};
pub use traced::{Traced, TracedView};
pub use vertex::{Vertex, VertexKind};

use super::{RenderSettings, SampleOutput};
use crate::film::Tile;
use crate::geometry::Rgb;
use crate::sampling::Sampler;
use crate::world::FrameScene;

/// A per-thread BDPT tracer: the frame, the settings and reused subpath buffers.
pub struct Bdpt<'a> {
    frame: &'a FrameScene<'a>,
    settings: &'a RenderSettings,
    camera: Vec<Vertex>,
    light: Vec<Vertex>,
    /// Reuse mode: strategies through the first vertex keep the weights of the estimator that
    /// starts there apart from light tracing's (see [`record`] and `mis`).
    reuse: bool,
    /// Reuse mode: how many frames' samples a reusable first vertex gets in this frame (its
    /// window). Light tracing's MIS weight counts the camera-side strategies that many times
    /// over (Veach's heuristics with sample counts) on paths other frames reuse (a reusable
    /// first vertex, every vertex unchanged over the shot), so it takes over only where it is
    /// far better (caustics); once on the others.
    multiplicity: f32,
    /// Reuse mode: whether the current sample's first vertex is one other frames reuse.
    first_reusable: bool,
    /// Reuse mode: what never changes over the shot, where connections blocked here only by
    /// something that changes are recorded for the frames that find them clear
    /// ([`Bdpt::with_blocked_kept`]).
    keeps_blocked: Option<&'a FrameScene<'a>>,
    /// Reuse mode: caustic light vertices on paths the same in every frame go to every lens of
    /// the window ([`traced`]) instead of the own lens alone.
    traced_window: bool,
    /// Reuse mode: every camera of this frame's window sees the world as its own does (a
    /// camera that holds still), so first vertices with narrow lobes are reused here too.
    still: bool,
    /// Reuse mode: some frame of this frame's window holds still, so samples whose first
    /// vertex has a narrow lobe are recorded for it.
    narrow_records: bool,
    /// Reuse mode: light tracing onto the lens (t = 1) on (off only for a negative control).
    light_tracing: bool,
    /// Reuse mode: escaped camera paths not split among the lights at infinity (a negative
    /// control: [`Bdpt::with_escapes_unsplit`]).
    escapes_unsplit: bool,
    /// Reuse mode: paths to a light whose emission alone changes are not shifted (the window
    /// cannot scale them: [`Bdpt::with_scaled_lights_unshifted`]).
    scaled_unshifted: bool,
    /// Reuse mode: camera rays that escape to the lights at infinity are recorded
    /// ([`Bdpt::with_background_records`]).
    background_records: bool,
    /// Reuse mode: first vertices with narrow lobes are recorded for every frame of the window,
    /// like broad ones ([`Bdpt::with_narrow_reuse`]).
    narrow_reuse: bool,
    /// Reuse mode: the frames of the window paths through moving objects are shifted into
    /// ([`shift`]).
    shift: Option<&'a ShiftWindow<'a>>,
    /// The moved copies of the subpaths a shift weighs (kept, so a sample allocates nothing).
    shift_buffers: std::cell::RefCell<(Vec<Vertex>, Vec<Vertex>)>,
    /// What a record's shifts share per frame of the window ([`shift::ShiftCache`]).
    shift_cache: std::cell::RefCell<shift::ShiftCache>,
    /// Reuse mode, per sample: the first vertex's BSDF value and density toward the second
    /// camera vertex, which every strategy that goes on from x1 (t ≥ 3) shares ([`FirstToX2`]).
    first_to_x2: FirstToX2,
    /// When kept ([`Bdpt::keep_first_hit`]): the last sample's camera ray and what it hit.
    first_hit: Option<(
        Option<crate::camera::CameraRay>,
        Option<crate::world::Intersection<'a>>,
    )>,
}

impl<'a> Bdpt<'a> {
    pub fn new(frame: &'a FrameScene<'a>, settings: &'a RenderSettings) -> Self {
        let n = settings.max_depth as usize + 2;
        Self {
            frame,
            settings,
            camera: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
            reuse: false,
            multiplicity: 1.0,
            first_reusable: false,
            keeps_blocked: None,
            traced_window: false,
            still: false,
            narrow_records: false,
            light_tracing: true,
            escapes_unsplit: false,
            scaled_unshifted: false,
            background_records: false,
            narrow_reuse: false,
            shift: None,
            shift_buffers: Default::default(),
            shift_cache: Default::default(),
            first_to_x2: FirstToX2::default(),
            first_hit: None,
        }
    }

    /// Keeps each sample's camera ray and first hit for the AOVs ([`Bdpt::first_hit`]).
    pub fn keep_first_hit(mut self) -> Self {
        self.first_hit = Some((None, None));
        self
    }

    /// The last sample's camera ray, what it hit first and the BSDF there toward the camera
    /// (with [`Bdpt::keep_first_hit`]).
    pub fn first_hit(
        &self,
    ) -> Option<(
        &crate::camera::CameraRay,
        Option<&crate::world::Intersection<'a>>,
        Option<&crate::material::Bsdf>,
    )> {
        let (cam, isect) = self.first_hit.as_ref()?;
        let bsdf = match isect {
            Some(crate::world::Intersection::Surface(_)) => {
                self.camera.get(1).and_then(|v| v.bsdf.as_ref())
            }
            _ => None,
        };
        Some((cam.as_ref()?, isect.as_ref(), bsdf))
    }

    /// A tracer whose samples other frames can reuse ([`Bdpt::sample_for_reuse`]).
    pub fn for_reuse(frame: &'a FrameScene<'a>, settings: &'a RenderSettings) -> Self {
        Self {
            reuse: true,
            ..Self::new(frame, settings)
        }
    }

    /// Reuse mode without light tracing onto the lens: the pass as it was before it had it,
    /// which misses what only light tracing finds (a negative control of the tests).
    #[doc(hidden)]
    pub fn without_light_tracing(mut self) -> Self {
        self.light_tracing = false;
        self
    }

    /// Reuse mode: a camera ray that escapes to the lights at infinity, where they are the
    /// same in every frame, is recorded ([`record::Record::at_infinity`]): the background seen
    /// past thin geometry then gets other frames' samples as the geometry does, instead of
    /// its own frame's alone (whose coverage noise would dominate such a pixel).
    pub fn with_background_records(mut self) -> Self {
        assert!(
            self.reuse,
            "background records are for a tracer in reuse mode"
        );
        self.background_records = true;
        self
    }

    /// Reuse mode: a camera path that escapes where the lights at infinity scale is recorded
    /// whole as the first one's path, not split among them by their radiance along it: wrong
    /// wherever another of them shines along it (a negative control of the tests).
    #[doc(hidden)]
    pub fn with_escapes_unsplit(mut self) -> Self {
        self.escapes_unsplit = true;
        self
    }

    /// Reuse mode: a path through a moving object to a light whose emission alone changes
    /// serves its own frame, not shifted: for a window that has no scales for such a light
    /// (`Reuse::no_light_scaling`, the baseline the scaling is measured against), which would
    /// otherwise reuse the shifted path with the source's emission.
    pub fn with_scaled_lights_unshifted(mut self) -> Self {
        self.scaled_unshifted = true;
        self
    }

    /// Reuse mode: first vertices with narrow lobes are recorded for every frame of the window,
    /// like broad ones. The pass weighs every path over frames by
    /// each frame's density of the whole path, x1's BSDF density toward the next vertex seen
    /// from that frame's camera included, so another frame's samples count only where its lobe
    /// samples the path as well as the target's own ([`MisParts::share`]). Light tracing, where
    /// it runs, counts the window's frames for such a vertex ([`Bdpt::reused_here`]).
    pub fn with_narrow_reuse(mut self) -> Self {
        assert!(self.reuse, "narrow reuse is for a tracer in reuse mode");
        self.narrow_reuse = true;
        self
    }

    /// Reuse mode: whether this frame's window holds still (`still`) and whether some frame of
    /// it does (`narrow_records`): first vertices with narrow lobes are reused by those frames.
    pub fn with_still_cameras(mut self, still: bool, narrow_records: bool) -> Self {
        self.still = still;
        self.narrow_records = narrow_records || still;
        self
    }

    /// Reuse mode: a stable path whose connection segment only something that changes over
    /// the shot blocks in this frame (`stable`, a frame of what never changes
    /// ([`crate::world::Scene::stable_frame`]), finds it clear, as the multi-frame visibility
    /// query of a recorded segment assumes) is recorded as if clear
    /// ([`Connection::source_blocked`]), for the frames of the window that find it clear.
    pub fn with_blocked_kept(mut self, stable: &'a FrameScene<'a>) -> Self {
        assert!(
            self.reuse,
            "blocked connections are kept for a tracer in reuse mode"
        );
        self.keeps_blocked = Some(stable);
        self
    }

    /// Reuse mode: shift paths through moving objects into `window`'s frames ([`shift`]).
    pub fn with_shift(mut self, window: &'a ShiftWindow<'a>) -> Self {
        assert!(self.reuse, "shifts are for a tracer in reuse mode");
        self.shift = Some(window);
        self
    }

    /// Reuse mode: light tracing onto every lens of the window for caustics on paths the same
    /// in every frame ([`traced`]): they are left in the record's [`Record::traced`], not
    /// splatted.
    pub fn with_traced_window(mut self) -> Self {
        assert!(
            self.reuse,
            "light tracing onto a window is for a tracer in reuse mode"
        );
        self.traced_window = true;
        self
    }

    /// Reuse mode: the frames (the window's) whose samples a reusable first vertex gets here.
    pub fn with_multiplicity(mut self, frames: f32) -> Self {
        self.multiplicity = frames.max(1.0);
        self
    }

    /// One camera sample of `pixel`: its estimate for the pixel; light-tracing splats go to
    /// `tile`. With `record`, the first eye vertex's data is written there too.
    pub(crate) fn sample(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
        tile: &mut Tile,
        mut record: Option<&mut Record>,
    ) -> SampleOutput {
        let (time, u_lens) = self.camera_subpath(pixel, sampler);
        self.light_subpath(time, sampler);
        if let Some(r) = record.as_deref_mut() {
            self.begin_record(r, u_lens);
        }
        // The record says whether other frames reuse this sample's first vertex.
        self.first_reusable = record
            .as_deref()
            .is_some_and(|r| r.reusable && (!r.narrow || self.still));
        let mut l = Rgb::ZERO;
        let mut parts = crate::aov::LightParts::default();
        let wants_parts = tile.wants_parts();
        for (s, t) in self.strategies() {
            if t == 1
                && let Some(r) = record.as_deref_mut()
                && self.traces_onto_window(s)
            {
                self.record_light_chain(r);
                r.traced.push(self.traced(s, time, sampler));
                continue;
            }
            let c = self.connect(s, t, time, sampler);
            // A record keeps the weight without light tracing: a strategy light tracing takes
            // over here may still count for another frame's camera.
            if c.value == Rgb::ZERO && c.inner == Rgb::ZERO {
                continue;
            }
            tile.strategy(s as u32, t as u32, pixel, c.raster, c.value);
            if t == 1 {
                if let Some(r) = c.raster {
                    tile.splat(r, c.value);
                    if wants_parts {
                        // The light vertex the lens sees is the first surface.
                        let qs = &self.light[s - 1];
                        let share = match (&qs.bsdf, &c.sampled) {
                            (Some(b), Some(cam)) => {
                                b.diffuse_share(qs.wo, (cam.p - qs.p).normalize_or_zero())
                            }
                            _ => Rgb::ZERO,
                        };
                        let mut p = crate::aov::LightParts::default();
                        p.add(s as u32 - 1, share, c.value);
                        tile.splat_parts(r, p);
                    }
                }
                continue;
            }
            l += c.value;
            if wants_parts {
                let share = self
                    .next_after_first(s, t, c.sampled.as_ref())
                    .and_then(|next| {
                        let first = &self.camera[1];
                        first.bsdf.map(|b| {
                            b.diffuse_share(first.wo, (next.p - first.p).normalize_or_zero())
                        })
                    })
                    .unwrap_or(Rgb::ZERO);
                parts.add((s + t - 2) as u32, share, c.value);
            }
            if let Some(r) = record.as_deref_mut().filter(|r| r.reusable) {
                self.record_strategy(r, s, t, c.sampled.as_ref(), (c.inner, c.blocked), &c.mis);
            }
        }
        let hit = self
            .camera
            .get(1)
            .is_some_and(|v| v.kind != (VertexKind::Light { light: None }));
        SampleOutput {
            radiance: l,
            alpha: if hit { 1.0 } else { 0.0 },
            parts,
        }
    }

    /// Every strategy (s, t) the current subpaths allow, within the depth limit. Next-event
    /// estimation (s = 1) samples its own light point: it is offered even when the light
    /// subpath found nothing to start from (an emitter's black texel or cut-out hole), or the
    /// MIS weights of the other strategies would miss it.
    fn strategies(&self) -> impl Iterator<Item = (usize, usize)> + use<> {
        let max = self.settings.max_depth as usize;
        let (lights, cameras) = (self.light.len().max(1), self.camera.len());
        let first = if self.reuse && !self.light_tracing {
            2
        } else {
            1
        };
        (first..=cameras)
            .flat_map(move |t| (0..=lights).map(move |s| (s, t)))
            .filter(move |&(s, t)| !(s == 1 && t == 1) && s + t >= 2 && s + t - 2 <= max)
    }

    /// The vertex a strategy's path continues to after the first eye vertex.
    fn next_after_first<'v>(
        &'v self,
        s: usize,
        t: usize,
        sampled: Option<&'v Vertex>,
    ) -> Option<&'v Vertex> {
        if t >= 3 {
            Some(&self.camera[2])
        } else if s == 1 {
            sampled
        } else if s >= 2 {
            Some(&self.light[s - 1])
        } else {
            None
        }
    }

    /// One camera sample in reuse mode: its estimate for its own pixel (the whole estimate, for
    /// a frame that reuses nothing) and, in `record`, what other frames may reuse. Light traced
    /// onto the own lens (t = 1, where the reuse mode has it) is splatted into `tile`.
    pub fn sample_for_reuse(
        &mut self,
        pixel: UVec2,
        sampler: &mut Sampler,
        tile: &mut Tile,
        record: &mut Record,
    ) -> SampleOutput {
        assert!(
            self.reuse,
            "sample_for_reuse needs a tracer made by Bdpt::for_reuse"
        );
        self.sample(pixel, sampler, tile, Some(record))
    }
}

/// The first camera vertex's BSDF value and density toward the second, found once per sample
/// when first asked for: every strategy whose camera subpath goes on from x1 (t ≥ 3) leaves it
/// toward the same vertex, and in reuse mode each such strategy's record and light-tracing
/// terms need both. The values are those of [`Vertex::f`] and of [`crate::material::Bsdf::pdf`]
/// on the same directions, bit for bit.
#[derive(Default)]
struct FirstToX2 {
    f: std::cell::Cell<Option<Rgb>>,
    pdf: std::cell::Cell<Option<f32>>,
}

impl FirstToX2 {
    /// `first.f(x2, false)`.
    fn f(&self, first: &Vertex, x2: &Vertex) -> Rgb {
        if let Some(f) = self.f.get() {
            return f;
        }
        let f = first.f(x2, false);
        self.f.set(Some(f));
        f
    }

    /// `first`'s BSDF density (solid angle) toward `x2` seen from `first.wo` (0 without a
    /// BSDF).
    fn pdf(&self, first: &Vertex, x2: &Vertex) -> f32 {
        if let Some(p) = self.pdf.get() {
            return p;
        }
        let p = first.bsdf.as_ref().map_or(0.0, |b| {
            b.pdf(first.wo, (x2.p - first.p).normalize_or_zero())
        });
        self.pdf.set(Some(p));
        p
    }
}
