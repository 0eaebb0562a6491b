//! Every feature the README promises, rendered once against an expectation computed here,
//! independently of the renderer's own code: PointInstancer per-instance materials, deforming
//! meshes, 16-bit PNG and JPEG textures, `colorTemperature` (against Planck's law integrated over
//! the tabulated CIE 1931 observer), normalized disk and sphere lights (against their closed
//! forms), perceptual roughness (α = roughness²) and the metallic workflow's F0.
//!
//! The scenes are lit by delta lights wherever they can be, so that most estimates are exact
//! per sample and the tolerances are tight; each statistical check comes with a negative control
//! (the same check on a deliberately wrong variant fails), so a loose tolerance would show.

pub(crate) use std::f64::consts::PI;
pub(crate) use std::path::Path;

pub(crate) use glam::{DAffine3, DVec3, Vec2, Vec3};
pub(crate) use renderer::aov::Aov;
pub(crate) use renderer::film::Film;
pub(crate) use renderer::geometry::Rgb;
pub(crate) use renderer::integrator::{
    IntegratorKind, RenderSettings, render_frame, render_frame_with_aovs,
};
pub(crate) use renderer::light::blackbody::blackbody_rgb;
pub(crate) use renderer::material::{Lobes, Material, ShadingContext, TextureCache};
pub(crate) use renderer::scene::{
    Animated, CameraDesc, Input, InstancerDesc, Interpolation, LensDesc, LightShape, MaterialDesc,
    Primvar, Projection, PrototypeDesc, PrototypePart, SceneDesc, TextureDesc, TimeDesc, Wrap,
};
pub(crate) use renderer::scenes;
pub(crate) use renderer::scenes::transport::ggx;
pub(crate) use renderer::world::{FrameOptions, Scene};

pub(crate) use crate::util::settings;

mod color;
mod instancing;
mod lights;
mod specular;
mod textures;

// ---------------------------------------------------------------------------------------------
// Shared scene pieces

fn pt(spp: u32) -> RenderSettings {
    settings(IntegratorKind::Pt, spp, 1)
}

/// Renders frame `index` of `desc` (beauty and coverage).
fn film_at(desc: &SceneDesc, index: usize, s: &RenderSettings) -> Film {
    let scene = Scene::new(desc.clone());
    let frame = scene.frame(
        index,
        &FrameOptions {
            resolution: desc.render.resolution,
        },
    );
    render_frame(&frame, s, &|_, _| {}).film
}

/// A camera at `transform` (looking down its −Z) with the given lens and film back.
fn camera(
    transform: DAffine3,
    projection: Projection,
    focal: f32,
    aperture: [f32; 2],
) -> CameraDesc {
    CameraDesc {
        path: "/Camera".into(),
        transform: Animated::Static(transform),
        projection,
        lens: Animated::Static(LensDesc {
            focal_length_mm: focal,
            horizontal_aperture_mm: aperture[0],
            vertical_aperture_mm: aperture[1],
            horizontal_aperture_offset_mm: 0.0,
            vertical_aperture_offset_mm: 0.0,
            clipping_range_m: [0.001, 1e6],
            f_stop: 0.0,
            focus_distance_m: 1.0,
        }),
        shutter: [0.0, 0.0],
        exposure: Animated::Static(1.0),
    }
}

/// A zero-angle distant light shining along −Z (onto cards facing +Z): irradiance `e` on them.
fn sun_along_minus_z(e: f32) -> renderer::scene::LightDesc {
    let shape = LightShape::Distant { angle: 0.0 };
    scenes::light("/Sun", shape, DAffine3::IDENTITY, e, false)
}

/// A card facing +Z: `x0..x1 × y0..y1` at depth `z`.
fn card(path: &str, x: [f32; 2], y: [f32; 2], z: f32) -> renderer::scene::MeshDesc {
    scenes::quad(
        path,
        [
            [x[0], y[0], z],
            [x[1], y[0], z],
            [x[1], y[1], z],
            [x[0], y[1], z],
        ],
    )
}

/// Raster position of camera-space point `p` for a camera at the origin looking down −Z with a
/// 36 × 36 mm back and a `focal` mm lens on a square image of `n` pixels.
fn raster(p: Vec3, focal: f32, n: u32) -> Vec2 {
    let k = focal / 18.0;
    let ndc = Vec2::new(p.x / -p.z, p.y / -p.z) * k;
    Vec2::new((ndc.x + 1.0) * 0.5, (1.0 - ndc.y) * 0.5) * n as f32
}

/// Coverage-weighted centroid (pixels, y down) and covered area (pixels²) of the pixels that
/// `keep` selects.
fn coverage(film: &Film, keep: impl Fn(usize) -> bool) -> (Vec2, f32) {
    let (mut sum, mut area) = (Vec2::ZERO, 0.0);
    for i in 0..film.counts.len() {
        let a = film.alpha(i);
        if a > 0.0 && keep(i) {
            let (x, y) = (i as u32 % film.width, i as u32 / film.width);
            sum += a * Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
            area += a;
        }
    }
    (sum / area, area)
}

// ---------------------------------------------------------------------------------------------
// 1. PointInstancer with per-instance materials

/// Mean rendered radiance over the image.
fn mean_radiance(film: &Film) -> Rgb {
    film.beauty().iter().copied().sum::<Rgb>() / film.counts.len() as f32
}
