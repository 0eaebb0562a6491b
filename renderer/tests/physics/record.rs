//! The per-sample data the multi-frame pass reuses, and the per-strategy images.

use glam::UVec2;
use renderer::film::Tile;
use renderer::geometry::Rgb;
use renderer::integrator::bdpt::{Bdpt, Record, ShiftWindow};
use renderer::integrator::{Heuristic, IntegratorKind, RenderSettings, render_frame};
use renderer::sampling::Sampler;
use renderer::scenes;
use renderer::world::{FrameOptions, Scene};

use crate::util::*;

#[test]
fn first_vertex_record_reassembles_the_sample() {
    let d = scenes::cornell_box(false);
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [32, 32],
        },
    );
    let s = settings(IntegratorKind::Bdpt, 1, 5);
    let mut bdpt = Bdpt::for_reuse(&frame, &s);
    let mut checked = 0;
    let mut with_light_tracing = 0;
    let mut rec = Record::default();
    for y in 0..32 {
        for x in 0..32 {
            let mut sampler = Sampler::new(x, y, 0, 5, 0);
            let mut tile = Tile::new(UVec2::ZERO, UVec2::ONE, [32, 32], &[], &[], false);
            let l = bdpt
                .sample_for_reuse(UVec2::new(x, y), &mut sampler, &mut tile, &mut rec)
                .radiance;
            if !rec.reusable {
                continue;
            }
            let bsdf = rec.bsdf.expect("a valid record has a BSDF");
            let sum: Rgb = rec.emitted
                + rec
                    .connections
                    .iter()
                    .map(|c| {
                        // Taken back to the own camera's weight (light tracing included).
                        let power = s.heuristic == Heuristic::Power;
                        let pdf = bsdf.pdf(rec.wo, c.wi);
                        bsdf.eval(rec.wo, c.wi)
                            * c.rest
                            * c.tracing.factor(rec.p_own, pdf, 1.0, power)
                    })
                    .sum::<Rgb>();
            with_light_tracing += usize::from(rec.connections.iter().any(|c| c.tracing.competes()));
            assert!(
                (sum - l).abs().max_element() <= 1e-4 * l.max_element().max(1e-3),
                "pixel {x},{y}: {sum} vs {l}"
            );
            if !rec.connections.is_empty() {
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
    // Light tracing competes for the records' paths (the lens can be connected to).
    assert!(with_light_tracing > 500, "{with_light_tracing}");
}

#[test]
fn strategy_images_add_up_to_the_image() {
    let d = scenes::cornell_box(true);
    let scene = Scene::new(d.clone());
    let frame = scene.frame(
        0,
        &FrameOptions {
            resolution: [16, 16],
        },
    );
    let s = RenderSettings {
        strategy_images: true,
        max_depth: 4,
        ..settings(IntegratorKind::Bdpt, 8, 1)
    };
    let img = render_frame(&frame, &s, &|_, _| {});
    assert!(img.strategies.iter().any(|((s, t), _)| (*s, *t) == (0, 2)));
    assert!(img.strategies.iter().any(|((s, t), _)| (*s, *t) == (3, 1)));
    let total = img.film.beauty();
    let mut sum = vec![Rgb::ZERO; total.len()];
    for (_, f) in &img.strategies {
        for (a, b) in sum.iter_mut().zip(f.beauty()) {
            *a += b;
        }
    }
    for (a, b) in sum.iter().zip(&total) {
        assert!(
            (*a - *b).abs().max_element() <= 1e-4 * b.max_element().max(1e-3),
            "{a} vs {b}"
        );
    }
}

/// Four samples of every pixel of a 32 × 32 frame through `bdpt`, each sample's pixel and
/// record handed to `f`.
fn each_sample(bdpt: &mut Bdpt, mut f: impl FnMut(UVec2, &Record)) {
    let mut rec = Record::default();
    for y in 0..32 {
        for x in 0..32 {
            for i in 0..4 {
                let mut sampler = Sampler::new(x, y, i, 5, 0);
                let mut tile = Tile::new(UVec2::ZERO, UVec2::ONE, [32, 32], &[], &[], false);
                bdpt.sample_for_reuse(UVec2::new(x, y), &mut sampler, &mut tile, &mut rec);
                f(UVec2::new(x, y), &rec);
            }
        }
    }
}

#[test]
fn a_path_shifted_into_its_own_frame_is_the_path() {
    // Paths with one vertex past x1 on a moving ball (or a deforming blob) are shifted into
    // every frame of the window. Shifted into the frame that took them (carried by the
    // identity), the
    // throughput ratio, the Jacobian and the recomputed MIS weight must give the recorded
    // estimate back, and the light-tracing sums the recorded ones: every density the shift
    // recomputes, at the path's own place. A Lambert ball without light tracing, and a glossy
    // one under a dome with it.
    use renderer::scenes::temporal::{
        ball_box, deforming_box, glossy_ball_under_dome, moving_light_box,
    };
    for (d, light_tracing) in [
        (ball_box(5, 0.5), false),
        (glossy_ball_under_dome(5, 0.5), true),
        // A deforming blob: carried by its triangle and barycentric coordinates.
        (deforming_box(5, 0.6), false),
        // A light sliding along the ceiling: the light ends of paths carried by their place
        // on its rectangle (a camera subpath's hit on it, a light subpath's origin, a sampled
        // light point).
        (moving_light_box(5, 0.4), false),
    ] {
        let scene = Scene::new(d.clone());
        let options = FrameOptions {
            resolution: [32, 32],
        };
        let frame = scene.frame_for_reuse(2, &options);
        let camera = renderer::camera::Camera::new(&scene.desc, 2, options.resolution);
        let window = ShiftWindow::new(&frame, [(&camera, &frame)]);
        let s = settings(IntegratorKind::Bdpt, 1, 5);
        let mut bdpt = Bdpt::for_reuse(&frame, &s);
        if !light_tracing {
            bdpt = bdpt.without_light_tracing();
        }
        let mut bdpt = bdpt.with_shift(&window);
        let (mut shifted, mut camera_side, mut light_side, mut competing) = (0, 0, 0, 0);
        let (mut rests, mut sums) = (Vec::new(), Vec::new());
        let relative = |a: f32, b: f32| f64::from((a - b).abs() / b.abs().max(1e-20));
        each_sample(&mut bdpt, |pixel, rec| {
            for c in &rec.connections {
                let Some(start) = c.shift else { continue };
                let e = &rec.shifts[start as usize];
                assert!(e.valid(), "pixel {pixel}: {c:?} {e:?}");
                assert!((e.wi - c.wi).length() < 1e-4, "{c:?} {e:?}");
                rests.push(relative(e.rest.max_element(), c.rest.max_element()));
                assert_eq!(e.tracing.competes(), c.tracing.competes(), "{c:?} {e:?}");
                if c.tracing.competes() {
                    competing += 1;
                    sums.push(relative(e.tracing.at_x1, c.tracing.at_x1));
                    if c.tracing.beyond > 0.0 {
                        sums.push(relative(e.tracing.beyond, c.tracing.beyond));
                    }
                }
                shifted += 1;
                // B inside the camera subpath, or inside the light subpath.
                if c.moved_segments & 0xffff != 0 {
                    camera_side += 1;
                }
                if c.moved_segments >> 16 != 0 {
                    light_side += 1;
                }
            }
        });
        // Equal to the float error of directions rebuilt from the vertices' places (the shift
        // reads a vertex's directions from its neighbours' places, the walks had the rays'),
        // which the glossy ball's lobe amplifies in light tracing's sums.
        for (errors, largest) in [(&mut rests, 1e-2), (&mut sums, 5e-2)] {
            errors.sort_by(f64::total_cmp);
            let n = errors.len();
            if n == 0 {
                continue;
            }
            assert!(
                errors[n / 2] < 1e-4,
                "median relative error {}",
                errors[n / 2]
            );
            assert!(
                errors[n - 1] < largest,
                "largest relative error {}",
                errors[n - 1]
            );
        }
        assert!(shifted > 100, "{shifted} shifted");
        assert!(
            camera_side > 20 && light_side > 20,
            "{camera_side} / {light_side} of {shifted}"
        );
        assert_eq!(
            competing > 100,
            light_tracing,
            "{competing} of {shifted} with light tracing"
        );
    }
}

#[test]
fn a_rigid_move_carried_by_its_surface_is_the_rigid_shift() {
    // A moving ball twice: moved by its transform (carried by the change of transform) and
    // with the same motion baked into its points (carried by triangle and barycentric
    // coordinates, as a deforming mesh is). The two scenes are the same in every frame, so
    // every path shifted into every other frame must give the same shifted estimate, density
    // and directions both ways: the surface carry's Jacobian, shading frame and BSDF checked
    // against the rigid one's.
    use renderer::scene::Animated;
    use renderer::scenes::temporal::ball_box;
    // The ball slides, turns and grows (a Jacobian other than 1).
    let mut rigid = ball_box(5, 0.5);
    fn ball(d: &mut renderer::scene::SceneDesc) -> &mut renderer::scene::ObjectDesc {
        let i = d.objects.iter().position(|o| o.path == "/Ball");
        i.map(|i| &mut d.objects[i]).expect("the ball")
    }
    let o = ball(&mut rigid);
    let keys: Vec<glam::DAffine3> = (0..5)
        .map(|f| {
            *o.transform.at(f)
                * glam::DAffine3::from_rotation_y(0.3 * f as f64)
                * glam::DAffine3::from_scale(glam::DVec3::splat(1.0 + 0.15 * f as f64))
        })
        .collect();
    o.transform = Animated::Sampled(keys.clone());
    let mut baked = rigid.clone();
    let o = ball(&mut baked);
    o.transform = Animated::Static(glam::DAffine3::IDENTITY);
    let id = o.mesh as usize;
    let mesh = &mut baked.meshes[id];
    let rest = mesh.points.at(0).clone();
    mesh.points = Animated::Sampled(
        keys.iter()
            .map(|m| {
                rest.iter()
                    .map(|&p| {
                        let q = m.transform_point3(glam::DVec3::from(p.map(f64::from)));
                        q.as_vec3().to_array()
                    })
                    .collect()
            })
            .collect(),
    );
    let options = FrameOptions {
        resolution: [32, 32],
    };
    let s = settings(IntegratorKind::Bdpt, 1, 5);
    let mut runs = Vec::new();
    for d in [rigid, baked] {
        let scene = Scene::new(d);
        let frames: Vec<_> = (0..5).map(|f| scene.frame_for_reuse(f, &options)).collect();
        let cameras: Vec<_> = (0..5)
            .map(|f| renderer::camera::Camera::new(&scene.desc, f, options.resolution))
            .collect();
        let window = ShiftWindow::new(&frames[2], cameras.iter().zip(frames.iter()));
        let mut bdpt = Bdpt::for_reuse(&frames[2], &s)
            .without_light_tracing()
            .with_shift(&window);
        let mut out = Vec::new();
        each_sample(&mut bdpt, |_, rec| {
            out.push((
                rec.connections
                    .iter()
                    .map(|c| (c.rest, c.shift))
                    .collect::<Vec<_>>(),
                rec.shifts.clone(),
            ));
        });
        runs.push(out);
    }
    let relative = |a: f32, b: f32| f64::from((a - b).abs() / b.abs().max(1e-20));
    let (mut compared, mut rests, mut densities, mut validity) = (0, Vec::new(), Vec::new(), 0);
    let mut jacobian_left_out = Vec::new();
    for ((ca, sa), (cb, sb)) in runs[0].iter().zip(&runs[1]) {
        // The same path in both scenes (a hit a float apart can send a walk elsewhere).
        if ca.len() != cb.len() {
            continue;
        }
        for (&(ra, a), &(rb, b)) in ca.iter().zip(cb) {
            if relative(ra.max_element(), rb.max_element()) > 1e-3 {
                continue;
            }
            let (Some(a), Some(b)) = (a, b) else {
                assert_eq!(a.is_some(), b.is_some(), "shifted in one scene only");
                continue;
            };
            for slot in 0..5 {
                let (ea, eb) = (&sa[a as usize + slot], &sb[b as usize + slot]);
                if ea.valid() != eb.valid() {
                    validity += 1;
                    continue;
                }
                if !ea.valid() {
                    continue;
                }
                compared += 1;
                assert!((ea.wi - eb.wi).length() < 1e-3, "{ea:?} {eb:?}");
                rests.push(relative(eb.rest.max_element(), ea.rest.max_element()));
                // What the comparison would read with the surface carry's Jacobian left
                // out (the area ratio, here the squared ratio of the ball's scales).
                let area = ((1.0 + 0.15 * slot as f32) / 1.3).powi(2);
                if slot != 2 {
                    jacobian_left_out.push(relative(
                        eb.rest.max_element() / area,
                        ea.rest.max_element(),
                    ));
                }
                densities.push(((eb.density - ea.density) / ea.density).abs());
            }
        }
    }
    println!("{compared} shifted entries compared, {validity} valid in one scene only");
    assert!(compared > 1000, "{compared} compared");
    assert_eq!(validity, 0, "{validity} of {compared} disagree on validity");
    for errors in [&mut rests, &mut densities] {
        errors.sort_by(f64::total_cmp);
        let n = errors.len();
        println!(
            "median {}, 99th percentile {}",
            errors[n / 2],
            errors[n * 99 / 100]
        );
        assert!(
            errors[n / 2] < 1e-5,
            "median relative error {}",
            errors[n / 2]
        );
        assert!(
            errors[n * 99 / 100] < 1e-3,
            "99th percentile {}",
            errors[n * 99 / 100]
        );
    }
    // The comparison tells a wrong Jacobian: without it the other frames' entries are off.
    jacobian_left_out.sort_by(f64::total_cmp);
    let median = jacobian_left_out[jacobian_left_out.len() / 2];
    assert!(
        median > 0.05,
        "without the Jacobian: median relative error {median}"
    );
}
