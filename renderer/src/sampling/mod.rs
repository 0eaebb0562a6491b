//! Sampling: the deterministic per-pixel sampler and the warps from the unit square.
//!
//! [`Sampler`] draws dimension after dimension of an Owen-scrambled Sobol sequence seeded by the
//! pixel (and optionally the frame), so sample `i` of pixel `(x, y)` is the same number whatever
//! the thread, tile or chunk that computes it. [`warp`] maps unit-square points to disks, cones,
//! hemispheres, spheres and triangles, each with its pdf.

pub mod sobol;
pub mod warp;

use glam::Vec2;

/// Dimensions whose scramble seeds a [`Sampler`] keeps between the samples of its pixel
/// (deeper ones are hashed at each draw, with the same result).
const CACHED_DIMENSIONS: usize = 128;

/// The random numbers of one camera sample: pixel, sample index and a running dimension.
///
/// The scramble seeds depend on the pixel and the dimension only: a sampler made once per pixel
/// ([`Sampler::for_pixel`]) and moved from sample to sample ([`Sampler::set_sample`]) hashes
/// them once per pixel instead of once per draw. The numbers are the same either way.
#[derive(Clone, Debug)]
pub struct Sampler {
    seed: u32,
    /// The sample index, bits reversed (where every draw starts).
    reversed_index: u32,
    dim: u32,
    /// Per dimension: the seeds of its 2D and of its 1D draw, valid where `known_2d` /
    /// `known_1d` has the dimension's bit.
    seeds_2d: Box<[[u32; 3]; CACHED_DIMENSIONS]>,
    seeds_1d: Box<[[u32; 2]; CACHED_DIMENSIONS]>,
    known_2d: u128,
    known_1d: u128,
}

impl Sampler {
    /// The sampler of sample `index` of pixel `(x, y)`. `frame_key` is mixed into the seed: pass
    /// the frame number for independent noise per frame, or a constant for noise that stays put.
    pub fn new(x: u32, y: u32, index: u32, seed: u32, frame_key: u32) -> Self {
        let mut s = Self::for_pixel(x, y, seed, frame_key);
        s.set_sample(index);
        s
    }

    /// The sampler of pixel `(x, y)` at sample 0; [`Sampler::set_sample`] moves it on.
    pub fn for_pixel(x: u32, y: u32, seed: u32, frame_key: u32) -> Self {
        let s = sobol::hash_combine(
            sobol::hash_combine(sobol::hash_combine(seed, x), y),
            frame_key,
        );
        Self {
            seed: s,
            reversed_index: 0,
            dim: 0,
            seeds_2d: Box::new([[0; 3]; CACHED_DIMENSIONS]),
            seeds_1d: Box::new([[0; 2]; CACHED_DIMENSIONS]),
            known_2d: 0,
            known_1d: 0,
        }
    }

    /// Moves this sampler to pixel `(x, y)` at sample 0, as [`Sampler::for_pixel`] would make
    /// it, keeping its buffers (a tile's pixels then allocate nothing).
    pub fn move_to_pixel(&mut self, x: u32, y: u32, seed: u32, frame_key: u32) {
        self.seed = sobol::hash_combine(
            sobol::hash_combine(sobol::hash_combine(seed, x), y),
            frame_key,
        );
        self.reversed_index = 0;
        self.dim = 0;
        self.known_2d = 0;
        self.known_1d = 0;
    }

    /// Starts sample `index` of the same pixel (at dimension 0).
    pub fn set_sample(&mut self, index: u32) {
        self.reversed_index = index.reverse_bits();
        self.dim = 0;
    }

    /// Starts dimension numbering at `dim` (so separate parts of a sample use separate
    /// dimensions however many the previous part consumed).
    pub fn start_dimension(&mut self, dim: u32) {
        self.dim = dim;
    }

    /// Skips a 1D draw whose value nobody would look at (the next draw is the one it would
    /// have been anyway).
    pub fn skip_1d(&mut self) {
        self.dim += 1;
    }

    pub fn next_1d(&mut self) -> f32 {
        let d = self.dim as usize;
        self.dim += 1;
        let seeds = if d < CACHED_DIMENSIONS {
            if self.known_1d & (1 << d) == 0 {
                self.seeds_1d[d] = sobol::seeds_1d(sobol::hash_combine(self.seed, d as u32));
                self.known_1d |= 1 << d;
            }
            self.seeds_1d[d]
        } else {
            sobol::seeds_1d(sobol::hash_combine(self.seed, d as u32))
        };
        sobol::sobol_1d_of_reversed(self.reversed_index, seeds)
    }

    pub fn next_2d(&mut self) -> Vec2 {
        let d = self.dim as usize;
        self.dim += 1;
        let seeds = if d < CACHED_DIMENSIONS {
            if self.known_2d & (1 << d) == 0 {
                self.seeds_2d[d] = sobol::seeds_2d(sobol::hash_combine(self.seed, d as u32));
                self.known_2d |= 1 << d;
            }
            self.seeds_2d[d]
        } else {
            sobol::seeds_2d(sobol::hash_combine(self.seed, d as u32))
        };
        Vec2::from(sobol::sobol_2d_of_reversed(self.reversed_index, seeds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixels_sampler_moved_from_sample_to_sample_draws_what_fresh_ones_do() {
        let mut kept = Sampler::for_pixel(3, 7, 11, 13);
        for i in [0u32, 1, 2, 5, 1000, 3] {
            kept.set_sample(i);
            let mut fresh = Sampler::new(3, 7, i, 11, 13);
            // Mixed 1D and 2D draws, past the cached dimensions too.
            for d in [0u32, 1, 2, 9, 64, 127, 128, 300] {
                kept.start_dimension(d);
                fresh.start_dimension(d);
                assert_eq!(kept.next_2d(), fresh.next_2d());
                assert_eq!(kept.next_1d(), fresh.next_1d());
                // The definition: dimension d's seed is the pixel's seed hashed with d.
                kept.start_dimension(d);
                let seed = sobol::hash_combine(fresh.seed, d);
                assert_eq!(kept.next_1d(), sobol::sobol_1d(i, seed));
                let next = sobol::hash_combine(fresh.seed, d + 1);
                assert_eq!(kept.next_2d(), Vec2::from(sobol::sobol_2d(i, next)));
            }
        }
    }

    #[test]
    fn a_sampler_moved_to_another_pixel_draws_what_a_fresh_one_does() {
        // Seeds of the first pixel's dimensions must not survive the move.
        let mut moved = Sampler::for_pixel(3, 7, 11, 13);
        for d in 0..200 {
            moved.start_dimension(d);
            moved.next_2d();
            moved.next_1d();
        }
        for (x, y, key) in [(4u32, 7u32, 13u32), (3, 7, 14), (0, 0, 13)] {
            moved.move_to_pixel(x, y, 11, key);
            let mut fresh = Sampler::for_pixel(x, y, 11, key);
            for i in [0u32, 3] {
                moved.set_sample(i);
                fresh.set_sample(i);
                for d in [0u32, 1, 5, 127, 128, 150] {
                    moved.start_dimension(d);
                    fresh.start_dimension(d);
                    assert_eq!(moved.next_2d(), fresh.next_2d());
                    assert_eq!(moved.next_1d(), fresh.next_1d());
                }
            }
        }
    }
}
