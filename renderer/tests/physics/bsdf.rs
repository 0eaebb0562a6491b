//! The UsdPreviewSurface BSDF: energy, reciprocity, and sampling against its pdf; the albedo
//! tables against an independent estimate, and the multiple-scattering compensation in a
//! furnace, lobe by lobe and rendered.

use std::f64::consts::PI;
use std::time::Instant;

use glam::{Vec2, Vec3};
use renderer::geometry::Rgb;
use renderer::integrator::IntegratorKind;
use renderer::material::microfacet::Ggx;
use renderer::material::{Lobes, albedo};
use renderer::scene::{Input, MaterialDesc};
use renderer::scenes;

use crate::util::*;

fn dir(theta_deg: f32) -> Vec3 {
    let t = theta_deg.to_radians();
    Vec3::new(t.sin(), 0.0, t.cos())
}

/// ∫ f cos dω by importance sampling the BSDF itself (independent samples).
fn albedo(lobes: &Lobes, wo: Vec3, n: usize, seed: u64) -> Rgb {
    let mut rng = Pcg::new(seed);
    let mut sum = Rgb::ZERO;
    for _ in 0..n {
        if let Some((wi, f, pdf)) = lobes.sample_local(wo, rng.f32(), rng.vec2()) {
            sum += f * wi.z / pdf;
        }
    }
    sum / n as f32
}

fn specular_only(f0: f32, roughness: f32) -> Lobes {
    Lobes {
        diffuse: Rgb::ZERO,
        f0: Rgb::splat(f0),
        roughness,
        clearcoat: 0.0,
        clearcoat_roughness: 0.0,
    }
}

/// ∫ f cos dω by uniform sampling of the hemisphere: independent of the BSDF's own sampling.
fn albedo_uniform(lobes: &Lobes, wo: Vec3, n: usize, seed: u64) -> Rgb {
    let mut rng = Pcg::new(seed);
    let mut sum = Rgb::ZERO;
    for _ in 0..n {
        let wi = renderer::sampling::warp::uniform_sphere(rng.vec2());
        sum += lobes.eval_local(wo, wi) * wi.z.max(0.0) * (4.0 * std::f32::consts::PI);
    }
    sum / n as f32
}

#[test]
fn ggx_white_furnace_never_gains_energy() {
    // F = 1 everywhere: single scattering loses energy to masking-shadowing (about 70 % at
    // α = 1, normal incidence: see `single_scattering_white_metal_fails_the_furnace`) and the
    // multiple-scattering lobe gives it back, never more, at every roughness and angle.
    for r in 0..=10 {
        let roughness = r as f32 / 10.0;
        for theta in [0.0, 30.0, 60.0, 80.0, 89.0] {
            let lobes = specular_only(1.0, roughness);
            let a = albedo(&lobes, dir(theta), 40_000, 7).x;
            assert!(
                a <= 1.0 + 0.005,
                "roughness {roughness} θ {theta}: albedo {a}"
            );
            if theta == 0.0 {
                // Sampling and evaluation agree (uniform sampling is an independent estimate).
                if roughness >= 0.3 {
                    let b = albedo_uniform(&lobes, dir(theta), 400_000, 8).x;
                    assert!((a - b).abs() < 0.02, "roughness {roughness}: {a} vs {b}");
                }
                if roughness == 0.0 {
                    assert!(a > 0.995, "a smooth lobe keeps its energy: {a}");
                }
            }
        }
    }
}

#[test]
fn whole_bsdf_albedo_is_at_most_one() {
    let mut rng = Pcg::new(3);
    for _ in 0..60 {
        let lobes = Lobes {
            diffuse: Rgb::splat(1.0),
            f0: Rgb::new(rng.f32(), rng.f32(), rng.f32()),
            roughness: rng.f32(),
            clearcoat: rng.f32(),
            clearcoat_roughness: rng.f32(),
        };
        for theta in [0.0, 45.0, 75.0, 88.0] {
            let a = albedo(&lobes, dir(theta), 40_000, 11);
            assert!(
                a.max_element() <= 1.0 + 0.015,
                "{lobes:?} θ {theta}: albedo {a}"
            );
        }
    }
    // A white Lambertian base with no specular keeps all energy.
    let lambert = Lobes {
        diffuse: Rgb::ONE,
        ..specular_only(0.0, 0.5)
    };
    let a = albedo(&lambert, dir(40.0), 20_000, 5);
    assert!((a.x - 1.0).abs() < 0.01, "{a}");
}

#[test]
fn bsdf_is_reciprocal() {
    let mut rng = Pcg::new(17);
    for _ in 0..2000 {
        let lobes = Lobes {
            diffuse: Rgb::new(rng.f32(), rng.f32(), rng.f32()),
            f0: Rgb::new(rng.f32(), rng.f32(), rng.f32()),
            roughness: rng.f32(),
            clearcoat: rng.f32(),
            clearcoat_roughness: rng.f32(),
        };
        let a = renderer::sampling::warp::cosine_hemisphere(rng.vec2());
        let b = renderer::sampling::warp::cosine_hemisphere(rng.vec2());
        let fab = lobes.eval_local(a, b);
        let fba = lobes.eval_local(b, a);
        let tol = 1e-4 * fab.max_element().max(1.0);
        assert!(
            (fab - fba).abs().max_element() <= tol,
            "{lobes:?}: {fab} vs {fba}"
        );
    }
}

#[test]
fn bsdf_sampling_matches_its_pdf() {
    let cases = [
        (
            "lambert",
            Lobes {
                diffuse: Rgb::splat(0.8),
                ..specular_only(0.0, 1.0)
            },
        ),
        ("ggx rough", specular_only(0.5, 0.8)),
        // Mostly the multiple-scattering lobe: over half the energy at normal incidence.
        ("white metal", specular_only(1.0, 1.0)),
        ("ggx medium", specular_only(0.9, 0.45)),
        (
            "plastic",
            Lobes {
                diffuse: Rgb::new(0.5, 0.2, 0.1),
                ..specular_only(0.04, 0.5)
            },
        ),
        (
            "clearcoat",
            Lobes {
                diffuse: Rgb::splat(0.3),
                f0: Rgb::splat(0.04),
                roughness: 0.7,
                clearcoat: 1.0,
                clearcoat_roughness: 0.35,
            },
        ),
    ];
    for (name, lobes) in cases {
        for theta in [10.0, 55.0, 80.0] {
            let wo = dir(theta);
            let p = chi2_directions(
                200_000,
                |rng| lobes.sample_local(wo, rng.f32(), rng.vec2()).map(|s| s.0),
                |wi| lobes.pdf_local(wo, wi),
                42,
            );
            assert!(p > CHI2_ALPHA, "{name} θ {theta}: χ² p-value {p}");
        }
    }
}

#[test]
fn sampled_values_match_evaluation() {
    let lobes = Lobes {
        diffuse: Rgb::splat(0.4),
        f0: Rgb::splat(0.2),
        roughness: 0.3,
        clearcoat: 0.5,
        clearcoat_roughness: 0.2,
    };
    let mut rng = Pcg::new(9);
    let wo = dir(35.0);
    for _ in 0..1000 {
        if let Some((wi, f, pdf)) = lobes.sample_local(wo, rng.f32(), rng.vec2()) {
            assert!((f - lobes.eval_local(wo, wi)).abs().max_element() < 1e-5);
            assert!((pdf - lobes.pdf_local(wo, wi)).abs() < 1e-4 * pdf.max(1.0));
        }
    }
    // Below the surface: nothing.
    assert_eq!(lobes.eval_local(wo, Vec3::new(0.0, 0.0, -1.0)), Rgb::ZERO);
    assert!(
        lobes
            .sample_local(Vec3::new(0.0, 0.0, -1.0), 0.5, Vec2::splat(0.5))
            .is_none()
    );
}

#[test]
fn chi2_rejects_a_wrong_pdf() {
    // The test of the tests: a density off by a small tilt must be caught.
    let lobes = Lobes {
        diffuse: Rgb::splat(0.8),
        ..specular_only(0.0, 1.0)
    };
    let wo = dir(30.0);
    let p = chi2_directions(
        200_000,
        |rng| lobes.sample_local(wo, rng.f32(), rng.vec2()).map(|s| s.0),
        |wi| lobes.pdf_local(wo, wi) * (0.95 + 0.1 * wi.x.max(0.0)),
        42,
    );
    assert!(p < CHI2_ALPHA, "a wrong pdf passed: p = {p}");
    // And a rough white metal's sampler against the density of its single-scattering lobe
    // alone: the multiple-scattering lobe's share of the samples must show.
    let metal = specular_only(1.0, 1.0);
    let ggx = Ggx::from_roughness(1.0);
    let p = chi2_directions(
        200_000,
        |rng| metal.sample_local(wo, rng.f32(), rng.vec2()).map(|s| s.0),
        |wi| ggx.pdf_reflect(wo, wi),
        42,
    );
    assert!(
        p < CHI2_ALPHA,
        "a pdf without multiple scattering passed: p = {p}"
    );
}

/// `∫ g(wi) dωi` over the upper hemisphere by stratified uniform sampling, for `K` integrands at
/// once: `n × n` cells of equal solid angle (uniform in cos θ and φ), one point drawn in each
/// from the test's Pcg. Independent of every sampler in the renderer (no visible normals, no
/// cosine warp).
fn hemisphere_integral<const K: usize>(
    n: usize,
    seed: u64,
    mut g: impl FnMut(Vec3) -> [f64; K],
) -> [f64; K] {
    let mut rng = Pcg::new(seed);
    let mut sum = [0.0; K];
    for a in 0..n {
        for b in 0..n {
            let cos = (a as f32 + rng.f32()) / n as f32;
            let phi = 2.0 * std::f32::consts::PI * (b as f32 + rng.f32()) / n as f32;
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            let v = g(Vec3::new(sin * phi.cos(), sin * phi.sin(), cos));
            for (s, v) in sum.iter_mut().zip(v) {
                *s += v;
            }
        }
    }
    sum.map(|s| s * 2.0 * PI / (n * n) as f64)
}

/// Directional albedo `∫ f(wo, wi) cos θi dωi` of the red channel of `f` by
/// [`hemisphere_integral`].
fn stratified_albedo(wo: Vec3, n: usize, seed: u64, f: impl Fn(Vec3, Vec3) -> Rgb) -> f64 {
    hemisphere_integral(n, seed, |wi| [(f(wo, wi).x * wi.z) as f64])[0]
}

#[test]
fn ggx_albedo_table_matches_monte_carlo() {
    // The generator integrates by visible-normal sampling; check a few of its entries (exact
    // nodes, no interpolation) against uniform sampling of D·G2 / (4 μo μi) · μi, from grazing
    // to normal incidence and from glossy to fully rough.
    let started = Instant::now();
    for (ri, mi) in [
        (10, 6),
        (10, 28),
        (16, 2),
        (16, 20),
        (24, 12),
        (24, 31),
        (31, 6),
        (31, 24),
    ] {
        let (mu, roughness) = albedo::node(ri, mi);
        let (e1, e5) = albedo::directional(mu, roughness);
        let ggx = Ggx::from_roughness(roughness);
        let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
        // F = 1, and F = (1 − cos θ_h)^5.
        let [m1, m5] = hemisphere_integral(2048, 100 + ri as u64, |wi| {
            let h = (wo + wi).normalize();
            let f = ggx.reflect(Vec3::ONE, 1.0, wo, wi).x as f64 * wi.z as f64;
            [f, f * ((1.0 - wo.dot(h).clamp(0.0, 1.0)) as f64).powi(5)]
        });
        println!("table E1/E5 r {roughness:.3} μ {mu:.4}: {e1:.5}/{e5:.5} vs MC {m1:.5}/{m5:.5}");
        assert!(
            (e1 as f64 - m1).abs() <= 0.005 * m1,
            "E1 at roughness {roughness} μ {mu}: table {e1}, Monte Carlo {m1}"
        );
        // E5 ~ (1 − μ)^5 vanishes at normal incidence: there, 1e-5 of it is f32 rounding.
        assert!(
            (e5 as f64 - m5).abs() <= 0.005 * m5 + 1e-5,
            "E5 at roughness {roughness} μ {mu}: table {e5}, Monte Carlo {m5}"
        );
    }
    // The cosine-weighted averages, 2 ∫ E(μ) μ dμ, with μo drawn uniformly per sample.
    for roughness in [0.5, 1.0] {
        let ggx = Ggx::from_roughness(roughness);
        let mut rng = Pcg::new(300);
        let [m] = hemisphere_integral(2048, 301, |wi| {
            let mu = rng.f32().max(1e-4);
            let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            [2.0 * mu as f64 * ggx.reflect(Vec3::ONE, 1.0, wo, wi).x as f64 * wi.z as f64]
        });
        let a = albedo::average(roughness).0;
        println!("table E1avg r {roughness}: {a:.5} vs MC {m:.5}");
        assert!(
            (a as f64 - m).abs() <= 0.005 * m,
            "E1avg at roughness {roughness}: table {a}, Monte Carlo {m}"
        );
    }
    println!("table check: {:.2?}", started.elapsed());
}

/// Albedo of a white metal (f0 = 1) through `f`, at each furnace roughness and view angle,
/// by stratified uniform sampling: `(roughness, θ, albedo)`.
fn white_metal_furnace(f: impl Fn(f32, Vec3, Vec3) -> Rgb) -> Vec<(f32, f32, f64)> {
    let mut out = Vec::new();
    for roughness in [0.25, 0.5, 0.75, 1.0] {
        for theta in [0.0, 30.0, 60.0, 80.0] {
            let a = stratified_albedo(dir(theta), 512, 21, |wo, wi| f(roughness, wo, wi));
            out.push((roughness, theta, a));
        }
    }
    out
}

#[test]
fn rough_white_metal_reflects_everything() {
    // Single and multiple scattering together: a white metal loses nothing, at any roughness
    // and view angle (Kulla and Conty 2017); the table's accuracy is what is left.
    let started = Instant::now();
    for (roughness, theta, a) in
        white_metal_furnace(|r, wo, wi| specular_only(1.0, r).eval_local(wo, wi))
    {
        println!("compensated white metal r {roughness} θ {theta}: {a:.4}");
        assert!(
            (a - 1.0).abs() < 0.01,
            "roughness {roughness} θ {theta}: albedo {a}"
        );
    }
    println!("compensated furnace: {:.2?}", started.elapsed());
}

#[test]
fn single_scattering_white_metal_fails_the_furnace() {
    // The negative control of `rough_white_metal_reflects_everything`: the same test on the
    // plain single-scattering lobe fails at roughness 1 (the energy the compensation returns).
    let single =
        white_metal_furnace(|r, wo, wi| Ggx::from_roughness(r).reflect(Vec3::ONE, 1.0, wo, wi));
    for &(roughness, theta, a) in &single {
        println!("single-scattering white metal r {roughness} θ {theta}: {a:.4}");
        assert!(a <= 1.005, "roughness {roughness} θ {theta}: albedo {a}");
    }
    let worst = single
        .iter()
        .filter(|s| s.0 == 1.0)
        .map(|s| (s.2 - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(
        worst > 0.01,
        "single scattering passed the furnace: {worst}"
    );
}

#[test]
fn white_base_under_a_dielectric_specular_keeps_its_energy() {
    // The base sees what single and multiple scattering leave, so a white base under an
    // IOR 1.5 specular reflects everything too (not more).
    for roughness in [0.25, 0.5, 0.75, 1.0] {
        let lobes = Lobes {
            diffuse: Rgb::ONE,
            ..specular_only(0.04, roughness)
        };
        for theta in [0.0, 30.0, 60.0, 80.0] {
            let a = stratified_albedo(dir(theta), 512, 23, |wo, wi| lobes.eval_local(wo, wi));
            println!("white base + dielectric specular r {roughness} θ {theta}: {a:.4}");
            assert!(
                (a - 1.0).abs() < 0.01,
                "roughness {roughness} θ {theta}: albedo {a}"
            );
        }
    }
}

#[test]
fn rough_white_metal_sphere_vanishes_in_a_furnace() {
    // A convex white metal under a dome of radiance 1 reflects radiance 1 in every direction
    // once multiple scattering is counted: the sphere disappears, for both integrators.
    let mut desc = scenes::furnace(1.0);
    let mut metal = MaterialDesc::preview_surface_default(desc.materials[0].path.clone());
    metal.diffuse_color = Input::Constant([1.0; 3]);
    metal.metallic = Input::Constant(1.0);
    metal.roughness = Input::Constant(1.0);
    desc.materials = vec![metal];
    // The pixels wholly on the sphere: black when the sphere is.
    let on_sphere: Vec<bool> = render(&scenes::furnace(0.0), &settings(IntegratorKind::Pt, 4, 1))
        .iter()
        .map(|p| p.x < 1e-6)
        .collect();
    let count = on_sphere.iter().filter(|&&s| s).count();
    assert!(count > 100, "{count} pixels on the sphere");
    let mut means = Vec::new();
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let started = Instant::now();
        let px = render(&desc, &settings(k, 64, 1));
        let sphere = px
            .iter()
            .zip(&on_sphere)
            .filter(|(_, s)| **s)
            .map(|(p, _)| p.x as f64)
            .sum::<f64>()
            / count as f64;
        let image = mean(&px).x;
        println!(
            "white metal sphere, roughness 1, {k:?}: sphere mean {sphere:.4} ({count} px), \
             image mean {image:.4}, {:.2?}",
            started.elapsed()
        );
        means.push((k, sphere));
    }
    for (k, sphere) in means {
        assert!((sphere - 1.0).abs() < 0.01, "{k:?}: sphere mean {sphere}");
    }
}
