//! The bottom level: an 8-wide BVH over one mesh's triangles in object space, whose leaves hold
//! packets of four triangles tested at once. Queries run the AVX2 box test where the CPU has it
//! ([`super::avx2`]), the portable one elsewhere; both answer the same.

use glam::Vec3;

use super::avx2::Avx2;
use super::bvh::Bvh;
use super::fan::{Fan, Touched};
use super::triangle::{RayPrep, TriHit};
use super::triangle_packet::{PacketRay, Triangle4, intersect4, occluded4};
use super::wide_bvh::{BoxRay, ChildTest, Lanes, WideBvh, traverse_prefetching};
use crate::geometry::Aabb;

/// One mesh's triangles in packets, in the BVH's leaf order so a leaf's packets are contiguous.
#[derive(Debug, Default)]
pub struct Blas {
    bvh: WideBvh,
    packets: Vec<Triangle4>,
    /// Per packet lane: the mesh's triangle index.
    prims: Vec<[u32; 4]>,
    triangles: usize,
}

impl Blas {
    /// Builds over `triangles` indexing `points`. Triangles that reference missing points are
    /// left out (the scene validator rejects those before they get here).
    pub fn build(points: &[[f32; 3]], triangles: &[[u32; 3]]) -> Self {
        let corner = |i: u32| points.get(i as usize).map(|&p| Vec3::from(p));
        let corners: Vec<Option<[Vec3; 3]>> = triangles
            .iter()
            .map(|t| Some([corner(t[0])?, corner(t[1])?, corner(t[2])?]))
            .collect();
        let bounds: Vec<Aabb> = corners
            .iter()
            .map(|c| c.map_or(Aabb::EMPTY, Aabb::from_points))
            .collect();
        let binary = Bvh::build_grouped(&bounds, 4);
        let mut packets = Vec::with_capacity(binary.indices.len() / 3 + 1);
        let mut prims = Vec::with_capacity(packets.capacity());
        let bvh = WideBvh::from_binary(&binary, |first, count| {
            let start = packets.len() as u32;
            let leaf = &binary.indices[first as usize..(first + count) as usize];
            for chunk in leaf.chunks(4) {
                let tris: Vec<[Vec3; 3]> = chunk
                    .iter()
                    .map(|&i| corners[i as usize].unwrap_or([Vec3::ZERO; 3]))
                    .collect();
                packets.push(Triangle4::new(&tris));
                prims.push([0, 1, 2, 3].map(|l| chunk[l.min(chunk.len() - 1)]));
            }
            (start, packets.len() as u32 - start)
        });
        Self {
            bvh,
            packets,
            prims,
            triangles: bounds.iter().filter(|b| !b.is_empty()).count(),
        }
    }

    pub fn bounds(&self) -> Aabb {
        self.bvh.bounds()
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles
    }

    /// The triangles held, by the mesh's triangle index (`None` where the mesh's triangle was
    /// left out), as their packets hold them: the same corners the queries test.
    pub fn triangles_by_index(&self) -> Vec<Option<[Vec3; 3]>> {
        let n = self
            .prims
            .iter()
            .flatten()
            .max()
            .map_or(0, |&m| m as usize + 1);
        let mut out = vec![None; n];
        for (packet, prims) in self.packets.iter().zip(&self.prims) {
            for (lane, &prim) in prims.iter().enumerate() {
                // A short leaf's padding lanes repeat its last triangle.
                out[prim as usize].get_or_insert_with(|| packet.lane(lane));
            }
        }
        out
    }

    /// Asks for the cache lines of packets `first..first + count`.
    #[inline(always)]
    fn prefetch(&self, first: u32, count: u32) {
        for p in &self.packets[first as usize..(first + count) as usize] {
            p.prefetch();
        }
    }

    /// Closest hit before `t_max`: the hit and the mesh's triangle index.
    #[inline]
    pub fn intersect(&self, prep: &RayPrep, t_max: &mut f32) -> Option<(TriHit, u32)> {
        match Avx2::detect() {
            Some(avx2) => avx2.run(|| self.intersect_with(avx2, prep, t_max)),
            None => self.intersect_with(Lanes, prep, t_max),
        }
    }

    /// True when anything is hit before `t_max`; stops at the first hit found.
    #[inline]
    pub fn occluded(&self, prep: &RayPrep, t_max: f32) -> bool {
        match Avx2::detect() {
            Some(avx2) => avx2.run(|| self.occluded_with(avx2, prep, t_max)),
            None => self.occluded_with(Lanes, prep, t_max),
        }
    }

    /// True when no triangle may touch any segment of `fan` (object space); `false` where one
    /// may (the segments then need their own tests). See [`super::fan`].
    pub fn fan_clear(&self, fan: &Fan) -> bool {
        self.bvh.visit(
            |b| fan.touches_box(b),
            |planes| fan.touches_boxes(planes),
            |first, count| {
                self.packets[first as usize..(first + count) as usize]
                    .iter()
                    .any(|p| (0..4).any(|lane| fan.touches_triangle(&p.lane(lane))))
            },
        )
    }

    /// Adds to `touched` every packet of triangles that may touch a segment of `fan` (object
    /// space), as `instance`'s; false where they do not all fit (see [`Touched`]).
    pub fn fan_touched(&self, fan: &Fan, instance: u32, touched: &mut Touched) -> bool {
        self.bvh.visit(
            |b| fan.touches_box(b),
            |planes| fan.touches_boxes(planes),
            |first, count| {
                (first..first + count).any(|k| {
                    let p = &self.packets[k as usize];
                    (0..4).any(|lane| fan.touches_triangle(&p.lane(lane)))
                        && !touched.push(instance, k)
                })
            },
        )
    }

    /// True when packet `k` holds a triangle before `t_max` along `prep`: the test
    /// [`Self::occluded`] makes of it in a leaf.
    pub fn packet_occludes(&self, prep: &RayPrep, k: u32, t_max: f32) -> bool {
        occluded4(&PacketRay::new(prep), &self.packets[k as usize], t_max)
    }

    /// [`Self::intersect`] with the box test `test`.
    #[inline(always)]
    pub(super) fn intersect_with(
        &self,
        test: impl ChildTest,
        prep: &RayPrep,
        t_max: &mut f32,
    ) -> Option<(TriHit, u32)> {
        let ray = BoxRay::new(prep.org, prep.inv_dir);
        let packet_ray = PacketRay::new(prep);
        let mut best = None;
        let prefetch = |first, count| self.prefetch(first, count);
        traverse_prefetching(
            &self.bvh,
            &ray,
            test,
            t_max,
            prefetch,
            |first, count, t_max| {
                for k in first as usize..(first + count) as usize {
                    if let Some((lane, h)) = intersect4(&packet_ray, &self.packets[k], *t_max) {
                        *t_max = h.t;
                        best = Some((h, self.prims[k][lane]));
                    }
                }
                false
            },
        );
        best
    }

    /// [`Self::occluded`] with the box test `test`.
    #[inline(always)]
    pub(super) fn occluded_with(&self, test: impl ChildTest, prep: &RayPrep, t_max: f32) -> bool {
        let ray = BoxRay::new(prep.org, prep.inv_dir);
        let packet_ray = PacketRay::new(prep);
        let mut t = t_max;
        let mut hit = false;
        let prefetch = |first, count| self.prefetch(first, count);
        traverse_prefetching(
            &self.bvh,
            &ray,
            test,
            &mut t,
            prefetch,
            |first, count, t_max| {
                hit = self.packets[first as usize..(first + count) as usize]
                    .iter()
                    .any(|p| occluded4(&packet_ray, p, *t_max));
                hit
            },
        );
        hit
    }
}
