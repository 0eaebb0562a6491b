//! A camera sample's first hit: what it contributes to every AOV.

use glam::{Vec2, Vec3};

use super::{Aov, MotionVectors};
use crate::camera::CameraRay;
use crate::geometry::Rgb;
use crate::material::Bsdf;
use crate::world::{FrameScene, Intersection};

/// What one camera sample's first hit contributes to the AOVs.
#[derive(Clone, Copy, Debug)]
pub struct FirstHit {
    pub albedo: Rgb,
    /// Shading normal, world space.
    pub n: Vec3,
    /// Shading normal, camera space.
    pub n_eye: Vec3,
    pub p: Vec3,
    /// Distance along the view axis (∞ for a miss).
    pub z: f32,
    /// Film motion over one time code, pixels.
    pub motion: Vec2,
    pub emission: Rgb,
    /// The instance (index into the frame's instances), the material and the authored face
    /// hit (`None` for a miss or a light's shape).
    pub instance: Option<u32>,
    pub material: Option<u32>,
    pub element: Option<u32>,
}

impl FirstHit {
    const MISS: FirstHit = FirstHit {
        albedo: Rgb::ZERO,
        n: Vec3::ZERO,
        n_eye: Vec3::ZERO,
        p: Vec3::ZERO,
        z: f32::INFINITY,
        motion: Vec2::ZERO,
        emission: Rgb::ZERO,
        instance: None,
        material: None,
        element: None,
    };

    /// The sample's value for an averaged or nearest AOV, as up to three floats (the ids are
    /// counted, see [`FirstHit::id`]).
    pub fn value(&self, aov: Aov) -> [f32; 3] {
        match aov {
            Aov::Albedo => self.albedo.to_array(),
            Aov::N => self.n.to_array(),
            Aov::Neye => self.n_eye.to_array(),
            Aov::P => self.p.to_array(),
            Aov::Z => [self.z, 0.0, 0.0],
            Aov::Motion => [self.motion.x, self.motion.y, 0.0],
            Aov::Emission => self.emission.to_array(),
            _ => [0.0; 3],
        }
    }

    /// The sample's id for an id AOV.
    pub fn id(&self, aov: Aov) -> Option<u32> {
        match aov {
            Aov::PrimId | Aov::CryptoObject => self.instance,
            Aov::MaterialId | Aov::CryptoMaterial => self.material,
            Aov::ElementId => self.element,
            _ => None,
        }
    }
}

/// The first-hit data of camera ray `cam`; `motion` carries the hit point to the film one time
/// code later.
pub fn first_hit(frame: &FrameScene, motion: &MotionVectors, cam: &CameraRay) -> FirstHit {
    first_hit_of(frame, motion, cam, frame.intersect(&cam.ray).as_ref(), None)
}

/// [`first_hit`] from what the camera ray hit, when the integrator traced it already, and the
/// BSDF it built there toward the camera (`None`: built here).
pub fn first_hit_of(
    frame: &FrameScene,
    motion: &MotionVectors,
    cam: &CameraRay,
    isect: Option<&Intersection>,
    bsdf: Option<&Bsdf>,
) -> FirstHit {
    let dir = cam.ray.dir.normalize();
    let Some(isect) = isect else {
        return FirstHit {
            emission: frame.escaped(dir) * frame.camera.exposure(),
            ..FirstHit::MISS
        };
    };
    let depth = |p: Vec3| (p - cam.lens).dot(cam.forward);
    let eye = |n: Vec3| {
        frame
            .camera
            .camera_from_world(cam.ray.time)
            .transform_vector3(n)
    };
    match *isect {
        Intersection::Light { light, p, n, .. } => FirstHit {
            p,
            n,
            n_eye: eye(n),
            z: depth(p),
            emission: frame.lights[light as usize].radiance_at(n, -dir, Vec2::ZERO)
                * frame.camera.exposure(),
            ..FirstHit::MISS
        },
        Intersection::Surface(ref s) => {
            let built;
            let bsdf = match bsdf {
                Some(b) => b,
                None => {
                    built = s.bsdf(-dir);
                    &built
                }
            };
            let mesh = frame.instances[s.instance as usize].mesh;
            let face = frame.scene.desc.meshes[mesh as usize].face_of(s.prim as usize);
            FirstHit {
                instance: Some(s.instance),
                material: s.material_id,
                element: Some(face as u32),
                albedo: bsdf.lobes.albedo(),
                n: bsdf.frame.n,
                n_eye: eye(bsdf.frame.n),
                p: s.p,
                z: depth(s.p),
                motion: motion.at(s.instance, s.p, cam.ray.time),
                emission: s.emission(frame, -dir) * frame.camera.exposure(),
            }
        }
    }
}
