//! Multiple-scattering compensation for a GGX lobe (Kulla and Conty, "Revisiting Physically
//! Based Shading at Imageworks", SIGGRAPH 2017 course, section 2.2).
//!
//! A single-scattering microfacet lobe drops the light that bounces between microfacets more
//! than once: with F = 1, GGX at α = 1 keeps about 30 % of it at normal incidence, so a rough
//! white metal in a furnace comes out dark. [`MultipleScattering`] is the lobe that gives it
//! back,
//!
//! ```text
//! f_ms(wo, wi) = F_ms · (1 − E(μo)) (1 − E(μi)) / (π (1 − E_avg))
//! ```
//!
//! with `E` the lobe's albedo for F = 1 and `E_avg` its cosine-weighted average (the tabulated
//! `E₁` of [`super::albedo`]). It is symmetric in `wo` and `wi`, so reciprocal, and its albedo is
//! `F_ms (1 − E(μo))`: for F = 1 the two lobes reflect everything, whatever the roughness.
//!
//! The colour `F_ms` counts the light leaving after the second and later bounces, each bounce
//! reflecting `F_avg` of it and letting `E_avg` escape: `F_avg E_avg Σ_{k≥1} (F_avg (1 −
//! E_avg))^k`, divided by the lobe's average albedo `1 − E_avg`:
//!
//! ```text
//! F_ms = F_avg² E_avg / (1 − F_avg (1 − E_avg)),    F_avg = 2 ∫ F(μ) μ dμ = (20 f0 + f90) / 21
//! ```
//!
//! (the average of Schlick's Fresnel in closed form: `2 ∫ (1 − μ)⁵ μ dμ = 1/21`). Since
//! `1 − F_avg (1 − E_avg) − F_avg² E_avg = (1 − F_avg)(1 + F_avg E_avg) ≥ 0`, `F_ms ≤ 1` and the
//! specular albedo `E_ss(μo) + F_ms (1 − E(μo))` never exceeds `E(μo) + 1 − E(μo) = 1`.
//! Black specular (`f0 = f90 = 0`) gives `F_ms = 0`: no lobe.

use std::f32::consts::FRAC_1_PI;

use super::albedo;
use crate::geometry::Rgb;

/// Smallest `1 − E_avg` divided by: a near-mirror lobe misses almost nothing, and the lobe
/// (whose numerator vanishes with it) must stay finite.
const MIN_MISSING: f32 = 1e-4;

/// Average over the hemisphere, cosine-weighted, of Schlick's Fresnel from `f0` (normal
/// incidence) to `f90` (grazing): `(20 f0 + f90) / 21`.
pub fn fresnel_average(f0: Rgb, f90: f32) -> Rgb {
    (f0 * 20.0 + Rgb::splat(f90)) / 21.0
}

/// The multiple-scattering lobe of one GGX lobe with Schlick reflectance `f0` to `f90`.
#[derive(Clone, Copy, Debug)]
pub struct MultipleScattering {
    /// `F_ms` per channel, in [0, 1].
    colour: Rgb,
    /// `1 − E_avg`, the lobe's average albedo for `F_ms = 1`.
    missing_avg: f32,
}

impl MultipleScattering {
    /// No lobe: what a BSDF without specular lobes carries where one is expected (it is never
    /// evaluated).
    pub const NONE: Self = Self {
        colour: Rgb::ZERO,
        missing_avg: 1.0,
    };

    /// The lobe for a GGX lobe of perceptual `roughness`.
    pub fn new(f0: Rgb, f90: f32, roughness: f32) -> Self {
        let e_avg = albedo::average(roughness).0.clamp(0.0, 1.0);
        let f_avg = fresnel_average(f0, f90).clamp(Rgb::ZERO, Rgb::ONE);
        let colour = f_avg * f_avg * e_avg / (Rgb::ONE - f_avg * (1.0 - e_avg));
        Self {
            colour: colour.clamp(Rgb::ZERO, Rgb::ONE),
            missing_avg: 1.0 - e_avg,
        }
    }

    /// `f_ms(wo, wi)` from the F = 1 albedos `e_o = E(μo)` and `e_i = E(μi)`
    /// ([`albedo::directional`]'s first value).
    pub fn eval(&self, e_o: f32, e_i: f32) -> Rgb {
        let missing = (1.0 - e_o).max(0.0) * (1.0 - e_i).max(0.0);
        self.colour * (missing * FRAC_1_PI / self.missing_avg.max(MIN_MISSING))
    }

    /// Directional albedo `∫ f_ms cos θi dωi = F_ms (1 − E(μo))` for `e_o = E(μo)` (an upper
    /// bound where `1 − E_avg` is below [`MIN_MISSING`]); with `e_o = E_avg`, the lobe's
    /// cosine-weighted average albedo.
    pub fn albedo(&self, e_o: f32) -> Rgb {
        self.colour * (1.0 - e_o).max(0.0)
    }
}
