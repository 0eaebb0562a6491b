//! The built scene: what the integrators trace against.
//!
//! [`Scene`] is built once per shot from a [`SceneDesc`]: materials with their textures, one
//! world-space BVH over every object that never moves, deforms or blinks (the static world, in
//! the multi-frame architecture's terms), and a bottom-level BVH for every other mesh whose points
//! do not change. [`Scene::frame`] then builds a
//! [`FrameScene`] for one frame: the deforming meshes' BVHs, the top level over every visible
//! instance with its motion keys inside the shutter, the lights (UsdLux and emissive triangles)
//! and their power distribution, and the camera. Both are immutable and shared by all threads.
//!
//! - [`frame`]: building a [`FrameScene`].
//! - [`surface`]: intersection queries and the shading data at a hit ([`SurfaceHit`]).

mod build;
mod frame;
mod surface;

use std::sync::Arc;

use rayon::prelude::*;

pub use frame::{FrameOptions, FrameScene, InstanceData};
pub use surface::{Intersection, SurfaceHit};

use crate::accel::Blas;
use crate::material::{Material, TextureCache};
use crate::scene::{Animated, LightShape, SceneDesc};

/// The static world's BVH, and per triangle (object index, the mesh's triangle).
pub(crate) type StaticWorld = (Arc<Blas>, Vec<(u32, u32)>);

/// A shot ready to render: the parts built once.
pub struct Scene {
    pub desc: SceneDesc,
    pub(crate) materials: Vec<Arc<Material>>,
    pub(crate) fallback_material: Arc<Material>,
    /// Per mesh: its BVH when its points are static.
    pub(crate) static_blas: Vec<Option<Arc<Blas>>>,
    /// The static world: one BVH in world space over every object that is static in every way,
    /// and for each of its triangles, (object index, the mesh's triangle).
    pub(crate) static_world: Option<StaticWorld>,
    /// Per object: whether it is part of the static world.
    pub(crate) in_static_world: Vec<bool>,
    /// True when some material is a cut-out: rays then look past the holes they hit.
    pub(crate) has_cutouts: bool,
    /// True when nothing but the camera changes over the shot (see [`Scene::is_static_shot`]).
    pub(crate) static_shot: bool,
    /// Per UsdLux light whose emission alone changes, by a positive factor per channel
    /// (`build::emission_scales`): its brightest key's emission (`build::peak_emission`);
    /// `None` for the others.
    pub(crate) scaled_lights: Vec<Option<crate::scene::LightEmission>>,
    /// True when every UsdLux light is the same in every frame but for where it is
    /// (`build::light_only_moves`: such a light is carried into the other frames with the
    /// paths it ends) or its emission, which changes by a positive factor per channel alone
    /// (`build::emission_scales`: its paths are reused scaled); with the pass's light choice
    /// by peak power, which light a sample picks is then the same in every frame. Made once,
    /// the pass asks per frame.
    pub(crate) lights_sample_alike: bool,
    /// True when nothing but the camera and the lights' emission changes over the shot.
    pub(crate) static_geometry: bool,
    /// What the renderer ignores or approximates in this scene, one line each.
    pub warnings: Vec<String>,
}

impl Scene {
    /// Builds materials, textures and the static meshes' BVHs (in parallel).
    pub fn new(desc: SceneDesc) -> Self {
        let mut cache = TextureCache::default();
        let materials: Vec<Arc<Material>> = desc
            .materials
            .iter()
            .map(|m| Arc::new(Material::new(m, &mut cache)))
            .collect();
        let static_blas = desc
            .meshes
            .par_iter()
            .map(|m| match &m.points {
                Animated::Static(p) => Some(Arc::new(Blas::build(p, &m.triangles))),
                Animated::Sampled(_) => None,
            })
            .collect();
        let (static_world, in_static_world) = static_world(&desc);
        let has_cutouts = materials.iter().any(|m| m.is_cutout());
        let static_shot = static_shot(&desc, &in_static_world);
        let samples = desc.time.samples.len();
        let scaled_lights: Vec<_> = desc
            .lights
            .iter()
            .map(|l| {
                build::emission_scales(l, samples)
                    .then(|| build::peak_emission(l, samples))
                    .flatten()
            })
            .collect();
        let lights_sample_alike = desc
            .lights
            .iter()
            .zip(&scaled_lights)
            .all(|(l, scaled)| scaled.is_some() || build::light_only_moves(l, samples));
        let static_geometry = static_shot_of(&desc, &in_static_world, false);
        let mut warnings = cache.warnings;
        warnings.extend(unsupported(&desc));
        Self {
            desc,
            materials,
            fallback_material: Arc::new(Material::fallback()),
            static_blas,
            static_world,
            in_static_world,
            has_cutouts,
            static_shot,
            scaled_lights,
            lights_sample_alike,
            static_geometry,
            warnings,
        }
    }

    /// True when nothing but the camera changes over the shot: every object, instance and light
    /// is placed, shaped, lit and shown the same in every frame. The multi-frame pass then needs
    /// no per-frame visibility beyond the camera's.
    pub fn is_static_shot(&self) -> bool {
        self.static_shot
    }

    /// True when nothing but the camera and the lights' emission changes over the shot: the
    /// multi-frame pass needs no per-frame visibility beyond the camera's.
    pub fn geometry_is_static(&self) -> bool {
        self.static_geometry
    }

    /// True when which light a sample picks, and with what probability, is the same in every
    /// frame (and so is the sphere lights at infinity start from): every UsdLux light shown
    /// the same, and placed the same or only moved (its shape, area and radiance kept:
    /// `build::light_only_moves`; the sphere then bounds the lights that do not move), its
    /// emission fixed or changing by a positive factor per channel alone (the pass's frames
    /// pick such lights by their peak power over the shot: `build::emission_scales`), and
    /// unless nothing but the camera and the lights' emission changes, no emissive surface
    /// and, for a light at infinity (its power grows with the sphere it starts from), a static
    /// world to bound that sphere in every frame ([`Scene::frame_for_reuse`]). The multi-frame
    /// pass takes light tracing's MIS weights from one frame's camera to another's only then.
    pub fn light_sampling_is_stable(&self) -> bool {
        if self.static_shot {
            return true;
        }
        let usdlux_static = self.lights_sample_alike;
        let at_infinity = self.desc.lights.iter().any(|l| {
            matches!(
                l.shape,
                crate::scene::LightShape::Dome { .. } | crate::scene::LightShape::Distant { .. }
            )
        });
        let emissive = self.materials.iter().any(|m| m.is_emissive());
        // Lights at infinity: the pass's frames bound their sphere by the static world
        // (`Scene::frame_for_reuse`), the same in every frame.
        usdlux_static
            && (!emissive || self.static_geometry)
            && (!at_infinity || self.static_world.is_some())
    }

    /// True when some bound material is not plain Lambert ([`Material::is_lambertian`]):
    /// something can focus light, so light tracing onto the lens can find what nothing else
    /// does. (Unbound surfaces' grey fallback, a 4 % dielectric, is not counted.)
    pub fn has_non_lambertian_material(&self) -> bool {
        self.materials.iter().any(|m| !m.is_lambertian())
    }

    /// Frame `frame_index` with only what is the same in every frame of the shot (stable
    /// instances and lights): what blocks a ray in any frame, for the multi-frame pass.
    pub fn stable_frame(&self, frame_index: usize, options: &FrameOptions) -> FrameScene<'_> {
        self.build_frame(frame_index, options, true)
    }

    /// The material with id `id`, or the fallback for unbound surfaces.
    pub fn material(&self, id: Option<u32>) -> &Material {
        self.material_arc(id)
    }

    /// The material `id` as shared (the fallback when `None` or out of range).
    pub(crate) fn material_arc(&self, id: Option<u32>) -> &Arc<Material> {
        id.and_then(|i| self.materials.get(i as usize))
            .unwrap_or(&self.fallback_material)
    }
}

/// Merges every object with a static transform, static visibility (visible) and static points
/// into one world-space BVH.
fn static_world(desc: &SceneDesc) -> (Option<StaticWorld>, Vec<bool>) {
    let is_static: Vec<bool> = desc
        .objects
        .iter()
        .map(|o| {
            o.transform.is_static()
                && matches!(o.visible, Animated::Static(true))
                && desc
                    .meshes
                    .get(o.mesh as usize)
                    .is_some_and(|m| m.points.is_static())
        })
        .collect();
    let mut points = Vec::new();
    let mut triangles = Vec::new();
    let mut map = Vec::new();
    for (oi, o) in desc.objects.iter().enumerate() {
        if !is_static[oi] {
            continue;
        }
        let mesh = &desc.meshes[o.mesh as usize];
        let m = o.transform.at(0).as_affine3a();
        let base = points.len() as u32;
        points.extend(
            mesh.points
                .at(0)
                .iter()
                .map(|p| m.transform_point3(glam::Vec3::from(*p)).to_array()),
        );
        for (t, tri) in mesh.triangles.iter().enumerate() {
            triangles.push(tri.map(|i| i + base));
            map.push((oi as u32, t as u32));
        }
    }
    if triangles.is_empty() {
        return (None, is_static);
    }
    let blas = Arc::new(Blas::build(&points, &triangles));
    (Some((blas, map)), is_static)
}

/// See [`Scene::is_static_shot`].
fn static_shot(desc: &SceneDesc, in_static_world: &[bool]) -> bool {
    static_shot_of(desc, in_static_world, true)
}

/// [`static_shot`], the lights' emission counted only with `emission`.
fn static_shot_of(desc: &SceneDesc, in_static_world: &[bool], emission: bool) -> bool {
    let points_static = |m: u32| desc.meshes.get(m as usize).is_some_and(|m| m.is_static());
    let objects = desc.objects.iter().zip(in_static_world).all(|(o, s)| {
        (*s && points_static(o.mesh)) || matches!(o.visible, Animated::Static(false))
    });
    let instancers = desc.instancers.iter().all(|i| {
        i.transforms.is_static()
            && i.visible.is_static()
            && i.prototypes.iter().all(|p| {
                p.parts.iter().all(|part| {
                    part.transform.is_static()
                        && part.visible.is_static()
                        && points_static(part.mesh)
                })
            })
    });
    let lights = desc.lights.iter().all(|l| {
        l.transform.is_static() && (!emission || l.emission.is_static()) && l.visible.is_static()
    });
    objects && instancers && lights
}

/// One warning per feature of the scene the renderer does not render as authored.
fn unsupported(desc: &SceneDesc) -> Vec<String> {
    let mut w = Vec::new();
    for l in &desc.lights {
        match &l.shape {
            LightShape::Dome { texture: Some(t) } => w.push(format!(
                "{}: textured dome lights are not rendered yet; using its colour without {t}",
                l.path
            )),
            LightShape::Rect {
                texture: Some(t), ..
            } => w.push(format!(
                "{}: rect light textures are not rendered yet; ignoring {t}",
                l.path
            )),
            LightShape::Cylinder { .. } => w.push(format!(
                "{}: cylinder lights are not rendered yet; the light is skipped",
                l.path
            )),
            _ => {}
        }
        if l.emission
            .values()
            .any(|e| e.diffuse != 1.0 || e.specular != 1.0)
        {
            w.push(format!(
                "{}: inputs:diffuse / inputs:specular other than 1 are ignored",
                l.path
            ));
        }
    }
    w
}
