//! Where pixels accumulate: the film of the beauty and of every AOV, from a tile's private
//! buffers to a frame's image and the open frames of a multi-frame window.
//!
//! - [`tile`]: a [`Tile`], what one tile's camera samples write while it renders (the beauty's
//!   [`TileFilm`], the AOVs, per-strategy films, light-tracing splats) — what the integrators
//!   write through.
//! - [`aov`]: [`AovFilm`], per-pixel AOV accumulation of a tile or an image, and the
//!   [`CryptoIds`] that name a frame's ids.
//! - this module: [`Film`], the beauty of one image (per-pixel sums of camera samples, a buffer
//!   for light-tracing splats, and the multi-frame pass's estimates: camera samples of every
//!   frame of the window, each divided by the densities of the samples every source frame took
//!   where it saw the point, with what they weigh as samples of the pixel, [`Received`], by
//!   which each pixel is divided once every source is in), and [`FrameImage`], what an image
//!   of a frame is (the beauty, the strategy images, the AOVs), with
//!   [`FrameImage::merge_tile`], the one merge of a finished tile that the frame driver and the
//!   multi-frame pass both use.
//! - [`window`]: [`WindowFilms`], the frames a multi-frame pass still adds to (the films a disk
//!   cache would hold), and [`WindowSplats`], a tile's contributions to them.
//!
//! Threads never share a buffer while rendering: each tile fills its own [`Tile`], and
//! [`FrameImage::merge_tile`] adds tiles in tile order once they are done, so the image is the
//! same bit for bit whatever the thread count.
//!
//! Film depends on [`crate::aov`] (what the AOVs are) and [`crate::world`] (a frame's ids),
//! never on the integrators or the multi-frame pass: they depend on it.

pub mod aov;
pub mod tile;
pub mod window;

pub use aov::{AovFilm, CryptoIds};
pub use tile::{Tile, TileFilm};
pub use window::{WindowFilms, WindowSplats};

use crate::aov::Aov;
use crate::geometry::Rgb;
use crate::world::FrameScene;

/// One image of RGB sums.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Sum of camera-sample estimates per pixel.
    pub sums: Vec<Rgb>,
    /// Number of camera samples per pixel.
    pub counts: Vec<u32>,
    /// Sum of camera-sample coverage (1 where the ray hit something).
    pub alphas: Vec<f32>,
    /// Sum of light-tracing splats per pixel (already divided by nothing: see [`Film::beauty`]).
    pub splats: Vec<Rgb>,
    /// Samples per pixel the splats are normalised by.
    pub spp: u32,
    /// Per pixel, the multi-frame pass's reused camera samples (the frame's own and other
    /// frames'), each already divided by what produced it; what they weigh as samples of the
    /// pixel is in `received` until [`Film::settle_received`] divides them by it.
    pub estimates: Vec<Rgb>,
    /// Per pixel, what the `estimates`' samples weigh together and how many of them are the
    /// frame's own (empty outside the multi-frame pass, and once settled).
    pub received: Vec<Received>,
    /// Per pixel, estimates of light traced onto this frame's lens from other frames' light
    /// subpaths, added as they are (empty until one arrives).
    pub traced: Vec<Rgb>,
}

/// What a pixel of a multi-frame pass's frame has received as reused camera samples: their
/// weights summed, each the weight its estimate carries as a sample of this pixel (its weight
/// over source frames times the target camera's density of the point: `temporal::reuse`),
/// and how many of them are the frame's own samples (which the pixel's own count holds too).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Received {
    pub weight: f32,
    pub own: u32,
}

impl Received {
    /// What the pixel's received estimates are scaled by, the pixel having taken `count` own
    /// samples and its footprint being `all_reused` or not (see [`Film::received_scale`]):
    /// where it is, the share of its own samples that went through the reuse (the others it
    /// took whole, each 1 / `count` of its sums) over what the received samples weigh
    /// together; elsewhere, and where they weigh nothing (nothing received, or the baseline
    /// that adds them as they are), 1.
    pub fn scale(&self, count: u32, all_reused: bool) -> f32 {
        if !all_reused || !(self.weight > 0.0) || !self.weight.is_finite() {
            return 1.0;
        }
        // (Every pixel of a pass's frame takes at least one own sample.)
        let reused = self.own.min(count) as f32 / count.max(1) as f32;
        reused / self.weight
    }
}

impl Film {
    pub fn new(width: u32, height: u32, spp: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            sums: vec![Rgb::ZERO; n],
            counts: vec![0; n],
            alphas: vec![0.0; n],
            splats: vec![Rgb::ZERO; n],
            spp,
            estimates: vec![Rgb::ZERO; n],
            received: Vec::new(),
            traced: Vec::new(),
        }
    }

    /// Adds a multi-frame pass's camera-sample estimate to pixel `i`: `value` already divided
    /// by what produced it, `weight` what it weighs as a sample of the pixel, `own` whether
    /// it is one of the frame's own samples.
    pub fn receive(&mut self, i: usize, value: Rgb, weight: f32, own: u32) {
        if self.received.is_empty() {
            self.received = vec![Received::default(); self.sums.len()];
        }
        self.estimates[i] += value;
        let r = &mut self.received[i];
        r.weight += weight;
        r.own += own;
    }

    /// Adds light traced onto the lens from another frame's light subpath to pixel `i`, as it
    /// is.
    pub fn receive_traced(&mut self, i: usize, value: Rgb) {
        if self.traced.is_empty() {
            self.traced = vec![Rgb::ZERO; self.sums.len()];
        }
        self.traced[i] += value;
    }

    /// Per pixel, what its received estimates are scaled by once every sample is in
    /// ([`Received::scale`]; `None`: the film is not a multi-frame pass's, or is settled).
    /// `all_reused`: per pixel, whether every probe of its footprint (through the frame's own
    /// camera, `temporal::topup`) found something the window's frames reuse; a pixel it does
    /// not name is not.
    ///
    /// Why: a reused estimate lands in the pixel where the target frame sees its point, so how
    /// many samples of each other frame a pixel receives is random, and with it the sum of
    /// their weights. Over the part of the pixel whose points the window reuses, that sum's
    /// expectation is the part's area (the weights over source frames add up to one for every
    /// point, and a camera's density of the point integrates to one over its pixel), but on the
    /// real shader-ball dolly it varies by 6 % from pixel to pixel, which was 40 % of the
    /// pass's squared error. So in a pixel whose footprint is all reused the received
    /// estimates are divided by their weights' sum (a ratio estimator, as a film's
    /// reconstruction filter divides by its weights) and scaled by the reused part's area as
    /// the frame's own samples measure it, the share of them that went through the reuse
    /// (there exactly one but where something between the probes is not reused). Consistent,
    /// not unbiased: the bias falls with the samples like the ratio's variance. Pixels on a
    /// silhouette against the background or something only their own frame serves keep the
    /// estimates as they are (unbiased): there the own samples' share would measure the
    /// reused part's area far less well than the weights of every frame's samples do (a lit
    /// wall's edge against a black sky: the frame's own coverage noise). The choice is made
    /// from the frame's own probes, never from the samples, so it biases nothing.
    pub fn received_scale(&self, all_reused: &[bool]) -> Option<Vec<f32>> {
        if self.received.is_empty() {
            return None;
        }
        Some(
            self.received
                .iter()
                .zip(&self.counts)
                .enumerate()
                .map(|(i, (r, &n))| r.scale(n, all_reused.get(i).copied().unwrap_or(false)))
                .collect(),
        )
    }

    /// Scales each pixel's received estimates by `scale` ([`Film::received_scale`]) and forgets
    /// what it received: the film then reads as any other.
    pub fn settle_received(&mut self, scale: &[f32]) {
        for (e, &k) in self.estimates.iter_mut().zip(scale) {
            *e *= k;
        }
        self.received = Vec::new();
    }

    /// Adds a finished tile.
    pub fn merge(&mut self, tile: &TileFilm) {
        for ty in 0..tile.size.y {
            for tx in 0..tile.size.x {
                let src = (ty * tile.size.x + tx) as usize;
                let dst = ((tile.origin.y + ty) * self.width + tile.origin.x + tx) as usize;
                self.sums[dst] += tile.sums[src];
                self.counts[dst] += tile.counts[src];
                self.alphas[dst] += tile.alphas[src];
            }
        }
        for &(i, v) in &tile.splats {
            self.splats[i as usize] += v;
        }
    }

    /// The rendered radiance of pixel `i`: the camera samples' mean plus the splats per sample
    /// (a multi-frame pass's frame once settled: [`FrameImage::settle_received`]).
    pub fn pixel(&self, i: usize) -> Rgb {
        let n = self.counts[i].max(1) as f32;
        let traced = self.traced.get(i).copied().unwrap_or(Rgb::ZERO);
        self.sums[i] / n + self.splats[i] / self.spp.max(1) as f32 + self.estimates[i] + traced
    }

    /// Coverage of pixel `i` in [0, 1].
    pub fn alpha(&self, i: usize) -> f32 {
        self.alphas[i] / self.counts[i].max(1) as f32
    }

    /// Every pixel, row by row from the top.
    pub fn beauty(&self) -> Vec<Rgb> {
        (0..self.sums.len()).map(|i| self.pixel(i)).collect()
    }
}

/// A rendered frame, or one still receiving tiles.
#[derive(Clone, Debug)]
pub struct FrameImage {
    pub film: Film,
    /// Per-strategy images of the BDPT when asked for: `((s, t), film)`.
    pub strategies: Vec<((u32, u32), Film)>,
    /// The AOVs asked for (empty when none).
    pub aovs: AovFilm,
}

impl FrameImage {
    /// About how many bytes an open `width × height` frame with `aovs` holds (no strategy
    /// images), from its buffers' layout: the beauty's sums, counts, coverage, splats and
    /// estimates, and what the estimates weigh ([`Received`]); each averaged or nearest AOV's
    /// value; each id or Cryptomatte AOV's per-pixel list, counted at one id a pixel (its heap
    /// part the allocator's smallest chunk); the light components' estimates where any is
    /// asked for. Not counted: the buffers of light traced onto the lens from other frames'
    /// light subpaths, made only where the pass traces caustics onto the window's lenses (12
    /// bytes a pixel, 60 with light components). What bounds the multi-frame pass's default
    /// window (`temporal::default_window`). At 1080p with all 16 AOVs it says 1.07 GB a frame
    /// (1.05 before the weights were kept); measured (`reel render` of the demo shot at 1920 ×
    /// 1080, peak resident memory at windows ±2 and ±4), the four more open films took 0.63 GB
    /// each: a window's films not yet reached by their own frame hold no ids, and the sky holds
    /// none.
    pub fn bytes_estimate(width: u32, height: u32, aovs: &[Aov]) -> u64 {
        use std::mem::size_of;
        let beauty =
            3 * size_of::<Rgb>() + size_of::<u32>() + size_of::<f32>() + size_of::<Received>();
        let per_aov: usize = aovs
            .iter()
            .map(|a| match a.reduce() {
                crate::aov::Reduce::Mean | crate::aov::Reduce::Nearest => size_of::<[f32; 3]>(),
                crate::aov::Reduce::Majority | crate::aov::Reduce::Coverage => {
                    size_of::<Vec<(u32, u32)>>() + 32
                }
            })
            .sum();
        let parts = if aovs.iter().any(|a| a.light_part().is_some()) {
            size_of::<crate::aov::LightParts>()
        } else {
            0
        };
        let pixel = beauty + size_of::<u32>() + per_aov + parts;
        u64::from(width) * u64::from(height) * pixel as u64
    }

    /// An empty `width × height` image of `spp` samples per pixel: the beauty, `aovs` and a
    /// film per `strategies` key.
    pub fn new(width: u32, height: u32, spp: u32, aovs: &[Aov], strategies: &[(u32, u32)]) -> Self {
        Self {
            film: Film::new(width, height, spp),
            strategies: strategies
                .iter()
                .map(|&k| (k, Film::new(width, height, spp)))
                .collect(),
            aovs: AovFilm::new(aovs, (width * height) as usize),
        }
    }

    /// Adds a finished tile (made with this image's AOVs and strategy keys): its camera
    /// samples, its AOVs and its light-tracing splats. Tiles go in tile order, so no pixel
    /// depends on which thread rendered what.
    pub fn merge_tile(&mut self, tile: &Tile) {
        if let Some(parts) = &tile.part_splats {
            self.aovs.add_splats(parts);
        }
        self.film.merge(&tile.film);
        self.aovs.paste(
            &tile.aovs,
            tile.film.origin,
            tile.film.size,
            self.film.width,
        );
        for ((_, sf), (_, st)) in self.strategies.iter_mut().zip(&tile.strategies) {
            sf.merge(st);
        }
    }

    /// Adds `tiles`, in the order given (tile order).
    pub fn merge_tiles<'t>(&mut self, tiles: impl IntoIterator<Item = &'t Tile>) {
        for tile in tiles {
            self.merge_tile(tile);
        }
    }

    /// Settles a multi-frame pass's frame once every source has added to it: the received
    /// estimates, of the beauty and of the light components, of each pixel `all_reused` names
    /// divided by what they weigh together ([`Film::received_scale`]). The samples the frame
    /// took whole and the light-tracing splats keep their own normalisation. A frame that
    /// received nothing is left as it is.
    pub fn settle_received(&mut self, all_reused: &[bool]) {
        if let Some(scale) = self.film.received_scale(all_reused) {
            self.aovs.scale_received(&scale);
            self.film.settle_received(&scale);
        }
    }

    /// Finishes the image once every tile is in: names what its ids mean (`frame` is its own
    /// scene) and gives the strategy images the beauty's sample counts.
    pub fn finish(&mut self, frame: &FrameScene, ids: &CryptoIds) {
        self.aovs.finish(frame, ids);
        for (_, sf) in &mut self.strategies {
            sf.counts.clone_from(&self.film.counts);
        }
    }
}
