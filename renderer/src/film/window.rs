//! Where a multi-frame pass's pixels accumulate: the open frames of its window.
//!
//! While source f renders, targets f − K ..= f + K are open: 2K + 1 [`FrameImage`]s of the
//! beauty and the AOVs (at 1080p with the 14 default AOVs about 2K + 1 times 0.6 GB; see the
//! README). They are held behind [`WindowFilms`], which hands a frame out as soon as its last
//! source is done, so the disk cache can take the open films over without the pass changing.
//! A source tile adds its own samples to its own frame ([`FrameImage::merge_tile`], as the
//! frame driver does) and its reused contributions, a [`WindowSplats`], to every frame of the
//! window they reach.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap;
use std::ops::Range;

use super::{CryptoIds, FrameImage, Tile};
use crate::aov::{Aov, LightParts};
use crate::geometry::Rgb;
use crate::world::FrameScene;

/// A source tile's reused contributions to the frames of its window, by (slot, pixel), each
/// already divided by the densities of the samples every source frame took where it saw the
/// point (the films add them as they are). Keys are `slot << 32 | pixel`, hashed by FxHash (a
/// multiply and a rotate: the pass adds every reused sample here, 2K + 1 times); the light
/// components are kept apart, and only where a shot asks for them. Consecutive samples of a
/// pixel mostly land in the same pixel of each other frame: each slot keeps its latest pixel's
/// sum aside and enters it in the map only when the slot's pixel changes
/// ([`WindowSplats::flush`]).
#[derive(Clone, Debug, Default)]
pub struct WindowSplats {
    beauty: FxHashMap<u64, Rgb>,
    parts: FxHashMap<u64, LightParts>,
    /// Per slot modulo [`PENDING`] (a window spans fewer slots): the latest key and its sums.
    pending: Vec<Option<(u64, Rgb, Option<LightParts>)>>,
}

/// Slots kept aside at once: more than any window spans (2 · 15 + 1).
const PENDING: usize = 64;

impl WindowSplats {
    /// Adds `value` (and, when given, its light components) to `pixel` of frame `slot`.
    #[inline]
    pub fn add(&mut self, slot: u32, pixel: u32, value: Rgb, parts: Option<&LightParts>) {
        let key = u64::from(slot) << 32 | u64::from(pixel);
        if self.pending.is_empty() {
            self.pending = vec![None; PENDING];
        }
        let i = slot as usize % PENDING;
        match &mut self.pending[i] {
            Some((k, v, p)) if *k == key => {
                *v += value;
                if let (Some(p), Some(add)) = (p, parts) {
                    for c in 0..4 {
                        p.0[c] += add.0[c];
                    }
                }
            }
            entry => {
                if let Some(old) = entry.replace((key, value, parts.copied())) {
                    Self::enter(&mut self.beauty, &mut self.parts, old);
                }
            }
        }
    }

    /// Enters every sum kept aside; call once the tile's samples are all added.
    pub fn flush(&mut self) {
        for p in &mut self.pending {
            if let Some(old) = p.take() {
                Self::enter(&mut self.beauty, &mut self.parts, old);
            }
        }
    }

    fn enter(
        beauty: &mut FxHashMap<u64, Rgb>,
        all_parts: &mut FxHashMap<u64, LightParts>,
        (key, value, parts): (u64, Rgb, Option<LightParts>),
    ) {
        *beauty.entry(key).or_insert(Rgb::ZERO) += value;
        if let Some(p) = parts {
            let e = all_parts.entry(key).or_default();
            for c in 0..4 {
                e.0[c] += p.0[c];
            }
        }
    }

    /// The beauty contributions: (slot, pixel, value), in no particular order (each key once).
    /// Sums still kept aside are not among them: [`WindowSplats::flush`] first.
    pub fn beauty(&self) -> impl Iterator<Item = (usize, usize, Rgb)> + '_ {
        self.beauty
            .iter()
            .map(|(&k, &v)| ((k >> 32) as usize, (k & 0xffff_ffff) as usize, v))
    }

    /// The light components' contributions: (slot, pixel, parts), each key once.
    pub fn parts(&self) -> impl Iterator<Item = (usize, u32, LightParts)> + '_ {
        self.parts
            .iter()
            .map(|(&k, &v)| ((k >> 32) as usize, (k & 0xffff_ffff) as u32, v))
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
        let got: BTreeMap<(usize, usize), f32> =
            splats.beauty().map(|(s, p, v)| ((s, p), v.x)).collect();
        let got_parts: BTreeMap<(usize, usize), f32> = splats
            .parts()
            .map(|(s, p, v)| ((s, p as usize), v.0[0].x))
            .collect();
        assert_eq!(got.len(), want.len());
        assert_eq!(got_parts.len(), want.len());
        for (k, (v, p)) in &want {
            assert!((got[k] - v).abs() < 1e-3 * v.max(1.0), "{k:?}");
            assert!((got_parts[k] - p).abs() < 1e-3 * p.max(1.0), "{k:?}");
        }
    }
}
