//! The scene of one frame ([`FrameScene`]) and what it answers about itself; `build.rs`
//! builds it.

use std::collections::HashMap;

use super::Scene;
use crate::accel::{Accel, Motion};
use crate::camera::Camera;
use crate::light::select::LightSelector;
use crate::light::{Light, SceneSphere};
use crate::scene::{Interpolation, MeshDesc, Primvar};

/// Per-frame choices that are not part of the scene.
#[derive(Clone, Debug)]
pub struct FrameOptions {
    /// Image size in pixels.
    pub resolution: [u32; 2],
}

/// What a top-level instance is, besides its geometry.
#[derive(Clone, Debug)]
pub struct InstanceData {
    pub mesh: u32,
    /// The material of triangles without a subset binding.
    pub material: Option<u32>,
    /// The prim this instance renders: an object's path, or an instancer's (with `[i]`).
    pub path: String,
    pub motion: Motion,
    /// True when the instance is the same in every frame of the shot: static placement,
    /// points and visibility. The multi-frame pass reuses paths only through such geometry.
    pub stable: bool,
}

/// Everything traced in one frame.
///
/// Times inside a frame (ray times, motion keys, camera poses, the shutter) are time codes
/// relative to the frame's own time code [`FrameScene::time`]: an f32 offset keeps sub-frame
/// precision at frame 86400 as at frame 1.
pub struct FrameScene<'a> {
    pub scene: &'a Scene,
    /// Index into the scene's frames.
    pub frame_index: usize,
    /// The frame's time code.
    pub time: f64,
    pub accel: Accel,
    pub instances: Vec<InstanceData>,
    pub lights: Vec<Light>,
    pub selector: LightSelector,
    pub sphere: SceneSphere,
    pub camera: Camera,
    /// Per light: true when it is the same in every frame of the shot (a UsdLux light with
    /// static placement, emission and visibility, or an emissive triangle of a stable
    /// instance).
    pub stable_lights: Vec<bool>,
    /// Per UsdLux light (first in `lights`): its emission alone changes over the shot, by a
    /// positive factor per channel (`build::emission_scales`): a path it ends is reused in the
    /// pass, scaled by its radiance there over here.
    pub(crate) scaled_lights: Vec<bool>,
    /// Lights that rays can hit as shapes (rect, disk, sphere).
    pub(crate) shape_lights: Vec<u32>,
    /// Lights at infinity.
    pub(crate) infinite_lights: Vec<u32>,
    /// (instance, triangle) of an emissive triangle → its light.
    pub(crate) emissive: HashMap<(u32, u32), u32>,
    /// Per instance: true when any of its triangles is in `emissive` (most hits skip the map).
    pub(crate) emits: Vec<bool>,
    /// Per mesh: its points this frame (object space).
    pub(crate) points: Vec<&'a [[f32; 3]]>,
    /// Per accel instance: its entry in `instances`, or `None` for the static world.
    pub(crate) accel_to_instance: Vec<Option<u32>>,
    /// Per object: its entry in `instances` (when visible this frame).
    pub(crate) object_to_instance: Vec<Option<u32>>,
}

/// A primvar's value at corner `k` of triangle `t`, at sample `key`.
pub(crate) fn primvar_corner<T: Copy>(
    pv: &Primvar<T>,
    mesh: &MeshDesc,
    t: usize,
    k: usize,
    key: usize,
) -> Option<T> {
    let values = pv.values.at(key);
    let i = match pv.interpolation {
        Interpolation::Constant => 0,
        Interpolation::Uniform => mesh.face_of(t),
        Interpolation::Vertex => *mesh.triangles.get(t)?.get(k)? as usize,
        Interpolation::FaceVarying => 3 * t + k,
    };
    values.get(i).copied()
}

impl FrameScene<'_> {
    /// The instances that change over the shot, as the multi-frame visibility structure takes
    /// them: (index into `instances`, bottom level, placement at the frame's time code).
    pub fn dynamic_instances(&self) -> Vec<crate::accel::mfvds::DynamicInstance> {
        let levels = self.accel.bottom_levels();
        self.accel
            .instances()
            .iter()
            .zip(&self.accel_to_instance)
            .filter_map(|(a, i)| {
                let i = (*i)?;
                if self.instances[i as usize].stable {
                    return None;
                }
                Some(crate::accel::mfvds::DynamicInstance {
                    id: i,
                    blas: levels.get(a.blas as usize)?.clone(),
                    world_from_object: a.motion.at(0.0),
                })
            })
            .collect()
    }

    /// True when some instance that changes over the shot has a cut-out material: blockers the
    /// multi-frame visibility structure does not model (it treats every triangle as opaque).
    /// (The shapes of lights that change are tested frame by frame beside it:
    /// [`FrameScene::a_changing_light_blocks`].)
    pub fn has_unmodelled_blockers(&self) -> bool {
        self.scene.has_cutouts
            && self.instances.iter().any(|i| {
                !i.stable && {
                    let mesh = &self.scene.desc.meshes[i.mesh as usize];
                    std::iter::once(i.material)
                        .chain(mesh.triangle_materials.iter().map(|m| m.or(i.material)))
                        .any(|m| self.scene.material(m).is_cutout())
                }
            })
    }

    /// True when some light that changes over the shot has a shape rays can hit.
    pub fn has_changing_light_shapes(&self) -> bool {
        self.shape_lights
            .iter()
            .any(|&l| self.light_shape_changes(l))
    }

    /// True when light `l` is placed or shown differently in some frame (one whose emission
    /// alone changes keeps its shape: the frame of what never changes holds it).
    fn light_shape_changes(&self, l: u32) -> bool {
        !self.light_is_stable(l) && !self.light_is_scaled(l)
    }

    /// True when the shape of a light that changes over the shot, as this frame places it,
    /// blocks `ray` (what a frame of only the stable lights, [`Scene::stable_frame`], leaves
    /// out of [`FrameScene::unoccluded`]).
    pub fn a_changing_light_blocks(&self, ray: &crate::geometry::Ray) -> bool {
        self.shape_lights.iter().any(|&l| {
            self.light_shape_changes(l) && self.lights[l as usize].intersect(ray).is_some()
        })
    }

    /// True when nothing but the camera changes over the shot (see [`Scene::is_static_shot`]).
    pub fn scene_is_static(&self) -> bool {
        self.scene.static_shot
    }

    /// True when nothing but the camera and the lights' emission changes over the shot
    /// ([`Scene::geometry_is_static`]): no segment is blocked in one frame and clear in another.
    pub fn geometry_is_static(&self) -> bool {
        self.scene.static_geometry
    }

    /// True when instance `i` (an index into `instances`) is the same in every frame.
    pub fn instance_is_stable(&self, i: u32) -> bool {
        self.instances.get(i as usize).is_some_and(|i| i.stable)
    }

    /// True when light `l` is the same in every frame.
    pub fn light_is_stable(&self, l: u32) -> bool {
        self.stable_lights.get(l as usize).copied().unwrap_or(false)
    }

    /// True when light `l`'s emission alone changes over the shot, by a positive factor per
    /// channel (its paths are reused scaled: `scaled_lights`).
    pub fn light_is_scaled(&self, l: u32) -> bool {
        self.scaled_lights.get(l as usize).copied().unwrap_or(false)
    }

    /// True when every light at infinity is the same in every frame.
    pub fn infinite_lights_stable(&self) -> bool {
        self.infinite_lights
            .iter()
            .all(|&l| self.light_is_stable(l))
    }

    /// True when the background can be reused: there are lights at infinity, the same in
    /// every frame or scaling together (`Scene::scaled_lights`).
    pub fn infinite_lights_reusable(&self) -> bool {
        !self.infinite_lights.is_empty()
            && (self.infinite_lights_stable()
                || self
                    .infinite_lights
                    .iter()
                    .all(|&l| self.light_is_scaled(l)))
    }

    /// Sample index (into `time.samples`) of this frame.
    pub fn sample_key(&self) -> usize {
        self.scene
            .desc
            .time
            .frame_sample_index(self.frame_index)
            .unwrap_or(0)
    }
}
