//! Light sampling against its density, and UsdLux's units.

use glam::{DAffine3, DVec3, Vec3};
use renderer::geometry::{Ray, Rgb};
use renderer::light::{Light, LightShapeKind, SceneSphere};
use renderer::scene::LightShape;
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};

use crate::util::*;

fn light(shape: LightShapeKind) -> Light {
    Light {
        shape,
        radiance: Rgb::ONE,
        path: "/L".into(),
    }
}

const SPHERE: SceneSphere = SceneSphere {
    center: Vec3::ZERO,
    radius: 10.0,
};

/// χ² of `sample_li` from `p` against `pdf_li`, evaluated where a ray in each direction meets
/// the light.
fn check(name: &str, l: &Light, p: Vec3) {
    let pdf = |wi: Vec3| -> f32 {
        if l.is_infinite() {
            return l.pdf_li(p, wi, Vec3::ZERO, Vec3::ZERO, 0.0);
        }
        let ray = Ray::new(p, wi, f32::INFINITY, 0.0);
        match l.intersect(&ray) {
            // The sampler picks the nearer side of a sphere seen from outside.
            Some((_, q, n)) => l.pdf_li(p, wi, q, n, 0.0),
            None => 0.0,
        }
    };
    let pv = chi2_directions(
        100_000,
        |rng| l.sample_li(p, rng.vec2(), &SPHERE, 0.0).map(|s| s.wi),
        pdf,
        7,
    );
    assert!(pv > CHI2_ALPHA, "{name}: χ² p-value {pv}");
}

#[test]
fn light_sampling_matches_its_pdf() {
    let quad = light(LightShapeKind::Quad {
        corner: Vec3::new(-0.5, 1.0, -0.3),
        ex: Vec3::new(1.0, 0.0, 0.0),
        ey: Vec3::new(0.0, 0.2, 0.8),
        normal: Vec3::new(0.0, -0.8, 0.2).normalize(),
        area: Vec3::new(1.0, 0.0, 0.0)
            .cross(Vec3::new(0.0, 0.2, 0.8))
            .length(),
    });
    check("quad", &quad, Vec3::new(0.1, -0.2, 0.0));
    let (ex, ey) = (Vec3::new(0.6, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.3));
    let disk = light(LightShapeKind::Disk {
        center: Vec3::new(0.0, 1.0, 0.0),
        ex,
        ey,
        normal: -Vec3::Y,
        area: std::f32::consts::PI * ex.cross(ey).length(),
    });
    check("disk", &disk, Vec3::new(0.3, 0.0, 0.2));
    let sphere = light(LightShapeKind::Sphere {
        center: Vec3::new(0.0, 0.0, 2.0),
        radius: 0.7,
    });
    check("sphere outside", &sphere, Vec3::ZERO);
    check("sphere inside", &sphere, Vec3::new(0.0, 0.2, 2.1));
    check(
        "distant cone",
        &light(LightShapeKind::Distant {
            toward: Vec3::new(0.3, 0.9, 0.1).normalize(),
            versine: 0.1,
        }),
        Vec3::ZERO,
    );
    check("dome", &light(LightShapeKind::Dome), Vec3::ZERO);
}

/// Irradiance at `p` (normal `n`) from one light, by sampling it.
fn irradiance(l: &Light, p: Vec3, n: Vec3) -> f32 {
    let mut rng = Pcg::new(5);
    let count = 200_000;
    let mut e = 0.0;
    for _ in 0..count {
        if let Some(s) = l.sample_li(p, rng.vec2(), &SPHERE, 0.0) {
            e += s.li.x * s.wi.dot(n).max(0.0) / s.pdf;
        }
    }
    e / count as f32
}

fn frame_lights(desc: renderer::SceneDesc) -> Vec<Light> {
    let scene = Scene::new(desc);
    scene.frame(0, &FrameOptions { resolution: [4, 4] }).lights
}

#[test]
fn usdlux_normalize_keeps_power_as_size_changes() {
    // A rect light 5 m above a point, facing it. With normalize, the irradiance is I/d² whatever
    // its size; without, it grows with the area.
    let down = DAffine3::from_translation(DVec3::new(0.0, 5.0, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    for (w, h) in [(0.1, 0.1), (0.4, 0.2)] {
        let rect = LightShape::Rect {
            width: w,
            height: h,
            texture: None,
        };
        let mut d = scenes::empty("rect");
        d.lights
            .push(scenes::light("/L", rect.clone(), down, 100.0, true));
        let lights = frame_lights(d.clone());
        let e = irradiance(&lights[0], Vec3::ZERO, Vec3::Y);
        assert!(
            (e - 100.0 / 25.0).abs() < 0.02 * 4.0,
            "normalized {w}x{h}: E = {e}"
        );
        d.lights[0].normalize = false;
        let lights = frame_lights(d);
        let e = irradiance(&lights[0], Vec3::ZERO, Vec3::Y);
        let expected = 100.0 * w * h / 25.0;
        assert!(
            (e - expected).abs() < 0.02 * expected,
            "unnormalized {w}x{h}: E = {e}, expected {expected}"
        );
    }
    // Exposure doubles per stop.
    let mut d = scenes::empty("rect");
    d.lights.push(scenes::light(
        "/L",
        LightShape::Rect {
            width: 0.1,
            height: 0.1,
            texture: None,
        },
        down,
        100.0,
        true,
    ));
    if let renderer::scene::Animated::Static(e) = &mut d.lights[0].emission {
        e.exposure = 2.0;
        e.color = [0.5, 1.0, 0.25];
    }
    let lights = frame_lights(d);
    let expected = Rgb::new(0.5, 1.0, 0.25) * 400.0 / 0.01;
    assert!((lights[0].radiance - expected).abs().max_element() < 1e-3 * expected.max_element());
}

#[test]
fn sphere_and_point_lights_have_the_same_power() {
    // A sphere light and its treat-as-point version light a far point the same.
    let at = DAffine3::from_translation(DVec3::new(0.0, 4.0, 0.0));
    let mut d = scenes::empty("spheres");
    d.lights.push(scenes::light(
        "/S",
        LightShape::Sphere {
            radius: 0.2,
            treat_as_point: false,
        },
        at,
        10.0,
        false,
    ));
    d.lights.push(scenes::light(
        "/P",
        LightShape::Sphere {
            radius: 0.2,
            treat_as_point: true,
        },
        at,
        10.0,
        false,
    ));
    let lights = frame_lights(d);
    let e_sphere = irradiance(&lights[0], Vec3::ZERO, Vec3::Y);
    let e_point = irradiance(&lights[1], Vec3::ZERO, Vec3::Y);
    assert!(
        (e_sphere - e_point).abs() < 0.01 * e_point,
        "{e_sphere} vs {e_point}"
    );
}

#[test]
fn disk_and_sphere_irradiance_match_their_closed_forms() {
    // On the axis of a disk of radius a at height h, facing it: E = π L a² / (h² + a²).
    for (a, h) in [(0.5f32, 1.0f32), (0.1, 3.0), (2.0, 0.5)] {
        let disk = light(LightShapeKind::Disk {
            center: Vec3::new(0.0, h, 0.0),
            ex: Vec3::X * a,
            ey: Vec3::Z * a,
            normal: -Vec3::Y,
            area: std::f32::consts::PI * a * a,
        });
        let e = irradiance(&disk, Vec3::ZERO, Vec3::Y);
        let expected = std::f32::consts::PI * a * a / (h * h + a * a);
        assert!(
            (e - expected).abs() < 0.01 * expected,
            "disk a {a} h {h}: {e} vs {expected}"
        );
    }
    // Facing a sphere of radius r at distance d: E = π L r² / d², down to a 1 cm bulb at 40 m
    // (where cos θmax is 1 in f32), and every sampled point lies on the sphere.
    for (r, d) in [
        (0.5f32, 1.0f32),
        (0.1, 3.0),
        (0.01, 10.0),
        (0.01, 40.0),
        (1e-3, 100.0),
    ] {
        let center = Vec3::new(0.3, d, -0.2);
        let sphere = light(LightShapeKind::Sphere { center, radius: r });
        let p = Vec3::new(0.3, 0.0, -0.2);
        let e = irradiance(&sphere, p, Vec3::Y);
        let expected = std::f32::consts::PI * r * r / (d * d);
        assert!(
            (e - expected).abs() < 0.01 * expected,
            "sphere r {r} d {d}: {e} vs {expected}"
        );
        let mut rng = Pcg::new(11);
        for _ in 0..1000 {
            let s = sphere
                .sample_li(p, rng.vec2(), &SPHERE, 0.0)
                .expect("a sample");
            let off = ((s.point - center).length() - r).abs();
            assert!(
                off < 1e-3 * r + 4e-7 * d,
                "r {r} d {d}: point {off} off the sphere"
            );
            assert!((s.point - p).normalize().dot(s.wi) > 1.0 - 1e-6);
            assert!(s.pdf.is_finite() && s.pdf > 0.0);
        }
    }
}
