//! Normalized disk and sphere lights against their closed forms.

use super::*;

const LAMP_HEIGHT: f32 = 3.0;

/// A Lambertian plane (ρ = 0.5) at y = 0 under a light 3 m up, facing down, seen from 1 m
/// through a 1000 mm lens: a 3.6 cm patch around the light's axis, where the irradiance varies
/// by under 10⁻⁴. Returns the measured irradiance π·L/ρ.
fn irradiance_under(shape: LightShape, intensity: f32, normalize: bool) -> f32 {
    let mut s = scenes::empty("<plane under a light>");
    s.materials = vec![scenes::lambert("/Looks/Grey", [0.5; 3])];
    let r = 4.0;
    s.meshes.push(scenes::quad(
        "/Plane",
        [[-r, 0., r], [r, 0., r], [r, 0., -r], [-r, 0., -r]],
    ));
    s.objects.push(scenes::object("/Plane", 0, Some(0)));
    let m = DAffine3::from_translation(DVec3::new(0.0, LAMP_HEIGHT as f64, 0.0))
        * DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2);
    s.lights
        .push(scenes::light("/Lamp", shape, m, intensity, normalize));
    s.camera = Some(scenes::camera(
        DVec3::new(0.0, 1.0, 0.001),
        DVec3::ZERO,
        1000.0,
    ));
    s.render.resolution = [8, 8];
    mean_radiance(&film_at(&s, 0, &pt(64))).x * std::f32::consts::PI / 0.5
}

/// With `normalize`, a light's radiance is intensity / area (README), so under a disk of radius
/// a at height h, on its axis, E = π·L·a²/(h² + a²) = I/(h² + a²), and under a sphere of radius r
/// at distance d, E = π·L·r²/d² = I/(4d²): the irradiance keeps (the sphere's exactly, the
/// disk's up to a²/h²) while the light grows from r = 0.1 to 0.4 (disk) and 0.05 to 0.3
/// (sphere), each within 0.5 % of its closed form. Without `normalize`, L = I and
/// the irradiance grows with the area as the same closed forms say. Negative controls: the disk
/// at a = 0.4 fails the point-source form I/h² (1.7 % off), and 2 % more intensity fails the
/// sphere's check.
#[test]
fn normalized_disk_and_sphere_lights_match_their_closed_forms() {
    let (i, h) = (10.0f32, LAMP_HEIGHT);
    let ok = |e: f32, want: f32| (e - want).abs() < 5e-3 * want;
    let mut report = Vec::new();
    for a in [0.1f32, 0.4] {
        let e = irradiance_under(LightShape::Disk { radius: a }, i, true);
        let want = i / (h * h + a * a);
        assert!(
            ok(e, want),
            "normalized disk a = {a}: E = {e}, expected {want}"
        );
        let raw = irradiance_under(LightShape::Disk { radius: a }, i, false);
        let want_raw = std::f32::consts::PI * i * a * a / (h * h + a * a);
        assert!(
            ok(raw, want_raw),
            "disk a = {a}: E = {raw}, expected {want_raw}"
        );
        report.push(format!(
            "disk a {a}: E {e} (closed form {want}), unnormalized {raw} ({want_raw})"
        ));
        if a == 0.4 {
            assert!(!ok(e, i / (h * h)), "the a²/h² term is not resolved");
        }
    }
    for r in [0.05f32, 0.3] {
        let shape = LightShape::Sphere {
            radius: r,
            treat_as_point: false,
        };
        let e = irradiance_under(shape.clone(), i, true);
        let want = i / (4.0 * h * h);
        assert!(
            ok(e, want),
            "normalized sphere r = {r}: E = {e}, expected {want}"
        );
        assert!(!ok(e, 1.02 * want), "sphere r = {r}: 2 % more passes too");
        let raw = irradiance_under(shape, i, false);
        let want_raw = std::f32::consts::PI * i * r * r / (h * h);
        assert!(
            ok(raw, want_raw),
            "sphere r = {r}: E = {raw}, expected {want_raw}"
        );
        report.push(format!(
            "sphere r {r}: E {e} (closed form {want}), unnormalized {raw} ({want_raw})"
        ));
    }
    eprintln!("lights: {}", report.join("; "));
}

// ---------------------------------------------------------------------------------------------
// 6. Roughness: α = roughness²
