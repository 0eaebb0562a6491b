//! Directional albedo of the GGX lobe, tabulated once, for energy-conserving layering and the
//! multiple-scattering compensation.
//!
//! With Schlick's Fresnel, the albedo of a GGX lobe with reflectance `f0` (to `f90` at grazing)
//! is linear in both: `E(μ) = f0 · (E₁(μ) − E₅(μ)) + f90 · E₅(μ)`, where `E₁` is the albedo
//! with F = 1 and `E₅` weights it by `(1 − cos θ_h)^5`. Both are integrated numerically over
//! (μ = cos θ_o, roughness) the first time a BSDF needs them, together with their
//! cosine-weighted hemispherical averages `E_avg = 2 ∫ E(μ) μ dμ`.
//!
//! Lookups interpolate bilinearly in `(√μ, roughness)` between the nodes `i / (N − 1)` of both
//! axes. Near grazing `E` changes on a scale of μ ~ α, which nodes uniform in μ miss (off by
//! 5 % at 89° for glossy lobes); nodes uniform in √μ, from 0 to 1 inclusive, keep every lookup
//! within about 0.3 % of the integral. The averages are the exact averages of that interpolant,
//! not a quadrature of the samples, because the layers built on the table rely on it: a term
//! shaped `(1 − E(μo))(1 − E(μi)) / (1 − E_avg)` then has albedo exactly `1 − E(μo)`, so the
//! energy it adds matches what the lobe misses up to the table's accuracy. The diffuse base is
//! scaled that way (Kelemen and Szirmay-Kalos, "A Microfacet Based Coupled Specular-Matte BRDF
//! Model", 2001), and so is the multiple-scattering lobe ([`super::multiscatter`]); both stay
//! reciprocal and never raise the total albedo above 1.
//!
//! The generator is checked against an independent Monte Carlo estimate (uniform hemisphere
//! sampling) in the physics tests; see [`TABLE_SIZE`] and [`node`] for the grid.

use std::sync::OnceLock;

use glam::{Vec2, Vec3};

use super::microfacet::Ggx;

/// Entries per axis of the table (μ and roughness).
pub const TABLE_SIZE: usize = 32;
const N: usize = TABLE_SIZE;
/// Visible-normal samples per entry: a midpoint grid of `RADIAL × ANGULAR` cells over the
/// sampler's `(u₁, u₂)`, warped in `u₁` (see [`integrate`]).
const RADIAL: usize = 64;
const ANGULAR: usize = 32;

struct Tables {
    /// [roughness][μ] → (E₁, E₅)
    /// (Fixed sizes: a lookup's indices, clamped to the table, need no bounds checks.)
    e: Box<[[(f32, f32); N]; N]>,
    /// [roughness] → (E₁ avg, E₅ avg)
    avg: Box<[(f32, f32); N]>,
}

/// The `(μ, roughness)` at which entry `(roughness index, μ index)` of the table is computed:
/// `μ = (mi / (N − 1))²`, `roughness = ri / (N − 1)`.
pub fn node(ri: usize, mi: usize) -> (f32, f32) {
    let x = mi as f32 / (N - 1) as f32;
    (x * x, ri as f32 / (N - 1) as f32)
}

/// `(E₁, E₅)` at `mu` for a GGX lobe, by a midpoint rule over visible-normal samples.
///
/// The estimator's weight `G2/G1` is smooth except in a thin shell `u₁ → 1` (the rim of the
/// projected disk: the steepest normals of GGX's long tail, whose reflections graze or go below
/// the horizon), about α² wide, where it drops to 0. A plain 32 × 32 midpoint grid steps over
/// it and overestimates `E₁` by up to 1 % at α ≈ 0.1; the warp `u₁ = 1 − (1 − v)³` (Jacobian
/// `3 (1 − v)²`) packs the cells into the rim and brings every entry within about 0.05 %.
fn integrate(ggx: Ggx, mu: f32) -> (f32, f32) {
    let mu = mu.max(1e-3);
    let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
    let (mut e1, mut e5) = (0.0f64, 0.0f64);
    for a in 0..RADIAL {
        let v = (a as f64 + 0.5) / RADIAL as f64;
        let u1 = 1.0 - (1.0 - v).powi(3);
        let jacobian = 3.0 * (1.0 - v) * (1.0 - v);
        for b in 0..ANGULAR {
            let u = Vec2::new(u1 as f32, (b as f32 + 0.5) / ANGULAR as f32);
            let h = ggx.sample_visible_normal(wo, u);
            let wi = 2.0 * wo.dot(h) * h - wo;
            if wi.z <= 0.0 {
                continue;
            }
            // f·cos/pdf for visible-normal sampling is G2/G1.
            let w = jacobian * (ggx.g2(wo, wi) / ggx.g1(wo)) as f64;
            e1 += w;
            e5 += w * ((1.0 - wo.dot(h).clamp(0.0, 1.0)) as f64).powi(5);
        }
    }
    let n = (RADIAL * ANGULAR) as f64;
    ((e1 / n) as f32, (e5 / n) as f32)
}

/// `2 ∫₀¹ e(μ) μ dμ` for the interpolant of the samples `e` at the nodes, linear in `x = √μ`:
/// with `μ = x²`, `∫ e μ dμ = 2 ∫ e(x) x³ dx`, and on a segment `[a, b]` where
/// `e = e_a + s (x − a)`, `∫ e x³ dx = e_a (b⁴ − a⁴)/4 + s ((b⁵ − a⁵)/5 − a (b⁴ − a⁴)/4)`.
fn interpolant_average(e: impl Fn(usize) -> f64) -> f64 {
    let x = |i: usize| i as f64 / (N - 1) as f64;
    let mut sum = 0.0;
    for i in 0..N - 1 {
        let (a, b) = (x(i), x(i + 1));
        let slope = (e(i + 1) - e(i)) / (b - a);
        let (p4, p5) = (b.powi(4) - a.powi(4), b.powi(5) - a.powi(5));
        sum += 2.0 * (e(i) * p4 / 4.0 + slope * (p5 / 5.0 - a * p4 / 4.0));
    }
    2.0 * sum
}

fn tables() -> &'static Tables {
    static T: OnceLock<Tables> = OnceLock::new();
    T.get_or_init(|| {
        // Built on the calling thread (about 0.15 s, once per process). Not with rayon: a
        // caller outside the pool would wait on the pool while every pool thread that wants a
        // BSDF waits on this lock — a deadlock.
        let e: Box<[[(f32, f32); N]; N]> = (0..N)
            .map(|ri| {
                let ggx = Ggx::from_roughness(node(ri, 0).1);
                std::array::from_fn(|mi| integrate(ggx, node(ri, mi).0))
            })
            .collect::<Vec<_>>()
            .try_into()
            .expect("N rows");
        let avg = e
            .iter()
            .map(|row| {
                (
                    interpolant_average(|i| row[i].0 as f64) as f32,
                    interpolant_average(|i| row[i].1 as f64) as f32,
                )
            })
            .collect::<Vec<_>>()
            .try_into()
            .expect("N rows");
        Tables { e, avg }
    })
}

/// The two nodes around `x ∈ [0, 1]` and the weight of the second.
fn lerp_index(x: f32, n: usize) -> (usize, usize, f32) {
    let f = (x * (n - 1) as f32).clamp(0.0, (n - 1) as f32);
    // Through u32: x86-64 converts a float to it in a few instructions, to a usize in a
    // dozen (f is in [0, n − 1], or NaN, which both casts take to 0).
    let i = (f as u32 as usize).min(n - 2);
    (i, i + 1, f - i as f32)
}

/// `(E₁, E₅)` at `mu = cos θ_o` for `roughness`, interpolated.
pub fn directional(mu: f32, roughness: f32) -> (f32, f32) {
    let t = tables();
    let (r0, r1, fr) = lerp_index(roughness.clamp(0.0, 1.0), N);
    let (m0, m1, fm) = lerp_index(mu.clamp(0.0, 1.0).sqrt(), N);
    let get = |r: usize, m: usize| t.e[r][m];
    let mix = |a: (f32, f32), b: (f32, f32), f: f32| (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f);
    mix(
        mix(get(r0, m0), get(r0, m1), fm),
        mix(get(r1, m0), get(r1, m1), fm),
        fr,
    )
}

/// `(E₁avg, E₅avg)` for `roughness`: the cosine-weighted averages over μ of [`directional`].
pub fn average(roughness: f32) -> (f32, f32) {
    let t = tables();
    let (r0, r1, f) = lerp_index(roughness.clamp(0.0, 1.0), N);
    let (a, b) = (t.avg[r0], t.avg[r1]);
    (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f)
}

/// Schlick-weighted albedo `f0 · (E₁ − E₅) + f90 · E₅` from a table lookup, at most 1.
pub fn schlick_albedo(f0: Vec3, f90: f32, (e1, e5): (f32, f32)) -> Vec3 {
    (f0 * (e1 - e5) + Vec3::splat(f90 * e5)).min(Vec3::ONE)
}

/// Albedo of a GGX lobe with Schlick reflectance `f0` (normal) to `f90` (grazing).
pub fn lobe_albedo(f0: Vec3, f90: f32, mu: f32, roughness: f32) -> Vec3 {
    schlick_albedo(f0, f90, directional(mu, roughness))
}
