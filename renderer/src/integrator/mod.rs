//! Integrators and the frame driver.
//!
//! - [`path`]: the unidirectional path tracer with next-event estimation and MIS, the reference
//!   the bidirectional one is tested against.
//! - [`bdpt`]: the bidirectional path tracer (Veach 1997, ch. 10) with every (s, t) strategy.
//! - [`render_frame`]: renders one [`FrameScene`] in 16×16 tiles over rayon. Each pixel sample's
//!   random numbers come from its own [`Sampler`] keyed by (pixel, sample index, dimension), tiles
//!   write private buffers merged in tile order: the image does not depend on the thread count.

pub mod bdpt;
pub mod path;

use glam::{UVec2, Vec2};
use rayon::prelude::*;

use crate::aov::{Aov, AovFilm, CryptoIds, MotionVectors, first_hit_of};
use crate::film::{Film, TileFilm};
use crate::geometry::Rgb;
use crate::sampling::Sampler;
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

/// A rendered frame.
pub struct FrameImage {
    pub film: Film,
    /// Per-strategy images of the BDPT when asked for: `((s, t), film)`.
    pub strategies: Vec<((u32, u32), Film)>,
    /// The AOVs asked for (empty when none).
    pub aovs: AovFilm,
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

/// Per-tile context the integrators write through.
pub(crate) struct TileContext<'a> {
    pub film: &'a mut TileFilm,
    /// One tile film per strategy when strategy images are on.
    pub strategies: Option<&'a mut Vec<((u32, u32), TileFilm)>>,
    pub width: u32,
    pub height: u32,
    /// Light-tracing splats of the light components, when asked for.
    pub part_splats: Option<&'a mut Vec<(u32, crate::aov::LightParts)>>,
}

impl TileContext<'_> {
    /// Adds a light-tracing contribution at `raster`.
    pub fn splat(&mut self, raster: Vec2, v: Rgb) {
        if let Some(i) = pixel_index(raster, self.width, self.height) {
            if v.is_finite() {
                self.film.splats.push((i, v));
            }
        }
    }

    /// Adds a light-tracing contribution's light components at `raster`.
    pub fn splat_parts(&mut self, raster: Vec2, parts: crate::aov::LightParts) {
        let (w, h) = (self.width, self.height);
        if let Some(list) = self.part_splats.as_deref_mut() {
            if let Some(i) = pixel_index(raster, w, h) {
                list.push((i, parts));
            }
        }
    }

    /// Records a strategy's weighted contribution for the debug images.
    pub fn strategy(&mut self, s: u32, t: u32, pixel: UVec2, raster: Option<Vec2>, v: Rgb) {
        let Some(list) = self.strategies.as_deref_mut() else {
            return;
        };
        let Some((_, film)) = list.iter_mut().find(|(k, _)| *k == (s, t)) else {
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

fn pixel_index(raster: Vec2, width: u32, height: u32) -> Option<u32> {
    let (x, y) = (raster.x.floor(), raster.y.floor());
    if !(x >= 0.0 && y >= 0.0 && x < width as f32 && y < height as f32) {
        return None;
    }
    Some(y as u32 * width + x as u32)
}

const TILE: u32 = 16;

/// A tile's per-strategy buffers.
type StrategyTiles = Vec<((u32, u32), TileFilm)>;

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

/// Renders one frame's beauty. `progress` is called with (tiles done, tiles total) as tiles
/// finish.
pub fn render_frame(
    frame: &FrameScene,
    settings: &RenderSettings,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> FrameImage {
    render_frame_with_aovs(frame, None, settings, &[], progress)
}

/// Renders one frame's beauty and `aovs`. `next` is the scene at the frame's next time code, for
/// the motion vectors of a closed shutter (see [`MotionVectors`]; an open one needs none).
pub fn render_frame_with_aovs(
    frame: &FrameScene,
    next: Option<&FrameScene>,
    settings: &RenderSettings,
    aovs: &[Aov],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> FrameImage {
    let [w, h] = frame.camera.resolution();
    let tiles = tiles(w, h);
    let strategy_keys: Vec<(u32, u32)> =
        if settings.strategy_images && settings.integrator == IntegratorKind::Bdpt {
            let n = settings.max_depth + 1;
            (0..=n + 1)
                .flat_map(|s| (1..=n + 1).map(move |t| (s, t)))
                .filter(|&(s, t)| s + t >= 2 && s + t <= settings.max_depth + 2)
                .collect()
        } else {
            Vec::new()
        };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let frame_key = frame_key(frame, settings);
    type TileResult = (
        TileFilm,
        StrategyTiles,
        AovFilm,
        Vec<(u32, crate::aov::LightParts)>,
    );
    let wants_parts = aovs.iter().any(|a| a.light_part().is_some());
    let crypto_ids = CryptoIds::new(frame, aovs);
    let motion = if aovs.contains(&Aov::Motion) {
        MotionVectors::new(frame, next)
    } else {
        MotionVectors::zero()
    };
    let results: Vec<TileResult> = tiles
        .par_iter()
        .map(|&(origin, size)| {
            let mut film = TileFilm::new(origin, size);
            let mut strategies: Vec<((u32, u32), TileFilm)> = strategy_keys
                .iter()
                .map(|&k| (k, TileFilm::new(origin, size)))
                .collect();
            let mut bdpt = bdpt::Bdpt::new(frame, settings);
            if !aovs.is_empty() {
                bdpt = bdpt.keep_first_hit();
            }
            let mut aov_tile = AovFilm::new(aovs, (size.x * size.y) as usize);
            let mut pt_first_hit: path::FirstHitSlot = None;
            let mut part_splats = Vec::new();
            {
                let mut ctx = TileContext {
                    film: &mut film,
                    strategies: if strategy_keys.is_empty() {
                        None
                    } else {
                        Some(&mut strategies)
                    },
                    width: w,
                    height: h,
                    part_splats: wants_parts.then_some(&mut part_splats),
                };
                for y in origin.y..origin.y + size.y {
                    for x in origin.x..origin.x + size.x {
                        let mut sampler = Sampler::for_pixel(x, y, settings.seed, frame_key);
                        for i in 0..settings.spp {
                            sampler.set_sample(i);
                            let pixel = UVec2::new(x, y);
                            let local = ((y - origin.y) * size.x + (x - origin.x)) as usize;
                            let out = match settings.integrator {
                                IntegratorKind::Pt => path::sample(
                                    frame,
                                    settings,
                                    pixel,
                                    &mut sampler,
                                    path::Extras {
                                        first_hit: (!aovs.is_empty()).then_some(&mut pt_first_hit),
                                        parts: wants_parts,
                                    },
                                ),
                                IntegratorKind::Bdpt => {
                                    bdpt.sample(pixel, &mut sampler, &mut ctx, None)
                                }
                            };
                            // The integrator's own camera ray and hit: no second trace for the
                            // AOVs.
                            let first_hit = match settings.integrator {
                                IntegratorKind::Pt => pt_first_hit
                                    .as_ref()
                                    .map(|(cam, isect, bsdf)| (cam, isect.as_ref(), bsdf.as_ref())),
                                IntegratorKind::Bdpt => bdpt.first_hit(),
                            };
                            if let Some((cam, isect, bsdf)) = first_hit {
                                aov_tile.add(
                                    local,
                                    &first_hit_of(frame, &motion, cam, isect, bsdf),
                                    &crypto_ids,
                                );
                            }
                            let finite = out.radiance.is_finite();
                            let v = if finite { out.radiance } else { Rgb::ZERO };
                            ctx.film.add(x, y, v, out.alpha);
                            if wants_parts && finite {
                                let local = (y - origin.y) * size.x + (x - origin.x);
                                aov_tile.add_parts(local as usize, &out.parts);
                            }
                        }
                    }
                }
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, tiles.len());
            (film, strategies, aov_tile, part_splats)
        })
        .collect();
    let mut film = Film::new(w, h, settings.spp);
    let mut strategy_films: Vec<((u32, u32), Film)> = strategy_keys
        .iter()
        .map(|&k| (k, Film::new(w, h, settings.spp)))
        .collect();
    let mut aov_film = AovFilm::new(aovs, (w * h) as usize);
    for (tile, strategies, aov_tile, part_splats) in &results {
        aov_film.add_splats(part_splats);
        film.merge(tile);
        aov_film.paste(aov_tile, tile.origin, tile.size, w);
        for ((_, sf), (_, st)) in strategy_films.iter_mut().zip(strategies) {
            sf.merge(st);
        }
    }
    aov_film.finish(frame, &crypto_ids);
    for (_, sf) in &mut strategy_films {
        sf.counts.clone_from(&film.counts);
    }
    FrameImage {
        film,
        strategies: strategy_films,
        aovs: aov_film,
    }
}
