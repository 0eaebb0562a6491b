//! A deforming object's placements in one cluster, tested together: one BVH over its triangles'
//! boxes swept over the placements, each leaf's triangle held at every placement in packets of
//! four placements (`Triangle4` lanes are placements here, not triangles).
//!
//! A deforming mesh is a bottom level per frame under one transform, so a segment asked about
//! many frames was tested against every frame's bottom level in turn, one traversal each. Here
//! one traversal visits the triangles whose swept box the segment enters, and each test answers
//! four frames (the deforming blob's pass at ±15: 6 % faster; `bench/README.md`). Every lane is the watertight test of that triangle at that placement, bit for
//! bit what the placement's own bottom level answers, and a swept box holds each placement's
//! box of the triangle, so the frames found blocked are the same.

use glam::Vec3;

use super::Placement;
use crate::accel::avx2::Avx2;
use crate::accel::bvh::Bvh;
use crate::accel::triangle::RayPrep;
use crate::accel::triangle_packet::{PacketRay, Triangle4, hit_lanes4};
use crate::accel::wide_bvh::{BoxRay, ChildTest, Lanes, WideBvh, traverse_prefetching};
use crate::geometry::Aabb;

/// Placements tested together in one packet.
const LANES: usize = 4;

/// The placement of a lane past the cluster's last.
const NO_LANE: u32 = u32::MAX;

/// The most triangle-placements one cluster holds this way (about 40 MB of corners, what
/// its placements' own bottom levels hold in packets already): a larger deforming mesh keeps
/// its per-placement tests.
const MAX_TRIANGLE_PLACEMENTS: usize = 1 << 20;

/// Where the swept boxes, summed over the triangles, exceed this many times the mean
/// placement's boxes, the triangles move too far within the cluster for one sweep to pay.
const MAX_SWEEP_GROWTH: f32 = 4.0;

/// A multi-frame occlusion query of a swept cluster: the ray in the placements' object space,
/// its reach, the frames asked about and the placement (cluster-relative) left out.
#[derive(Clone, Copy)]
pub(super) struct SweptQuery<'r> {
    pub prep: &'r RayPrep,
    pub t_max: f32,
    pub todo: u64,
    pub skip: u32,
}

/// The triangles of a cluster's placements, swept.
#[derive(Debug)]
pub(super) struct SweptMesh {
    bvh: WideBvh,
    /// Per leaf triangle (in leaf order), `groups` packets: placements `4g .. 4g + 4`.
    packets: Vec<Triangle4>,
    groups: usize,
    /// Per group, per lane: the placement (cluster-relative) and its frames (none for lanes
    /// past the last placement).
    lanes: Vec<[(u32, u64); LANES]>,
}

impl SweptMesh {
    /// The sweep of `placements` (one cluster's, in order), where it applies: at least two
    /// placements, one transform (the object-space ray is the same for all), the same
    /// triangles in every bottom level, within the size and growth limits.
    pub(super) fn build(placements: &[Placement]) -> Option<Self> {
        let first = placements.first()?;
        if placements.len() < 2
            || placements.iter().any(|p| p.transform != first.transform)
            || first.blas.triangle_count() * placements.len() > MAX_TRIANGLE_PLACEMENTS
        {
            return None;
        }
        let meshes: Vec<Vec<Option<[Vec3; 3]>>> = placements
            .iter()
            .map(|p| p.blas.triangles_by_index())
            .collect();
        let n = meshes[0].len();
        let same_triangles = meshes.iter().all(|m| {
            m.len() == n
                && m.iter()
                    .zip(&meshes[0])
                    .all(|(a, b)| a.is_some() == b.is_some())
        });
        if !same_triangles || n * placements.len() > MAX_TRIANGLE_PLACEMENTS {
            return None;
        }
        let swept: Vec<Aabb> = (0..n)
            .map(|t| {
                meshes.iter().fold(Aabb::EMPTY, |b, m| {
                    m[t].map_or(b, |c| b.union(Aabb::from_points(c)))
                })
            })
            .collect();
        let swept_area: f32 = swept
            .iter()
            .filter(|b| !b.is_empty())
            .map(|b| b.half_area())
            .sum();
        let placed_area: f32 = meshes
            .iter()
            .flatten()
            .flatten()
            .map(|&c| Aabb::from_points(c).half_area())
            .sum::<f32>()
            / placements.len() as f32;
        if !(swept_area <= MAX_SWEEP_GROWTH * placed_area) {
            return None;
        }
        let groups = placements.len().div_ceil(LANES);
        let lanes = (0..groups)
            .map(|g| {
                [0, 1, 2, 3].map(|l| {
                    let i = g * LANES + l;
                    placements
                        .get(i)
                        .map_or((NO_LANE, 0), |p| (i as u32, p.frames))
                })
            })
            .collect();
        let binary = Bvh::build(&swept);
        let mut packets = Vec::new();
        let bvh = WideBvh::from_binary(&binary, |start, count| {
            let slot = (packets.len() / groups) as u32;
            for &t in &binary.indices[start as usize..(start + count) as usize] {
                for g in 0..groups {
                    let lanes = (meshes.len() - g * LANES).min(LANES);
                    let at: [[Vec3; 3]; LANES] = std::array::from_fn(|l| {
                        meshes[g * LANES + l.min(lanes - 1)][t as usize].unwrap_or([Vec3::ZERO; 3])
                    });
                    packets.push(Triangle4::new(&at[..lanes]));
                }
            }
            (slot, count)
        });
        Some(Self {
            bvh,
            packets,
            groups,
            lanes,
        })
    }

    /// The negative control of the tests: each group's lanes answer for the next lane's
    /// frames, as a sweep that lost track of which placement a lane holds would.
    #[cfg(test)]
    pub(super) fn misattribute_lanes(&mut self) {
        for lanes in &mut self.lanes {
            let frames = lanes.map(|(_, f)| f);
            for (l, lane) in lanes.iter_mut().enumerate() {
                lane.1 = frames[(l + 1) % LANES];
            }
        }
    }

    /// Adds to `blocked` the frames of `todo` in which a placement other than `skip`
    /// (cluster-relative) is hit before `t_max` by the ray `prep` (in the placements' object
    /// space); true once every frame of `todo` is blocked.
    ///
    /// `enters(p)` says whether the ray enters placement `p`'s world box before `t_max`: a
    /// placement it does not enter is not tested, as the per-placement query skips it (so the
    /// answers agree even where a hit grazes the edge of that box).
    pub(super) fn blocked(
        &self,
        query: SweptQuery,
        enters: impl Fn(u32) -> bool,
        blocked: &mut u64,
    ) -> bool {
        match Avx2::detect() {
            Some(avx2) => avx2.run(|| self.blocked_with(avx2, query, enters, blocked)),
            None => self.blocked_with(Lanes, query, enters, blocked),
        }
    }

    /// Per group, the lanes still worth testing: of the lanes in `entered`, a placement other
    /// than `skip` with a frame of `todo` not yet blocked. False when nothing is left.
    fn open_lanes(&self, q: &SweptQuery, entered: &[u8], blocked: u64, open: &mut [u8]) -> bool {
        let mut any = false;
        for ((o, lanes), &e) in open.iter_mut().zip(&self.lanes).zip(entered) {
            *o = e & lanes.iter().enumerate().fold(0u8, |m, (l, &(p, frames))| {
                m | u8::from(p != q.skip && frames & q.todo & !blocked != 0) << l
            });
            any |= *o != 0;
        }
        any
    }

    #[inline(always)]
    fn blocked_with(
        &self,
        test: impl ChildTest,
        q: SweptQuery,
        enters: impl Fn(u32) -> bool,
        blocked: &mut u64,
    ) -> bool {
        // A cluster holds at most a window's 64 placements: 16 groups.
        const GROUPS: usize = 64usize.div_ceil(LANES);
        let todo = q.todo;
        let mut entered = [0u8; GROUPS];
        for (e, lanes) in entered.iter_mut().zip(&self.lanes) {
            *e = lanes.iter().enumerate().fold(0u8, |m, (l, &(p, frames))| {
                m | u8::from(p != NO_LANE && frames & todo != 0 && enters(p)) << l
            });
        }
        let entered = &entered[..self.groups];
        let mut open = [0u8; GROUPS];
        let open = &mut open[..self.groups];
        if !self.open_lanes(&q, entered, *blocked, open) {
            return *blocked == todo;
        }
        let ray = BoxRay::new(q.prep.org, q.prep.inv_dir);
        let packet_ray = PacketRay::new(q.prep);
        let mut t = q.t_max;
        let groups = self.groups;
        traverse_prefetching(
            &self.bvh,
            &ray,
            test,
            &mut t,
            |first, count| {
                let at = first as usize * groups;
                for p in &self.packets[at..at + count as usize * groups] {
                    p.prefetch();
                }
            },
            |first, count, t_max| {
                for slot in first as usize..(first + count) as usize {
                    for g in 0..groups {
                        if open[g] == 0 {
                            continue;
                        }
                        let hit = hit_lanes4(&packet_ray, &self.packets[slot * groups + g], *t_max)
                            & u32::from(open[g]);
                        if hit == 0 {
                            continue;
                        }
                        for l in 0..LANES {
                            if hit >> l & 1 == 1 {
                                *blocked |= self.lanes[g][l].1 & todo;
                            }
                        }
                        if !self.open_lanes(&q, entered, *blocked, open) {
                            return true;
                        }
                    }
                }
                false
            },
        );
        *blocked == todo
    }
}
