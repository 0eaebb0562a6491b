//! Where a multi-frame pass's pixels accumulate: the open frames of its window.
//!
//! While source f renders, targets f − K ..= f + K are open: 2K + 1 [`FrameImage`]s of the
//! beauty and the AOVs (at 1080p with the 14 default AOVs about 2K + 1 times 0.6 GB; see the
//! README). They are held behind [`WindowFilms`], which hands a frame out as soon as its last
//! source is done, so the disk cache can take the open films over without the pass changing.
//! A source tile adds its own samples to its own frame ([`FrameImage::merge_tile`], as the
//! frame driver does) and its reused contributions, a [`WindowSplats`], to every frame of the
//! window they reach.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

use super::{CryptoIds, FrameImage, Tile};
use crate::aov::{Aov, LightParts};
use crate::geometry::Rgb;
use crate::world::FrameScene;

/// A source tile's reused contributions to the frames of its window, by (slot, pixel), each
/// already divided by the densities of the samples every source frame took where it saw the
/// point (the films add them as they are).
#[derive(Clone, Debug, Default)]
pub struct WindowSplats(pub HashMap<(u32, u32), (Rgb, LightParts)>);

impl WindowSplats {
    /// Adds `value` (and, when given, its light components) to `pixel` of frame `slot`.
    pub fn add(&mut self, slot: u32, pixel: u32, value: Rgb, parts: Option<&LightParts>) {
        let e = self
            .0
            .entry((slot, pixel))
            .or_insert((Rgb::ZERO, LightParts::default()));
        e.0 += value;
        if let Some(p) = parts {
            for c in 0..4 {
                e.1.0[c] += p.0[c];
            }
        }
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
        let mut parts: BTreeMap<usize, Vec<(u32, LightParts)>> = BTreeMap::new();
        for (&(slot, pixel), (v, p)) in &splats.0 {
            let Some(t) = self.open.get_mut(&(slot as usize)) else {
                continue;
            };
            t.image.film.estimates[pixel as usize] += *v;
            if t.image.aovs.wants_light_parts() {
                parts.entry(slot as usize).or_default().push((pixel, *p));
            }
        }
        for (slot, list) in parts {
            if let Some(t) = self.open.get_mut(&slot) {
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
