//! Owen-scrambled Sobol points by hashing (Burley, "Practical Hash-based Owen Scrambling", JCGT
//! 2020).
//!
//! Every 2D draw uses the first two Sobol dimensions (a (0,2)-sequence), with the sample index
//! shuffled by a nested uniform scramble and each coordinate Owen-scrambled, all seeded by a
//! hash of (pixel seed, dimension). Padding dimensions this way keeps each pair well stratified
//! with no correlation between pairs, and needs no tables beyond two 32-entry matrices.

/// Sobol generator matrix of dimension 1 (dimension 0 is the bit reversal): the columns of the
/// primitive polynomial `x + 1` with all initial direction numbers 1.
const SOBOL_DIM1: [u32; 32] = {
    let mut m = [0u32; 32];
    let mut v = 1u32 << 31;
    let mut i = 0;
    while i < 32 {
        m[i] = v;
        v ^= v >> 1;
        i += 1;
    }
    m
};

/// `SOBOL_DIM1` applied to every byte value at every byte position: the matrix-vector product
/// over GF(2) becomes four lookups (the shuffled indices use all 32 bits).
#[cfg(test)]
const SOBOL_DIM1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut v = 0;
        while v < 256 {
            let mut x = 0;
            let mut bit = 0;
            while bit < 8 {
                if v & (1 << bit) != 0 {
                    x ^= SOBOL_DIM1[8 * byte + bit];
                }
                bit += 1;
            }
            t[byte][v] = x;
            v += 1;
        }
        byte += 1;
    }
    t
};

/// `SOBOL_DIM1` in the bit-reversed domain: `REVERSED_DIM1_BYTES` applied to the bytes of `r`
/// gives `sobol(r.reverse_bits(), 1).reverse_bits()`. The scrambles work on reversed values, so
/// staying there saves two bit reversals per coordinate.
const REVERSED_DIM1_BYTES: [[u32; 256]; 4] = {
    let mut t = [[0u32; 256]; 4];
    let mut byte = 0;
    while byte < 4 {
        let mut v = 0;
        while v < 256 {
            let mut x = 0u32;
            let mut bit = 0;
            while bit < 8 {
                if v & (1 << bit) != 0 {
                    x ^= SOBOL_DIM1[31 - (8 * byte + bit)].reverse_bits();
                }
                bit += 1;
            }
            t[byte][v] = x;
            v += 1;
        }
        byte += 1;
    }
    t
};

#[cfg(test)]
fn sobol(index: u32, dim: u32) -> u32 {
    if dim == 0 {
        return index.reverse_bits();
    }
    let b = index.to_le_bytes();
    SOBOL_DIM1_BYTES[0][b[0] as usize]
        ^ SOBOL_DIM1_BYTES[1][b[1] as usize]
        ^ SOBOL_DIM1_BYTES[2][b[2] as usize]
        ^ SOBOL_DIM1_BYTES[3][b[3] as usize]
}

/// `sobol(r.reverse_bits(), 1).reverse_bits()`.
fn reversed_sobol1(r: u32) -> u32 {
    let b = r.to_le_bytes();
    REVERSED_DIM1_BYTES[0][b[0] as usize]
        ^ REVERSED_DIM1_BYTES[1][b[1] as usize]
        ^ REVERSED_DIM1_BYTES[2][b[2] as usize]
        ^ REVERSED_DIM1_BYTES[3][b[3] as usize]
}

/// Laine–Karras style permutation of the bits of `x` (applied to the reversed value it is an
/// Owen scramble), with Burley's improved constants.
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// Nested uniform (Owen) scramble of `x`.
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// A well-mixing 32-bit hash (Wellons' "lowbias32").
pub fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// Combines a seed with a value.
pub fn hash_combine(seed: u32, v: u32) -> u32 {
    hash(
        seed ^ v
            .wrapping_add(0x9e37_79b9)
            .wrapping_add(seed << 6)
            .wrapping_add(seed >> 2),
    )
}

fn to_unit(x: u32) -> f32 {
    // 24 bits so the result is exactly representable and strictly below 1.
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// The three scramble seeds of a 2D draw with seed `seed` (they depend on the pixel and the
/// dimension only, so a pixel's samples can share them: [`super::Sampler`] keeps them).
pub fn seeds_2d(seed: u32) -> [u32; 3] {
    [
        hash_combine(seed, 0xa511_e9b3),
        hash_combine(seed, 0x63d8_3595),
        hash_combine(seed, 0x5e0c_1a27),
    ]
}

/// The two scramble seeds of a 1D draw with seed `seed`.
pub fn seeds_1d(seed: u32) -> [u32; 2] {
    [
        hash_combine(seed, 0x1b87_3593),
        hash_combine(seed, 0x2d35_8dcc),
    ]
}

/// Point `index` of the 2D Owen-scrambled Sobol sequence with scramble `seed`: the index
/// shuffled by an Owen scramble, then each coordinate Owen-scrambled. Written in the reversed
/// domain (`owen_scramble(x) = laine_karras(x.reverse_bits()).reverse_bits()`, and dimension 0
/// of Sobol is itself the reversal); the tests check it against the plain composition.
pub fn sobol_2d(index: u32, seed: u32) -> [f32; 2] {
    sobol_2d_seeded(index, seeds_2d(seed))
}

/// [`sobol_2d`] with its seeds computed ([`seeds_2d`]).
#[inline]
pub fn sobol_2d_seeded(index: u32, seeds: [u32; 3]) -> [f32; 2] {
    sobol_2d_of_reversed(index.reverse_bits(), seeds)
}

/// [`sobol_2d_seeded`] of the index whose bits are `reversed_index` reversed (a sampler keeps
/// its index reversed: every draw starts there).
#[inline]
pub fn sobol_2d_of_reversed(reversed_index: u32, [shuffle, sx, sy]: [u32; 3]) -> [f32; 2] {
    // The shuffled index, reversed.
    let r = laine_karras(reversed_index, shuffle);
    let x = laine_karras(r.reverse_bits(), sx);
    let y = laine_karras(reversed_sobol1(r), sy);
    // Both coordinates reversed in one 64-bit reversal (baseline x86-64 has no bit-reversal
    // instruction: a reversal is a dozen instructions, of either width).
    let both = (u64::from(x) | u64::from(y) << 32).reverse_bits();
    [to_unit((both >> 32) as u32), to_unit(both as u32)]
}

/// Point `index` of a 1D Owen-scrambled sequence with scramble `seed`.
pub fn sobol_1d(index: u32, seed: u32) -> f32 {
    sobol_1d_seeded(index, seeds_1d(seed))
}

/// [`sobol_1d`] with its seeds computed ([`seeds_1d`]).
#[inline]
pub fn sobol_1d_seeded(index: u32, seeds: [u32; 2]) -> f32 {
    sobol_1d_of_reversed(index.reverse_bits(), seeds)
}

/// [`sobol_1d_seeded`] of the index whose bits are `reversed_index` reversed.
#[inline]
pub fn sobol_1d_of_reversed(reversed_index: u32, [shuffle, sx]: [u32; 2]) -> f32 {
    let r = laine_karras(reversed_index, shuffle);
    to_unit(laine_karras(r.reverse_bits(), sx).reverse_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_are_stratified_in_every_elementary_interval() {
        // A (0,2)-sequence puts exactly one of 2^m points in every 2^a x 2^(m-a) box, and Owen
        // scrambling keeps that.
        let m = 8;
        let n = 1u32 << m;
        for seed in [0u32, 7, 12345] {
            let pts: Vec<[f32; 2]> = (0..n).map(|i| sobol_2d(i, seed)).collect();
            for a in 0..=m {
                let (nx, ny) = (1u32 << a, 1u32 << (m - a));
                let mut cells = vec![0u32; n as usize];
                for p in &pts {
                    let cx = (p[0] * nx as f32) as u32;
                    let cy = (p[1] * ny as f32) as u32;
                    cells[(cy * nx + cx) as usize] += 1;
                }
                assert!(cells.iter().all(|&c| c == 1), "seed {seed}, a {a}");
            }
        }
    }

    /// The definitions the reversed-domain code computes.
    fn sobol_2d_plain(index: u32, seed: u32) -> [f32; 2] {
        let shuffled = owen_scramble(index, hash_combine(seed, 0xa511_e9b3));
        let x = owen_scramble(sobol(shuffled, 0), hash_combine(seed, 0x63d8_3595));
        let y = owen_scramble(sobol(shuffled, 1), hash_combine(seed, 0x5e0c_1a27));
        [to_unit(x), to_unit(y)]
    }

    fn sobol_1d_plain(index: u32, seed: u32) -> f32 {
        let shuffled = owen_scramble(index, hash_combine(seed, 0x1b87_3593));
        to_unit(owen_scramble(
            sobol(shuffled, 0),
            hash_combine(seed, 0x2d35_8dcc),
        ))
    }

    #[test]
    fn the_reversed_domain_gives_the_plain_compositions_bits() {
        for seed in [0u32, 1, 0xdead_beef, 987_654_321] {
            for i in (0..4096).chain([0xffff, 0x1234_5678, u32::MAX]) {
                let h = hash(i ^ seed);
                assert_eq!(sobol_2d(i, h), sobol_2d_plain(i, h), "index {i}, seed {h}");
                assert_eq!(sobol_1d(i, h), sobol_1d_plain(i, h), "index {i}, seed {h}");
            }
        }
        for r in [0u32, 1, 0x8000_0000, 0x00ff_00ff, 0xdead_beef, u32::MAX] {
            assert_eq!(
                reversed_sobol1(r),
                sobol(r.reverse_bits(), 1).reverse_bits()
            );
        }
    }

    #[test]
    fn byte_tables_match_the_matrix() {
        for i in [0u32, 1, 2, 3, 255, 256, 12345, 0xdead_beef, u32::MAX] {
            let mut x = 0;
            for (k, col) in SOBOL_DIM1.iter().enumerate() {
                if i & (1 << k) != 0 {
                    x ^= col;
                }
            }
            assert_eq!(sobol(i, 1), x);
        }
    }

    #[test]
    fn values_lie_in_the_unit_interval_and_differ_by_seed() {
        let a = sobol_1d(3, 1);
        let b = sobol_1d(3, 2);
        assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b));
        assert_ne!(a, b);
    }
}
