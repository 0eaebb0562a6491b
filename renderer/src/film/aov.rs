//! Where the AOVs accumulate: an [`AovFilm`] per tile (filled by its camera samples' first
//! hits and light components) and one per image (tiles pasted in tile order, light-tracing
//! splats and the multi-frame pass's estimates of the light components added), with the
//! [`CryptoIds`] that name a frame's ids. What each AOV means and how its samples combine is
//! [`crate::aov`]'s.

use glam::{UVec2, Vec3};

use crate::aov::cryptomatte::{self, Coverage};
use crate::aov::{Aov, AovKind, FirstHit, LightParts, Reduce};
use crate::world::FrameScene;

/// Cryptomatte ids of a frame's instances and materials, hashed once per frame (not per
/// sample). They name the Cryptomatte layers' ids and break ties of the id AOVs' coverage.
#[derive(Clone, Debug, Default)]
pub struct CryptoIds {
    pub instances: Vec<u32>,
    pub materials: Vec<u32>,
}

impl CryptoIds {
    /// The ids of `frame`, or none when no AOV asked for needs them.
    pub fn new(frame: &FrameScene, aovs: &[Aov]) -> Self {
        if !aovs
            .iter()
            .any(|a| matches!(a, Aov::PrimId | Aov::MaterialId) || a.kind() == AovKind::Crypto)
        {
            return Self::default();
        }
        Self {
            instances: frame
                .instances
                .iter()
                .map(|i| cryptomatte::id_bits(&i.path))
                .collect(),
            materials: frame
                .scene
                .desc
                .materials
                .iter()
                .map(|m| cryptomatte::id_bits(&m.path))
                .collect(),
        }
    }
}

/// Per-pixel AOV accumulation for one tile or one image.
#[derive(Clone, Debug)]
pub struct AovFilm {
    pub aovs: Vec<Aov>,
    /// Per AOV, per pixel: the sum (averaged AOVs) or the nearest value (depth).
    pub values: Vec<Vec<[f32; 3]>>,
    /// Per AOV: the ids each pixel's samples saw, with their counts (the id and Cryptomatte
    /// AOVs; empty for the others). Cryptomatte counts hashes, the id AOVs indices.
    pub coverage: Vec<Coverage>,
    /// Per AOV: the names a Cryptomatte AOV's manifest lists.
    pub names: Vec<Vec<String>>,
    /// Per AOV: for an id AOV, the Cryptomatte id of each index, which breaks coverage ties the
    /// way Cryptomatte ranks them (empty: ties go to the lower index).
    pub tie_keys: Vec<Vec<u32>>,
    /// Per pixel: the light-tracing splats of the light components (whole image only).
    pub splats: Vec<LightParts>,
    /// Per pixel: light components of camera samples that arrive already divided by what
    /// produced them (the multi-frame pass's; scaled as the beauty's by
    /// [`AovFilm::scale_received`]).
    pub estimates: Vec<LightParts>,
    /// Per pixel: light components of light traced onto the lens from other frames' light
    /// subpaths (the multi-frame pass's), added as they are.
    pub traced: Vec<LightParts>,
    pub counts: Vec<u32>,
}

impl AovFilm {
    pub fn new(aovs: &[Aov], pixels: usize) -> Self {
        Self {
            aovs: aovs.to_vec(),
            values: aovs
                .iter()
                .map(|a| match a.reduce() {
                    Reduce::Mean => vec![[0.0; 3]; pixels],
                    Reduce::Nearest => vec![[f32::INFINITY; 3]; pixels],
                    Reduce::Majority | Reduce::Coverage => Vec::new(),
                })
                .collect(),
            coverage: aovs
                .iter()
                .map(|a| match a.reduce() {
                    Reduce::Majority | Reduce::Coverage => Coverage::new(pixels),
                    Reduce::Mean | Reduce::Nearest => Coverage::default(),
                })
                .collect(),
            names: vec![Vec::new(); aovs.len()],
            tie_keys: vec![Vec::new(); aovs.len()],
            splats: Vec::new(),
            estimates: Vec::new(),
            traced: Vec::new(),
            counts: vec![0; pixels],
        }
    }

    /// True when any light component is asked for.
    pub fn wants_light_parts(&self) -> bool {
        self.aovs.iter().any(|a| a.light_part().is_some())
    }

    /// Adds a sample's first hit to pixel `i`.
    pub fn add(&mut self, i: usize, hit: &FirstHit, ids: &CryptoIds) {
        for (k, aov) in self.aovs.iter().enumerate() {
            match aov.reduce() {
                Reduce::Coverage => {
                    let table = match aov {
                        Aov::CryptoObject => &ids.instances,
                        _ => &ids.materials,
                    };
                    if let Some(&id) = hit.id(*aov).and_then(|j| table.get(j as usize)) {
                        self.coverage[k].add(i, id);
                    }
                }
                Reduce::Majority => {
                    if let Some(id) = hit.id(*aov) {
                        self.coverage[k].add(i, id);
                    }
                }
                Reduce::Nearest => {
                    let slot = &mut self.values[k][i];
                    let v = hit.value(*aov);
                    for c in 0..3 {
                        slot[c] = slot[c].min(v[c]);
                    }
                }
                Reduce::Mean => {
                    let slot = &mut self.values[k][i];
                    for (s, v) in slot.iter_mut().zip(hit.value(*aov)) {
                        *s += if v.is_finite() { v } else { 0.0 };
                    }
                }
            }
        }
        self.counts[i] += 1;
    }

    /// Adds a camera sample's light components to pixel `i` (after [`AovFilm::add`] of the
    /// same sample's first hit).
    pub fn add_parts(&mut self, i: usize, parts: &LightParts) {
        for (k, aov) in self.aovs.iter().enumerate() {
            if let Some(p) = aov.light_part() {
                let v = parts.0[p];
                for c in 0..3 {
                    self.values[k][i][c] += v[c];
                }
            }
        }
    }

    /// Adds light-tracing splats of the light components, `(pixel, parts)` (whole image).
    pub fn add_splats(&mut self, splats: &[(u32, LightParts)]) {
        add_parts_to(&mut self.splats, self.counts.len(), splats);
    }

    /// Adds camera samples' light components already divided by what produced them,
    /// `(pixel, parts)`.
    pub fn add_estimates(&mut self, estimates: &[(u32, LightParts)]) {
        add_parts_to(&mut self.estimates, self.counts.len(), estimates);
    }

    /// Adds the light components of light traced onto the lens from other frames' light
    /// subpaths, `(pixel, parts)`, as they are.
    pub fn add_traced(&mut self, traced: &[(u32, LightParts)]) {
        add_parts_to(&mut self.traced, self.counts.len(), traced);
    }

    /// Scales each pixel's received light components by `scale`, as the beauty's
    /// ([`super::Film::received_scale`]).
    pub fn scale_received(&mut self, scale: &[f32]) {
        for (e, &s) in self.estimates.iter_mut().zip(scale) {
            *e = e.scaled(s);
        }
    }

    /// Pastes `tile`, whose pixels are the `size` block at `origin` of this `width`-wide image.
    pub fn paste(&mut self, tile: &AovFilm, origin: UVec2, size: UVec2, width: u32) {
        for ty in 0..size.y {
            for tx in 0..size.x {
                let src = (ty * size.x + tx) as usize;
                let dst = ((origin.y + ty) * width + origin.x + tx) as usize;
                for k in 0..self.aovs.len() {
                    match self.aovs[k].reduce() {
                        Reduce::Majority | Reduce::Coverage => {
                            self.coverage[k].pixels[dst].clone_from(&tile.coverage[k].pixels[src])
                        }
                        Reduce::Mean | Reduce::Nearest => self.values[k][dst] = tile.values[k][src],
                    }
                }
                self.counts[dst] = tile.counts[src];
            }
        }
    }

    /// Names what the image's ids mean, once every tile is in: the Cryptomatte manifests (every
    /// prim and material `frame` can show) and the id AOVs' tie keys.
    pub fn finish(&mut self, frame: &FrameScene, ids: &CryptoIds) {
        for (k, aov) in self.aovs.iter().enumerate() {
            match aov {
                Aov::CryptoObject => {
                    let mut n: Vec<String> =
                        frame.instances.iter().map(|i| i.path.clone()).collect();
                    n.sort();
                    n.dedup();
                    self.names[k] = n;
                }
                Aov::CryptoMaterial => {
                    self.names[k] = frame
                        .scene
                        .desc
                        .materials
                        .iter()
                        .map(|m| m.path.clone())
                        .collect();
                }
                Aov::PrimId => self.tie_keys[k].clone_from(&ids.instances),
                Aov::MaterialId => self.tie_keys[k].clone_from(&ids.materials),
                _ => {}
            }
        }
    }

    /// The pixel value of AOV number `k` at pixel `i`.
    pub fn pixel(&self, k: usize, i: usize) -> [f32; 3] {
        let aov = self.aovs[k];
        match aov.reduce() {
            Reduce::Majority => {
                let id = self.coverage[k].dominant(i, &self.tie_keys[k]);
                return [id.map_or(-1.0, |id| id as f32), 0.0, 0.0];
            }
            Reduce::Nearest => return self.values[k][i],
            Reduce::Coverage => return [0.0; 3],
            Reduce::Mean => {}
        }
        let n = self.counts[i].max(1) as f32;
        let mut out = self.values[k][i].map(|x| x / n);
        if let (Some(p), Some(s)) = (aov.light_part(), self.splats.get(i)) {
            // Splats are normalised by the samples per pixel, like the beauty's.
            for (o, v) in out.iter_mut().zip(s.0[p].to_array()) {
                *o += v / n;
            }
        }
        for added in [&self.estimates, &self.traced] {
            if let (Some(p), Some(e)) = (aov.light_part(), added.get(i)) {
                for (o, v) in out.iter_mut().zip(e.0[p].to_array()) {
                    *o += v;
                }
            }
        }
        if matches!(aov, Aov::N | Aov::Neye) {
            let len = Vec3::from(out).length();
            if len > 0.0 {
                out = out.map(|x| x / len);
            }
        }
        out
    }
}

/// Adds `(pixel, parts)` to `buffer`, made for `pixels` pixels when it is still empty.
fn add_parts_to(buffer: &mut Vec<LightParts>, pixels: usize, add: &[(u32, LightParts)]) {
    if add.is_empty() {
        return;
    }
    if buffer.is_empty() {
        *buffer = vec![LightParts::default(); pixels];
    }
    for (i, p) in add {
        let s = &mut buffer[*i as usize];
        for c in 0..4 {
            s.0[c] += p.0[c];
        }
    }
}
