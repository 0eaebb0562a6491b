//! Visibility across the frames of a window: which frames a segment is blocked in.
//!
//! The reuse needs two answers per segment: whether a first vertex is seen from frame h's
//! camera (a different segment per frame), and in which frames a path segment between stable
//! vertices is blocked by something that moves (one segment, every frame). Frames are *slots*:
//! positions in the pass's list of frames.

use crate::accel::Fan;
use crate::accel::mfvds::Mfvds;
use crate::geometry::Ray;
use crate::world::FrameScene;

/// Frames' visibility for the reuse of one source frame's samples.
pub(crate) enum WindowVisibility<'s, 'a> {
    /// Nothing but the camera moves: every frame's geometry is the source frame's.
    Static(&'s FrameScene<'a>),
    /// Per-frame scenes of slots `first ..= first + frames.len() - 1`, each traced on its own
    /// (the reference the multi-frame visibility structure is tested against).
    PerFrame {
        first: usize,
        frames: Vec<&'s FrameScene<'a>>,
    },
    /// The multi-frame visibility structure over slots `first ..`: what never changes in
    /// `stable` (traced once per segment), what moves in `moving` (one traversal answers every
    /// frame), and the shapes of lights that change, tested in each slot's own frame of
    /// `lights` (empty where no such light has a shape).
    Mfvds {
        first: usize,
        stable: &'s FrameScene<'a>,
        moving: &'s Mfvds,
        lights: Vec<&'s FrameScene<'a>>,
    },
}

impl WindowVisibility<'_, '_> {
    /// True when `ray` is unblocked in slot `h` (a slot inside the window).
    pub fn unoccluded(&self, h: usize, ray: &Ray) -> bool {
        match self {
            Self::Static(f) => f.unoccluded(ray),
            Self::PerFrame { first, frames } => frames
                .get(h.wrapping_sub(*first))
                .is_some_and(|f| f.unoccluded(ray)),
            Self::Mfvds {
                first,
                stable,
                moving,
                lights,
            } => {
                !moves_into(moving, *first, h, ray)
                    && !light_blocks(lights, *first, h, ray)
                    && stable.unoccluded(ray)
            }
        }
    }

    /// Which segments of `items` (slot, ray: one origin, one time, at most 64) are blocked in
    /// their slot (bit i for the i-th), as [`Self::unoccluded`] answers each; `None` where the
    /// fan cannot settle them (test each then). What never moves is tested as one fan
    /// ([`FrameScene::blocked_fan`]), what moves segment by segment only where the fan reaches
    /// a moving cluster's swept box.
    pub fn blocked_fan(&self, items: &[(usize, Ray)]) -> Option<u64> {
        let rays = items.iter().map(|(_, r)| r);
        let fan = Fan::of_segments(rays.clone())?;
        match self {
            Self::Static(f) => f.blocked_fan(&fan, rays),
            Self::PerFrame { .. } => None,
            Self::Mfvds {
                first,
                stable,
                moving,
                lights,
            } => {
                let mut blocked = stable.blocked_fan(&fan, rays)?;
                let bits = items.iter().fold(0u64, |m, &(h, _)| m | 1 << (h - first));
                // The few movers the hull reaches, each segment tested against its frame's
                // placements of them; many, each segment through the whole structure.
                let near = moving.clusters_near(bits, |b| fan.touches_box(b));
                for (i, &(h, ref ray)) in items.iter().enumerate() {
                    if blocked & (1 << i) != 0 {
                        continue;
                    }
                    let moved = match &near {
                        Some(near) => {
                            !near.is_empty() && moving.occluded_near(near, ray, h - first)
                        }
                        None => moves_into(moving, *first, h, ray),
                    };
                    if moved || light_blocks(lights, *first, h, ray) {
                        blocked |= 1 << i;
                    }
                }
                Some(blocked)
            }
        }
    }

    /// Of the slots `h` whose bit `h − lo` is set in `frames`, those where `ray` is blocked
    /// (the same bits): each slot's answer is [`Self::unoccluded`]'s, from one test of what
    /// never moves and one multi-frame query of what does.
    pub fn blocked_in(&self, ray: &Ray, lo: usize, frames: u64) -> u64 {
        match self {
            Self::Static(f) => {
                if f.unoccluded(ray) {
                    0
                } else {
                    frames
                }
            }
            Self::PerFrame { .. } => (0..64)
                .filter(|&i| frames & (1 << i) != 0 && !self.unoccluded(lo + i, ray))
                .fold(0u64, |m, i| m | (1 << i)),
            Self::Mfvds {
                first,
                stable,
                moving,
                lights,
            } => {
                if !stable.unoccluded(ray) {
                    return frames;
                }
                let shift = lo - first;
                let lit = lights_mask(lights, lo - first, frames, ray);
                ((moving.dynamic_occluded_mask_in(ray, frames << shift) >> shift) | lit) & frames
            }
        }
    }

    /// Bit `h − lo` set for each slot `h` in `lo ..= hi` where something that moves blocks
    /// `ray` (a segment of a path traced in the source frame: what never moves does not block
    /// it in any frame).
    pub fn blocked(&self, ray: &Ray, lo: usize, hi: usize) -> u64 {
        match self {
            Self::Static(_) => 0,
            Self::Mfvds {
                first,
                moving,
                lights,
                ..
            } => {
                let span = hi - lo + 1;
                let window = if span >= 64 {
                    u64::MAX
                } else {
                    (1u64 << span) - 1
                };
                ((moving.dynamic_occluded_mask(ray) >> (lo - first))
                    | lights_mask(lights, lo - first, window, ray))
                    & window
            }
            Self::PerFrame { .. } => (lo..=hi)
                .filter(|&h| !self.unoccluded(h, ray))
                .fold(0u64, |m, h| m | (1 << (h - lo))),
        }
    }
}

/// True when something that moves blocks `ray` in slot `h` (the structure's slots from
/// `first`).
fn moves_into(moving: &Mfvds, first: usize, h: usize, ray: &Ray) -> bool {
    let bit = 1u64 << (h - first);
    moving.dynamic_occluded_mask_in(ray, bit) & bit != 0
}

/// True when a changing light's shape blocks `ray` in slot `h` (`lights` the frames of slots
/// `first ..`, empty where no changing light has a shape).
fn light_blocks(lights: &[&FrameScene], first: usize, h: usize, ray: &Ray) -> bool {
    lights
        .get(h.wrapping_sub(first))
        .is_some_and(|f| f.a_changing_light_blocks(ray))
}

/// Of the slots `lo + i` with bit i set in `frames`, those where a changing light's shape
/// blocks `ray` (`lights` the frames from slot `lo − offset`).
fn lights_mask(lights: &[&FrameScene], offset: usize, frames: u64, ray: &Ray) -> u64 {
    if lights.is_empty() {
        return 0;
    }
    (0..64usize)
        .filter(|&i| frames & (1 << i) != 0 && light_blocks(lights, 0, offset + i, ray))
        .fold(0u64, |m, i| m | (1 << i))
}

/// The frames whose changing lights' shapes the multi-frame visibility tests frame by frame:
/// `frames` where one has such a light, else none.
pub(crate) fn changing_light_shapes<'s, 'a>(
    frames: &[&'s FrameScene<'a>],
) -> Vec<&'s FrameScene<'a>> {
    if frames.iter().any(|f| f.has_changing_light_shapes()) {
        frames.to_vec()
    } else {
        Vec::new()
    }
}

/// The moving part of a window's frames in one multi-frame visibility structure, or `None`
/// where something moves that it does not model (moving cut-outs): then every frame is traced
/// on its own.
pub(crate) fn moving_structure(frames: &[&FrameScene]) -> Option<Mfvds> {
    if frames.iter().any(|f| f.has_unmodelled_blockers()) {
        return None;
    }
    let slots: Vec<_> = frames.iter().map(|f| f.dynamic_instances()).collect();
    let empty = std::sync::Arc::new(crate::accel::Accel::default());
    Mfvds::build(empty, &slots).ok()
}
