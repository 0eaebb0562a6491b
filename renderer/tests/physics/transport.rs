//! The bidirectional path tracer against the reference path tracer on scenes that each stress
//! one part of light transport (`scenes::transport`), with a negative control: the same
//! comparison on a deliberately wrong variant must fail.

use renderer::geometry::luminance;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame};
use renderer::scene::SceneDesc;
use renderer::scenes::transport;
use renderer::world::{FrameOptions, Scene};

/// Independent renders of one scene: the luminance of every pixel of every render.
pub struct Estimate {
    pub width: usize,
    pub images: Vec<Vec<f64>>,
}

impl Estimate {
    /// Mean and variance of the mean over the renders of the average over `pixels`.
    fn region(&self, pixels: &[usize]) -> (f64, f64) {
        let k = self.images.len() as f64;
        let values: Vec<f64> = self
            .images
            .iter()
            .map(|im| pixels.iter().map(|&i| im[i]).sum::<f64>() / pixels.len() as f64)
            .collect();
        let m = values.iter().sum::<f64>() / k;
        let v = values.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
        (m, v / k)
    }

    fn all(&self) -> Vec<usize> {
        (0..self.images[0].len()).collect()
    }

    pub fn mean(&self) -> f64 {
        self.region(&self.all()).0
    }

    /// Standard error of [`Estimate::mean`].
    pub fn std_err(&self) -> f64 {
        self.region(&self.all()).1.sqrt()
    }

    /// The pixels of the image cut into `n` × `n` blocks, block by block.
    fn blocks(&self, n: usize) -> Vec<Vec<usize>> {
        let (w, h) = (self.width, self.images[0].len() / self.width);
        let mut out = Vec::new();
        for by in (0..h).step_by(n) {
            for bx in (0..w).step_by(n) {
                let b = (by..(by + n).min(h))
                    .flat_map(|y| (bx..(bx + n).min(w)).map(move |x| y * w + x))
                    .collect();
                out.push(b);
            }
        }
        out
    }
}

pub fn estimate(desc: &SceneDesc, integrator: IntegratorKind, spp: u32, runs: u32) -> Estimate {
    let scene = Scene::new(desc.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: desc.render.resolution,
        },
    );
    let images = (0..runs)
        .map(|r| {
            let settings = RenderSettings {
                spp,
                seed: 7919 * (r + 1),
                integrator,
                ..RenderSettings::default()
            };
            let px = render_frame(&frame, &settings, &|_, _| {}).film.beauty();
            px.iter().map(|&p| luminance(p) as f64).collect()
        })
        .collect();
    Estimate {
        width: desc.render.resolution[0] as usize,
        images,
    }
}

/// How two estimates of the same image agree.
#[derive(Debug)]
pub struct Agreement {
    /// Fraction of pixels whose luminances differ by at most 4 standard errors.
    pub pixels: f64,
    /// The largest difference of a 4 × 4 block's mean, in standard errors.
    pub worst_block: f64,
    /// Relative difference of the image means.
    pub rel: f64,
    /// The difference of the image means in standard errors.
    pub z: f64,
}

fn z(a: &Estimate, b: &Estimate, pixels: &[usize]) -> f64 {
    let (ma, va) = a.region(pixels);
    let (mb, vb) = b.region(pixels);
    // Regions both estimate without noise (a constant dome) still differ by rounding.
    let floor = 1e-6 * ma.abs().max(mb.abs()) + 1e-12;
    (ma - mb).abs() / (va + vb).sqrt().max(floor)
}

pub fn agreement(a: &Estimate, b: &Estimate) -> Agreement {
    let n = a.images[0].len();
    let pass = (0..n)
        .filter(|&i| {
            let (ma, va) = a.region(&[i]);
            let (mb, vb) = b.region(&[i]);
            (ma - mb).abs() <= 4.0 * (va + vb).sqrt() + 1e-6
        })
        .count();
    let worst_block = a.blocks(4).iter().map(|p| z(a, b, p)).fold(0.0, f64::max);
    let (ma, mb) = (a.mean(), b.mean());
    Agreement {
        pixels: pass as f64 / n as f64,
        worst_block,
        rel: (ma - mb).abs() / mb.abs().max(1e-9),
        z: z(a, b, &a.all()),
    }
}

/// True when the two agree: nearly every pixel within 4 standard errors, every 4 × 4 block
/// within 5, the image means within 4 standard errors and within `tolerance` of each other.
pub fn agrees(a: &Agreement, tolerance: f64) -> bool {
    a.pixels >= 0.98 && a.worst_block < 5.0 && a.z < 4.0 && a.rel < tolerance
}

/// BDPT and PT on `desc` at 24 × 24 pixels, `runs` renders each; PT gets `pt_factor` times the
/// samples (its caustic paths are heavy-tailed: too few samples and its variance estimate is
/// too small where a glossy surface reflects the light onto a diffuse one).
fn compare(
    desc: &SceneDesc,
    spp: u32,
    pt_factor: u32,
    runs: u32,
) -> (Agreement, Estimate, Estimate) {
    let mut desc = desc.clone();
    desc.render.resolution = [24, 24];
    let pt = estimate(&desc, IntegratorKind::Pt, spp * pt_factor, runs);
    let bdpt = estimate(&desc, IntegratorKind::Bdpt, spp, runs);
    (agreement(&bdpt, &pt), bdpt, pt)
}

pub fn check(name: &str, desc: &SceneDesc, spp: u32, pt_factor: u32, tolerance: f64) {
    let (a, bdpt, pt) = compare(desc, spp, pt_factor, 16);
    eprintln!(
        "{name}: BDPT {:.5} ± {:.5}, PT {:.5} ± {:.5}: {a:?}",
        bdpt.mean(),
        bdpt.std_err(),
        pt.mean(),
        pt.std_err()
    );
    assert!(agrees(&a, tolerance), "{name}: BDPT and PT disagree: {a:?}");
}

#[test]
fn smooth_shading_normals() {
    check(
        "smooth sphere",
        &transport::smooth_sphere_box(),
        32,
        2,
        0.005,
    );
}

#[test]
fn normal_mapped_floor() {
    // Bumps tilting the shading normal by up to ~40°: 32 × 32 texels of a bump field.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bumps.png");
    let n = 32;
    let mut texels = Vec::with_capacity(n * n * 4);
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
            let tau = std::f32::consts::TAU;
            let (dx, dy) = (0.8 * (tau * u).cos(), 0.8 * (tau * 2.0 * v).sin());
            let nrm = glam::Vec3::new(-dx, -dy, 1.0).normalize();
            for c in [nrm.x, nrm.y, nrm.z] {
                texels.push(((c * 0.5 + 0.5) * 255.0).round() as u8);
            }
            texels.push(255);
        }
    }
    renderer::material::texture::write_png_rgba8(&file, n as u32, n as u32, &texels).unwrap();
    let d = transport::normal_mapped_box(&file.to_string_lossy());
    check("normal-mapped floor", &d, 32, 2, 0.005);
}

#[test]
fn glass_ball_and_a_half_transparent_block() {
    // Delta vertices: the ball's caustic reaches the floor by light tracing in BDPT and only by
    // BSDF sampling of the rect light in PT (which needs more samples to show it).
    check("glass", &transport::glass_box(), 32, 8, 0.005);
}

#[test]
fn glossy_and_metallic_lobes() {
    for r in [0.1, 0.5] {
        check(
            &format!("glossy {r}"),
            &transport::glossy_box(r),
            32,
            8,
            0.005,
        );
    }
}

#[test]
fn point_distant_and_dome_lights_together() {
    check("mixed lights", &transport::mixed_lights(), 32, 2, 0.005);
}

#[test]
fn thin_lens_camera() {
    check("thin lens", &transport::thin_lens_box(), 32, 2, 0.005);
}

#[test]
fn orthographic_camera() {
    check("orthographic", &transport::orthographic_box(), 32, 2, 0.005);
}

#[test]
fn emitter_moving_inside_the_shutter() {
    check(
        "moving emitter",
        &transport::moving_emitter_box(),
        32,
        2,
        0.005,
    );
}

#[test]
fn near_plane_beyond_a_wall() {
    check(
        "clipped wall",
        &transport::clipped_front_wall_box(),
        32,
        2,
        0.005,
    );
}

#[test]
fn a_tiny_distant_sphere_light_lights_the_plane() {
    // A 1 cm bulb 40 m up: r/h = 2.5e-4, where cos θmax rounds to 1 in f32.
    let (rho, r, h, intensity) = (0.5f32, 0.01f32, 40.0f32, 4.0e7f32);
    let d = transport::tiny_sphere_light(rho, r, h, intensity);
    let e = std::f64::consts::PI * intensity as f64 * (r as f64 / h as f64).powi(2);
    let expected = e * rho as f64 / std::f64::consts::PI;
    let (a, bdpt, pt) = compare(&d, 16, 1, 4);
    for (name, est) in [("PT", &pt), ("BDPT", &bdpt)] {
        let m = est.mean();
        assert!(
            (m - expected).abs() < 0.01 * expected,
            "{name}: {m} under the bulb, expected E·ρ/π = {expected}"
        );
    }
    assert!(
        agrees(&a, 0.01),
        "BDPT {} PT {}: {a:?}",
        bdpt.mean(),
        pt.mean()
    );
}

#[test]
fn the_comparison_catches_a_wrong_variant() {
    // Negative control: BDPT on a box whose key light is 2 % brighter, or whose red wall is
    // 5 % more reflective, must fail the same comparison against PT of the real box.
    let mut d = transport::smooth_sphere_box();
    d.render.resolution = [24, 24];
    let pt = estimate(&d, IntegratorKind::Pt, 64, 16);
    let mut brighter = d.clone();
    if let renderer::scene::Animated::Static(e) = &mut brighter.lights[0].emission {
        e.intensity *= 1.02;
    }
    let a = agreement(&estimate(&brighter, IntegratorKind::Bdpt, 32, 16), &pt);
    assert!(
        !agrees(&a, 0.005),
        "a 2 % brighter light went unseen: {a:?}"
    );
    let mut redder = d.clone();
    if let renderer::scene::Input::Constant(c) = &mut redder.materials[1].diffuse_color {
        *c = c.map(|x| x * 1.05);
    }
    let a = agreement(&estimate(&redder, IntegratorKind::Bdpt, 32, 16), &pt);
    assert!(
        !agrees(&a, 0.005),
        "a 5 % brighter red wall went unseen: {a:?}"
    );
}
