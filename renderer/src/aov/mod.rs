//! Arbitrary output variables: the per-pixel data compositors ask for besides the beauty.
//!
//! [`Aov`] is the closed set Reel renders. Each camera sample's first hit is examined once
//! ([`first_hit`]) and its values accumulate in an [`AovFilm`]: albedo, normal, position, motion
//! and emission are averaged over the pixel's samples (background samples count as zero, like
//! the beauty's alpha); depth and the ids come from the pixel's first sample only, because an
//! average of two depths or two ids is a value that exists nowhere in the scene.

pub mod cryptomatte;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::camera::CameraRay;
use crate::geometry::Rgb;
use crate::world::{FrameScene, Intersection};

/// An AOV Reel can render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Aov {
    /// Reflectance of the first surface (diffuse plus specular at normal incidence).
    Albedo,
    /// Shading normal of the first surface, world space.
    N,
    /// Position of the first surface, world space, metres.
    P,
    /// Distance from the camera along its view axis, metres (∞ where nothing was hit).
    Z,
    /// Screen-space motion to the next frame, pixels (x right, y down).
    Motion,
    /// Index of the prim (instance) hit first, as a float; −1 where nothing was hit.
    PrimId,
    /// Index of the material hit first, as a float; −1 where none.
    MaterialId,
    /// Radiance emitted by the first surface or light seen.
    Emission,
    /// Light reflected once, by the first surface's diffuse lobe.
    DiffuseDirect,
    /// Light reflected more than once, leaving the first surface by its diffuse lobe.
    DiffuseIndirect,
    /// Light reflected once, by the first surface's specular and clearcoat lobes.
    SpecularDirect,
    /// Light reflected more than once, leaving the first surface by its specular lobes.
    SpecularIndirect,
    /// Cryptomatte of the prims (instances) seen, by full prim path.
    CryptoObject,
    /// Cryptomatte of the materials seen, by material prim path.
    CryptoMaterial,
}

/// How an AOV is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AovKind {
    /// Three colour channels `<name>.R/G/B`, half floats by default.
    Color,
    /// Three data channels `<name>.X/Y/Z`, floats.
    Vector,
    /// Two data channels `<name>.X/Y`, floats.
    Vector2,
    /// One float channel, named after the AOV.
    Scalar,
    /// Cryptomatte rank pairs: `<name>00.R/G/B/A`, `<name>01.R/G/B/A`, … (float).
    Crypto,
}

impl Aov {
    pub const ALL: [Aov; 14] = [
        Aov::Albedo,
        Aov::N,
        Aov::P,
        Aov::Z,
        Aov::Motion,
        Aov::PrimId,
        Aov::MaterialId,
        Aov::Emission,
        Aov::DiffuseDirect,
        Aov::DiffuseIndirect,
        Aov::SpecularDirect,
        Aov::SpecularIndirect,
        Aov::CryptoObject,
        Aov::CryptoMaterial,
    ];

    /// The name on the command line and the default layer name in the EXR.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::N => "N",
            Aov::P => "P",
            Aov::Z => "Z",
            Aov::Motion => "motion",
            Aov::PrimId => "primId",
            Aov::MaterialId => "materialId",
            Aov::Emission => "emission",
            Aov::DiffuseDirect => "diffuse_direct",
            Aov::DiffuseIndirect => "diffuse_indirect",
            Aov::SpecularDirect => "specular_direct",
            Aov::SpecularIndirect => "specular_indirect",
            Aov::CryptoObject => "CryptoObject",
            Aov::CryptoMaterial => "CryptoMaterial",
        }
    }

    pub fn from_name(name: &str) -> Option<Aov> {
        Aov::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The valid names, for error messages.
    pub fn names() -> String {
        Aov::ALL.map(Aov::name).join(", ")
    }

    pub fn kind(self) -> AovKind {
        match self {
            Aov::Albedo
            | Aov::Emission
            | Aov::DiffuseDirect
            | Aov::DiffuseIndirect
            | Aov::SpecularDirect
            | Aov::SpecularIndirect => AovKind::Color,
            Aov::N | Aov::P => AovKind::Vector,
            Aov::Motion => AovKind::Vector2,
            Aov::Z | Aov::PrimId | Aov::MaterialId => AovKind::Scalar,
            Aov::CryptoObject | Aov::CryptoMaterial => AovKind::Crypto,
        }
    }

    /// For the light components: their index in [`LightParts`].
    pub fn light_part(self) -> Option<usize> {
        match self {
            Aov::DiffuseDirect => Some(0),
            Aov::DiffuseIndirect => Some(1),
            Aov::SpecularDirect => Some(2),
            Aov::SpecularIndirect => Some(3),
            _ => None,
        }
    }

    /// True for the AOVs taken from a pixel's first sample instead of averaged.
    pub fn first_sample_only(self) -> bool {
        matches!(self, Aov::Z | Aov::PrimId | Aov::MaterialId)
    }
}

/// A sample's radiance split by the first surface's lobe and by the number of scattering events
/// (one: direct; more: indirect): diffuse direct, diffuse indirect, specular direct, specular
/// indirect. With the first hit's emission they add up to the beauty.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightParts(pub [Rgb; 4]);

impl LightParts {
    /// Adds `v`, which scattered `bounces` times, `share` of it (per channel) through the first
    /// surface's diffuse lobe.
    pub fn add(&mut self, bounces: u32, share: Rgb, v: Rgb) {
        if bounces == 0 || !v.is_finite() {
            return;
        }
        let i = if bounces == 1 { 0 } else { 1 };
        let d = v * share;
        self.0[i] += d;
        self.0[i + 2] += v - d;
    }
}

/// What one camera sample's first hit contributes to the AOVs.
#[derive(Clone, Copy, Debug)]
pub struct FirstHit {
    pub albedo: Rgb,
    pub n: Vec3,
    pub p: Vec3,
    pub z: f32,
    pub motion: Vec2,
    pub prim_id: f32,
    pub material_id: f32,
    pub emission: Rgb,
    /// The instance (index into the frame's instances) and material hit, for Cryptomatte.
    pub instance: Option<u32>,
    pub material: Option<u32>,
}

impl FirstHit {
    const MISS: FirstHit = FirstHit {
        albedo: Rgb::ZERO,
        n: Vec3::ZERO,
        p: Vec3::ZERO,
        z: f32::INFINITY,
        motion: Vec2::ZERO,
        prim_id: -1.0,
        material_id: -1.0,
        emission: Rgb::ZERO,
        instance: None,
        material: None,
    };

    /// The sample's value for `aov`, as up to three floats.
    pub fn value(&self, aov: Aov) -> [f32; 3] {
        match aov {
            Aov::Albedo => self.albedo.to_array(),
            Aov::N => self.n.to_array(),
            Aov::P => self.p.to_array(),
            Aov::Z => [self.z, 0.0, 0.0],
            Aov::Motion => [self.motion.x, self.motion.y, 0.0],
            Aov::PrimId => [self.prim_id, 0.0, 0.0],
            Aov::MaterialId => [self.material_id, 0.0, 0.0],
            Aov::Emission => self.emission.to_array(),
            _ => [0.0; 3],
        }
    }
}

/// The first-hit data of a camera ray. `next` is the following frame's scene, for motion
/// vectors (`None` on the last frame: zero motion).
pub fn first_hit(
    frame: &FrameScene,
    next: Option<&FrameScene>,
    cam: &CameraRay,
    raster: Vec2,
) -> FirstHit {
    let Some(isect) = frame.intersect(&cam.ray) else {
        let mut miss = FirstHit::MISS;
        miss.emission = frame.escaped(cam.ray.dir.normalize());
        return miss;
    };
    let depth = |p: Vec3| (p - cam.lens).dot(cam.forward);
    match isect {
        Intersection::Light { light, p, n, .. } => FirstHit {
            p,
            n,
            z: depth(p),
            emission: frame.lights[light as usize].radiance_at(
                n,
                -cam.ray.dir.normalize(),
                Vec2::ZERO,
            ),
            ..FirstHit::MISS
        },
        Intersection::Surface(s) => {
            let wo = -cam.ray.dir.normalize();
            let bsdf = s.bsdf(wo);
            let motion = next
                .and_then(|next| {
                    // Where the same point of the same instance is one frame later.
                    let inst = &frame.instances[s.instance as usize];
                    let here = inst.motion.at(0.0);
                    // Same index when visibility did not change; else look it up by path.
                    let same = |i: &&crate::world::InstanceData| {
                        i.path == inst.path && i.mesh == inst.mesh
                    };
                    let there = next
                        .instances
                        .get(s.instance as usize)
                        .filter(same)
                        .or_else(|| next.instances.iter().find(same))?
                        .motion
                        .at(0.0);
                    let p_next = there.transform_point3(here.inverse().transform_point3(s.p));
                    let r = next.camera.raster(p_next, 0.0)?;
                    Some(r - raster)
                })
                .unwrap_or(Vec2::ZERO);
            FirstHit {
                instance: Some(s.instance),
                material: s.material_id,
                albedo: bsdf.lobes.albedo(),
                n: bsdf.frame.n,
                p: s.p,
                z: depth(s.p),
                motion,
                prim_id: s.instance as f32,
                material_id: s.material_id.map_or(-1.0, |m| m as f32),
                emission: s.emission(),
            }
        }
    }
}

/// Cryptomatte ids of a frame's instances and materials, hashed once per frame (not per sample).
#[derive(Clone, Debug, Default)]
pub struct CryptoIds {
    pub instances: Vec<u32>,
    pub materials: Vec<u32>,
}

impl CryptoIds {
    /// The ids of `frame`, or none when no Cryptomatte AOV is asked for.
    pub fn new(frame: &FrameScene, aovs: &[Aov]) -> Self {
        if !aovs.iter().any(|a| a.kind() == AovKind::Crypto) {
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

/// Cryptomatte ranks written by default (three RGBA layers).
pub const CRYPTOMATTE_RANKS: usize = 6;

/// Per-pixel AOV accumulation for one tile or one image.
#[derive(Clone, Debug)]
pub struct AovFilm {
    pub aovs: Vec<Aov>,
    /// Per AOV, per pixel: the sum (averaged AOVs) or the first sample's value.
    pub values: Vec<Vec<[f32; 3]>>,
    /// Per AOV: the id counts of a Cryptomatte AOV (empty for the others).
    pub coverage: Vec<cryptomatte::Coverage>,
    /// Per AOV: the names a Cryptomatte AOV's manifest lists.
    pub names: Vec<Vec<String>>,
    /// Per pixel: the light-tracing splats of the light components (whole image only).
    pub splats: Vec<LightParts>,
    pub counts: Vec<u32>,
}

impl AovFilm {
    pub fn new(aovs: &[Aov], pixels: usize) -> Self {
        Self {
            aovs: aovs.to_vec(),
            values: aovs
                .iter()
                .map(|a| match a.kind() {
                    AovKind::Crypto => Vec::new(),
                    _ if a.first_sample_only() => vec![[f32::NAN; 3]; pixels],
                    _ => vec![[0.0; 3]; pixels],
                })
                .collect(),
            coverage: aovs
                .iter()
                .map(|a| match a.kind() {
                    AovKind::Crypto => cryptomatte::Coverage::new(pixels),
                    _ => cryptomatte::Coverage::default(),
                })
                .collect(),
            names: vec![Vec::new(); aovs.len()],
            splats: Vec::new(),
            counts: vec![0; pixels],
        }
    }

    /// True when any light component is asked for.
    pub fn wants_light_parts(&self) -> bool {
        self.aovs.iter().any(|a| a.light_part().is_some())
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

    /// Copies pixel `src` of `tile` into pixel `dst`.
    pub fn copy_pixel(&mut self, dst: usize, tile: &AovFilm, src: usize) {
        for k in 0..self.aovs.len() {
            if self.aovs[k].kind() == AovKind::Crypto {
                self.coverage[k].pixels[dst].clone_from(&tile.coverage[k].pixels[src]);
            } else {
                self.values[k][dst] = tile.values[k][src];
            }
        }
        self.counts[dst] = tile.counts[src];
    }

    /// Adds a sample's first hit to pixel `i`.
    pub fn add(&mut self, i: usize, hit: &FirstHit, ids: &CryptoIds) {
        for (k, aov) in self.aovs.iter().enumerate() {
            if aov.kind() == AovKind::Crypto {
                let id = match aov {
                    Aov::CryptoObject => hit.instance.and_then(|i| ids.instances.get(i as usize)),
                    _ => hit.material.and_then(|m| ids.materials.get(m as usize)),
                };
                if let Some(&id) = id {
                    self.coverage[k].add(i, id);
                }
                continue;
            }
            let v = hit.value(*aov);
            let slot = &mut self.values[k][i];
            if aov.first_sample_only() {
                if self.counts[i] == 0 {
                    *slot = v;
                }
            } else {
                for c in 0..3 {
                    slot[c] += if v[c].is_finite() { v[c] } else { 0.0 };
                }
            }
        }
        self.counts[i] += 1;
    }

    /// The pixel value of AOV number `k` at pixel `i`.
    pub fn pixel(&self, k: usize, i: usize) -> [f32; 3] {
        let v = self.values[k][i];
        if self.aovs[k].first_sample_only() {
            return v;
        }
        let n = self.counts[i].max(1) as f32;
        let mut out = v.map(|x| x / n);
        if let (Some(p), Some(s)) = (self.aovs[k].light_part(), self.splats.get(i)) {
            // Splats are normalised by the samples per pixel, like the beauty's.
            for (o, v) in out.iter_mut().zip(s.0[p].to_array()) {
                *o += v / n;
            }
        }
        if self.aovs[k] == Aov::N {
            let len = Vec3::from(out).length();
            if len > 0.0 {
                out = out.map(|x| x / len);
            }
        }
        out
    }
}
