//! Building the scene of one frame from the shot: its instances placed at the frame's motion
//! keys, the frame's acceleration structure (the static world built once per shot, the rest
//! placed one by one), its camera and its lights (UsdLux lights, then emissive triangles).

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Affine3A, DAffine3, Vec2, Vec3};
use rayon::prelude::*;

use super::Scene;
use super::frame::{FrameOptions, FrameScene, InstanceData, primvar_corner};
use crate::accel::{Accel, Blas, Instance, Motion};
use crate::camera::Camera;
use crate::geometry::{Aabb, Rgb, luminance};
use crate::light::select::LightSelector;
use crate::light::{Light, LightShapeKind, MovingTriangle, SceneSphere, usdlux_radiance};
use crate::scene::{InstancerDesc, LightShape, PrototypePart, SceneDesc};

/// Sample indices (into `time.samples`) that key a frame's motion: the samples inside the
/// shutter, or the frame's own sample when the shutter is closed.
fn motion_keys(scene: &Scene, frame_index: usize) -> (usize, Vec<usize>) {
    let shutter = scene.desc.camera.as_ref().map_or([0.0; 2], |c| c.shutter);
    scene.desc.time.shutter_keys(frame_index, shutter)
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

/// A frame's instances: what renders, and per object its entry (when visible this frame).
struct Placed {
    instances: Vec<InstanceData>,
    object_to_instance: Vec<Option<u32>>,
}

/// A frame's lights with their stability, and which triangles emit as which light.
struct FrameLights {
    lights: Vec<Light>,
    stable: Vec<bool>,
    /// Per UsdLux light whose emission alone changes, by a positive factor per channel
    /// ([`emission_scales`]): the light as its brightest key shows it (what the pass picks it
    /// by: the same in every frame); `None` for the others.
    peak: Vec<Option<Light>>,
    /// (instance, triangle) of an emissive triangle → its light.
    emissive: HashMap<(u32, u32), u32>,
    /// Per instance: true when any of its triangles emits.
    emits: Vec<bool>,
}

impl Scene {
    /// Builds frame `frame_index` (an index into `desc.time.frames`).
    pub fn frame(&self, frame_index: usize, options: &FrameOptions) -> FrameScene<'_> {
        self.build_frame(frame_index, options, false)
    }

    /// Builds frame `frame_index` for the multi-frame pass: as [`Scene::frame`], but the sphere
    /// lights at infinity start from (and so their power, and every light's selection
    /// probability) bounds only what is the same in every frame — the static world and the
    /// UsdLux lights — so it does not change from frame to frame while geometry moves. Light
    /// paths from infinity then cover the static world's sphere; what moves outside its reach
    /// (`SceneSphere::reached_from_infinity`) is lit through the other strategies, whose MIS
    /// weights count the light subpaths from infinity as taking nothing there
    /// (`Bdpt::mis_parts_of`), and the shift carries no light subpath's vertex there.
    pub fn frame_for_reuse(&self, frame_index: usize, options: &FrameOptions) -> FrameScene<'_> {
        self.build_frame_with(frame_index, options, false, true)
    }

    /// Builds a frame, with only its stable instances and lights when `stable_only`.
    pub(super) fn build_frame(
        &self,
        frame_index: usize,
        options: &FrameOptions,
        stable_only: bool,
    ) -> FrameScene<'_> {
        self.build_frame_with(frame_index, options, stable_only, false)
    }

    /// [`Scene::build_frame`]; with `stable_sphere`, the sphere of [`Scene::frame_for_reuse`].
    fn build_frame_with(
        &self,
        frame_index: usize,
        options: &FrameOptions,
        stable_only: bool,
        stable_sphere: bool,
    ) -> FrameScene<'_> {
        let desc = &self.desc;
        let (key, keys) = motion_keys(self, frame_index);
        let frame_time = desc.time.frames.get(frame_index).copied().unwrap_or(0.0);
        let Placed {
            instances,
            object_to_instance,
        } = self.place_instances(key, &keys, frame_time, stable_only);
        let points: Vec<&[[f32; 3]]> = desc
            .meshes
            .iter()
            .map(|m| m.points.at(key).as_slice())
            .collect();
        let (accel, accel_to_instance) = self.frame_accel(&instances, &object_to_instance, &points);
        let camera = Camera::new(desc, frame_index, options.resolution);
        let mut lights = self.usdlux_lights(key, stable_only);
        // The sphere lights at infinity start their rays from: the geometry and every light
        // with a shape, not the camera (infinite lights' power grows with its area, and a far
        // camera would starve the local lights of samples).
        let geometry = match (&self.static_world, stable_sphere) {
            (Some((world, _)), true) if !self.static_shot => world.bounds(),
            _ => accel.bounds(),
        };
        // For the pass, only the lights that are the same in every frame (one that moves would
        // move the sphere, and with it the power of the lights at infinity).
        let bounds = lights
            .lights
            .iter()
            .zip(&lights.stable)
            .filter(|&(_, &stable)| stable || !stable_sphere || self.static_shot)
            .fold(geometry, |b, (l, _)| b.union(l.bounds()));
        self.add_emissive_triangles(key, frame_time, &instances, &points, &mut lights);
        let FrameLights {
            lights,
            stable: stable_lights,
            peak,
            emissive,
            emits,
        } = lights;
        let sphere = scene_sphere(bounds);
        // For the pass, lights whose emission alone changes are picked by their peak power
        // over the shot: which light a sample picks, and with what probability, is then the
        // same in every frame (`Scene::light_sampling_is_stable`).
        let scaled_lights: Vec<bool> = peak.iter().map(Option::is_some).collect();
        let selector = if stable_sphere && scaled_lights.contains(&true) {
            LightSelector::from_powers(
                lights
                    .iter()
                    .enumerate()
                    .map(|(i, l)| {
                        let by = peak.get(i).and_then(Option::as_ref).unwrap_or(l);
                        luminance(by.power(&sphere))
                    })
                    .collect(),
            )
        } else {
            LightSelector::new(&lights, &sphere)
        };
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
            scaled_lights,
            shape_lights,
            infinite_lights,
            emissive,
            emits,
            points,
            accel_to_instance,
            object_to_instance,
        }
    }

    /// The instances of the frame at sample `key` (motion over `keys`): objects, then every
    /// visible part of every visible instancer instance; only the stable ones when
    /// `stable_only`.
    fn place_instances(
        &self,
        key: usize,
        keys: &[usize],
        frame_time: f64,
        stable_only: bool,
    ) -> Placed {
        let desc = &self.desc;
        let mut instances = Vec::new();
        let mut object_to_instance = vec![None; desc.objects.len()];
        for (oi, o) in desc.objects.iter().enumerate() {
            let stable = object_is_stable(desc, &self.in_static_world, oi);
            if !*o.visible.at(key) || stable_only && !stable {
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
                    keys,
                    |k| *o.transform.at(k),
                    o.transform.is_static(),
                ),
                stable,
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
                    let stable = part_is_stable(desc, ins, part);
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
                            keys,
                            |k| ins.transforms.at(k)[i] * *part.transform.at(k),
                            is_static,
                        ),
                        stable,
                    });
                }
            }
        }

        Placed {
            instances,
            object_to_instance,
        }
    }

    /// The frame's two-level structure over `instances` (with `points`, the meshes' points
    /// this frame), and per accel instance its entry in `instances` (`None`: the static world).
    fn frame_accel(
        &self,
        instances: &[InstanceData],
        object_to_instance: &[Option<u32>],
        points: &[&[[f32; 3]]],
    ) -> (Accel, Vec<Option<u32>>) {
        let desc = &self.desc;
        // Bottom levels: static ones were built with the scene; deforming ones now.
        let mut used = vec![false; desc.meshes.len()];
        for i in instances {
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

        (accel, accel_to_instance)
    }

    /// The UsdLux lights visible at sample `key` (only the stable ones when `stable_only`),
    /// first in the frame's light list so their indices are stable.
    fn usdlux_lights(&self, key: usize, stable_only: bool) -> FrameLights {
        let desc = &self.desc;
        let mut lights = Vec::new();
        let mut stable_lights = Vec::new();
        let mut peak = Vec::new();
        for (d, l) in desc.lights.iter().enumerate() {
            if !*l.visible.at(key) {
                continue;
            }
            let stable = l.transform.is_static() && l.emission.is_static() && l.visible.is_static();
            // (Where every light samples alike, one whose emission alone changes.)
            let brightest = self.scaled_lights[d].filter(|_| self.lights_sample_alike);
            let is_scaled = brightest.is_some();
            // A frame of what never changes for the visibility queries keeps such a light: its
            // shape does not change.
            if stable_only && !(stable || is_scaled) {
                continue;
            }
            if let Some(light) = build_light(l, key) {
                peak.push(brightest.and_then(|e| build_light_with(l, key, &e)));
                lights.push(light);
                stable_lights.push(stable);
            }
        }
        FrameLights {
            lights,
            stable: stable_lights,
            peak,
            emissive: HashMap::new(),
            emits: Vec::new(),
        }
    }

    /// Appends every emissive triangle of `instances` to `lights`, placed at sample `key`.
    fn add_emissive_triangles(
        &self,
        key: usize,
        frame_time: f64,
        instances: &[InstanceData],
        points: &[&[[f32; 3]]],
        frame_lights: &mut FrameLights,
    ) {
        let desc = &self.desc;
        let FrameLights {
            lights,
            stable: stable_lights,
            emissive,
            emits,
            ..
        } = frame_lights;
        emits.resize(instances.len(), false);
        for (ii, inst) in instances.iter().enumerate() {
            let mesh = &desc.meshes[inst.mesh as usize];
            let m = inst.motion.at(
                (desc.time.samples.get(key).copied().unwrap_or(frame_time) - frame_time) as f32
            );
            // Emitters of an instance moving inside the shutter are placed at each sample's time.
            let motion =
                matches!(inst.motion, Motion::Keys { .. }).then(|| Arc::new(inst.motion.clone()));
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let material = self.material_arc(mesh.material_of(t, inst.material));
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
    }
}

/// True when object `oi` is placed, shown and shaded the same in every frame: part of the
/// static world, on a mesh whose points and primvars are stored once.
pub(super) fn object_is_stable(desc: &SceneDesc, in_static_world: &[bool], oi: usize) -> bool {
    in_static_world[oi]
        && desc
            .meshes
            .get(desc.objects[oi].mesh as usize)
            .is_some_and(|m| m.is_static())
}

/// True when `part` of instancer `ins` is placed, shown and shaded the same in every frame:
/// none of the instancer's or the part's transforms and visibilities change, and its mesh's
/// points and primvars are stored once.
pub(super) fn part_is_stable(desc: &SceneDesc, ins: &InstancerDesc, part: &PrototypePart) -> bool {
    ins.transforms.is_static()
        && part.transform.is_static()
        && ins.visible.is_static()
        && part.visible.is_static()
        && desc
            .meshes
            .get(part.mesh as usize)
            .is_some_and(|m| m.is_static())
}

/// True when UsdLux light `l` has no size at some sample (a point, or a direction: a sun of no
/// angle), as the frames build it.
pub(super) fn light_is_delta(l: &crate::scene::LightDesc, samples: usize) -> bool {
    (0..samples.max(1)).any(|k| build_light(l, k).is_some_and(|x| x.is_delta()))
}

/// The sphere around everything that the lights at infinity start their rays from.
fn scene_sphere(bounds: Aabb) -> SceneSphere {
    if bounds.is_empty() {
        SceneSphere {
            center: Vec3::ZERO,
            radius: 1.0,
        }
    } else {
        SceneSphere {
            center: bounds.center().into(),
            radius: (0.5 * bounds.extent().length()).max(1e-3),
        }
    }
}

/// True when UsdLux light `l` differs between the shot's `samples` time samples in where it
/// is alone: its emission and visibility do not animate, and placed at every sample its shape
/// keeps its kind, area and radiance (a move by translation and rotation; not a light at
/// infinity, whose turn changes where its light comes from). Which light a sample
/// picks, with what probability, and the density of each point on the light are then the same
/// in every frame: a path through it can be carried into another frame
/// ([`crate::integrator::bdpt::shift`]).
pub(crate) fn light_only_moves(l: &crate::scene::LightDesc, samples: usize) -> bool {
    if !(l.emission.is_static() && l.visible.is_static()) {
        return false;
    }
    if l.transform.is_static() {
        return true;
    }
    let Some(first) = build_light(l, 0) else {
        return false;
    };
    // A light at infinity that turns changes where its light comes from: not carried.
    if first.is_infinite() {
        return false;
    }
    let close = |a: f32, b: f32| (a - b).abs() <= 1e-4 * a.abs().max(b.abs());
    (1..samples.max(1)).all(|key| {
        build_light(l, key).is_some_and(|m| {
            std::mem::discriminant(&m.shape) == std::mem::discriminant(&first.shape)
                && close(m.area(), first.area())
                && (0..3).all(|c| close(m.radiance[c], first.radiance[c]))
        })
    })
}

/// True when UsdLux light `l` changes over the shot's `samples` time samples in its emission
/// alone, by a positive factor in every channel: placed, shaped and shown the same, its
/// radiance positive in every channel at every sample, and its diffuse and specular multipliers
/// fixed. A path it ends is the same path in every frame, its contribution scaled by the ratio
/// of the light's radiance there ([`Scene::light_radiance`]).
pub(crate) fn emission_scales(l: &crate::scene::LightDesc, samples: usize) -> bool {
    if l.emission.is_static() || !l.transform.is_static() || !l.visible.is_static() {
        return false;
    }
    let keys = emission_keys(l, samples);
    let Some(first) = keys.first().copied() else {
        // Animated without keys the bridge could list (a spline): not followed.
        return false;
    };
    // A textured dome would be sampled by its picture times its colour: only a grey factor
    // (intensity, exposure) leaves that distribution, and the paths' densities, the same.
    let grey_only = matches!(l.shape, crate::scene::LightShape::Dome { texture: Some(_) });
    keys.iter().all(|e| {
        e.diffuse == first.diffuse
            && e.specular == first.specular
            && (!grey_only
                || (e.color == first.color && e.color_temperature == first.color_temperature))
            && build_light_with(l, 0, e).is_some_and(|m| m.radiance.min_element() > 0.0)
    })
}

/// `scaled` (per UsdLux light of `lights`, its peak emission where its emission alone changes)
/// with the lights at infinity taken as one class: a camera path that escapes sees all of them
/// at once, and its estimate is split among them by their radiance along its direction
/// (`Bdpt::record_strategy`), each part scaled by its light's. So where one of them scales,
/// each of the others must scale or hold still — one that holds still then counts as scaling
/// by 1 (its emission its peak) — or none of them counts as scaling.
pub(crate) fn infinite_lights_scale_together(
    lights: &[crate::scene::LightDesc],
    mut scaled: Vec<Option<crate::scene::LightEmission>>,
) -> Vec<Option<crate::scene::LightEmission>> {
    let at_infinity = |l: &crate::scene::LightDesc| {
        matches!(
            l.shape,
            crate::scene::LightShape::Dome { .. } | crate::scene::LightShape::Distant { .. }
        )
    };
    let still = |l: &crate::scene::LightDesc| {
        l.transform.is_static() && l.emission.is_static() && l.visible.is_static()
    };
    let infinite = || lights.iter().zip(0..).filter(|(l, _)| at_infinity(l));
    if !infinite().any(|(_, i)| scaled[i].is_some()) {
        return scaled;
    }
    let together = infinite().all(|(l, i)| scaled[i].is_some() || still(l));
    for (l, i) in infinite() {
        scaled[i] = if together {
            scaled[i].or(Some(*l.emission.at(0)))
        } else {
            None
        };
    }
    scaled
}

/// The emission, among UsdLux light `l`'s keys over the shot, of the brightest radiance (by
/// luminance): what the pass picks a light whose emission alone changes by.
pub(crate) fn peak_emission(
    l: &crate::scene::LightDesc,
    samples: usize,
) -> Option<crate::scene::LightEmission> {
    emission_keys(l, samples)
        .into_iter()
        .filter_map(|e| build_light_with(l, 0, &e).map(|m| (luminance(m.radiance), e)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, e)| e)
}

/// The emissions light `l` takes over the shot: its authored keys over the stage's whole
/// timeline where the bridge lists them ([`crate::scene::LightDesc::emission_keys`]: the same
/// whatever frames a run holds, so chunks agree), else its samples. (Keys outside the frames
/// rendered count too: a light that goes dark in a pre-roll key is not followed anywhere.)
fn emission_keys(l: &crate::scene::LightDesc, samples: usize) -> Vec<crate::scene::LightEmission> {
    match &l.emission_keys {
        Some(keys) => keys.clone(),
        None => (0..samples.max(1)).map(|k| *l.emission.at(k)).collect(),
    }
}

impl Scene {
    /// The radiance of frame light `light` (a UsdLux light, by its index in the frame's light
    /// list, the same in every frame where every light samples alike: no light's visibility
    /// changes) at frame `frame_index`; `None` for a light that is not a UsdLux light.
    pub(crate) fn light_radiance(&self, light: u32, frame_index: usize) -> Option<Rgb> {
        let (key, _) = motion_keys(self, frame_index);
        self.desc
            .lights
            .iter()
            .filter(|l| *l.visible.at(key))
            .filter_map(|l| build_light(l, key))
            .nth(light as usize)
            .map(|m| m.radiance)
    }
}

/// A UsdLux light placed at sample `key`.
fn build_light(l: &crate::scene::LightDesc, key: usize) -> Option<Light> {
    build_light_with(l, key, l.emission.at(key))
}

/// UsdLux light `l` placed at sample `key`, with `emission`.
fn build_light_with(
    l: &crate::scene::LightDesc,
    key: usize,
    emission: &crate::scene::LightEmission,
) -> Option<Light> {
    let m: Affine3A = l.transform.at(key).as_affine3a();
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
