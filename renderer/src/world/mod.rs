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
    /// True when every object and instance part that has an emissive triangle is the same in
    /// every frame (placed, shown and shaded alike: see [`emitters_are_stable`]).
    pub(crate) emitters_stable: bool,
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
        let scaled_lights = build::infinite_lights_scale_together(
            &desc.lights,
            desc.lights
                .iter()
                .map(|l| {
                    build::emission_scales(l, samples)
                        .then(|| build::peak_emission(l, samples))
                        .flatten()
                })
                .collect(),
        );
        let lights_sample_alike = desc
            .lights
            .iter()
            .zip(&scaled_lights)
            .all(|(l, scaled)| scaled.is_some() || build::light_only_moves(l, samples));
        let static_geometry = static_shot_of(&desc, &in_static_world, false);
        let emitters_stable = emitters_are_stable(&desc, &in_static_world, &materials);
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
            emitters_stable,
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
    /// pick such lights by their peak power over the shot: `build::emission_scales`), every
    /// emissive surface on an object the same in every frame (its triangles are then the same
    /// lights, in the same order, in every frame: moving geometry beside it changes neither)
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
        // Lights at infinity: the pass's frames bound their sphere by the static world
        // (`Scene::frame_for_reuse`), the same in every frame.
        usdlux_static && self.emitters_stable && (!at_infinity || self.static_world.is_some())
    }

    /// True when some bound material may focus light into caustics through lobes narrower
    /// than perceptual `roughness` ([`Material::may_focus_light`]; a weaker lobe counts on a
    /// surface that changes over the shot, whose paths no other frame reuses): light tracing
    /// onto the lens finds those where camera paths do poorly. (Unbound surfaces' grey
    /// fallback, a 4 % dielectric at roughness 0.5, is not counted.)
    pub fn may_focus_light(&self, roughness: f32) -> bool {
        self.materials
            .iter()
            .any(|m| m.may_focus_light(roughness, false))
            || changing_surface_binds(&self.desc, &self.in_static_world, &self.materials, |m| {
                m.may_focus_light(roughness, true)
            })
    }

    /// True when a light without size (a point, or a sun of no angle) may shine on glass (a
    /// material that may transmit): the light that glass focuses from it reaches the camera
    /// only by light tracing onto the lens.
    pub fn has_delta_caustics(&self) -> bool {
        let samples = self.desc.time.samples.len();
        self.desc
            .lights
            .iter()
            .any(|l| build::light_is_delta(l, samples))
            && self.materials.iter().any(|m| m.may_transmit())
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

/// True when every object and every instance part with an emissive triangle (by its
/// triangles' materials, or its own where they have none) is placed, shown and shaded the same
/// in every frame: in the static world, or a part of an instancer none of whose transforms and
/// visibilities change, on a mesh whose points and primvars are stored once. The frames'
/// emissive-triangle lights are then the same, in the same order (`build::add_emissive_triangles`
/// adds only emitters, instance by instance), whatever else moves, deforms or blinks.
fn emitters_are_stable(
    desc: &SceneDesc,
    in_static_world: &[bool],
    materials: &[Arc<Material>],
) -> bool {
    !changing_surface_binds(desc, in_static_world, materials, Material::is_emissive)
}

/// True when some object or instance part that is not the same in every frame (placed, shown
/// or shaded otherwise in some frame) has a triangle whose material (the triangle's, or the
/// object's or instance's where it has none) is one `pick` picks.
fn changing_surface_binds(
    desc: &SceneDesc,
    in_static_world: &[bool],
    materials: &[Arc<Material>],
    pick: impl Fn(&Material) -> bool,
) -> bool {
    let binds = |mesh: u32, own: Option<u32>| {
        desc.meshes.get(mesh as usize).is_some_and(|m| {
            (0..m.triangles.len()).any(|t| {
                m.material_of(t, own)
                    .and_then(|i| materials.get(i as usize))
                    .is_some_and(|m| pick(m))
            })
        })
    };
    let objects = desc.objects.iter().enumerate().any(|(oi, o)| {
        !matches!(o.visible, Animated::Static(false))
            && !build::object_is_stable(desc, in_static_world, oi)
            && binds(o.mesh, o.material)
    });
    let instancers = desc.instancers.iter().any(|i| {
        i.prototypes.iter().any(|p| {
            p.parts.iter().any(|part| {
                // Each instance may bind its own material to a part without one.
                let mut bound = vec![part.material];
                if part.material.is_none() {
                    bound.extend(&i.instance_materials);
                }
                !build::part_is_stable(desc, i, part) && bound.iter().any(|&m| binds(part.mesh, m))
            })
        })
    });
    objects || instancers
}

/// See [`Scene::is_static_shot`].
fn static_shot(desc: &SceneDesc, in_static_world: &[bool]) -> bool {
    static_shot_of(desc, in_static_world, true)
}

/// [`static_shot`], the lights' emission counted only with `emission`.
fn static_shot_of(desc: &SceneDesc, in_static_world: &[bool], emission: bool) -> bool {
    let objects = desc.objects.iter().enumerate().all(|(oi, o)| {
        build::object_is_stable(desc, in_static_world, oi)
            || matches!(o.visible, Animated::Static(false))
    });
    let instancers = desc.instancers.iter().all(|i| {
        i.prototypes.iter().all(|p| {
            p.parts
                .iter()
                .all(|part| build::part_is_stable(desc, i, part))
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

#[cfg(test)]
mod tests {
    use glam::{DAffine3, DVec3};

    use super::*;
    use crate::scene::{InstancerDesc, PrototypeDesc, PrototypePart};
    use crate::scenes::temporal::bounce_card_glowing;

    /// The card shot (its card moving) with its glowing panel as instance 0 of an instancer
    /// placed by `transforms`, the panel's material bound by the part (`on_part`) or by the
    /// instance.
    fn panel_instanced(transforms: Animated<Vec<DAffine3>>, on_part: bool) -> SceneDesc {
        instanced(
            bounce_card_glowing(3, 0.6),
            "/Lights/Panel",
            transforms,
            on_part,
        )
    }

    /// `d` with its object at `path` made instance 0 of an instancer placed by `transforms`,
    /// the object's material bound by the part (`on_part`) or by the instance.
    fn instanced(
        mut d: SceneDesc,
        path: &str,
        transforms: Animated<Vec<DAffine3>>,
        on_part: bool,
    ) -> SceneDesc {
        let i = d
            .objects
            .iter()
            .position(|o| o.path == path)
            .expect("the object");
        let o = d.objects.remove(i);
        d.instancers.push(InstancerDesc {
            path: format!("{path}Instancer"),
            prototypes: vec![PrototypeDesc {
                path: format!("{path}Instancer/Prototype"),
                parts: vec![PrototypePart {
                    mesh: o.mesh,
                    transform: Animated::Static(DAffine3::IDENTITY),
                    material: o.material.filter(|_| on_part),
                    visible: Animated::Static(true),
                }],
            }],
            proto_indices: vec![0],
            transforms,
            visible: Animated::Static(vec![true]),
            instance_paths: vec![],
            instance_materials: if on_part { vec![] } else { vec![o.material] },
        });
        d
    }

    #[test]
    fn lights_at_infinity_scale_together_or_not_at_all() {
        use crate::scene::LightShape;
        use crate::scenes::temporal::dimming_sky;
        let scaled = |d: &SceneDesc| {
            let scene = Scene::new(d.clone());
            let s: Vec<bool> = scene.scaled_lights.iter().map(Option::is_some).collect();
            (s, scene.lights_sample_alike)
        };
        // The dimming dome scales; the steady sun beside it counts as scaling by 1.
        let d = dimming_sky(4, 0.5, 5.0);
        assert_eq!(scaled(&d), (vec![true, true], true));
        // With the dome steady, nothing scales.
        let mut steady = d.clone();
        steady.lights[0].emission = Animated::Static(*d.lights[0].emission.at(0));
        assert_eq!(scaled(&steady), (vec![false, false], true));
        // A sun that turns cannot be scaled: then neither is the dome (an escaped path sees
        // both), and the lights no longer sample alike.
        let mut turning = d.clone();
        turning.lights[1].transform = Animated::Sampled(
            (0..4)
                .map(|i| DAffine3::from_rotation_x(-0.9 + 0.05 * i as f64))
                .collect(),
        );
        assert_eq!(scaled(&turning), (vec![false, false], false));
        // A textured dome scales by a grey factor only (its picture times its colour is what
        // it is sampled by).
        let mut tinted = d.clone();
        tinted.lights[0].shape = LightShape::Dome {
            texture: Some("sky.exr".into()),
        };
        assert_eq!(scaled(&tinted), (vec![true, true], true));
        if let Animated::Sampled(keys) = &mut tinted.lights[0].emission {
            keys[2].color = [1.0, 0.8, 0.6];
        }
        assert_eq!(scaled(&tinted), (vec![false, false], false));
        // An area light's changing emission is none of theirs.
        let flicker = crate::scenes::temporal::flicker_box(4, 0.5);
        assert_eq!(scaled(&flicker), (vec![false, true], true));
    }

    #[test]
    fn emitters_are_stable_where_every_emissive_instance_holds_still() {
        let still = Animated::Static(vec![DAffine3::IDENTITY]);
        let moving = Animated::Sampled(
            (0..3)
                .map(|i| {
                    vec![DAffine3::from_translation(DVec3::new(
                        0.01 * i as f64,
                        0.,
                        0.,
                    ))]
                })
                .collect(),
        );
        for on_part in [true, false] {
            let held = Scene::new(panel_instanced(still.clone(), on_part));
            assert!(held.emitters_stable && held.light_sampling_is_stable());
            let moved = Scene::new(panel_instanced(moving.clone(), on_part));
            assert!(!moved.emitters_stable && !moved.light_sampling_is_stable());
        }
        // The panel's mesh placed moving but bound to a material that does not emit: nothing
        // emissive moves.
        let mut dark = panel_instanced(moving, false);
        dark.instancers[0].instance_materials = vec![Some(0)];
        assert!(Scene::new(dark).emitters_stable);
        // The card (moving) made to glow: its triangles change place every frame.
        let mut card = bounce_card_glowing(3, 0.6);
        let glow = card.materials.len() as u32 - 1;
        for o in &mut card.objects {
            if o.path == "/Card" {
                o.material = Some(glow);
            }
        }
        assert!(!Scene::new(card).emitters_stable);
    }

    /// A clear-coated ball (coat roughness 0.05, 4 %) focuses light light tracing should find
    /// where it moves, not where it holds still (camera paths reused across the window find
    /// that light there); the same ball in an instancer likewise, moving or held.
    #[test]
    fn a_weak_narrow_lobe_focuses_light_where_it_moves() {
        let moving = crate::scenes::temporal::coated_ball_box(3, 0.5);
        let scene = Scene::new(moving.clone());
        assert!(
            !scene
                .materials
                .iter()
                .any(|m| m.may_focus_light(0.3, false))
        );
        assert!(scene.may_focus_light(0.3));
        let mut held = moving.clone();
        let ball = held.objects.iter_mut().find(|o| o.path == "/Ball").unwrap();
        ball.transform = Animated::Static(*ball.transform.at(0));
        assert!(!Scene::new(held).may_focus_light(0.3));
        // The ball hidden over the whole shot focuses nothing.
        let mut hidden = moving.clone();
        let ball = hidden
            .objects
            .iter_mut()
            .find(|o| o.path == "/Ball")
            .unwrap();
        ball.visible = Animated::Static(false);
        assert!(!Scene::new(hidden).may_focus_light(0.3));
        // As an instance, its coat bound by the instance: moving, then held.
        for (transforms, focuses) in [
            (
                Animated::Sampled(
                    (0..3)
                        .map(|i| vec![DAffine3::from_translation(DVec3::X * 0.1 * i as f64)])
                        .collect(),
                ),
                true,
            ),
            (Animated::Static(vec![DAffine3::IDENTITY]), false),
        ] {
            let d = instanced(moving.clone(), "/Ball", transforms, false);
            assert_eq!(Scene::new(d).may_focus_light(0.3), focuses);
        }
    }

    #[test]
    fn stable_emitters_are_the_same_lights_in_every_frame() {
        // The card shot with an object before the panel that blinks: the panel's instance
        // index changes from frame to frame, its lights must not.
        let mut d = bounce_card_glowing(4, 0.6);
        let mut blink = d.objects[0].clone();
        blink.path = "/Blink".into();
        blink.visible = Animated::Sampled(vec![true, false, true, false]);
        d.objects.insert(0, blink);
        let scene = Scene::new(d);
        assert!(scene.light_sampling_is_stable());
        let options = FrameOptions { resolution: [8, 8] };
        let frames: Vec<FrameScene> = (0..4).map(|f| scene.frame_for_reuse(f, &options)).collect();
        assert_ne!(frames[0].instances.len(), frames[1].instances.len());
        let lights = |f: &FrameScene| {
            assert!(!f.lights.is_empty());
            (0..f.lights.len())
                .map(|i| format!("{:?} {}", f.lights[i], f.selector.pmf(i)))
                .collect::<Vec<_>>()
        };
        for f in &frames[1..] {
            assert_eq!(lights(f), lights(&frames[0]));
        }
    }
}
