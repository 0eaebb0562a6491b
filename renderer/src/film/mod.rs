//! Where pixels accumulate: the film of the beauty and of every AOV, from a tile's private
//! buffers to a frame's image and the open frames of a multi-frame window.
//!
//! - [`tile`]: a [`Tile`], what one tile's camera samples write while it renders (the beauty's
//!   [`TileFilm`], the AOVs, per-strategy films, light-tracing splats) — what the integrators
//!   write through.
//! - [`aov`]: [`AovFilm`], per-pixel AOV accumulation of a tile or an image, and the
//!   [`CryptoIds`] that name a frame's ids.
//! - this module: [`Film`], the beauty of one image (per-pixel sums of camera samples, a buffer
//!   for light-tracing splats, and one for estimates that arrive already normalised: the
//!   multi-frame pass's contributions, divided by the densities of the samples every source
//!   frame took where it saw the point), and [`FrameImage`], what an image of a frame is (the
//!   beauty, the strategy images, the AOVs), with [`FrameImage::merge_tile`], the one merge of
//!   a finished tile that the frame driver and the multi-frame pass both use.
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
    /// Per pixel, contributions already divided by what produced them (added as they are).
    pub estimates: Vec<Rgb>,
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
        }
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

    /// The rendered radiance of pixel `i`: the camera samples' mean plus the splats per sample.
    pub fn pixel(&self, i: usize) -> Rgb {
        let n = self.counts[i].max(1) as f32;
        self.sums[i] / n + self.splats[i] / self.spp.max(1) as f32 + self.estimates[i]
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
    /// estimates; each averaged or nearest AOV's value; each id or Cryptomatte AOV's per-pixel
    /// list, counted at one id a pixel (its heap part the allocator's smallest chunk); the
    /// light components' estimates where any is asked for. What bounds the multi-frame pass's
    /// default window (`temporal::default_window`). At 1080p with all 16 AOVs it says 1.05 GB a
    /// frame; measured (`reel render` of the demo shot at 1920 × 1080, peak resident memory at
    /// windows ±2 and ±4), the four more open films took 0.63 GB each: a window's films not yet
    /// reached by their own frame hold no ids, and the sky holds none.
    pub fn bytes_estimate(width: u32, height: u32, aovs: &[Aov]) -> u64 {
        use std::mem::size_of;
        let beauty = 3 * size_of::<Rgb>() + size_of::<u32>() + size_of::<f32>();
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

    /// Finishes the image once every tile is in: names what its ids mean (`frame` is its own
    /// scene) and gives the strategy images the beauty's sample counts.
    pub fn finish(&mut self, frame: &FrameScene, ids: &CryptoIds) {
        self.aovs.finish(frame, ids);
        for (_, sf) in &mut self.strategies {
            sf.counts.clone_from(&self.film.counts);
        }
    }
}
