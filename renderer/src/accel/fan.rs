//! Shaft culling for a fan of segments from one point (Haines and Wallace, "Shaft Culling for
//! Efficient Ray-Traced Radiosity", 1991): one traversal that answers "nothing touches any of
//! them" for the whole fan.
//!
//! The multi-frame pass asks whether each reused first vertex is seen from each camera of its
//! window: up to 31 segments that share their origin and, along a camera path, spread over a
//! narrow angle. A [`Fan`] bounds their convex hull (the origin and the segments' ends) by a
//! pyramid from the origin around the fan's mean direction (four sides, a near and a far cap)
//! and the hull's bounding box. A traversal ([`super::Accel::fan_clear`]) enters only the boxes
//! the pyramid and the box may touch, and tests each triangle there: outside one of the
//! half-spaces, or the apex and the pyramid's far corners all on one side of the triangle's
//! plane. Where no triangle may touch the pyramid, no segment is blocked.
//!
//! The answer is conservative: `true` only where every segment's own ray test would find
//! nothing (the half-spaces are padded by more than that test's rounding, the triangle planes
//! are evaluated in double precision), `false` where something may touch the hull.
//!
//! Where something does, it is usually a few triangles (a wall the fan grazes, the curve of the
//! surface it leaves; the test is conservative, so most of them miss every segment). The same
//! traversal then collects the packets of triangles it could not rule out ([`Touched`], at
//! most [`MAX_TOUCHED`]: `Accel::fan_touched`): no other triangle can meet a segment of the fan,
//! so a segment those packets leave clear is clear (`Accel::occluded_among`: each tested as its
//! leaf would test it), and only a segment they block takes its own traversal, which decides
//! at rounding scale. On the real shader-ball dolly half the fans
//! touched something and all but 0.7 % of their segments were clear: the segments then each
//! cost a few packet tests instead of a traversal. Only where more packets are touched does the
//! caller test the segments one by one. The visibility answers, and the images, are those of
//! tracing every segment (tested against it).

use glam::{DVec3, Vec3};
use wide::{CmpGe, CmpLe, f32x8};

use crate::geometry::{Aabb, Ray};

/// The most segments in one fan (a window of ±15 frames has 31 cameras).
pub const MAX_FAN: usize = 32;

/// The most packets of triangles a fan may touch and still settle its segments by itself
/// ([`Touched`]).
pub const MAX_TOUCHED: usize = 16;

/// The packets of triangles a fan may touch, by instance (`Accel::fan_touched`): the only ones
/// any of its segments can hit, so a segment these leave clear is clear
/// (`Accel::occluded_among`), for a fraction of a traversal's cost.
#[derive(Clone, Copy, Debug)]
pub struct Touched {
    /// (instance, packet) pairs; the first `len` hold.
    pairs: [(u32, u32); MAX_TOUCHED],
    len: usize,
}

impl Default for Touched {
    fn default() -> Self {
        Self {
            pairs: [(0, 0); MAX_TOUCHED],
            len: 0,
        }
    }
}

impl Touched {
    /// Adds a packet; false where the list is full.
    pub fn push(&mut self, instance: u32, packet: u32) -> bool {
        if self.len == MAX_TOUCHED {
            return false;
        }
        self.pairs[self.len] = (instance, packet);
        self.len += 1;
        true
    }

    /// The (instance, packet) pairs held.
    pub fn pairs(&self) -> &[(u32, u32)] {
        &self.pairs[..self.len]
    }

    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The same without its last packet (the tests' negative control).
    #[cfg(test)]
    pub fn without_last(&self) -> Self {
        Self {
            len: self.len.saturating_sub(1),
            ..*self
        }
    }
}

/// Bounding half-spaces of the hull: four sides, the near cap, the far cap.
const PLANES: usize = 6;

/// A fan of segments from `apex`: the pyramid from the apex to a far rectangle that holds the
/// segments' hull, as the half-spaces bounding it and its corners.
#[derive(Clone, Copy, Debug)]
pub struct Fan {
    apex: Vec3,
    /// The far rectangle's corners: the pyramid is their hull with the apex.
    corners: [Vec3; 4],
    /// Half-space `k`: `normal[k] · (x − apex) ≤ offset[k]`.
    normal: [Vec3; PLANES],
    offset: [f32; PLANES],
    /// The hull's box, padded.
    lo: Vec3,
    hi: Vec3,
}

impl Fan {
    /// The fan from `apex` to each of `ends`; `None` where it spreads over a half-space or
    /// more (no mean direction has every end in front of it).
    pub fn new(apex: Vec3, ends: &[Vec3]) -> Option<Self> {
        if ends.is_empty() || !apex.is_finite() {
            return None;
        }
        // The mean direction: toward the ends' centroid.
        let centroid = ends.iter().fold(Vec3::ZERO, |c, e| c + *e) / ends.len() as f32;
        let w = (centroid - apex).normalize_or_zero();
        if w == Vec3::ZERO {
            return None;
        }
        // Across the fan: along its spread (first end to last, the camera path's direction),
        // so a fan along a path is thin in the other direction.
        let spread = ends[ends.len() - 1] - ends[0];
        let u = (spread - w * spread.dot(w)).normalize_or_zero();
        let u = if u == Vec3::ZERO {
            w.any_orthonormal_vector()
        } else {
            u
        };
        let v = w.cross(u);
        // Each end's slopes across the fan, how far along it the farthest reaches, the box.
        let (mut su, mut sv) = (
            [f32::INFINITY, f32::NEG_INFINITY],
            [f32::INFINITY, f32::NEG_INFINITY],
        );
        let mut far = 0.0f32;
        let (mut lo, mut hi) = (apex, apex);
        for e in ends {
            let d = *e - apex;
            let z = d.dot(w);
            // Every end in front of the apex (else the fan spreads over a half-space or more).
            if !(z > 0.0) {
                return None;
            }
            let (a, b) = (d.dot(u) / z, d.dot(v) / z);
            su = [su[0].min(a), su[1].max(a)];
            sv = [sv[0].min(b), sv[1].max(b)];
            far = far.max(z);
            lo = lo.min(*e);
            hi = hi.max(*e);
        }
        // Padding, by more than the rounding of these sums and of a ray test (relative to the
        // coordinates' magnitude): the pyramid of slopes widened by it at the far cap, the cap
        // moved out by it.
        let scale = lo.abs().max(hi.abs()).max_element();
        let margin = 1e-5 * (1.0 + scale);
        let widen = margin / far;
        let (su, sv) = (
            [su[0] - widen, su[1] + widen],
            [sv[0] - widen, sv[1] + widen],
        );
        let far = far + margin;
        let normal = [
            u - w * su[1],
            w * su[0] - u,
            v - w * sv[1],
            w * sv[0] - v,
            -w,
            w,
        ];
        // How far along each normal the pyramid reaches: 0 for the sides and the near cap
        // (through the apex), the far cap's distance for the far cap; padded again.
        let reach = [0.0, 0.0, 0.0, 0.0, 0.0, far];
        let mut offset = [0.0f32; PLANES];
        for ((o, n), r) in offset.iter_mut().zip(&normal).zip(reach) {
            *o = r + margin * n.length();
        }
        let corner = |a: f32, b: f32| apex + (w + u * a + v * b) * far;
        let fan = Self {
            apex,
            corners: [
                corner(su[0], sv[0]),
                corner(su[1], sv[0]),
                corner(su[1], sv[1]),
                corner(su[0], sv[1]),
            ],
            normal,
            offset,
            lo: lo - Vec3::splat(margin),
            hi: hi + Vec3::splat(margin),
        };
        fan.is_finite().then_some(fan)
    }

    /// The fan of `rays`' segments (`origin` to `at(t_max)`), at most [`MAX_FAN`] rays from
    /// one origin at one time; `None` where they are not, or spread too wide.
    pub fn of_segments<'r>(rays: impl IntoIterator<Item = &'r Ray>) -> Option<Self> {
        let mut rays = rays.into_iter();
        let first = rays.next()?;
        let mut ends = [first.at(first.t_max); MAX_FAN];
        let mut n = 1;
        for r in rays {
            if n == MAX_FAN || r.origin != first.origin || r.time != first.time {
                return None;
            }
            ends[n] = r.at(r.t_max);
            n += 1;
        }
        Self::new(first.origin, &ends[..n])
    }

    fn is_finite(&self) -> bool {
        self.lo.is_finite()
            && self.hi.is_finite()
            && self.corners.iter().all(|c| c.is_finite())
            && self.offset.iter().all(|o| o.is_finite())
            && self.normal.iter().all(|n| n.is_finite())
    }

    /// The fan with every point moved by `f` (an affine map, into an instance's object space:
    /// the moved pyramid holds the moved segments, and the new fan holds the moved pyramid).
    pub fn mapped(&self, f: impl Fn(Vec3) -> Vec3) -> Option<Self> {
        Self::new(f(self.apex), &self.corners.map(f))
    }

    /// Whether the hull may touch box `b`.
    pub fn touches_box(&self, b: &Aabb) -> bool {
        self.touches_boxes(&lanes_of(b)) & 1 != 0
    }

    /// Which of eight boxes (lanes of `planes`: lower x, y, z, then upper x, y, z, as a wide
    /// node keeps its children) the hull may touch: bit `i` for box `i`. Empty boxes (inverted)
    /// never.
    #[inline]
    pub(super) fn touches_boxes(&self, planes: &[f32x8; 6]) -> u32 {
        let s = f32x8::splat;
        let (lo, hi) = (self.lo.to_array(), self.hi.to_array());
        let mut inside = planes[0].cmp_le(s(hi[0]))
            & planes[1].cmp_le(s(hi[1]))
            & planes[2].cmp_le(s(hi[2]))
            & planes[3].cmp_ge(s(lo[0]))
            & planes[4].cmp_ge(s(lo[1]))
            & planes[5].cmp_ge(s(lo[2]));
        let a = self.apex.to_array();
        for (n, &o) in self.normal.iter().zip(&self.offset) {
            // The box corner least far along the normal.
            let n = n.to_array();
            let corner = |axis: usize| {
                let plane = if n[axis] >= 0.0 { axis } else { 3 + axis };
                (planes[plane] - s(a[axis])) * s(n[axis])
            };
            let reach = corner(0) + corner(1) + corner(2);
            inside &= reach.cmp_le(s(o));
        }
        inside.move_mask() as u32
    }

    /// False where triangle `t` certainly touches no segment of the fan: outside one of the
    /// pyramid's half-spaces, or with the apex and the far corners all on one side of its plane.
    pub fn touches_triangle(&self, t: &[Vec3; 3]) -> bool {
        let (lo, hi) = (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]));
        if hi.cmplt(self.lo).any() || lo.cmpgt(self.hi).any() {
            return false;
        }
        for (n, &o) in self.normal.iter().zip(&self.offset) {
            if t.iter().all(|p| n.dot(*p - self.apex) > o) {
                return false;
            }
        }
        // The triangle's plane, in double precision; the gap must exceed a ray test's rounding
        // (a few units in the last place of the coordinates involved).
        let d = |p: Vec3| DVec3::new(p.x as f64, p.y as f64, p.z as f64);
        let v0 = d(t[0]);
        let n = (d(t[1]) - v0).cross(d(t[2]) - v0);
        let len = n.length();
        if !(len > 0.0) {
            return true;
        }
        let scale = t
            .iter()
            .chain(std::iter::once(&self.apex))
            .fold(1.0 / 32.0f32, |m, p| m.max(p.abs().max_element()));
        let gap = len * f64::from(scale) * (1.0 / (1u64 << 21) as f64);
        let side = |p: Vec3| {
            let s = n.dot(d(p) - v0);
            if s > gap {
                1
            } else if s < -gap {
                -1
            } else {
                0
            }
        };
        let first = side(self.apex);
        first == 0 || self.corners.iter().any(|c| side(*c) != first)
    }
}

/// One box as the first lane of a node's planes (the others empty).
pub(super) fn lanes_of(b: &Aabb) -> [f32x8; 6] {
    let lane = |v: f32, empty: f32| {
        let mut a = [empty; 8];
        a[0] = v;
        f32x8::from(a)
    };
    let (lo, hi) = (f32::INFINITY, f32::NEG_INFINITY);
    [
        lane(b.min.x, lo),
        lane(b.min.y, lo),
        lane(b.min.z, lo),
        lane(b.max.x, hi),
        lane(b.max.y, hi),
        lane(b.max.z, hi),
    ]
}
