//! The films of a window: the frames still receiving contributions, and the default window.
//!
//! While source f renders, targets f − K ..= f + K are open: 2K + 1 films of the beauty and
//! the AOVs (at 1080p with the 14 default AOVs about 2K + 1 times 0.6 GB; see the README). They
//! are held behind [`Targets`], which hands a frame out as soon as its last source is done, so
//! the disk cache can take the open films over without the pass changing.

use std::collections::BTreeMap;

use super::{FrameStats, Range, TileResult};
use crate::aov::{Aov, AovFilm, CryptoIds, LightParts};
use crate::camera::Camera;
use crate::film::Film;
use crate::integrator::FrameImage;
use crate::world::{FrameOptions, FrameScene, Scene};

/// One open target frame.
struct Target {
    film: Film,
    aovs: AovFilm,
    stats: FrameStats,
}

/// The open targets of the pass, by slot.
pub(crate) struct Targets {
    open: BTreeMap<usize, Target>,
    /// Slots below this were opened (and maybe emitted) already.
    next_slot: usize,
    aov_list: Vec<Aov>,
    width: u32,
    height: u32,
    spp: u32,
    window: u32,
}

impl Targets {
    pub fn new(aovs: &[Aov], width: u32, height: u32, spp: u32, window: u32) -> Self {
        Self {
            open: BTreeMap::new(),
            next_slot: 0,
            aov_list: aovs.to_vec(),
            width,
            height,
            spp,
            window,
        }
    }

    /// Opens every target up to slot `last`.
    pub fn open_until(&mut self, last: usize) {
        while self.next_slot <= last {
            let pixels = (self.width * self.height) as usize;
            self.open.insert(
                self.next_slot,
                Target {
                    film: Film::new(self.width, self.height, self.spp),
                    aovs: AovFilm::new(&self.aov_list, pixels),
                    stats: FrameStats {
                        window: self.window,
                        spp: self.spp,
                        ..FrameStats::default()
                    },
                },
            );
            self.next_slot += 1;
        }
    }

    /// Adds source slot `f`'s tile: its own samples to `f`, its splats to their targets.
    pub fn merge(&mut self, f: usize, r: &TileResult) {
        if let Some(t) = self.open.get_mut(&f) {
            t.film.merge(&r.own);
            t.aovs.paste(&r.aovs, r.origin, r.size, self.width);
            t.stats.counts.add(&r.counts);
        }
        // Reused contributions arrive divided by the densities of the samples each source frame
        // took where it saw the point: the films add them as they are.
        let mut parts: BTreeMap<usize, Vec<(u32, LightParts)>> = BTreeMap::new();
        for (&(slot, pixel), (v, p)) in &r.splats {
            let Some(t) = self.open.get_mut(&(slot as usize)) else {
                continue;
            };
            t.film.estimates[pixel as usize] += *v;
            if t.aovs.wants_light_parts() {
                parts.entry(slot as usize).or_default().push((pixel, *p));
            }
        }
        for (slot, list) in parts {
            if let Some(t) = self.open.get_mut(&slot) {
                t.aovs.add_estimates(&list);
            }
        }
    }

    /// Names target `f`'s ids (Cryptomatte manifests): `frame` is its own scene.
    pub fn name_ids(&mut self, f: usize, frame: &FrameScene, crypto: &CryptoIds) {
        if let Some(t) = self.open.get_mut(&f) {
            t.aovs.finish(frame, crypto);
        }
    }

    /// Hands every open target below slot `end` to `on_frame` (the written ones), in order.
    pub fn emit_before<E>(
        &mut self,
        end: usize,
        range: &Range,
        on_frame: &mut dyn FnMut(usize, FrameImage, FrameStats) -> Result<(), E>,
    ) -> Result<(), E> {
        while let Some((&slot, _)) = self.open.first_key_value() {
            if slot >= end {
                break;
            }
            let Some(t) = self.open.remove(&slot) else {
                break;
            };
            if range.write.contains(&slot) {
                let image = FrameImage {
                    film: t.film,
                    strategies: Vec::new(),
                    aovs: t.aovs,
                };
                on_frame(slot, image, t.stats)?;
            }
        }
        Ok(())
    }
}

/// The default window K for a shot: frames each side whose views stay close enough to reuse.
///
/// Reuse pays while a point stays on screen and seen from a similar direction; it fails at
/// disocclusions and where the view direction turns (glossy lobes). The default is the number
/// of frames over which the scene's bounding box corners move by an eighth of the image width
/// on screen (median over the corners and the shot's frame steps), clamped to 1 ..= 8; a shot
/// with moving geometry gets at most 4 (its per-frame visibility costs more, and
/// disocclusions cut reuse short); one with a light that changes, or whose first frame shows
/// mostly surfaces no other frame can reuse, renders frame by frame.
pub fn default_window(scene: &Scene, frames: &[usize], options: &FrameOptions) -> u32 {
    if frames.len() < 2 {
        return 0;
    }
    // A light that changes takes every path it lights out of reuse: the pass would pay its
    // visibility work and its camera-independent estimator for nothing (measured at 0.4× the
    // efficiency of frame by frame on `scenes::temporal::moving_light_box`).
    if scene
        .desc
        .lights
        .iter()
        .any(|l| !(l.transform.is_static() && l.emission.is_static() && l.visible.is_static()))
    {
        return 0;
    }
    let cap = if scene.is_static_shot() { 8 } else { 4 };
    let frame = scene.frame(frames[0], options);
    // Where a quarter of the picture or more is something no other frame can reuse (glossy or
    // glass surfaces, moving objects), the pass pays its window for little: measured at 0.7×
    // the efficiency of frame by frame on `scenes::temporal::glossy_pan` (a glossy block and
    // back wall, about a third of the picture).
    let coarse = [
        options.resolution[0].clamp(1, 64),
        options.resolution[1].clamp(1, 64),
    ];
    let probe = Camera::new(&scene.desc, frames[0], coarse);
    let counts = super::topup::sample_counts(&frame, &probe, 1, 2);
    let unreusable = counts.iter().filter(|&&n| n > 1).count();
    if 4 * unreusable > counts.len() {
        return 0;
    }
    let b = frame.accel.bounds();
    if b.is_empty() {
        return cap;
    }
    let (lo, hi) = (glam::Vec3::from(b.min), glam::Vec3::from(b.max));
    let corners: Vec<glam::Vec3> = (0..8)
        .map(|i| {
            glam::Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .chain([0.5 * (lo + hi)])
        .collect();
    let cams: Vec<Camera> = frames
        .iter()
        .map(|&i| Camera::new(&scene.desc, i, options.resolution))
        .collect();
    let mut moves: Vec<f32> = Vec::new();
    for pair in cams.windows(2) {
        for &c in &corners {
            if let (Some(a), Some(b)) = (pair[0].raster(c, 0.0), pair[1].raster(c, 0.0)) {
                moves.push((a - b).length());
            }
        }
    }
    if moves.is_empty() {
        return cap;
    }
    moves.sort_by(f32::total_cmp);
    let median = moves[moves.len() / 2];
    let budget = options.resolution[0] as f32 / 8.0;
    let k = if median > 0.0 {
        budget / median
    } else {
        cap as f32
    };
    (k.floor() as u32).clamp(1, cap)
}
