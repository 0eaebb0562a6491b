//! The multi-frame queries: the closest hit in one frame with the frames whose closest hit
//! differs, and segment occlusion in every frame at once.
//!
//! Each query first asks the static world (one query, as in a static scene), then walks the top
//! BVH over the clusters' swept boxes once; a ray that meets none of them tests no cluster (the
//! walk ends at the root, or in the inner nodes). Inside a cluster only placements present in
//! the frames still undecided are tested, each first against its world box.

use glam::Affine3A;

use super::{Cluster, Mfvds, Placement, swept};
use crate::accel::triangle::RayPrep;
use crate::accel::wide_bvh::{self, BoxRay};
use crate::geometry::Ray;

/// What a hit lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// Static geometry: the index of the instance in the static [`crate::accel::Accel`].
    Static { instance: u32 },
    /// A dynamic instance: the caller's id and the [`Placement`] (`Mfvds::placements`) it was
    /// hit in, which names the bottom level and transform.
    Dynamic { id: u32, placement: u32 },
}

/// A hit in one frame: distance, the barycentrics of the triangle's second and third corner,
/// the triangle's index in its mesh, and what it lies on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MfHit {
    pub t: f32,
    pub b1: f32,
    pub b2: f32,
    pub prim: u32,
    pub surface: Surface,
}

impl MfHit {
    /// The same answer: the same triangle of the same static instance or of the same
    /// [`Placement`]. The same placement is the same bottom level at the same transform, so the
    /// same ray meets it at the same point (`t` and barycentrics bit for bit).
    pub fn same_answer(&self, other: &MfHit) -> bool {
        self.surface == other.surface && self.prim == other.prim
    }
}

/// The answer of [`Mfvds::intersect`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowHit {
    /// The closest hit in the query frame.
    pub hit: Option<MfHit>,
    /// Bit `f` is set when frame slot `f`'s closest hit differs from `hit`: see
    /// [`Mfvds::intersect`]. The query frame's bit is never set; bits past the window never are.
    pub changed: u64,
}

const NO_PLACEMENT: u32 = u32::MAX;

/// A query for at most this many of a cluster's frames looks their placements up rather than
/// walking the cluster's BVH.
const LOOKED_UP: u32 = 2;

/// A deforming object's swept cluster answers a query that asks for at least this many of its
/// frames; fewer (one frame's segment from its own camera) take each placement's tighter
/// bottom level.
const SWEPT_FROM: u32 = 4;

impl Mfvds {
    /// The closest hit along `ray` (before `ray.t_max`) in frame slot `frame`, and the frames
    /// whose closest hit differs from it.
    ///
    /// Frame `g`'s closest hit *differs* when it is not [`MfHit::same_answer`] as the query
    /// frame's: one frame hits and the other misses, or they hit different static triangles,
    /// different placements or different triangles. In practice this is one of:
    /// - a dynamic instance present in `g` lies in front of the query frame's hit (or in front
    ///   of nothing, for a miss);
    /// - the query frame's hit is on a dynamic instance that in `g` is absent, or placed
    ///   differently (moved, or deformed to another bottom level): the answer in `g` is
    ///   elsewhere, or the same object's triangle at a different point.
    ///
    /// A frame in which the same placement is hit again is unchanged, as is a frame whose only
    /// differences lie behind the hit. `frame` outside the window is answered for the static
    /// world alone.
    pub fn intersect(&self, ray: &Ray, frame: usize) -> WindowHit {
        let window = self.window_mask();
        let bit = if frame < self.window {
            1u64 << frame
        } else {
            0
        };
        let world = RayPrep::new(ray.origin, ray.dir);

        // Static world, then the dynamic instances of the query frame in front of it.
        let mut hit = self.static_world.intersect(ray).map(|h| MfHit {
            t: h.t,
            b1: h.b1,
            b2: h.b2,
            prim: h.prim,
            surface: Surface::Static {
                instance: h.instance,
            },
        });
        let mut t = hit.map_or(ray.t_max, |h| h.t);
        let mut reached = Reached::default();
        if bit != 0 {
            if let Some(d) = self.closest_dynamic(ray, &world, bit, &mut t, &mut reached) {
                hit = Some(d);
            }
        } else {
            reached.overflow = true;
        }

        // Frames that lack the hit placement differ; the others differ where something
        // dynamic lies in front of the hit (nothing static can: the static world is the same in
        // every frame and the query frame's hit is its closest).
        let (absent, skip) = match hit {
            Some(MfHit {
                surface: Surface::Dynamic { placement, .. },
                ..
            }) => (
                window & !self.placements[placement as usize].frames,
                placement,
            ),
            _ => (0, NO_PLACEMENT),
        };
        let todo = window & !absent & !bit;
        let blocked = if reached.overflow {
            self.blocked_frames(ray, &world, t, todo, skip)
        } else {
            // Only clusters the first walk reached can lie before the (shorter) final reach.
            let mut blocked = 0;
            for &c in &reached.clusters[..reached.len] {
                let c = &self.clusters[c as usize];
                if self.blocked_in_cluster(c, ray, &world, t, todo, skip, &mut blocked) {
                    break;
                }
            }
            blocked
        };
        WindowHit {
            hit,
            changed: absent | blocked,
        }
    }

    /// The frames of the window in which the segment from `ray.origin` to `ray.t_max` is
    /// blocked, by anything.
    pub fn occluded_mask(&self, ray: &Ray) -> u64 {
        if self.static_world.occluded(ray) {
            return self.window_mask();
        }
        self.dynamic_occluded_mask(ray)
    }

    /// Whether the segment is blocked in frame slot `frame` alone (a segment whose ends differ
    /// per frame, like one to a moving camera); clusters without the frame are skipped whole.
    /// Outside the window only the static world is asked.
    pub fn occluded_in(&self, ray: &Ray, frame: usize) -> bool {
        if self.static_world.occluded(ray) {
            return true;
        }
        frame < self.window && self.dynamic_occluded_mask_in(ray, 1 << frame) != 0
    }

    /// The frames in which the segment is blocked by dynamic geometry alone (for a caller that
    /// knows the static answer already).
    pub fn dynamic_occluded_mask(&self, ray: &Ray) -> u64 {
        self.dynamic_occluded_mask_in(ray, self.window_mask())
    }

    /// [`Mfvds::dynamic_occluded_mask`] asked only for the frames in `frames` (other bits come
    /// back clear); fewer frames can stop the traversal sooner.
    pub fn dynamic_occluded_mask_in(&self, ray: &Ray, frames: u64) -> u64 {
        let world = RayPrep::new(ray.origin, ray.dir);
        self.blocked_frames(
            ray,
            &world,
            ray.t_max,
            frames & self.window_mask(),
            NO_PLACEMENT,
        )
    }

    /// The clusters holding a frame of `frames` whose swept box `touches` accepts (a caller's
    /// hull around segments it will ask about), up to [`NEAR_CLUSTERS`]; `None` past that.
    pub fn clusters_near(
        &self,
        frames: u64,
        touches: impl Fn(&crate::geometry::Aabb) -> bool,
    ) -> Option<NearClusters> {
        let mut near = NearClusters {
            clusters: [0; NEAR_CLUSTERS],
            len: 0,
        };
        for (i, c) in self.clusters.iter().enumerate() {
            if c.frames & frames != 0 && touches(&c.bvh.bounds()) {
                if near.len == NEAR_CLUSTERS {
                    return None;
                }
                near.clusters[near.len] = i as u32;
                near.len += 1;
            }
        }
        Some(near)
    }

    /// Whether something dynamic blocks `ray` in frame slot `frame`, asking only the clusters
    /// of `near`: what [`Mfvds::dynamic_occluded_mask_in`] answers for that frame when `near`
    /// holds every cluster whose swept box the segment may touch. Each cluster's placement in
    /// the frame is looked up and its world box tested before the ray is taken into its object
    /// space (no walk of the top BVH).
    pub fn occluded_near(&self, near: &NearClusters, ray: &Ray, frame: usize) -> bool {
        if frame >= self.window {
            return false;
        }
        let inv = crate::accel::triangle::inv_dir_of(ray.dir);
        let org = glam::Vec3A::from(ray.origin);
        let mut prep: Option<ObjectRay> = None;
        near.clusters[..near.len].iter().any(|&c| {
            let Some(index) = self.clusters[c as usize].member(frame) else {
                return false;
            };
            let p = &self.placements[index as usize];
            if !enters_box(p, org, inv, ray.t_max) {
                return false;
            }
            let prep =
                prep.get_or_insert_with(|| ObjectRay::new(RayPrep::new(ray.origin, ray.dir)));
            p.blas.occluded(prep.of(p, ray), ray.t_max)
        })
    }

    /// The closest dynamic hit before `*t_max` among the placements in frame `bit`; shrinks
    /// `t_max` to it. Records in `reached` every cluster whose top-level leaf the walk entered.
    fn closest_dynamic(
        &self,
        ray: &Ray,
        world: &RayPrep,
        bit: u64,
        t_max: &mut f32,
        reached: &mut Reached,
    ) -> Option<MfHit> {
        let mut best = None;
        wide_bvh::traverse(
            &self.top,
            &BoxRay::new(world.org, world.inv_dir),
            t_max,
            |first, count, t_max| {
                for k in first..first + count {
                    let index = self.top_order[k as usize];
                    reached.push(index);
                    let c = &self.clusters[index as usize];
                    // One object's cluster holds at most one placement per frame.
                    let Some(index) = c.member(bit.trailing_zeros() as usize) else {
                        continue;
                    };
                    let p = &self.placements[index as usize];
                    if !enters(p, world, *t_max) {
                        continue;
                    }
                    let mut prep = ObjectRay::new(*world);
                    if let Some((h, prim)) = p.blas.intersect(prep.of(p, ray), t_max) {
                        best = Some(MfHit {
                            t: h.t,
                            b1: h.b1,
                            b2: h.b2,
                            prim,
                            surface: Surface::Dynamic {
                                id: p.id,
                                placement: index,
                            },
                        });
                    }
                }
                false
            },
        );
        best
    }

    /// The frames of `todo` in which a dynamic placement other than `skip` is hit before
    /// `t_max`. A placement is tested only while one of its frames is undecided, and the walk
    /// stops once every frame of `todo` is blocked.
    fn blocked_frames(&self, ray: &Ray, world: &RayPrep, t_max: f32, todo: u64, skip: u32) -> u64 {
        if todo == 0 {
            return 0;
        }
        let mut blocked = 0u64;
        let mut t = t_max;
        wide_bvh::traverse(
            &self.top,
            &BoxRay::new(world.org, world.inv_dir),
            &mut t,
            |first, count, t_max| {
                (first..first + count).any(|k| {
                    let c = &self.clusters[self.top_order[k as usize] as usize];
                    self.blocked_in_cluster(c, ray, world, *t_max, todo, skip, &mut blocked)
                })
            },
        );
        blocked
    }

    /// Adds to `blocked` the frames of `todo` in which a placement of `c` other than `skip` is
    /// hit before `t_max`; true once every frame of `todo` is blocked.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn blocked_in_cluster(
        &self,
        c: &Cluster,
        ray: &Ray,
        world: &RayPrep,
        t_max: f32,
        todo: u64,
        skip: u32,
        blocked: &mut u64,
    ) -> bool {
        let open = c.frames & todo & !*blocked;
        if open == 0 {
            return *blocked == todo;
        }
        let mut prep = ObjectRay::new(*world);
        if let (Some(swept), true) = (&c.swept, open.count_ones() >= SWEPT_FROM) {
            // One transform for all of them: the first placement's object-space ray is theirs.
            let query = swept::SweptQuery {
                prep: prep.of(&self.placements[c.first as usize], ray),
                t_max,
                todo,
                skip: skip.wrapping_sub(c.first),
            };
            let enters = |p: u32| enters(&self.placements[(c.first + p) as usize], world, t_max);
            return swept.blocked(query, enters, blocked);
        }
        // Each placement whose frames are still open, tested once: its frames are then
        // decided (blocked, or clear of it).
        let mut test = |index: u32, blocked: &mut u64| {
            let p = &self.placements[index as usize];
            let open = p.frames & todo & !*blocked;
            if open == 0 || index == skip || !enters(p, world, t_max) {
                return false;
            }
            if p.blas.occluded(prep.of(p, ray), t_max) {
                *blocked |= open;
            }
            *blocked == todo
        };
        if open.count_ones() <= LOOKED_UP {
            // A frame or two: their placements looked up.
            let mut left = open;
            while left != 0 {
                let f = left.trailing_zeros() as usize;
                left &= left - 1;
                if let Some(index) = c.member(f) {
                    if test(index, blocked) {
                        return true;
                    }
                }
            }
            return *blocked == todo;
        }
        let mut t = t_max;
        wide_bvh::traverse(
            &c.bvh,
            &BoxRay::new(world.org, world.inv_dir),
            &mut t,
            |first, count, _| {
                (first..first + count).any(|j| test(c.first + c.order[j as usize], blocked))
            },
        );
        *blocked == todo
    }
}

/// The clusters whose top-level leaves one walk entered, so that a second question about the
/// same ray with a shorter reach visits them without walking the top BVH again (a ray that
/// enters no swept box walks it once). Past `REACHED` clusters the second question walks again.
struct Reached {
    clusters: [u32; REACHED],
    len: usize,
    overflow: bool,
}

const REACHED: usize = 48;

impl Default for Reached {
    fn default() -> Self {
        Self {
            clusters: [0; REACHED],
            len: 0,
            overflow: false,
        }
    }
}

impl Reached {
    #[inline]
    fn push(&mut self, cluster: u32) {
        if self.len < REACHED {
            self.clusters[self.len] = cluster;
            self.len += 1;
        } else {
            self.overflow = true;
        }
    }
}

/// At most this many clusters in a [`NearClusters`].
pub const NEAR_CLUSTERS: usize = 8;

/// The few clusters a caller's segments may reach ([`Mfvds::clusters_near`]).
#[derive(Clone, Copy, Debug)]
pub struct NearClusters {
    clusters: [u32; NEAR_CLUSTERS],
    len: usize,
}

impl NearClusters {
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Whether the ray enters `p`'s world box before `t_max`: a leaf of a cluster's BVH holds up
/// to eight placements, and this test is cheaper than the object-space ray it spares.
#[inline]
fn enters(p: &Placement, world: &RayPrep, t_max: f32) -> bool {
    enters_box(p, world.org, world.inv_dir, t_max)
}

/// [`enters`] from the ray's origin and reciprocal direction (as [`RayPrep`] computes them).
#[inline]
fn enters_box(p: &Placement, org: glam::Vec3A, inv_dir: glam::Vec3A, t_max: f32) -> bool {
    let t0 = (p.bounds.min - org) * inv_dir;
    let t1 = (p.bounds.max - org) * inv_dir;
    let near = t0.min(t1).max_element().max(0.0);
    // Widened as the BVH's own box test is, so it never culls what that test would keep.
    let far = t0.max(t1).min_element() * 1.000_000_4;
    near <= far && near < t_max
}

/// The ray in a placement's object space, computed as [`crate::accel::Accel`] computes it (an
/// identity placement reuses the world ray), so hits agree with a per-frame `Accel` bit for bit;
/// kept while the next placement has the same transform.
struct ObjectRay {
    world: RayPrep,
    transform: u32,
    prep: RayPrep,
}

impl ObjectRay {
    fn new(world: RayPrep) -> Self {
        Self {
            world,
            transform: u32::MAX,
            prep: world,
        }
    }

    #[inline]
    fn of(&mut self, p: &Placement, ray: &Ray) -> &RayPrep {
        if p.transform != self.transform {
            self.transform = p.transform;
            let m = p.object_from_world;
            self.prep = if m == Affine3A::IDENTITY {
                self.world
            } else if m.matrix3 == glam::Mat3A::IDENTITY {
                // A translation leaves the direction, so everything derived from it, as it is
                // (what `RayPrep::new` would compute from the same direction, bit for bit).
                self.world.with_origin(m.transform_point3(ray.origin))
            } else {
                RayPrep::new(m.transform_point3(ray.origin), m.transform_vector3(ray.dir))
            };
        }
        &self.prep
    }
}
