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

#[test]
fn a_path_shifted_into_its_own_frame_is_the_path() {
    // Paths with one vertex past x1 on a moving ball are shifted into every frame of the
    // window. Shifted into the frame that took them (the ball carried by the identity), the
    // throughput ratio, the Jacobian and the recomputed MIS weight must give the recorded
    // estimate back, and the light-tracing sums the recorded ones: every density the shift
    // recomputes, at the path's own place. A Lambert ball without light tracing, and a glossy
    // one under a dome with it.
    use renderer::scenes::temporal::{ball_box, glossy_ball_under_dome};
    for (d, light_tracing) in [
        (ball_box(5, 0.5), false),
        (glossy_ball_under_dome(5, 0.5), true),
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
        let mut rec = Record::default();
        let (mut shifted, mut camera_side, mut light_side, mut competing) = (0, 0, 0, 0);
        let (mut rests, mut sums) = (Vec::new(), Vec::new());
        let relative = |a: f32, b: f32| f64::from((a - b).abs() / b.abs().max(1e-20));
        for y in 0..32 {
            for x in 0..32 {
                for i in 0..4 {
                    let mut sampler = Sampler::new(x, y, i, 5, 0);
                    let mut tile = Tile::new(UVec2::ZERO, UVec2::ONE, [32, 32], &[], &[], false);
                    bdpt.sample_for_reuse(UVec2::new(x, y), &mut sampler, &mut tile, &mut rec);
                    for c in &rec.connections {
                        let Some(start) = c.shift else { continue };
                        let e = &rec.shifts[start as usize];
                        assert!(e.valid(), "pixel {x},{y}: {c:?} {e:?}");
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
                }
            }
        }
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
