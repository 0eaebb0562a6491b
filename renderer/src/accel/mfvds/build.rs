//! Building a window: validate the frame slots, merge identical placements across frames,
//! cluster each object's placements into compact runs of frames, and build the two BVH levels.

use std::collections::HashMap;
use std::sync::Arc;

use glam::Affine3A;
use rayon::prelude::*;

use super::swept::SweptMesh;
use super::{Cluster, DynamicInstance, MAX_WINDOW, Mfvds, MfvdsError, NO_MEMBER, Placement};
use crate::accel::tlas::Accel;
use crate::accel::wide_bvh::WideBvh;
use crate::geometry::Aabb;

/// How the dynamic instances are clustered.
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    /// An object's placements in consecutive frames share a cluster while the surface area of
    /// the cluster's union box stays within this factor of its largest member's. 0 puts every
    /// placement in its own cluster (one flat BVH over all placements); infinity gives one
    /// cluster per object. Default 2: a cluster spans the frames in which the object moves by
    /// about its own size, so a ray that enters the swept box but none of the members wastes at
    /// most about one box's worth of traversal (measured in `bench/README.md`, "mfvds").
    pub max_growth: f32,
    /// Test a deforming object's placements in a cluster together, through one structure over
    /// its triangles swept across them (`swept`); off, each placement's own bottom level is
    /// traversed in turn (the same answers: the tests compare the two).
    pub sweep_deforming: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            max_growth: 2.0,
            sweep_deforming: true,
        }
    }
}

impl Mfvds {
    /// Builds the window over `static_world` (built once per shot, shared) and `frames[f]`, the
    /// dynamic instances of frame slot `f`, with the default [`BuildOptions`].
    pub fn build(
        static_world: Arc<Accel>,
        frames: &[Vec<DynamicInstance>],
    ) -> Result<Self, MfvdsError> {
        Self::build_with(static_world, frames, BuildOptions::default())
    }

    /// [`Mfvds::build`] with explicit options.
    pub fn build_with(
        static_world: Arc<Accel>,
        frames: &[Vec<DynamicInstance>],
        options: BuildOptions,
    ) -> Result<Self, MfvdsError> {
        if frames.is_empty() || frames.len() > MAX_WINDOW {
            return Err(MfvdsError::WindowSize {
                found: frames.len(),
            });
        }
        let (by_id, per_frame_raw) = merge_placements(frames)?;

        // Cluster each object's placements (in order of their first frame), then lay the
        // placements out cluster by cluster.
        let mut placements = Vec::new();
        let mut clusters = Vec::new();
        let mut new_index = HashMap::new();
        // Each cluster's placements, as indices into `placements`.
        let mut runs_of = Vec::new();
        let mut ids: Vec<&u32> = by_id.keys().collect();
        ids.sort_unstable();
        for id in ids {
            let members = &by_id[id];
            for run in runs(members, options.max_growth) {
                let first = placements.len() as u32;
                let boxes: Vec<Aabb> = run.iter().map(|p| p.bounds).collect();
                let frames = run.iter().fold(0, |m, p| m | p.frames);
                let mut by_frame = [NO_MEMBER; MAX_WINDOW];
                for (i, p) in run.iter().enumerate() {
                    for (f, slot) in by_frame.iter_mut().enumerate() {
                        if p.frames >> f & 1 == 1 {
                            *slot = i as u8;
                        }
                    }
                }
                for p in run {
                    new_index.insert(Arc::as_ptr(p), placements.len() as u32);
                    placements.push(Placement::clone(p));
                }
                let (bvh, order) = WideBvh::over_boxes(&boxes);
                clusters.push(Cluster {
                    first,
                    frames,
                    bvh,
                    order,
                    by_frame,
                    swept: None,
                });
                runs_of.push(first as usize..placements.len());
            }
        }
        if options.sweep_deforming {
            // Each cluster's sweep on its own (a window of deforming meshes sweeps many).
            clusters
                .par_iter_mut()
                .zip(runs_of.par_iter())
                .for_each(|(c, run)| c.swept = SweptMesh::build(&placements[run.clone()]));
        }
        let swept: Vec<Aabb> = clusters.iter().map(|c| c.bvh.bounds()).collect();
        let (top, top_order) = WideBvh::over_boxes(&swept);
        let per_frame = per_frame_raw
            .into_iter()
            .map(|slot| {
                let mut v: Vec<(u32, u32)> = slot
                    .into_iter()
                    .map(|(id, p)| (id, new_index[&Arc::as_ptr(&p)]))
                    .collect();
                v.sort_unstable();
                v
            })
            .collect();
        Ok(Self {
            static_world,
            window: frames.len(),
            placements,
            clusters,
            top,
            top_order,
            per_frame,
        })
    }
}

/// Placements grouped by id, and each frame slot's (id, placement).
type Merged = (
    HashMap<u32, Vec<Arc<Placement>>>,
    Vec<Vec<(u32, Arc<Placement>)>>,
);

/// Validates the slots and merges the frames in which an id has the same bottom level (the same
/// `Arc`) and the same transform into one placement.
fn merge_placements(frames: &[Vec<DynamicInstance>]) -> Result<Merged, MfvdsError> {
    // Building up frame masks needs mutation; the `Arc`s are only handed out at the end.
    let mut by_id: HashMap<u32, Vec<Placement>> = HashMap::new();
    let mut slots: Vec<Vec<(u32, usize)>> = Vec::with_capacity(frames.len());
    let mut transforms = HashMap::new();
    for (f, instances) in frames.iter().enumerate() {
        let mut slot = Vec::with_capacity(instances.len());
        for inst in instances {
            let m = inst.world_from_object;
            let inverse = m.inverse();
            if !(m.is_finite() && inverse.is_finite() && m.matrix3.determinant() != 0.0) {
                return Err(MfvdsError::BadTransform {
                    frame: f,
                    id: inst.id,
                });
            }
            let list = by_id.entry(inst.id).or_default();
            let k = match list
                .iter()
                .position(|p| Arc::ptr_eq(&p.blas, &inst.blas) && p.world_from_object == m)
            {
                Some(k) => {
                    if list[k].frames & (1 << f) != 0 {
                        return Err(MfvdsError::DuplicateId {
                            frame: f,
                            id: inst.id,
                        });
                    }
                    list[k].frames |= 1 << f;
                    k
                }
                None => {
                    if list.iter().any(|p| p.frames & (1 << f) != 0) {
                        return Err(MfvdsError::DuplicateId {
                            frame: f,
                            id: inst.id,
                        });
                    }
                    list.push(Placement {
                        id: inst.id,
                        frames: 1 << f,
                        blas: inst.blas.clone(),
                        world_from_object: m,
                        object_from_world: inverse,
                        bounds: inst.blas.bounds().transformed(&m),
                        transform: transform_number(&mut transforms, &m),
                    });
                    list.len() - 1
                }
            };
            slot.push((inst.id, k));
        }
        slots.push(slot);
    }
    let by_id: HashMap<u32, Vec<Arc<Placement>>> = by_id
        .into_iter()
        .map(|(id, v)| (id, v.into_iter().map(Arc::new).collect()))
        .collect();
    let slots = slots
        .into_iter()
        .map(|s| {
            s.into_iter()
                .map(|(id, k)| (id, by_id[&id][k].clone()))
                .collect()
        })
        .collect();
    Ok((by_id, slots))
}

/// The number shared by every placement with transform `m` (compared bit for bit).
fn transform_number(numbers: &mut HashMap<[u32; 12], u32>, m: &Affine3A) -> u32 {
    let key = m.to_cols_array().map(f32::to_bits);
    let next = numbers.len() as u32;
    *numbers.entry(key).or_insert(next)
}

/// Splits one object's placements (ordered by first frame) into runs whose union box keeps its
/// surface area within `max_growth` of the largest member's.
fn runs(members: &[Arc<Placement>], max_growth: f32) -> Vec<&[Arc<Placement>]> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut union = Aabb::EMPTY;
    let mut largest = 0.0f32;
    for (i, p) in members.iter().enumerate() {
        let u = union.union(p.bounds);
        let l = largest.max(p.bounds.half_area());
        let fits = u.half_area() <= max_growth * l || (l == 0.0 && u.half_area() == 0.0);
        if i > start && !fits {
            out.push(&members[start..i]);
            start = i;
            union = p.bounds;
            largest = p.bounds.half_area();
        } else {
            union = u;
            largest = l;
        }
    }
    if start < members.len() {
        out.push(&members[start..]);
    }
    out
}
