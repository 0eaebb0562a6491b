//! The data AOVs by value, against quantities computed independently of the renderer's own
//! first-hit code: motion vectors against the projection through the next frame's
//! `worldToNDC`, normals against the known normals of planes, P against Z through
//! `worldToCamera`, and ids that are never blended.

use glam::{DAffine3, DVec3, Mat4, Vec2, Vec3, Vec4};
use renderer::aov::Aov;
use renderer::integrator::{IntegratorKind, render_frame_with_aovs};
use renderer::scene::{Animated, LightShape, SceneDesc, TimeDesc};
use renderer::scenes;
use renderer::world::{FrameOptions, FrameScene, Scene};

use crate::util::*;

const RES: [u32; 2] = [48, 32];

/// A card facing the camera 3 m away that slides 0.2 m along +x per frame, in front of a
/// floor at y = −1, seen by a camera that rises 0.1 m per frame (frames 1 and 2).
fn shot() -> SceneDesc {
    let mut s = scenes::empty("<aov values>");
    s.time = TimeDesc::from_frames(vec![1.0, 2.0], 24.0);
    s.materials = vec![
        scenes::lambert("/Looks/Card", [0.8; 3]),
        scenes::lambert("/Looks/Floor", [0.5; 3]),
    ];
    s.meshes.push(scenes::quad(
        "/Card",
        [
            [-0.5, -0.4, -3.],
            [0.5, -0.4, -3.],
            [0.5, 0.4, -3.],
            [-0.5, 0.4, -3.],
        ],
    ));
    s.meshes.push(scenes::quad(
        "/Floor",
        [
            [-20., -1., 5.],
            [20., -1., 5.],
            [20., -1., -40.],
            [-20., -1., -40.],
        ],
    ));
    let mut card = scenes::object("/Card", 0, Some(0));
    card.transform = Animated::Sampled(
        [0.0, 0.2]
            .iter()
            .map(|&x| DAffine3::from_translation(DVec3::new(x, 0.0, 0.0)))
            .collect(),
    );
    s.objects = vec![card, scenes::object("/Floor", 1, Some(1))];
    s.lights.push(scenes::light(
        "/Sky",
        LightShape::Dome { texture: None },
        DAffine3::IDENTITY,
        1.0,
        false,
    ));
    let mut cam = scenes::camera(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), 35.0);
    cam.transform = Animated::Sampled(
        [0.0, 0.1]
            .iter()
            .map(|&y| DAffine3::from_translation(DVec3::new(0.0, y, 0.0)))
            .collect(),
    );
    s.camera = Some(cam);
    s.render.resolution = RES;
    s
}

/// Raster position of world point `p` through an OpenEXR `worldToNDC` (row-vector layout).
fn raster_through(world_to_ndc: &[f32; 16], p: Vec3) -> Vec2 {
    // Row-vector, row-major = column-vector, column-major.
    let m = Mat4::from_cols_array(world_to_ndc);
    let c = m * Vec4::new(p.x, p.y, p.z, 1.0);
    let ndc = Vec2::new(c.x / c.w, c.y / c.w);
    Vec2::new(
        (ndc.x + 1.0) * 0.5 * RES[0] as f32,
        (1.0 - ndc.y) * 0.5 * RES[1] as f32,
    )
}

fn frames(scene: &Scene) -> (FrameScene<'_>, FrameScene<'_>) {
    let o = FrameOptions { resolution: RES };
    (scene.frame(0, &o), scene.frame(1, &o))
}

const AOVS: [Aov; 6] = [
    Aov::P,
    Aov::Z,
    Aov::N,
    Aov::Motion,
    Aov::PrimId,
    Aov::MaterialId,
];

#[test]
fn motion_vectors_follow_the_next_frames_projection() {
    let scene = Scene::new(shot());
    let (f0, f1) = frames(&scene);
    let (_, ndc0) = f0.camera.header_matrices(0.0);
    let (_, ndc1) = f1.camera.header_matrices(0.0);
    // One sample per pixel: P and the motion come from the same camera sample.
    let img = render_frame_with_aovs(
        &f0,
        Some(&f1),
        &settings(IntegratorKind::Pt, 1, 1),
        &AOVS,
        &|_, _| {},
    );
    let (mut worst, mut card_pixels, mut floor_pixels) = (0.0f32, 0, 0);
    for i in 0..(RES[0] * RES[1]) as usize {
        let p = Vec3::from(img.aovs.pixel(0, i));
        let id = img.aovs.pixel(4, i)[0];
        if id < 0.0 {
            continue;
        }
        // The card moves with its object; the floor stays.
        let card = f0.instances[id as usize].path == "/Card";
        let p_next = if card {
            p + Vec3::new(0.2, 0.0, 0.0)
        } else {
            p
        };
        if card {
            card_pixels += 1;
        } else {
            floor_pixels += 1;
        }
        let expected = raster_through(&ndc1, p_next) - raster_through(&ndc0, p);
        let got = Vec2::from_slice(&img.aovs.pixel(3, i)[..2]);
        worst = worst.max((got - expected).length());
    }
    assert!(
        card_pixels > 50 && floor_pixels > 50,
        "{card_pixels} {floor_pixels}"
    );
    assert!(worst < 2e-3, "motion is off by up to {worst} px");
}

#[test]
fn normals_positions_and_depths_agree_with_the_geometry() {
    let scene = Scene::new(shot());
    let (f0, _) = frames(&scene);
    let (w2c, _) = f0.camera.header_matrices(0.0);
    let w2c = Mat4::from_cols_array(&w2c);
    let img = render_frame_with_aovs(
        &f0,
        None,
        &settings(IntegratorKind::Pt, 1, 2),
        &AOVS,
        &|_, _| {},
    );
    let (mut worst_n, mut worst_z, mut worst_plane) = (0.0f32, 0.0f32, 0.0f32);
    for i in 0..(RES[0] * RES[1]) as usize {
        let id = img.aovs.pixel(4, i)[0];
        let z = img.aovs.pixel(1, i)[0];
        if id < 0.0 {
            assert!(z.is_infinite(), "a miss has Z = ∞, not {z}");
            continue;
        }
        let p = Vec3::from(img.aovs.pixel(0, i));
        let n = Vec3::from(img.aovs.pixel(2, i));
        let card = f0.instances[id as usize].path == "/Card";
        // The card faces the camera (+Z); the floor's normal is +Y. Each point lies on its plane.
        let (expected_n, on_plane) = if card {
            (Vec3::Z, (p.z + 3.0).abs())
        } else {
            (Vec3::Y, (p.y + 1.0).abs())
        };
        worst_n = worst_n.max((n - expected_n).length());
        worst_plane = worst_plane.max(on_plane);
        // Z is the distance along the view axis: −(worldToCamera · P).z.
        let depth = -(w2c * p.extend(1.0)).z;
        worst_z = worst_z.max((depth - z).abs() / depth);
    }
    assert!(worst_n < 1e-5, "normals off by {worst_n}");
    assert!(
        worst_plane < 1e-4,
        "positions off their planes by {worst_plane} m"
    );
    assert!(worst_z < 1e-5, "Z and P disagree by {worst_z} (relative)");
}

#[test]
fn ids_are_never_blended() {
    // At 16 samples per pixel, edge pixels see both the card and the floor: their ids are
    // still one object's (the one covering most samples), and interior pixels are the card's.
    let scene = Scene::new(shot());
    let (f0, _) = frames(&scene);
    let img = render_frame_with_aovs(
        &f0,
        None,
        &settings(IntegratorKind::Pt, 16, 3),
        &AOVS,
        &|_, _| {},
    );
    let card = f0.instances.iter().position(|i| i.path == "/Card").unwrap() as f32;
    // The card covers 1 m × 0.8 m at 3 m through a 35 mm lens; the 36 × 36 mm back is
    // expanded to the image's 3:2 (54 mm wide). Its film rectangle, in pixels:
    let f = 35.0 / 54.0 * RES[0] as f32;
    let (cx, cy) = (RES[0] as f32 / 2.0, RES[1] as f32 / 2.0);
    let (hx, hy) = (0.5 * f / 3.0, 0.4 * f / 3.0);
    let mut mixed = 0;
    for i in 0..(RES[0] * RES[1]) as usize {
        let id = img.aovs.pixel(4, i)[0];
        let mat = img.aovs.pixel(5, i)[0];
        assert!(
            id == -1.0 || (id >= 0.0 && id.fract() == 0.0 && (id as usize) < f0.instances.len()),
            "pixel {i}: primId {id}"
        );
        assert!(
            [-1.0, 0.0, 1.0].contains(&mat),
            "pixel {i}: materialId {mat}"
        );
        // A pixel wholly inside the card's rectangle is the card's; one wholly outside is not.
        let (x, y) = ((i as u32 % RES[0]) as f32, (i as u32 / RES[0]) as f32);
        let inside = x >= cx - hx && x + 1.0 <= cx + hx && y >= cy - hy && y + 1.0 <= cy + hy;
        let outside = x + 1.0 <= cx - hx || x >= cx + hx || y + 1.0 <= cy - hy || y >= cy + hy;
        if inside {
            assert_eq!(id, card, "pixel {i} ({x}, {y}) is inside the card");
        }
        if outside {
            assert_ne!(id, card, "pixel {i} ({x}, {y}) is outside the card");
        }
        let n = Vec3::from(img.aovs.pixel(2, i));
        if id >= 0.0 && n.y.abs() > 1e-3 && n.z.abs() > 1e-3 {
            // An edge pixel: each id is the one covering most of it, chosen per AOV (an even
            // split may fall to the card for one and the floor for the other).
            mixed += 1;
        } else if id >= 0.0 {
            // One surface: card ↔ material 0, floor ↔ material 1.
            assert_eq!(mat, if id == card { 0.0 } else { 1.0 }, "pixel {i}");
        }
    }
    // Averaged normals of edge pixels do blend (they are averages); ids never do.
    assert!(mixed > 0, "no edge pixel mixes the card and the floor");
}
