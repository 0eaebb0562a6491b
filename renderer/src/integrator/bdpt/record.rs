//! What a camera sample leaves for other frames to reuse: its first eye vertex and, for every
//! strategy through it, the contribution with the first BSDF factored out.
//!
//! A record is made by a tracer in *reuse mode* ([`Bdpt::for_reuse`]): each strategy's
//! contribution is stored weighted by the MIS weight of the estimator of the radiance leaving
//! the first vertex x1, which does not depend on the camera (see `temporal` for why that makes
//! the reuse consistent), with what takes it to the full weight for any camera: the
//! light-tracing strategy (t = 1) of the frame that reuses a record competes for its paths
//! through [`LightTracing`]. Another frame's camera re-evaluates
//! only the view-dependent part: `f(wo', x1, wi) · rest` for each connection, and the emission.

use glam::{Vec2, Vec3};

use super::Bdpt;
use super::mis::{LightTracing, MisParts};
use super::shift::{CarriedFirst, Shifted};
use super::traced::Traced;
use super::vertex::{Vertex, VertexKind};
use crate::geometry::{Ray, Rgb};
use crate::material::Bsdf;
use crate::material::bsdf::Lobes;

/// Roughness below which a specular lobe at the first vertex is narrow: the continuation was
/// drawn from f's lobe around f's mirror direction, and another camera's highlight lies
/// elsewhere (the classic failure under a panning camera). Where light sampling is the same in
/// every frame, every frame of the window reuses such samples ([`Bdpt::with_narrow_reuse`]),
/// weighted by each frame's density of the whole path (`temporal::reuse`); elsewhere they
/// serve their own frame only, and the frames that see them along the same direction (a window
/// whose camera holds still: [`FirstVertexReuse::SameView`]). Light tracing also decides by it
/// where it runs ([`crate::material::Material::may_focus_light`]).
pub const MIN_REUSE_ROUGHNESS: f32 = 0.3;

/// One strategy's contribution through the first vertex.
#[derive(Clone, Copy, Debug)]
pub struct Connection {
    /// Unit direction from the first vertex toward the next vertex of the path.
    pub wi: Vec3,
    /// The weighted contribution divided by the first BSDF for (wo, wi).
    pub rest: Rgb,
    /// Scattering events on the path (1: direct light).
    pub bounces: u32,
    /// Camera-subpath segments beyond x1 the path uses (`Record::segments[..camera_segments]`
    /// of the camera chain), light-subpath segments, and the connection's own segment.
    pub camera_segments: u8,
    pub light_segments: u8,
    pub link: Option<Ray>,
    /// True when every vertex of the path (and its light) is the same in every frame: only
    /// then may other frames reuse it.
    pub stable: bool,
    /// `rest` is weighted without the light-tracing strategy (t = 1): the frame that reuses it
    /// multiplies in [`LightTracing::factor`] for its own camera.
    pub tracing: LightTracing,
    /// A path through something that moves or deforms, shifted into every frame of the window
    /// ([`super::shift`]): the index of its first frame's entry in [`Record::shifts`] (one
    /// per frame of the window, in slot order).
    pub shift: Option<u32>,
    /// For a shifted path, the chains' segments the shift moves (bit i: camera chain segment
    /// i; bit 16 + i: light chain segment i), whose visibility the entries hold instead (and
    /// `link` is none where it moves).
    pub moved_segments: u32,
    /// A path whose one vertex that changes over the shot is its light end, on a light whose
    /// emission alone changes (by a positive factor per channel): the light, whose radiance in
    /// another frame over the source's scales the path there (the pass reuses it so).
    pub scaled: Option<u32>,
    /// [`MisParts::share`]: how much of the frame's density of the path samples its direction
    /// out of x1 by x1's BSDF (seen from the sample's own camera).
    pub share: f32,
    /// The connection's segment (`link`) is blocked in the sample's own frame by something
    /// that changes over the shot: `rest` is the path's as if it were clear, for the frames
    /// of the window that find it so (the frame itself takes nothing from it). Only for a
    /// stable path whose frames generate it whatever blocks that segment (its subpaths'
    /// segments clear), so each frame's density of it leaves out that segment's visibility.
    pub source_blocked: bool,
}

/// A sample's first eye vertex and what reached the camera through it.
#[derive(Clone, Debug, Default)]
pub struct Record {
    /// True when other frames may reuse the sample: the first vertex is on geometry that is the
    /// same in every frame, with a BSDF that has no delta part (and, where light sampling
    /// changes between frames, no narrow lobe, unless some frame of the window holds still:
    /// `narrow`).
    pub reusable: bool,
    /// True when x1's BSDF is reused only from the same view (a narrow lobe where light
    /// sampling changes between frames): only frames whose window holds still take it
    /// ([`FirstVertexReuse::SameView`]). A narrow lobe every frame reuses
    /// ([`Bdpt::with_narrow_reuse`]) is not `narrow` but `weighed_by_path`.
    pub narrow: bool,
    /// True when x1's lobes are narrow and every frame reuses it ([`Bdpt::with_narrow_reuse`]):
    /// the pass weighs its paths over frames by each frame's density of the whole path
    /// ([`Connection::share`]; broad lobes by the densities of x1, which measured the same
    /// errors for less work).
    pub weighed_by_path: bool,
    /// True when the sample's camera ray escaped to the lights at infinity (the same in every
    /// frame): x1 is the background along −`wo`, `p` a point so far along it
    /// ([`BACKGROUND_DISTANCE`]) that every camera of the window sees it along the same
    /// direction, `ng` = `wo`, and the frames' densities of it are solid-angle densities of
    /// that direction. Its estimate is `emitted`.
    pub at_infinity: bool,
    pub p: Vec3,
    pub ng: Vec3,
    /// Unit direction from x1 toward the sample's own lens point.
    pub wo: Vec3,
    pub bsdf: Option<Bsdf>,
    /// The sample's lens and time: another frame's camera is evaluated at the same ones.
    pub u_lens: Vec2,
    /// The sample's own camera's area density of x1 (for [`LightTracing::factor`]).
    pub p_own: f32,
    pub time: f32,
    /// Emission of x1 toward the camera (strategy s = 0, t = 2; its weight is 1). Emitters are
    /// Lambertian, so another camera on the same side sees the same.
    pub emitted: Rgb,
    /// For a background record where the lights at infinity scale (`at_infinity`), `emitted`
    /// by light: each one's share along the direction, which another frame scales by that
    /// light's radiance there (empty otherwise).
    pub sky: Vec<(u32, Rgb)>,
    pub connections: Vec<Connection>,
    /// Segments of the camera chain x1 → x2 → …, then of the light chain y0 → y1 → …
    pub camera_chain: Vec<Ray>,
    pub light_chain: Vec<Ray>,
    /// The shifted connections' entries ([`Connection::shift`]).
    pub shifts: Vec<Shifted>,
    /// Where x1 lies on an object that moves (or deforms, as the window's
    /// [`super::FirstCarry`] says) and is carried (the record is then `reusable` through the
    /// shift alone): x1 carried into each frame of the window, in slot order
    /// ([`Bdpt::carry_first`]); empty where x1 is the same in every frame or not carried.
    pub carried: Vec<Option<CarriedFirst>>,
    /// Caustic light vertices for every lens of the window ([`super::traced`]), whatever x1 is
    /// (the light subpath's segments before them: `light_chain`).
    pub traced: Vec<Traced>,
}

impl Record {
    fn clear(&mut self) {
        self.reusable = false;
        self.narrow = false;
        self.weighed_by_path = false;
        self.at_infinity = false;
        self.bsdf = None;
        self.emitted = Rgb::ZERO;
        self.sky.clear();
        self.connections.clear();
        self.camera_chain.clear();
        self.light_chain.clear();
        self.shifts.clear();
        self.carried.clear();
        self.traced.clear();
    }
}

/// True when a BSDF at the first vertex can be re-evaluated for another view direction.
pub(crate) fn reusable_bsdf(b: &Bsdf) -> bool {
    reusable_lobes(&b.lobes, b.transmission.weight)
}

/// [`reusable_bsdf`] of a BSDF with lobes `l` and transmission weight `transmission` (what it
/// asks of a BSDF: the material's at the point, before any frame or direction).
pub(crate) fn reusable_lobes(l: &Lobes, transmission: f32) -> bool {
    reusable_with_transmission(transmission)
        && (l.f0.max_element() <= 0.0 || l.roughness >= MIN_REUSE_ROUGHNESS)
        && (l.clearcoat <= 0.0 || l.clearcoat_roughness >= MIN_REUSE_ROUGHNESS)
}

/// True when a BSDF at the first vertex can be reused by a camera that sees it along the same
/// direction (one that holds still): narrow lobes too, whose re-evaluation for another view
/// would pay nothing; not glass, whose delta part has no value to re-evaluate.
pub(crate) fn reusable_from_the_same_view(b: &Bsdf) -> bool {
    reusable_with_transmission(b.transmission.weight)
}

/// [`reusable_from_the_same_view`] of a BSDF with transmission weight `transmission`.
pub(crate) fn reusable_with_transmission(transmission: f32) -> bool {
    transmission <= 0.0
}

/// How far a background record's point lies ([`Record::at_infinity`]), in units of the scene
/// sphere's radius plus the camera's distance from its centre: far enough that any camera
/// within that reach sees it along the same direction to about 1e-5 radians, near enough
/// that f32 still resolves that direction.
pub const BACKGROUND_DISTANCE: f32 = 1e5;

/// Which cameras reuse a sample's first vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FirstVertexReuse {
    /// Only the sample's own frame: it changes over the shot, or is glass, or the background.
    None,
    /// Every frame that sees it (its BSDF can be re-evaluated for another view).
    AnyView,
    /// Only frames whose camera sees it as the sample's did (a narrow lobe under a camera that
    /// holds still).
    SameView,
}

impl Bdpt<'_> {
    /// Starts the record of the current subpaths: the first vertex and the chains.
    pub(super) fn begin_record(&self, r: &mut Record, u_lens: Vec2) {
        r.clear();
        let frame = self.frame;
        let Some(v) = self.camera.get(1) else {
            return;
        };
        let reuse = self.first_vertex_reuse(v);
        let narrow = match reuse {
            // x1 on an object that moves: reused where the shift carries it.
            FirstVertexReuse::None if self.carry_first(u_lens, &mut r.carried) => false,
            FirstVertexReuse::None => return,
            FirstVertexReuse::AnyView => false,
            FirstVertexReuse::SameView if self.narrow_reuse => false,
            FirstVertexReuse::SameView if self.narrow_records => true,
            FirstVertexReuse::SameView => return,
        };
        let bsdf = v.bsdf;
        r.reusable = true;
        r.narrow = narrow;
        r.weighed_by_path = reuse == FirstVertexReuse::SameView && self.narrow_reuse;
        r.p = v.p;
        r.ng = v.ng;
        r.wo = v.wo;
        r.bsdf = bsdf;
        r.u_lens = u_lens;
        r.p_own = v.pdf_fwd;
        r.time = v.time;
        if v.kind == (VertexKind::Light { light: None }) {
            // The background: a point far along the camera ray, facing back along it.
            let lens = self.camera[0].p;
            let d = (v.p - lens).normalize_or_zero();
            let reach = frame.sphere.radius + (lens - frame.sphere.center).length();
            r.at_infinity = true;
            r.p = lens + d * (BACKGROUND_DISTANCE * reach);
            r.ng = -d;
            r.wo = -d;
            return;
        }
        if frame.geometry_is_static() {
            return;
        }
        for w in self.camera[1..].windows(2) {
            r.camera_chain.push(self.chain_segment(&w[0], &w[1]));
        }
        self.record_light_chain(r);
    }

    /// Records the light subpath's segments (`Record::light_chain`) once per record, in a shot
    /// where something moves: what a reusable record's connections and its light vertices
    /// for the window's lenses ([`super::traced`]) are tested against in other frames.
    pub(super) fn record_light_chain(&self, r: &mut Record) {
        if self.frame.geometry_is_static() || !r.light_chain.is_empty() {
            return;
        }
        for w in self.light.windows(2) {
            r.light_chain.push(self.chain_segment(&w[0], &w[1]));
        }
    }

    /// Which other frames reuse samples whose first vertex is `v`: every frame that sees it
    /// where it is a surface that is the same in every frame with a BSDF another view can
    /// re-evaluate, or a light's shape (its emission is all a record holds); only frames that
    /// see it along the same direction where its lobe is narrow.
    pub(super) fn first_vertex_reuse(&self, v: &Vertex) -> FirstVertexReuse {
        if v.kind == (VertexKind::Light { light: None }) {
            // The background, where the lights at infinity are the same in every frame (or
            // scale together) and the pass records it ([`Bdpt::with_background_records`]).
            return if self.background_records && self.frame.infinite_lights_reusable() {
                FirstVertexReuse::AnyView
            } else {
                FirstVertexReuse::None
            };
        }
        if v.kind != VertexKind::Surface || !self.stable_vertex(v) {
            return FirstVertexReuse::None;
        }
        match v.bsdf {
            Some(b) if reusable_bsdf(&b) => FirstVertexReuse::AnyView,
            Some(b) if reusable_from_the_same_view(&b) => FirstVertexReuse::SameView,
            Some(_) => FirstVertexReuse::None,
            None if v.light.is_some() => FirstVertexReuse::AnyView,
            None => FirstVertexReuse::None,
        }
    }

    /// True when this frame's camera gets other frames' samples of first vertex `v`: light
    /// tracing's MIS weight counts the frames that reuse the vertex it connects to the lens.
    pub(super) fn reused_here(&self, v: &Vertex) -> bool {
        match self.first_vertex_reuse(v) {
            FirstVertexReuse::None => false,
            FirstVertexReuse::AnyView => true,
            FirstVertexReuse::SameView => self.still || self.narrow_reuse,
        }
    }

    /// True when every vertex of strategy (s, t)'s path (and its light) is the same in every
    /// frame. Next-event estimation (s = 1, t ≥ 2) ends at the light point it sampled, not at
    /// the light subpath's origin; light tracing (t = 1) is the light subpath's first s
    /// vertices and the lens.
    pub(super) fn path_is_stable(&self, s: usize, t: usize, sampled: Option<&Vertex>) -> bool {
        let light_part = if s >= 2 || t == 1 {
            &self.light[..s.min(self.light.len())]
        } else {
            &[][..]
        };
        let camera_part = if t >= 2 { &self.camera[1..t] } else { &[][..] };
        camera_part.iter().all(|v| self.stable_vertex(v))
            && light_part.iter().all(|v| self.stable_vertex(v))
            && (s != 1 || t == 1 || sampled.is_some_and(|v| self.stable_vertex(v)))
    }

    /// The ray along a subpath's edge from `a` to `b`.
    fn chain_segment(&self, a: &Vertex, b: &Vertex) -> Ray {
        let frame = self.frame;
        if b.kind == (VertexKind::Light { light: None }) {
            let dir = (b.p - a.p).normalize_or_zero();
            return frame.spawn(a.p, a.ng, dir, a.time);
        }
        frame.segment(a.p, a.ng, b.p, b.ng, a.time)
    }

    /// True when `v` is the same in every frame of the shot: stable geometry or light.
    pub(super) fn stable_vertex(&self, v: &Vertex) -> bool {
        let frame = self.frame;
        match v.kind {
            VertexKind::Camera => true,
            VertexKind::Light { light: None } => frame.infinite_lights_stable(),
            // A light at infinity counts as a camera path's escape does (which sees every light
            // at infinity at once): the strategies that end at infinity along one direction
            // then share one class, reused or kept to their frame together.
            VertexKind::Light { light: Some(l) }
                if frame
                    .lights
                    .get(l as usize)
                    .is_some_and(|x| x.is_infinite()) =>
            {
                frame.infinite_lights_stable()
            }
            VertexKind::Light { light: Some(l) } => frame.light_is_stable(l),
            VertexKind::Surface => {
                let instance_ok = v.instance == u32::MAX || frame.instance_is_stable(v.instance);
                instance_ok && v.light.is_none_or(|l| frame.light_is_stable(l))
            }
        }
    }

    /// Adds strategy (s, t)'s weighted contribution `value` to the record. A camera path that
    /// escapes where the lights at infinity scale (`build::infinite_lights_scale_together`)
    /// is added as one part per light at infinity, its share of the radiance along the
    /// path's direction: each part is then that light's path, reused scaled by its radiance
    /// as the light's other strategies' paths are (next-event estimates of it, light subpaths
    /// from it).
    pub(super) fn record_strategy(
        &self,
        r: &mut Record,
        s: usize,
        t: usize,
        sampled: Option<&Vertex>,
        (value, blocked): (Rgb, bool),
        mis: &MisParts,
    ) {
        let frame = self.frame;
        // A camera path that escapes, where the lights at infinity scale together.
        let scaled_escape = s == 0
            && t >= 2
            && self.camera[t - 1].kind == (VertexKind::Light { light: None })
            && !frame.infinite_lights_stable()
            && frame
                .infinite_lights
                .iter()
                .all(|&l| frame.light_is_scaled(l));
        if !scaled_escape {
            return self.record_part(r, (s, t), sampled, (value, blocked), (mis, None));
        }
        if t == 2 {
            // The background itself (`Record::at_infinity`): its emission, and by light.
            r.sky.extend(self.escape_shares(t, value));
            r.emitted += value;
            return;
        }
        if self.escapes_unsplit {
            let first = frame.infinite_lights.first().copied();
            return self.record_part(r, (s, t), sampled, (value, blocked), (mis, first));
        }
        for (l, part) in self.escape_shares(t, value) {
            self.record_part(r, (s, t), sampled, (part, blocked), (mis, Some(l)));
        }
    }

    /// `value`, of the camera path that escapes at vertex t − 1, split among the lights at
    /// infinity by their radiance along its direction (as `Vertex::le` finds it): each light
    /// that shines along it, and its share.
    fn escape_shares(&self, t: usize, value: Rgb) -> impl Iterator<Item = (u32, Rgb)> + '_ {
        let frame = self.frame;
        let (end, before) = (&self.camera[t - 1], &self.camera[t - 2]);
        let dir = -(before.p - end.p).normalize_or_zero();
        let total = frame.escaped(dir);
        let share = |a: f32, b: f32, c: f32| if c > 0.0 { a * b / c } else { 0.0 };
        frame.infinite_lights.iter().filter_map(move |&l| {
            let le = frame.lights[l as usize].radiance_escaping(dir);
            (le != Rgb::ZERO).then(|| {
                let part = Rgb::new(
                    share(value.x, le.x, total.x),
                    share(value.y, le.y, total.y),
                    share(value.z, le.z, total.z),
                );
                (l, part)
            })
        })
    }

    /// [`Self::record_strategy`] of one part: `escape`, for an escaped path's part, the light
    /// at infinity it is the radiance of.
    fn record_part(
        &self,
        r: &mut Record,
        (s, t): (usize, usize),
        sampled: Option<&Vertex>,
        (value, blocked): (Rgb, bool),
        (mis, escape): (&MisParts, Option<u32>),
    ) {
        let first = &self.camera[1];
        let next = self.next_after_first(s, t, sampled);
        let stable = self.path_is_stable(s, t, sampled);
        // A connection blocked here is kept only for a stable path with a segment to test in
        // the other frames (and never shifted).
        if blocked && (!stable || s == 0) {
            return;
        }
        let Some(next) = next else {
            // x1 itself is stable (or the record would not be reusable).
            r.emitted += value;
            return;
        };
        let f = if t >= 3 {
            self.first_to_x2.f(first, next)
        } else {
            first.f(next, false)
        };
        let div = |a: f32, b: f32| if b > 0.0 { a / b } else { 0.0 };
        let rest = Rgb::new(div(value.x, f.x), div(value.y, f.y), div(value.z, f.z));
        let wi = (next.p - first.p).normalize_or_zero();
        let link = if s == 0 || self.frame.geometry_is_static() {
            None
        } else {
            let pt = &self.camera[t - 1];
            let q = if s == 1 {
                sampled
            } else {
                self.light.get(s - 1)
            };
            q.map(|q| self.chain_segment(pt, q))
        };
        if blocked && link.is_none() {
            return;
        }
        let start = r.shifts.len() as u32;
        let moved = if !stable && !r.narrow {
            self.shift_strategy(
                s,
                t,
                sampled,
                (rest, mis.inner_weight()),
                (r.u_lens, &r.carried),
                &mut r.shifts,
            )
        } else {
            None
        };
        // The chains' segments at the moved vertex z_k (the path z_0 … z_{s+t−1}: edge (e,
        // e + 1) is camera chain segment e − 1 below t − 1, the link at t − 1, light chain
        // segment s + t − 2 − e above): the shift's entries hold those.
        let mut moved_segments = 0u32;
        let mut link = link;
        if let Some(k) = moved {
            // (Edge k exists where B is not the light end.)
            // (Edge 0, the lens's to x1, is in no chain.)
            for e in [k - 1, k].into_iter().filter(|&e| e >= 1 && e + 1 < s + t) {
                if e + 1 < t {
                    moved_segments |= 1 << (e - 1);
                } else if e + 1 == t {
                    link = None;
                } else {
                    moved_segments |= 1 << (16 + s + t - 2 - e);
                }
            }
        }
        let scaled = if stable || (moved.is_some() && escape.is_some()) {
            None
        } else {
            self.scaled_light_end(s, t, sampled, escape, moved.is_some())
        };
        r.connections.push(Connection {
            wi,
            rest,
            bounces: (s + t - 2) as u32,
            camera_segments: (t - 2) as u8,
            light_segments: s.saturating_sub(1) as u8,
            link,
            stable,
            tracing: mis.tracing,
            shift: moved.map(|_| start),
            moved_segments,
            scaled,
            share: mis.share,
            source_blocked: blocked,
        });
    }

    /// The light strategy (s, t)'s path ends on where that light's emission alone changes
    /// over the shot ([`FrameScene::light_is_scaled`](crate::world::FrameScene::light_is_scaled))
    /// and every other vertex of the path is the same in every frame: the path is then the
    /// same in every frame, its contribution scaled by the light's radiance. `escape`: for a
    /// camera path that escapes, the light at infinity whose part of its estimate this is.
    /// `shifted`: the path is shifted (its one other vertex that changes carried with its
    /// object), and reused scaled too.
    fn scaled_light_end(
        &self,
        s: usize,
        t: usize,
        sampled: Option<&Vertex>,
        escape: Option<u32>,
        shifted: bool,
    ) -> Option<u32> {
        let end = match s {
            0 => self.camera.get(t.checked_sub(1)?)?,
            1 => sampled?,
            _ => self.light.first()?,
        };
        let l = match end.kind {
            VertexKind::Light { light: None } => escape?,
            _ => end.light_end()?,
        };
        if !self.frame.light_is_scaled(l) {
            return None;
        }
        let camera = &self.camera[1..if s == 0 { t - 1 } else { t }];
        let light = if s >= 2 { &self.light[1..s] } else { &[][..] };
        let changing = camera
            .iter()
            .chain(light)
            .filter(|v| !self.stable_vertex(v))
            .count();
        (changing <= usize::from(shifted)).then_some(l)
    }
}
