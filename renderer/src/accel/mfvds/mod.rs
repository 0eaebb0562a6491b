//! Multi-frame visibility (MFVDS): one ray query answers for every frame of a window.
//!
//! Havran, Damez, Myszkowski, Seidel, "An Efficient Spatio-Temporal Architecture for Animation
//! Rendering" (EGSR 2003, `shared/seed/`): static objects live in one global structure; dynamic
//! objects are instantiated for every frame, clustered in space, and each cluster gets its own
//! structure inserted into a global one. A query returns the hit for one frame and marks the
//! frames for which that answer does not hold. A ray that meets no cluster costs what it costs in
//! the static scene.
//!
//! Here the static world is the [`Accel`] the caller already built once per shot; the dynamic part
//! is built per window from the instances of each frame slot ([`DynamicInstance`]: the caller's
//! id, a bottom level, its placement at the frame's time). [`Mfvds::build`] (see [`build`])
//! 1. merges the frames in which an id has the same bottom level and transform into one
//!    [`Placement`] with a frame bitmask: an object whose only animation is its visibility, or
//!    that holds still for a while, is stored and tested once for all those frames;
//! 2. clusters each id's placements into runs of consecutive frames whose union box stays
//!    compact ([`BuildOptions::max_growth`]), one BVH over each cluster's placements, and
//!    where the cluster is a deforming mesh's (one transform, the same triangles, a bottom
//!    level per frame) also one BVH over its triangles swept across its placements, whose
//!    packet tests answer four placements at once (`swept`, for queries over many frames);
//! 3. builds the top BVH over the clusters' swept boxes (8-wide, as the static world's top level).
//!
//! A query for one or two frames looks each cluster's placement in those frames up (one
//! object's cluster holds at most one per frame) rather than walking the cluster's BVH.
//!
//! BVHs rather than the paper's kd-trees: the renderer's BVH is what the static world already
//! uses, its boxes bound moving instances without splitting them (a kd-tree over instances
//! references a straddling instance from every cell it overlaps), and it rebuilds per window in
//! milliseconds (`bench/README.md`, "mfvds").
//!
//! Queries (see [`query`]): [`Mfvds::intersect`] (the closest hit in one frame, plus the frames
//! whose closest hit differs), [`Mfvds::occluded_mask`] and [`Mfvds::dynamic_occluded_mask`]
//! (the frames in which a segment is blocked), [`Mfvds::occluded_in`] (one frame, for segments
//! whose ends move per frame). Which instances exist in a frame:
//! [`Mfvds::frame_instances`], [`Mfvds::frames_of`], [`Mfvds::placement_in`].
//!
//! Each frame's instances are taken at the frame's time (closed shutter); motion blur is the
//! caller's business.
//!
//! ```
//! use std::sync::Arc;
//! use glam::{Affine3A, Vec3};
//! use renderer::accel::mfvds::{DynamicInstance, Mfvds, Surface};
//! use renderer::accel::{Accel, Blas, Instance, Motion};
//! use renderer::geometry::Ray;
//!
//! let quad = |h: f32| {
//!     let p = [[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]];
//!     Arc::new(Blas::build(&p, &[[0, 1, 2], [0, 2, 3]]))
//! };
//! // The static world, built once per shot: a wall at z = -5.
//! let wall = Instance {
//!     blas: 0,
//!     motion: Motion::new(vec![0.0], vec![Affine3A::from_translation(-5.0 * Vec3::Z)]),
//! };
//! let static_world = Arc::new(Accel::build(vec![quad(50.0)], vec![wall]));
//! // A card (caller's id 7) sliding along x over four frame slots.
//! let card = quad(0.5);
//! let frames: Vec<Vec<DynamicInstance>> = (0..4)
//!     .map(|f| {
//!         vec![DynamicInstance {
//!             id: 7,
//!             blas: card.clone(),
//!             world_from_object: Affine3A::from_translation(Vec3::X * (f as f32 - 2.0)),
//!         }]
//!     })
//!     .collect();
//! let mf = Mfvds::build(static_world, &frames).unwrap();
//! let ray = Ray::new(Vec3::new(0.1, 0.0, 5.0), -Vec3::Z, f32::INFINITY, 0.0);
//! // Frame 0 sees the wall; in frame 2 the card is in front of it.
//! let answer = mf.intersect(&ray, 0);
//! assert_eq!(answer.hit.unwrap().surface, Surface::Static { instance: 0 });
//! assert_eq!(answer.changed, 1 << 2);
//! // A segment to a point in front of the wall is blocked in frame 2 only.
//! let segment = Ray::new(ray.origin, ray.dir, 9.0, 0.0);
//! assert_eq!(mf.occluded_mask(&segment), 1 << 2);
//! ```

pub mod build;
pub mod query;
mod swept;
pub mod synthetic;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use glam::Affine3A;

use super::blas::Blas;
use super::tlas::Accel;
use super::wide_bvh::WideBvh;
use crate::geometry::Aabb;

pub use build::BuildOptions;
pub use query::{MfHit, Surface, WindowHit};

/// The most frames a window holds: one bit per frame in a `u64`.
pub const MAX_WINDOW: usize = 64;

/// One dynamic object in one frame slot, as the caller hands it in.
#[derive(Clone, Debug)]
pub struct DynamicInstance {
    /// The caller's id, returned in hits ([`Surface::Dynamic`]); unique within a frame slot. The
    /// same object keeps its id across frames: that is how a hit on it in two frames is known to
    /// be on the same object.
    pub id: u32,
    /// The object's triangles in object space: shared across frames for rigid motion, one per
    /// frame for a deforming mesh.
    pub blas: Arc<Blas>,
    /// Where the object is at the frame's time.
    pub world_from_object: Affine3A,
}

/// One dynamic instance placed identically (same bottom level, same transform) in the frames of
/// `frames`.
#[derive(Clone, Debug)]
pub struct Placement {
    pub id: u32,
    /// Bit `f` is set when frame slot `f` holds this placement.
    pub frames: u64,
    pub blas: Arc<Blas>,
    pub world_from_object: Affine3A,
    /// Computed as `Motion` computes it, so object-space rays (and so hits) are bit for bit those
    /// of an [`Accel`] over the same instance.
    pub(super) object_from_world: Affine3A,
    /// The world box.
    pub(super) bounds: Aabb,
    /// Placements with equal transforms share this number, so a query computes the object-space
    /// ray once for all of them (a deforming mesh: one transform, a bottom level per frame).
    pub(super) transform: u32,
}

impl Placement {
    pub fn object_from_world(&self) -> Affine3A {
        self.object_from_world
    }

    pub fn bounds(&self) -> Aabb {
        self.bounds
    }
}

/// Placements of one id in a run of frames, with a BVH over them.
#[derive(Debug)]
struct Cluster {
    /// The cluster's placements are `placements[first..first + count]`; the BVH's leaf items
    /// index `order`, whose entries are relative to `first`.
    first: u32,
    /// Union of the placements' frames: a query for one frame skips clusters without it.
    frames: u64,
    /// Over the placements' boxes, 8-wide.
    bvh: WideBvh,
    /// The BVH's leaf order: leaf item `k` is placement `first + order[k]`.
    order: Vec<u32>,
    /// Per frame slot: the placement (relative to `first`) that holds the frame, or
    /// [`NO_MEMBER`]. A cluster is one object's, so each frame has at most one; a query for a
    /// frame or two looks its placements up instead of walking the cluster's BVH (whose boxes,
    /// for an object deforming in place, all overlap).
    by_frame: [u8; MAX_WINDOW],
    /// A deforming object's placements swept into one structure, where that applies (the
    /// occlusion queries then test them together).
    swept: Option<swept::SweptMesh>,
}

/// [`Cluster::by_frame`] of a frame the cluster does not hold.
const NO_MEMBER: u8 = u8::MAX;

impl Cluster {
    /// The placement (index into [`Mfvds::placements`]) holding frame slot `f`, if any.
    #[inline]
    fn member(&self, f: usize) -> Option<u32> {
        let m = self.by_frame[f];
        (m != NO_MEMBER).then(|| self.first + u32::from(m))
    }
}

/// The multi-frame visibility structure of one window of frame slots.
#[derive(Debug)]
pub struct Mfvds {
    static_world: Arc<Accel>,
    window: usize,
    /// Grouped by cluster.
    placements: Vec<Placement>,
    clusters: Vec<Cluster>,
    /// Over the clusters' swept boxes: the binary SAH tree collapsed to eight children a node,
    /// tested at once in SIMD lanes, as the static world's top level is.
    top: WideBvh,
    /// The top tree's leaf order: leaf item `k` is cluster `top_order[k]`.
    top_order: Vec<u32>,
    /// Per frame slot: (id, placement index), sorted by id.
    per_frame: Vec<Vec<(u32, u32)>>,
}

/// Why a window cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MfvdsError {
    #[error(
        "a multi-frame window holds 1 to {MAX_WINDOW} frame slots; {found} were given (split the range into windows)"
    )]
    WindowSize { found: usize },

    #[error(
        "frame slot {frame}: dynamic instance id {id} appears twice (ids must be unique within a frame)"
    )]
    DuplicateId { frame: usize, id: u32 },

    #[error(
        "frame slot {frame}: dynamic instance id {id} has a transform that is not finite and invertible"
    )]
    BadTransform { frame: usize, id: u32 },
}

impl Mfvds {
    /// How many frame slots the window holds (W).
    pub fn window(&self) -> usize {
        self.window
    }

    /// The bitmask of every frame slot of the window.
    pub fn window_mask(&self) -> u64 {
        window_mask(self.window)
    }

    pub fn static_world(&self) -> &Arc<Accel> {
        &self.static_world
    }

    /// Every placement; a hit's [`Surface::Dynamic::placement`] indexes this.
    pub fn placements(&self) -> &[Placement] {
        &self.placements
    }

    /// How many clusters the build made (for statistics and tests).
    pub fn cluster_count(&self) -> usize {
        self.clusters.len()
    }

    /// How many clusters test their placements swept together (deforming objects).
    pub fn swept_cluster_count(&self) -> usize {
        self.clusters.iter().filter(|c| c.swept.is_some()).count()
    }

    /// Each cluster's swept box (the union of its placements' boxes) and frames: a ray that
    /// enters none of these boxes pays only the static query and the top BVH's root test.
    pub fn cluster_bounds(&self) -> impl Iterator<Item = (Aabb, u64)> + '_ {
        self.clusters.iter().map(|c| (c.bvh.bounds(), c.frames))
    }

    /// The ids of the dynamic instances in frame slot `frame`, ascending (empty outside the
    /// window).
    pub fn frame_instances(&self, frame: usize) -> impl Iterator<Item = u32> + '_ {
        self.per_frame
            .get(frame)
            .into_iter()
            .flat_map(|v| v.iter().map(|&(id, _)| id))
    }

    /// Where instance `id` is in frame slot `frame`, if it exists there.
    pub fn placement_in(&self, id: u32, frame: usize) -> Option<&Placement> {
        let slot = self.per_frame.get(frame)?;
        let i = slot.binary_search_by_key(&id, |&(i, _)| i).ok()?;
        Some(&self.placements[slot[i].1 as usize])
    }

    /// The frame slots in which instance `id` exists.
    pub fn frames_of(&self, id: u32) -> u64 {
        (0..self.window)
            .filter(|&f| self.placement_in(id, f).is_some())
            .fold(0, |m, f| m | 1 << f)
    }

    /// True when instance `id` exists in every frame slot with one placement: for this window it
    /// behaves like static geometry (a hit on it holds in every frame).
    pub fn is_unchanging(&self, id: u32) -> bool {
        self.placement_in(id, 0)
            .is_some_and(|p| p.frames == self.window_mask())
    }
}

/// The bitmask of frame slots `0..window`.
pub fn window_mask(window: usize) -> u64 {
    if window >= 64 {
        u64::MAX
    } else {
        (1u64 << window) - 1
    }
}
