//! What light subpaths start from: the choice of light by power, and every light's emitted-ray
//! sampling against its densities.

use glam::{DAffine3, DVec3, Vec3};
use renderer::geometry::{Frame, Rgb};
use renderer::light::select::LightSelector;
use renderer::light::{Light, LightShapeKind, SceneSphere};
use renderer::scene::{Input, LightShape};
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};

use crate::util::*;

const SPHERE: SceneSphere = SceneSphere {
    center: Vec3::ZERO,
    radius: 10.0,
};

fn light(shape: LightShapeKind) -> Light {
    Light {
        shape,
        radiance: Rgb::ONE,
        path: "/L".into(),
    }
}

/// Adds a two-sided emissive triangle `/Tri` (radiance 4, area 0.25, normal −y) to `d`, with the
/// scene's first material and mesh.
fn add_glowing_triangle(d: &mut renderer::SceneDesc) {
    let mut glow = scenes::lambert("/Looks/Glow", [0.5; 3]);
    glow.emissive_color = Input::Constant([4.0; 3]);
    d.materials.push(glow);
    let mut tri = scenes::mesh(
        "/Tri",
        vec![[0., 0., 0.], [1., 0., 0.], [0., 0., 0.5]],
        vec![[0, 1, 2]],
    );
    tri.double_sided = true;
    d.meshes.push(tri);
    d.objects.push(scenes::object("/Tri", 0, Some(0)));
}

#[test]
fn lights_are_chosen_in_proportion_to_their_power() {
    use std::f64::consts::PI;
    // One of each light, powers by their closed forms (radiance L, intensity I, irradiance E):
    // rect π A L, disk π A L, sphere π (4π r²) L, point 4π I, emissive triangle (two faces)
    // 2π A L, sharp distant light π R² E, dome π R² · π L.
    let mut d = scenes::empty("lights");
    let up = DAffine3::from_translation(DVec3::new(0.0, 2.0, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    let rect = LightShape::Rect {
        width: 0.5,
        height: 0.2,
        texture: None,
    };
    d.lights.push(scenes::light("/Rect", rect, up, 3.0, false));
    d.lights.push(scenes::light(
        "/Disk",
        LightShape::Disk { radius: 0.3 },
        up,
        2.0,
        false,
    ));
    let sphere = LightShape::Sphere {
        radius: 0.1,
        treat_as_point: false,
    };
    d.lights
        .push(scenes::light("/Sphere", sphere, up, 5.0, false));
    let point = LightShape::Sphere {
        radius: 0.0,
        treat_as_point: true,
    };
    d.lights
        .push(scenes::light("/Point", point, up, 0.7, false));
    d.lights.push(scenes::light(
        "/Sun",
        LightShape::Distant { angle: 0.0 },
        up,
        0.01,
        false,
    ));
    d.lights.push(scenes::light(
        "/Sky",
        LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.002,
        false,
    ));
    add_glowing_triangle(&mut d);
    let scene = Scene::new(d);
    let frame = scene.frame(0, &FrameOptions { resolution: [4, 4] });
    let r2 = (frame.sphere.radius as f64).powi(2);
    let expected_power = |l: &Light| -> f64 {
        match l.path.as_str() {
            "/Rect" => PI * 0.1 * 3.0,
            "/Disk" => PI * (PI * 0.09) * 2.0,
            "/Sphere" => PI * (4.0 * PI * 0.01) * 5.0,
            "/Point" => 4.0 * PI * 0.7,
            "/Sun" => PI * r2 * 0.01,
            "/Sky" => PI * r2 * PI * 0.002,
            "/Tri" => 2.0 * PI * 0.25 * 4.0,
            other => panic!("unexpected light {other}"),
        }
    };
    let powers: Vec<f64> = frame.lights.iter().map(expected_power).collect();
    let total: f64 = powers.iter().sum();
    assert_eq!(frame.lights.len(), 7);
    for (i, l) in frame.lights.iter().enumerate() {
        let pmf = frame.selector.pmf(i) as f64;
        let expected = powers[i] / total;
        assert!(
            (pmf - expected).abs() < 1e-4 * expected.max(1e-3) + 1e-6,
            "{}: pmf {pmf}, power share {expected}",
            l.path
        );
    }
    // Sampling the selector lands on each light as often as its pmf says (χ²).
    let n = 200_000;
    let mut counts = vec![0f64; frame.lights.len()];
    let mut rng = Pcg::new(3);
    for _ in 0..n {
        let (i, pmf) = frame.selector.sample(rng.f32()).expect("a light");
        assert_eq!(pmf, frame.selector.pmf(i));
        counts[i] += 1.0;
    }
    let chi2: f64 = counts
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let e = frame.selector.pmf(i) as f64 * n as f64;
            (c - e).powi(2) / e
        })
        .sum();
    let pv = chi2_p_value(chi2, (counts.len() - 1) as f64);
    assert!(pv > CHI2_ALPHA, "selector χ² p-value {pv}");
    // A black light is never chosen; all-black lights are chosen uniformly.
    let black = LightSelector::new(&[light(LightShapeKind::Dome)], &SPHERE);
    assert_eq!(black.pmf(0), 1.0);
    let mut dark = light(LightShapeKind::Dome);
    dark.radiance = Rgb::ZERO;
    let two = LightSelector::new(&[dark, light(LightShapeKind::Dome)], &SPHERE);
    assert_eq!((two.pmf(0), two.pmf(1)), (0.0, 1.0));
}

/// χ² of the directions `sample_emission` draws, in the frame of each sample's own normal (or
/// the world for lights without one), against `pdf_emission`.
fn check_directions(name: &str, l: &Light) {
    let pdf = |w_local: Vec3| -> f32 {
        // Densities depend on the direction relative to the normal only: evaluate at a fixed
        // normal (up) for lights that have one.
        let (dir, n) = match l.shape {
            LightShapeKind::Point { .. }
            | LightShapeKind::Dome
            | LightShapeKind::Distant { .. } => (w_local, Vec3::ZERO),
            _ => (w_local, Vec3::Z),
        };
        l.pdf_emission(dir, n, &SPHERE, 0.0).1
    };
    let pv = chi2_directions(
        100_000,
        |rng| {
            let e = l.sample_emission(rng.vec2(), rng.vec2(), &SPHERE, 0.0)?;
            Some(if e.normal == Vec3::ZERO {
                e.dir
            } else {
                // Two-sided emitters sample either face: express the direction in the frame of
                // the face it leaves, flipped to the triangle's own normal.
                let f = Frame::from_normal(e.normal);
                let local = f.to_local(e.dir);
                let flip = match &l.shape {
                    LightShapeKind::Triangle { normal, .. } if e.normal.dot(*normal) < 0.0 => -1.0,
                    _ => 1.0,
                };
                Vec3::new(local.x, local.y, local.z * flip)
            })
        },
        pdf,
        13,
    );
    assert!(pv > CHI2_ALPHA, "{name}: χ² p-value {pv}");
}

/// Positions `sample_emission` draws on a parallelogram light, χ² against uniform by area (the
/// `1 / area` its `pdf_pos` claims).
fn check_positions_uniform(name: &str, l: &Light, corner: Vec3, ex: Vec3, ey: Vec3) {
    const N: usize = 10;
    let n = 100_000;
    let mut counts = [0f64; N * N];
    let mut rng = Pcg::new(17);
    for _ in 0..n {
        let e = l
            .sample_emission(rng.vec2(), rng.vec2(), &SPHERE, 0.0)
            .expect("a sample");
        assert!((e.pdf_pos * l.area() - 1.0).abs() < 1e-5, "{name}: pdf_pos");
        let d = e.origin - corner;
        let (u, v) = (
            d.dot(ex) / ex.length_squared(),
            d.dot(ey) / ey.length_squared(),
        );
        let (i, j) = ((u * N as f32) as usize, (v * N as f32) as usize);
        counts[i.min(N - 1) * N + j.min(N - 1)] += 1.0;
    }
    let e = n as f64 / (N * N) as f64;
    let chi2: f64 = counts.iter().map(|c| (c - e).powi(2) / e).sum();
    let pv = chi2_p_value(chi2, (N * N - 1) as f64);
    assert!(pv > CHI2_ALPHA, "{name}: positions χ² p-value {pv}");
}

#[test]
fn emitted_rays_follow_their_densities() {
    let (corner, ex, ey) = (
        Vec3::new(-0.5, 1.0, -0.3),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.2, 0.8),
    );
    let quad = light(LightShapeKind::Quad {
        corner,
        ex,
        ey,
        normal: ex.cross(ey).normalize(),
        area: ex.cross(ey).length(),
    });
    check_directions("quad", &quad);
    check_positions_uniform("quad", &quad, corner, ex, ey);
    let disk = light(LightShapeKind::Disk {
        center: Vec3::Y,
        ex: Vec3::X * 0.6,
        ey: Vec3::Z * 0.3,
        normal: -Vec3::Y,
        area: std::f32::consts::PI * 0.18,
    });
    check_directions("disk", &disk);
    let sphere = light(LightShapeKind::Sphere {
        center: Vec3::new(0.0, 0.0, 2.0),
        radius: 0.7,
    });
    check_directions("sphere", &sphere);
    check_directions("point", &light(LightShapeKind::Point { position: Vec3::Y }));
    check_directions("dome", &light(LightShapeKind::Dome));
    check_directions(
        "distant cone",
        &light(LightShapeKind::Distant {
            toward: Vec3::new(0.3, 0.9, 0.1).normalize(),
            versine: 0.1,
        }),
    );
    // An emissive triangle (both faces) through the scene builder.
    let mut d = scenes::empty("tri");
    add_glowing_triangle(&mut d);
    let scene = Scene::new(d);
    let frame = scene.frame(0, &FrameOptions { resolution: [4, 4] });
    let tri = &frame.lights[0];
    check_directions("triangle", tri);
    // One-sided (USD's default, doubleSided = false): the front hemisphere only.
    let mut one = tri.clone();
    if let LightShapeKind::Triangle { two_sided, .. } = &mut one.shape {
        *two_sided = false;
    }
    check_directions("one-sided triangle", &one);
    let mut rng = Pcg::new(9);
    for _ in 0..1000 {
        let e = one
            .sample_emission(rng.vec2(), rng.vec2(), &SPHERE, 0.0)
            .expect("a sample");
        // The triangle is wound with its normal along −y.
        assert!(e.dir.y < 0.0, "a one-sided triangle emitted from its back");
    }
    let mut rng = Pcg::new(5);
    let (mut front, n) = (0, 20_000);
    for _ in 0..n {
        let e = tri
            .sample_emission(rng.vec2(), rng.vec2(), &SPHERE, 0.0)
            .expect("a sample");
        if e.dir.y > 0.0 {
            front += 1;
        }
        assert!(e.origin.y.abs() < 1e-6 && e.origin.x + 2.0 * e.origin.z <= 1.0 + 1e-5);
    }
    // Half the rays leave each face.
    assert!(
        (front as f32 / n as f32 - 0.5).abs() < 0.02,
        "{front} of {n} up"
    );
}

#[test]
fn the_emission_check_catches_a_wrong_density() {
    // Negative control: a quad light whose stated direction density is 5 % off its samples.
    let quad = light(LightShapeKind::Quad {
        corner: Vec3::ZERO,
        ex: Vec3::X,
        ey: Vec3::Z,
        normal: Vec3::Y,
        area: 1.0,
    });
    let pv = chi2_directions(
        100_000,
        |rng| {
            let e = quad.sample_emission(rng.vec2(), rng.vec2(), &SPHERE, 0.0)?;
            Some(Frame::from_normal(e.normal).to_local(e.dir))
        },
        |w| {
            // A density that leans 5 % toward the normal (still integrates to about one).
            let p = quad.pdf_emission(w, Vec3::Z, &SPHERE, 0.0).1;
            p * (0.95 + 0.1 * w.z.max(0.0).powi(2) * 1.5)
        },
        13,
    );
    assert!(pv < CHI2_ALPHA, "a wrong density went unseen: p = {pv}");
}

#[test]
fn the_camera_does_not_change_which_light_is_chosen() {
    // The sphere lights at infinity start from bounds the geometry and the lights, not the
    // camera: moving the camera a kilometre away must not hand the dome the local lights'
    // samples (its power grows with the sphere's area).
    let mut d = scenes::cornell_box(true);
    d.lights.push(scenes::light(
        "/Sky",
        LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        0.05,
        false,
    ));
    // A sphere light outside the box is inside the sphere.
    d.lights.push(scenes::light(
        "/Bulb",
        LightShape::Sphere {
            radius: 0.1,
            treat_as_point: false,
        },
        DAffine3::from_translation(DVec3::new(3.0, 0.5, 0.5)),
        1.0,
        false,
    ));
    let pmfs = |d: &renderer::SceneDesc| {
        let scene = Scene::new(d.clone());
        let frame = scene.frame(0, &FrameOptions { resolution: [4, 4] });
        let c = frame.sphere.center;
        assert!((Vec3::new(3.1, 0.5, 0.5) - c).length() <= frame.sphere.radius * 1.0001);
        (0..frame.lights.len())
            .map(|i| frame.selector.pmf(i))
            .collect::<Vec<_>>()
    };
    let near = pmfs(&d);
    let mut far = d.clone();
    far.camera = Some(scenes::camera(
        DVec3::new(0.5, 0.5, 1000.0),
        DVec3::new(0.5, 0.5, 0.0),
        40.0,
    ));
    assert_eq!(near, pmfs(&far));
    assert!(near[0] > 0.5, "the key light's share {}", near[0]);
}

#[test]
fn primvar_driven_emission_lights_the_scene() {
    // An emissive colour read from displayColor (fallback black) emits the primvar's value:
    // the box renders exactly as with the same constant emission.
    let constant = scenes::cornell_box(false);
    let mut from_primvar = constant.clone();
    let emitter = from_primvar.materials.len() - 1;
    from_primvar.materials[emitter].emissive_color = Input::Primvar {
        name: "displayColor".into(),
        fallback: [0.0; 3],
    };
    let panel = from_primvar
        .meshes
        .iter_mut()
        .find(|m| m.path == "/Lights/Panel")
        .expect("the panel");
    panel.display_color = Some(renderer::scene::Primvar {
        interpolation: renderer::scene::Interpolation::Constant,
        values: renderer::scene::Animated::Static(vec![[15.0; 3]]),
    });
    for k in [
        renderer::integrator::IntegratorKind::Pt,
        renderer::integrator::IntegratorKind::Bdpt,
    ] {
        let s = settings(k, 4, 1);
        let (a, b) = (render(&constant, &s), render(&from_primvar, &s));
        assert!(mean(&a).x > 0.05);
        assert!(a == b, "{k:?}: primvar-driven emission renders differently");
    }
}

/// A Lambertian floor at y = 0 under an emissive square 1 m up whose wound normal points up
/// (away from the floor) or down, `doubleSided` or not: direct light only.
fn floor_under_panel(facing_down: bool, double_sided: bool) -> f32 {
    use renderer::integrator::{IntegratorKind, RenderSettings};
    let mut d = scenes::empty("panel");
    d.materials = vec![scenes::lambert("/Looks/Floor", [0.5; 3])];
    let mut glow = scenes::lambert("/Looks/Glow", [0.0; 3]);
    glow.emissive_color = Input::Constant([1.0; 3]);
    d.materials.push(glow);
    d.meshes.push(scenes::ground("/Floor", 5.0));
    let (a, b) = ([-0.5, 1.0, -0.5], [0.5, 1.0, 0.5]);
    // Counter-clockwise seen from above: the wound normal points up.
    let mut corners = [
        [a[0], 1., b[2]],
        [b[0], 1., b[2]],
        [b[0], 1., a[2]],
        [a[0], 1., a[2]],
    ];
    if facing_down {
        corners.reverse();
    }
    let mut panel = scenes::quad("/Panel", corners);
    panel.double_sided = double_sided;
    d.meshes.push(panel);
    d.objects = vec![
        scenes::object("/Floor", 0, Some(0)),
        scenes::object("/Panel", 1, Some(1)),
    ];
    let mut cam = scenes::camera(DVec3::new(0.0, 0.5, 0.001), DVec3::ZERO, 200.0);
    if let renderer::scene::Animated::Static(l) = &mut cam.lens {
        l.clipping_range_m = [0.01, 100.0];
    }
    d.camera = Some(cam);
    d.render.resolution = [8, 8];
    let mut total = 0.0;
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let s = RenderSettings {
            max_depth: 1,
            ..settings(k, 64, 2)
        };
        total += mean(&render(&d, &s)).x;
    }
    total / 2.0
}

#[test]
fn single_sided_emitters_light_only_their_front() {
    // Under a unit square of radiance 1 at height 1 facing it, the irradiance on its axis is
    // E = π L F with F the view factor to a parallel rectangle, summed over its four corner
    // quadrants (a × b at distance 1: F = [A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))]
    // / 2π); the floor shows E·ρ/π. Facing away, and not doubleSided, the floor gets nothing.
    let (x, y) = (0.5f64, 0.5f64);
    // View factor from a point to a coaxial x × y rectangle at distance 1 (per quadrant).
    let (a, b) = (x, y);
    let quadrant = (a / (1.0 + a * a).sqrt() * (b / (1.0 + a * a).sqrt()).atan()
        + b / (1.0 + b * b).sqrt() * (a / (1.0 + b * b).sqrt()).atan())
        / (2.0 * std::f64::consts::PI);
    let e = 4.0 * quadrant * std::f64::consts::PI;
    let expected = (e * 0.5 / std::f64::consts::PI) as f32;
    let down = floor_under_panel(true, false);
    assert!(
        (down - expected).abs() < 0.01 * expected,
        "{down} vs {expected}"
    );
    let away = floor_under_panel(false, false);
    assert!(away == 0.0, "a one-sided emitter lit its back: {away}");
    let both = floor_under_panel(false, true);
    assert!(
        (both - expected).abs() < 0.01 * expected,
        "doubleSided: {both} vs {expected}"
    );
}
