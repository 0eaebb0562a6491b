//! Lights: UsdLux lights and emissive meshes, placed for one frame.
//!
//! Radiance follows UsdLux: `intensity · 2^exposure · color` (times the black-body colour when
//! `enableColorTemperature` is on), divided by the world-space area for `normalize` on area
//! lights. A `DistantLight` with a non-zero `angle` is a disk of directions of that angular
//! diameter; with `normalize` its `intensity` is the irradiance it gives a perpendicular surface,
//! without it the radiance of the disk. A zero-angle distant light is a delta direction whose
//! intensity is that irradiance. `treatAsPoint` spheres are point lights of the same power. Dome
//! lights are constant (textured domes render their colour only; the scene builder warns).
//!
//! Every light answers the queries the integrators make: sample an incident direction from a
//! point ([`Light::sample_li`]) and its density ([`Light::pdf_li`]), the radiance seen along a ray
//! that hits it, and sample an emitted ray for light subpaths ([`Light::sample_emission`]) with
//! its densities ([`Light::pdf_emission`]). [`select::LightSelector`] picks lights by power
//! (an alias table: constant time whatever the number of lights).

pub mod blackbody;
pub mod select;
mod shapes;

use glam::{Vec2, Vec3};

pub use shapes::{Light, LightShapeKind, MovingTriangle};

use crate::geometry::Rgb;

/// A direction toward a light chosen from a shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    /// Unit direction from the shading point toward the light.
    pub wi: Vec3,
    /// Distance to the sampled point (infinite for lights at infinity).
    pub dist: f32,
    /// Radiance (or for delta lights, the irradiance-like contribution) arriving along `wi`.
    pub li: Rgb,
    /// Solid-angle density of `wi` (1 for delta lights).
    pub pdf: f32,
    pub delta: bool,
    /// The sampled point on the light and its normal (zero for points and infinite lights).
    pub point: Vec3,
    pub normal: Vec3,
}

/// A ray leaving a light, for light subpaths.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    pub origin: Vec3,
    pub dir: Vec3,
    /// Surface normal at the origin (zero for point lights and lights at infinity).
    pub normal: Vec3,
    /// Emitted radiance along `dir` (intensity for point lights, irradiance for delta distant).
    pub le: Rgb,
    /// Density of the origin: per area on the light, or per area of the disk the rays of a
    /// light at infinity start from; 1 for point lights.
    pub pdf_pos: f32,
    /// Density of the direction per solid angle; 1 for delta directions.
    pub pdf_dir: f32,
}

/// The sphere bounding the scene: where rays of lights at infinity start.
#[derive(Clone, Copy, Debug)]
pub struct SceneSphere {
    pub center: Vec3,
    pub radius: f32,
}

impl SceneSphere {
    /// True when a ray from a light at infinity travelling along `dir` can reach `p`: its
    /// origin on the disk of this sphere's radius perpendicular to `dir`, a radius upstream
    /// of the centre (`Light::sample_emission`), so `p` within the disk's radius of the line
    /// through the centre along `dir`, and downstream of the disk.
    pub fn reached_from_infinity(&self, p: Vec3, dir: Vec3) -> bool {
        let v = p - self.center;
        let along = v.dot(dir);
        along > -self.radius && v.length_squared() - along * along <= self.radius * self.radius
    }
}

/// The UsdLux radiance scale of a light's emission parameters.
pub fn usdlux_radiance(e: &crate::scene::LightEmission) -> Rgb {
    let mut c = Vec3::from(e.color) * e.intensity * e.exposure.exp2();
    if let Some(k) = e.color_temperature {
        c *= blackbody::blackbody_rgb(k);
    }
    if c.is_finite() {
        c.max(Vec3::ZERO)
    } else {
        Vec3::ZERO
    }
}

/// Unit-square point to a disk of radius `r` perpendicular to `dir`, centred at `center`.
fn disk_around(center: Vec3, dir: Vec3, r: f32, u: Vec2) -> Vec3 {
    let f = crate::geometry::Frame::from_normal(dir);
    let d = crate::sampling::warp::concentric_disk(u) * r;
    center + f.s * d.x + f.t * d.y
}
