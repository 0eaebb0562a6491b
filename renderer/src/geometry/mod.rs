//! Geometric basics shared by every stage of the renderer: rays, axis-aligned boxes, orthonormal
//! frames and the robust offset of ray origins off surfaces.

mod aabb;
mod frame;
mod motion;
mod ray;

pub use aabb::Aabb;
pub use frame::Frame;
pub use motion::Motion;
pub use ray::{Ray, offset_origin};

/// RGB radiance, throughput or reflectance, in linear Rec.709.
pub type Rgb = glam::Vec3;

/// Luminance of a linear Rec.709 colour.
pub fn luminance(c: Rgb) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// True when every component is finite.
pub fn is_finite(c: Rgb) -> bool {
    c.is_finite()
}
