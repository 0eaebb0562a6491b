//! Cut-outs: UsdPreviewSurface `opacity` below `opacityThreshold` removes the surface for
//! every kind of ray (camera, shadow, BSDF and light paths).

use glam::{DAffine3, DVec3};
use renderer::integrator::IntegratorKind;
use renderer::scene::{Animated, LightShape, Projection, SceneDesc};
use renderer::scenes::{self, transport};

use crate::util::*;

/// Direct light only (one scattering event): the card and the ground also light each other,
/// which these closed forms leave out.
fn direct(k: IntegratorKind, spp: u32, seed: u32) -> renderer::integrator::RenderSettings {
    renderer::integrator::RenderSettings {
        max_depth: 1,
        ..settings(k, spp, seed)
    }
}

/// A 2 × 2 checker of opacity 1 / 0 (raw PNG).
fn checker(dir: &std::path::Path) -> String {
    let file = dir.join("checker.png");
    #[rustfmt::skip]
    let texels = [
        255, 255, 255, 255,   0, 0, 0, 255,
        0, 0, 0, 255,         255, 255, 255, 255,
    ];
    renderer::material::texture::write_png_rgba8(&file, 2, 2, &texels).unwrap();
    file.to_string_lossy().into_owned()
}

/// A grey ground at y = 0 seen from straight below a sieve at y = 1 by an orthographic camera
/// 2 m wide, under a distant light straight down of irradiance `e`.
fn sieve_over_ground(checker: &str, threshold: f32, e: f32) -> SceneDesc {
    let mut s = scenes::empty("<sieve>");
    s.materials = vec![scenes::lambert("/Looks/Ground", [0.5; 3])];
    s.meshes.push(scenes::ground("/Ground", 5.0));
    s.objects.push(scenes::object("/Ground", 0, Some(0)));
    // 20 × 20 squares over the 2 m the camera sees.
    let (card, m) = transport::cutout_card(checker, 2.0, 1.0, 10.0, threshold);
    s.materials.push(m);
    s.meshes.push(card);
    s.objects.push(scenes::object("/Card", 1, Some(1)));
    s.lights.push(scenes::light(
        "/Sun",
        LightShape::Distant { angle: 0.0 },
        DAffine3::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        e,
        false,
    ));
    let mut cam = scenes::camera(DVec3::new(0.0, 0.5, 0.0), DVec3::ZERO, 50.0);
    cam.transform = Animated::Static(
        DAffine3::look_at_rh(DVec3::new(0.0, 0.5, 0.0), DVec3::ZERO, DVec3::Z).inverse(),
    );
    cam.projection = Projection::Orthographic;
    if let Animated::Static(l) = &mut cam.lens {
        l.horizontal_aperture_mm = 2000.0;
        l.vertical_aperture_mm = 2000.0;
    }
    s.camera = Some(cam);
    s.render.resolution = [40, 40];
    s
}

#[test]
fn half_a_sieve_lets_half_the_light_through() {
    // The sun's rays pass the holes: the ground below gets E/2 on average, E·ρ/π · 1/2 in the
    // picture (the bilinear checker's cut at 0.5 keeps exactly half by symmetry).
    let dir = tempfile::tempdir().unwrap();
    let c = checker(dir.path());
    let e = 2.0;
    let expected = 0.5 * e * 0.5 / std::f32::consts::PI;
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let px = render(&sieve_over_ground(&c, 0.5, e), &direct(k, 16, 1));
        let m = mean(&px).x;
        assert!(
            (m - expected).abs() < 0.01 * expected,
            "{k:?}: ground {m}, expected {expected}"
        );
        // Sharp shadows: lit pixels are the full E·ρ/π, shadowed ones dark.
        let lit = px.iter().filter(|p| p.x > 1.5 * expected).count();
        assert!(lit > px.len() / 4, "{k:?}: only {lit} lit pixels");
    }
    // Negative control: without the threshold the card is an opaque ceiling (its translucency
    // is not rendered): the ground is dark.
    let px = render(
        &sieve_over_ground(&c, 0.0, e),
        &direct(IntegratorKind::Pt, 4, 1),
    );
    assert!(mean(&px).x < 0.01 * expected, "{}", mean(&px).x);
}

#[test]
fn the_camera_sees_through_the_holes() {
    // Seen from above, the card shows its grey where it is, and the lit ground through its
    // holes; alpha stays 1 everywhere (the ground is behind).
    let dir = tempfile::tempdir().unwrap();
    let c = checker(dir.path());
    let mut d = sieve_over_ground(&c, 0.5, 2.0);
    // Light from above; camera above the card.
    if let Some(cam) = d.camera.as_mut() {
        cam.transform = Animated::Static(
            DAffine3::look_at_rh(DVec3::new(0.0, 3.0, 0.0), DVec3::ZERO, DVec3::Z).inverse(),
        );
    }
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let px = render(&d, &direct(k, 16, 2));
        // The card is lit (E ρ/π = 2 · 0.6/π); the ground is in the card's shadow except below
        // its holes, which the camera sees straight through (the sun is straight down).
        let card = 2.0 * 0.6 / std::f32::consts::PI;
        let ground = 2.0 * 0.5 / std::f32::consts::PI;
        let expected = 0.5 * card + 0.5 * ground;
        let m = mean(&px).x;
        assert!(
            (m - expected).abs() < 0.01 * expected,
            "{k:?}: {m} vs {expected}"
        );
    }
}

#[test]
fn bdpt_and_pt_agree_through_a_sieve() {
    let dir = tempfile::tempdir().unwrap();
    let c = checker(dir.path());
    crate::transport::check("sieve", &transport::cutout_box(&c), 32, 2, 0.005);
}

#[test]
fn emissive_sieves_emit_only_where_they_are() {
    // An emitting card above the ground, cut out to a 50 % sieve of squares a tenth of its
    // height across: every strategy must see half its light (next-event estimation and light
    // paths sample points on it, and must not count the holes). Direct light only.
    let dir = tempfile::tempdir().unwrap();
    let c = checker(dir.path());
    let ground = |sieve: bool, k: IntegratorKind| {
        let mut d = sieve_over_ground(&c, 0.5, 0.0);
        d.lights.clear();
        let glow = d.materials.len() - 1;
        d.materials[glow].emissive_color = renderer::scene::Input::Constant([1.0; 3]);
        d.materials[glow].diffuse_color = renderer::scene::Input::Constant([0.0; 3]);
        if !sieve {
            d.materials[glow].opacity = renderer::scene::Input::Constant(1.0);
        }
        d.meshes[1].double_sided = true;
        mean(&render(&d, &direct(k, 64, 3))).x
    };
    for k in [IntegratorKind::Pt, IntegratorKind::Bdpt] {
        let (full, half) = (ground(false, k), ground(true, k));
        assert!(
            (half / full - 0.5).abs() < 0.01,
            "{k:?}: the sieve gives {half}, the full card {full}"
        );
    }
}
