//! Four triangles tested against one ray at once: the watertight test of [`super::triangle`] in
//! `f32x4` lanes, lane for lane the same arithmetic in the same order, so every lane's answer is
//! bit for bit the scalar test's.
//!
//! The scalar test recomputes an edge function in double when it comes out exactly zero (a ray
//! through an edge or a vertex). A packet where any lane has such a zero hands all four lanes to
//! the scalar test, so the exact path is the same code as before, and rare.

use glam::Vec3;
use wide::{CmpEq, CmpGt, CmpLt, f32x4};

use super::triangle::{RayPrep, TriHit, intersect};

/// Four triangles' corners: `v[corner][axis]`, lanes are triangles. A leaf with fewer than four
/// repeats its last triangle (a repeat never wins over the original: hits must be strictly
/// closer).
#[derive(Clone, Copy, Debug)]
pub struct Triangle4 {
    v: [[f32x4; 3]; 3],
}

impl Triangle4 {
    /// Packs one to four triangles.
    pub fn new(tris: &[[Vec3; 3]]) -> Self {
        let lane = |i: usize| tris[i.min(tris.len() - 1)];
        let v =
            [0, 1, 2].map(|c| [0, 1, 2].map(|a| f32x4::from([0, 1, 2, 3].map(|i| lane(i)[c][a]))));
        Self { v }
    }

    /// Asks for the packet's cache lines (144 bytes: three lines from its start, a fourth
    /// only when it starts past the middle of a line).
    #[inline(always)]
    pub fn prefetch(&self) {
        #[cfg(target_arch = "x86_64")]
        {
            safe_arch::prefetch_t0(&self.v[0][0]);
            safe_arch::prefetch_t0(&self.v[1][1]);
            safe_arch::prefetch_t0(&self.v[2][2]);
        }
    }

    /// The triangle in lane `i`.
    pub(super) fn lane(&self, i: usize) -> [Vec3; 3] {
        self.v
            .map(|c| Vec3::new(c[0].to_array()[i], c[1].to_array()[i], c[2].to_array()[i]))
    }
}

/// Per-ray constants of the packet test: the shear of [`RayPrep`] as lanes, axes in the ray's
/// `kx, ky, kz` order.
#[derive(Clone, Copy, Debug)]
pub struct PacketRay {
    prep: RayPrep,
    k: [usize; 3],
    org: [f32x4; 3],
    shear: [f32x4; 3],
}

impl PacketRay {
    #[inline(always)]
    pub fn new(prep: &RayPrep) -> Self {
        let k = prep.axes();
        let s = prep.shear();
        Self {
            prep: *prep,
            k,
            org: [
                f32x4::splat(prep.org[k[0]]),
                f32x4::splat(prep.org[k[1]]),
                f32x4::splat(prep.org[k[2]]),
            ],
            shear: [f32x4::splat(s[0]), f32x4::splat(s[1]), f32x4::splat(s[2])],
        }
    }
}

/// Per lane: `Some` hit with `t` in `(0, t_max)`.
type Lanes = [Option<TriHit>; 4];

/// The four lanes' answers.
#[inline(always)]
fn solve(r: &PacketRay, p: &Triangle4, t_max: f32) -> Lanes {
    // Corners relative to the origin, sheared so the ray runs along +z (as the scalar test).
    let rel = |c: usize, j: usize| p.v[c][r.k[j]] - r.org[j];
    let (az, bz, cz) = (rel(0, 2), rel(1, 2), rel(2, 2));
    let ax = rel(0, 0) - r.shear[0] * az;
    let ay = rel(0, 1) - r.shear[1] * az;
    let bx = rel(1, 0) - r.shear[0] * bz;
    let by = rel(1, 1) - r.shear[1] * bz;
    let cx = rel(2, 0) - r.shear[0] * cz;
    let cy = rel(2, 1) - r.shear[1] * cz;
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    let zero = f32x4::splat(0.0);
    if (u.cmp_eq(zero) | v.cmp_eq(zero) | w.cmp_eq(zero)).any() {
        // An edge function is exactly zero somewhere: the scalar test's double-precision path.
        return [0, 1, 2, 3].map(|i| intersect(&r.prep, &p.lane(i), t_max));
    }
    let outside = (u.cmp_lt(zero) | v.cmp_lt(zero) | w.cmp_lt(zero))
        & (u.cmp_gt(zero) | v.cmp_gt(zero) | w.cmp_gt(zero));
    if outside.all() {
        return [None; 4];
    }
    let det = u + v + w;
    let t_scaled = u * (r.shear[2] * az) + v * (r.shear[2] * bz) + w * (r.shear[2] * cz);
    let inv = f32x4::splat(1.0) / det;
    let t = t_scaled * inv;
    let valid = !outside & !det.cmp_eq(zero) & t.cmp_gt(zero) & t.cmp_lt(f32x4::splat(t_max));
    let bits = valid.move_mask();
    if bits == 0 {
        return [None; 4];
    }
    let (t, v, w, inv) = (t.to_array(), v.to_array(), w.to_array(), inv.to_array());
    [0, 1, 2, 3].map(|i| {
        (bits >> i & 1 == 1).then(|| TriHit {
            t: t[i],
            b1: v[i] * inv[i],
            b2: w[i] * inv[i],
        })
    })
}

/// The closest of the packet's hits before `t_max` (the first lane among equals): lane and hit.
#[inline(always)]
pub fn intersect4(r: &PacketRay, p: &Triangle4, t_max: f32) -> Option<(usize, TriHit)> {
    let mut best: Option<(usize, TriHit)> = None;
    for (i, h) in solve(r, p, t_max).into_iter().enumerate() {
        if let Some(h) = h {
            if best.is_none_or(|(_, b)| h.t < b.t) {
                best = Some((i, h));
            }
        }
    }
    best
}

/// Bit `i` set where lane `i`'s triangle is hit before `t_max` (each lane's answer the scalar
/// test's).
#[inline(always)]
pub fn hit_lanes4(r: &PacketRay, p: &Triangle4, t_max: f32) -> u32 {
    solve(r, p, t_max)
        .iter()
        .enumerate()
        .fold(0, |m, (i, h)| m | (h.is_some() as u32) << i)
}

/// True when any of the packet's triangles is hit before `t_max`.
#[inline(always)]
pub fn occluded4(r: &PacketRay, p: &Triangle4, t_max: f32) -> bool {
    solve(r, p, t_max).iter().any(Option::is_some)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lane by lane, the packet answers exactly what the scalar test answers, through the exact
    /// path too (rays along an axis through shared vertices).
    #[test]
    fn packet_lanes_equal_the_scalar_test_bit_for_bit() {
        let mut s = 3u32;
        let mut r = move || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let mut checked = 0;
        for round in 0..4000 {
            let tris: Vec<[Vec3; 3]> = (0..1 + round % 4)
                .map(|_| [0; 3].map(|_| Vec3::new(r(), r(), r())))
                .collect();
            let packet = Triangle4::new(&tris);
            let (org, dir) = if round % 5 == 0 {
                // Straight down through a vertex: edge functions exactly zero.
                let c = tris[0][round % 3];
                (c + Vec3::Z, -Vec3::Z)
            } else {
                (Vec3::new(r(), r(), r()) * 2.0, Vec3::new(r(), r(), r()))
            };
            if dir.length() < 1e-3 {
                continue;
            }
            let prep = RayPrep::new(org, dir);
            let pr = PacketRay::new(&prep);
            let t_max = if round % 7 == 0 { 1.5 } else { f32::INFINITY };
            let lanes = solve(&pr, &packet, t_max);
            for (i, lane) in lanes.iter().enumerate() {
                let scalar = intersect(&prep, &tris[i.min(tris.len() - 1)], t_max);
                match (lane, scalar) {
                    (None, None) => {}
                    (Some(a), Some(b)) => {
                        assert_eq!(
                            (a.t.to_bits(), a.b1.to_bits(), a.b2.to_bits()),
                            (b.t.to_bits(), b.b1.to_bits(), b.b2.to_bits())
                        );
                        checked += 1;
                    }
                    _ => panic!("round {round} lane {i}: packet {lane:?}, scalar {scalar:?}"),
                }
            }
            let best = intersect4(&pr, &packet, t_max);
            let want = tris
                .iter()
                .enumerate()
                .filter_map(|(i, t)| intersect(&prep, t, t_max).map(|h| (i, h)))
                .fold(None, |b: Option<(usize, TriHit)>, (i, h)| match b {
                    Some((_, bh)) if bh.t <= h.t => b,
                    _ => Some((i, h)),
                });
            assert_eq!(best.map(|b| b.0), want.map(|w| w.0));
            assert_eq!(occluded4(&pr, &packet, t_max), want.is_some());
            let lanes_hit = (0..4).fold(0, |m, i| {
                let scalar = intersect(&prep, &tris[i.min(tris.len() - 1)], t_max);
                m | (scalar.is_some() as u32) << i
            });
            assert_eq!(hit_lanes4(&pr, &packet, t_max), lanes_hit);
        }
        assert!(checked > 200, "only {checked} hits compared");
    }
}
