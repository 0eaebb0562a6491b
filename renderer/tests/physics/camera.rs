//! The camera: USD's lens parameters, and light tracing's view of it.

use glam::{DVec3, Vec2, Vec3};
use renderer::camera::{Camera, Depth};
use renderer::scene::Animated;
use renderer::scenes;

use crate::util::*;

fn camera(focal: f32, f_stop: f32, res: [u32; 2]) -> Camera {
    clipped_camera(focal, f_stop, res, None)
}

fn clipped_camera(focal: f32, f_stop: f32, res: [u32; 2], clip: Option<[f32; 2]>) -> Camera {
    let mut d = scenes::empty("cam");
    let mut c = scenes::camera(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 0.5, 0.0), focal);
    if let Animated::Static(l) = &mut c.lens {
        l.f_stop = f_stop;
        l.focus_distance_m = 2.5;
        if let Some(clip) = clip {
            l.clipping_range_m = clip;
        }
    }
    d.camera = Some(c);
    Camera::new(&d, 0, res)
}

#[test]
fn field_of_view_follows_aperture_and_focal_length() {
    // 36 mm aperture, 18 mm lens: 45° to the edge of the film; the square aperture is expanded
    // horizontally for a 2:1 image, so the vertical edge stays at 45°.
    let cam = camera(18.0, 0.0, [200, 100]);
    let fwd = cam
        .generate_ray(Vec2::new(100.0, 50.0), Vec2::ZERO, 1.0)
        .ray
        .dir;
    let top = cam
        .generate_ray(Vec2::new(100.0, 0.0), Vec2::ZERO, 1.0)
        .ray
        .dir;
    let right = cam
        .generate_ray(Vec2::new(200.0, 50.0), Vec2::ZERO, 1.0)
        .ray
        .dir;
    assert!((fwd.angle_between(top).to_degrees() - 45.0).abs() < 0.01);
    assert!((fwd.angle_between(right).to_degrees() - 63.435).abs() < 0.01);
}

#[test]
fn light_tracing_finds_the_pixel_a_camera_ray_left_from() {
    let mut rng = Pcg::new(4);
    for f_stop in [0.0, 2.0] {
        let cam = camera(35.0, f_stop, [64, 48]);
        for _ in 0..200 {
            let raster = Vec2::new(rng.f32() * 64.0, rng.f32() * 48.0);
            let r = cam.generate_ray(raster, rng.vec2(), 1.0);
            // On the focus plane every lens point sees the same film position.
            let depth = 2.5 / r.ray.dir.dot(r.forward);
            let p = r.lens + r.ray.dir * depth;
            let c = cam.connect(p, rng.vec2(), 1.0).expect("visible");
            assert!(
                (c.raster - raster).length() < 1e-2,
                "f/{f_stop}: {} vs {raster}",
                c.raster
            );
        }
    }
}

#[test]
fn importance_integrates_to_one_over_the_film() {
    let cam = camera(35.0, 0.0, [64, 48]);
    let mut rng = Pcg::new(8);
    let origin = cam
        .generate_ray(Vec2::new(32.0, 24.0), Vec2::ZERO, 1.0)
        .lens;
    let n = 400_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let w = renderer::sampling::warp::uniform_sphere(rng.vec2());
        let fwd = cam.world_from_camera(1.0).transform_vector3(-Vec3::Z);
        let (we, _, _) = cam.importance(origin, w, 1.0);
        sum += we * w.dot(fwd).max(0.0) * 4.0 * std::f32::consts::PI;
    }
    let total = sum / n as f32;
    assert!((total - 1.0).abs() < 0.02, "{total}");
}

#[test]
fn the_pass_sees_points_as_connecting_to_the_lens_does() {
    // `Camera::view` (what the multi-frame pass asks of every camera of a window) answers as
    // `Camera::connect` does, to rounding, pinhole and thin lens, in front of and behind the
    // camera, on and off the film.
    let mut rng = Pcg::new(9);
    let mut seen = 0;
    for f_stop in [0.0, 2.0] {
        let cam = camera(35.0, f_stop, [64, 48]);
        for _ in 0..2000 {
            let p = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 8.0 - Vec3::splat(4.0);
            let u = rng.vec2();
            let (c, v) = (cam.connect(p, u, 1.0), cam.view(p, u, 1.0, Depth::Scene));
            assert_eq!(c.is_some(), v.is_some(), "{p}");
            let (Some(c), Some(v)) = (c, v) else { continue };
            seen += 1;
            assert!((c.raster - v.raster).length() < 1e-3, "{p}");
            assert!((c.wi - v.wi).length() < 1e-5, "{p}");
            assert!((c.dist - v.dist).abs() < 1e-5 * c.dist, "{p}");
            assert!((c.near_point - v.near_point).length() < 1e-5, "{p}");
            assert!((c.pdf_dir - v.pdf_dir).abs() < 1e-4 * c.pdf_dir, "{p}");
        }
    }
    assert!(seen > 200, "{seen} points seen");
}

#[test]
fn the_background_is_seen_past_the_far_plane_along_the_camera_ray() {
    // A background record stands for a direction by a point far along it, far behind any far
    // clipping plane: `Camera::view` of it as the background sees it (as a camera ray that
    // meets nothing before its far plane sees the sky), as a point of the scene does not, and
    // the camera ray through where it lands leaves from the view's near point along its
    // direction and runs to the far plane for the view's `near_to_far`.
    let mut rng = Pcg::new(21);
    let mut seen = 0;
    for f_stop in [0.0, 2.0] {
        let cam = clipped_camera(35.0, f_stop, [64, 48], Some([0.2, 3.0]));
        let lens = cam.world_from_camera(1.0).transform_point3(Vec3::ZERO);
        for _ in 0..2000 {
            let d = renderer::sampling::warp::uniform_sphere(rng.vec2());
            let p = lens + d * 1e6;
            let u = rng.vec2();
            assert!(cam.view(p, u, 1.0, Depth::Scene).is_none(), "{d}");
            let Some(v) = cam.view(p, u, 1.0, Depth::Background) else {
                continue;
            };
            seen += 1;
            let r = cam.generate_ray(v.raster, u, 1.0).ray;
            assert!((r.origin - v.near_point).length() < 1e-4, "{d}");
            assert!((r.dir - -v.wi).length() < 1e-4, "{d}");
            assert!((r.t_max - v.near_to_far).abs() < 1e-4 * r.t_max, "{d}");
        }
    }
    assert!(seen > 100, "{seen} directions seen");
}
