//! The film: per-pixel sums of camera samples, a buffer for light-tracing splats, and one for
//! estimates that arrive already normalised (the multi-frame pass's contributions, divided by
//! the densities of the samples every source frame took where it saw the point).
//!
//! Threads never share a buffer while rendering: each tile fills its own [`TileFilm`] and list of
//! splats, and [`Film::merge`] adds them in tile order once the tile is done, so the image is the
//! same bit for bit whatever the thread count.

use glam::UVec2;

use crate::geometry::Rgb;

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

/// A tile's private buffer.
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
