//! Shared helpers: rendering a built-in scene and comparing images statistically.

use renderer::geometry::Rgb;
use renderer::integrator::{IntegratorKind, RenderSettings, render_frame};
use renderer::scene::SceneDesc;
use renderer::world::{FrameOptions, Scene};

pub fn settings(integrator: IntegratorKind, spp: u32, seed: u32) -> RenderSettings {
    RenderSettings {
        spp,
        seed,
        integrator,
        ..RenderSettings::default()
    }
}

/// Renders frame 0 of `desc` and returns its pixels.
pub fn render(desc: &SceneDesc, settings: &RenderSettings) -> Vec<Rgb> {
    let scene = Scene::new(desc.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: desc.render.resolution,
        },
    );
    render_frame(&frame, settings, &|_, _| {}).film.beauty()
}

pub fn mean(px: &[Rgb]) -> Rgb {
    px.iter().copied().sum::<Rgb>() / px.len() as f32
}

/// Per-pixel mean and variance of the mean over independent renders (different seeds).
pub fn stats(
    desc: &SceneDesc,
    integrator: IntegratorKind,
    spp: u32,
    runs: u32,
) -> (Vec<Rgb>, Vec<Rgb>) {
    let images: Vec<Vec<Rgb>> = (0..runs)
        .map(|r| render(desc, &settings(integrator, spp, 1000 + r)))
        .collect();
    let n = images[0].len();
    let k = runs as f32;
    let mut m = vec![Rgb::ZERO; n];
    let mut v = vec![Rgb::ZERO; n];
    for i in 0..n {
        let mu = images.iter().map(|im| im[i]).sum::<Rgb>() / k;
        let var = images
            .iter()
            .map(|im| (im[i] - mu) * (im[i] - mu))
            .sum::<Rgb>()
            / (k - 1.0);
        m[i] = mu;
        // Variance of the mean of `runs` renders.
        v[i] = var / k;
    }
    (m, v)
}

/// A small PCG32 generator: independent samples for statistical tests (the renderer's own
/// sampler is low-discrepancy, which a χ² test must not use).
pub struct Pcg(u64);

impl Pcg {
    pub fn new(seed: u64) -> Self {
        let mut p = Pcg(seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407));
        p.next_u32();
        p
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.0;
        self.0 = old
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    pub fn f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    pub fn vec2(&mut self) -> glam::Vec2 {
        glam::Vec2::new(self.f32(), self.f32())
    }
}

/// Upper tail of the χ² distribution with `dof` degrees of freedom (Wilson–Hilferty).
pub fn chi2_p_value(x: f64, dof: f64) -> f64 {
    let z = ((x / dof).cbrt() - (1.0 - 2.0 / (9.0 * dof))) / (2.0 / (9.0 * dof)).sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

fn erfc(x: f64) -> f64 {
    // Numerical Recipes' erfcc (Chebyshev fit, |error| < 1.2e-7). Its polynomial in t by
    // Horner's rule, innermost coefficient first: the same operations as the nested form
    // (written as a loop, since rustfmt takes half a minute over the nested expression).
    const C: [f64; 9] = [
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ];
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let inner = C[..8].iter().rev().fold(C[8], |acc, &c| c + t * acc);
    let r = t * (-z * z - 1.265_512_23 + t * inner).exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// χ² test of a direction sampler against its density over the sphere of directions (in the
/// frame where +Z is `up`): `sample` returns a unit direction or `None` (a failed sample), `pdf`
/// its solid-angle density. Returns the p-value of "the samples follow the pdf".
pub fn chi2_directions(
    n: usize,
    mut sample: impl FnMut(&mut Pcg) -> Option<glam::Vec3>,
    pdf: impl Fn(glam::Vec3) -> f32,
    seed: u64,
) -> f64 {
    use std::f32::consts::PI;
    const THETA: usize = 20;
    const PHI: usize = 40;
    let mut observed = vec![0f64; THETA * PHI];
    let mut rng = Pcg::new(seed);
    for _ in 0..n {
        let Some(w) = sample(&mut rng) else { continue };
        let cos = w.z.clamp(-1.0, 1.0);
        let ti = (((1.0 - cos) / 2.0 * THETA as f32) as usize).min(THETA - 1);
        let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
        let pi = ((phi / (2.0 * PI) * PHI as f32) as usize).min(PHI - 1);
        observed[ti * PHI + pi] += 1.0;
    }
    // Expected counts: the pdf integrated over each cell (equal-area in cos θ and φ).
    let sub = 24;
    let cell_area = 4.0 * PI as f64 / (THETA * PHI) as f64;
    let mut expected = vec![0f64; THETA * PHI];
    for ti in 0..THETA {
        for pi in 0..PHI {
            let mut acc = 0.0f64;
            for a in 0..sub {
                for b in 0..sub {
                    let u = (ti as f32 + (a as f32 + 0.5) / sub as f32) / THETA as f32;
                    let v = (pi as f32 + (b as f32 + 0.5) / sub as f32) / PHI as f32;
                    let cos = 1.0 - 2.0 * u;
                    let sin = (1.0 - cos * cos).max(0.0).sqrt();
                    let phi = 2.0 * PI * v;
                    let w = glam::Vec3::new(sin * phi.cos(), sin * phi.sin(), cos);
                    acc += pdf(w) as f64;
                }
            }
            expected[ti * PHI + pi] = acc / (sub * sub) as f64 * cell_area * n as f64;
        }
    }
    // Pool cells with small expectations.
    let mut idx: Vec<usize> = (0..expected.len()).collect();
    idx.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut chi2, mut dof) = (0.0, 0i64);
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for i in idx {
        if expected[i] < 5.0 {
            pool_o += observed[i];
            pool_e += expected[i];
            if pool_e >= 5.0 {
                chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
                dof += 1;
                pool_o = 0.0;
                pool_e = 0.0;
            }
        } else {
            chi2 += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
            dof += 1;
        }
    }
    if pool_e > 0.0 {
        chi2 += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        dof += 1;
    } else if pool_o > 0.0 {
        // Samples where the pdf says there are none.
        return 0.0;
    }
    chi2_p_value(chi2, (dof - 1).max(1) as f64)
}

/// Significance level for each χ² test (a family of tests at 1 % overall).
pub const CHI2_ALPHA: f64 = 1e-4;
