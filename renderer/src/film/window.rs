//! Where a multi-frame pass's pixels accumulate: the open frames of its window.
//!
//! While source f renders, targets f − K ..= f + K are open: 2K + 1 [`FrameImage`]s of the
//! beauty and the AOVs (at 1080p with all 16 AOVs at most 2K + 1 times 1.05 GB; see the
//! README). They are held behind [`WindowFilms`], which hands a frame out as soon as its last
//! source is done, so the disk cache can take the open films over without the pass changing.
//! A source tile adds its own samples to its own frame ([`FrameImage::merge_tile`], as the
//! frame driver does) and its reused contributions, a [`WindowSplats`], to every frame of the
//! window they reach.

use std::collections::BTreeMap;

use std::ops::Range;

use super::{CryptoIds, FrameImage, Tile};
use crate::aov::{Aov, LightParts};
use crate::geometry::Rgb;
use crate::world::FrameScene;

/// A source tile's reused contributions to the frames of its window, as (slot, pixel, value)
/// in the order they were made, each already divided by the densities of the samples every
/// source frame took where it saw the point (the films add them as they are, in this order:
/// a pixel's sum depends on the tile's samples alone, never on the thread count). The pass
/// adds every reused sample here, 2K + 1 times, so an entry is a push, not a lookup; the light
/// components are kept apart, and only where a shot asks for them. Consecutive samples of a
/// pixel mostly land in the same pixel of each other frame: each slot keeps its latest pixel's
/// sum aside and enters it only when the slot's pixel changes ([`WindowSplats::flush`]).
#[derive(Clone, Debug, Default)]
pub struct WindowSplats {
    beauty: Vec<(u32, u32, Rgb)>,
    parts: Vec<(u32, u32, LightParts)>,
    /// Per slot modulo [`PENDING`] (a window spans fewer slots): the latest pixel and its sums.
    pending: Vec<Option<Pending>>,
}

/// A slot's latest pixel and what it has received so far.
#[derive(Clone, Copy, Debug)]
struct Pending {
    slot: u32,
    pixel: u32,
    value: Rgb,
    parts: Option<LightParts>,
}

/// Slots kept aside at once: more than any window spans (2 · 15 + 1).
const PENDING: usize = 64;

impl WindowSplats {
    /// Adds `value` (and, when given, its light components) to `pixel` of frame `slot`.
    #[inline]
    pub fn add(&mut self, slot: u32, pixel: u32, value: Rgb, parts: Option<&LightParts>) {
        if self.pending.is_empty() {
            self.pending = vec![None; PENDING];
        }
        let i = slot as usize % PENDING;
        match &mut self.pending[i] {
            Some(p) if p.slot == slot && p.pixel == pixel => {
                p.value += value;
                if let (Some(p), Some(add)) = (&mut p.parts, parts) {
                    for c in 0..4 {
                        p.0[c] += add.0[c];
                    }
                }
            }
            entry => {
                let new = Pending {
                    slot,
                    pixel,
                    value,
                    parts: parts.copied(),
                };
                if let Some(old) = entry.replace(new) {
                    self.enter(old);
                }
            }
        }
    }

    /// Enters every sum kept aside, in slot order; call once the tile's samples are all added.
    pub fn flush(&mut self) {
        for i in 0..self.pending.len() {
            if let Some(old) = self.pending[i].take() {
                self.enter(old);
            }
        }
    }

    fn enter(&mut self, p: Pending) {
        self.beauty.push((p.slot, p.pixel, p.value));
        if let Some(parts) = p.parts {
            self.parts.push((p.slot, p.pixel, parts));
        }
    }

    /// The beauty contributions: (slot, pixel, value), in the order they are to be added (a
    /// pixel may appear more than once). Sums still kept aside are not among them:
    /// [`WindowSplats::flush`] first.
    pub fn beauty(&self) -> impl Iterator<Item = (usize, usize, Rgb)> + '_ {
        self.beauty
            .iter()
            .map(|&(s, p, v)| (s as usize, p as usize, v))
    }

    /// The light components' contributions: (slot, pixel, parts), in order, as
    /// [`WindowSplats::beauty`].
    pub fn parts(&self) -> impl Iterator<Item = (usize, u32, LightParts)> + '_ {
        self.parts.iter().map(|&(s, p, v)| (s as usize, p, v))
    }
}

/// One open frame: its image and what the pass keeps beside it.
struct Open<M> {
    image: FrameImage,
    meta: M,
}

/// The open frames of a multi-frame pass, by slot (a frame's position in the pass), each with
/// an `M` the pass keeps beside its image (its statistics).
pub struct WindowFilms<M> {
    open: BTreeMap<usize, Open<M>>,
    /// Slots below this were opened (and maybe handed out) already.
    next_slot: usize,
    aovs: Vec<Aov>,
    width: u32,
    height: u32,
    spp: u32,
    /// What every frame's `M` starts as.
    meta: M,
}

impl<M: Clone> WindowFilms<M> {
    /// No frame open yet; frames open as `width × height` images of `aovs` at `spp` samples
    /// per pixel, each with a copy of `meta`.
    pub fn new(aovs: &[Aov], width: u32, height: u32, spp: u32, meta: M) -> Self {
        Self {
            open: BTreeMap::new(),
            next_slot: 0,
            aovs: aovs.to_vec(),
            width,
            height,
            spp,
            meta,
        }
    }

    /// Opens every frame up to slot `last`.
    pub fn open_until(&mut self, last: usize) {
        while self.next_slot <= last {
            self.open.insert(
                self.next_slot,
                Open {
                    image: FrameImage::new(self.width, self.height, self.spp, &self.aovs, &[]),
                    meta: self.meta.clone(),
                },
            );
            self.next_slot += 1;
        }
    }

    /// Adds source slot `source`'s tile: its own samples to `source`, its reused contributions
    /// `splats` to their frames. Returns `source`'s `M` while it is open.
    pub fn merge(&mut self, source: usize, tile: &Tile, splats: &WindowSplats) -> Option<&mut M> {
        if let Some(t) = self.open.get_mut(&source) {
            t.image.merge_tile(tile);
        }
        for (slot, pixel, v) in splats.beauty() {
            if let Some(t) = self.open.get_mut(&slot) {
                t.image.film.estimates[pixel] += v;
            }
        }
        let mut parts: BTreeMap<usize, Vec<(u32, LightParts)>> = BTreeMap::new();
        for (slot, pixel, p) in splats.parts() {
            parts.entry(slot).or_default().push((pixel, p));
        }
        for (slot, list) in parts {
            if let Some(t) = self.open.get_mut(&slot)
                && t.image.aovs.wants_light_parts()
            {
                t.image.aovs.add_estimates(&list);
            }
        }
        self.open.get_mut(&source).map(|t| &mut t.meta)
    }

    /// Finishes frame `slot` once its own tiles are in ([`FrameImage::finish`]): `frame` is its
    /// own scene.
    pub fn finish(&mut self, slot: usize, frame: &FrameScene, ids: &CryptoIds) {
        if let Some(t) = self.open.get_mut(&slot) {
            t.image.finish(frame, ids);
        }
    }

    /// Closes every open frame below slot `end`, in order, handing those in `write` to
    /// `on_frame`.
    pub fn emit_before<E>(
        &mut self,
        end: usize,
        write: &Range<usize>,
        on_frame: &mut dyn FnMut(usize, FrameImage, M) -> Result<(), E>,
    ) -> Result<(), E> {
        while let Some((&slot, _)) = self.open.first_key_value() {
            if slot >= end {
                break;
            }
            let Some(t) = self.open.remove(&slot) else {
                break;
            };
            if write.contains(&slot) {
                on_frame(slot, t.image, t.meta)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splats_kept_aside_add_up_like_a_plain_sum() {
        // Runs of one pixel, slots interleaved, slots that share a place modulo the pending
        // table, with and without light components: after the flush every (slot, pixel) holds
        // the sum of what was added to it.
        let mut splats = WindowSplats::default();
        let mut want: BTreeMap<(usize, usize), (f32, f32)> = BTreeMap::new();
        let mut s = 7u32;
        for i in 0..5000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            let slot = [3u32, 4, 3 + PENDING as u32, 9][(s % 4) as usize];
            let pixel = if i % 3 == 0 { s % 50 } else { (i / 7) % 50 };
            let v = (s % 1000) as f32 / 1000.0;
            let parts = LightParts([Rgb::splat(2.0 * v), Rgb::ZERO, Rgb::ZERO, Rgb::ZERO]);
            splats.add(slot, pixel, Rgb::splat(v), Some(&parts));
            let e = want.entry((slot as usize, pixel as usize)).or_default();
            e.0 += v;
            e.1 += 2.0 * v;
        }
        splats.flush();
        let mut got: BTreeMap<(usize, usize), f32> = BTreeMap::new();
        for (s, p, v) in splats.beauty() {
            *got.entry((s, p)).or_default() += v.x;
        }
        let mut got_parts: BTreeMap<(usize, usize), f32> = BTreeMap::new();
        for (s, p, v) in splats.parts() {
            *got_parts.entry((s, p as usize)).or_default() += v.0[0].x;
        }
        assert_eq!(got.len(), want.len());
        assert_eq!(got_parts.len(), want.len());
        for (k, (v, p)) in &want {
            assert!((got[k] - v).abs() < 1e-3 * v.max(1.0), "{k:?}");
            assert!((got_parts[k] - p).abs() < 1e-3 * p.max(1.0), "{k:?}");
        }
    }
}
