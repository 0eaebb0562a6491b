//! The GGX (Trowbridge–Reitz) microfacet distribution with Smith height-correlated masking and
//! shadowing, and sampling of its distribution of visible normals.
//!
//! All directions are in the local shading frame (normal = +Z). References: Walter et al.,
//! "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007; Heitz, "Understanding
//! the Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 2014 (eq. 99 for the
//! height-correlated G2); Heitz, "Sampling the GGX Distribution of Visible Normals", JCGT 2018.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

/// Smallest α used: below this the lobe is a near-delta that f32 cannot evaluate reliably.
pub const MIN_ALPHA: f32 = 1e-3;

/// An isotropic GGX distribution with width `alpha` (UsdPreviewSurface: `roughness²`).
#[derive(Clone, Copy, Debug)]
pub struct Ggx {
    pub alpha: f32,
}

impl Ggx {
    pub fn from_roughness(roughness: f32) -> Self {
        let r = roughness.clamp(0.0, 1.0);
        Self {
            alpha: (r * r).max(MIN_ALPHA),
        }
    }

    /// Normal distribution D(h).
    pub fn d(&self, h: Vec3) -> f32 {
        if h.z <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        let c2 = h.z * h.z;
        let k = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * k * k)
    }

    /// Smith Λ(ω).
    pub fn lambda(&self, w: Vec3) -> f32 {
        let c2 = w.z * w.z;
        if c2 <= 0.0 {
            return f32::INFINITY;
        }
        let t2 = ((1.0 - c2).max(0.0)) / c2;
        0.5 * (-1.0 + (1.0 + self.alpha * self.alpha * t2).sqrt())
    }

    /// Masking of one direction.
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing.
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Single-scattering reflection `F(wo·h) D(h) G2(wo, wi) / (4 μo μi)` with Schlick's Fresnel
    /// from `f0` to `f90`; 0 unless both directions are above the surface. It misses the light
    /// that scatters more than once between microfacets (see [`super::multiscatter`]).
    pub fn reflect(&self, f0: Vec3, f90: f32, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let h = (wo + wi).normalize();
        schlick(f0, f90, wo.dot(h)) * (self.d(h) * self.g2(wo, wi) / (4.0 * wo.z * wi.z))
    }

    /// A visible normal seen from `wo` (wo.z > 0).
    pub fn sample_visible_normal(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-7)).normalize()
    }

    /// Density of reflected direction `wi` when sampling visible normals from `wo`.
    pub fn pdf_reflect(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let h = (wo + wi).normalize();
        self.g1(wo) * self.d(h) / (4.0 * wo.z)
    }
}

/// Schlick's Fresnel with reflectance `f0` at normal incidence and `f90` at grazing.
pub fn schlick(f0: Vec3, f90: f32, cos: f32) -> Vec3 {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::splat(f90) - f0) * m
}

/// Grazing reflectance for a normal-incidence reflectance `f0`: 1 for any real material, falling
/// to 0 as `f0` does, so a black `specularColor` really means no specular (no material has
/// `f0` below 2 %; Schüler's and Filament's rule `f90 = saturate(50 · f0)`).
pub fn grazing(f0: Vec3) -> f32 {
    (50.0 * f0.max_element()).clamp(0.0, 1.0)
}

/// Reflectance at normal incidence of a dielectric with index of refraction `ior` (in air).
pub fn dielectric_f0(ior: f32) -> f32 {
    let r = (ior - 1.0) / (ior + 1.0);
    r * r
}
