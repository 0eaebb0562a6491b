//! Arbitrary output variables: the per-pixel data compositors ask for besides the beauty.
//!
//! [`Aov`] is the closed set Reel renders; [`RenderVarSource`] maps a RenderVar's `sourceName`
//! (Reel's names and Hydra's AOV tokens) onto it. Each camera sample's first hit is examined
//! once ([`first_hit`], with [`MotionVectors`] for the motion) and accumulates in a
//! [`crate::film::AovFilm`]. How a pixel's samples combine depends on what the AOV is ([`Reduce`]):
//!
//! - albedo, normals, position, motion, emission and the light components are averaged over the
//!   pixel's samples (background samples count as zero, like the beauty's alpha);
//! - depth is the nearest over the samples (∞ only where nothing was hit): an average of two
//!   depths is a surface that exists nowhere, and compositors merge and defocus by the front;
//! - the ids are the one covering most samples, ties broken the way Cryptomatte ranks them,
//!   never blended (−1 only where nothing was hit).
//!
//! Files: [`hit`] (a sample's first hit), [`motion`] (motion vectors), [`cryptomatte`] (ids,
//! hashes, ranks). Accumulation is the film's ([`crate::film::aov`]).

pub mod cryptomatte;
mod hit;
mod motion;

use serde::{Deserialize, Serialize};

use crate::geometry::Rgb;

pub use hit::{FirstHit, first_hit, first_hit_of};
pub use motion::MotionVectors;

/// An AOV Reel can render.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Aov {
    /// Reflectance of the first surface (diffuse plus specular at normal incidence).
    Albedo,
    /// Shading normal of the first surface, world space.
    N,
    /// Shading normal of the first surface in camera space (USD's: looking down −Z, +Y up), at
    /// the sample's time: Hydra's `Neye`.
    Neye,
    /// Position of the first surface, world space, metres.
    P,
    /// Distance from the camera along its view axis, metres; the nearest over the pixel's
    /// samples (∞ where nothing was hit).
    Z,
    /// Screen-space motion over one time code, pixels (x right, y down): see [`MotionVectors`].
    Motion,
    /// Index of the prim (instance) covering most of the pixel, as a float; −1 where nothing
    /// was hit.
    PrimId,
    /// Index of the material covering most of the pixel, as a float; −1 where none.
    MaterialId,
    /// Authored face (of its mesh) covering most of the pixel, as a float; −1 where none.
    ElementId,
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

/// How a pixel's samples combine into its value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduce {
    /// The average over the pixel's samples.
    Mean,
    /// The smallest value (depth: the nearest surface).
    Nearest,
    /// The id seen by most samples (ties: the lower Cryptomatte id, then the lower index).
    Majority,
    /// Every id with its share of the samples (Cryptomatte).
    Coverage,
}

impl Aov {
    pub const ALL: [Aov; 16] = [
        Aov::Albedo,
        Aov::N,
        Aov::Neye,
        Aov::P,
        Aov::Z,
        Aov::Motion,
        Aov::PrimId,
        Aov::MaterialId,
        Aov::ElementId,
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
            Aov::Neye => "Neye",
            Aov::P => "P",
            Aov::Z => "Z",
            Aov::Motion => "motion",
            Aov::PrimId => "primId",
            Aov::MaterialId => "materialId",
            Aov::ElementId => "elementId",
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
            Aov::N | Aov::Neye | Aov::P => AovKind::Vector,
            Aov::Motion => AovKind::Vector2,
            Aov::Z | Aov::PrimId | Aov::MaterialId | Aov::ElementId => AovKind::Scalar,
            Aov::CryptoObject | Aov::CryptoMaterial => AovKind::Crypto,
        }
    }

    /// How the pixel's samples combine.
    pub fn reduce(self) -> Reduce {
        match self {
            Aov::Z => Reduce::Nearest,
            Aov::PrimId | Aov::MaterialId | Aov::ElementId => Reduce::Majority,
            Aov::CryptoObject | Aov::CryptoMaterial => Reduce::Coverage,
            _ => Reduce::Mean,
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
}

/// What a RenderVar's `sourceName` asks for: the beauty, or one of Reel's AOVs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderVarSource {
    Beauty,
    Aov(Aov),
}

impl RenderVarSource {
    /// Reel's own AOV names, the beauty's usual names (`Ci`, `C`, `color`, `beauty`, and `a`:
    /// the alpha is the beauty's A) and
    /// Hydra's AOV tokens (`HdAovTokens`), which Reel writes under its own names:
    ///
    /// | Hydra token | Reel AOV |
    /// |---|---|
    /// | `color` | the beauty |
    /// | `depth`, `cameraDepth` | `Z` (metres along the view axis, not Storm's [0, 1] NDC depth) |
    /// | `normal` | `N` (world space) |
    /// | `Neye` | `Neye` (camera space) |
    /// | `primId` | `primId` |
    /// | `instanceId` | `primId` (Reel numbers every instance of a prim as its own prim) |
    /// | `elementId` | `elementId` (the authored face) |
    pub fn parse(source_name: &str) -> Option<Self> {
        Some(match source_name {
            "Ci" | "C" | "color" | "beauty" | "a" => Self::Beauty,
            "depth" | "cameraDepth" => Self::Aov(Aov::Z),
            "normal" => Self::Aov(Aov::N),
            "instanceId" => Self::Aov(Aov::PrimId),
            name => Self::Aov(Aov::from_name(name)?),
        })
    }
}

/// A sample's radiance split by the first surface's lobe and by the number of scattering events
/// (one: direct; more: indirect): diffuse direct, diffuse indirect, specular direct, specular
/// indirect. With the first hit's emission they add up to the beauty.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LightParts(pub [Rgb; 4]);

impl LightParts {
    /// Every part times `k` (the camera's exposure).
    pub fn scaled(&self, k: f32) -> Self {
        Self(self.0.map(|p| p * k))
    }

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

/// Cryptomatte ranks written by default (three RGBA layers).
pub const CRYPTOMATTE_RANKS: usize = 6;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hydra_tokens_map_onto_reels_aovs() {
        let aov = |s| match RenderVarSource::parse(s) {
            Some(RenderVarSource::Aov(a)) => Some(a),
            _ => None,
        };
        assert_eq!(
            RenderVarSource::parse("color"),
            Some(RenderVarSource::Beauty)
        );
        assert_eq!(aov("depth"), Some(Aov::Z));
        assert_eq!(aov("normal"), Some(Aov::N));
        assert_eq!(aov("Neye"), Some(Aov::Neye));
        assert_eq!(aov("primId"), Some(Aov::PrimId));
        assert_eq!(aov("instanceId"), Some(Aov::PrimId));
        assert_eq!(aov("elementId"), Some(Aov::ElementId));
        assert_eq!(RenderVarSource::parse("Pworld"), None);
        for a in Aov::ALL {
            assert_eq!(aov(a.name()), Some(a), "{}", a.name());
        }
    }
}
