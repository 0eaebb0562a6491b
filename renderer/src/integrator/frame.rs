//! The frame-by-frame driver: one frame's beauty and AOVs, tile by tile.
//!
//! [`FrameJob`] holds what every tile shares (the frame, the AOVs asked for and what they need,
//! the sampler's frame key); [`FrameJob::render_tile`] renders one tile into its own buffers
//! (a [`Tile`]) with a per-tile [`Tracer`]; [`FrameJob::assemble`] merges the tiles into the
//! [`FrameImage`] in tile order ([`FrameImage::merge_tile`], as the multi-frame pass does), so
//! the image does not depend on which thread rendered what.

use glam::UVec2;
use rayon::prelude::*;

use super::{IntegratorKind, RenderSettings, SampleOutput, bdpt, frame_key, path, tiles};
use crate::aov::{Aov, MotionVectors, first_hit_of};
use crate::film::{CryptoIds, FrameImage, Tile};
use crate::geometry::Rgb;
use crate::sampling::Sampler;
use crate::world::FrameScene;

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
    let job = FrameJob::new(frame, next, settings, aovs);
    let [w, h] = frame.camera.resolution();
    let tiles = tiles(w, h);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Tile> = tiles
        .par_iter()
        .map(|&(origin, size)| {
            let out = job.render_tile(origin, size);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, tiles.len());
            out
        })
        .collect();
    job.assemble(&results)
}

/// What every tile of a frame shares.
struct FrameJob<'f> {
    frame: &'f FrameScene<'f>,
    settings: &'f RenderSettings,
    aovs: &'f [Aov],
    /// The BDPT strategies kept as images of their own (empty unless asked for).
    strategy_keys: Vec<(u32, u32)>,
    /// True when a light-component AOV is asked for.
    wants_parts: bool,
    crypto_ids: CryptoIds,
    motion: MotionVectors<'f>,
    frame_key: u32,
}

/// The integrator of one tile, with its reused buffers.
enum Tracer<'f> {
    Pt {
        /// The last sample's camera ray and first hit, kept when AOVs are asked for.
        first_hit: Option<path::FirstHitSlot<'f>>,
    },
    Bdpt(bdpt::Bdpt<'f>),
}

impl<'f> FrameJob<'f> {
    fn new(
        frame: &'f FrameScene<'f>,
        next: Option<&'f FrameScene<'f>>,
        settings: &'f RenderSettings,
        aovs: &'f [Aov],
    ) -> Self {
        let strategy_keys =
            if settings.strategy_images && settings.integrator == IntegratorKind::Bdpt {
                let n = settings.max_depth + 1;
                (0..=n + 1)
                    .flat_map(|s| (1..=n + 1).map(move |t| (s, t)))
                    .filter(|&(s, t)| s + t >= 2 && s + t <= settings.max_depth + 2)
                    .collect()
            } else {
                Vec::new()
            };
        Self {
            frame,
            settings,
            aovs,
            strategy_keys,
            wants_parts: aovs.iter().any(|a| a.light_part().is_some()),
            crypto_ids: CryptoIds::new(frame, aovs),
            motion: if aovs.contains(&Aov::Motion) {
                MotionVectors::new(frame, next)
            } else {
                MotionVectors::zero()
            },
            frame_key: frame_key(frame, settings),
        }
    }

    fn tracer(&self) -> Tracer<'f> {
        match self.settings.integrator {
            IntegratorKind::Pt => Tracer::Pt {
                first_hit: (!self.aovs.is_empty()).then_some(None),
            },
            IntegratorKind::Bdpt => {
                let b = bdpt::Bdpt::new(self.frame, self.settings);
                Tracer::Bdpt(if self.aovs.is_empty() {
                    b
                } else {
                    b.keep_first_hit()
                })
            }
        }
    }

    /// Renders the `size` tile at `origin`.
    fn render_tile(&self, origin: UVec2, size: UVec2) -> Tile {
        let mut tile = Tile::new(
            origin,
            size,
            self.frame.camera.resolution(),
            self.aovs,
            &self.strategy_keys,
            self.wants_parts,
        );
        let mut tracer = self.tracer();
        let mut sampler = Sampler::for_pixel(origin.x, origin.y, self.settings.seed, 0);
        for y in origin.y..origin.y + size.y {
            for x in origin.x..origin.x + size.x {
                let pixel = UVec2::new(x, y);
                let local = ((y - origin.y) * size.x + (x - origin.x)) as usize;
                sampler.move_to_pixel(x, y, self.settings.seed, self.frame_key);
                for i in 0..self.settings.spp {
                    sampler.set_sample(i);
                    let sample = self.sample(&mut tracer, pixel, &mut sampler, &mut tile);
                    // The integrator's own camera ray and hit: no second trace for the AOVs.
                    if let Some((cam, isect, bsdf)) = tracer.first_hit() {
                        let hit = first_hit_of(self.frame, &self.motion, cam, isect, bsdf);
                        tile.aovs.add(local, &hit, &self.crypto_ids);
                    }
                    let finite = sample.radiance.is_finite();
                    let v = if finite { sample.radiance } else { Rgb::ZERO };
                    tile.film.add(x, y, v, sample.alpha);
                    if self.wants_parts && finite {
                        tile.aovs.add_parts(local, &sample.parts);
                    }
                }
            }
        }
        tile
    }

    /// One camera sample of `pixel` by `tracer`.
    fn sample(
        &self,
        tracer: &mut Tracer<'f>,
        pixel: UVec2,
        sampler: &mut Sampler,
        tile: &mut Tile,
    ) -> SampleOutput {
        match tracer {
            Tracer::Pt { first_hit } => path::sample(
                self.frame,
                self.settings,
                pixel,
                sampler,
                path::Extras {
                    first_hit: first_hit.as_mut(),
                    parts: self.wants_parts,
                },
            ),
            Tracer::Bdpt(b) => b.sample(pixel, sampler, tile, None),
        }
    }

    /// The image from its tiles, merged in tile order.
    fn assemble(&self, tiles: &[Tile]) -> FrameImage {
        let [w, h] = self.frame.camera.resolution();
        let mut image = FrameImage::new(w, h, self.settings.spp, self.aovs, &self.strategy_keys);
        image.merge_tiles(tiles);
        image.finish(self.frame, &self.crypto_ids);
        image
    }
}

impl<'f> Tracer<'f> {
    /// The last sample's camera ray, first hit and BSDF there, when kept for the AOVs.
    fn first_hit(
        &self,
    ) -> Option<(
        &crate::camera::CameraRay,
        Option<&crate::world::Intersection<'f>>,
        Option<&crate::material::Bsdf>,
    )> {
        match self {
            Tracer::Pt { first_hit } => first_hit
                .as_ref()?
                .as_ref()
                .map(|(cam, isect, bsdf)| (cam, isect.as_ref(), bsdf.as_ref())),
            Tracer::Bdpt(b) => b.first_hit(),
        }
    }
}
