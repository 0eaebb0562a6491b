//! Cryptomatte (Friedman and Jones, Psyop, 2015; specification 1.2): per-pixel ranked
//! (id, coverage) pairs for objects and materials, so a compositor can pull a matte of any
//! object by name with correct anti-aliased edges.
//!
//! Ids are MurmurHash3_x86_32 of the full prim path, turned into a float by keeping the bits and
//! flipping one exponent bit when the exponent would make it a denormal, infinity or NaN.
//! Coverage is each id's share of the pixel's camera samples (the box pixel filter); ids are
//! never averaged, only counted.

use std::collections::BTreeMap;

/// MurmurHash3, x86 32-bit variant, seed 0 (Appleby).
pub fn murmur3_32(data: &[u8]) -> u32 {
    const C1: u32 = 0xcc9e_2d51;
    const C2: u32 = 0x1b87_3593;
    let mut h: u32 = 0;
    let mut chunks = data.chunks_exact(4);
    for c in &mut chunks {
        let mut k = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        k = k.wrapping_mul(C1).rotate_left(15).wrapping_mul(C2);
        h ^= k;
        h = h.rotate_left(13).wrapping_mul(5).wrapping_add(0xe654_6b64);
    }
    let tail = chunks.remainder();
    if !tail.is_empty() {
        let mut k = 0u32;
        for (i, b) in tail.iter().enumerate() {
            k |= (*b as u32) << (8 * i);
        }
        k = k.wrapping_mul(C1).rotate_left(15).wrapping_mul(C2);
        h ^= k;
    }
    h ^= data.len() as u32;
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    h
}

/// The Cryptomatte id of a name: its hash with the exponent kept away from 0 and 255.
pub fn id_bits(name: &str) -> u32 {
    let h = murmur3_32(name.as_bytes());
    let exponent = (h >> 23) & 0xff;
    if exponent == 0 || exponent == 255 {
        h ^ (1 << 23)
    } else {
        h
    }
}

/// The id as the float stored in the file.
pub fn id_float(name: &str) -> f32 {
    f32::from_bits(id_bits(name))
}

/// The metadata key of a Cryptomatte layer: the first 7 hex digits of its name's hash.
pub fn layer_key(layer: &str) -> String {
    format!("{:08x}", murmur3_32(layer.as_bytes()))[..7].to_string()
}

/// The manifest: every name with its id as 8 hex digits, as JSON.
pub fn manifest<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    let map: BTreeMap<&str, String> = names
        .into_iter()
        .map(|n| (n, format!("{:08x}", id_bits(n))))
        .collect();
    serde_json::to_string(&map).unwrap_or_else(|_| "{}".into())
}

/// Per pixel: how many of its samples saw each id.
#[derive(Clone, Debug, Default)]
pub struct Coverage {
    /// (id bits, sample count), few per pixel.
    pub pixels: Vec<Vec<(u32, u32)>>,
}

impl Coverage {
    pub fn new(pixels: usize) -> Self {
        Self {
            pixels: vec![Vec::new(); pixels],
        }
    }

    pub fn add(&mut self, i: usize, id: u32) {
        let p = &mut self.pixels[i];
        match p.iter_mut().find(|(k, _)| *k == id) {
            Some((_, n)) => *n += 1,
            None => p.push((id, 1)),
        }
    }

    /// The `ranks` largest (id, coverage) pairs of pixel `i` out of `samples` samples, by
    /// decreasing coverage (ties by id, so files are reproducible); missing ranks are (0, 0).
    pub fn ranked(&self, i: usize, samples: u32, ranks: usize) -> Vec<(f32, f32)> {
        let mut p = self.pixels[i].clone();
        p.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let n = samples.max(1) as f32;
        (0..ranks)
            .map(|r| {
                p.get(r)
                    .map_or((0.0, 0.0), |&(id, c)| (f32::from_bits(id), c as f32 / n))
            })
            .collect()
    }

    /// The id seen by most samples of pixel `i`, ties going to the lower `tie_keys[id]` (the
    /// Cryptomatte hash of an index, so ties fall as [`Coverage::ranked`] orders them; the id
    /// itself where `tie_keys` has no entry), then to the lower id. `None` where none was seen.
    pub fn dominant(&self, i: usize, tie_keys: &[u32]) -> Option<u32> {
        let key = |id: u32| tie_keys.get(id as usize).copied().unwrap_or(id);
        self.pixels[i]
            .iter()
            .min_by(|a, b| {
                b.1.cmp(&a.1)
                    .then(key(a.0).cmp(&key(b.0)))
                    .then(a.0.cmp(&b.0))
            })
            .map(|&(id, _)| id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn murmur3_matches_reference_values() {
        assert_eq!(murmur3_32(b""), 0);
        assert_eq!(murmur3_32(b"hello"), 0x248b_fa47);
        assert_eq!(
            murmur3_32(b"The quick brown fox jumps over the lazy dog"),
            0x2e4f_f723
        );
    }

    #[test]
    fn ids_are_never_denormal_infinite_or_nan() {
        for i in 0..10_000 {
            let f = id_float(&format!("/World/obj{i}"));
            assert!(f.is_finite() && (f == 0.0 || f.is_normal()), "{f}");
        }
    }

    #[test]
    fn coverage_ranks_by_count() {
        let mut c = Coverage::new(1);
        for id in [5, 7, 7, 7, 5, 9] {
            c.add(0, id);
        }
        let r = c.ranked(0, 8, 4);
        assert_eq!(r[0], (f32::from_bits(7), 3.0 / 8.0));
        assert_eq!(r[1], (f32::from_bits(5), 2.0 / 8.0));
        assert_eq!(r[2], (f32::from_bits(9), 1.0 / 8.0));
        assert_eq!(r[3], (0.0, 0.0));
        assert_eq!(c.dominant(0, &[]), Some(7));
    }

    #[test]
    fn dominant_breaks_ties_as_the_ranks_do() {
        let mut c = Coverage::new(2);
        for id in [2, 1, 1, 2] {
            c.add(0, id);
        }
        // Index 2's Cryptomatte id is the lower: it ranks first, and it is the pixel's id.
        let keys = [0, 90, 40];
        assert_eq!(c.dominant(0, &keys), Some(2));
        assert_eq!(c.dominant(0, &[]), Some(1));
        assert_eq!(c.dominant(1, &keys), None);
    }
}
