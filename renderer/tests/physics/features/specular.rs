//! Perceptual roughness (α = roughness²) and the metallic workflow's F0.

use super::*;

fn lobes_of(m: &MaterialDesc) -> Lobes {
    Material::new(m, &mut TextureCache::default()).lobes(&ShadingContext::default())
}

/// Perceptual roughness: a white metal (metallic 1, diffuseColor 1) evaluated at wo = wi = n is
/// F·D·G2/(4 cos² θ) with F = f0 = 1, G2 = 1 and D = 1/(π α²), so f_ss = 1/(4π α²) with
/// α = roughness²; Kulla–Conty's multiple-scattering lobe adds f_ms = (1 − E(1))²/(π(1 − E_avg))
/// (+0.01 % at roughness 0.3, +1.5 % at 0.5), with the albedos E integrated here. The BSDF
/// matches f_ss + f_ms within 0.2 %; α = roughness would be off by more than 50 %.
#[test]
fn roughness_maps_to_alpha_squared() {
    for r in [0.3f32, 0.5] {
        let lobes = lobes_of(&ggx("/Looks/Metal", [1.0; 3], r, 1.0));
        let (d, s) = lobes.eval_split_local(Vec3::Z, Vec3::Z);
        assert_eq!(d, Rgb::ZERO, "a metal has no diffuse base");
        let alpha = (r * r) as f64;
        let single = 1.0 / (4.0 * PI * alpha * alpha);
        let want = single + ggx_white_multiple(alpha)(1.0, 1.0);
        let rel = s.x as f64 / want - 1.0;
        eprintln!(
            "roughness {r}: f(n, n) = {} vs 1/(4π α²) = {single:.6} + f_ms = {want:.6} ({:+.3} %)",
            s.x,
            100.0 * rel
        );
        assert!(rel.abs() < 2e-3, "roughness {r}: {} vs {want}", s.x);
        let wrong = 1.0 / (4.0 * PI * (r * r) as f64);
        assert!((s.x as f64 / wrong - 1.0).abs() > 0.5);
    }
}

const HL_RES: [u32; 2] = [128, 2];
/// Film half-extents (tan of the half field of view) across and along the row.
const HL_HALF: [f64; 2] = [0.5, 0.5 / 64.0];
const HL_HEIGHT: f64 = 1.0;
/// The point light sits this far above the camera.
const HL_LIGHT_ABOVE: f64 = 0.01;

/// A plane of material `m` at y = 0 seen straight down from 1 m by a 128 × 2 camera whose row
/// spans tan θ ∈ [−0.5, 0.5], lit by a unit point light 1 cm above the camera: the highlight's
/// profile along the row is the BSDF's lobe around the normal.
fn highlight_shot(m: MaterialDesc) -> SceneDesc {
    let mut s = scenes::empty("<highlight>");
    s.materials = vec![m];
    let r = 5.0;
    s.meshes.push(scenes::quad(
        "/Plane",
        [[-r, 0., r], [r, 0., r], [r, 0., -r], [-r, 0., -r]],
    ));
    s.objects.push(scenes::object("/Plane", 0, Some(0)));
    let bulb = LightShape::Sphere {
        radius: 0.0,
        treat_as_point: true,
    };
    let at = DAffine3::from_translation(DVec3::new(0.0, HL_HEIGHT + HL_LIGHT_ABOVE, 0.0));
    s.lights.push(scenes::light("/Bulb", bulb, at, 1.0, false));
    let down = DAffine3::from_translation(DVec3::new(0.0, HL_HEIGHT, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    let f = 36.0f32;
    let aperture = [2.0 * HL_HALF[0] as f32 * f, 2.0 * HL_HALF[1] as f32 * f];
    s.camera = Some(camera(down, Projection::Perspective, f, aperture));
    s.render.resolution = HL_RES;
    s
}

/// The single-scattering GGX reflection of a white metal (F = 1), written out: D(h) = α²/(π
/// ((n·h)²(α² − 1) + 1)²), height-correlated G2 = 1/(1 + Λ(wo) + Λ(wi)) with Λ = (√(1 + α² tan²θ)
/// − 1)/2, f = D·G2/(4 cos θo cos θi); n = +Y.
fn ggx_white(alpha: f64, wo: DVec3, wi: DVec3) -> f64 {
    let a2 = alpha * alpha;
    let h = (wo + wi).normalize();
    let d = a2 / (PI * (h.y * h.y * (a2 - 1.0) + 1.0).powi(2));
    let lambda = |w: DVec3| 0.5 * ((1.0 + a2 * (1.0 - w.y * w.y) / (w.y * w.y)).sqrt() - 1.0);
    d / (1.0 + lambda(wo) + lambda(wi)) / (4.0 * wo.y * wi.y)
}

/// GGX's directional albedo with F = 1 (what single scattering keeps) at `mu` = cos θo:
/// E = ∫ D(h) G2 (wo·h)/μo dω_h over the half-vectors that reflect above the surface, by a
/// midpoint rule in the coordinates where D(h) cos θh is uniform (tan² θh = α² u/(1 − u), φ),
/// 128 × 256 cells: accurate at any α.
fn ggx_white_albedo(alpha: f64, mu: f64) -> f64 {
    let (n, m) = (128, 256);
    let a2 = alpha * alpha;
    let lambda = |w: DVec3| 0.5 * ((1.0 + a2 * (1.0 - w.y * w.y) / (w.y * w.y)).sqrt() - 1.0);
    let wo = DVec3::new((1.0 - mu * mu).sqrt(), mu, 0.0);
    let mut sum = 0.0;
    for i in 0..n {
        let u = (i as f64 + 0.5) / n as f64;
        let cos = 1.0 / (1.0 + a2 * u / (1.0 - u)).sqrt();
        let sin = (1.0 - cos * cos).sqrt();
        for j in 0..m {
            let phi = 2.0 * PI * (j as f64 + 0.5) / m as f64;
            let h = DVec3::new(sin * phi.cos(), cos, sin * phi.sin());
            let wi = 2.0 * wo.dot(h) * h - wo;
            if wo.dot(h) > 0.0 && wi.y > 0.0 {
                sum += wo.dot(h) / (mu * cos) / (1.0 + lambda(wo) + lambda(wi));
            }
        }
    }
    sum / (n * m) as f64
}

/// Kulla and Conty's multiple-scattering lobe for F = 1 (the energy single scattering misses,
/// given back): f_ms(μo, μi) = (1 − E(μo))(1 − E(μi)) / (π (1 − E_avg)), E_avg = 2∫E(μ) μ dμ
/// (32 midpoints), with E interpolated between 9 nodes over μ ∈ [0.85, 1] (the highlight's range).
fn ggx_white_multiple(alpha: f64) -> impl Fn(f64, f64) -> f64 {
    let e_avg = (0..32)
        .map(|k| {
            let mu = (k as f64 + 0.5) / 32.0;
            2.0 * ggx_white_albedo(alpha, mu) * mu / 32.0
        })
        .sum::<f64>();
    let node = |k: usize| 0.85 + 0.15 * k as f64 / 8.0;
    let table: Vec<f64> = (0..=8).map(|k| ggx_white_albedo(alpha, node(k))).collect();
    let e = move |mu: f64| {
        let x = ((mu - 0.85) / 0.15 * 8.0).clamp(0.0, 8.0);
        let k = (x as usize).min(7);
        table[k] + (table[k + 1] - table[k]) * (x - k as f64)
    };
    move |mu_o, mu_i| (1.0 - e(mu_o)) * (1.0 - e(mu_i)) / (PI * (1.0 - e_avg))
}

/// The expected profile of [`highlight_shot`] for a white metal of GGX width `alpha`: each
/// pixel's radiance (f_ss + f_ms)·I·cos θi/r² averaged over its footprint (16 × 4 points), then
/// over the two rows.
fn highlight_prediction(alpha: f64) -> Vec<f64> {
    let [w, h] = HL_RES;
    let camera = DVec3::new(0.0, HL_HEIGHT, 0.0);
    let light = DVec3::new(0.0, HL_HEIGHT + HL_LIGHT_ABOVE, 0.0);
    let multiple = ggx_white_multiple(alpha);
    let (nx, ny) = (16, 4);
    (0..w)
        .map(|c| {
            let mut sum = 0.0;
            for r in 0..h {
                for (i, j) in (0..nx).flat_map(|i| (0..ny).map(move |j| (i, j))) {
                    let x = c as f64 + (i as f64 + 0.5) / nx as f64;
                    let y = r as f64 + (j as f64 + 0.5) / ny as f64;
                    let tx = (2.0 * x / w as f64 - 1.0) * HL_HALF[0];
                    let ty = (1.0 - 2.0 * y / h as f64) * HL_HALF[1];
                    // The camera's −Z is world −Y, its +Y world −Z.
                    let p = DVec3::new(tx * HL_HEIGHT, 0.0, -ty * HL_HEIGHT);
                    let (wo, to_light) = ((camera - p).normalize(), light - p);
                    let wi = to_light.normalize();
                    let f = ggx_white(alpha, wo, wi) + multiple(wo.y, wi.y);
                    sum += f * wi.y / to_light.length_squared();
                }
            }
            sum / (h * nx * ny) as f64
        })
        .collect()
}

/// Half-width at half maximum (in tan θ; `None` when wider than the image) and peak of a row
/// profile, folded about its centre.
fn half_width(profile: &[f64]) -> (Option<f64>, f64) {
    let n = profile.len() / 2;
    let q: Vec<f64> = (0..n)
        .map(|k| 0.5 * (profile[n + k] + profile[n - 1 - k]))
        .collect();
    let t = |k: f64| (k + 0.5) / n as f64 * HL_HALF[0];
    let half = 0.5 * q[0];
    let width = q.iter().position(|&v| v < half).map(|k| {
        let f = (q[k - 1] - half) / (q[k - 1] - q[k]);
        t(k as f64 - 1.0 + f)
    });
    (width, q[0])
}

/// The rendered highlight of a white metal under a point light narrows as α = roughness²: its
/// half-width at half maximum along the row and its peak match, within 1 %, the prediction
/// computed here from GGX with α = roughness² (single scattering plus Kulla–Conty's
/// multiple-scattering lobe, from albedos integrated here), and miss α = roughness by more than
/// 20 % (peak 50 %). From roughness 0.3 to 0.6 the width grows 4.5× (the small-angle limit is
/// (0.6/0.3)² = 4; α = roughness would give 2).
#[test]
fn rendered_highlights_narrow_as_alpha_is_roughness_squared() {
    let [w, h] = HL_RES;
    let mut widths = Vec::new();
    for r in [0.3f64, 0.6] {
        let film = film_at(
            &highlight_shot(ggx("/Looks/Metal", [1.0; 3], r as f32, 1.0)),
            0,
            &pt(64),
        );
        let profile: Vec<f64> = (0..w)
            .map(|c| {
                (0..h)
                    .map(|y| film.pixel((y * w + c) as usize).x as f64)
                    .sum::<f64>()
                    / h as f64
            })
            .collect();
        let (width, peak) = half_width(&profile);
        let (want_w, want_peak) = half_width(&highlight_prediction(r * r));
        let (wrong_w, wrong_peak) = half_width(&highlight_prediction(r));
        eprintln!(
            "roughness {r}: half-width {width:.4?} (α = r²: {want_w:.4?}, α = r: {wrong_w:.4?}), \
             peak {peak:.4} (α = r²: {want_peak:.4}, α = r: {wrong_peak:.4})"
        );
        let (width, want_w) = (width.unwrap(), want_w.unwrap());
        assert!(
            (width / want_w - 1.0).abs() < 0.01,
            "roughness {r}: width {width} vs {want_w}"
        );
        assert!(
            (peak / want_peak - 1.0).abs() < 0.01,
            "roughness {r}: peak {peak} vs {want_peak}"
        );
        // α = roughness: a highlight far wider (wider than the image at 0.6) and dimmer.
        assert!(wrong_w.is_none_or(|w| (width / w - 1.0).abs() > 0.2));
        assert!((peak / wrong_peak - 1.0).abs() > 0.5);
        widths.push(width);
    }
    eprintln!(
        "highlight width ratio 0.6 / 0.3: {:.2}",
        widths[1] / widths[0]
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Metallic F0

/// The metallic workflow's specular colour is lerp(((ior − 1)/(ior + 1))², diffuseColor,
/// metallic): the lobes' f0 is exactly that, and the specular part of the BSDF at normal
/// incidence (where Schlick's F is f0) scales with it: metallic 1 over metallic 0 (ior 1.5,
/// F0 = 0.04) is diffuseColor / 0.04 per channel, ior 2.0 over ior 1.5 is (1/9)/0.04, within
/// 1 % (roughness 0.3, where the multiple-scattering lobe, not proportional to F0, is faint).
#[test]
fn metallic_f0_is_the_lerp_of_dielectric_f0_and_base_colour() {
    let colour = Rgb::new(0.9, 0.5, 0.2);
    let material = |metallic: f32, ior: f32| {
        let mut m = ggx("/Looks/M", colour.to_array(), 0.3, metallic);
        m.ior = ior;
        lobes_of(&m)
    };
    let close = |a: Rgb, b: Rgb, tol: f32| (a - b).abs().max_element() <= tol * b.max_element();
    let (metal, d15, d20, half) = (
        material(1.0, 1.5),
        material(0.0, 1.5),
        material(0.0, 2.0),
        material(0.5, 1.5),
    );
    assert!(close(metal.f0, colour, 1e-6), "{}", metal.f0);
    assert!(close(d15.f0, Rgb::splat(0.04), 1e-5), "{}", d15.f0);
    assert!(close(d20.f0, Rgb::splat(1.0 / 9.0), 1e-5), "{}", d20.f0);
    assert!(
        close(half.f0, 0.5 * (Rgb::splat(0.04) + colour), 1e-5),
        "{}",
        half.f0
    );
    let spec = |l: &Lobes| l.eval_split_local(Vec3::Z, Vec3::Z).1;
    let metal_ratio = spec(&metal) / spec(&d15);
    let ior_ratio = spec(&d20) / spec(&d15);
    eprintln!(
        "F0 at normal incidence: metal / ior 1.5 = {metal_ratio}, ior 2 / ior 1.5 = {ior_ratio}"
    );
    assert!(close(metal_ratio, colour / 0.04, 0.01), "{metal_ratio}");
    assert!(
        close(ior_ratio, Rgb::splat(1.0 / 9.0 / 0.04), 0.01),
        "{ior_ratio}"
    );
}

/// The same F0 ratios rendered: the `specular_direct` AOV of the highlight's centre (16 × 2
/// pixels) of a plane under a point light next to the camera, metallic 1 over metallic 0
/// (ior 1.5), is diffuseColor / 0.04 per channel within 2 %, and ior 2.0 over ior 1.5 is
/// (1/9)/0.04. Negative control: ratios 5 % off fail the same check.
#[test]
fn rendered_specular_scales_with_the_metallic_f0() {
    let colour = Rgb::new(0.9, 0.5, 0.2);
    let centre = |metallic: f32, ior: f32| {
        let mut m = ggx("/Looks/M", colour.to_array(), 0.3, metallic);
        m.ior = ior;
        let d = highlight_shot(m);
        let scene = Scene::new(d.clone());
        let frame = scene.frame(0, &FrameOptions { resolution: HL_RES });
        let img = render_frame_with_aovs(&frame, None, &pt(64), &[Aov::SpecularDirect], &|_, _| {});
        let [w, h] = HL_RES;
        (0..h)
            .flat_map(|y| (w / 2 - 8..w / 2 + 8).map(move |x| (y * w + x) as usize))
            .map(|i| Rgb::from_array(img.aovs.pixel(0, i)))
            .sum::<Rgb>()
    };
    let (metal, d15, d20) = (centre(1.0, 1.5), centre(0.0, 1.5), centre(0.0, 2.0));
    let ok = |a: Rgb, b: Rgb| (a / b - Rgb::ONE).abs().max_element() < 0.02;
    let (metal_ratio, ior_ratio) = (metal / d15, d20 / d15);
    eprintln!(
        "rendered specular_direct: metal / ior 1.5 = {metal_ratio}, ior 2 / ior 1.5 = {ior_ratio}"
    );
    assert!(ok(metal_ratio, colour / 0.04), "{metal_ratio}");
    assert!(ok(ior_ratio, Rgb::splat(1.0 / 9.0 / 0.04)), "{ior_ratio}");
    assert!(
        !ok(metal_ratio, 1.05 * colour / 0.04) && !ok(ior_ratio, Rgb::splat(1.05 / 9.0 / 0.04))
    );
}
