//! Warps from the unit square to the shapes light transport samples, with their densities.

use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, PI};

use glam::{Vec2, Vec3};

/// Concentric map of the square to the unit disk (Shirley and Chiu 1997).
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction on the +Z hemisphere.
pub fn cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// Uniform direction on the unit sphere.
pub fn uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// Uniform direction in the cone of directions within θmax of +Z, given `versine` = 1 − cos θmax.
///
/// Cones are described by their versine rather than their cosine: for the narrow cones of small
/// or distant lights (a 1 cm bulb at 40 m subtends θmax ≈ 1.3e-4 rad) cos θmax rounds to 1 in
/// f32 while the versine stays exact, and so do the sampled angle and the density.
pub fn uniform_cone(u: Vec2, versine: f32) -> Vec3 {
    // 1 − cos θ, uniform in [0, versine]; sin²θ from it without cancellation.
    let one_minus_z = u.x * versine;
    let sin2 = (one_minus_z * (2.0 - one_minus_z)).max(0.0);
    let r = sin2.sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), 1.0 - one_minus_z)
}

/// Solid-angle density of [`uniform_cone`] (zero for an empty cone).
pub fn uniform_cone_pdf(versine: f32) -> f32 {
    if versine > 0.0 {
        1.0 / (2.0 * PI * versine)
    } else {
        0.0
    }
}

/// Whether unit direction `w` lies in the cone around unit `axis` with versine `versine`,
/// tested by the sine of the angle for narrow cones (where the cosine has no precision left).
pub fn in_cone(w: Vec3, axis: Vec3, versine: f32) -> bool {
    let cos = w.dot(axis);
    if versine < 1.0 {
        cos > 0.0 && w.cross(axis).length_squared() <= versine * (2.0 - versine)
    } else {
        cos >= 1.0 - versine
    }
}

/// The versine 1 − cos θ of the half-angle θ of the cone a sphere of `radius` subtends from
/// `dist2` (squared distance to its centre) away: sin²θ / (1 + cos θ), exact for small spheres.
pub fn sphere_cone_versine(radius2: f32, dist2: f32) -> f32 {
    let sin2 = (radius2 / dist2).min(1.0);
    let cos = (1.0 - sin2).max(0.0).sqrt();
    sin2 / (1.0 + cos)
}

/// Uniform barycentrics `(b1, b2)` on a triangle (the weights of its second and third corner),
/// by the low-distortion map of Heitz ("A Low-Distortion Map Between Triangle and Square", 2019).
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    (b1, 1.0 - b0 - b1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warps_land_in_their_domains() {
        for i in 0..64 {
            for j in 0..64 {
                let u = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                assert!(concentric_disk(u).length() <= 1.0 + 1e-6);
                let h = cosine_hemisphere(u);
                assert!(h.z >= 0.0 && (h.length() - 1.0).abs() < 1e-4);
                assert!((uniform_sphere(u).length() - 1.0).abs() < 1e-4);
                assert!(uniform_cone(u, 0.1).z >= 0.9 - 1e-6);
                let (b1, b2) = uniform_triangle(u);
                assert!(b1 >= 0.0 && b2 >= -1e-6 && b1 + b2 <= 1.0 + 1e-6);
            }
        }
    }

    #[test]
    fn narrow_cones_keep_their_precision() {
        // A 1 cm sphere 40 m away: cos θmax is 1 in f32, the versine is not.
        let r = 0.01f32;
        let d = 40.0f32;
        let exact = 1.0 - (1.0 - (r as f64 / d as f64).powi(2)).sqrt();
        let v = sphere_cone_versine(r * r, d * d);
        assert!(((v as f64 - exact) / exact).abs() < 1e-5, "{v} vs {exact}");
        assert!(uniform_cone_pdf(v).is_finite());
        // Samples stay inside the cone and the in-cone test agrees with them.
        let axis = Vec3::Z;
        for i in 0..32 {
            let u = Vec2::new((i as f32 + 0.5) / 32.0, 0.3);
            let w = uniform_cone(u, v);
            assert!(in_cone(w, axis, v * 1.0001), "sample {i} outside");
            let sin = (w.x * w.x + w.y * w.y).sqrt();
            let expected = (u.x as f64 * exact * (2.0 - u.x as f64 * exact)).sqrt();
            assert!((sin as f64 - expected).abs() < 1e-6 * expected.max(1e-3));
        }
        assert!(!in_cone(
            Vec3::new(0.0, 3.0 * r / d, 1.0).normalize(),
            axis,
            v
        ));
    }
}
