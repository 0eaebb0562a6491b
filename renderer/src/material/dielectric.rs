//! A smooth dielectric interface: Fresnel reflection and refraction (a delta BSDF).
//!
//! UsdPreviewSurface describes transmission by `opacity` below 1 (without an
//! `opacityThreshold`) and the `ior`: Reel blends the opaque surface with weight `opacity` and
//! this interface with weight `1 − opacity`, so `opacity = 0` is clear glass. Directions are in
//! the shading frame with `wo` above the surface (`z > 0`). `eta` is the relative index of
//! refraction across the interface seen from `wo`'s side: `ior` entering the object (`wo` on
//! the side its normal points to), `1 / ior` leaving it.

use glam::Vec3;

/// Unpolarised Fresnel reflectance of a dielectric interface for a ray arriving with cosine
/// `cos_i` (> 0) to the normal, relative index `eta`; 1 under total internal reflection.
pub fn fresnel(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_par * r_par + r_perp * r_perp)
}

/// The refracted direction of `wo` (local, `z > 0`) through an interface of relative index
/// `eta`, below the surface; `None` under total internal reflection.
pub fn refract(wo: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = wo.z;
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(Vec3::new(-wo.x / eta, -wo.y / eta, -cos_t).normalize())
}

/// One sampled event at the interface: the direction, `f·|cos θi|/pdf` for radiance, the
/// discrete probability of the event, whether it refracted, and the relative index the path
/// crossed (1 when it reflected).
#[derive(Clone, Copy, Debug)]
pub struct Event {
    pub wi: Vec3,
    pub weight: f32,
    pub probability: f32,
    pub refracted: bool,
    pub eta: f32,
}

/// Chooses reflection with the Fresnel probability, refraction otherwise (`u` in [0, 1)).
/// Refraction scales radiance by `1 / eta²` (radiance is compressed into the smaller solid
/// angle of the denser medium); light paths, which carry importance, undo that.
pub fn sample(wo: Vec3, eta: f32, u: f32) -> Option<Event> {
    if !(wo.z > 0.0) || !(eta > 0.0) {
        return None;
    }
    let f = fresnel(wo.z, eta);
    if u < f {
        return Some(Event {
            wi: Vec3::new(-wo.x, -wo.y, wo.z),
            weight: 1.0,
            probability: f,
            refracted: false,
            eta: 1.0,
        });
    }
    let wi = refract(wo, eta)?;
    Some(Event {
        wi,
        weight: 1.0 / (eta * eta),
        probability: 1.0 - f,
        refracted: true,
        eta,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_matches_known_values() {
        // Normal incidence: ((η − 1)/(η + 1))².
        assert!((fresnel(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
        // Index-matched: no reflection.
        assert!(fresnel(0.3, 1.0).abs() < 1e-6);
        // Brewster's angle (tan θ = η): the parallel part vanishes, R = r_perp² / 2.
        let theta = 1.5f32.atan();
        let (ci, st) = (theta.cos(), theta.sin() / 1.5);
        let ct = (1.0 - st * st).sqrt();
        let rp = (ci - 1.5 * ct) / (ci + 1.5 * ct);
        assert!((fresnel(ci, 1.5) - 0.5 * rp * rp).abs() < 1e-6);
        // Beyond the critical angle inside glass: total internal reflection.
        assert_eq!(fresnel(0.5, 1.0 / 1.5), 1.0);
        assert!(refract(Vec3::new(0.866, 0.0, 0.5), 1.0 / 1.5).is_none());
    }

    #[test]
    fn refraction_obeys_snell_and_reverses() {
        for (x, eta) in [(0.3f32, 1.5f32), (0.7, 1.33), (0.5, 1.0 / 1.5)] {
            let wo = Vec3::new(x, 0.1, (1.0 - x * x - 0.01).sqrt());
            let Some(wt) = refract(wo, eta) else { continue };
            let sin_i = (1.0 - wo.z * wo.z).sqrt();
            let sin_t = (1.0 - wt.z * wt.z).sqrt();
            assert!((sin_i - eta * sin_t).abs() < 1e-5, "Snell");
            // Going back through the interface returns the original direction.
            let back = refract(-wt, 1.0 / eta).unwrap();
            assert!((back + wo).length() < 1e-5, "{back} vs {wo}");
        }
    }

    /// Clear glass placed in a frame, seen from outside (`entering`) or inside.
    fn glass(entering: bool, ior: f32, n: Vec3) -> crate::material::Bsdf {
        use crate::material::bsdf::{Lobes, Transmission};
        crate::material::Bsdf::new(
            crate::geometry::Frame::from_normal(n),
            n,
            Lobes {
                diffuse: Vec3::ZERO,
                f0: Vec3::ZERO,
                roughness: 0.5,
                clearcoat: 0.0,
                clearcoat_roughness: 0.0,
            },
            Transmission {
                weight: 1.0,
                eta: if entering { ior } else { 1.0 / ior },
            },
        )
    }

    #[test]
    fn glass_reflects_and_transmits_everything() {
        // White furnace of the interface: reflection + transmission = 1 for importance (the
        // 1/η² of radiance divided out), from both sides, at every angle; never a lost sample.
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        let f = crate::geometry::Frame::from_normal(n);
        for entering in [true, false] {
            for ior in [1.0f32, 1.33, 1.5, 2.4] {
                let b = glass(entering, ior, n);
                for i in 0..16 {
                    let cos = (i as f32 + 0.5) / 16.0;
                    let wo = f.to_world(Vec3::new((1.0 - cos * cos).sqrt(), 0.0, cos));
                    let (mut energy, mut reflected, k) = (0.0f64, 0.0f64, 4096);
                    for j in 0..k {
                        let u = (j as f32 + 0.5) / k as f32;
                        let s = b.sample(wo, u, glam::Vec2::splat(0.5)).expect("a sample");
                        assert!(s.delta);
                        let w = s.f.x * b.cos(s.wi) / s.pdf * s.eta * s.eta;
                        energy += w as f64;
                        if s.wi.dot(n) > 0.0 {
                            reflected += 1.0;
                            assert!((s.wi.dot(n) - cos).abs() < 1e-5, "mirror angle");
                        }
                    }
                    let energy = energy / k as f64;
                    assert!(
                        (energy - 1.0).abs() < 1e-4,
                        "{entering} {ior} {cos}: {energy}"
                    );
                    let expected = fresnel(cos, b.transmission.eta) as f64;
                    assert!(
                        (reflected / k as f64 - expected).abs() < 2.0 / k as f64,
                        "{entering} {ior} {cos}: reflected {} vs F {expected}",
                        reflected / k as f64
                    );
                }
            }
        }
    }
}
