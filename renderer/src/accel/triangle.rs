//! Watertight ray/triangle intersection (Woop, Benthin, Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2013): the ray is sheared so it runs along +Z, the triangle's edge
//! functions are evaluated in 2D, and a ray through an edge or vertex shared by two triangles hits
//! at least one of them. Edge functions that come out exactly zero are recomputed in double.

use glam::{Vec3, Vec3A};

/// Per-ray constants of the test (and of the box test): computed once per ray per BVH level.
#[derive(Clone, Copy, Debug)]
pub struct RayPrep {
    pub org: Vec3A,
    pub inv_dir: Vec3A,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

/// The reciprocal direction the box tests use: a component too small to invert becomes a huge
/// value of its sign (never infinite, so a slab test never multiplies 0 by infinity).
#[inline]
pub fn inv_dir_of(dir: Vec3) -> Vec3A {
    let safe = |d: f32| {
        if d.abs() < 1e-30 {
            1e30_f32.copysign(d)
        } else {
            1.0 / d
        }
    };
    Vec3A::new(safe(dir.x), safe(dir.y), safe(dir.z))
}

impl RayPrep {
    #[inline]
    pub fn new(org: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Self {
            org: org.into(),
            inv_dir: inv_dir_of(dir),
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// The same direction from another origin.
    #[inline]
    pub fn with_origin(&self, org: Vec3) -> Self {
        Self {
            org: org.into(),
            ..*self
        }
    }

    /// The axes `kx, ky, kz` of the shear: `kz` the direction's largest component.
    #[inline(always)]
    pub(crate) fn axes(&self) -> [usize; 3] {
        [self.kx, self.ky, self.kz]
    }

    /// The shear constants `sx, sy, sz`.
    #[inline(always)]
    pub(crate) fn shear(&self) -> [f32; 3] {
        [self.sx, self.sy, self.sz]
    }
}

/// A hit on a triangle: distance and the barycentric weights of its second and third vertex.
#[derive(Clone, Copy, Debug)]
pub struct TriHit {
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
}

/// Intersects triangle `v` with the prepared ray for `t` in `(0, t_max)`.
#[inline(always)]
pub fn intersect(r: &RayPrep, v: &[Vec3; 3], t_max: f32) -> Option<TriHit> {
    let o = Vec3::from(r.org);
    let a = v[0] - o;
    let b = v[1] - o;
    let c = v[2] - o;
    let (kx, ky, kz) = (r.kx, r.ky, r.kz);
    let ax = a[kx] - r.sx * a[kz];
    let ay = a[ky] - r.sy * a[kz];
    let bx = b[kx] - r.sx * b[kz];
    let by = b[ky] - r.sy * b[kz];
    let cx = c[kx] - r.sx * c[kz];
    let cy = c[ky] - r.sy * c[kz];
    let mut u = cx * by - cy * bx;
    let mut vv = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || vv == 0.0 || w == 0.0 {
        let (ax, ay, bx, by, cx, cy) = (
            ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
        );
        u = (cx * by - cy * bx) as f32;
        vv = (ax * cy - ay * cx) as f32;
        w = (bx * ay - by * ax) as f32;
    }
    if (u < 0.0 || vv < 0.0 || w < 0.0) && (u > 0.0 || vv > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + vv + w;
    if det == 0.0 {
        return None;
    }
    let az = r.sz * a[kz];
    let bz = r.sz * b[kz];
    let cz = r.sz * c[kz];
    let t_scaled = u * az + vv * bz + w * cz;
    let inv = 1.0 / det;
    let t = t_scaled * inv;
    if !(t > 0.0 && t < t_max) {
        return None;
    }
    Some(TriHit {
        t,
        b1: vv * inv,
        b2: w * inv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_inside_and_misses_outside() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let r = RayPrep::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
        let h = intersect(&r, &tri, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.25).abs() < 1e-6);
        let r = RayPrep::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z);
        assert!(intersect(&r, &tri, f32::INFINITY).is_none());
        assert!(
            intersect(
                &RayPrep::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z),
                &tri,
                0.5
            )
            .is_none()
        );
    }

    #[test]
    fn shared_edges_leak_no_rays() {
        // Two triangles sharing the diagonal of a quad; rays exactly through the inside of the
        // diagonal must hit at least one of them (the outer corners are the mesh's boundary).
        let q = [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        let t0 = [q[0], q[1], q[2]];
        let t1 = [q[0], q[2], q[3]];
        for i in 1..1000 {
            let s = -1.0 + 2.0 * i as f32 / 1000.0;
            let dir = Vec3::new(0.1, 0.05, -1.0).normalize();
            let target = Vec3::new(s, s, 0.0);
            let org = target - dir * 3.0;
            let r = RayPrep::new(org, dir);
            let hit = intersect(&r, &t0, f32::INFINITY).is_some()
                || intersect(&r, &t1, f32::INFINITY).is_some();
            assert!(hit, "ray through the shared edge at {s} leaked");
        }
    }
}
