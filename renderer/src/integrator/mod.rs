//! Integrators and the frame driver.
//!
//! - [`path`]: the unidirectional path tracer with next-event estimation and MIS, the reference
//!   the bidirectional one is tested against.
//! - [`bdpt`]: the bidirectional path tracer (Veach 1997, ch. 10) with every (s, t) strategy.
//! - [`render_frame`] (`frame.rs`): renders one [`FrameScene`] in 16×16 tiles over rayon. Each
//!   pixel sample's random numbers come from its own [`crate::sampling::Sampler`] keyed by
//!   (pixel, sample index, dimension); the integrators write through a tile's private buffers
//!   ([`crate::film::Tile`]), merged into the frame's [`FrameImage`] in tile order: the image
//!   does not depend on the thread count. Where pixels accumulate is [`crate::film`]'s.

pub mod bdpt;
mod frame;
pub mod path;

pub use crate::film::FrameImage;
pub use frame::{render_frame, render_frame_with_aovs};

use glam::UVec2;

use crate::geometry::Rgb;
use crate::world::FrameScene;

/// Which light transport algorithm renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Bidirectional path tracing.
    Bdpt,
    /// Path tracing with next-event estimation.
    Pt,
}

impl std::str::FromStr for IntegratorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "bdpt" => Ok(Self::Bdpt),
            "pt" => Ok(Self::Pt),
            other => Err(format!(
                "unknown integrator `{other}`; expected `bdpt` or `pt`"
            )),
        }
    }
}

/// MIS heuristic for combining strategies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Heuristic {
    Balance,
    Power,
}

/// How to render a frame.
#[derive(Clone, Debug)]
pub struct RenderSettings {
    /// Camera samples per pixel. Default 16.
    pub spp: u32,
    /// Most scattering events on a path (a light seen directly is depth 0). Default 8.
    pub max_depth: u32,
    /// Path length from which Russian roulette may end a path. Default 3.
    pub rr_depth: u32,
    /// Sampler seed. Default 0.
    pub seed: u32,
    /// Mix the frame number into the sampler seed (independent noise per frame). Default true.
    pub seed_per_frame: bool,
    pub integrator: IntegratorKind,
    pub heuristic: Heuristic,
    /// Keep one image per BDPT strategy (s, t). Default false.
    pub strategy_images: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            spp: 16,
            max_depth: 8,
            rr_depth: 3,
            seed: 0,
            seed_per_frame: true,
            integrator: IntegratorKind::Bdpt,
            heuristic: Heuristic::Power,
            strategy_images: false,
        }
    }
}

impl RenderSettings {
    /// MIS weight helper: the heuristic applied to a ratio of densities `other / this`.
    pub(crate) fn mis_term(&self, ratio: f32) -> f32 {
        match self.heuristic {
            Heuristic::Balance => ratio,
            Heuristic::Power => ratio * ratio,
        }
    }
}

/// What one camera sample produced.
pub struct SampleOutput {
    /// Estimate for the sample's own pixel.
    pub radiance: Rgb,
    /// 1 when the camera ray hit something (a surface or a light's shape), 0 when it escaped.
    pub alpha: f32,
    /// `radiance` by first lobe and bounce count (without the first hit's own emission).
    pub parts: crate::aov::LightParts,
}

const TILE: u32 = 16;

/// Dimensions 0–2 of every sample: pixel position, lens position, shutter time.
pub(crate) const CAMERA_DIMENSIONS: u32 = 3;

/// The sampler's frame key of `frame`: its time code's bits, so the noise of a frame depends on
/// the frame only (never on the chunk, window or thread that renders it).
pub(crate) fn frame_key(frame: &FrameScene, settings: &RenderSettings) -> u32 {
    if settings.seed_per_frame {
        frame.time.to_bits() as u32 ^ (frame.time.to_bits() >> 32) as u32
    } else {
        0
    }
}

/// How many tiles an image of `resolution` renders in.
pub fn tile_count(resolution: [u32; 2]) -> usize {
    (resolution[0].div_ceil(TILE) * resolution[1].div_ceil(TILE)) as usize
}

/// The tiles of a `w × h` image: (origin, size), row by row.
pub(crate) fn tiles(w: u32, h: u32) -> Vec<(UVec2, UVec2)> {
    (0..h.div_ceil(TILE))
        .flat_map(|ty| {
            (0..w.div_ceil(TILE)).map(move |tx| {
                let o = UVec2::new(tx * TILE, ty * TILE);
                (o, UVec2::new(TILE.min(w - o.x), TILE.min(h - o.y)))
            })
        })
        .collect()
}
