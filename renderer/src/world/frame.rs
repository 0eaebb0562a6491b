//! Building the scene of one frame.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Affine3A, DAffine3, Vec2, Vec3};
use rayon::prelude::*;

use super::Scene;
use crate::accel::{Accel, Blas, Instance, Motion};
use crate::camera::Camera;
use crate::geometry::Rgb;
use crate::light::select::LightSelector;
use crate::light::{Light, LightShapeKind, MovingTriangle, SceneSphere, usdlux_radiance};
use crate::scene::{Interpolation, LightShape, MeshDesc, Primvar};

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

/// Sample indices (into `time.samples`) that key a frame's motion: the samples inside the
/// shutter, or the frame's own sample when the shutter is closed.
fn motion_keys(scene: &Scene, frame_index: usize) -> (usize, Vec<usize>) {
    let t = &scene.desc.time;
    let frame = t.frames.get(frame_index).copied().unwrap_or(0.0);
    let frame_key = t.frame_sample_index(frame_index).unwrap_or(0);
    let shutter = scene.desc.camera.as_ref().map_or([0.0; 2], |c| c.shutter);
    let (open, close) = (
        frame + shutter[0].min(shutter[1]),
        frame + shutter[0].max(shutter[1]),
    );
    let keys = t.samples_in(open, close);
    if keys.len() < 2 {
        (frame_key, vec![frame_key])
    } else {
        (frame_key, keys)
    }
}

/// The motion of something placed by `at` over `keys`, with key times relative to the frame's
/// time code `frame` (see [`FrameScene`]).
fn motion(
    scene: &Scene,
    frame: f64,
    keys: &[usize],
    at: impl Fn(usize) -> DAffine3,
    is_static: bool,
) -> Motion {
    let keys = if is_static { &keys[..1] } else { keys };
    let times = keys
        .iter()
        .map(|&k| (scene.desc.time.samples.get(k).copied().unwrap_or(frame) - frame) as f32)
        .collect();
    Motion::new(times, keys.iter().map(|&k| at(k).as_affine3a()).collect())
}

impl Scene {
    /// Builds frame `frame_index` (an index into `desc.time.frames`).
    pub fn frame(&self, frame_index: usize, options: &FrameOptions) -> FrameScene<'_> {
        self.build_frame(frame_index, options, false)
    }

    /// Builds a frame, with only its stable instances and lights when `stable_only`.
    pub(super) fn build_frame(
        &self,
        frame_index: usize,
        options: &FrameOptions,
        stable_only: bool,
    ) -> FrameScene<'_> {
        let desc = &self.desc;
        let (key, keys) = motion_keys(self, frame_index);
        let frame_time = desc.time.frames.get(frame_index).copied().unwrap_or(0.0);

        // Instances: objects, then every visible part of every visible instancer instance.
        let mut instances = Vec::new();
        let mut object_to_instance = vec![None; desc.objects.len()];
        for (oi, o) in desc.objects.iter().enumerate() {
            let shading_static = desc
                .meshes
                .get(o.mesh as usize)
                .is_some_and(|m| m.is_static());
            if !*o.visible.at(key) || stable_only && !(self.in_static_world[oi] && shading_static) {
                continue;
            }
            object_to_instance[oi] = Some(instances.len() as u32);
            instances.push(InstanceData {
                mesh: o.mesh,
                material: o.material,
                path: o.path.clone(),
                motion: motion(
                    self,
                    frame_time,
                    &keys,
                    |k| *o.transform.at(k),
                    o.transform.is_static(),
                ),
                stable: self.in_static_world[oi]
                    && desc
                        .meshes
                        .get(o.mesh as usize)
                        .is_some_and(|m| m.is_static()),
            });
        }
        for ins in &desc.instancers {
            let visible = ins.visible.at(key);
            for (i, &p) in ins.proto_indices.iter().enumerate() {
                if !visible.get(i).copied().unwrap_or(true) {
                    continue;
                }
                let Some(proto) = ins.prototypes.get(p as usize) else {
                    continue;
                };
                let path = ins
                    .instance_paths
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("{}[{i}]", ins.path));
                let inst_material = ins.instance_materials.get(i).copied().flatten();
                for part in &proto.parts {
                    if !*part.visible.at(key) {
                        continue;
                    }
                    let is_static = ins.transforms.is_static() && part.transform.is_static();
                    let stable = is_static
                        && ins.visible.is_static()
                        && part.visible.is_static()
                        && desc
                            .meshes
                            .get(part.mesh as usize)
                            .is_some_and(|m| m.is_static());
                    if stable_only && !stable {
                        continue;
                    }
                    instances.push(InstanceData {
                        mesh: part.mesh,
                        material: part.material.or(inst_material),
                        path: path.clone(),
                        motion: motion(
                            self,
                            frame_time,
                            &keys,
                            |k| ins.transforms.at(k)[i] * *part.transform.at(k),
                            is_static,
                        ),
                        stable,
                    });
                }
            }
        }

        // Bottom levels: static ones were built with the scene; deforming ones now.
        let points: Vec<&[[f32; 3]]> = desc
            .meshes
            .iter()
            .map(|m| m.points.at(key).as_slice())
            .collect();
        let mut used = vec![false; desc.meshes.len()];
        for i in &instances {
            if let Some(u) = used.get_mut(i.mesh as usize) {
                *u = true;
            }
        }
        let mut blas: Vec<Arc<Blas>> = desc
            .meshes
            .par_iter()
            .enumerate()
            .map(|(m, mesh)| match &self.static_blas[m] {
                Some(b) => b.clone(),
                None if used[m] => Arc::new(Blas::build(points[m], &mesh.triangles)),
                None => Arc::new(Blas::default()),
            })
            .collect();
        // The static world is one instance; everything else is placed one by one.
        let static_objects: Vec<bool> = object_to_instance
            .iter()
            .zip(&self.in_static_world)
            .map(|(i, s)| i.is_some() && *s)
            .collect();
        let mut accel_instances = Vec::new();
        let mut accel_to_instance = Vec::new();
        if let Some((world, _)) = &self.static_world {
            accel_instances.push(Instance {
                blas: blas.len() as u32,
                motion: Motion::new(vec![0.0], vec![Affine3A::IDENTITY]),
            });
            accel_to_instance.push(None);
            blas.push(world.clone());
        }
        let merged: std::collections::HashSet<u32> = object_to_instance
            .iter()
            .zip(&static_objects)
            .filter_map(|(i, s)| if *s { *i } else { None })
            .collect();
        for (ii, i) in instances.iter().enumerate() {
            if merged.contains(&(ii as u32)) {
                continue;
            }
            accel_instances.push(Instance {
                blas: i.mesh,
                motion: i.motion.clone(),
            });
            accel_to_instance.push(Some(ii as u32));
        }
        let accel = Accel::build(blas, accel_instances);

        let camera = Camera::new(desc, frame_index, options.resolution);
        let mut bounds = accel.bounds();
        // Lights: UsdLux first, so their indices are stable; emissive triangles after.
        let mut lights = Vec::new();
        let mut stable_lights = Vec::new();
        for l in &desc.lights {
            if !*l.visible.at(key) {
                continue;
            }
            let stable = l.transform.is_static() && l.emission.is_static() && l.visible.is_static();
            if stable_only && !stable {
                continue;
            }
            if let Some(light) = build_light(l, key) {
                lights.push(light);
                stable_lights.push(stable);
            }
        }
        // The sphere lights at infinity start their rays from: the geometry and every light
        // with a shape, not the camera (infinite lights' power grows with its area, and a far
        // camera would starve the local lights of samples).
        for l in &lights {
            bounds = bounds.union(l.bounds());
        }
        let mut emissive = HashMap::new();
        let mut emits = vec![false; instances.len()];
        for (ii, inst) in instances.iter().enumerate() {
            let mesh = &desc.meshes[inst.mesh as usize];
            let m = inst.motion.at(
                (desc.time.samples.get(key).copied().unwrap_or(frame_time) - frame_time) as f32
            );
            // Emitters of an instance moving inside the shutter are placed at each sample's time.
            let motion =
                matches!(inst.motion, Motion::Keys { .. }).then(|| Arc::new(inst.motion.clone()));
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let mat_id = mesh
                    .triangle_materials
                    .get(t)
                    .copied()
                    .flatten()
                    .or(inst.material);
                let material = self.material_arc(mat_id);
                if !material.is_emissive() {
                    continue;
                }
                let pts = points[inst.mesh as usize];
                let object = tri.map(|i| Vec3::from(pts[i as usize]));
                let p = object.map(|c| m.transform_point3(c));
                // A mirroring transform keeps the authored front (see `surface`).
                let cross = (p[1] - p[0]).cross(p[2] - p[0]) * m.matrix3.determinant().signum();
                let area = 0.5 * cross.length();
                if !(area > 0.0) || !area.is_finite() {
                    continue;
                }
                let st = mesh.st.as_ref().map_or([Vec2::ZERO; 3], |s| {
                    [0, 1, 2]
                        .map(|k| primvar_corner(s, mesh, t, k, key).map_or(Vec2::ZERO, Vec2::from))
                });
                let display_color = mesh
                    .display_color
                    .as_ref()
                    .and_then(|d| primvar_corner(d, mesh, t, 0, key).map(Rgb::from));
                let radiance = material.mean_emission(display_color);
                if radiance.max_element() <= 0.0 {
                    continue;
                }
                emissive.insert((ii as u32, t as u32), lights.len() as u32);
                emits[ii] = true;
                stable_lights.push(inst.stable);
                lights.push(Light {
                    shape: LightShapeKind::Triangle {
                        p,
                        normal: cross / (2.0 * area),
                        area,
                        two_sided: mesh.double_sided,
                        moving: motion.as_ref().map(|motion| MovingTriangle {
                            motion: motion.clone(),
                            object,
                        }),
                        st,
                        display_color,
                        material: material.clone(),
                    },
                    radiance,
                    path: inst.path.clone(),
                });
            }
        }
        let sphere = if bounds.is_empty() {
            SceneSphere {
                center: Vec3::ZERO,
                radius: 1.0,
            }
        } else {
            SceneSphere {
                center: bounds.center().into(),
                radius: (0.5 * bounds.extent().length()).max(1e-3),
            }
        };
        let selector = LightSelector::new(&lights, &sphere);
        let shape_lights = lights
            .iter()
            .enumerate()
            .filter(|(_, l)| {
                matches!(
                    l.shape,
                    LightShapeKind::Quad { .. }
                        | LightShapeKind::Disk { .. }
                        | LightShapeKind::Sphere { .. }
                )
            })
            .map(|(i, _)| i as u32)
            .collect();
        let infinite_lights = lights
            .iter()
            .enumerate()
            .filter(|(_, l)| l.is_infinite())
            .map(|(i, _)| i as u32)
            .collect();
        FrameScene {
            scene: self,
            frame_index,
            time: frame_time,
            accel,
            instances,
            lights,
            selector,
            sphere,
            camera,
            stable_lights,
            shape_lights,
            infinite_lights,
            emissive,
            emits,
            points,
            accel_to_instance,
            object_to_instance,
        }
    }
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

/// A UsdLux light placed at sample `key`.
fn build_light(l: &crate::scene::LightDesc, key: usize) -> Option<Light> {
    let m: Affine3A = l.transform.at(key).as_affine3a();
    let emission = l.emission.at(key);
    let base = usdlux_radiance(emission);
    // Emission along local −Z: the normal transforms by the inverse transpose.
    let normal_of = |m: &Affine3A| {
        m.matrix3
            .inverse()
            .transpose()
            .mul_vec3(-Vec3::Z)
            .normalize_or_zero()
    };
    let path = l.path.clone();
    let (shape, radiance) = match &l.shape {
        LightShape::Rect { width, height, .. } => {
            let ex = m.transform_vector3(Vec3::X * *width);
            let ey = m.transform_vector3(Vec3::Y * *height);
            let corner = m.transform_point3(Vec3::new(-width / 2.0, -height / 2.0, 0.0));
            let area = ex.cross(ey).length();
            if !(area > 0.0) {
                return None;
            }
            let r = if l.normalize { base / area } else { base };
            (
                LightShapeKind::Quad {
                    corner,
                    ex,
                    ey,
                    normal: normal_of(&m),
                    area,
                },
                r,
            )
        }
        LightShape::Disk { radius } => {
            let ex = m.transform_vector3(Vec3::X * *radius);
            let ey = m.transform_vector3(Vec3::Y * *radius);
            let area = std::f32::consts::PI * ex.cross(ey).length();
            if !(area > 0.0) {
                return None;
            }
            let r = if l.normalize { base / area } else { base };
            (
                LightShapeKind::Disk {
                    center: m.translation.into(),
                    ex,
                    ey,
                    normal: normal_of(&m),
                    area,
                },
                r,
            )
        }
        LightShape::Sphere {
            radius,
            treat_as_point,
        } => {
            let scale = m.matrix3.determinant().abs().cbrt();
            let r = radius * scale;
            let area = 4.0 * std::f32::consts::PI * r * r;
            let radiance = if l.normalize && area > 0.0 {
                base / area
            } else {
                base
            };
            if *treat_as_point || !(r > 0.0) {
                // A point of the sphere's power: intensity = π r² L.
                let i = radiance * std::f32::consts::PI * r * r;
                let i = if r > 0.0 { i } else { base };
                (
                    LightShapeKind::Point {
                        position: m.translation.into(),
                    },
                    i,
                )
            } else {
                (
                    LightShapeKind::Sphere {
                        center: m.translation.into(),
                        radius: r,
                    },
                    radiance,
                )
            }
        }
        LightShape::Distant { angle } => {
            let toward = normal_of(&m) * -1.0;
            let half = (angle.max(0.0) * 0.5)
                .to_radians()
                .min(std::f32::consts::FRAC_PI_2);
            // 1 − cos θ = 2 sin²(θ/2): exact for the half-degree cones of real suns.
            let versine = 2.0 * (0.5 * half).sin().powi(2);
            if !(versine > 0.0) {
                (
                    LightShapeKind::Distant {
                        toward,
                        versine: 0.0,
                    },
                    base,
                )
            } else {
                let sin2 = versine * (2.0 - versine);
                let r = if l.normalize {
                    base / (std::f32::consts::PI * sin2)
                } else {
                    base
                };
                (LightShapeKind::Distant { toward, versine }, r)
            }
        }
        LightShape::Dome { .. } => (LightShapeKind::Dome, base),
        LightShape::Cylinder { .. } => return None,
    };
    Some(Light {
        shape,
        radiance,
        path,
    })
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

    /// True when some instance that changes over the shot has a cut-out material, or some light
    /// that changes has a shape rays can hit: blockers the multi-frame visibility structure does
    /// not model (it treats every triangle as opaque and holds no light shapes).
    pub fn has_unmodelled_blockers(&self) -> bool {
        let cutout_mover = self.scene.has_cutouts
            && self.instances.iter().any(|i| {
                !i.stable && {
                    let mesh = &self.scene.desc.meshes[i.mesh as usize];
                    std::iter::once(i.material)
                        .chain(mesh.triangle_materials.iter().map(|m| m.or(i.material)))
                        .any(|m| self.scene.material(m).is_cutout())
                }
            });
        cutout_mover || self.shape_lights.iter().any(|&l| !self.light_is_stable(l))
    }

    /// True when nothing but the camera changes over the shot (see [`Scene::is_static_shot`]).
    pub fn scene_is_static(&self) -> bool {
        self.scene.static_shot
    }

    /// True when instance `i` (an index into `instances`) is the same in every frame.
    pub fn instance_is_stable(&self, i: u32) -> bool {
        self.instances.get(i as usize).is_some_and(|i| i.stable)
    }

    /// True when light `l` is the same in every frame.
    pub fn light_is_stable(&self, l: u32) -> bool {
        self.stable_lights.get(l as usize).copied().unwrap_or(false)
    }

    /// True when every light at infinity is the same in every frame.
    pub fn infinite_lights_stable(&self) -> bool {
        self.infinite_lights
            .iter()
            .all(|&l| self.light_is_stable(l))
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
