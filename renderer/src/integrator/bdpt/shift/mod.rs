//! Shifting a path through a moving object or from a moving light into the other frames of a
//! window.
//!
//! A strategy's path z_0 … z_n (the camera subpath, then the light subpath reversed) whose one
//! vertex that changes over the shot, B = z_k (k ≥ 1), lies on an object that moves or
//! deforms (k < n), or is the light end on a light that moves (k = n) is the same path in
//! frame h once B is carried with the object or the light ([`carry`]), every other vertex
//! kept (a reconnection shift: z_{k−1} and z_{k+1} do not move, so the segments at B are
//! reconnected). Where B is the first eye vertex x1 itself (k = 1), its neighbour toward the
//! camera is frame h's lens, which sees x1 where h poses it: the record carries x1 into every
//! frame once ([`Bdpt::carry_first`], [`CarriedFirst`]) and every shifted strategy through it
//! reads that, and the splat evaluates x1's BSDF as h poses it (`temporal::reuse`). A light
//! that moves (a rectangle, disk, sphere or point whose transform animates while its
//! emission, visibility and area do not) carries B by its
//! place on the light's shape (its coordinates along a rectangle's or disk's axes, its
//! direction from a sphere's centre), Jacobian 1; its emission there is the source's, so the
//! estimate changes by the geometry at B and its neighbour's BSDF toward it. An object that
//! moves rigidly (its transform animates by rotation, translation and uniform scale, its mesh
//! does not) carries B by B_h = M_h B with M_h = W_h(t) W_f(t)⁻¹; any other (its points or
//! normals animate, or its transform shears) carries B by its triangle and barycentric
//! coordinates onto the mesh as h poses it, shaded as h's own hit there would be. Objects
//! whose texture coordinates or display colour animate are not carried (B's lobes, which
//! decide whether a path is shifted, must be the same in every frame). The shifted estimate
//! for h is the source's times the ratio of the shifted path's throughput to the source's
//! over the factors B touches (the BSDFs or emission at z_{k−1}, B, z_{k+1} and the two
//! segments, each counted as the walk or the connection counts it), times the area Jacobian
//! of the carry at B (the squared scale of M_h, or the ratio of the triangle's areas in h and
//! f), times the ratio of the strategy's MIS weight on the shifted path (as h's
//! own sample would weigh it: h's lens, h's view of x1) to the source's. The densities stay
//! the source's: the estimator is f_h(T x̄) |J| / p_f(x̄).
//!
//! Each frame weighs a shifted path by the pairwise MIS over source frames of
//! [`crate::temporal`], with each frame's density of x1 scaled by its density of sampling
//! the moved part of the path relative to the source's ([`Shifted::density`]), and the frames
//! where the shifted path is not valid (the object absent, a segment blocked, x1 not facing
//! B, a density or the contribution 0) counted as not producing it: a frame's own record asks
//! of each neighbour the same predicate the neighbour's record asks of the frame, so the
//! weights still sum to one. Which strategies are shifted depends on the path and the
//! strategy alone; the others serve their own frame, as before. Since every shifted estimate
//! carries the in-frame weight h's own sample gives the same strategy, shifting some
//! strategies of a path and not others keeps every frame unbiased. Paths of more than
//! [`MAX_SHIFTED_BOUNCES`] scattering events are not shifted (they cost more than they give).
//!
//! Where the pass traces light onto the lens, the shifted path carries its own light-tracing
//! sums ([`LightTracing`], from the shifted path's densities): h's light tracing counts the
//! camera-side strategies once on such a path (it is not unchanged over the shot), and so does
//! the factor the splat takes the shifted estimate to h's weight with. A tracer without a
//! [`ShiftWindow`] shifts nothing.

mod carry;
mod throughput;

use glam::Vec3;

use self::carry::Carry;
use self::throughput::ratio_of;
use super::Bdpt;
use super::mis::LightTracing;
use super::vertex::{Vertex, VertexKind};
use crate::camera::{Camera, Depth};
use crate::geometry::{Ray, Rgb};
use crate::world::FrameScene;

/// The most scattering events a shifted path has. Each shifted strategy costs a re-evaluation
/// and two visibility tests per frame of the window; longer paths carry little of a pixel's
/// light. On the moving-ball bench shot (48 × 48, 17 frames, ±8) the pass's efficiency was
/// 2300 without shifts, 3361 / 3358 shifting up to 2 / 3 bounces and 2608 shifting every path.
pub const MAX_SHIFTED_BOUNCES: usize = 3;

/// One frame of the source's window, as the shift needs it.
pub struct ShiftTarget<'a> {
    pub camera: &'a Camera,
    pub frame: &'a FrameScene<'a>,
    /// Per instance of the source frame: the same object's instance here, where its
    /// vertices are carried ([`Carry`]).
    instances: Vec<Option<u32>>,
}

/// The frames of a source frame's window (its own included), in slot order.
pub struct ShiftWindow<'a> {
    pub targets: Vec<ShiftTarget<'a>>,
    /// Per instance of the source frame: how its vertices are carried into the other frames
    /// (only vertices on carried instances are moved).
    carry: Vec<Carry>,
    /// The source frame's place among `targets`.
    own: Option<usize>,
    /// The negative control's wrong variant: the shifted estimate keeps the source's
    /// throughput and weight (B's move ignored but for visibility). Never set it otherwise.
    pub unweighted: bool,
    /// Which first vertices on moving objects are carried ([`Bdpt::carry_first`]).
    pub first: FirstCarry,
}

/// Which first vertices on moving objects the pass carries with them into the other frames of
/// the window ([`Bdpt::carry_first`]); the others serve their own frame alone, and the pixels
/// that see them take the top-up samples of what no other frame serves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FirstCarry {
    /// None (the baseline the carry is measured against).
    None,
    /// Those on objects that move rigidly (the default). A first vertex on a deforming mesh
    /// stays with its frame: carried by triangle and barycentric coordinates it cost the real
    /// skinned shot (`bench/real_skel.sh`) 1.4–1.6× the pass's time for 1.5× its squared error
    /// at equal samples, the top-up it no longer took not made up by the window's samples
    /// (bench/README.md, "Latest (2026-12-25, session 2)"); on the deforming-blob bench shot it
    /// was no better than kept.
    #[default]
    Rigid,
    /// Those on deforming meshes too.
    Deforming,
}

impl FirstCarry {
    /// Whether first vertices on an instance carried `c` are carried.
    fn carries(self, c: Carry) -> bool {
        match self {
            FirstCarry::None => false,
            FirstCarry::Rigid => c == Carry::Rigid,
            FirstCarry::Deforming => c != Carry::No,
        }
    }
}

impl<'a> ShiftWindow<'a> {
    /// Per instance of `frame`: true where the pass carries first vertices on it into the
    /// other frames with `first` (an object that moves or deforms, found again by its prim path
    /// and mesh, whose texture coordinates and colours hold still, carried as `first` says).
    pub fn first_carried_instances(frame: &FrameScene, first: FirstCarry) -> Vec<bool> {
        if first == FirstCarry::None {
            return Vec::new();
        }
        carries(frame)
            .into_iter()
            .map(|c| first.carries(c))
            .collect()
    }

    /// True when `v` is a surface point, not on a light, of an instance the shift carries,
    /// with a BSDF another view can re-evaluate and no delta lobe: a vertex the shift can
    /// move.
    fn carries_surface(&self, v: &Vertex) -> bool {
        self.carries_surface_if(v, |c| c != Carry::No)
    }

    /// [`Self::carries_surface`] where the window also carries first vertices on `v`'s
    /// instance ([`ShiftWindow::first`]): an x1 the record carries.
    fn carries_first(&self, v: &Vertex) -> bool {
        self.carries_surface_if(v, |c| self.first.carries(c))
    }

    /// [`Self::carries_surface`] with `carried` deciding from how `v`'s instance is carried.
    fn carries_surface_if(&self, v: &Vertex, carried: impl Fn(Carry) -> bool) -> bool {
        v.kind == VertexKind::Surface
            && v.light.is_none()
            && v.bsdf
                .is_some_and(|b| super::record::reusable_bsdf(&b) && b.has_non_delta())
            && self
                .carry
                .get(v.instance as usize)
                .is_some_and(|&c| carried(c))
    }

    /// The window of `source` over `frames` (camera and scene of each, in slot order).
    pub fn new(
        source: &FrameScene,
        frames: impl IntoIterator<Item = (&'a Camera, &'a FrameScene<'a>)>,
    ) -> Self {
        let unique = unique_instances;
        let carry = carries(source);
        let targets: Vec<ShiftTarget> = frames
            .into_iter()
            .map(|(camera, frame)| {
                let by_key = unique(frame);
                let instances = source
                    .instances
                    .iter()
                    .zip(carry.iter())
                    .map(|(i, &c)| {
                        (c != Carry::No)
                            .then(|| by_key.get(&(i.path.as_str(), i.mesh)).copied().flatten())
                            .flatten()
                    })
                    .collect();
                ShiftTarget {
                    camera,
                    frame,
                    instances,
                }
            })
            .collect();
        let own = targets
            .iter()
            .position(|t: &ShiftTarget| std::ptr::eq(t.frame, source));
        Self {
            targets,
            carry,
            own,
            unweighted: false,
            first: FirstCarry::default(),
        }
    }
}

/// How a shift carries each instance of `frame` into the other frames.
fn carries(frame: &FrameScene) -> Vec<Carry> {
    let keys = unique_instances(frame);
    frame
        .instances
        .iter()
        .map(|i| {
            let unique = keys
                .get(&(i.path.as_str(), i.mesh))
                .is_some_and(Option::is_some);
            Carry::of(frame, i, unique)
        })
        .collect()
}

/// The moving instances of `frame` by prim path and mesh: an instance is found again in
/// another frame by that pair, where it names one instance only (an instancer's prototype with
/// two parts of one mesh gives both the instance's path: those are not followed).
fn unique_instances<'f>(
    frame: &'f FrameScene,
) -> std::collections::HashMap<(&'f str, u32), Option<u32>> {
    let mut by_key = std::collections::HashMap::new();
    for (j, i) in frame
        .instances
        .iter()
        .enumerate()
        .filter(|(_, i)| !i.stable)
    {
        by_key
            .entry((i.path.as_str(), i.mesh))
            .and_modify(|e| *e = None)
            .or_insert(Some(j as u32));
    }
    by_key
}

/// A first vertex x1 on an object the shift carries, placed in one frame of the window: the
/// moved vertex of every strategy through it that is shifted (k = 1), and where that frame's
/// splat sees it.
#[derive(Clone, Debug)]
pub struct CarriedFirst {
    /// x1 as that frame poses it (its BSDF there), facing that frame's lens point: `wo` and
    /// `pdf_fwd` are that frame's view's.
    pub vertex: Vertex,
    /// That frame's camera's view of it, at the sample's lens position and time.
    pub view: crate::camera::CameraView,
    /// The carry's area Jacobian dA_h / dA_f at x1.
    pub jacobian: f32,
}

/// One connection shifted into one frame of the window.
#[derive(Clone, Copy, Debug)]
pub struct Shifted {
    /// Direction from x1 toward the moved vertex.
    pub wi: Vec3,
    /// The estimate divided by x1's BSDF, as [`super::Connection::rest`]; 0 where that frame
    /// cannot produce the path (see the module's predicate; the segments' visibility is the
    /// splat's to test).
    pub rest: Rgb,
    /// The segments at the moved vertex B in that frame, each from B's neighbour on the path
    /// (the one toward x1, then the other; from B where that one is a light at infinity).
    pub segments: [Ray; 2],
    /// What takes the estimate to that frame's light-tracing weight, as
    /// [`super::Connection::tracing`].
    pub tracing: LightTracing,
    /// That frame's density of sampling the moved part of the path (B and the vertices
    /// after it on their subpaths, and x1's lobe toward the next vertex, as that frame's own
    /// sample would), over the source frame's, both per area at the source's B (that frame's
    /// times the carry's Jacobian): it scales that frame's density of x1 in the
    /// weights over source frames, so a shift that lands where the target samples far more
    /// densely than the source gives way to the target's own samples (the balance heuristic's
    /// bound on the shifted estimate).
    pub density: f64,
}

impl Shifted {
    /// A frame that cannot produce the path.
    const INVALID: Shifted = Shifted {
        wi: Vec3::ZERO,
        rest: Rgb::ZERO,
        segments: [Ray {
            origin: Vec3::ZERO,
            dir: Vec3::Z,
            t_max: 0.0,
            time: 0.0,
        }; 2],
        tracing: LightTracing::NONE,
        density: 0.0,
    };

    /// True where that frame can produce the path (its visibility aside).
    pub fn valid(&self) -> bool {
        self.rest.max_element() > 0.0
    }
}

/// What the shifts of one record share per frame of the window (its index in
/// [`ShiftWindow::targets`]): the frame's view of x1, and the moved object's placement there,
/// each made when a shift first asks for it.
#[derive(Default)]
pub(super) struct ShiftCache {
    views_key: Option<[u32; 6]>,
    placements_key: Option<(u32, u32)>,
    views: Vec<Option<Option<crate::camera::CameraView>>>,
    placements: Vec<Option<Option<carry::Placement>>>,
}

impl ShiftCache {
    /// Keeps the entries made for the same x1, lens sample and time (views), the same
    /// instance and time (placements); forgets the others.
    fn prepare(&mut self, targets: usize, views_key: [u32; 6], placements_key: (u32, u32)) {
        if self.views_key != Some(views_key) || self.views.len() != targets {
            self.views_key = Some(views_key);
            self.views.clear();
            self.views.resize(targets, None);
        }
        if self.placements_key != Some(placements_key) || self.placements.len() != targets {
            self.placements_key = Some(placements_key);
            self.placements.clear();
            self.placements.resize(targets, None);
        }
    }
}

/// Where vertex i of a strategy's path is: the path is z_0 … z_n, the camera subpath's t
/// vertices then the light subpath's s in reverse (light tracing's order: z_t joins z_{t−1}).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum At {
    Camera(usize),
    Light(usize),
    /// The light point next-event estimation sampled (s = 1).
    Sampled,
}

/// Strategy (s, t)'s path over the tracer's subpaths or a moved copy of them.
#[derive(Clone, Copy)]
struct Path<'v> {
    cam: &'v [Vertex],
    light: &'v [Vertex],
    sampled: Option<&'v Vertex>,
    s: usize,
    t: usize,
}

impl<'v> Path<'v> {
    fn last(&self) -> usize {
        self.s + self.t - 1
    }

    fn at(&self, i: usize) -> At {
        if i < self.t {
            At::Camera(i)
        } else if self.s == 1 {
            At::Sampled
        } else {
            At::Light(self.s + self.t - 1 - i)
        }
    }

    fn z(&self, i: usize) -> Option<&'v Vertex> {
        match self.at(i) {
            At::Camera(i) => self.cam.get(i),
            At::Light(a) => self.light.get(a),
            At::Sampled => self.sampled.or(self.light.first()),
        }
    }
}

/// True where B = z_k is the first vertex of a light subpath from a light at infinity (its
/// neighbour z_{k+1} that origin).
fn origin_at_infinity(frame: &FrameScene, path: &Path, k: usize) -> bool {
    path.s >= 2
        && k + 1 == path.last()
        && path
            .light
            .first()
            .and_then(|y| light_of(frame, y))
            .is_some_and(|l| l.is_infinite())
}

/// The light a light vertex or an emitting surface vertex is, if any.
fn light_of<'f>(frame: &'f FrameScene, v: &Vertex) -> Option<&'f crate::light::Light> {
    match v.kind {
        VertexKind::Light { light: Some(l) } => frame.lights.get(l as usize),
        _ => v.light.and_then(|l| frame.lights.get(l as usize)),
    }
}

impl Bdpt<'_> {
    /// The vertex of strategy (s, t)'s path a shift moves, where the path can be shifted: the
    /// path's one vertex that changes over the shot (x1 itself included, which the record
    /// carries: [`Bdpt::carry_first`]) lies on an object that moves or deforms and is carried
    /// ([`Carry`]), with a BSDF rough enough to re-evaluate, no delta lobe at it or its
    /// neighbours, and a light end the shift can re-evaluate next to it; or it is a light end
    /// on a light that moves. A function of the path and the strategy alone (never of the
    /// subpaths past it), so a frame's own sample and a neighbour's shifted one agree on it.
    fn moved_vertex(&self, s: usize, t: usize, sampled: Option<&Vertex>) -> Option<usize> {
        let window = self.shift?;
        if t < 2 {
            return None;
        }
        if s + t - 2 > MAX_SHIFTED_BOUNCES {
            return None;
        }
        let frame = self.frame;
        let path = Path {
            cam: &self.camera,
            light: &self.light,
            sampled,
            s,
            t,
        };
        let n = path.last();
        let mut moved = None;
        for i in 1..=n {
            let v = path.z(i)?;
            // A light end whose emission alone changes (a flickering practical) is the same
            // place in every frame: the shifted path is reused scaled by its radiance there
            // (`Connection::scaled`).
            let same_place = self.stable_vertex(v) || (i == n && self.scaled_place(v));
            if !same_place {
                if moved.is_some() {
                    return None;
                }
                moved = Some(i);
            }
        }
        // x1 itself (k = 1) where the record carries it ([`Bdpt::carry_first`]): its
        // neighbours are the lens, which the splat sees x1 from, and z_2.
        let k = moved?;
        let b = path.z(k)?;
        // Neighbours without a delta lobe (a delta direction would not follow B's move).
        let plain = |v: &Vertex| {
            v.bsdf
                .is_none_or(|b| super::record::reusable_from_the_same_view(&b))
        };
        if k == n {
            // The light end, on a light that moves ([`carry::moving_light`]).
            return (carry::moving_light(frame, b).is_some() && plain(path.z(k - 1)?)).then_some(k);
        }
        if !window.carries_surface(b) {
            return None;
        }
        if !(plain(path.z(k - 1)?) && plain(path.z(k + 1)?)) {
            return None;
        }
        if k + 1 == n {
            // The light end next to B: a light the shift can re-evaluate from B's new place.
            let end = path.z(n)?;
            let ok = match path.at(n) {
                // (A delta direction too: the shifted connection keeps it, as it keeps a sun
                // disk's sampled direction.)
                At::Sampled => light_of(frame, end).is_some(),
                // A light subpath's origin: on a light's shape, or at infinity (a dome, a
                // distant light of any angle), whose origin follows B along the direction the
                // shift keeps (`shift_into`).
                At::Light(_) => {
                    light_of(frame, end).is_some_and(|l| l.is_infinite() || !l.is_delta())
                }
                // A camera subpath that reached a light: its shape, or the lights at infinity.
                At::Camera(_) => end.is_light(),
            };
            if !ok {
                return None;
            }
        }
        Some(k)
    }

    /// True when `v` is a point on a light whose emission alone changes over the shot
    /// ([`FrameScene::light_is_scaled`]): its shape, the sample on it or a light subpath's
    /// origin, at a finite place or at infinity (a dome dimming, or a steady sun beside it,
    /// which scales by 1: the lights at infinity scale as one class). Not a camera path that
    /// escapes: it sees every light at infinity at once, and is split among them
    /// (`Bdpt::record_strategy`), which the shift does not do.
    pub(super) fn scaled_place(&self, v: &Vertex) -> bool {
        !self.scaled_unshifted && v.light_end().is_some_and(|l| self.frame.light_is_scaled(l))
    }

    /// x1 carried into every frame of the window (in its order) onto `out`, where it lies
    /// on an object whose first vertices the window carries ([`ShiftWindow::first`]), is no
    /// light, and has lobes another view can
    /// re-evaluate (and no delta one): `None` for a frame where the object is absent or its
    /// camera does not see x1 there. False (and `out` empty) where x1 is not carried.
    pub(crate) fn carry_first(
        &self,
        u_lens: glam::Vec2,
        out: &mut Vec<Option<CarriedFirst>>,
    ) -> bool {
        out.clear();
        let (Some(window), Some(x1)) = (self.shift, self.camera.get(1)) else {
            return false;
        };
        if !window.carries_first(x1) || self.stable_vertex(x1) {
            return false;
        }
        let on_triangle = carry::SourceTriangle::new();
        let time = x1.time;
        for (i, target) in window.targets.iter().enumerate() {
            let lens = |p: Vec3| {
                target
                    .camera
                    .view(p, u_lens, time, Depth::Scene)
                    .map(|v| p + v.wi * v.dist)
            };
            let moved = if window.own == Some(i) {
                Some((x1.clone(), 1.0))
            } else {
                self.placement(target, x1)
                    .and_then(|placement| self.carried(target, x1, (placement, &on_triangle), lens))
            };
            out.push(moved.and_then(|(mut vertex, jacobian)| {
                let view = target.camera.view(vertex.p, u_lens, time, Depth::Scene)?;
                vertex.wo = view.wi;
                vertex.pdf_fwd =
                    view.pdf_dir * vertex.ng.dot(view.wi).abs() / (view.dist * view.dist);
                Some(CarriedFirst {
                    vertex,
                    view,
                    jacobian,
                })
            }));
        }
        true
    }

    /// Strategy (s, t)'s path shifted into every frame of the window (in its order), pushed
    /// onto `out`, where the path can be shifted: the moved vertex's index then. `rest` and
    /// `weight` are the source's (`Connection::rest`, the weight without light tracing);
    /// `carried`: x1 in every frame of the window where x1 itself moves (the record's
    /// [`Bdpt::carry_first`]), else empty.
    pub(super) fn shift_strategy(
        &self,
        s: usize,
        t: usize,
        sampled: Option<&Vertex>,
        (rest, weight): (Rgb, f32),
        (u_lens, carried): (glam::Vec2, &[Option<CarriedFirst>]),
        out: &mut Vec<Shifted>,
    ) -> Option<usize> {
        let k = self.moved_vertex(s, t, sampled)?;
        let window = self.shift?;
        let path = Path {
            cam: &self.camera,
            light: &self.light,
            sampled,
            s,
            t,
        };
        let own = self.local_throughput(&path, k);
        let start = out.len();
        let x1 = &self.camera[1];
        let b = path.z(k)?;
        // What the record's shifts share per frame: the frame's view of x1, and the moved
        // object's placement there.
        let mut cache = self.shift_cache.borrow_mut();
        let views_key = [x1.p.x, x1.p.y, x1.p.z, u_lens.x, u_lens.y, x1.time].map(f32::to_bits);
        let placements_key = (b.instance, b.time.to_bits());
        cache.prepare(window.targets.len(), views_key, placements_key);
        let on_triangle = carry::SourceTriangle::new();
        // B's neighbour that no frame moves, on its own subpath (toward the light end's
        // neighbour where B is the light end).
        let light_end = k == path.last();
        let prev = path.z(if k < t || light_end { k - 1 } else { k + 1 })?.p;
        // Where that neighbour is a light subpath's origin at infinity, it follows B (B keeps
        // the direction it is lit from).
        let from_infinity = origin_at_infinity(self.frame, &path, k);
        let prev_of = |p: Vec3| {
            Some(if from_infinity {
                p + (prev - b.p)
            } else {
                prev
            })
        };
        for (i, target) in window.targets.iter().enumerate() {
            if k == 1 {
                // x1 carried: the record placed it in every frame, with that frame's view.
                let shifted = carried
                    .get(i)
                    .and_then(Option::as_ref)
                    .and_then(|c| {
                        let moved = (c.vertex.clone(), c.jacobian);
                        self.shift_into(&path, k, own, (rest, weight), c.view, moved)
                    })
                    .unwrap_or(Shifted::INVALID);
                out.push(if window.unweighted && shifted.valid() {
                    Shifted { rest, ..shifted }
                } else {
                    shifted
                });
                continue;
            }
            let view = *cache.views[i]
                .get_or_insert_with(|| target.camera.view(x1.p, u_lens, x1.time, Depth::Scene));
            let mut carried = |b: &Vertex| {
                if light_end {
                    return self.carried_light(target, b, prev);
                }
                let placement =
                    (*cache.placements[i].get_or_insert_with(|| self.placement(target, b)))?;
                self.carried(target, b, (placement, &on_triangle), prev_of)
            };
            let shifted = view
                .and_then(|view| {
                    let bh = carried(b)?;
                    self.shift_into(&path, k, own, (rest, weight), view, bh)
                })
                .unwrap_or(Shifted::INVALID);
            let shifted = if window.unweighted && shifted.valid() {
                Shifted { rest, ..shifted }
            } else {
                shifted
            };
            out.push(shifted);
        }
        // Densities relative to the source frame's own (the entry of its own slot, made the
        // same way as every other frame's): where that one is not valid, nothing is shifted.
        let entries = &mut out[start..];
        let own = window
            .own
            .and_then(|i| entries.get(i))
            .filter(|e| e.valid() && e.density > 0.0)
            .map(|e| e.density);
        let Some(own) = own else {
            out.truncate(start);
            return None;
        };
        for e in entries {
            e.density /= own;
        }
        Some(k)
    }

    /// The path shifted into another frame of the window, seen from it as `view` sees x1, B
    /// carried there as `bh` with the carry's area Jacobian; `None` where that frame cannot
    /// produce it.
    fn shift_into(
        &self,
        path: &Path,
        k: usize,
        own: Rgb,
        (rest, weight): (Rgb, f32),
        view: crate::camera::CameraView,
        (bh, jacobian): (Vertex, f32),
    ) -> Option<Shifted> {
        let frame = self.frame;
        let (s, t) = (path.s, path.t);
        let x1 = &self.camera[1];
        let b = path.z(k)?;
        // The moved copy: h's lens and view of x1, B moved, the vertices whose direction
        // toward the previous one on their subpath passes through B turned toward it.
        let mut buffers = self.shift_buffers.borrow_mut();
        let (cam, light) = &mut *buffers;
        cam.clear();
        cam.extend_from_slice(&self.camera[..t]);
        light.clear();
        light.extend_from_slice(&self.light[..s.min(self.light.len())]);
        let mut sampled = path.sampled.cloned();
        // x1 as that frame has it: the source's, or carried there (k = 1).
        let x1 = if k == 1 { &bh } else { x1 };
        cam[0].p = x1.p + view.wi * view.dist;
        cam[1].wo = view.wi;
        cam[1].pdf_fwd = view.pdf_dir * x1.ng.dot(view.wi).abs() / (view.dist * view.dist);
        let escaped = |v: &Vertex| v.kind == (VertexKind::Light { light: None });
        // A light at infinity sampled or reached from B keeps its direction.
        let far = |v: &Vertex, from: &Vertex, to: Vec3| {
            let mut v = v.clone();
            v.p = to + (v.p - from.p);
            v
        };
        let sampled_far = path
            .sampled
            .is_some_and(|y| light_of(frame, y).is_some_and(|l| l.is_infinite()));
        match path.at(k) {
            At::Camera(1) => {
                let (wo, pdf_fwd) = (cam[1].wo, cam[1].pdf_fwd);
                cam[1] = bh.clone();
                (cam[1].wo, cam[1].pdf_fwd) = (wo, pdf_fwd);
            }
            At::Camera(i) => cam[i] = bh.clone(),
            At::Light(a) => light[a] = bh.clone(),
            At::Sampled => sampled = Some(bh.clone()),
        }
        if k + 1 < t {
            let next = &mut cam[k + 1];
            if escaped(next) {
                *next = far(next, b, bh.p);
            } else {
                next.wo = (bh.p - next.p).normalize_or_zero();
            }
        } else if k + 1 == t && s == 1 && sampled_far {
            sampled = sampled.map(|y| far(&y, b, bh.p));
        }
        if k > t {
            let a = s + t - 1 - (k - 1);
            light[a].wo = (bh.p - light[a].p).normalize_or_zero();
        }
        if origin_at_infinity(frame, path, k) {
            // The light subpath's origin at infinity, moved with B: the same direction, the
            // same density on the scene's disk, where that frame's light subpaths along it
            // reach B's new place (the pass's sphere is the same in every frame).
            light[0] = far(&light[0], b, bh.p);
            let dir = (bh.p - light[0].p).normalize_or_zero();
            if !frame.sphere.reached_from_infinity(bh.p, dir) {
                return None;
            }
        }
        let moved = Path {
            cam,
            light: if s >= 2 { light } else { &self.light },
            sampled: sampled.as_ref(),
            s,
            t,
        };
        let ratio = ratio_of(self.local_throughput(&moved, k), own);
        // x1 must face B's new place where B follows it (the side x1's BSDF reflects on).
        let wi = (moved.z(2)?.p - x1.p).normalize_or_zero();
        let x1_bsdf = x1.bsdf?;
        if !(wi.dot(x1_bsdf.ng) > 0.0 && wi.dot(x1_bsdf.frame.n) > 0.0) {
            return None;
        }
        // The densities the weights read that B's move changes, as h's own sample has them.
        let density = self.redo_densities(cam, light, &mut sampled, path, k)?;
        let parts = self.mis_parts_of(
            cam,
            if s >= 2 { light } else { &self.light },
            s,
            t,
            sampled.as_ref(),
            super::mis::Ends::default(),
        );
        let moved = Path {
            cam,
            light: if s >= 2 { light } else { &self.light },
            sampled: sampled.as_ref(),
            s,
            t,
        };
        // The segments at B, each from the vertex next to it that no frame moves (so a
        // window's segments on one side share an origin: tested as fans), or from B toward a
        // light at infinity.
        let at_infinity = |v: &Vertex| {
            escaped(v)
                || (v.kind != VertexKind::Surface
                    && light_of(frame, v).is_some_and(|l| l.is_infinite()))
        };
        let (before, moved_b) = (moved.z(k - 1)?, moved.z(k)?);
        let toward_next = || -> Option<Ray> {
            let after = moved.z(k + 1)?;
            Some(if at_infinity(after) {
                let dir = (after.p - moved_b.p).normalize_or_zero();
                frame.spawn(moved_b.p, moved_b.ng, dir, moved_b.time)
            } else {
                frame.segment(after.p, after.ng, moved_b.p, moved_b.ng, moved_b.time)
            })
        };
        let none = Shifted::INVALID.segments[0];
        let segments = if k == 1 {
            // x1 carried: its segment toward the lens is the splat's to test.
            [toward_next()?, none]
        } else {
            [
                frame.segment(before.p, before.ng, moved_b.p, moved_b.ng, moved_b.time),
                if k == path.last() {
                    // The light end: one segment (the second tests nothing).
                    Ray::new(moved_b.p, Vec3::Z, 0.0, moved_b.time)
                } else {
                    toward_next()?
                },
            ]
        };
        let rest_h = rest * ratio * (jacobian * parts.inner_weight() / weight);
        let valid = rest_h.is_finite() && rest_h.max_element() > 0.0;
        Some(Shifted {
            wi,
            rest: if valid { rest_h } else { Rgb::ZERO },
            segments,
            tracing: parts.tracing,
            // In the source's measure at B (h's density at B_h is per h's area).
            density: density * f64::from(jacobian),
        })
    }
}
