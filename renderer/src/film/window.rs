//! Where a multi-frame pass's pixels accumulate: the open frames of its window.
//!
//! While source f renders, targets f − K ..= f + K are open: 2K + 1 [`FrameImage`]s of the
//! beauty and the AOVs (at 1080p with all 16 AOVs at most 2K + 1 times 1.07 GB; see the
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

/// A source tile's contributions to the frames of its window, in the order they were made:
/// its camera samples' estimates (its own frame's share too), each already divided by the
/// densities of the samples every source frame took where it saw the point and carrying what
/// it weighs as a sample of its pixel ([`super::Received`]), and light traced onto the window's
/// lenses. The films add them as they are, in this order: a pixel's sum depends on the tile's
/// samples alone, never on the thread count. The pass adds every reused sample here, 2K + 1
/// times, so an entry is a push, not a lookup; the light components are kept apart, and only
/// where a shot asks for them. Consecutive samples of a pixel mostly land in the same pixel
/// of each other frame: each slot keeps its latest pixel's sum aside and enters it only when
/// the slot's pixel changes ([`WindowSplats::flush`]).
#[derive(Clone, Debug, Default)]
pub struct WindowSplats {
    beauty: Vec<Entry>,
    parts: Vec<(u32, u32, LightParts)>,
    traced: Vec<(u32, u32, Rgb)>,
    traced_parts: Vec<(u32, u32, LightParts)>,
    /// Per slot modulo [`PENDING`] (a window spans fewer slots): the latest pixel and its sums.
    pending: Vec<Option<Pending>>,
}

/// Camera samples' estimates for one pixel of one frame, summed.
#[derive(Clone, Copy, Debug)]
struct Entry {
    slot: u32,
    pixel: u32,
    value: Rgb,
    weight: f32,
    own: u32,
}

/// A slot's latest pixel and what it has received so far.
#[derive(Clone, Copy, Debug)]
struct Pending {
    entry: Entry,
    parts: Option<LightParts>,
}

/// Slots kept aside at once: more than any window spans (2 · 15 + 1).
const PENDING: usize = 64;

impl WindowSplats {
    /// Adds a camera sample's estimate `value` (and, when given, its light components) to
    /// `pixel` of frame `slot`: `weight` what it weighs as a sample of the pixel, `own`
    /// whether `slot` is the sample's own frame.
    #[inline]
    pub fn add(
        &mut self,
        slot: u32,
        pixel: u32,
        value: Rgb,
        parts: Option<&LightParts>,
        weight: f32,
        own: bool,
    ) {
        if self.pending.is_empty() {
            self.pending = vec![None; PENDING];
        }
        let i = slot as usize % PENDING;
        match &mut self.pending[i] {
            Some(p) if p.entry.slot == slot && p.entry.pixel == pixel => {
                p.entry.value += value;
                p.entry.weight += weight;
                p.entry.own += u32::from(own);
                if let (Some(p), Some(add)) = (&mut p.parts, parts) {
                    for c in 0..4 {
                        p.0[c] += add.0[c];
                    }
                }
            }
            entry => {
                let new = Pending {
                    entry: Entry {
                        slot,
                        pixel,
                        value,
                        weight,
                        own: u32::from(own),
                    },
                    parts: parts.copied(),
                };
                if let Some(old) = entry.replace(new) {
                    self.enter(old);
                }
            }
        }
    }

    /// Adds light traced onto frame `slot`'s lens (and, when given, its light components) to
    /// `pixel`, as it is.
    pub fn add_traced(&mut self, slot: u32, pixel: u32, value: Rgb, parts: Option<&LightParts>) {
        self.traced.push((slot, pixel, value));
        if let Some(p) = parts {
            self.traced_parts.push((slot, pixel, *p));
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
        self.beauty.push(p.entry);
        if let Some(parts) = p.parts {
            self.parts.push((p.entry.slot, p.entry.pixel, parts));
        }
    }

    /// The camera samples' contributions: (slot, pixel, value, weight, own samples among
    /// them), in the order they are to be added (a pixel may appear more than once). Sums
    /// still kept aside are not among them: [`WindowSplats::flush`] first.
    pub fn beauty(&self) -> impl Iterator<Item = (usize, usize, Rgb, f32, u32)> + '_ {
        self.beauty
            .iter()
            .map(|e| (e.slot as usize, e.pixel as usize, e.value, e.weight, e.own))
    }

    /// The camera samples' light components: (slot, pixel, parts), in order, as
    /// [`WindowSplats::beauty`].
    pub fn parts(&self) -> impl Iterator<Item = (usize, u32, LightParts)> + '_ {
        self.parts.iter().map(|&(s, p, v)| (s as usize, p, v))
    }

    /// The light traced onto the window's lenses: (slot, pixel, value), in order.
    pub fn traced(&self) -> impl Iterator<Item = (usize, usize, Rgb)> + '_ {
        self.traced
            .iter()
            .map(|&(s, p, v)| (s as usize, p as usize, v))
    }

    /// The traced light's components: (slot, pixel, parts), in order.
    pub fn traced_parts(&self) -> impl Iterator<Item = (usize, u32, LightParts)> + '_ {
        self.traced_parts
            .iter()
            .map(|&(s, p, v)| (s as usize, p, v))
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
        for (slot, pixel, v, weight, own) in splats.beauty() {
            if let Some(t) = self.open.get_mut(&slot) {
                t.image.film.receive(pixel, v, weight, own);
            }
        }
        for (slot, pixel, v) in splats.traced() {
            if let Some(t) = self.open.get_mut(&slot) {
                t.image.film.receive_traced(pixel, v);
            }
        }
        for (traced, list) in [
            (false, by_slot(splats.parts())),
            (true, by_slot(splats.traced_parts())),
        ] {
            for (slot, list) in list {
                if let Some(t) = self.open.get_mut(&slot)
                    && t.image.aovs.wants_light_parts()
                {
                    if traced {
                        t.image.aovs.add_traced(&list);
                    } else {
                        t.image.aovs.add_estimates(&list);
                    }
                }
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
    /// `on_frame`, each settled ([`FrameImage::settle_received`]) with the pixels
    /// `all_reused(slot)` names (none where it names none).
    pub fn emit_before<'a, E>(
        &mut self,
        end: usize,
        write: &Range<usize>,
        all_reused: &dyn Fn(usize) -> Option<&'a [bool]>,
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
                let mut image = t.image;
                image.settle_received(all_reused(slot).unwrap_or(&[]));
                on_frame(slot, image, t.meta)?;
            }
        }
        Ok(())
    }
}

/// `(slot, pixel, parts)` gathered by slot, each slot's in order.
fn by_slot(
    items: impl Iterator<Item = (usize, u32, LightParts)>,
) -> BTreeMap<usize, Vec<(u32, LightParts)>> {
    let mut out: BTreeMap<usize, Vec<(u32, LightParts)>> = BTreeMap::new();
    for (slot, pixel, p) in items {
        out.entry(slot).or_default().push((pixel, p));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::UVec2;

    #[test]
    fn splats_kept_aside_add_up_like_a_plain_sum() {
        // Runs of one pixel, slots interleaved, slots that share a place modulo the pending
        // table, with and without light components: after the flush every (slot, pixel) holds
        // the sum of what was added to it.
        let mut splats = WindowSplats::default();
        let mut want: BTreeMap<(usize, usize), (f32, f32, f32, u32)> = BTreeMap::new();
        let mut s = 7u32;
        for i in 0..5000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            let slot = [3u32, 4, 3 + PENDING as u32, 9][(s % 4) as usize];
            let pixel = if i % 3 == 0 { s % 50 } else { (i / 7) % 50 };
            let v = (s % 1000) as f32 / 1000.0;
            let parts = LightParts([Rgb::splat(2.0 * v), Rgb::ZERO, Rgb::ZERO, Rgb::ZERO]);
            let (weight, own) = (0.5 * v, s % 5 == 0);
            splats.add(slot, pixel, Rgb::splat(v), Some(&parts), weight, own);
            let e = want.entry((slot as usize, pixel as usize)).or_default();
            e.0 += v;
            e.1 += 2.0 * v;
            e.2 += weight;
            e.3 += u32::from(own);
        }
        splats.flush();
        let mut got: BTreeMap<(usize, usize), (f32, f32, u32)> = BTreeMap::new();
        for (s, p, v, weight, own) in splats.beauty() {
            let g = got.entry((s, p)).or_default();
            g.0 += v.x;
            g.1 += weight;
            g.2 += own;
        }
        let mut got_parts: BTreeMap<(usize, usize), f32> = BTreeMap::new();
        for (s, p, v) in splats.parts() {
            *got_parts.entry((s, p as usize)).or_default() += v.0[0].x;
        }
        assert_eq!(got.len(), want.len());
        assert_eq!(got_parts.len(), want.len());
        for (k, (v, p, weight, own)) in &want {
            assert!((got[k].0 - v).abs() < 1e-3 * v.max(1.0), "{k:?}");
            assert!((got[k].1 - weight).abs() < 1e-3 * weight.max(1.0), "{k:?}");
            assert_eq!(got[k].2, *own, "{k:?}");
            assert!((got_parts[k] - p).abs() < 1e-3 * p.max(1.0), "{k:?}");
        }
    }

    #[test]
    fn a_frame_leaves_the_window_divided_by_what_its_samples_weigh() {
        // A 4 × 1 frame, 4 own samples a pixel. Pixel 0: all four taken whole. Pixels 1 and 3
        // alike: two whole (1.0 each), two reused by the frame itself and three arriving from
        // other frames, their weights 0.1 … 0.3, 1.0 in all; pixel 3's footprint is not all
        // reused (a silhouette), so it keeps them as they are. Pixel 2: only light traced from
        // another frame's light subpath. Light tracing onto the own lens (the film's splats)
        // keeps its own normalisation. The received light components (diffuse direct) are
        // scaled as the beauty's.
        let aovs = [Aov::DiffuseDirect];
        let mut films: WindowFilms<()> = WindowFilms::new(&aovs, 4, 1, 4, ());
        films.open_until(1);
        let mut tile = Tile::new(UVec2::ZERO, UVec2::new(4, 1), [4, 1], &aovs, &[], true);
        for _ in 0..4 {
            tile.film.add(0, 0, Rgb::splat(0.5), 1.0);
        }
        for x in [1, 3] {
            for v in [1.0, 1.0, 0.0, 0.0] {
                tile.film.add(x, 0, Rgb::splat(v), 1.0);
            }
        }
        for x in 0..5 {
            tile.film.add(2, 0, Rgb::ZERO, 1.0);
            tile.splat(glam::Vec2::new(x as f32 % 4.0 + 0.5, 0.5), Rgb::splat(0.4));
        }
        let mut splats = WindowSplats::default();
        let received = [
            (0.1, true),
            (0.1, true),
            (0.2, false),
            (0.3, false),
            (0.3, false),
        ];
        for pixel in [1, 3] {
            for (w, own) in received {
                let v = Rgb::splat(0.8 * w);
                let parts = LightParts([v, Rgb::ZERO, Rgb::ZERO, Rgb::ZERO]);
                splats.add(0, pixel, v, Some(&parts), w, own);
            }
        }
        splats.add(1, 1, Rgb::splat(5.0), None, 1.0, false);
        let traced = LightParts([Rgb::splat(0.25), Rgb::ZERO, Rgb::ZERO, Rgb::ZERO]);
        splats.add_traced(0, 2, Rgb::splat(0.25), Some(&traced));
        splats.flush();
        films.merge(0, &tile, &splats);
        let all_reused = [true, true, true, false];
        let mut out = Vec::new();
        films
            .emit_before(
                1,
                &(0..2),
                &|_| Some(&all_reused[..]),
                &mut |slot, image, _| {
                    out.push((slot, image));
                    Ok::<(), ()>(())
                },
            )
            .unwrap();
        let (slot, image) = &out[0];
        assert_eq!(*slot, 0);
        assert!(image.film.received.is_empty(), "settled");
        let px = |i: usize| image.film.pixel(i).x;
        let part = |i: usize| image.aovs.pixel(0, i)[0];
        let close = |a: f32, b: f32| (a - b).abs() < 1e-6;
        // Light tracing's splats: pixel 0 got two (x = 0 and 4), each 0.4 over 4 samples.
        assert!(close(px(0), 0.5 + 0.8 / 4.0), "{}", px(0));
        // Two whole samples (2/4); the received 0.8, weighing 1.0, scaled by the share of own
        // samples that went through the reuse, 2/4.
        let received = 0.8 / 1.0 * (2.0 / 4.0);
        assert!(close(px(1), 2.0 / 4.0 + received + 0.4 / 4.0), "{}", px(1));
        assert!(close(part(1), received), "{}", part(1));
        // Not all reused: added as they are.
        assert!(close(px(3), 2.0 / 4.0 + 0.8 + 0.4 / 4.0), "{}", px(3));
        assert!(close(part(3), 0.8), "{}", part(3));
        // Traced light as it is.
        assert!(close(px(2), 0.25 + 0.4 / 4.0), "{}", px(2));
        assert!(close(part(2), 0.25), "{}", part(2));
    }
}
