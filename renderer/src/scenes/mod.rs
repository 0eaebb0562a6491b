//! Small built-in scenes with known answers, for tests and benchmarks: a Cornell box, a furnace,
//! a Lambertian plane under a distant light, and a room lit through a small opening.
//! [`transport`] holds variants that each stress one part of light transport.

pub mod temporal;
pub mod transport;

use glam::{DAffine3, DVec3};

use crate::scene::{
    Animated, CameraDesc, Input, LensDesc, LightDesc, LightEmission, LightShape, MaterialDesc,
    MeshDesc, ObjectDesc, Projection, RenderSettingsDesc, SceneDesc, TimeDesc, UpAxis,
};

/// An empty one-frame scene at frame 1, 24 fps.
pub fn empty(name: &str) -> SceneDesc {
    SceneDesc {
        source: name.into(),
        up_axis: UpAxis::Y,
        meters_per_unit: 1.0,
        time: TimeDesc::from_frames(vec![1.0], 24.0),
        meshes: vec![],
        objects: vec![],
        instancers: vec![],
        materials: vec![],
        lights: vec![],
        camera: None,
        render: RenderSettingsDesc::default(),
        warnings: vec![],
    }
}

/// A mesh from points and triangles, without primvars.
pub fn mesh(path: &str, points: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> MeshDesc {
    MeshDesc {
        path: path.into(),
        triangles,
        triangle_faces: vec![],
        points: Animated::Static(points),
        normals: None,
        st: None,
        display_color: None,
        triangle_materials: vec![],
        double_sided: false,
        subdivided: false,
    }
}

/// A quad `a b c d` (counter-clockwise seen from its front) as two triangles.
pub fn quad(path: &str, corners: [[f32; 3]; 4]) -> MeshDesc {
    mesh(path, corners.to_vec(), vec![[0, 1, 2], [0, 2, 3]])
}

/// A square of half-width `half` in the plane y = 0, facing up (+Y).
pub fn ground(path: &str, half: f32) -> MeshDesc {
    let h = half;
    quad(path, [[-h, 0., h], [h, 0., h], [h, 0., -h], [-h, 0., -h]])
}

/// A UV sphere of `radius` at the origin, outward-facing.
pub fn sphere(path: &str, radius: f32, rings: u32, segments: u32) -> MeshDesc {
    let mut points = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            points.push([
                radius * theta.sin() * phi.cos(),
                radius * theta.cos(),
                -radius * theta.sin() * phi.sin(),
            ]);
        }
    }
    let mut tris = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let a = r * segments + s;
            let b = r * segments + (s + 1) % segments;
            let c = (r + 1) * segments + s;
            let d = (r + 1) * segments + (s + 1) % segments;
            if r != 0 {
                tris.push([a, c, b]);
            }
            if r + 1 != rings {
                tris.push([b, c, d]);
            }
        }
    }
    mesh(path, points, tris)
}

/// A diffuse material of colour `rho` (roughness 1, no specular) or the emitter `emission`.
pub fn lambert(path: &str, rho: [f32; 3]) -> MaterialDesc {
    let mut m = MaterialDesc::preview_surface_default(path);
    m.diffuse_color = Input::Constant(rho);
    m.roughness = Input::Constant(1.0);
    m.use_specular_workflow = true;
    m.specular_color = Input::Constant([0.0; 3]);
    m
}

/// Places mesh `mesh` with material `material` at identity.
pub fn object(path: &str, mesh: u32, material: Option<u32>) -> ObjectDesc {
    ObjectDesc {
        path: path.into(),
        mesh,
        transform: Animated::Static(DAffine3::IDENTITY),
        visible: Animated::Static(true),
        material,
    }
}

/// A light with constant emission.
pub fn light(
    path: &str,
    shape: LightShape,
    transform: DAffine3,
    intensity: f32,
    normalize: bool,
) -> LightDesc {
    LightDesc {
        path: path.into(),
        shape,
        transform: Animated::Static(transform),
        emission: Animated::Static(LightEmission {
            intensity,
            exposure: 0.0,
            color: [1.0; 3],
            color_temperature: None,
            diffuse: 1.0,
            specular: 1.0,
        }),
        normalize,
        visible: Animated::Static(true),
        emission_keys: None,
    }
}

/// A camera at `eye` looking at `target` with a `focal_mm` lens on a 36 mm-wide back.
pub fn camera(eye: DVec3, target: DVec3, focal_mm: f32) -> CameraDesc {
    let view = DAffine3::look_at_rh(eye, target, DVec3::Y);
    CameraDesc {
        path: "/Camera".into(),
        transform: Animated::Static(view.inverse()),
        projection: Projection::Perspective,
        lens: Animated::Static(LensDesc {
            focal_length_mm: focal_mm,
            horizontal_aperture_mm: 36.0,
            vertical_aperture_mm: 36.0,
            horizontal_aperture_offset_mm: 0.0,
            vertical_aperture_offset_mm: 0.0,
            clipping_range_m: [0.001, 1e6],
            f_stop: 0.0,
            focus_distance_m: 1.0,
        }),
        shutter: [0.0, 0.0],
        exposure: Animated::Static(1.0),
    }
}

/// Adds mesh `m` to `scene`, placed once where it is, bound to `material`.
pub fn add(scene: &mut SceneDesc, m: MeshDesc, material: Option<u32>) {
    let id = scene.meshes.len() as u32;
    let path = m.path.clone();
    scene.meshes.push(m);
    scene.objects.push(object(&path, id, material));
}

/// The Cornell box (1 m cube, open at +Z) with a square light under the ceiling: as a UsdLux
/// `RectLight` when `rect_light`, else as an emissive quad.
pub fn cornell_box(rect_light: bool) -> SceneDesc {
    let mut s = empty("<cornell box>");
    s.materials = vec![
        lambert("/Looks/White", [0.73; 3]),
        lambert("/Looks/Red", [0.63, 0.065, 0.05]),
        lambert("/Looks/Green", [0.14, 0.45, 0.091]),
    ];
    let (w, r, g) = (Some(0), Some(1), Some(2));
    add(
        &mut s,
        quad(
            "/Box/Floor",
            [[0., 0., 1.], [1., 0., 1.], [1., 0., 0.], [0., 0., 0.]],
        ),
        w,
    );
    add(
        &mut s,
        quad(
            "/Box/Ceiling",
            [[0., 1., 0.], [1., 1., 0.], [1., 1., 1.], [0., 1., 1.]],
        ),
        w,
    );
    add(
        &mut s,
        quad(
            "/Box/Back",
            [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
        ),
        w,
    );
    add(
        &mut s,
        quad(
            "/Box/Left",
            [[0., 0., 1.], [0., 0., 0.], [0., 1., 0.], [0., 1., 1.]],
        ),
        r,
    );
    add(
        &mut s,
        quad(
            "/Box/Right",
            [[1., 0., 0.], [1., 0., 1.], [1., 1., 1.], [1., 1., 0.]],
        ),
        g,
    );
    // A block on the floor.
    let b = |x: f32, y: f32, z: f32| [x, y, z];
    let (x0, x1, z0, z1, h) = (0.55, 0.8, 0.25, 0.5, 0.6);
    let pts = vec![
        b(x0, 0., z0),
        b(x1, 0., z0),
        b(x1, 0., z1),
        b(x0, 0., z1),
        b(x0, h, z0),
        b(x1, h, z0),
        b(x1, h, z1),
        b(x0, h, z1),
    ];
    let tris = vec![
        [4, 7, 6],
        [4, 6, 5], // top
        [3, 2, 6],
        [3, 6, 7], // front
        [1, 0, 4],
        [1, 4, 5], // back
        [0, 3, 7],
        [0, 7, 4], // left
        [2, 1, 5],
        [2, 5, 6], // right
    ];
    add(&mut s, mesh("/Box/Block", pts, tris), w);
    if rect_light {
        // Facing down: local −Z to world −Y.
        let m = DAffine3::from_translation(DVec3::new(0.5, 0.999, 0.5))
            * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
        s.lights.push(light(
            "/Lights/Key",
            LightShape::Rect {
                width: 0.3,
                height: 0.3,
                texture: None,
            },
            m,
            15.0,
            false,
        ));
    } else {
        let mut e = lambert("/Looks/Emitter", [0.0; 3]);
        e.emissive_color = Input::Constant([15.0; 3]);
        s.materials.push(e);
        add(
            &mut s,
            quad(
                "/Lights/Panel",
                [
                    [0.35, 0.999, 0.35],
                    [0.65, 0.999, 0.35],
                    [0.65, 0.999, 0.65],
                    [0.35, 0.999, 0.65],
                ],
            ),
            Some(3),
        );
    }
    s.camera = Some(camera(
        DVec3::new(0.5, 0.5, 2.2),
        DVec3::new(0.5, 0.5, 0.0),
        40.0,
    ));
    s.render.resolution = [64, 64];
    s
}

/// A white diffuse sphere (albedo `rho`) under a constant dome of radiance 1.
pub fn furnace(rho: f32) -> SceneDesc {
    let mut s = empty("<furnace>");
    s.materials = vec![lambert("/Looks/White", [rho; 3])];
    add(&mut s, sphere("/Sphere", 1.0, 48, 96), Some(0));
    s.lights.push(light(
        "/Sky",
        LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        1.0,
        false,
    ));
    s.camera = Some(camera(DVec3::new(0.0, 0.0, 4.0), DVec3::ZERO, 50.0));
    s.render.resolution = [32, 32];
    s
}

/// A large Lambertian plane of albedo `rho` at y = 0, seen from above, lit by a distant light
/// `tilt` radians from the zenith with `angle` degrees of diameter and the given intensity.
pub fn lambert_plane(
    rho: f32,
    tilt: f64,
    angle: f32,
    intensity: f32,
    normalize: bool,
) -> SceneDesc {
    let mut s = empty("<lambert plane>");
    s.materials = vec![lambert("/Looks/Grey", [rho; 3])];
    add(&mut s, ground("/Plane", 100.0), Some(0));
    // Local −Z points down, then tilts.
    let m =
        DAffine3::from_rotation_z(tilt) * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    s.lights.push(light(
        "/Sun",
        LightShape::Distant { angle },
        m,
        intensity,
        normalize,
    ));
    s.camera = Some(camera(DVec3::new(0.0, 3.0, 0.01), DVec3::ZERO, 50.0));
    s.render.resolution = [16, 16];
    s
}

/// Veach's "door ajar" in miniature: a closed room lit only through a small opening in its
/// wall by a rect light in the next room, so almost all of the light a camera in the first room
/// sees has bounced through the opening: the case where light tracing pays.
pub fn small_opening() -> SceneDesc {
    let mut s = empty("<small opening>");
    s.materials = vec![lambert("/Looks/White", [0.7; 3])];
    let w = Some(0);
    // Two rooms side by side, [0, 1] and [1, 2] in x.
    for (name, x0, x1) in [("/RoomA", 0.0, 1.0), ("/RoomB", 1.0, 2.0)] {
        let f = |n: &str| format!("{name}/{n}");
        add(
            &mut s,
            quad(
                &f("Floor"),
                [[x0, 0., 1.], [x1, 0., 1.], [x1, 0., 0.], [x0, 0., 0.]],
            ),
            w,
        );
        add(
            &mut s,
            quad(
                &f("Ceiling"),
                [[x0, 1., 0.], [x1, 1., 0.], [x1, 1., 1.], [x0, 1., 1.]],
            ),
            w,
        );
        add(
            &mut s,
            quad(
                &f("Back"),
                [[x0, 0., 0.], [x1, 0., 0.], [x1, 1., 0.], [x0, 1., 0.]],
            ),
            w,
        );
        add(
            &mut s,
            quad(
                &f("Front"),
                [[x1, 0., 1.], [x0, 0., 1.], [x0, 1., 1.], [x1, 1., 1.]],
            ),
            w,
        );
    }
    add(
        &mut s,
        quad(
            "/RoomA/Left",
            [[0., 0., 1.], [0., 0., 0.], [0., 1., 0.], [0., 1., 1.]],
        ),
        w,
    );
    add(
        &mut s,
        quad(
            "/RoomB/Right",
            [[2., 0., 0.], [2., 0., 1.], [2., 1., 1.], [2., 1., 0.]],
        ),
        w,
    );
    // The shared wall at x = 1, with a 0.12 m square opening low down near the back.
    let (z0, z1, y0, y1) = (0.2, 0.32, 0.05, 0.17);
    for (name, za, zb, ya, yb) in [
        ("/Wall/Front", z1, 1.0, 0.0, 1.0),
        ("/Wall/Back", 0.0, z0, 0.0, 1.0),
        ("/Wall/Top", z0, z1, y1, 1.0),
        ("/Wall/Bottom", z0, z1, 0.0, y0),
    ] {
        add(
            &mut s,
            quad(
                name,
                [[1., ya, za], [1., ya, zb], [1., yb, zb], [1., yb, za]],
            ),
            w,
        );
    }
    // The light: under the second room's ceiling, facing down.
    let m = DAffine3::from_translation(DVec3::new(1.6, 0.99, 0.6))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    s.lights.push(light(
        "/Lights/Key",
        LightShape::Rect {
            width: 0.3,
            height: 0.3,
            texture: None,
        },
        m,
        200.0,
        false,
    ));
    // The camera in the first room, looking at the wall with the opening.
    s.camera = Some(camera(
        DVec3::new(0.15, 0.5, 0.95),
        DVec3::new(0.8, 0.35, 0.3),
        20.0,
    ));
    s.render.resolution = [32, 32];
    s
}
