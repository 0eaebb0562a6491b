//! Where a tile's pixels accumulate while it renders: a [`Tile`] holds everything one tile's
//! camera samples write — the beauty's sums ([`TileFilm`]), the AOVs ([`AovFilm`]), one film per
//! BDPT strategy for the debug images, and light-tracing splats (of the beauty, of the strategies
//! and of the light components), which may land anywhere on the image. The integrators write
//! through it ([`Tile::splat`], [`Tile::splat_parts`], [`Tile::strategy`]); no other thread
//! sees it until [`super::FrameImage::merge_tile`] adds it to the image.

use glam::{UVec2, Vec2};

use super::AovFilm;
use crate::aov::{Aov, LightParts};
use crate::geometry::Rgb;

/// A tile's private buffer of the beauty (or of one strategy).
#[derive(Clone, Debug)]
pub struct TileFilm {
    pub origin: UVec2,
    pub size: UVec2,
    pub sums: Vec<Rgb>,
    pub counts: Vec<u32>,
    pub alphas: Vec<f32>,
    /// (pixel index in the whole image, value)
    pub splats: Vec<(u32, Rgb)>,
}

impl TileFilm {
    pub fn new(origin: UVec2, size: UVec2) -> Self {
        let n = (size.x * size.y) as usize;
        Self {
            origin,
            size,
            sums: vec![Rgb::ZERO; n],
            counts: vec![0; n],
            alphas: vec![0.0; n],
            splats: Vec::new(),
        }
    }

    /// Adds a camera sample's estimate and coverage to pixel `(x, y)` (image coordinates).
    pub fn add(&mut self, x: u32, y: u32, v: Rgb, alpha: f32) {
        let i = ((y - self.origin.y) * self.size.x + (x - self.origin.x)) as usize;
        self.sums[i] += v;
        self.counts[i] += 1;
        self.alphas[i] += alpha;
    }
}

/// One tile's buffers: the `size` block at `origin` of a `width × height` image.
#[derive(Clone, Debug)]
pub struct Tile {
    /// The beauty's camera samples and light-tracing splats.
    pub film: TileFilm,
    /// One film per BDPT strategy `(s, t)` when strategy images are on (empty when off).
    pub strategies: Vec<((u32, u32), TileFilm)>,
    /// The AOVs' camera samples (tile-sized).
    pub aovs: AovFilm,
    /// Light-tracing splats of the light components, `(pixel in the image, parts)`, when a
    /// light component is asked for.
    pub part_splats: Option<Vec<(u32, LightParts)>>,
    pub width: u32,
    pub height: u32,
}

impl Tile {
    /// Empty buffers for the tile at `origin` of a `resolution` image: `aovs` and, per
    /// `strategies` key, a strategy film; `parts`: keep the light components' splats.
    pub fn new(
        origin: UVec2,
        size: UVec2,
        resolution: [u32; 2],
        aovs: &[Aov],
        strategies: &[(u32, u32)],
        parts: bool,
    ) -> Self {
        Self {
            film: TileFilm::new(origin, size),
            strategies: strategies
                .iter()
                .map(|&k| (k, TileFilm::new(origin, size)))
                .collect(),
            aovs: AovFilm::new(aovs, (size.x * size.y) as usize),
            part_splats: parts.then(Vec::new),
            width: resolution[0],
            height: resolution[1],
        }
    }

    /// True when the light components' splats are kept (so the integrators compute them).
    pub fn wants_parts(&self) -> bool {
        self.part_splats.is_some()
    }

    /// Adds a light-tracing contribution at `raster`.
    pub fn splat(&mut self, raster: Vec2, v: Rgb) {
        if let Some(i) = pixel_index(raster, self.width, self.height) {
            if v.is_finite() {
                self.film.splats.push((i, v));
            }
        }
    }

    /// Adds a light-tracing contribution's light components at `raster`.
    pub fn splat_parts(&mut self, raster: Vec2, parts: LightParts) {
        let (w, h) = (self.width, self.height);
        if let Some(list) = self.part_splats.as_mut() {
            if let Some(i) = pixel_index(raster, w, h) {
                list.push((i, parts));
            }
        }
    }

    /// Records a strategy's weighted contribution for the debug images: at `raster` (a
    /// light-tracing splat) or else at the sample's own `pixel`.
    pub fn strategy(&mut self, s: u32, t: u32, pixel: UVec2, raster: Option<Vec2>, v: Rgb) {
        let Some((_, film)) = self.strategies.iter_mut().find(|(k, _)| *k == (s, t)) else {
            return;
        };
        match raster {
            Some(r) => {
                if let Some(i) = pixel_index(r, self.width, self.height) {
                    film.splats.push((i, v));
                }
            }
            None => {
                film.sums[((pixel.y - film.origin.y) * film.size.x + pixel.x - film.origin.x)
                    as usize] += v
            }
        }
    }
}

/// The image pixel `raster` falls in, if any.
fn pixel_index(raster: Vec2, width: u32, height: u32) -> Option<u32> {
    let (x, y) = (raster.x.floor(), raster.y.floor());
    if !(x >= 0.0 && y >= 0.0 && x < width as f32 && y < height as f32) {
        return None;
    }
    Some(y as u32 * width + x as u32)
}
