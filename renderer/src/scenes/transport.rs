//! Scenes that each exercise one part of light transport where a BDPT can disagree with a path
//! tracer: shading normals, glossy lobes, delta and infinite lights, tiny lights, lens models,
//! motion inside the shutter, clipping. The tests render each with both integrators (and, where
//! there is one, against an analytic answer).

use glam::{DAffine3, DVec3};

use super::{add, cornell_box, empty, ground, lambert, light, quad, sphere};
use crate::scene::{
    Animated, Input, Interpolation, LightShape, MaterialDesc, Primvar, Projection, SceneDesc,
    TimeDesc,
};

/// The Cornell box with a coarse sphere (8 × 12 facets) whose authored vertex normals are the
/// smooth sphere's: shading and geometric normals differ by up to ~20° everywhere on it.
pub fn smooth_sphere_box() -> SceneDesc {
    let mut s = cornell_box(true);
    let mut m = sphere("/Box/Ball", 0.2, 8, 12);
    let normals = match &m.points {
        Animated::Static(p) => p
            .iter()
            .map(|p| glam::Vec3::from(*p).normalize().to_array())
            .collect(),
        Animated::Sampled(_) => unreachable!("the sphere is static"),
    };
    if let Animated::Static(p) = &mut m.points {
        for q in p.iter_mut() {
            *q = [q[0] + 0.3, q[1] + 0.2, q[2] + 0.65];
        }
    }
    m.normals = Some(Primvar {
        interpolation: Interpolation::Vertex,
        values: Animated::Static(normals),
    });
    add(&mut s, m, Some(0));
    s
}

/// A GGX material: perceptual `roughness`, metallic `metallic`, base colour `color`.
pub fn ggx(path: &str, color: [f32; 3], roughness: f32, metallic: f32) -> MaterialDesc {
    let mut m = MaterialDesc::preview_surface_default(path);
    m.diffuse_color = Input::Constant(color);
    m.roughness = Input::Constant(roughness);
    m.metallic = Input::Constant(metallic);
    m
}

/// The Cornell box whose block is a glossy metal of `roughness` and whose back wall is a
/// glossy dielectric (the metallic workflow's 4 % specular over white).
pub fn glossy_box(roughness: f32) -> SceneDesc {
    let mut s = cornell_box(true);
    s.materials
        .push(ggx("/Looks/Metal", [0.9, 0.7, 0.5], roughness, 1.0));
    s.materials
        .push(ggx("/Looks/Plastic", [0.73; 3], roughness, 0.0));
    let (metal, plastic) = (s.materials.len() as u32 - 2, s.materials.len() as u32 - 1);
    for o in &mut s.objects {
        match o.path.as_str() {
            "/Box/Block" => o.material = Some(metal),
            "/Box/Back" => o.material = Some(plastic),
            _ => {}
        }
    }
    s
}

/// A plane and a block lit together by a point light, a sharp distant light and a dome: every
/// kind of delta and infinite light in one frame.
pub fn mixed_lights() -> SceneDesc {
    let mut s = empty("<mixed lights>");
    s.materials = vec![
        lambert("/Looks/Grey", [0.5; 3]),
        ggx("/Looks/Gloss", [0.8, 0.3, 0.2], 0.3, 0.0),
    ];
    add(&mut s, ground("/Ground", 2.0), Some(0));
    let mut ball = sphere("/Ball", 0.4, 24, 48);
    if let Animated::Static(p) = &mut ball.points {
        for q in p.iter_mut() {
            q[1] += 0.4;
        }
    }
    add(&mut s, ball, Some(1));
    s.lights.push(light(
        "/Bulb",
        LightShape::Sphere {
            radius: 0.0,
            treat_as_point: true,
        },
        DAffine3::from_translation(DVec3::new(0.8, 1.2, 0.6)),
        3.0,
        false,
    ));
    s.lights.push(light(
        "/Sun",
        LightShape::Distant { angle: 0.0 },
        DAffine3::from_rotation_z(0.6) * DAffine3::from_rotation_x(-1.2),
        1.5,
        false,
    ));
    s.lights.push(light(
        "/Sky",
        LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.3,
        false,
    ));
    s.camera = Some(super::camera(
        DVec3::new(0.0, 1.5, 3.0),
        DVec3::new(0.0, 0.3, 0.0),
        30.0,
    ));
    s.render.resolution = [24, 24];
    s
}

/// A large Lambertian plane of albedo `rho` lit from straight above by a sphere light of
/// `radius` at `height`, emitting `intensity` (not normalised), seen by a camera looking down.
/// The irradiance under it is E = π L r² / h² (h ≫ r).
pub fn tiny_sphere_light(rho: f32, radius: f32, height: f32, intensity: f32) -> SceneDesc {
    let mut s = empty("<tiny sphere light>");
    s.materials = vec![lambert("/Looks/Grey", [rho; 3])];
    add(&mut s, ground("/Plane", 2.0), Some(0));
    s.lights.push(light(
        "/Bulb",
        LightShape::Sphere {
            radius,
            treat_as_point: false,
        },
        DAffine3::from_translation(DVec3::new(0.0, height as f64, 0.0)),
        intensity,
        false,
    ));
    // A small patch right under the light.
    let mut cam = super::camera(DVec3::new(0.0, 1.0, 0.001), DVec3::ZERO, 200.0);
    if let Animated::Static(l) = &mut cam.lens {
        l.clipping_range_m = [0.01, 100.0];
    }
    s.camera = Some(cam);
    s.render.resolution = [8, 8];
    s
}

/// The Cornell box through a thin lens (f/0.5 focused on the block): strong defocus.
pub fn thin_lens_box() -> SceneDesc {
    let mut s = cornell_box(true);
    if let Some(Animated::Static(l)) = s.camera.as_mut().map(|c| &mut c.lens) {
        l.f_stop = 0.5;
        l.focus_distance_m = 1.8;
    }
    s
}

/// The Cornell box through an orthographic camera 1.2 m wide.
pub fn orthographic_box() -> SceneDesc {
    let mut s = cornell_box(true);
    if let Some(c) = s.camera.as_mut() {
        c.projection = Projection::Orthographic;
        if let Animated::Static(l) = &mut c.lens {
            l.horizontal_aperture_mm = 1200.0;
            l.vertical_aperture_mm = 1200.0;
        }
    }
    s
}

/// The Cornell box lit by its emissive panel, which slides 0.3 m along x while the shutter is
/// open (frame 1, shutter [−0.5, 0.5], transform samples at 0.5, 1 and 1.5).
pub fn moving_emitter_box() -> SceneDesc {
    let mut s = cornell_box(false);
    s.time = TimeDesc {
        frames: vec![1.0],
        samples: vec![0.5, 1.0, 1.5],
        time_codes_per_second: 24.0,
        frames_per_second: 24.0,
    };
    let panel = s
        .objects
        .iter_mut()
        .find(|o| o.path == "/Lights/Panel")
        .expect("the emissive panel");
    panel.transform = Animated::Sampled(
        [-0.15, 0.0, 0.15]
            .iter()
            .map(|&x| DAffine3::from_translation(DVec3::new(x, 0.0, 0.0)))
            .collect(),
    );
    if let Some(c) = s.camera.as_mut() {
        c.shutter = [-0.5, 0.5];
    }
    s
}

/// The Cornell box closed by a front wall between it and the camera, with the camera's near
/// clipping plane beyond the wall: the camera sees the inside, and so must light tracing.
pub fn clipped_front_wall_box() -> SceneDesc {
    let mut s = cornell_box(true);
    // Facing into the box (−Z) so that it also reflects light back inside.
    add(
        &mut s,
        quad(
            "/Box/Front",
            [[1., 0., 1.], [0., 0., 1.], [0., 1., 1.], [1., 1., 1.]],
        ),
        Some(0),
    );
    if let Some(Animated::Static(l)) = s.camera.as_mut().map(|c| &mut c.lens) {
        // The camera is 2.2 m from the back wall, 1.2 m from the front one.
        l.clipping_range_m = [1.3, 100.0];
    }
    s
}

/// A camera at the centre of a closed sphere whose inside is Lambertian of albedo `rho` and
/// emits radiance `emission` everywhere: the radiance reaching the camera after at most `d`
/// bounces is `emission · Σ_{k=0..d} ρ^k`, tending to `emission / (1 − ρ)`.
pub fn closed_furnace(rho: f32, emission: f32) -> SceneDesc {
    let mut s = empty("<closed furnace>");
    let mut m = lambert("/Looks/Glow", [rho; 3]);
    m.emissive_color = Input::Constant([emission; 3]);
    s.materials = vec![m];
    // The shell's normals point out; it emits inward, so both faces emit.
    let mut shell = sphere("/Shell", 1.0, 12, 24);
    shell.double_sided = true;
    add(&mut s, shell, Some(0));
    s.camera = Some(super::camera(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), 20.0));
    s.render.resolution = [16, 16];
    s
}

/// The Cornell box whose floor is bumped by the normal map at `normal_map` (an 8-bit RGB PNG,
/// raw, read as `2 · texel − 1`), repeated 4 × 4 times across it.
pub fn normal_mapped_box(normal_map: &str) -> SceneDesc {
    use crate::scene::{TextureDesc, Wrap};
    let mut s = cornell_box(true);
    let mut m = lambert("/Looks/Bumped", [0.73; 3]);
    m.normal = Some(TextureDesc {
        file: normal_map.into(),
        channel: "rgb".into(),
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        scale: [2.0, 2.0, 2.0, 1.0],
        bias: [-1.0, -1.0, -1.0, 0.0],
        fallback: [0.0, 0.0, 1.0, 1.0],
        source_color_space: "raw".into(),
        st_primvar: "st".into(),
    });
    s.materials.push(m);
    let id = s.materials.len() as u32 - 1;
    let floor = s
        .meshes
        .iter_mut()
        .find(|m| m.path == "/Box/Floor")
        .expect("the floor");
    floor.st = Some(Primvar {
        interpolation: Interpolation::Vertex,
        values: Animated::Static(vec![[0.0, 4.0], [4.0, 4.0], [4.0, 0.0], [0.0, 0.0]]),
    });
    for o in &mut s.objects {
        if o.path == "/Box/Floor" {
            o.material = Some(id);
        }
    }
    s
}

/// A card of `size` × `size` metres at height `height`, facing up, whose opacity is the 2 × 2
/// checker texture at `checker` (opacity 0 and 1, read raw) repeated `repeats` times across
/// each side, cut out at `threshold`: a 50 % sieve of `2 · repeats` squares a side.
pub fn cutout_card(
    checker: &str,
    size: f32,
    height: f32,
    repeats: f32,
    threshold: f32,
) -> (crate::scene::MeshDesc, MaterialDesc) {
    use crate::scene::{TextureDesc, Wrap};
    let h = size / 2.0;
    let mut card = quad(
        "/Card",
        [
            [-h, height, h],
            [h, height, h],
            [h, height, -h],
            [-h, height, -h],
        ],
    );
    card.st = Some(Primvar {
        interpolation: Interpolation::Vertex,
        values: Animated::Static(vec![
            [0.0, 0.0],
            [repeats, 0.0],
            [repeats, repeats],
            [0.0, repeats],
        ]),
    });
    let mut m = lambert("/Looks/Sieve", [0.6; 3]);
    m.opacity = Input::Texture(TextureDesc {
        file: checker.into(),
        channel: "r".into(),
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        scale: [1.0; 4],
        bias: [0.0; 4],
        fallback: [1.0; 4],
        source_color_space: "raw".into(),
        st_primvar: "st".into(),
    });
    m.opacity_threshold = threshold;
    (card, m)
}

/// The Cornell box with a cut-out sieve hanging under its light (see [`cutout_card`]).
pub fn cutout_box(checker: &str) -> SceneDesc {
    let mut s = cornell_box(true);
    let (mut card, m) = cutout_card(checker, 0.6, 0.0, 3.0, 0.5);
    if let Animated::Static(p) = &mut card.points {
        for q in p.iter_mut() {
            *q = [q[0] + 0.5, 0.7, q[2] + 0.5];
        }
    }
    s.materials.push(m);
    let id = s.materials.len() as u32 - 1;
    add(&mut s, card, Some(id));
    s
}

/// Clear glass: UsdPreviewSurface with `opacity` 0 and `ior`.
pub fn glass(path: &str, ior: f32) -> MaterialDesc {
    let mut m = MaterialDesc::preview_surface_default(path);
    m.opacity = Input::Constant(0.0);
    m.ior = ior;
    m
}

/// The Cornell box with a smooth glass ball (IOR 1.5, radius 0.2) on the floor, casting a
/// caustic, and a half-transparent (opacity 0.5) glossy block.
pub fn glass_box() -> SceneDesc {
    let mut s = cornell_box(true);
    s.materials.push(glass("/Looks/Glass", 1.5));
    let id = s.materials.len() as u32 - 1;
    let mut ball = sphere("/Box/Ball", 0.2, 24, 48);
    if let Animated::Static(p) = &mut ball.points {
        for q in p.iter_mut() {
            *q = [q[0] + 0.3, q[1] + 0.2, q[2] + 0.6];
        }
    }
    add(&mut s, ball, Some(id));
    let mut half = ggx("/Looks/HalfGlass", [0.8, 0.8, 0.9], 0.3, 0.0);
    half.opacity = Input::Constant(0.5);
    s.materials.push(half);
    let half = s.materials.len() as u32 - 1;
    for o in &mut s.objects {
        if o.path == "/Box/Block" {
            o.material = Some(half);
        }
    }
    s
}

/// [`super::furnace`] with a clear glass sphere of `ior`: invisible in the uniform dome (every
/// path through it comes out to the same radiance).
pub fn glass_furnace(ior: f32) -> SceneDesc {
    let mut s = super::furnace(1.0);
    s.materials = vec![glass("/Looks/Glass", ior)];
    s
}
